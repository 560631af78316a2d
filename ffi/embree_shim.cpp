// Embree 3 implementation of embree_shim.h. The only file that names Embree.
#include "embree_shim.h"

#include <embree3/rtcore.h>

#include <cmath>
#include <cstring>
#include <mutex>
#include <string>
#include <vector>

static_assert(RT_INVALID_ID == RTC_INVALID_GEOMETRY_ID, "RT_INVALID_ID must match Embree");

struct rt_device {
  RTCDevice device;
  std::mutex mutex;  // the error callback may fire on any thread
  int code;
  std::string message;
};

// What a user geometry needs inside Embree's callbacks.
struct UserGeometry {
  const void *user;
  rt_bounds_fn bounds;
  rt_intersect_fn intersect;
  rt_occluded_fn occluded;
};

struct rt_scene {
  rt_device *dev;
  RTCScene scene;
  std::vector<UserGeometry *> user;  // owned; Embree 3 does not free user data
  std::vector<bool> is_user;         // by geometry id: is `part` in hit.u?
};

static void error_callback(void *ptr, RTCError code, const char *str) {
  rt_device *dev = static_cast<rt_device *>(ptr);
  std::lock_guard<std::mutex> lock(dev->mutex);
  // Keep the first error until it is taken: later ones are usually consequences.
  if (dev->code == 0) {
    dev->code = static_cast<int>(code);
    dev->message = str ? str : "unknown Embree error";
  }
}

static void copy_message(const char *msg, char *buf, size_t len) {
  if (!buf || len == 0) return;
  std::strncpy(buf, msg, len - 1);
  buf[len - 1] = '\0';
}

extern "C" rt_device *rt_device_new(const char *config, char *err, size_t errlen) {
  RTCDevice device = rtcNewDevice(config);
  if (!device) {
    RTCError code = rtcGetDeviceError(nullptr);
    std::string msg = "rtcNewDevice failed with Embree error " + std::to_string(code);
    copy_message(msg.c_str(), err, errlen);
    return nullptr;
  }
  rt_device *dev = new rt_device();
  dev->device = device;
  dev->code = 0;
  rtcSetDeviceErrorFunction(device, error_callback, dev);
  return dev;
}

extern "C" void rt_device_free(rt_device *dev) {
  if (!dev) return;
  rtcReleaseDevice(dev->device);
  delete dev;
}

extern "C" int rt_device_take_error(rt_device *dev, char *buf, size_t len) {
  if (!dev) return 0;
  std::lock_guard<std::mutex> lock(dev->mutex);
  int code = dev->code;
  if (code != 0) copy_message(dev->message.c_str(), buf, len);
  dev->code = 0;
  dev->message.clear();
  return code;
}

extern "C" int rt_device_version(rt_device *dev) {
  if (!dev) return 0;
  return static_cast<int>(rtcGetDeviceProperty(dev->device, RTC_DEVICE_PROPERTY_VERSION));
}

extern "C" rt_scene *rt_scene_new(rt_device *dev) {
  if (!dev) return nullptr;
  RTCScene scene = rtcNewScene(dev->device);
  if (!scene) return nullptr;
  rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
  rt_scene *s = new rt_scene();
  s->dev = dev;
  s->scene = scene;
  return s;
}

extern "C" void rt_scene_free(rt_scene *scene) {
  if (!scene) return;
  rtcReleaseScene(scene->scene);
  for (UserGeometry *g : scene->user) delete g;
  delete scene;
}

static void user_bounds(const RTCBoundsFunctionArguments *args) {
  const UserGeometry *g = static_cast<const UserGeometry *>(args->geometryUserPtr);
  float lo[3], hi[3];
  g->bounds(g->user, args->primID, lo, hi);
  RTCBounds *b = args->bounds_o;
  b->lower_x = lo[0];
  b->lower_y = lo[1];
  b->lower_z = lo[2];
  b->upper_x = hi[0];
  b->upper_y = hi[1];
  b->upper_z = hi[2];
}

static void user_intersect(const RTCIntersectFunctionNArguments *args) {
  const UserGeometry *g = static_cast<const UserGeometry *>(args->geometryUserPtr);
  RTCRayN *ray = RTCRayHitN_RayN(args->rayhit, args->N);
  RTCHitN *hit = RTCRayHitN_HitN(args->rayhit, args->N);
  for (unsigned i = 0; i < args->N; i++) {
    if (args->valid[i] != -1) continue;
    float org[3] = {RTCRayN_org_x(ray, args->N, i), RTCRayN_org_y(ray, args->N, i),
                    RTCRayN_org_z(ray, args->N, i)};
    float dir[3] = {RTCRayN_dir_x(ray, args->N, i), RTCRayN_dir_y(ray, args->N, i),
                    RTCRayN_dir_z(ray, args->N, i)};
    float tnear = RTCRayN_tnear(ray, args->N, i);
    float &tfar = RTCRayN_tfar(ray, args->N, i);
    uint32_t part = 0;
    // Up to tfar included: a hit at the distance of the one found is taken
    // if its primitive comes first, so that of coincident faces (a box
    // standing on a plinth) the same one wins whatever the traversal order,
    // which differs between single rays and packets of different rays.
    float t = g->intersect(g->user, args->primID, org, dir, tnear, std::nextafter(tfar, INFINITY), &part);
    bool ties = t == tfar && RTCHitN_geomID(hit, args->N, i) == args->geomID &&
                args->primID < RTCHitN_primID(hit, args->N, i);
    if (t < tfar || ties) {
      tfar = t;
      RTCHitN_Ng_x(hit, args->N, i) = 0.0f;
      RTCHitN_Ng_y(hit, args->N, i) = 0.0f;
      RTCHitN_Ng_z(hit, args->N, i) = 0.0f;
      // The part travels in u: parts are small integers, exact in a float.
      RTCHitN_u(hit, args->N, i) = static_cast<float>(part);
      RTCHitN_v(hit, args->N, i) = 0.0f;
      RTCHitN_primID(hit, args->N, i) = args->primID;
      RTCHitN_geomID(hit, args->N, i) = args->geomID;
      RTCHitN_instID(hit, args->N, i, 0) = args->context->instID[0];
    }
  }
}

// Every occlusion query passes this context (Embree hands it to the
// callbacks as the RTCIntersectContext it begins with); rt_occluder1 asks
// for the occluder found to be written into it.
struct OccluderContext {
  RTCIntersectContext ctx;
  int record;
  uint32_t geom, prim;
};

static void note_occluder(RTCIntersectContext *ctx, uint32_t geom, uint32_t prim) {
  OccluderContext *oc = reinterpret_cast<OccluderContext *>(ctx);
  if (oc->record) {
    oc->geom = geom;
    oc->prim = prim;
  }
}

// Triangles found by an occlusion query: accepted, and noted.
static void triangle_occluded_filter(const RTCFilterFunctionNArguments *args) {
  for (unsigned i = 0; i < args->N; i++) {
    if (args->valid[i] != -1) continue;
    note_occluder(args->context, RTCHitN_geomID(args->hit, args->N, i),
                  RTCHitN_primID(args->hit, args->N, i));
  }
}

static void user_occluded(const RTCOccludedFunctionNArguments *args) {
  const UserGeometry *g = static_cast<const UserGeometry *>(args->geometryUserPtr);
  RTCRayN *ray = args->ray;
  for (unsigned i = 0; i < args->N; i++) {
    if (args->valid[i] != -1) continue;
    float org[3] = {RTCRayN_org_x(ray, args->N, i), RTCRayN_org_y(ray, args->N, i),
                    RTCRayN_org_z(ray, args->N, i)};
    float dir[3] = {RTCRayN_dir_x(ray, args->N, i), RTCRayN_dir_y(ray, args->N, i),
                    RTCRayN_dir_z(ray, args->N, i)};
    float tnear = RTCRayN_tnear(ray, args->N, i);
    float &tfar = RTCRayN_tfar(ray, args->N, i);
    if (g->occluded(g->user, args->primID, org, dir, tnear, tfar)) {
      tfar = -INFINITY;
      note_occluder(args->context, args->geomID, args->primID);
    }
  }
}

static void record_geometry(rt_scene *scene, uint32_t id, bool user) {
  if (id == RT_INVALID_ID) return;
  if (scene->is_user.size() <= id) scene->is_user.resize(id + 1, false);
  scene->is_user[id] = user;
}

extern "C" uint32_t rt_scene_add_user(rt_scene *scene, uint32_t count, const void *user,
                                      rt_bounds_fn bounds, rt_intersect_fn intersect,
                                      rt_occluded_fn occluded) {
  if (!scene || !bounds || !intersect || !occluded) return RT_INVALID_ID;
  RTCGeometry geom = rtcNewGeometry(scene->dev->device, RTC_GEOMETRY_TYPE_USER);
  if (!geom) return RT_INVALID_ID;
  UserGeometry *g = new UserGeometry{user, bounds, intersect, occluded};
  rtcSetGeometryUserPrimitiveCount(geom, count);
  rtcSetGeometryUserData(geom, g);
  rtcSetGeometryBoundsFunction(geom, user_bounds, g);
  rtcSetGeometryIntersectFunction(geom, user_intersect);
  rtcSetGeometryOccludedFunction(geom, user_occluded);
  rtcCommitGeometry(geom);
  scene->user.push_back(g);
  uint32_t id = rtcAttachGeometry(scene->scene, geom);
  rtcReleaseGeometry(geom);
  record_geometry(scene, id, true);
  return id;
}

extern "C" uint32_t rt_scene_add_triangles(rt_scene *scene, const float *vertices,
                                           size_t vertex_count, const uint32_t *indices,
                                           size_t triangle_count) {
  if (!scene || !vertices || !indices) return RT_INVALID_ID;
  RTCGeometry geom = rtcNewGeometry(scene->dev->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  if (!geom) return RT_INVALID_ID;
  float *v = static_cast<float *>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), vertex_count));
  uint32_t *ix = static_cast<uint32_t *>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), triangle_count));
  if (!v || !ix) {
    rtcReleaseGeometry(geom);
    return RT_INVALID_ID;
  }
  std::memcpy(v, vertices, vertex_count * 3 * sizeof(float));
  std::memcpy(ix, indices, triangle_count * 3 * sizeof(uint32_t));
  rtcSetGeometryOccludedFilterFunction(geom, triangle_occluded_filter);
  rtcCommitGeometry(geom);
  uint32_t id = rtcAttachGeometry(scene->scene, geom);
  rtcReleaseGeometry(geom);
  record_geometry(scene, id, false);
  return id;
}

extern "C" int rt_scene_commit(rt_scene *scene) {
  if (!scene) return RTC_ERROR_INVALID_ARGUMENT;
  rtcCommitScene(scene->scene);
  // A failed commit is otherwise silent until every query says "scene not
  // committed": read the error now. Peek without clearing.
  std::lock_guard<std::mutex> lock(scene->dev->mutex);
  return scene->dev->code;
}

static RTCRayHit to_rayhit(const rt_ray *r) {
  RTCRayHit rh;
  rh.ray.org_x = r->org[0];
  rh.ray.org_y = r->org[1];
  rh.ray.org_z = r->org[2];
  rh.ray.tnear = r->tnear;
  rh.ray.dir_x = r->dir[0];
  rh.ray.dir_y = r->dir[1];
  rh.ray.dir_z = r->dir[2];
  rh.ray.time = 0.0f;
  rh.ray.tfar = r->tfar;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

static uint32_t part_of(const rt_scene *scene, uint32_t geom, uint32_t prim, float u) {
  if (geom == RTC_INVALID_GEOMETRY_ID) return 0;
  return geom < scene->is_user.size() && scene->is_user[geom] ? static_cast<uint32_t>(u) : prim;
}

extern "C" void rt_intersect1(const rt_scene *scene, const rt_ray *ray, rt_hit *hit) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh = to_rayhit(ray);
  rtcIntersect1(scene->scene, &ctx, &rh);
  bool miss = rh.hit.geomID == RTC_INVALID_GEOMETRY_ID;
  hit->geom = rh.hit.geomID;
  hit->prim = miss ? RT_INVALID_ID : rh.hit.primID;
  hit->t = miss ? INFINITY : rh.ray.tfar;
  hit->part = part_of(scene, rh.hit.geomID, rh.hit.primID, rh.hit.u);
}

static int occluded1(const rt_scene *scene, const rt_ray *ray, OccluderContext &oc) {
  rtcInitIntersectContext(&oc.ctx);
  RTCRayHit rh = to_rayhit(ray);
  rtcOccluded1(scene->scene, &oc.ctx, &rh.ray);
  return rh.ray.tfar == -INFINITY;
}

extern "C" int rt_occluded1(const rt_scene *scene, const rt_ray *ray) {
  OccluderContext oc{};
  return occluded1(scene, ray, oc);
}

extern "C" int rt_occluder1(const rt_scene *scene, const rt_ray *ray, rt_hit *hit) {
  OccluderContext oc{};
  oc.record = 1;
  oc.geom = oc.prim = RT_INVALID_ID;
  int blocked = occluded1(scene, ray, oc);
  hit->geom = blocked ? oc.geom : RT_INVALID_ID;
  hit->prim = blocked ? oc.prim : RT_INVALID_ID;
  hit->t = INFINITY;
  hit->part = 0;
  return blocked;
}

// Fills lanes [0, n) of a 16-wide packet, marks the rest invalid.
template <typename Packet>
static void load_packet(Packet &p, int valid[16], const rt_ray *rays, size_t n) {
  for (size_t i = 0; i < 16; i++) {
    valid[i] = i < n ? -1 : 0;
    const rt_ray &r = rays[i < n ? i : 0];
    p.org_x[i] = r.org[0];
    p.org_y[i] = r.org[1];
    p.org_z[i] = r.org[2];
    p.tnear[i] = r.tnear;
    p.dir_x[i] = r.dir[0];
    p.dir_y[i] = r.dir[1];
    p.dir_z[i] = r.dir[2];
    p.time[i] = 0.0f;
    p.tfar[i] = r.tfar;
    p.mask[i] = 0xFFFFFFFFu;
    p.id[i] = static_cast<unsigned>(i);
    p.flags[i] = 0;
  }
}

static void init_context(RTCIntersectContext &ctx, int coherent) {
  rtcInitIntersectContext(&ctx);
  ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
}

extern "C" void rt_intersect_stream(const rt_scene *scene, const rt_ray *rays, rt_hit *hits,
                                    size_t n, int coherent) {
  RTCIntersectContext ctx;
  init_context(ctx, coherent);
  for (size_t base = 0; base < n; base += 16) {
    size_t m = n - base < 16 ? n - base : 16;
    alignas(64) int valid[16];
    alignas(64) RTCRayHit16 rh;
    load_packet(rh.ray, valid, rays + base, m);
    for (size_t i = 0; i < 16; i++) {
      rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.primID[i] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect16(valid, scene->scene, &ctx, &rh);
    for (size_t i = 0; i < m; i++) {
      rt_hit &h = hits[base + i];
      bool miss = rh.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID;
      h.geom = rh.hit.geomID[i];
      h.prim = miss ? RT_INVALID_ID : rh.hit.primID[i];
      h.t = miss ? INFINITY : rh.ray.tfar[i];
      h.part = part_of(scene, rh.hit.geomID[i], rh.hit.primID[i], rh.hit.u[i]);
    }
  }
}

extern "C" void rt_occluded_stream(const rt_scene *scene, const rt_ray *rays, uint8_t *occluded,
                                   size_t n, int coherent) {
  OccluderContext oc{};
  init_context(oc.ctx, coherent);
  for (size_t base = 0; base < n; base += 16) {
    size_t m = n - base < 16 ? n - base : 16;
    alignas(64) int valid[16];
    alignas(64) RTCRay16 r;
    load_packet(r, valid, rays + base, m);
    rtcOccluded16(valid, scene->scene, &oc.ctx, &r);
    for (size_t i = 0; i < m; i++) occluded[base + i] = r.tfar[i] == -INFINITY;
  }
}
