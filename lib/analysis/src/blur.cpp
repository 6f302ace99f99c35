// Separable, truncated (4 sigma), normalised Gaussian blur with clamp-to-edge borders.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "bnr/analysis/metrics.hpp"
#include "bnr/error.hpp"

namespace bnr::analysis {

std::vector<double> gaussian_kernel(double sigma) {
    if (!std::isfinite(sigma) || sigma <= 0.0) {
        throw Error(ErrorCode::InvalidArgument,
                    "gaussian_kernel: sigma must be finite and > 0, got " + std::to_string(sigma));
    }
    if (sigma > 1.0e6) {
        throw Error(ErrorCode::InvalidArgument,
                    "gaussian_kernel: sigma " + std::to_string(sigma) + " is unreasonably large");
    }
    const int r = static_cast<int>(std::ceil(4.0 * sigma));
    std::vector<double> g(static_cast<std::size_t>(2 * r + 1));
    double sum = 0.0;
    for (int i = -r; i <= r; ++i) {
        const double v = std::exp(-static_cast<double>(i) * i / (2.0 * sigma * sigma));
        g[static_cast<std::size_t>(i + r)] = v;
        sum += v;
    }
    for (auto& v : g) v /= sum;
    return g;
}

double gaussian_kernel_square_sum_2d(double sigma) {
    double s = 0.0;
    for (double v : gaussian_kernel(sigma)) s += v * v;
    return s * s;
}

ImageF gaussian_blur(const ImageF& img, double sigma) {
    detail::check_image(img, "gaussian_blur input", 0);
    detail::check_finite(img, "gaussian_blur input");
    const std::vector<double> g = gaussian_kernel(sigma);
    const int r = static_cast<int>(g.size() / 2);
    const int w = img.width, h = img.height, c = img.channels;
    const std::size_t cs = static_cast<std::size_t>(c);

    // Horizontal pass into a double buffer, vertical pass into the result.
    std::vector<double> tmp(img.data.size());
    for (int y = 0; y < h; ++y) {
        const std::size_t row = static_cast<std::size_t>(y) * w;
        for (int x = 0; x < w; ++x) {
            for (int ch = 0; ch < c; ++ch) {
                double acc = 0.0;
                for (int i = -r; i <= r; ++i) {
                    const int xx = std::clamp(x + i, 0, w - 1);
                    acc += g[static_cast<std::size_t>(i + r)] * img.data[(row + xx) * cs + ch];
                }
                tmp[(row + x) * cs + ch] = acc;
            }
        }
    }
    ImageF out(w, h, c);
    std::vector<double> acc(static_cast<std::size_t>(w) * cs);
    for (int y = 0; y < h; ++y) {
        std::fill(acc.begin(), acc.end(), 0.0);
        for (int i = -r; i <= r; ++i) {
            const int yy = std::clamp(y + i, 0, h - 1);
            const double gi = g[static_cast<std::size_t>(i + r)];
            const double* src = tmp.data() + static_cast<std::size_t>(yy) * w * cs;
            for (std::size_t k = 0; k < acc.size(); ++k) acc[k] += gi * src[k];
        }
        float* dst = out.data.data() + static_cast<std::size_t>(y) * w * cs;
        for (std::size_t k = 0; k < acc.size(); ++k) dst[k] = static_cast<float>(acc[k]);
    }
    return out;
}

}  // namespace bnr::analysis
