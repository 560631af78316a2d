// The OpenImageIO calls retrace makes, built by build.rs into a shared
// library of its own (libretrace_oiio.so, linked against OpenImageIO) that
// the bridge (oiio_bridge.cc) loads at the first image read or write: the
// 260 libraries OpenImageIO pulls in then cost nothing to a command that
// reads and writes no image (`retrace --help` took 0.43 s and 134 MB).
// A plain C interface, so that no C++ exception or type crosses dlopen.
#include "oiio_plugin.h"

#include <OpenImageIO/imageio.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>

namespace {

// Copies a message into err (NUL-terminated, truncated) and returns 1.
int fail(char *err, size_t err_len, const std::string &what, const char *path,
         const std::string &detail) {
  std::string m = what + " " + path + ": " +
                  (detail.empty() ? std::string("unknown OpenImageIO error") : detail);
  if (err_len > 0) {
    size_t n = m.size() < err_len - 1 ? m.size() : err_len - 1;
    std::memcpy(err, m.data(), n);
    err[n] = '\0';
  }
  return 1;
}

}  // namespace

extern "C" {

int retrace_oiio_write_v2(const char *path, uint32_t w, uint32_t h, uint32_t c,
                          const float *pixels, uint32_t bits, int half,
                          struct retrace_oiio_window window, char *err, size_t err_len) {
  try {
    auto out = OIIO::ImageOutput::create(path);
    if (!out) return fail(err, err_len, "cannot write", path, OIIO::geterror());
    OIIO::TypeDesc format = OIIO::TypeDesc::FLOAT;
    if (half)
      format = OIIO::TypeDesc::HALF;
    else if (bits == 8)
      format = OIIO::TypeDesc::UINT8;
    else if (bits == 16)
      format = OIIO::TypeDesc::UINT16;
    OIIO::ImageSpec spec(int(w), int(h), int(c), format);
    if (window.full_width > 0) {
      spec.x = window.x;
      spec.y = window.y;
      spec.full_x = 0;
      spec.full_y = 0;
      spec.full_width = int(window.full_width);
      spec.full_height = int(window.full_height);
    }
    if (!out->open(path, spec)) return fail(err, err_len, "cannot open", path, out->geterror());
    if (!out->write_image(OIIO::TypeDesc::FLOAT, pixels))
      return fail(err, err_len, "cannot write", path, out->geterror());
    if (!out->close()) return fail(err, err_len, "cannot close", path, out->geterror());
    return 0;
  } catch (const std::exception &e) {
    return fail(err, err_len, "cannot write", path, e.what());
  } catch (...) {
    return fail(err, err_len, "cannot write", path, "");
  }
}

int retrace_oiio_read_v2(const char *path, uint32_t *w, uint32_t *h, uint32_t *c, int *integer,
                         float **pixels, struct retrace_oiio_window *window, char *err,
                         size_t err_len) {
  try {
    auto in = OIIO::ImageInput::open(path);
    if (!in) return fail(err, err_len, "cannot read", path, OIIO::geterror());
    const OIIO::ImageSpec &spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
      return fail(err, err_len, "cannot read", path, "empty image");
    size_t n = size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels);
    float *buf = static_cast<float *>(std::calloc(n, sizeof(float)));
    if (!buf) return fail(err, err_len, "cannot read", path, "out of memory");
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, buf)) {
      std::free(buf);
      return fail(err, err_len, "cannot decode", path, in->geterror());
    }
    in->close();
    *w = uint32_t(spec.width);
    *h = uint32_t(spec.height);
    *c = uint32_t(spec.nchannels);
    *integer = !spec.format.is_floating_point();
    *pixels = buf;
    bool whole = spec.x == spec.full_x && spec.y == spec.full_y && spec.width == spec.full_width &&
                 spec.height == spec.full_height;
    *window = retrace_oiio_window{0, 0, 0, 0};
    if (!whole && spec.full_width > 0 && spec.full_height > 0)
      *window = retrace_oiio_window{spec.x - spec.full_x, spec.y - spec.full_y,
                                    uint32_t(spec.full_width), uint32_t(spec.full_height)};
    return 0;
  } catch (const std::exception &e) {
    return fail(err, err_len, "cannot read", path, e.what());
  } catch (...) {
    return fail(err, err_len, "cannot read", path, "");
  }
}

void retrace_oiio_free(float *pixels) { std::free(pixels); }
}
