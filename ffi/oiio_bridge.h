// OpenImageIO behind a cxx bridge: the few calls retrace needs, throwing
// std::runtime_error with OIIO's own message (cxx turns it into a Rust Err).
// OpenImageIO itself lives in a plugin (oiio_plugin.cc) that the first call
// loads from `plugin_path`.
#pragma once
#include "rust/cxx.h"
#include <cstdint>

namespace retrace {
struct ImageData;
struct Window;

// Writes `pixels` (width * height * channels floats, rows top to bottom).
// `bits` is the per-channel storage: 8 or 16 (integer), 16 (half, with
// `half_float`) or 32 (float). The format follows the file extension.
void oiio_write(rust::Str plugin_path, rust::Str path, uint32_t width, uint32_t height, uint32_t channels,
                rust::Slice<const float> pixels, uint32_t bits, bool half_float, Window window);

// Reads an image as floats (integer formats map to [0, 1]).
ImageData oiio_read(rust::Str plugin_path, rust::Str path);
}  // namespace retrace
