#include "retrace/ffi/oiio_bridge.h"
#include "retrace/src/io/oiio.rs.h"

#include <OpenImageIO/imageio.h>

#include <stdexcept>
#include <string>

namespace retrace {

static std::runtime_error failure(const std::string &what, const std::string &path,
                                  const std::string &detail) {
  return std::runtime_error(what + " " + path + ": " +
                            (detail.empty() ? std::string("unknown OpenImageIO error") : detail));
}

void oiio_write(rust::Str path_str, uint32_t width, uint32_t height, uint32_t channels,
                rust::Slice<const float> pixels, uint32_t bits, bool half_float) {
  std::string path(path_str);
  if (pixels.size() != size_t(width) * height * channels)
    throw std::runtime_error("pixel buffer size does not match the image size");
  auto out = OIIO::ImageOutput::create(path);
  if (!out) throw failure("cannot write", path, OIIO::geterror());
  OIIO::TypeDesc format = OIIO::TypeDesc::FLOAT;
  if (half_float)
    format = OIIO::TypeDesc::HALF;
  else if (bits == 8)
    format = OIIO::TypeDesc::UINT8;
  else if (bits == 16)
    format = OIIO::TypeDesc::UINT16;
  OIIO::ImageSpec spec(int(width), int(height), int(channels), format);
  if (!out->open(path, spec)) throw failure("cannot open", path, out->geterror());
  if (!out->write_image(OIIO::TypeDesc::FLOAT, pixels.data()))
    throw failure("cannot write", path, out->geterror());
  if (!out->close()) throw failure("cannot close", path, out->geterror());
}

ImageData oiio_read(rust::Str path_str) {
  std::string path(path_str);
  auto in = OIIO::ImageInput::open(path);
  if (!in) throw failure("cannot read", path, OIIO::geterror());
  const OIIO::ImageSpec &spec = in->spec();
  ImageData img;
  img.width = uint32_t(spec.width);
  img.height = uint32_t(spec.height);
  img.channels = uint32_t(spec.nchannels);
  img.integer = !spec.format.is_floating_point();
  size_t n = size_t(spec.width) * spec.height * spec.nchannels;
  img.pixels.reserve(n);
  for (size_t i = 0; i < n; i++) img.pixels.push_back(0.0f);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, img.pixels.data()))
    throw failure("cannot decode", path, in->geterror());
  in->close();
  return img;
}

}  // namespace retrace
