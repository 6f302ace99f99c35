#include "bnr/io/png.hpp"

#include <cmath>
#include <string>

#include "bnr/error.hpp"
#include "bnr/io/exr.hpp"

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_WRITE_NO_STDIO
#include <stb_image_write.h>

namespace bnr::io {

std::uint8_t to_srgb8(float linear) {
    if (std::isnan(linear)) return 0;
    const double v = linear <= 0.0f ? 0.0 : (linear >= 1.0f ? 1.0 : static_cast<double>(linear));
    const double s = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
    const double q = std::floor(s * 255.0 + 0.5);
    return static_cast<std::uint8_t>(q < 0.0 ? 0.0 : (q > 255.0 ? 255.0 : q));
}

std::vector<std::uint8_t> tonemap_srgb8(const ImageF& image, float exposure_ev) {
    if (image.width < 1 || image.height < 1 || image.channels < 1 ||
        image.data.size() != image.pixel_count() * static_cast<std::size_t>(image.channels))
        throw Error(ErrorCode::InvalidArgument, "preview: empty or inconsistent image");
    if (!std::isfinite(exposure_ev) || std::fabs(exposure_ev) > 100.0f)
        throw Error(ErrorCode::InvalidArgument, "preview: exposure must be finite and within +-100 EV");
    const float scale = std::exp2(exposure_ev);
    const int out_c = image.channels >= 3 ? 3 : 1;
    std::vector<std::uint8_t> px(image.pixel_count() * static_cast<std::size_t>(out_c));
    for (std::size_t i = 0; i < image.pixel_count(); ++i)
        for (int c = 0; c < out_c; ++c)
            px[i * out_c + c] = to_srgb8(image.data[i * image.channels + c] * scale);
    return px;
}

namespace {
void append(void* context, void* data, int size) {
    auto* out = static_cast<std::string*>(context);
    out->append(static_cast<const char*>(data), static_cast<std::size_t>(size));
}
}  // namespace

void write_png(const std::string& path, int width, int height, int channels, const std::vector<std::uint8_t>& pixels) {
    if (width < 1 || height < 1 || channels < 1 || channels > 4 ||
        pixels.size() != static_cast<std::size_t>(width) * height * channels)
        throw Error(ErrorCode::InvalidArgument, path + ": PNG pixels do not match the size given");
    std::string bytes;
    if (!stbi_write_png_to_func(append, &bytes, width, height, channels, pixels.data(), width * channels))
        throw Error(ErrorCode::IoError, path + ": PNG encoding failed");
    write_file_atomic(path, bytes);
}

void write_png_preview(const std::string& path, const ImageF& image, float exposure_ev) {
    const std::vector<std::uint8_t> px = tonemap_srgb8(image, exposure_ev);
    write_png(path, image.width, image.height, image.channels >= 3 ? 3 : 1, px);
}

}  // namespace bnr::io
