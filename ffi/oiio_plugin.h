// The plain C interface of the OpenImageIO plugin (oiio_plugin.cc), shared
// by the plugin and the bridge that loads it (oiio_bridge.cc), so that both
// sides are compiled against one declaration. The _v2 names change with
// the interface: a stale plugin is refused, not misread.
#pragma once
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

// Where an image's pixels lie in its frame (EXR's data window inside its
// display window): x, y from the frame's top left; full_width 0 means the
// image is the whole frame.
struct retrace_oiio_window {
  int32_t x, y;
  uint32_t full_width, full_height;
};

// Writes w * h * c floats (rows top to bottom); bits 8 or 16 (integer), 16
// with half (half float) or 32 (float). 0 on success, else a message in err.
int retrace_oiio_write_v2(const char *path, uint32_t w, uint32_t h, uint32_t c,
                          const float *pixels, uint32_t bits, int half,
                          struct retrace_oiio_window window, char *err, size_t err_len);

// Reads an image as floats (integer formats map to [0, 1]) into a buffer
// the caller frees with retrace_oiio_free. 0 on success.
int retrace_oiio_read_v2(const char *path, uint32_t *w, uint32_t *h, uint32_t *c, int *integer,
                         float **pixels, struct retrace_oiio_window *window, char *err,
                         size_t err_len);

void retrace_oiio_free(float *pixels);

#ifdef __cplusplus
}
#endif
