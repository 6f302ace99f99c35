// Radix-2 FFT (iterative Cooley-Tukey, bit-reversed input order), the only transform bnr::analysis
// needs: every spectral tile is a power of two.
#include <cmath>
#include <complex>
#include <cstddef>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "bnr/analysis/metrics.hpp"
#include "bnr/error.hpp"

namespace bnr::analysis {

namespace {

// exp(-2 pi i k / n), k = 0 .. n/2 - 1: the twiddles of every stage of a length-n transform
// (stage `len` uses every (n / len)-th entry). Computed directly, so round-off stays at ~1 ulp.
std::vector<std::complex<double>> twiddles(std::size_t n) {
    std::vector<std::complex<double>> tw(n / 2);
    for (std::size_t k = 0; k < tw.size(); ++k) {
        const double a = -2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(n);
        tw[k] = {std::cos(a), std::sin(a)};
    }
    return tw;
}

// In-place transform of n = 2^m values at data[0], data[stride], ...
void transform(std::complex<double>* data, std::size_t n, std::size_t stride,
               const std::vector<std::complex<double>>& tw, bool inverse) {
    if (n == 1) return;
    const auto at = [&](std::size_t i) -> std::complex<double>& { return data[i * stride]; };
    // Bit-reversal permutation.
    for (std::size_t i = 1, j = 0; i < n; ++i) {
        std::size_t bit = n >> 1;
        for (; j & bit; bit >>= 1) j ^= bit;
        j ^= bit;
        if (i < j) std::swap(at(i), at(j));
    }
    for (std::size_t len = 2; len <= n; len <<= 1) {
        const std::size_t half = len / 2, step = n / len;
        for (std::size_t start = 0; start < n; start += len) {
            for (std::size_t k = 0; k < half; ++k) {
                const std::complex<double> t = tw[k * step];
                const double tr = t.real(), ti = inverse ? -t.imag() : t.imag();
                const std::complex<double> u = at(start + k);
                const std::complex<double> b = at(start + k + half);
                // Written out: std::complex's operator* goes through __muldc3 (inf/NaN rules), 5x slower.
                const std::complex<double> v(b.real() * tr - b.imag() * ti, b.real() * ti + b.imag() * tr);
                at(start + k) = u + v;
                at(start + k + half) = u - v;
            }
        }
    }
    if (inverse) {
        const double s = 1.0 / static_cast<double>(n);
        for (std::size_t i = 0; i < n; ++i) at(i) *= s;
    }
}

}  // namespace

bool is_power_of_two(long long n) noexcept { return n > 0 && (n & (n - 1)) == 0; }

void fft(std::vector<std::complex<double>>& data, bool inverse) {
    const std::size_t n = data.size();
    if (!is_power_of_two(static_cast<long long>(n))) {
        throw Error(ErrorCode::InvalidArgument,
                    "fft: length " + std::to_string(n) + " is not a power of two");
    }
    transform(data.data(), n, 1, twiddles(n), inverse);
}

void fft2d(std::vector<std::complex<double>>& data, int width, int height, bool inverse) {
    if (!is_power_of_two(width) || !is_power_of_two(height)) {
        throw Error(ErrorCode::InvalidArgument, "fft2d: size " + std::to_string(width) + "x" +
                                                    std::to_string(height) + " is not a power of two");
    }
    const std::size_t w = static_cast<std::size_t>(width), h = static_cast<std::size_t>(height);
    if (data.size() != w * h) {
        throw Error(ErrorCode::InvalidArgument, "fft2d: data length " + std::to_string(data.size()) +
                                                    " does not match " + std::to_string(width) + "x" +
                                                    std::to_string(height));
    }
    const std::vector<std::complex<double>> tw_w = twiddles(w);
    const std::vector<std::complex<double>> tw_h = h == w ? tw_w : twiddles(h);
    for (std::size_t y = 0; y < h; ++y) transform(data.data() + y * w, w, 1, tw_w, inverse);
    for (std::size_t x = 0; x < w; ++x) transform(data.data() + x, h, w, tw_h, inverse);
}

}  // namespace bnr::analysis
