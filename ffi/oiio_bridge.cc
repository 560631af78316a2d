#include "retrace/ffi/oiio_bridge.h"
#include "retrace/src/io/oiio.rs.h"
#include "retrace/ffi/oiio_plugin.h"

#include <dlfcn.h>

#include <mutex>
#include <stdexcept>
#include <string>

namespace retrace {

namespace {

// The plugin's entry points (ffi/oiio_plugin.cc), loaded once.
struct Plugin {
  decltype(&retrace_oiio_write_v2) write;
  decltype(&retrace_oiio_read_v2) read;
  decltype(&retrace_oiio_free) free;
};

const Plugin &plugin(rust::Str at) {
  static std::mutex lock;
  static Plugin loaded{};
  std::lock_guard<std::mutex> guard(lock);
  if (loaded.write) return loaded;
  std::string path(at);
  void *h = dlopen(path.c_str(), RTLD_LAZY | RTLD_LOCAL);
  if (!h) {
    const char *e = dlerror();
    throw std::runtime_error("cannot load the OpenImageIO plugin " + path + " (" +
                             (e ? e : "unknown error") +
                             "); set RETRACE_OIIO_PLUGIN to its path, or build with "
                             "--no-default-features for the image crate");
  }
  Plugin p{};
  p.write = reinterpret_cast<decltype(p.write)>(dlsym(h, "retrace_oiio_write_v2"));
  p.read = reinterpret_cast<decltype(p.read)>(dlsym(h, "retrace_oiio_read_v2"));
  p.free = reinterpret_cast<decltype(p.free)>(dlsym(h, "retrace_oiio_free"));
  if (!p.write || !p.read || !p.free)
    throw std::runtime_error("the OpenImageIO plugin " + path + " lacks retrace's entry points");
  loaded = p;
  return loaded;
}

}  // namespace

void oiio_write(rust::Str plugin_path, rust::Str path_str, uint32_t width, uint32_t height,
                uint32_t channels, rust::Slice<const float> pixels, uint32_t bits,
                bool half_float, Window window) {
  std::string path(path_str);
  if (pixels.size() != size_t(width) * height * channels)
    throw std::runtime_error("pixel buffer size does not match the image size");
  const Plugin &p = plugin(plugin_path);
  char err[1024] = {0};
  retrace_oiio_window win{window.x, window.y, window.full_width, window.full_height};
  if (p.write(path.c_str(), width, height, channels, pixels.data(), bits, half_float ? 1 : 0, win,
              err, sizeof err))
    throw std::runtime_error(err);
}

ImageData oiio_read(rust::Str plugin_path, rust::Str path_str) {
  std::string path(path_str);
  const Plugin &p = plugin(plugin_path);
  char err[1024] = {0};
  uint32_t w = 0, h = 0, c = 0;
  int integer = 0;
  float *buf = nullptr;
  retrace_oiio_window win{0, 0, 0, 0};
  if (p.read(path.c_str(), &w, &h, &c, &integer, &buf, &win, err, sizeof err))
    throw std::runtime_error(err);
  ImageData img;
  img.width = w;
  img.height = h;
  img.channels = c;
  img.integer = integer != 0;
  img.window = Window{win.x, win.y, win.full_width, win.full_height};
  size_t n = size_t(w) * h * c;
  img.pixels.reserve(n);
  for (size_t i = 0; i < n; i++) img.pixels.push_back(buf[i]);
  p.free(buf);
  return img;
}

}  // namespace retrace
