// Per-pixel images (luminance, difference, MC sigma), plain and perceptual MSE, and the summary
// error_metrics(), plus the input validation shared by the analysis library.
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "bnr/analysis/metrics.hpp"
#include "bnr/error.hpp"

namespace bnr::analysis {

namespace detail {

void check_image(const ImageF& img, const char* name, int channels) {
    if (img.width <= 0 || img.height <= 0 || img.channels <= 0 || img.data.empty()) {
        throw Error(ErrorCode::InvalidInput, std::string(name) + ": image is empty (" +
                                                 std::to_string(img.width) + "x" + std::to_string(img.height) +
                                                 "x" + std::to_string(img.channels) + ")");
    }
    const std::size_t expect = img.pixel_count() * static_cast<std::size_t>(img.channels);
    if (img.data.size() != expect) {
        throw Error(ErrorCode::InvalidInput, std::string(name) + ": data holds " +
                                                 std::to_string(img.data.size()) + " values, " +
                                                 std::to_string(img.width) + "x" + std::to_string(img.height) +
                                                 "x" + std::to_string(img.channels) + " needs " +
                                                 std::to_string(expect));
    }
    if (channels > 0 && img.channels != channels) {
        throw Error(ErrorCode::InvalidInput, std::string(name) + ": expected " + std::to_string(channels) +
                                                 " channel(s), got " + std::to_string(img.channels));
    }
    if (channels < 0 && img.channels < -channels) {
        throw Error(ErrorCode::InvalidInput, std::string(name) + ": expected at least " +
                                                 std::to_string(-channels) + " channels, got " +
                                                 std::to_string(img.channels));
    }
}

void check_finite(const ImageF& img, const char* name) {
    const std::size_t c = static_cast<std::size_t>(img.channels);
    for (std::size_t i = 0; i < img.data.size(); ++i) {
        if (!std::isfinite(img.data[i])) {
            const std::size_t p = i / c;
            throw Error(ErrorCode::InvalidInput,
                        std::string(name) + ": non-finite value " + std::to_string(img.data[i]) + " at pixel (" +
                            std::to_string(p % static_cast<std::size_t>(img.width)) + ", " +
                            std::to_string(p / static_cast<std::size_t>(img.width)) + ") channel " +
                            std::to_string(i % c));
        }
    }
}

void check_same_size(const ImageF& a, const char* name_a, const ImageF& b, const char* name_b) {
    if (a.width != b.width || a.height != b.height) {
        throw Error(ErrorCode::InvalidInput, std::string("size mismatch: ") + name_a + " is " +
                                                 std::to_string(a.width) + "x" + std::to_string(a.height) +
                                                 ", " + name_b + " is " + std::to_string(b.width) + "x" +
                                                 std::to_string(b.height));
    }
}

}  // namespace detail

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Mean of v^2 over the pixels where mask (if given) is > 0.5; count returned through n.
double masked_mean_square(const ImageF& img1ch, const ImageF* region, std::size_t& n) {
    double sum = 0.0;
    n = 0;
    for (std::size_t i = 0; i < img1ch.data.size(); ++i) {
        if (region && !(region->data[i] > 0.5f)) continue;
        const double v = img1ch.data[i];
        sum += v * v;
        ++n;
    }
    return n > 0 ? sum / static_cast<double>(n) : kNaN;
}

}  // namespace

ImageF luminance(const ImageF& rgb) {
    detail::check_image(rgb, "luminance input", -3);
    detail::check_finite(rgb, "luminance input");
    ImageF out(rgb.width, rgb.height, 1);
    const std::size_t c = static_cast<std::size_t>(rgb.channels);
    for (std::size_t p = 0; p < out.data.size(); ++p) {
        const float* px = rgb.data.data() + p * c;
        out.data[p] = static_cast<float>(kLumaR * px[0] + kLumaG * px[1] + kLumaB * px[2]);
    }
    return out;
}

ImageF difference(const ImageF& a, const ImageF& b) {
    detail::check_image(a, "difference a", 0);
    detail::check_image(b, "difference b", 0);
    detail::check_same_size(a, "a", b, "b");
    if (a.channels != b.channels) {
        throw Error(ErrorCode::InvalidInput, "difference: channel count mismatch (" + std::to_string(a.channels) +
                                                 " vs " + std::to_string(b.channels) + ")");
    }
    detail::check_finite(a, "difference a");
    detail::check_finite(b, "difference b");
    ImageF out(a.width, a.height, a.channels);
    for (std::size_t i = 0; i < a.data.size(); ++i) {
        out.data[i] = static_cast<float>(static_cast<double>(a.data[i]) - static_cast<double>(b.data[i]));
    }
    return out;
}

double mean_square(const ImageF& img1ch) {
    detail::check_image(img1ch, "mean_square input", 1);
    detail::check_finite(img1ch, "mean_square input");
    std::size_t n = 0;
    return masked_mean_square(img1ch, nullptr, n);
}

double pmse(const ImageF& err1ch, double sigma) {
    detail::check_image(err1ch, "pmse input", 1);
    return mean_square(gaussian_blur(err1ch, sigma));
}

ImageF mc_sigma_luminance(const ImageF& ref_mean, const ImageF& ref_m2, double n) {
    detail::check_image(ref_mean, "mc_sigma_luminance mean", -3);
    detail::check_image(ref_m2, "mc_sigma_luminance m2", -3);
    detail::check_same_size(ref_mean, "mean", ref_m2, "m2");
    detail::check_finite(ref_mean, "mc_sigma_luminance mean");
    detail::check_finite(ref_m2, "mc_sigma_luminance m2");
    if (!std::isfinite(n) || n <= 0.0) {
        throw Error(ErrorCode::InvalidArgument,
                    "mc_sigma_luminance: sample count must be finite and > 0, got " + std::to_string(n));
    }
    const double lc[3] = {kLumaR, kLumaG, kLumaB};
    const std::size_t cm = static_cast<std::size_t>(ref_mean.channels);
    const std::size_t c2 = static_cast<std::size_t>(ref_m2.channels);
    ImageF out(ref_mean.width, ref_mean.height, 1);
    for (std::size_t p = 0; p < out.data.size(); ++p) {
        double s = 0.0;
        for (std::size_t c = 0; c < 3; ++c) {
            const double m = ref_mean.data[p * cm + c];
            const double var = static_cast<double>(ref_m2.data[p * c2 + c]) - m * m;
            s += lc[c] * std::sqrt((var > 0.0 ? var : 0.0) / n);
        }
        out.data[p] = static_cast<float>(s);
    }
    return out;
}

ErrorMetrics error_metrics(const ImageF& image, const ImageF& reference, const ImageF* region) {
    const ImageF e = luminance_error(image, reference);  // checks sizes and channel counts
    if (region) {
        detail::check_image(*region, "error_metrics region", 1);
        detail::check_same_size(image, "image", *region, "region");
        detail::check_finite(*region, "error_metrics region");
    }

    ErrorMetrics m;
    m.mse = masked_mean_square(e, region, m.pixels);
    std::size_t n = 0;
    m.pmse_s1 = masked_mean_square(gaussian_blur(e, 1.0), region, n);
    m.pmse_s1_48 = masked_mean_square(gaussian_blur(e, 1.48), region, n);
    m.pmse_s2 = masked_mean_square(gaussian_blur(e, 2.0), region, n);

    const TilePower tp = tile_power(e, 64);
    const BandPower b010 = band_power(tp, 0.10);
    const BandPower b025 = band_power(tp, 0.25);
    const double total = b025.below + b025.above;
    m.lf_010 = total > 0.0 ? b010.below / total : kNaN;
    m.lf_025 = total > 0.0 ? b025.below / total : kNaN;
    m.hf_lf_db = (b025.below > 0.0 && b025.above > 0.0) ? 10.0 * std::log10(b025.above / b025.below) : kNaN;
    return m;
}

}  // namespace bnr::analysis
