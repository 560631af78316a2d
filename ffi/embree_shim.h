/* retrace's C shim over Intel Embree.
 *
 * Rust sees only this header (bindgen); every Embree-version-specific call
 * lives in embree_shim.cpp, so a port to Embree 4 changes that one file.
 * All functions are safe to call from several threads at once on a committed
 * scene; building (add_*, commit) is single-threaded per scene.
 */
#ifndef RETRACE_EMBREE_SHIM_H
#define RETRACE_EMBREE_SHIM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* No geometry / primitive hit. Equal to RTC_INVALID_GEOMETRY_ID (checked by a
 * static assertion in the shim). */
#define RT_INVALID_ID 0xFFFFFFFFu

typedef struct rt_device rt_device;
typedef struct rt_scene rt_scene;

/* One ray, array-of-structs. */
typedef struct rt_ray {
  float org[3];
  float tnear;
  float dir[3];
  float tfar;
} rt_ray;

/* Closest hit. geom == RT_INVALID_ID on a miss. For user geometry `part` is
 * what the intersect callback reported; for triangles it is the triangle. */
typedef struct rt_hit {
  float t;
  uint32_t geom;
  uint32_t prim;
  uint32_t part;
} rt_hit;

/* Callbacks into the host for user (analytic) primitives. `user` is the
 * pointer given to rt_scene_add_user. */
typedef void (*rt_bounds_fn)(const void *user, uint32_t prim, float lower[3], float upper[3]);
/* Closest hit of primitive `prim` in (tnear, tfar): returns t, or +inf on a
 * miss, and writes the part (face, CSG leaf) that was hit. */
typedef float (*rt_intersect_fn)(const void *user, uint32_t prim, const float org[3],
                                 const float dir[3], float tnear, float tfar, uint32_t *part);
/* Any hit of primitive `prim` in (tnear, tfar): nonzero if there is one. */
typedef int (*rt_occluded_fn)(const void *user, uint32_t prim, const float org[3],
                              const float dir[3], float tnear, float tfar);

/* Creates a device. On failure returns NULL and writes Embree's message to
 * err (if errlen > 0). */
rt_device *rt_device_new(const char *config, char *err, size_t errlen);
void rt_device_free(rt_device *dev);
/* Copies the last error reported by Embree's error callback (and clears it).
 * Returns the Embree error code, 0 when there was none. */
int rt_device_take_error(rt_device *dev, char *buf, size_t len);
/* Embree's version number, e.g. 31305. */
int rt_device_version(rt_device *dev);

rt_scene *rt_scene_new(rt_device *dev);
void rt_scene_free(rt_scene *scene);
/* Adds `count` user primitives; returns the geometry id, RT_INVALID_ID on
 * error. `user` must outlive the scene. */
uint32_t rt_scene_add_user(rt_scene *scene, uint32_t count, const void *user, rt_bounds_fn bounds,
                           rt_intersect_fn intersect, rt_occluded_fn occluded);
/* Adds a triangle mesh (vertices: 3 floats each, indices: 3 per triangle);
 * the data is copied. Returns the geometry id, RT_INVALID_ID on error. */
uint32_t rt_scene_add_triangles(rt_scene *scene, const float *vertices, size_t vertex_count,
                                const uint32_t *indices, size_t triangle_count);
/* Builds the BVH. Returns 0 on success, else the Embree error code (its
 * message is left for rt_device_take_error). */
int rt_scene_commit(rt_scene *scene);

void rt_intersect1(const rt_scene *scene, const rt_ray *ray, rt_hit *hit);
int rt_occluded1(const rt_scene *scene, const rt_ray *ray);
/* The same, and the occluder found (geom, prim; any one of them, not the
 * nearest) in `hit` if the ray is blocked (geom RT_INVALID_ID otherwise). */
int rt_occluder1(const rt_scene *scene, const rt_ray *ray, rt_hit *hit);
/* n rays, traced in 16-wide packets. `coherent` hints that neighbouring rays
 * are similar (primary rays of a tile). */
void rt_intersect_stream(const rt_scene *scene, const rt_ray *rays, rt_hit *hits, size_t n,
                         int coherent);
/* occluded[i] = 1 if ray i hits anything in (tnear, tfar). */
void rt_occluded_stream(const rt_scene *scene, const rt_ray *rays, uint8_t *occluded, size_t n,
                        int coherent);

#ifdef __cplusplus
}
#endif
#endif
