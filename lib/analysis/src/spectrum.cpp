// Tiled power spectra: plain periodic tiles (LF fractions, radial spectrum, HF/LF ratio) and the Welch
// periodogram used by the whitened low-frequency fraction.
#include <cmath>
#include <complex>
#include <cstddef>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "bnr/analysis/metrics.hpp"
#include "bnr/error.hpp"

namespace bnr::analysis {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<double> to_double(const ImageF& img) {
    return std::vector<double>(img.data.begin(), img.data.end());
}

// Squared index-space radius of bin (kx, ky): (kx'^2 + ky'^2), k' the signed index.
long long bin_radius2(int kx, int ky, int tile) noexcept {
    const long long sx = kx <= tile / 2 ? kx : kx - tile;
    const long long sy = ky <= tile / 2 ? ky : ky - tile;
    return sx * sx + sy * sy;
}

// Power of the tiles of a row-major w x h array of doubles.
// welch == false: non-overlapping tiles, each tile's mean removed, no window.
// welch == true: 50 % overlap, periodic Hann window, no mean removal.
TilePower accumulate(const std::vector<double>& v, int w, int h, int tile, bool welch) {
    const int t = effective_tile(w, h, tile);
    const std::size_t ts = static_cast<std::size_t>(t);
    const int step = welch ? t / 2 : t;

    std::vector<double> window(ts, 1.0);
    if (welch) {
        for (std::size_t n = 0; n < ts; ++n) {
            window[n] = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * static_cast<double>(n) /
                                             static_cast<double>(t));
        }
    }

    TilePower tp;
    tp.tile = t;
    tp.power.assign(ts * ts, 0.0);
    std::vector<std::complex<double>> buf(ts * ts);
    for (int y0 = 0; y0 + t <= h; y0 += step) {
        for (int x0 = 0; x0 + t <= w; x0 += step) {
            double mean = 0.0;
            if (!welch) {
                for (int y = 0; y < t; ++y) {
                    const double* row = v.data() + static_cast<std::size_t>(y0 + y) * w + x0;
                    for (int x = 0; x < t; ++x) mean += row[x];
                }
                mean /= static_cast<double>(ts * ts);
            }
            for (std::size_t y = 0; y < ts; ++y) {
                const double* row = v.data() + (static_cast<std::size_t>(y0) + y) * w + x0;
                for (std::size_t x = 0; x < ts; ++x) {
                    const double val = (row[x] - mean) * window[x] * window[y];
                    buf[y * ts + x] = val;
                    tp.sum_sq += val * val;
                }
            }
            fft2d(buf, t, t, false);
            for (std::size_t k = 0; k < buf.size(); ++k) tp.power[k] += std::norm(buf[k]);
            ++tp.tiles;
        }
    }
    return tp;
}

void check_radius(double radius, const char* fn) {
    if (!std::isfinite(radius) || radius < 0.0) {
        throw Error(ErrorCode::InvalidArgument,
                    std::string(fn) + ": radius must be finite and >= 0, got " + std::to_string(radius));
    }
}

}  // namespace

int effective_tile(int width, int height, int tile) {
    if (tile < 8 || tile > 4096 || !is_power_of_two(tile)) {
        throw Error(ErrorCode::InvalidArgument,
                    "tile must be a power of two in 8..4096, got " + std::to_string(tile));
    }
    const int m = width < height ? width : height;
    if (m < 8) {
        throw Error(ErrorCode::InvalidInput, "image " + std::to_string(width) + "x" + std::to_string(height) +
                                                 " is too small for a spectrum (needs at least 8x8)");
    }
    int t = tile;
    while (t > m) t /= 2;
    return t;
}

double dft_frequency(int k, int tile) noexcept {
    const int s = k <= tile / 2 ? k : k - tile;
    return static_cast<double>(s) / static_cast<double>(tile);
}

TilePower tile_power(const ImageF& img1ch, int tile) {
    detail::check_image(img1ch, "tile_power input", 1);
    detail::check_finite(img1ch, "tile_power input");
    return accumulate(to_double(img1ch), img1ch.width, img1ch.height, tile, false);
}

TilePower welch_power(const ImageF& img1ch, int tile) {
    detail::check_image(img1ch, "welch_power input", 1);
    detail::check_finite(img1ch, "welch_power input");
    return accumulate(to_double(img1ch), img1ch.width, img1ch.height, tile, true);
}

BandPower band_power(const TilePower& tp, double radius) {
    check_radius(radius, "band_power");
    const int t = tp.tile;
    if (t <= 0 || tp.power.size() != static_cast<std::size_t>(t) * t) {
        throw Error(ErrorCode::InvalidArgument, "band_power: malformed TilePower");
    }
    const double r2 = radius * radius * static_cast<double>(t) * static_cast<double>(t);
    BandPower bp;
    for (int ky = 0; ky < t; ++ky) {
        for (int kx = 0; kx < t; ++kx) {
            const long long k2 = bin_radius2(kx, ky, t);
            if (k2 == 0) continue;
            const double p = tp.power[static_cast<std::size_t>(ky) * t + kx];
            if (static_cast<double>(k2) < r2) {
                bp.below += p;
            } else {
                bp.above += p;
            }
        }
    }
    return bp;
}

double white_band_fraction(int tile, double radius) {
    check_radius(radius, "white_band_fraction");
    if (tile < 2 || !is_power_of_two(tile)) {
        throw Error(ErrorCode::InvalidArgument,
                    "white_band_fraction: tile must be a power of two >= 2, got " + std::to_string(tile));
    }
    const double r2 = radius * radius * static_cast<double>(tile) * static_cast<double>(tile);
    long long below = 0;
    for (int ky = 0; ky < tile; ++ky) {
        for (int kx = 0; kx < tile; ++kx) {
            const long long k2 = bin_radius2(kx, ky, tile);
            if (k2 != 0 && static_cast<double>(k2) < r2) ++below;
        }
    }
    return static_cast<double>(below) / (static_cast<double>(tile) * tile - 1.0);
}

double low_frequency_fraction(const ImageF& img1ch, double radius, int tile) {
    check_radius(radius, "low_frequency_fraction");
    const TilePower tp = tile_power(img1ch, tile);
    const BandPower bp = band_power(tp, radius);
    const double total = bp.below + bp.above;
    return total > 0.0 ? bp.below / total : kNaN;
}

std::vector<double> radial_power_spectrum(const ImageF& img1ch, int tile) {
    const TilePower tp = tile_power(img1ch, tile);
    const int t = tp.tile;
    const std::size_t nbins =
        static_cast<std::size_t>(std::floor(std::sqrt(static_cast<double>(t) * t / 2.0))) + 1;
    std::vector<double> sum(nbins, 0.0);
    std::vector<long long> count(nbins, 0);
    for (int ky = 0; ky < t; ++ky) {
        for (int kx = 0; kx < t; ++kx) {
            // sqrt of an exactly representable integer: exact for perfect squares, so floor is safe.
            const std::size_t b = static_cast<std::size_t>(
                std::floor(std::sqrt(static_cast<double>(bin_radius2(kx, ky, t)))));
            sum[b] += tp.power[static_cast<std::size_t>(ky) * t + kx];
            ++count[b];
        }
    }
    const double n_pix = static_cast<double>(t) * t;
    const double var = tp.sum_sq / (static_cast<double>(tp.tiles) * (n_pix - 1.0));
    std::vector<double> out(nbins, kNaN);
    if (!(var > 0.0)) return out;
    for (std::size_t b = 0; b < nbins; ++b) {
        out[b] = count[b] > 0 ? sum[b] / (static_cast<double>(count[b]) * tp.tiles * n_pix) / var : 0.0;
    }
    return out;
}

double whitened_low_frequency_fraction(const ImageF& err1ch, const ImageF& sigma_mc1ch, double radius,
                                       int tile) {
    detail::check_image(err1ch, "whitened_low_frequency_fraction error", 1);
    detail::check_image(sigma_mc1ch, "whitened_low_frequency_fraction sigma_mc", 1);
    detail::check_same_size(err1ch, "error", sigma_mc1ch, "sigma_mc");
    detail::check_finite(err1ch, "whitened_low_frequency_fraction error");
    detail::check_finite(sigma_mc1ch, "whitened_low_frequency_fraction sigma_mc");
    check_radius(radius, "whitened_low_frequency_fraction");

    const std::size_t n = err1ch.pixel_count();
    std::vector<double> w(n, 0.0);
    std::vector<char> valid(n, 0);
    double mean = 0.0;
    std::size_t n_valid = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const double s = sigma_mc1ch.data[i];
        if (s > 0.0) {
            w[i] = static_cast<double>(err1ch.data[i]) / s;
            valid[i] = 1;
            mean += w[i];
            ++n_valid;
        }
    }
    if (n_valid == 0) return kNaN;
    mean /= static_cast<double>(n_valid);
    for (std::size_t i = 0; i < n; ++i) w[i] = valid[i] ? w[i] - mean : 0.0;

    const TilePower tp = accumulate(w, err1ch.width, err1ch.height, tile, true);
    const BandPower bp = band_power(tp, radius);
    const double total = bp.below + bp.above;
    if (!(total > 0.0)) return kNaN;
    const double white = white_band_fraction(tp.tile, radius);
    if (!(white > 0.0)) return kNaN;  // radius below the first bin: no reference
    return (bp.below / total) / white;
}

}  // namespace bnr::analysis
