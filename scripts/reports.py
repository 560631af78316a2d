"""What the benchmark reports share (scripts/scaling_report.py,
scripts/lights_report.py): the machine line, and SVG series drawn as
lines with dots with their legend on the right."""


def machine():
    """The CPU model and thread count, from /proc/cpuinfo."""
    cpu = open("/proc/cpuinfo").read()
    return f"{cpu.split('model name')[1].split(':')[1].splitlines()[0].strip()}, {cpu.count('processor')} threads"


def series(out, lines, sx, sy, legend_x, top):
    """lines: [(label, colour, dash, [(x, y)])]; sx, sy map data to the
    picture; the legend starts at (legend_x, top)."""
    for i, (label, colour, dash, ps) in enumerate(lines):
        line = " ".join(f"{sx(x):.1f},{sy(y):.1f}" for x, y in ps)
        out.append(f'<polyline points="{line}" fill="none" stroke="{colour}" stroke-width="2" stroke-dasharray="{dash}"/>')
        for x, y in ps:
            out.append(f'<circle cx="{sx(x):.1f}" cy="{sy(y):.1f}" r="3" fill="{colour}"/>')
        ly = top + 14 + 18 * i
        out.append(f'<line x1="{legend_x + 10}" y1="{ly - 4}" x2="{legend_x + 34}" y2="{ly - 4}" stroke="{colour}" stroke-width="2" stroke-dasharray="{dash}"/>')
        out.append(f'<text x="{legend_x + 40}" y="{ly}">{label}</text>')
