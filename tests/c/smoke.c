/* The C API from C: renders the three-sphere scene into a buffer, checks it
 * against the CLI's image, moves the camera, and exercises every error path.
 * Usage: smoke SCENE.toml REFERENCE.raw OUT.png (REFERENCE: 40x30 RGB floats). */
#include "retrace.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The backend the checks run on: Embree where the library has it. */
#ifdef RETRACE_NO_EMBREE
#define MAIN_BACKEND RETRACE_BACKEND_BVH
#else
#define MAIN_BACKEND RETRACE_BACKEND_EMBREE
#endif

#define W 40
#define H 30
#define BW 160
#define BH 120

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

/* Pixels of an interpolated frame over |L - L_base| <= 0.05 max(L_base, 0.02). */
static size_t over_bound(const float *a, const float *base, size_t n) {
  size_t over = 0;
  for (size_t i = 0; i < n * 3; i++) {
    float tol = 0.05f * (base[i] > 0.02f ? base[i] : 0.02f) * 1.001f + 1e-5f;
    if (fabsf(a[i] - base[i]) > tol) over++;
  }
  return over;
}

/* An editable session: every edit call, success and error, against fresh
 * renders of the edited scene. */
static void edits(const char *scene) {
  const char *toml =
      "[camera]\neye = [0, 2, -6]\nlook_at = [0, 0.5, 0]\nwidth = 64\nheight = 48\n"
      "[[lights]]\nname = \"key\"\nposition = [-3, 6, -4]\n"
      "[materials.red]\ndiffuse = [0.7, 0.1, 0.1]\n"
      "[[objects]]\nname = \"floor\"\ntype = \"box\"\nmin = [-4, -0.2, -4]\nmax = [4, 0, 4]\n"
      "[[objects]]\nname = \"ball\"\nmaterial = \"red\"\ntype = \"sphere\"\ncenter = [0, 0.8, 0]\nradius = 0.8\n";
  const char *without_ball =
      "[camera]\neye = [0, 2, -6]\nlook_at = [0, 0.5, 0]\nwidth = 64\nheight = 48\n"
      "[[lights]]\nname = \"key\"\nposition = [-3, 6, -4]\n"
      "[[objects]]\nname = \"floor\"\ntype = \"box\"\nmin = [-4, -0.2, -4]\nmax = [4, 0, 4]\n";
  enum { N = 64 * 48 * 3 };
  static float a[N], b[N], want[N];
  retrace_session *s = NULL, *fresh = NULL;
  EXPECT(retrace_session_new_from_toml(toml, ".", &s), RETRACE_OK);
  EXPECT(retrace_session_set_editable(s, 1), RETRACE_OK);
  EXPECT(retrace_session_set_interpolate(s, 1), RETRACE_OK);
  EXPECT(retrace_session_render(s, a, N, 3), RETRACE_OK);

  /* Delete by name: the next frame equals a fresh render of the scene
   * without the ball, within epsilon where interpolated. */
  retrace_edit_stats es;
  memset(&es, 0, sizeof es);
  EXPECT(retrace_session_delete(s, "ball", &es), RETRACE_OK);
  CHECK(es.pixels_to_redo > 0 && es.pixels_to_redo < 64 * 48, "a deletion redoes part of the frame (%llu)",
        (unsigned long long)es.pixels_to_redo);
  /* Marking took time; a deletion carries no interpolant over to a light. */
  CHECK(es.update_seconds > 0.0 && es.update_seconds < 60.0, "the marking is timed (%g s)", es.update_seconds);
  EXPECT(retrace_session_render(s, b, N, 3), RETRACE_OK);
  EXPECT(retrace_session_new_from_toml(without_ball, ".", &fresh), RETRACE_OK);
  EXPECT(retrace_session_render(fresh, want, N, 3), RETRACE_OK);
  CHECK(over_bound(b, want, 64 * 48) == 0, "after a delete the frame matches a fresh render");
  EXPECT(retrace_session_free(fresh), RETRACE_OK);

  /* Failed edits leave the session as it was. */
  uint32_t count = 0;
  EXPECT(retrace_session_delete(s, "ball", NULL), RETRACE_UNKNOWN_OBJECT);
  EXPECT(retrace_session_delete(s, NULL, NULL), RETRACE_NULL_POINTER);
  EXPECT(retrace_session_insert(s, "[[objects]]\ntype = \"sphere\"\nradius = -1\n", NULL), RETRACE_SCENE_ERROR);
  CHECK(strstr(last_error(), ":3:") != NULL, "the line of the bad radius: %s", last_error());
  EXPECT(retrace_session_insert(s, "[[objects]]\nname = \"floor\"\ntype = \"sphere\"\nradius = 1\n", NULL),
         RETRACE_INVALID_ARGUMENT);
  EXPECT(retrace_session_insert(s, NULL, NULL), RETRACE_NULL_POINTER);
  EXPECT(retrace_session_object_count(s, &count), RETRACE_OK);
  CHECK(count == 1, "failed inserts added nothing (%u)", count);
  float nan3[3] = {NAN, 0.0f, 0.0f}, t[3] = {0.5f, 0.0f, 0.0f}, rot[3] = {0.0f, 30.0f, 0.0f};
  EXPECT(retrace_session_move(s, "floor", nan3, NULL, 1.0f, NULL), RETRACE_INVALID_ARGUMENT);
  EXPECT(retrace_session_move(s, "floor", t, rot, 0.0f, NULL), RETRACE_INVALID_ARGUMENT);
  EXPECT(retrace_session_move(s, "nothing", t, rot, 1.0f, NULL), RETRACE_UNKNOWN_OBJECT);
  retrace_material m;
  memset(&m, 0, sizeof m);
  EXPECT(retrace_session_set_material(s, "floor", &m, NULL), RETRACE_INVALID_ARGUMENT);
  m.set = RETRACE_MATERIAL_DIFFUSE | RETRACE_MATERIAL_REFLECT;
  m.diffuse[0] = m.diffuse[1] = m.diffuse[2] = 0.9f;
  m.reflect[0] = m.reflect[1] = m.reflect[2] = 0.5f;
  EXPECT(retrace_session_set_material(s, "floor", &m, NULL), RETRACE_INVALID_ARGUMENT);
  EXPECT(retrace_session_set_material(s, "floor", NULL, NULL), RETRACE_NULL_POINTER);
  retrace_light l;
  memset(&l, 0, sizeof l);
  l.set = RETRACE_LIGHT_INTENSITY;
  l.intensity = -1.0f;
  EXPECT(retrace_session_set_light(s, "key", &l, NULL), RETRACE_INVALID_ARGUMENT);
  l.intensity = 0.5f;
  EXPECT(retrace_session_set_light(s, "sun", &l, NULL), RETRACE_UNKNOWN_OBJECT);
  EXPECT(retrace_session_move_camera(s, NAN, 0.0f, 0.0f, NULL), RETRACE_INVALID_ARGUMENT);
  EXPECT(retrace_session_apply_edits(s, "[[steps]]\ndelete = \"nothing\"\n", NULL), RETRACE_SCENE_ERROR);
  EXPECT(retrace_session_apply_edits(s, "[[steps]]\ndelete = [\n", NULL), RETRACE_SCENE_ERROR);
  /* Nothing changed: the frame is still the fresh render's. */
  EXPECT(retrace_session_render(s, b, N, 3), RETRACE_OK);
  CHECK(over_bound(b, want, 64 * 48) == 0, "failed edits changed nothing");

  /* Every kind of edit succeeds; ids are stable and never reused. */
  EXPECT(retrace_session_insert(s, "[materials.blue]\ndiffuse = [0.1, 0.2, 0.7]\n"
                                   "[[objects]]\nname = \"cube\"\nmaterial = \"blue\"\ntype = \"box\"\n"
                                   "center = [0, 0.5, 0]\nsize = [1, 1, 1]\n", &es),
         RETRACE_OK);
  retrace_object_id cube = 0, again = 0;
  EXPECT(retrace_session_object_id(s, "cube", &cube), RETRACE_OK);
  EXPECT(retrace_session_object_id(s, "nothing", &again), RETRACE_UNKNOWN_OBJECT);
  EXPECT(retrace_session_object_id(s, "cube", NULL), RETRACE_NULL_POINTER);
  EXPECT(retrace_session_move_id(s, cube, t, rot, 1.2f, &es), RETRACE_OK);
  m.set = RETRACE_MATERIAL_DIFFUSE;
  m.diffuse[0] = 0.6f;
  m.diffuse[1] = m.diffuse[2] = 0.3f;
  EXPECT(retrace_session_set_material_id(s, cube, &m, &es), RETRACE_OK);
  EXPECT(retrace_session_set_material(s, "floor", &m, &es), RETRACE_OK);
  l.set = RETRACE_LIGHT_INTENSITY | RETRACE_LIGHT_COLOR;
  l.color[0] = 1.0f, l.color[1] = 0.9f, l.color[2] = 0.8f;
  EXPECT(retrace_session_set_light(s, "key", &l, &es), RETRACE_OK);
  EXPECT(retrace_session_render(s, b, N, 3), RETRACE_OK);
  EXPECT(retrace_session_move_camera(s, 2.5f, 0.0f, 0.2f, &es), RETRACE_OK);
  EXPECT(retrace_session_apply_edits(s, "[[steps]]\nlight = { name = \"key\", position = [-2, 6, -4] }\n", &es),
         RETRACE_OK);
  EXPECT(retrace_session_render(s, b, N, 3), RETRACE_OK);
  EXPECT(retrace_session_delete_id(s, cube, &es), RETRACE_OK);
  EXPECT(retrace_session_delete_id(s, cube, &es), RETRACE_UNKNOWN_OBJECT);
  EXPECT(retrace_session_insert(s, "[[objects]]\nname = \"cube\"\ntype = \"sphere\"\nradius = 0.5\n", NULL),
         RETRACE_OK);
  EXPECT(retrace_session_object_id(s, "cube", &again), RETRACE_OK);
  CHECK(again != cube, "a new object never takes a deleted one's id");
  EXPECT(retrace_session_move_id(s, cube, t, NULL, 1.0f, NULL), RETRACE_UNKNOWN_OBJECT);
  EXPECT(retrace_session_render(s, b, N, 3), RETRACE_OK);

  /* Forged handles. */
  retrace_session *forged = (retrace_session *)(uintptr_t)0x4321;
  EXPECT(retrace_session_set_editable(forged, 1), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_delete(forged, "ball", NULL), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_delete_id(forged, cube, NULL), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_insert(forged, "[[objects]]\ntype = \"sphere\"\nradius = 1\n", NULL), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_move(forged, "floor", t, NULL, 1.0f, NULL), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_set_material(forged, "floor", &m, NULL), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_set_light(forged, "key", &l, NULL), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_move_camera(forged, 1.0f, 0.0f, 0.0f, NULL), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_apply_edits(forged, "[[steps]]\ndelete = \"ball\"\n", NULL), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_object_id(forged, "floor", &again), RETRACE_INVALID_HANDLE);
  EXPECT(retrace_session_free(s), RETRACE_OK);
  (void)scene;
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
#ifdef RETRACE_NO_EMBREE
  /* Built without Embree: asking for it fails at the first render. */
  EXPECT(retrace_session_set_backend(s, RETRACE_BACKEND_EMBREE), RETRACE_OK);
  static float probe[W * H * 3];
  EXPECT(retrace_session_render(s, probe, W * H * 3, 3), RETRACE_BACKEND_ERROR);
#endif
  EXPECT(retrace_session_set_backend(s, MAIN_BACKEND), RETRACE_OK);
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

  /* Interpolation, at a size where cells get built: within epsilon of the
   * base tracer, with a good share of pixels interpolated. */
  EXPECT(retrace_session_set_backend(s, MAIN_BACKEND), RETRACE_OK);
  EXPECT(retrace_session_set_resolution(s, BW, BH), RETRACE_OK);
  static float big_ref[BW * BH * 3], big[BW * BH * 3];
  EXPECT(retrace_session_render(s, big_ref, BW * BH * 3, 3), RETRACE_OK);
  EXPECT(retrace_session_set_interpolate(s, 1), RETRACE_OK);
  EXPECT(retrace_session_render(s, big, BW * BH * 3, 3), RETRACE_OK);
  EXPECT(retrace_session_stats(s, &st), RETRACE_OK);
  CHECK(st.interpolated_fraction > 0.2, "interpolated fraction %g", st.interpolated_fraction);
  CHECK(st.interpolants > 10 && st.interpolant_bytes > 0, "interpolants %llu", (unsigned long long)st.interpolants);
  CHECK(over_bound(big, big_ref, BW * BH) == 0, "interpolated pixels within epsilon");
  EXPECT(retrace_session_set_interpolate(s, 0), RETRACE_OK);
  EXPECT(retrace_session_set_resolution(s, W, H), RETRACE_OK);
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

  edits(scene);

  if (failures) {
    fprintf(stderr, "%d C API checks failed\n", failures);
    return 1;
  }
  printf("all C API checks passed (retrace %s)\n", version);
  return 0;
}
