#pragma once
// A tone-mapped 8-bit sRGB preview of a linear HDR image, written as PNG.
//
// Per channel:  v = clamp(x * 2^exposure, 0, 1), then the sRGB transfer function
//   s = 12.92 v                     for v <= 0.0031308
//   s = 1.055 v^(1/2.4) - 0.055     otherwise,
// and the 8-bit value round(255 s). NaN is shown as 0 (black), +Inf as 255. Images with 1 or 2
// channels are written as grey (the first channel), 3 or more as RGB (the first three channels;
// alpha is not written). No other curve is applied: values above 1 after the exposure clip.
//
// The file is written through a temporary file in the same folder and a rename.
#include <cstdint>
#include <string>
#include <vector>

#include "bnr/image.hpp"

namespace bnr::io {

// The sRGB encoding above for one linear value (exposure already applied), 0..255.
std::uint8_t to_srgb8(float linear);

// The 8-bit preview pixels: width*height*3 (RGB) or width*height (grey), row-major.
std::vector<std::uint8_t> tonemap_srgb8(const ImageF& image, float exposure_ev = 0.0f);

// Writes the preview. Throws bnr::Error(InvalidArgument) for an empty image or a non-finite
// exposure, bnr::Error(IoError) if the file cannot be written.
void write_png_preview(const std::string& path, const ImageF& image, float exposure_ev = 0.0f);

// Writes 8-bit pixels (channels 1..4) as a PNG, atomically.
void write_png(const std::string& path, int width, int height, int channels, const std::vector<std::uint8_t>& pixels);

}  // namespace bnr::io
