// Statistics of an image itself (mean luminance, negative pixels) and the region outside the
// emitters (Chebyshev distance to pixels with emission).
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "bnr/analysis/metrics.hpp"
#include "bnr/error.hpp"

namespace bnr::analysis {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void check_luminance_channels(const ImageF& img, const char* what) {
    if (img.channels == 2) {
        throw Error(ErrorCode::InvalidInput,
                    std::string(what) + ": needs 1 (luminance) or >= 3 (RGB...) channels, got 2");
    }
}

// 1-D dilation of a 0/1 row (stride apart) by `radius`: out[i] = 1 if any in[j], |i - j| <= radius.
void dilate_line(const std::vector<unsigned char>& in, std::vector<unsigned char>& out, std::size_t start,
                 std::size_t stride, int count, int radius) {
    // Distance to the last emitting index seen, forwards then backwards.
    int last = -1;
    for (int i = 0; i < count; ++i) {
        const std::size_t k = start + static_cast<std::size_t>(i) * stride;
        if (in[k]) last = i;
        out[k] = (last >= 0 && i - last <= radius) ? 1 : 0;
    }
    last = -1;
    for (int i = count - 1; i >= 0; --i) {
        const std::size_t k = start + static_cast<std::size_t>(i) * stride;
        if (in[k]) last = i;
        if (last >= 0 && last - i <= radius) out[k] = 1;
    }
}

}  // namespace

ImageStats image_stats(const ImageF& image, const ImageF* region) {
    detail::check_image(image, "image_stats image", 0);
    check_luminance_channels(image, "image_stats image");
    detail::check_finite(image, "image_stats image");
    if (region) {
        detail::check_image(*region, "image_stats region", 1);
        detail::check_same_size(image, "image", *region, "region");
        detail::check_finite(*region, "image_stats region");
    }
    const std::size_t c = static_cast<std::size_t>(image.channels);
    double sum = 0.0;
    std::size_t negative = 0, n = 0;
    for (std::size_t p = 0; p < image.pixel_count(); ++p) {
        if (region && !(region->data[p] > 0.5f)) continue;
        const float* px = image.data.data() + p * c;
        if (c == 1) {
            sum += static_cast<double>(px[0]);
            negative += px[0] < 0.0f ? 1 : 0;
        } else {
            sum += kLumaR * static_cast<double>(px[0]) + kLumaG * static_cast<double>(px[1]) +
                   kLumaB * static_cast<double>(px[2]);
            negative += (px[0] < 0.0f || px[1] < 0.0f || px[2] < 0.0f) ? 1 : 0;
        }
        ++n;
    }
    ImageStats s;
    s.pixels = n;
    s.mean_luminance = n > 0 ? sum / static_cast<double>(n) : kNaN;
    s.negative_fraction = n > 0 ? static_cast<double>(negative) / static_cast<double>(n) : kNaN;
    return s;
}

ImageStats average_stats(const std::vector<ImageStats>& stats) {
    if (stats.empty()) throw Error(ErrorCode::InvalidArgument, "average_stats: no image statistics");
    ImageStats a;
    for (const ImageStats& s : stats) {
        a.mean_luminance += s.mean_luminance;
        a.negative_fraction += s.negative_fraction;
    }
    const double k = static_cast<double>(stats.size());
    a.mean_luminance /= k;
    a.negative_fraction /= k;
    a.pixels = stats.front().pixels;
    return a;
}

ImageF outside_emitters_mask(const ImageF& emission, int radius) {
    if (radius < 0) {
        throw Error(ErrorCode::InvalidArgument,
                    "outside_emitters_mask: radius must be >= 0, got " + std::to_string(radius));
    }
    detail::check_image(emission, "outside_emitters_mask emission", 0);
    check_luminance_channels(emission, "outside_emitters_mask emission");
    detail::check_finite(emission, "outside_emitters_mask emission");
    const std::size_t c = static_cast<std::size_t>(emission.channels);
    const std::size_t count = emission.pixel_count();
    std::vector<unsigned char> lit(count), rows(count), near(count);
    for (std::size_t p = 0; p < count; ++p) {
        const float* px = emission.data.data() + p * c;
        const double y = c == 1 ? static_cast<double>(px[0])
                                : kLumaR * static_cast<double>(px[0]) + kLumaG * static_cast<double>(px[1]) +
                                      kLumaB * static_cast<double>(px[2]);
        lit[p] = y > 0.0 ? 1 : 0;
    }
    // The Chebyshev ball is a square: dilate the rows, then the columns.
    const std::size_t w = static_cast<std::size_t>(emission.width);
    for (int y = 0; y < emission.height; ++y)
        dilate_line(lit, rows, static_cast<std::size_t>(y) * w, 1, emission.width, radius);
    for (int x = 0; x < emission.width; ++x)
        dilate_line(rows, near, static_cast<std::size_t>(x), w, emission.height, radius);
    ImageF out(emission.width, emission.height, 1);
    for (std::size_t p = 0; p < count; ++p) out.data[p] = near[p] ? 0.0f : 1.0f;
    return out;
}

}  // namespace bnr::analysis
