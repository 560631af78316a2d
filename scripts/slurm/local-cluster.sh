#!/usr/bin/env bash
# A one-node SLURM cluster on this machine, for the farm test and for
# trying the scripts before a real cluster: munge, slurmctld and slurmd on
# localhost with every core, its state and logs in DIR.
#   local-cluster.sh install          Debian's slurmctld, slurmd, slurm-client, munge (root)
#   local-cluster.sh start DIR        then: export SLURM_CONF=DIR/slurm.conf
#   local-cluster.sh stop DIR
set -euo pipefail
cmd=${1:?install, start DIR or stop DIR}
dir=${2:-}

case $cmd in
install)
  missing=()
  for b in slurmctld slurmd sbatch munged; do command -v "$b" >/dev/null || missing+=("$b"); done
  if ((${#missing[@]})); then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client munge >/dev/null
  fi
  ;;
start)
  [[ -n $dir ]] || { echo "local-cluster.sh start DIR" >&2; exit 2; }
  mkdir -p "$dir"/{state,spool}
  dir=$(cd "$dir" && pwd)
  cpus=$(nproc)
  cat >"$dir/slurm.conf" <<CONF
ClusterName=retrace-local
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
# No cgroups in a container: plain process tracking, no task binding.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=local Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
  # munge: a key if the package made none, and the daemon as its own user.
  if [[ ! -s /etc/munge/munge.key ]]; then
    mkdir -p /etc/munge
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
    chown munge:munge /etc/munge/munge.key
    chmod 400 /etc/munge/munge.key
  fi
  mkdir -p /run/munge /var/log/munge /var/lib/munge
  chown munge:munge /run/munge /var/log/munge /var/lib/munge
  if ! munge -n >/dev/null 2>&1; then
    runuser -u munge -- munged
    touch "$dir/munged.ours"
  fi
  export SLURM_CONF=$dir/slurm.conf
  slurmctld -f "$SLURM_CONF"
  slurmd -f "$SLURM_CONF" -N localhost
  for _ in $(seq 60); do
    if sinfo -h -o %T 2>/dev/null | grep -qx idle; then
      echo "local cluster up: export SLURM_CONF=$SLURM_CONF"
      exit 0
    fi
    sleep 1
  done
  echo "local-cluster.sh: the node did not come up; logs in $dir" >&2
  tail -n 20 "$dir/slurmctld.log" "$dir/slurmd.log" >&2 || true
  exit 1
  ;;
stop)
  [[ -n $dir ]] || { echo "local-cluster.sh stop DIR" >&2; exit 2; }
  for d in slurmd slurmctld; do
    if [[ -s $dir/$d.pid ]]; then kill "$(cat "$dir/$d.pid")" 2>/dev/null || true; fi
  done
  if [[ -e $dir/munged.ours && -s /run/munge/munged.pid ]]; then
    kill "$(cat /run/munge/munged.pid)" 2>/dev/null || true
    rm -f "$dir/munged.ours"
  fi
  for _ in $(seq 20); do
    pgrep -x slurmctld >/dev/null || pgrep -x slurmd >/dev/null || break
    sleep 0.5
  done
  ;;
*)
  echo "local-cluster.sh: install, start DIR or stop DIR" >&2
  exit 2
  ;;
esac
