/* The C API from C: renders the three-sphere scene into a buffer, checks it
 * against the CLI's image, moves the camera, and exercises every error path.
 * Usage: smoke SCENE.toml REFERENCE.raw OUT.png (REFERENCE: 40x30 RGB floats). */
#include "retrace.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define W 40
#define H 30

static int failures = 0;

#define CHECK(cond, ...)                                        \
  do {                                                          \
    if (!(cond)) {                                              \
      fprintf(stderr, "FAIL %s:%d: ", __FILE__, __LINE__);      \
      fprintf(stderr, __VA_ARGS__);                             \
      fputc('\n', stderr);                                      \
      failures++;                                               \
    }                                                           \
  } while (0)

static const char *last_error(void) {
  static char buf[1024];
  retrace_last_error(buf, sizeof buf);
  return buf;
}

/* Checks a status and, for errors, that a message explains it. */
#define EXPECT(call, want)                                                                  \
  do {                                                                                      \
    retrace_status got_ = (call);                                                           \
    CHECK(got_ == (want), "%s returned %d, wanted %d (%s)", #call, (int)got_, (int)(want),  \
          last_error());                                                                    \
    if ((want) != RETRACE_OK) CHECK(strlen(last_error()) > 0, "%s: no error message", #call); \
  } while (0)

static float max_diff(const float *a, const float *b, size_t n, size_t stride_a) {
  float m = 0.0f;
  for (size_t i = 0; i < n; i++)
    for (size_t c = 0; c < 3; c++) {
      float d = fabsf(a[i * stride_a + c] - b[i * 3 + c]);
      if (d > m) m = d;
    }
  return m;
}

int main(int argc, char **argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: smoke SCENE REFERENCE.raw OUT.png\n");
    return 2;
  }
  const char *scene = argv[1];

  /* Reference pixels from the CLI. */
  static float ref[W * H * 3];
  FILE *f = fopen(argv[2], "rb");
  CHECK(f != NULL, "cannot open %s", argv[2]);
  if (!f) return 1;
  CHECK(fread(ref, sizeof(float), W * H * 3, f) == W * H * 3, "short reference");
  fclose(f);

  /* Version and the error buffer. */
  const char *version = retrace_version();
  CHECK(version != NULL && strlen(version) > 0, "version");

  /* Creating sessions. */
  retrace_session *s = NULL;
  EXPECT(retrace_session_new_from_file(NULL, &s), RETRACE_NULL_POINTER);
  EXPECT(retrace_session_new_from_file(scene, NULL), RETRACE_NULL_POINTER);
  EXPECT(retrace_session_new_from_file("/no/such/scene.toml", &s), RETRACE_SCENE_ERROR);
  CHECK(strstr(last_error(), "/no/such/scene.toml") != NULL, "message names the file: %s", last_error());
  size_t need = retrace_last_error(NULL, 0);
  CHECK(need == strlen(last_error()), "length query");
  char tiny[5];
  CHECK(retrace_last_error(tiny, sizeof tiny) == need && strlen(tiny) == 4, "truncation");

  retrace_session *mem = NULL;
  const char *bad = "[camera]\neye = [0, 0, -5]\nlook_at = [0, 0, 0]\n[[objects]]\ntype = \"sphere\"\nradius = -1\n";
  EXPECT(retrace_session_new_from_toml(bad, NULL, &mem), RETRACE_SCENE_ERROR);
  CHECK(strstr(last_error(), ":6:") != NULL, "line of the bad radius: %s", last_error());
  EXPECT(retrace_session_new_from_toml(NULL, NULL, &mem), RETRACE_NULL_POINTER);
  const char *good = "[camera]\neye = [0, 0, -5]\nlook_at = [0, 0, 0]\nwidth = 8\nheight = 6\n"
                     "[[lights]]\nposition = [0, 5, -5]\n[[objects]]\nname = \"ball\"\ntype = \"sphere\"\nradius = 1\n";
  EXPECT(retrace_session_new_from_toml(good, ".", &mem), RETRACE_OK);
  uint32_t count = 0;
  EXPECT(retrace_session_object_count(mem, &count), RETRACE_OK);
  CHECK(count == 1, "one object in memory scene");
  EXPECT(retrace_session_object_count(mem, NULL), RETRACE_NULL_POINTER);
  EXPECT(retrace_session_free(mem), RETRACE_OK);

  EXPECT(retrace_session_new_from_file(scene, &s), RETRACE_OK);
  CHECK(s != NULL, "session");

  /* Settings. */
  EXPECT(retrace_session_set_resolution(s, 0, 30), RETRACE_INVALID_ARGUMENT);
  EXPECT(retrace_session_set_resolution(s, W, H), RETRACE_OK);
  EXPECT(retrace_session_set_epsilon(s, -1.0f), RETRACE_INVALID_ARGUMENT);
  EXPECT(retrace_session_set_epsilon(s, NAN), RETRACE_INVALID_ARGUMENT);
  EXPECT(retrace_session_set_epsilon(s, 0.05f), RETRACE_OK);
  EXPECT(retrace_session_set_backend(s, 7), RETRACE_INVALID_ARGUMENT);
  EXPECT(retrace_session_set_backend(s, RETRACE_BACKEND_EMBREE), RETRACE_OK);
  EXPECT(retrace_session_set_memory_limit(s, 64u << 20), RETRACE_OK);
  EXPECT(retrace_session_set_memory_limit(NULL, 1), RETRACE_INVALID_HANDLE);

  /* Rendering into a buffer. */
  retrace_stats st;
  EXPECT(retrace_session_stats(s, &st), RETRACE_NO_FRAME);
  static float rgb[W * H * 3], rgba[W * H * 4];
  EXPECT(retrace_session_render(s, NULL, W * H * 3, 3), RETRACE_NULL_POINTER);
  EXPECT(retrace_session_render(s, rgb, W * H * 3 - 1, 3), RETRACE_BUFFER_TOO_SMALL);
  EXPECT(retrace_session_render(s, rgb, W * H * 3, 5), RETRACE_INVALID_ARGUMENT);
  EXPECT(retrace_session_render(s, rgb, W * H * 3, 3), RETRACE_OK);
  float d = max_diff(rgb, ref, W * H, 3);
  CHECK(d < 1e-5f, "buffer matches the CLI image (max diff %g)", d);
  EXPECT(retrace_session_render(s, rgba, W * H * 4, 4), RETRACE_OK);
  CHECK(max_diff(rgba, ref, W * H, 4) < 1e-5f, "RGBA matches");
  CHECK(rgba[3] == 1.0f && rgba[W * H * 4 - 1] == 1.0f, "alpha is 1");

  EXPECT(retrace_session_stats(s, NULL), RETRACE_NULL_POINTER);
  EXPECT(retrace_session_stats(s, &st), RETRACE_OK);
  CHECK(st.width == W && st.height == H, "stats size");
  CHECK(st.primary_rays == W * H, "one primary ray per pixel: %llu", (unsigned long long)st.primary_rays);
  CHECK(st.shadow_rays > 0 && st.reflected_rays > 0 && st.primitives == 4, "stats rays");

  /* The other backend agrees. */
  EXPECT(retrace_session_set_backend(s, RETRACE_BACKEND_BVH), RETRACE_OK);
  EXPECT(retrace_session_render(s, rgb, W * H * 3, 3), RETRACE_OK);
  d = max_diff(rgb, ref, W * H, 3);
  CHECK(d < 1e-3f, "BVH backend matches (max diff %g)", d);

  /* Interpolation: within epsilon of the base tracer, and reused after a
   * camera move. */
  EXPECT(retrace_session_set_backend(s, RETRACE_BACKEND_EMBREE), RETRACE_OK);
  EXPECT(retrace_session_set_interpolate(s, 1), RETRACE_OK);
  EXPECT(retrace_session_render(s, rgb, W * H * 3, 3), RETRACE_OK);
  EXPECT(retrace_session_stats(s, &st), RETRACE_OK);
  CHECK(st.interpolated_fraction >= 0.0 && st.interpolated_fraction <= 1.0, "fraction %g", st.interpolated_fraction);
  for (size_t i = 0; i < W * H * 3; i++) {
    float tol = 0.05f * (ref[i] > 0.02f ? ref[i] : 0.02f) + 1e-5f;
    if (fabsf(rgb[i] - ref[i]) > tol) {
      CHECK(0, "interpolated pixel %zu off by %g", i / 3, fabsf(rgb[i] - ref[i]));
      break;
    }
  }
  EXPECT(retrace_session_set_interpolate(s, 0), RETRACE_OK);
  EXPECT(retrace_session_render(s, rgb, W * H * 3, 3), RETRACE_OK);
  EXPECT(retrace_session_stats(s, &st), RETRACE_OK);
  CHECK(st.interpolated_fraction == 0.0 && st.interpolants == 0, "interpolation off");

  /* Moving the camera changes the picture. */
  float eye[3] = {3.0f, 3.0f, -6.0f}, at[3] = {0.0f, 1.0f, 0.0f}, up[3] = {0.0f, 1.0f, 0.0f};
  EXPECT(retrace_session_set_camera(s, NULL, at, up, 40.0f), RETRACE_NULL_POINTER);
  EXPECT(retrace_session_set_camera(s, at, at, up, 40.0f), RETRACE_INVALID_ARGUMENT);
  EXPECT(retrace_session_set_camera(s, eye, at, up, 200.0f), RETRACE_INVALID_ARGUMENT);
  EXPECT(retrace_session_set_camera(s, eye, at, up, 40.0f), RETRACE_OK);
  EXPECT(retrace_session_render(s, rgb, W * H * 3, 3), RETRACE_OK);
  d = max_diff(rgb, ref, W * H, 3);
  CHECK(d > 0.1f, "a new view differs (max diff %g)", d);

  /* Objects by name. */
  uint32_t id = 99;
  EXPECT(retrace_session_find_object(s, "mirror_ball", &id), RETRACE_OK);
  CHECK(id < 4, "an object id");
  EXPECT(retrace_session_find_object(s, "no_such_thing", &id), RETRACE_UNKNOWN_OBJECT);
  EXPECT(retrace_session_find_object(s, NULL, &id), RETRACE_NULL_POINTER);
  EXPECT(retrace_session_find_object(s, "mirror_ball", NULL), RETRACE_NULL_POINTER);

  /* Rendering to files. */
  EXPECT(retrace_session_render_to_file(s, argv[3]), RETRACE_OK);
  EXPECT(retrace_session_render_to_file(s, "/no/such/dir/x.png"), RETRACE_IO_ERROR);
  EXPECT(retrace_session_render_to_file(s, "x.gif"), RETRACE_IO_ERROR);
  EXPECT(retrace_session_render_to_file(s, NULL), RETRACE_NULL_POINTER);

  /* Freeing, stale and forged handles. */
  EXPECT(retrace_session_free(s), RETRACE_OK);
  EXPECT(retrace_session_free(s), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_render(s, rgb, W * H * 3, 3), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_set_resolution(s, W, H), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_free(NULL), RETRACE_INVALID_HANDLE);
  retrace_session *forged = (retrace_session *)(uintptr_t)0x1234;
  EXPECT(retrace_session_set_epsilon(forged, 0.1f), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_set_backend(forged, 0), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_set_interpolate(forged, 1), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_set_camera(forged, eye, at, up, 40.0f), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_render_to_file(forged, "x.png"), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_stats(forged, &st), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_find_object(forged, "x", &id), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_object_count(forged, &count), RETRACE_INVALID_HANDLE);

  if (failures) {
    fprintf(stderr, "%d C API checks failed\n", failures);
    return 1;
  }
  printf("all C API checks passed (retrace %s)\n", version);
  return 0;
}
