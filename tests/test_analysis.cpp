// Tests of bnr::analysis: the FFT against a direct DFT, the white-noise anchors of METHOD.md
// ("How quality is measured"), and the shape of every metric on noise with a known spectrum.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "bnr/analysis/analyze.hpp"
#include "bnr/analysis/metrics.hpp"
#include "bnr/error.hpp"
#include "bnr/image.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/mask.hpp"

using bnr::ImageF;
namespace ba = bnr::analysis;

namespace {

// splitmix64: a fixed, platform-independent stream.
struct SplitMix64 {
    std::uint64_t state;
    explicit SplitMix64(std::uint64_t seed) : state(seed) {}
    std::uint64_t next() {
        std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    // Uniform on [0, 1) with 53 bits.
    double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
};

// White noise, uniform on [-0.5, 0.5): variance 1/12.
ImageF white_noise(int w, int h, std::uint64_t seed, double scale = 1.0) {
    SplitMix64 rng(seed);
    ImageF img(w, h, 1);
    for (auto& v : img.data) v = static_cast<float>(scale * (rng.uniform() - 0.5));
    return img;
}

constexpr double kUniformVar = 1.0 / 12.0;

void expect_throws_invalid_input(const auto& fn) {
    try {
        fn();
        ADD_FAILURE() << "expected bnr::Error(InvalidInput)";
    } catch (const bnr::Error& e) {
        EXPECT_EQ(e.code(), bnr::ErrorCode::InvalidInput) << e.what();
    }
}

void expect_throws_invalid_argument(const auto& fn) {
    try {
        fn();
        ADD_FAILURE() << "expected bnr::Error(InvalidArgument)";
    } catch (const bnr::Error& e) {
        EXPECT_EQ(e.code(), bnr::ErrorCode::InvalidArgument) << e.what();
    }
}

ImageF high_pass(const ImageF& img, double sigma) { return ba::difference(img, ba::gaussian_blur(img, sigma)); }

}  // namespace

// ---- FFT -------------------------------------------------------------------------------------------

TEST(AnalysisFft, MatchesDirectDft) {
    SplitMix64 rng(11);
    for (std::size_t n = 1; n <= 512; n *= 2) {
        std::vector<std::complex<double>> x(n);
        for (auto& z : x) z = {rng.uniform() - 0.5, rng.uniform() - 0.5};
        for (bool inverse : {false, true}) {
            std::vector<std::complex<double>> direct(n);
            const double sign = inverse ? 1.0 : -1.0;
            for (std::size_t k = 0; k < n; ++k) {
                std::complex<double> acc = 0.0;
                for (std::size_t j = 0; j < n; ++j) {
                    const double a = sign * 2.0 * std::numbers::pi * static_cast<double>((k * j) % n) /
                                     static_cast<double>(n);
                    acc += x[j] * std::complex<double>(std::cos(a), std::sin(a));
                }
                direct[k] = inverse ? acc / static_cast<double>(n) : acc;
            }
            std::vector<std::complex<double>> fast = x;
            ba::fft(fast, inverse);
            double err = 0.0;
            for (std::size_t k = 0; k < n; ++k) err = std::max(err, std::abs(fast[k] - direct[k]));
            EXPECT_LT(err, 1e-12 * static_cast<double>(n) + 1e-13) << "n = " << n << " inverse = " << inverse;
        }
    }
}

TEST(AnalysisFft, RoundTripAndTwoDimensional) {
    SplitMix64 rng(12);
    const int w = 16, h = 8;
    std::vector<std::complex<double>> x(static_cast<std::size_t>(w) * h);
    for (auto& z : x) z = {rng.uniform() - 0.5, rng.uniform() - 0.5};
    std::vector<std::complex<double>> f = x;
    ba::fft2d(f, w, h);
    double err = 0.0;
    for (int ky = 0; ky < h; ++ky) {
        for (int kx = 0; kx < w; ++kx) {
            std::complex<double> acc = 0.0;
            for (int y = 0; y < h; ++y) {
                for (int xx = 0; xx < w; ++xx) {
                    const double a = -2.0 * std::numbers::pi *
                                     (static_cast<double>(kx * xx) / w + static_cast<double>(ky * y) / h);
                    acc += x[static_cast<std::size_t>(y) * w + xx] * std::complex<double>(std::cos(a), std::sin(a));
                }
            }
            err = std::max(err, std::abs(acc - f[static_cast<std::size_t>(ky) * w + kx]));
        }
    }
    EXPECT_LT(err, 1e-11);
    ba::fft2d(f, w, h, true);
    double rt = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) rt = std::max(rt, std::abs(f[i] - x[i]));
    EXPECT_LT(rt, 1e-14);
}

TEST(AnalysisFft, RejectsNonPowerOfTwo) {
    std::vector<std::complex<double>> x(12);
    expect_throws_invalid_argument([&] { ba::fft(x); });
    std::vector<std::complex<double>> none;
    expect_throws_invalid_argument([&] { ba::fft(none); });
    expect_throws_invalid_argument([&] { ba::fft2d(x, 4, 3); });
    expect_throws_invalid_argument([&] { ba::fft2d(x, 4, 4); });  // length mismatch
}

// ---- Low-frequency fraction ---------------------------------------------------------------------------

TEST(AnalysisSpectrum, WhiteBandFractionMatchesMethodAnchors) {
    const double lf010 = ba::white_band_fraction(64, 0.10);
    const double lf025 = ba::white_band_fraction(64, 0.25);
    std::cout << "[ measured ] white_band_fraction(64, 0.10) = " << lf010 << ", (64, 0.25) = " << lf025
              << ", (64, 0.125) = " << ba::white_band_fraction(64, 0.125) << "\n";
    // METHOD.md's anchors are the continuous disc areas pi r^2 (0.0314, 0.1963); the 64 px grid has
    // 128 and 792 of its 4095 non-DC bins strictly inside: 0.03126 and 0.19341.
    EXPECT_NEAR(lf010, 128.0 / 4095.0, 1e-12);
    EXPECT_NEAR(lf025, 792.0 / 4095.0, 1e-12);
    EXPECT_NEAR(lf010, 0.031, 0.005);
    EXPECT_NEAR(lf025, 0.196, 0.005);
}

TEST(AnalysisSpectrum, WhiteNoiseLowFrequencyFraction) {
    const ImageF n = white_noise(512, 512, 1);
    const double lf010 = ba::low_frequency_fraction(n, 0.10);
    const double lf025 = ba::low_frequency_fraction(n, 0.25);
    std::cout << "[ measured ] white noise 512x512: LF(0.10) = " << lf010 << ", LF(0.25) = " << lf025 << "\n";
    EXPECT_NEAR(lf010, 0.031, 0.01);
    EXPECT_NEAR(lf025, 0.196, 0.01);
    // And on 128 px tiles, the other size METHOD.md allows.
    EXPECT_NEAR(ba::low_frequency_fraction(n, 0.10, 128), 0.031, 0.01);
    EXPECT_NEAR(ba::low_frequency_fraction(n, 0.25, 128), 0.196, 0.01);
}

TEST(AnalysisSpectrum, IndependentOfAmplitudeAndOffset) {
    ImageF n = white_noise(256, 256, 2);
    const double a = ba::low_frequency_fraction(n, 0.10);
    for (auto& v : n.data) v = 7.0f * v + 100.0f;  // per-tile mean removal takes the offset out
    EXPECT_NEAR(ba::low_frequency_fraction(n, 0.10), a, 1e-3);
}

TEST(AnalysisSpectrum, BlurredNoiseIsLowFrequency) {
    const ImageF n = white_noise(512, 512, 3);
    const ImageF blurred = ba::gaussian_blur(n, 2.0);
    const double lf = ba::low_frequency_fraction(blurred, 0.10);
    std::cout << "[ measured ] blurred (sigma 2) noise: LF(0.10) = " << lf
              << ", LF(0.25) = " << ba::low_frequency_fraction(blurred, 0.25) << "\n";
    EXPECT_GT(lf, 0.5);  // white: 0.031
}

TEST(AnalysisSpectrum, HighPassedNoiseIsHighFrequency) {
    const ImageF n = white_noise(512, 512, 4);
    const ImageF hp = high_pass(n, 2.0);
    const double lf = ba::low_frequency_fraction(hp, 0.10);
    std::cout << "[ measured ] high-passed (noise - blur sigma 2): LF(0.10) = " << lf
              << ", LF(0.25) = " << ba::low_frequency_fraction(hp, 0.25) << "\n";
    EXPECT_LT(lf, 0.005);  // white: 0.031
}

TEST(AnalysisSpectrum, SmallImageUsesSmallerTile) {
    EXPECT_EQ(ba::effective_tile(40, 100, 64), 32);
    EXPECT_EQ(ba::effective_tile(64, 64, 64), 64);
    EXPECT_EQ(ba::effective_tile(9, 300, 64), 8);
    expect_throws_invalid_input([] { ba::effective_tile(7, 300, 64); });
    expect_throws_invalid_argument([] { ba::effective_tile(64, 64, 48); });
    expect_throws_invalid_argument([] { ba::effective_tile(64, 64, 4); });
    const ImageF n = white_noise(40, 100, 5);
    const ba::TilePower tp = ba::tile_power(n, 64);
    EXPECT_EQ(tp.tile, 32);
    EXPECT_EQ(tp.tiles, 3);  // 1 x 3 whole tiles
    expect_throws_invalid_input([] { ba::low_frequency_fraction(white_noise(7, 7, 1), 0.1); });
}

TEST(AnalysisSpectrum, ParsevalHolds) {
    const ImageF n = white_noise(128, 128, 6);
    for (const ba::TilePower& tp : {ba::tile_power(n, 64), ba::welch_power(n, 64)}) {
        double s = 0.0;
        for (double p : tp.power) s += p;
        EXPECT_NEAR(s / (64.0 * 64.0), tp.sum_sq, 1e-9 * tp.sum_sq);
    }
    EXPECT_EQ(ba::welch_power(n, 64).tiles, 9);  // 3 x 3 at 50 % overlap
}

TEST(AnalysisSpectrum, ConstantImageGivesNaN) {
    const ImageF c(128, 128, 1, 0.25f);
    EXPECT_TRUE(std::isnan(ba::low_frequency_fraction(c, 0.1)));
    EXPECT_TRUE(std::isnan(ba::radial_power_spectrum(c)[3]));
}

// ---- Radial power spectrum ----------------------------------------------------------------------------

TEST(AnalysisSpectrum, RadialSpectrumOfWhiteNoiseIsFlat) {
    const ImageF n = white_noise(2048, 2048, 7);
    const std::vector<double> s = ba::radial_power_spectrum(n, 64);
    ASSERT_EQ(s.size(), 46u);  // bins of 1/64 up to 0.5 sqrt(2) = 45.25 / 64
    EXPECT_LT(s[0], 1e-12);    // DC only, removed (float round-off remains)
    double worst = 0.0;
    std::size_t worst_bin = 0;
    for (std::size_t b = 3; b < s.size(); ++b) {
        EXPECT_NEAR(s[b], 1.0, 0.10) << "bin " << b;
        if (std::fabs(s[b] - 1.0) > worst) {
            worst = std::fabs(s[b] - 1.0);
            worst_bin = b;
        }
    }
    std::cout << "[ measured ] white radial spectrum 2048x2048/64: bins 1,2 = " << s[1] << ", " << s[2]
              << "; largest deviation beyond bin 2: " << worst << " (bin " << worst_bin << ")\n";
}

TEST(AnalysisSpectrum, RadialSpectrumShowsBlueAndRed) {
    const ImageF n = white_noise(512, 512, 8);
    const std::vector<double> hp = ba::radial_power_spectrum(high_pass(n, 2.0));
    const std::vector<double> lp = ba::radial_power_spectrum(ba::gaussian_blur(n, 2.0));
    EXPECT_LT(hp[2], 0.1);
    EXPECT_GT(hp[30], 1.0);
    EXPECT_GT(lp[2], 5.0);
    EXPECT_LT(lp[30], 0.05);  // not ~0: unwindowed tiles leak the tile-edge jumps of smooth content
}

// ---- Whitened low-frequency fraction ------------------------------------------------------------------

TEST(AnalysisWhitened, WhiteNoiseIsOne) {
    const ImageF n = white_noise(512, 512, 9);
    const ImageF sigma(512, 512, 1, 1.0f);
    const double wlf = ba::whitened_low_frequency_fraction(n, sigma);
    std::cout << "[ measured ] whitened LF(0.125) of white noise 512x512 = " << wlf << "\n";
    EXPECT_NEAR(wlf, 1.0, 0.05);
}

TEST(AnalysisWhitened, HeteroscedasticNoiseIsOneAndScattersLess) {
    // Like real MC error: a few small clusters (8 blobs of 6x6 px) carry almost all the error power.
    // The plain LF of one such image scatters widely from seed to seed; the whitened LF stays at ~1.
    // 8 columns have no MC sigma (0): they are skipped even though their error is large.
    const int w = 512, h = 512, seeds = 8;
    std::vector<double> plain, whitened;
    for (int seed = 0; seed < seeds; ++seed) {
        SplitMix64 rng(1000 + static_cast<std::uint64_t>(seed));
        ImageF sigma(w, h, 1, 0.01f);
        for (int b = 0; b < 8; ++b) {
            const int bx = 8 + static_cast<int>(rng.uniform() * (w - 16)), by = static_cast<int>(rng.uniform() * (h - 6));
            for (int y = by; y < by + 6; ++y) {
                for (int x = bx; x < bx + 6; ++x) sigma.at(x, y, 0) = 100.0f;
            }
        }
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < 8; ++x) sigma.at(x, y, 0) = 0.0f;
        }
        ImageF e(w, h, 1);
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
                const float s = x < 8 ? 50.0f : sigma.at(x, y, 0);
                e.at(x, y, 0) = s * static_cast<float>(std::sqrt(12.0) * (rng.uniform() - 0.5));
            }
        }
        whitened.push_back(ba::whitened_low_frequency_fraction(e, sigma));
        plain.push_back(ba::low_frequency_fraction(e, 0.125) / ba::white_band_fraction(64, 0.125));
    }
    const auto mean_std = [](const std::vector<double>& v) {
        double m = 0.0, s = 0.0;
        for (double x : v) m += x;
        m /= static_cast<double>(v.size());
        for (double x : v) s += (x - m) * (x - m);
        return std::pair<double, double>(m, std::sqrt(s / static_cast<double>(v.size() - 1)));
    };
    const auto [wm, ws] = mean_std(whitened);
    const auto [pm, ps] = mean_std(plain);
    std::cout << "[ measured ] clustered noise over " << seeds << " seeds: whitened LF mean " << wm << " std " << ws
              << "; plain LF/white mean " << pm << " std " << ps << "\n";
    for (double v : whitened) EXPECT_NEAR(v, 1.0, 0.05);
    EXPECT_GT(ps, 3.0 * ws);
}

TEST(AnalysisWhitened, BlurredAboveHighPassedBelow) {
    const ImageF n = white_noise(512, 512, 11);
    const ImageF sigma(512, 512, 1, 0.5f);
    const double red = ba::whitened_low_frequency_fraction(ba::gaussian_blur(n, 2.0), sigma);
    const double blue = ba::whitened_low_frequency_fraction(high_pass(n, 2.0), sigma);
    std::cout << "[ measured ] whitened LF: blurred = " << red << ", high-passed = " << blue << "\n";
    EXPECT_GT(red, 3.0);
    EXPECT_LT(blue, 0.3);
}

TEST(AnalysisWhitened, AllSkippedGivesNaN) {
    const ImageF n = white_noise(64, 64, 12);
    EXPECT_TRUE(std::isnan(ba::whitened_low_frequency_fraction(n, ImageF(64, 64, 1, 0.0f))));
}

// ---- Blur and pMSE ------------------------------------------------------------------------------------

TEST(AnalysisBlur, KernelIsTruncatedAndNormalised) {
    for (double sigma : {0.3, 1.0, 1.48, 2.0, 5.5}) {
        const std::vector<double> g = ba::gaussian_kernel(sigma);
        const std::size_t r = static_cast<std::size_t>(std::ceil(4.0 * sigma));
        ASSERT_EQ(g.size(), 2 * r + 1);
        double s = 0.0;
        for (double v : g) s += v;
        EXPECT_NEAR(s, 1.0, 1e-12);
        for (std::size_t i = 0; i < r; ++i) EXPECT_DOUBLE_EQ(g[i], g[g.size() - 1 - i]);
        EXPECT_NEAR(g[r + 1] / g[r], std::exp(-1.0 / (2.0 * sigma * sigma)), 1e-12);
    }
    expect_throws_invalid_argument([] { ba::gaussian_kernel(0.0); });
    expect_throws_invalid_argument([] { ba::gaussian_kernel(-1.0); });
    expect_throws_invalid_argument([] { ba::gaussian_kernel(std::numeric_limits<double>::quiet_NaN()); });
}

TEST(AnalysisBlur, ConstantStaysConstantAndImpulseGivesKernel) {
    ImageF c(20, 13, 3, 0.0f);
    for (std::size_t i = 0; i < c.data.size(); ++i) c.data[i] = static_cast<float>(i % 3 + 1);
    const ImageF bc = ba::gaussian_blur(c, 2.0);
    for (std::size_t i = 0; i < c.data.size(); ++i) EXPECT_NEAR(bc.data[i], c.data[i], 1e-5f);

    ImageF imp(31, 31, 1, 0.0f);
    imp.at(15, 15, 0) = 1.0f;
    const ImageF bi = ba::gaussian_blur(imp, 1.0);
    const std::vector<double> g = ba::gaussian_kernel(1.0);  // radius 4
    double s = 0.0;
    for (int y = 0; y < 31; ++y) {
        for (int x = 0; x < 31; ++x) {
            s += bi.at(x, y, 0);
            const int dx = x - 15, dy = y - 15;
            const double expect = (std::abs(dx) <= 4 && std::abs(dy) <= 4)
                                      ? g[static_cast<std::size_t>(dx + 4)] * g[static_cast<std::size_t>(dy + 4)]
                                      : 0.0;
            EXPECT_NEAR(bi.at(x, y, 0), expect, 1e-7);
        }
    }
    EXPECT_NEAR(s, 1.0, 1e-5);
}

TEST(AnalysisBlur, ClampsAtTheBorder) {
    // A step at the left edge: clamp-to-edge means the edge column sees its own value beyond the border.
    ImageF img(16, 4, 1, 0.0f);
    for (int y = 0; y < 4; ++y) img.at(0, y, 0) = 1.0f;
    const ImageF b = ba::gaussian_blur(img, 1.0);
    const std::vector<double> g = ba::gaussian_kernel(1.0);
    double expect = 0.0;
    for (int i = -4; i <= 0; ++i) expect += g[static_cast<std::size_t>(i + 4)];  // taps at x <= 0
    EXPECT_NEAR(b.at(0, 2, 0), expect, 1e-6);
}

TEST(AnalysisPmse, WhiteNoiseGivesVarianceTimesSquaredTapSum) {
    const ImageF n = white_noise(1024, 1024, 13);
    const double v = ba::mean_square(n);
    EXPECT_NEAR(v, kUniformVar, 0.01 * kUniformVar);
    for (double sigma : {1.0, 1.48, 2.0}) {
        const double expect = v * ba::gaussian_kernel_square_sum_2d(sigma);
        const double got = ba::pmse(n, sigma);
        std::cout << "[ measured ] pmse(white, " << sigma << ") / (v sum g^2) = " << got / expect
                  << "  (sum g^2 = " << ba::gaussian_kernel_square_sum_2d(sigma) << ")\n";
        EXPECT_NEAR(got / expect, 1.0, 0.03) << "sigma " << sigma;
    }
}

// ---- Per-pixel images ---------------------------------------------------------------------------------

TEST(AnalysisImages, LuminanceAndDifference) {
    ImageF rgb(2, 1, 4, 0.0f);
    rgb.at(0, 0, 0) = 1.0f;
    rgb.at(1, 0, 1) = 2.0f;
    rgb.at(1, 0, 2) = 4.0f;
    rgb.at(1, 0, 3) = 100.0f;  // alpha ignored
    const ImageF y = ba::luminance(rgb);
    ASSERT_EQ(y.channels, 1);
    EXPECT_NEAR(y.at(0, 0, 0), 0.2126f, 1e-7f);
    EXPECT_NEAR(y.at(1, 0, 0), 2.0f * 0.7152f + 4.0f * 0.0722f, 1e-6f);
    const ImageF d = ba::difference(rgb, ImageF(2, 1, 4, 0.5f));
    EXPECT_EQ(d.channels, 4);
    EXPECT_FLOAT_EQ(d.at(1, 0, 3), 99.5f);
    EXPECT_NEAR(ba::mean_square(ba::difference(y, y)), 0.0, 0.0);
}

TEST(AnalysisImages, McSigmaLuminance) {
    ImageF mean(1, 2, 3), m2(1, 2, 3);
    // Pixel 0: per-channel variances 4, 1, 9. Pixel 1: m2 < mean^2 (round-off), clamped to 0.
    const float mv[3] = {1.0f, 2.0f, 3.0f}, vv[3] = {4.0f, 1.0f, 9.0f};
    for (int c = 0; c < 3; ++c) {
        mean.at(0, 0, c) = mv[c];
        m2.at(0, 0, c) = mv[c] * mv[c] + vv[c];
        mean.at(0, 1, c) = 1.0f;
        m2.at(0, 1, c) = 0.999f;
    }
    const ImageF s = ba::mc_sigma_luminance(mean, m2, 4.0);
    EXPECT_NEAR(s.at(0, 0, 0), 0.2126 * 2.0 / 2.0 + 0.7152 * 1.0 / 2.0 + 0.0722 * 3.0 / 2.0, 1e-6);
    EXPECT_EQ(s.at(0, 1, 0), 0.0f);
    expect_throws_invalid_argument([&] { ba::mc_sigma_luminance(mean, m2, 0.0); });
    expect_throws_invalid_input([&] { ba::mc_sigma_luminance(mean, ImageF(1, 3, 3), 4.0); });
}

// ---- Edge mask ----------------------------------------------------------------------------------------

namespace {
ImageF plane_gbuffer(int w, int h, float depth) {
    ImageF g(w, h, 4, 0.0f);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            g.at(x, y, 2) = 1.0f;
            g.at(x, y, 3) = depth;
        }
    }
    return g;
}
}  // namespace

TEST(AnalysisEdges, DepthStepNormalFoldAndBackground) {
    const int w = 64, h = 64;
    ImageF g = plane_gbuffer(w, h, 10.0f);
    for (int y = 0; y < h; ++y) {
        for (int x = 32; x < w; ++x) g.at(x, y, 3) = 10.3f;  // 3 % jump between columns 31 and 32
    }
    ImageF m = ba::edge_mask(g, 3);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            EXPECT_EQ(m.at(x, y, 0), (x >= 28 && x <= 35) ? 1.0f : 0.0f) << x << "," << y;
        }
    }
    ImageF m0 = ba::edge_mask(g, 0);
    EXPECT_EQ(m0.at(31, 5, 0), 1.0f);
    EXPECT_EQ(m0.at(32, 5, 0), 1.0f);
    EXPECT_EQ(m0.at(30, 5, 0), 0.0f);

    // A 1.5 % jump is not an edge; a normal fold of 30 degrees (dot 0.866) is; 20 degrees (0.94) not.
    ImageF g2 = plane_gbuffer(w, h, 10.0f);
    const double a30 = 30.0 * std::numbers::pi / 180.0, a20 = 20.0 * std::numbers::pi / 180.0;
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            if (x >= 32) g2.at(x, y, 3) = 10.15f;
            if (y >= 20) {
                g2.at(x, y, 1) = static_cast<float>(std::sin(a30));
                g2.at(x, y, 2) = static_cast<float>(std::cos(a30));
            }
            if (y >= 40) {
                g2.at(x, y, 1) = static_cast<float>(3.0 * std::sin(a30 + a20));  // length ignored
                g2.at(x, y, 2) = static_cast<float>(3.0 * std::cos(a30 + a20));
            }
        }
    }
    m = ba::edge_mask(g2, 2);
    for (int y = 0; y < h; ++y) EXPECT_EQ(m.at(5, y, 0), (y >= 17 && y <= 22) ? 1.0f : 0.0f) << y;

    // Background (depth 0 or +inf) next to geometry is an edge; background next to background is not.
    ImageF g3 = plane_gbuffer(w, h, 5.0f);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < 16; ++x) g3.at(x, y, 3) = (y % 2) ? 0.0f : std::numeric_limits<float>::infinity();
    }
    m = ba::edge_mask(g3, 1);
    EXPECT_EQ(m.at(5, 10, 0), 0.0f);
    EXPECT_EQ(m.at(14, 10, 0), 1.0f);
    EXPECT_EQ(m.at(16, 10, 0), 1.0f);
    EXPECT_EQ(m.at(17, 10, 0), 1.0f);  // edge pixels are 15 and 16; radius 1 reaches 14..17
    EXPECT_EQ(m.at(18, 10, 0), 0.0f);
    EXPECT_EQ(m.at(13, 10, 0), 0.0f);
}

TEST(AnalysisEdges, DiscIsEuclidean) {
    ImageF g = plane_gbuffer(32, 32, 1.0f);
    g.at(16, 16, 3) = 2.0f;  // an isolated pixel: it and its 4 neighbours are edge pixels
    const ImageF m = ba::edge_mask(g, 3);
    EXPECT_EQ(m.at(16, 12, 0), 1.0f);  // 3 above the upper neighbour (16, 15)
    EXPECT_EQ(m.at(16, 11, 0), 0.0f);
    EXPECT_EQ(m.at(20, 16, 0), 1.0f);  // 3 right of (17, 16)
    EXPECT_EQ(m.at(21, 16, 0), 0.0f);
    EXPECT_EQ(m.at(18, 18, 0), 1.0f);  // (1, 2) from (17, 16)
    EXPECT_EQ(m.at(19, 19, 0), 0.0f);  // (2, 3) from (17, 16): 13 > 9, so outside the disc (a square would include it)
}

TEST(AnalysisEdges, RejectsBadInput) {
    expect_throws_invalid_input([] { ba::edge_mask(ImageF(8, 8, 3)); });
    expect_throws_invalid_argument([] { ba::edge_mask(plane_gbuffer(8, 8, 1.0f), -1); });
    ImageF g = plane_gbuffer(8, 8, 1.0f);
    g.at(3, 3, 3) = std::numeric_limits<float>::quiet_NaN();
    expect_throws_invalid_input([&] { ba::edge_mask(g); });
}

// ---- Radiance-only edges and the three regions -------------------------------------------------------

namespace {
// A w x h luminance image whose columns x < split[0] have value v[0], split[0] <= x < split[1] v[1], ...
ImageF column_bands(int w, int h, const std::vector<int>& split, const std::vector<float>& v) {
    ImageF img(w, h, 1, 0.0f);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            std::size_t band = 0;
            while (band < split.size() && x >= split[band]) ++band;
            img.at(x, y, 0) = v[band];
        }
    }
    return img;
}

std::size_t count_marked(const ImageF& m) {
    std::size_t n = 0;
    for (float v : m.data) n += v > 0.5f ? 1 : 0;
    return n;
}

// Every pixel of m is 1 exactly in the columns x0..x1 (all rows), else 0.
void expect_columns(const ImageF& m, int x0, int x1, const char* what) {
    for (int y = 0; y < m.height; ++y)
        for (int x = 0; x < m.width; ++x)
            ASSERT_EQ(m.at(x, y, 0), (x >= x0 && x <= x1) ? 1.0f : 0.0f) << what << ": pixel " << x << ", " << y;
}
}  // namespace

TEST(AnalysisRadianceEdges, LuminanceStepWithoutGbufferEdge) {
    // Y = 1 left of column 32, 2 from it on: |1 - 2| / (1 + 2 + 0.05 * 1.5) = 0.325 > 0.2, a step
    // between columns 31 and 32; both are step pixels, and the disc of radius 3 covers columns 28..35.
    const int w = 64, h = 64;
    const ImageF ref = column_bands(w, h, {32}, {1.0f, 2.0f});
    const ImageF steps = ba::radiance_edge_mask(ref);
    expect_columns(steps, 28, 35, "radius 3");
    EXPECT_EQ(count_marked(steps), 8u * 64u);
    expect_columns(ba::radiance_edge_mask(ref, 0), 31, 32, "radius 0");

    // The same luminance from RGB (grey) gives the same mask.
    ImageF rgb(w, h, 3);
    for (std::size_t p = 0; p < ref.pixel_count(); ++p)
        for (std::size_t c = 0; c < 3; ++c) rgb.data[p * 3 + c] = ref.data[p];
    expect_columns(ba::radiance_edge_mask(rgb), 28, 35, "RGB");

    // No G-buffer edge (one plane): the radiance region is the step's disc, flat the rest.
    const ba::EdgeRegions r = ba::edge_regions(ba::edge_mask(plane_gbuffer(w, h, 10.0f), 3), steps);
    EXPECT_EQ(count_marked(r.gbuffer_edges), 0u);
    EXPECT_EQ(count_marked(r.radiance_edges), 512u);
    EXPECT_EQ(count_marked(r.flat), 64u * 64u - 512u);
    expect_columns(r.radiance_edges, 28, 35, "radiance_edges");

    // A horizontal step (rows 9 | 10) and the Euclidean disc: an isolated bright pixel makes itself
    // and its 4 neighbours step pixels, as edge_mask does for an isolated depth.
    ImageF dot(32, 32, 1, 1.0f);
    dot.at(16, 16, 0) = 5.0f;
    const ImageF md = ba::radiance_edge_mask(dot, 3);
    EXPECT_EQ(md.at(16, 12, 0), 1.0f);
    EXPECT_EQ(md.at(16, 11, 0), 0.0f);
    EXPECT_EQ(md.at(18, 18, 0), 1.0f);
    EXPECT_EQ(md.at(19, 19, 0), 0.0f);  // (2, 3) from (17, 16): outside the disc
    ImageF rows(16, 20, 1, 1.0f);
    for (int y = 10; y < 20; ++y)
        for (int x = 0; x < 16; ++x) rows.at(x, y, 0) = 0.5f;  // |0.5| / (1.5 + 0.05 * 0.75) = 0.325
    const ImageF mr = ba::radiance_edge_mask(rows, 1);
    for (int y = 0; y < 20; ++y) EXPECT_EQ(mr.at(7, y, 0), (y >= 8 && y <= 11) ? 1.0f : 0.0f) << y;
    EXPECT_EQ(count_marked(mr), 4u * 16u);
}

TEST(AnalysisRadianceEdges, GbufferEdgeSuppressesIt) {
    const int w = 64, h = 64;
    const ImageF steps = ba::radiance_edge_mask(column_bands(w, h, {32}, {1.0f, 2.0f}));  // columns 28..35
    // A depth step at the same place: all of it is a G-buffer edge, none of it radiance-only.
    ImageF g = plane_gbuffer(w, h, 10.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 32; x < w; ++x) g.at(x, y, 3) = 10.5f;
    const ba::EdgeRegions same = ba::edge_regions(ba::edge_mask(g, 3), steps);
    expect_columns(same.gbuffer_edges, 28, 35, "gbuffer_edges");
    EXPECT_EQ(count_marked(same.radiance_edges), 0u);
    EXPECT_EQ(count_marked(same.flat), 64u * 64u - 512u);

    // A depth step 4 columns to the right (35 | 36: G-buffer edge region 32..39): only columns 28..31
    // of the radiance step's disc are radiance-only.
    ImageF g2 = plane_gbuffer(w, h, 10.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 36; x < w; ++x) g2.at(x, y, 3) = 10.5f;
    const ba::EdgeRegions off = ba::edge_regions(ba::edge_mask(g2, 3), steps);
    expect_columns(off.gbuffer_edges, 32, 39, "gbuffer_edges (shifted)");
    expect_columns(off.radiance_edges, 28, 31, "radiance_edges (shifted)");
    EXPECT_EQ(count_marked(off.radiance_edges), 4u * 64u);
    EXPECT_EQ(count_marked(off.flat), 64u * 64u - 12u * 64u);
}

TEST(AnalysisRadianceEdges, ThresholdNineteenAgainstTwentyOnePercent) {
    // Halves a = 1 and b: mean m = (1 + b) / 2, so |a - b| / (a + b + 0.05 m) = (b - 1) / (1.025 (1 + b))
    // = r for b = (1 + 1.025 r) / (1 - 1.025 r).
    const int w = 64, h = 64;
    for (const double r : {0.19, 0.21}) {
        const double b = (1.0 + 1.025 * r) / (1.0 - 1.025 * r);
        const ImageF ref = column_bands(w, h, {32}, {1.0f, static_cast<float>(b)});
        const double m = (1.0 + static_cast<double>(static_cast<float>(b))) / 2.0;
        const double got = (static_cast<float>(b) - 1.0) / (1.0 + static_cast<float>(b) + 0.05 * m);
        ASSERT_NEAR(got, r, 1e-6);
        const ImageF mask = ba::radiance_edge_mask(ref);
        if (r < 0.2) {
            EXPECT_EQ(count_marked(mask), 0u) << "a 19 % step is not an edge";
        } else {
            expect_columns(mask, 28, 35, "a 21 % step");
        }
        // The threshold is a parameter: 1 point below the pair's ratio it is a step, 1 point above it is not.
        EXPECT_EQ(count_marked(ba::radiance_edge_mask(ref, 3, r - 0.01)), 512u);
        EXPECT_EQ(count_marked(ba::radiance_edge_mask(ref, 3, r + 0.01)), 0u);
    }
}

TEST(AnalysisRadianceEdges, MeanLuminanceTermHidesStepsInTheDark) {
    // Columns 0..19: Y = 0.10, 20..39: 0.16, 40..63: B. The pair 0.10 | 0.16 has |dY| / (Ya + Yb) =
    // 0.23; with the 0.05 m term it is a step in a dark image (B = 0.16: m = 0.141, ratio 0.2247) but
    // not in a bright one (B = 10: m = 3.83, ratio 0.06 / 0.4516 = 0.133); 0.16 | 10 is a step (0.95).
    const int w = 64, h = 64;
    const ImageF dark = column_bands(w, h, {20, 40}, {0.10f, 0.16f, 0.16f});
    const ImageF bright = column_bands(w, h, {20, 40}, {0.10f, 0.16f, 10.0f});
    expect_columns(ba::radiance_edge_mask(dark), 16, 23, "dark image");
    expect_columns(ba::radiance_edge_mask(bright), 36, 43, "bright image");
    EXPECT_EQ(count_marked(ba::radiance_edge_mask(bright)), 512u);
    // Without the term (mean_fraction 0) the dark step shows in the bright image too.
    const ImageF no_term = ba::radiance_edge_mask(bright, 3, 0.2, 0.0);
    EXPECT_EQ(count_marked(no_term), 2u * 512u);
    EXPECT_EQ(no_term.at(16, 5, 0), 1.0f);
    EXPECT_EQ(no_term.at(30, 5, 0), 0.0f);
    // Black next to black is no step (D = 0 in an all-black image), and neither is a constant image.
    EXPECT_EQ(count_marked(ba::radiance_edge_mask(ImageF(16, 16, 1, 0.0f))), 0u);
    EXPECT_EQ(count_marked(ba::radiance_edge_mask(ImageF(16, 16, 3, 7.0f))), 0u);
}

TEST(AnalysisRadianceEdges, ThreeRegionsPartitionTheImage) {
    // Blocky luminance (8 x 8 blocks of random levels) and a G-buffer with random depth blocks.
    const int w = 96, h = 80;
    SplitMix64 rng(77);
    ImageF ref(w, h, 3), g = plane_gbuffer(w, h, 4.0f);
    std::vector<double> level(12 * 10), depth(12 * 10);
    for (double& v : level) v = rng.uniform() < 0.5 ? 1.0 : 1.0 + 2.0 * rng.uniform();
    for (double& v : depth) v = rng.uniform() < 0.7 ? 4.0 : 4.0 + rng.uniform();
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const std::size_t b = static_cast<std::size_t>(y / 8) * 12 + static_cast<std::size_t>(x / 8);
            for (int c = 0; c < 3; ++c) ref.at(x, y, c) = static_cast<float>(level[b] * (0.8 + 0.2 * c));
            g.at(x, y, 3) = static_cast<float>(depth[b]);
        }
    }
    const ImageF ge = ba::edge_mask(g, 3), re = ba::radiance_edge_mask(ref, 3);
    const ba::EdgeRegions r = ba::edge_regions(ge, re);
    std::size_t n[3] = {0, 0, 0};
    for (std::size_t p = 0; p < ge.pixel_count(); ++p) {
        const float a = r.gbuffer_edges.data[p], b = r.radiance_edges.data[p], c = r.flat.data[p];
        ASSERT_TRUE((a == 0.0f || a == 1.0f) && (b == 0.0f || b == 1.0f) && (c == 0.0f || c == 1.0f));
        ASSERT_EQ(a + b + c, 1.0f) << "pixel " << p;
        ASSERT_EQ(a, ge.data[p]);
        ASSERT_EQ(b, (re.data[p] > 0.5f && ge.data[p] < 0.5f) ? 1.0f : 0.0f);
        n[0] += a > 0.5f;
        n[1] += b > 0.5f;
        n[2] += c > 0.5f;
    }
    std::cout << "[ measured ] blocky scene " << w << "x" << h << ": gbuffer_edges " << n[0] << ", radiance_edges "
              << n[1] << ", flat " << n[2] << "\n";
    EXPECT_GT(n[0], 0u);
    EXPECT_GT(n[1], 0u);
    EXPECT_GT(n[2], 0u);
    EXPECT_EQ(n[0] + n[1] + n[2], static_cast<std::size_t>(w) * h);
    // The region MSEs weighted by their pixel counts add up to the whole image's.
    const ImageF err = white_noise(w, h, 78);
    const ImageF zero(w, h, 1, 0.0f);
    const double all = ba::error_metrics(err, zero).mse;
    double sum = 0.0;
    for (const ImageF* m : {&r.gbuffer_edges, &r.radiance_edges, &r.flat}) {
        const ba::ErrorMetrics e = ba::error_metrics(err, zero, m);
        sum += e.mse * static_cast<double>(e.pixels);
    }
    EXPECT_NEAR(sum / (static_cast<double>(w) * h), all, 1e-9 * all);
}

TEST(AnalysisRadianceEdges, RejectsBadInput) {
    const ImageF ok(8, 8, 1, 1.0f);
    expect_throws_invalid_argument([&] { ba::radiance_edge_mask(ok, -1); });
    expect_throws_invalid_argument([&] { ba::radiance_edge_mask(ok, 3, -0.1); });
    expect_throws_invalid_argument([&] { ba::radiance_edge_mask(ok, 3, std::numeric_limits<double>::quiet_NaN()); });
    expect_throws_invalid_argument([&] { ba::radiance_edge_mask(ok, 3, 0.2, -0.05); });
    expect_throws_invalid_input([] { ba::radiance_edge_mask(ImageF(8, 8, 2, 1.0f)); });
    expect_throws_invalid_input([] { ba::radiance_edge_mask(ImageF()); });
    ImageF nan = ok;
    nan.at(2, 2, 0) = std::numeric_limits<float>::quiet_NaN();
    expect_throws_invalid_input([&] { ba::radiance_edge_mask(nan); });
    expect_throws_invalid_input([&] { ba::edge_regions(ok, ImageF(8, 9, 1, 0.0f)); });
    expect_throws_invalid_input([&] { ba::edge_regions(ImageF(8, 8, 3, 0.0f), ok); });
}

// ---- error_metrics ------------------------------------------------------------------------------------

TEST(AnalysisErrorMetrics, WhiteNoiseSummary) {
    const int w = 256, h = 256;
    const ImageF n = white_noise(w, h, 14);
    ImageF ref(w, h, 3, 0.5f), img(w, h, 3);
    for (std::size_t p = 0; p < n.data.size(); ++p) {
        for (std::size_t c = 0; c < 3; ++c) img.data[p * 3 + c] = 0.5f + n.data[p];  // Y error = n
    }
    const ba::ErrorMetrics m = ba::error_metrics(img, ref);
    std::cout << "[ measured ] error_metrics(white 256x256): mse = " << m.mse << " pmse_s1 = " << m.pmse_s1
              << " pmse_s1_48 = " << m.pmse_s1_48 << " pmse_s2 = " << m.pmse_s2 << " lf_010 = " << m.lf_010
              << " lf_025 = " << m.lf_025 << " hf_lf_db = " << m.hf_lf_db << "\n";
    EXPECT_EQ(m.pixels, static_cast<std::size_t>(w) * h);
    EXPECT_NEAR(m.mse, kUniformVar, 0.02 * kUniformVar);
    EXPECT_NEAR(m.pmse_s1 / (m.mse * ba::gaussian_kernel_square_sum_2d(1.0)), 1.0, 0.05);
    EXPECT_NEAR(m.pmse_s2 / (m.mse * ba::gaussian_kernel_square_sum_2d(2.0)), 1.0, 0.08);
    EXPECT_GT(m.pmse_s1, m.pmse_s1_48);
    EXPECT_GT(m.pmse_s1_48, m.pmse_s2);
    EXPECT_NEAR(m.lf_010, 0.031, 0.01);
    EXPECT_NEAR(m.lf_025, 0.196, 0.01);
    EXPECT_NEAR(m.hf_lf_db, 10.0 * std::log10((1.0 - 0.196) / 0.196), 0.3);

    // 1-channel inputs are taken as luminance: same numbers.
    const ba::ErrorMetrics m1 = ba::error_metrics(ba::luminance(img), ba::luminance(ref));
    EXPECT_NEAR(m1.mse, m.mse, 1e-6 * m.mse);
    EXPECT_NEAR(m1.hf_lf_db, m.hf_lf_db, 1e-3);

    // High-passed error is bluer.
    const ImageF hp = high_pass(n, 2.0);
    const ba::ErrorMetrics mb = ba::error_metrics(hp, ImageF(w, h, 1, 0.0f));
    std::cout << "[ measured ] hf_lf_db of high-passed (sigma 2) noise = " << mb.hf_lf_db << "\n";
    EXPECT_GT(mb.hf_lf_db, m.hf_lf_db + 1.0);
}

TEST(AnalysisErrorMetrics, RegionRestrictsMeansAfterBlurringTheWholeImage) {
    const int w = 128, h = 128;
    ImageF img(w, h, 1, 0.0f), ref(w, h, 1, 0.0f), region(w, h, 1, 0.0f);
    // Error only in column 64; region = columns 0..63. The region's MSE is 0, its pMSE is not,
    // because the blur of the whole error image spills into column 63.
    for (int y = 0; y < h; ++y) img.at(64, y, 0) = 1.0f;
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < 64; ++x) region.at(x, y, 0) = 1.0f;
    }
    const ba::ErrorMetrics m = ba::error_metrics(img, ref, &region);
    EXPECT_EQ(m.pixels, static_cast<std::size_t>(64) * h);
    EXPECT_EQ(m.mse, 0.0);
    EXPECT_GT(m.pmse_s1, 0.0);
    const ba::ErrorMetrics all = ba::error_metrics(img, ref);
    EXPECT_NEAR(all.mse, 1.0 / 128.0, 1e-9);

    const ba::ErrorMetrics none = ba::error_metrics(img, ref, nullptr);
    EXPECT_EQ(none.pixels, static_cast<std::size_t>(w) * h);
    const ImageF empty_region(w, h, 1, 0.0f);
    const ba::ErrorMetrics e = ba::error_metrics(img, ref, &empty_region);
    EXPECT_EQ(e.pixels, 0u);
    EXPECT_TRUE(std::isnan(e.mse));
}

// ---- Input validation ---------------------------------------------------------------------------------

TEST(AnalysisValidation, SizeMismatchThrows) {
    const ImageF a(64, 64, 3), b(64, 32, 3), a1(64, 64, 1), b1(32, 64, 1);
    expect_throws_invalid_input([&] { ba::difference(a, b); });
    expect_throws_invalid_input([&] { ba::difference(a, a1); });  // channel mismatch
    expect_throws_invalid_input([&] { ba::error_metrics(a, b); });
    expect_throws_invalid_input([&] { ba::error_metrics(a, a1); });
    expect_throws_invalid_input([&] { ba::error_metrics(a, a, &b1); });
    expect_throws_invalid_input([&] { ba::whitened_low_frequency_fraction(a1, b1); });
    expect_throws_invalid_input([&] { ba::mc_sigma_luminance(a, b, 4.0); });
}

TEST(AnalysisValidation, WrongChannelsAndBadValuesThrow) {
    const ImageF one(64, 64, 1), two(64, 64, 2), three(64, 64, 3);
    expect_throws_invalid_input([&] { ba::luminance(one); });
    expect_throws_invalid_input([&] { ba::luminance(two); });
    expect_throws_invalid_input([&] { ba::mean_square(three); });
    expect_throws_invalid_input([&] { ba::pmse(three, 1.0); });
    expect_throws_invalid_input([&] { ba::low_frequency_fraction(three, 0.1); });
    expect_throws_invalid_input([&] { ba::radial_power_spectrum(three); });
    expect_throws_invalid_input([&] { ba::whitened_low_frequency_fraction(three, one); });
    expect_throws_invalid_input([&] { ba::error_metrics(two, two); });
    expect_throws_invalid_input([&] { ba::mean_square(ImageF()); });
    ImageF broken(4, 4, 1);
    broken.data.pop_back();
    expect_throws_invalid_input([&] { ba::mean_square(broken); });

    ImageF nan = one;
    nan.at(3, 7, 0) = std::numeric_limits<float>::quiet_NaN();
    expect_throws_invalid_input([&] { ba::mean_square(nan); });
    expect_throws_invalid_input([&] { ba::pmse(nan, 1.0); });
    expect_throws_invalid_input([&] { ba::low_frequency_fraction(nan, 0.1); });
    expect_throws_invalid_input([&] { ba::whitened_low_frequency_fraction(one, nan); });
    ImageF inf = three;
    inf.at(0, 0, 2) = std::numeric_limits<float>::infinity();
    expect_throws_invalid_input([&] { ba::luminance(inf); });
    expect_throws_invalid_input([&] { ba::error_metrics(inf, three); });

    expect_throws_invalid_argument([&] { ba::pmse(one, 0.0); });
    expect_throws_invalid_argument([&] { ba::low_frequency_fraction(one, -0.1); });
    expect_throws_invalid_argument([&] { ba::low_frequency_fraction(one, 0.1, 60); });
}

// ---- analyze: white noise and blue-noise anchors, several images, bias, plot (report.cpp) ------------

TEST(AnalysisAnalyze, WhiteNoiseErrorAnchors) {
    // White noise against a zero reference, the way `bnr analyze` measures it.
    const int w = 512, h = 512;
    const ImageF n = white_noise(w, h, 21);
    const ImageF zero(w, h, 1, 0.0f);
    const ba::ErrorMetrics m = ba::error_metrics(n, zero);
    std::cout << "[ measured ] analyze white 512x512: lf_010 = " << m.lf_010 << " lf_025 = " << m.lf_025
              << " hf_lf_db = " << m.hf_lf_db << "\n";
    // 64 px tiles: 792 of the 4095 non-DC bins lie below 0.25 (0.1934).
    EXPECT_GT(m.lf_025, 0.19);
    EXPECT_LT(m.lf_025, 0.20);
    EXPECT_NEAR(m.lf_010, 0.031, 0.004);

    // Whitened LF from a reference's moments: heteroscedastic noise e = sigma_MC(x) * unit noise.
    ImageF mean(w, h, 3, 0.5f), m2(w, h, 3);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const double sd = 0.05 + 0.9 * static_cast<double>(x) / w;  // per-channel std of one sample
            for (std::size_t c = 0; c < 3; ++c)
                m2.data[(static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x)) * 3 + c] =
                    static_cast<float>(0.25 + sd * sd);
        }
    }
    const double spp = 4.0;
    const ImageF sigma = ba::mc_sigma_luminance(mean, m2, spp);
    ImageF e(w, h, 1);
    for (std::size_t i = 0; i < e.data.size(); ++i)
        e.data[i] = static_cast<float>(n.data[i] * std::sqrt(12.0) * sigma.data[i]);
    const double wlf = ba::whitened_low_frequency_fraction(e, sigma);
    std::cout << "[ measured ] analyze whitened LF of heteroscedastic white noise = " << wlf << "\n";
    EXPECT_NEAR(wlf, 1.0, 0.05);
}

TEST(AnalysisAnalyze, BuiltinBlueNoiseMaskIsFarBelowWhite) {
    const bnr::Mask& mask = bnr::Mask::builtin();
    ImageF e(mask.width(), mask.height(), 1);
    for (int y = 0; y < mask.height(); ++y)
        for (int x = 0; x < mask.width(); ++x)
            e.data[static_cast<std::size_t>(y) * static_cast<std::size_t>(mask.width()) + static_cast<std::size_t>(x)] =
                mask.at(x, y, 0) - 0.5f;
    const ba::ErrorMetrics m = ba::error_metrics(e, ImageF(e.width, e.height, 1, 0.0f));
    const double wlf = ba::whitened_low_frequency_fraction(e, ImageF(e.width, e.height, 1, 1.0f));
    const std::vector<double> spec = ba::radial_power_spectrum(e);
    std::cout << "[ measured ] builtin mask channel 0 - 0.5 (" << e.width << "x" << e.height
              << "): lf_010 = " << m.lf_010 << " lf_025 = " << m.lf_025 << " hf_lf_db = " << m.hf_lf_db
              << " wlf = " << wlf << " spectrum bin 2 = " << spec[2] << " bin 24 = " << spec[24] << "\n";
    EXPECT_LT(m.lf_025, 0.05);  // white: 0.193
    EXPECT_LT(m.lf_010, 0.005); // white: 0.031
    EXPECT_GT(m.hf_lf_db, 12.0); // white: 6.1
    EXPECT_LT(wlf, 0.1);        // white: 1
    EXPECT_LT(spec[2], 0.1);
    EXPECT_GT(spec[24], 1.0);
    // Variance of the exact-rank uniform marginal.
    EXPECT_NEAR(m.mse, kUniformVar, 1e-3);
}

TEST(AnalysisAnalyze, LuminanceErrorMeanAndAverage) {
    const int w = 64, h = 64;
    const ImageF n = white_noise(w, h, 5);
    ImageF ref(w, h, 3, 0.25f), img(w, h, 3);
    for (std::size_t p = 0; p < n.data.size(); ++p)
        for (std::size_t c = 0; c < 3; ++c) img.data[p * 3 + c] = 0.25f + n.data[p];
    const ImageF e = ba::luminance_error(img, ref);
    ASSERT_EQ(e.channels, 1);
    const ba::ErrorMetrics a = ba::error_metrics(img, ref);
    const ba::ErrorMetrics b = ba::error_metrics(e, ImageF(w, h, 1, 0.0f));
    EXPECT_NEAR(a.mse, b.mse, 1e-9);
    EXPECT_NEAR(a.lf_025, b.lf_025, 1e-9);
    expect_throws_invalid_input([&] { ba::luminance_error(img, ImageF(w, h + 1, 3, 0.0f)); });

    const ImageF m = ba::mean_image({ImageF(w, h, 1, 1.0f), ImageF(w, h, 1, 3.0f)});
    EXPECT_FLOAT_EQ(m.data[17], 2.0f);
    expect_throws_invalid_argument([] { ba::mean_image({}); });
    expect_throws_invalid_input([&] { ba::mean_image({ImageF(w, h, 1, 1.0f), ImageF(w, h + 1, 1, 1.0f)}); });

    ba::ErrorMetrics x, y;
    x.mse = 1.0;
    y.mse = 3.0;
    x.lf_025 = 0.1;
    y.lf_025 = 0.3;
    x.pixels = y.pixels = 7;
    const ba::ErrorMetrics av = ba::average({x, y});
    EXPECT_DOUBLE_EQ(av.mse, 2.0);
    EXPECT_DOUBLE_EQ(av.lf_025, 0.2);
    EXPECT_EQ(av.pixels, 7u);
    expect_throws_invalid_argument([] { ba::average({}); });
}

TEST(AnalysisAnalyze, BiasOfIndependentSeedsAndOfAnOffset) {
    const int w = 256, h = 256, k = 16;
    std::vector<ImageF> errs, shifted;
    double pmse_sum = 0.0;
    for (int i = 0; i < k; ++i) {
        errs.push_back(white_noise(w, h, 100 + static_cast<std::uint64_t>(i)));
        pmse_sum += ba::pmse(errs.back(), 1.0);
        ImageF s = errs.back();
        for (float& v : s.data) v += 0.1f;
        shifted.push_back(std::move(s));
    }
    const double pmse_mean = pmse_sum / k;
    const double b = ba::bias_pmse(errs);
    const double bs = ba::bias_pmse(shifted);
    std::cout << "[ measured ] bias of " << k << " white seeds: " << b << " = " << b / pmse_mean
              << " x pMSE (expected 1/" << k << "); with a 0.1 offset: " << bs << "\n";
    EXPECT_NEAR(b / pmse_mean, 1.0 / k, 0.2 / k);
    EXPECT_NEAR(bs, 0.01 + b, 1e-4);
    // Region: the left half only.
    ImageF region(w, h, 1, 0.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w / 2; ++x) region.data[static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x)] = 1.0f;
    EXPECT_NEAR(ba::bias_pmse(shifted, 1.0, &region), 0.01 + b, 2e-4);
    const ImageF empty(w, h, 1, 0.0f);
    EXPECT_TRUE(std::isnan(ba::bias_pmse(errs, 1.0, &empty)));
    expect_throws_invalid_argument([] { ba::bias_pmse({}); });
}

TEST(AnalysisAnalyze, SpectrumPlot) {
    const ImageF n = white_noise(128, 128, 3);
    const std::vector<double> s = ba::radial_power_spectrum(n);
    const std::vector<std::uint8_t> px =
        ba::plot_radial_spectra({{s, 31, 119, 180}, {std::vector<double>(s.size(), 0.5), 214, 39, 40}}, 64, 320, 200);
    ASSERT_EQ(px.size(), 320u * 200u * 3u);
    std::size_t white = 0, blue = 0, red = 0, black = 0;
    for (std::size_t i = 0; i < px.size(); i += 3) {
        if (px[i] == 255 && px[i + 1] == 255 && px[i + 2] == 255) ++white;
        if (px[i] == 31 && px[i + 1] == 119 && px[i + 2] == 180) ++blue;
        if (px[i] == 214 && px[i + 1] == 39 && px[i + 2] == 40) ++red;
        if (px[i] == 0 && px[i + 1] == 0 && px[i + 2] == 0) ++black;
    }
    EXPECT_GT(white, px.size() / 3 / 2);
    EXPECT_GT(blue, 200u);
    EXPECT_GT(red, 200u);
    EXPECT_GT(black, 300u);  // the axes
    expect_throws_invalid_argument([&] { ba::plot_radial_spectra({}, 64, 10, 10); });
    expect_throws_invalid_argument([&] { ba::plot_radial_spectra({}, 48, 320, 200); });
}

// ---- analyze(): the report of `bnr analyze` on in-memory images (analyze.cpp) ---------------------------

namespace {

// The number after the keys found one after another in js ("all", "image", "mse": the first "mse"
// after the first "image" after "all"); NaN if a key is missing or the value is null.
double json_field(const std::string& js, const std::vector<std::string>& keys) {
    std::size_t pos = 0;
    for (const std::string& k : keys) {
        pos = js.find("\"" + k + "\": ", pos);
        if (pos == std::string::npos) return std::numeric_limits<double>::quiet_NaN();
        pos += k.size() + 4;
    }
    char* end = nullptr;
    const double v = std::strtod(js.c_str() + pos, &end);
    return end == js.c_str() + pos ? std::numeric_limits<double>::quiet_NaN() : v;
}

// `base` plus white noise in every channel (a noise image of one channel per channel of `base`:
// found by AddressSanitizer, this once read past a one-channel noise image).
ImageF plus_noise(const ImageF& base, std::uint64_t seed, double scale) {
    const ImageF n = white_noise(base.width * base.channels, base.height, seed, scale);
    ImageF out = base;
    for (std::size_t i = 0; i < out.data.size(); ++i) out.data[i] += n.data[i];
    return out;
}

}  // namespace

TEST(AnalysisReport, MseAndPmseRatioAgainstTheInput) {
    const int w = 64, h = 64;
    ba::AnalyzeInputs in;
    in.reference = ImageF(w, h, 1, 0.5f);
    in.images.push_back(plus_noise(in.reference, 31, 0.2));
    in.input = plus_noise(in.reference, 32, 1.0);
    in.image_names = {"ours.exr"};
    in.reference_name = "ref.exr";
    in.input_name = "mc.exr";
    const ba::AnalyzeResult r = ba::analyze(in);

    const ImageF e = ba::luminance_error(in.images[0], in.reference);
    const ImageF ei = ba::luminance_error(*in.input, in.reference);
    const double mse = ba::mean_square(e), mse_in = ba::mean_square(ei);
    const double pmse = ba::pmse(e, 1.0), pmse_in = ba::pmse(ei, 1.0);
    EXPECT_NEAR(mse, 0.04 / 12.0, 0.1 * 0.04 / 12.0);  // uniform noise of width 0.2
    EXPECT_NE(r.json.find("\"image\": \"ours.exr\",\n  \"images\": 1,\n  \"reference\": \"ref.exr\",\n  \"input\": \"mc.exr\""),
              std::string::npos)
        << r.json;
    EXPECT_NEAR(json_field(r.json, {"all", "image", "mse"}), mse, 1e-8 * mse);
    EXPECT_NEAR(json_field(r.json, {"all", "image", "pmse_s1"}), pmse, 1e-8 * pmse);
    EXPECT_NEAR(json_field(r.json, {"all", "input", "mse"}), mse_in, 1e-8 * mse_in);
    EXPECT_NEAR(json_field(r.json, {"all", "ratio", "mse"}), mse / mse_in, 1e-8);
    EXPECT_NEAR(json_field(r.json, {"all", "ratio", "pmse_s1"}), pmse / pmse_in, 1e-8);
    EXPECT_NEAR(json_field(r.json, {"all", "ratio", "mse"}), 0.04, 0.01);  // (0.2 / 1)^2
    EXPECT_EQ(json_field(r.json, {"all", "image", "pixels"}), 4096.0);
    EXPECT_NEAR(json_field(r.json, {"all", "image", "mean_luminance"}), 0.5, 0.01);
    EXPECT_EQ(r.json.find("bias"), std::string::npos);
    EXPECT_EQ(r.json.find("wlf"), std::string::npos);
    EXPECT_EQ(r.json.find("edge"), std::string::npos);
    EXPECT_EQ(r.json.back(), '\n');
    EXPECT_EQ(r.table.rfind("| region | pixels | mse | pmse_s1 | mse ratio | pmse_s1 ratio |\n", 0), 0u) << r.table;
    ASSERT_EQ(r.errors.size(), 1u);
    EXPECT_EQ(r.errors[0].data, e.data);
    EXPECT_EQ(r.input_error.data, ei.data);

    const ba::AnalyzeSpectra s = ba::analyze_spectra(r);
    EXPECT_EQ(s.tile, 64);
    EXPECT_EQ(s.image.size(), s.input.size());
    EXPECT_EQ(ba::spectra_csv(s).rfind("f_lo,f_hi,frequency,image,input\n0,0.015625,0.0078125,", 0), 0u);
    EXPECT_EQ(ba::spectra_plot(s, 320, 200).size(), 320u * 200u * 3u);
}

TEST(AnalysisReport, SeedsRegionsAndWhitenedLf) {
    const int w = 64, h = 64;
    ba::AnalyzeInputs in;
    in.reference = ImageF(w, h, 3, 0.5f);
    for (std::uint64_t k = 0; k < 2; ++k) in.images.push_back(plus_noise(in.reference, 40 + k, 0.2));
    in.input = plus_noise(in.reference, 50, 1.0);
    ImageF nd(w, h, 4, 0.0f), em(w, h, 3, 0.0f);
    for (std::size_t p = 0; p < nd.pixel_count(); ++p) {
        nd.data[p * 4 + 2] = 1.0f;
        nd.data[p * 4 + 3] = p % static_cast<std::size_t>(w) < 32 ? 1.0f : 2.0f;  // depth step at x = 32
    }
    for (int c = 0; c < 3; ++c) em.at(10, 10, c) = 1.0f;
    in.normal_depth = nd;
    in.emission = em;
    in.reference_m2 = ImageF(w, h, 3, 0.5f * 0.5f + 0.01f);
    ba::AnalyzeOptions o;
    o.spp = 4.0;
    const ba::AnalyzeResult r = ba::analyze(in, o);
    EXPECT_NE(r.json.find("\"image\": [\"\", \"\"],\n  \"images\": 2,"), std::string::npos) << r.json;
    EXPECT_EQ(json_field(r.json, {"spp"}), 4.0);
    // Edge: columns 28..35 (radius 3 around the depth step at 31 | 32); outside the emitter: 5 x 5 off.
    EXPECT_EQ(json_field(r.json, {"gbuffer_edges", "image", "pixels"}), 8.0 * h);
    EXPECT_EQ(json_field(r.json, {"radiance_edges", "image", "pixels"}), 0.0);
    EXPECT_EQ(json_field(r.json, {"flat", "image", "pixels"}), 56.0 * h);
    EXPECT_EQ(json_field(r.json, {"outside_emitters", "image", "pixels"}), 4096.0 - 25.0);
    EXPECT_TRUE(std::isfinite(json_field(r.json, {"all", "image", "wlf"})));
    EXPECT_TRUE(std::isfinite(json_field(r.json, {"all", "ratio", "wlf"})));
    const double bias = ba::bias_pmse(r.errors, 1.0);
    EXPECT_NEAR(json_field(r.json, {"all", "bias", "pmse_s1"}), bias, 1e-8 * bias);
    EXPECT_NEAR(json_field(r.json, {"all", "bias", "relative"}),
                bias / ba::pmse(ba::luminance_error(*in.input, in.reference), 1.0), 1e-7);

    // Bad inputs: a size mismatch, a missing spp with moments, names that do not match the images.
    ba::AnalyzeInputs bad = in;
    bad.input = ImageF(w, h + 1, 3, 0.5f);
    expect_throws_invalid_input([&] { ba::analyze(bad); });
    expect_throws_invalid_argument([&] { ba::analyze(in); });
    bad = in;
    bad.image_names = {"one"};
    expect_throws_invalid_argument([&] { ba::analyze(bad, o); });
    expect_throws_invalid_argument([&] { ba::analyze(ba::AnalyzeInputs{}); });
}

// ---- Image statistics, the emitter region (regions.cpp) ------------------------------------------------

TEST(AnalysisImageStats, MeanLuminanceAndNegativesOfRgb) {
    // 3 x 2, RGB: Y = 0.2126 R + 0.7152 G + 0.0722 B per pixel, negatives in R, G and B.
    ImageF img(3, 2, 3);
    const float px[6][3] = {{1, 1, 1}, {2, 0, 0}, {0, 4, 0}, {-1, 1, 1}, {1, -0.5f, 1}, {0.5f, 0.5f, -2}};
    for (int p = 0; p < 6; ++p)
        for (int c = 0; c < 3; ++c) img.data[static_cast<std::size_t>(p) * 3 + static_cast<std::size_t>(c)] = px[p][c];
    auto y = [&](int p) { return 0.2126 * px[p][0] + 0.7152 * px[p][1] + 0.0722 * px[p][2]; };
    double sum = 0.0;
    for (int p = 0; p < 6; ++p) sum += y(p);
    const ba::ImageStats s = ba::image_stats(img);
    EXPECT_EQ(s.pixels, 6u);
    EXPECT_NEAR(s.mean_luminance, sum / 6.0, 1e-12);
    EXPECT_NEAR(s.mean_luminance, (1.0 + 0.4252 + 2.8608 + 0.5748 - 0.0728 + 0.3195) / 6.0, 1e-12);
    EXPECT_DOUBLE_EQ(s.negative_fraction, 0.5);  // pixels 3, 4, 5

    // A region: pixels 0, 2 and 5 (one negative).
    ImageF region(3, 2, 1, 0.0f);
    region.data[0] = region.data[2] = region.data[5] = 1.0f;
    region.data[3] = 0.5f;  // not > 0.5: outside
    const ba::ImageStats r = ba::image_stats(img, &region);
    EXPECT_EQ(r.pixels, 3u);
    EXPECT_NEAR(r.mean_luminance, (y(0) + y(2) + y(5)) / 3.0, 1e-12);
    EXPECT_DOUBLE_EQ(r.negative_fraction, 1.0 / 3.0);

    // A fourth channel (alpha) is ignored, for the luminance and for the negatives.
    ImageF rgba(3, 2, 4);
    for (int p = 0; p < 6; ++p) {
        for (int c = 0; c < 3; ++c) rgba.data[static_cast<std::size_t>(p) * 4 + static_cast<std::size_t>(c)] = px[p][c];
        rgba.data[static_cast<std::size_t>(p) * 4 + 3] = -5.0f;
    }
    const ba::ImageStats a = ba::image_stats(rgba);
    EXPECT_NEAR(a.mean_luminance, s.mean_luminance, 1e-12);
    EXPECT_DOUBLE_EQ(a.negative_fraction, 0.5);

    // Empty region: NaN, no pixels.
    const ImageF none(3, 2, 1, 0.0f);
    const ba::ImageStats e = ba::image_stats(img, &none);
    EXPECT_EQ(e.pixels, 0u);
    EXPECT_TRUE(std::isnan(e.mean_luminance));
    EXPECT_TRUE(std::isnan(e.negative_fraction));
}

TEST(AnalysisImageStats, LuminanceImagesAveragesAndBadInput) {
    ImageF y(4, 1, 1);
    y.data = {1.0f, -2.0f, 3.0f, 0.0f};  // 0 is not negative
    const ba::ImageStats s = ba::image_stats(y);
    EXPECT_DOUBLE_EQ(s.mean_luminance, 0.5);
    EXPECT_DOUBLE_EQ(s.negative_fraction, 0.25);

    ba::ImageStats a, b;
    a.mean_luminance = 1.0;
    b.mean_luminance = 2.0;
    a.negative_fraction = 0.0;
    b.negative_fraction = 0.5;
    a.pixels = b.pixels = 9;
    const ba::ImageStats av = ba::average_stats({a, b});
    EXPECT_DOUBLE_EQ(av.mean_luminance, 1.5);
    EXPECT_DOUBLE_EQ(av.negative_fraction, 0.25);
    EXPECT_EQ(av.pixels, 9u);
    expect_throws_invalid_argument([] { ba::average_stats({}); });

    expect_throws_invalid_input([] { ba::image_stats(ImageF(4, 4, 2, 1.0f)); });
    expect_throws_invalid_input([] { ba::image_stats(ImageF()); });
    ImageF nan = y;
    nan.data[2] = std::numeric_limits<float>::quiet_NaN();
    expect_throws_invalid_input([&] { ba::image_stats(nan); });
    const ImageF wrong(4, 2, 1, 1.0f);
    expect_throws_invalid_input([&] { ba::image_stats(y, &wrong); });
}

TEST(AnalysisEmitters, ChebyshevSquareAroundEmittingPixels) {
    const int w = 11, h = 9;
    ImageF em(w, h, 3, 0.0f);
    auto set = [&](int x, int y, float r, float g, float b) {
        em.at(x, y, 0) = r;
        em.at(x, y, 1) = g;
        em.at(x, y, 2) = b;
    };
    set(5, 4, 0.0f, 0.0f, 2.0f);   // Y = 0.1444 > 0: emits
    set(9, 0, -1.0f, 0.0f, 0.0f);  // Y < 0: does not emit
    set(0, 8, 1.0f, -1.0f, 0.0f);  // Y = 0.2126 - 0.7152 < 0: does not emit
    const ImageF m = ba::outside_emitters_mask(em);  // radius 2
    ASSERT_EQ(m.channels, 1);
    std::size_t outside = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const bool near = std::max(std::abs(x - 5), std::abs(y - 4)) <= 2;
            EXPECT_EQ(m.at(x, y, 0), near ? 0.0f : 1.0f) << "pixel " << x << ", " << y;
            outside += m.at(x, y, 0) > 0.5f ? 1 : 0;
        }
    EXPECT_EQ(outside, static_cast<std::size_t>(w * h - 25));
    // The corner (3, 2) is at Chebyshev distance 2 (Euclidean 2.83): near; (2, 4) at 3: outside.
    EXPECT_EQ(m.at(3, 2, 0), 0.0f);
    EXPECT_EQ(m.at(2, 4, 0), 1.0f);

    // Radius 0: only the emitting pixel; radius 3 grows the square to 7 x 7.
    const ImageF m0 = ba::outside_emitters_mask(em, 0);
    const ImageF m3 = ba::outside_emitters_mask(em, 3);
    std::size_t out0 = 0, out3 = 0;
    for (std::size_t i = 0; i < m0.data.size(); ++i) {
        out0 += m0.data[i] > 0.5f ? 1 : 0;
        out3 += m3.data[i] > 0.5f ? 1 : 0;
    }
    EXPECT_EQ(out0, static_cast<std::size_t>(w * h - 1));
    EXPECT_EQ(m0.at(5, 4, 0), 0.0f);
    EXPECT_EQ(out3, static_cast<std::size_t>(w * h - 49));

    // An emitter at the corner: the square is cut by the border (3 x 3 inside the image).
    ImageF corner(w, h, 1, 0.0f);
    corner.at(0, 0, 0) = 0.5f;
    const ImageF mc = ba::outside_emitters_mask(corner, 2);
    std::size_t outc = 0;
    for (float v : mc.data) outc += v > 0.5f ? 1 : 0;
    EXPECT_EQ(outc, static_cast<std::size_t>(w * h - 9));
    // Nothing emits: every pixel is outside.
    const ImageF dark = ba::outside_emitters_mask(ImageF(w, h, 3, 0.0f));
    for (float v : dark.data) ASSERT_EQ(v, 1.0f);

    expect_throws_invalid_argument([&] { ba::outside_emitters_mask(em, -1); });
    expect_throws_invalid_input([&] { ba::outside_emitters_mask(ImageF(w, h, 2, 1.0f)); });
    ImageF bad = em;
    bad.at(1, 1, 1) = std::numeric_limits<float>::infinity();
    expect_throws_invalid_input([&] { ba::outside_emitters_mask(bad); });
}

TEST(AnalysisEmitters, OutsideMseAndStatisticsOfAKnownScene) {
    // 16 x 16, reference Y = 1, one emitter at (4, 4): the 5 x 5 square around it (25 px) has error 2,
    // the 231 pixels outside it have error 0.5, except three with error -0.25.
    const int w = 16, h = 16;
    ImageF em(w, h, 3, 0.0f);
    for (int c = 0; c < 3; ++c) em.at(4, 4, c) = 1.0f;
    const ImageF outside = ba::outside_emitters_mask(em, 2);
    const ImageF ref(w, h, 1, 1.0f);
    ImageF img(w, h, 1, 1.5f);
    for (int y = 2; y <= 6; ++y)
        for (int x = 2; x <= 6; ++x) img.at(x, y, 0) = 3.0f;
    img.at(10, 0, 0) = img.at(11, 0, 0) = img.at(15, 15, 0) = 0.75f;
    const ba::ErrorMetrics m = ba::error_metrics(img, ref, &outside);
    EXPECT_EQ(m.pixels, 231u);
    EXPECT_NEAR(m.mse, (228 * 0.25 + 3 * 0.0625) / 231.0, 1e-9);
    const ba::ErrorMetrics all = ba::error_metrics(img, ref);
    EXPECT_NEAR(all.mse, (228 * 0.25 + 3 * 0.0625 + 25 * 4.0) / 256.0, 1e-9);
    const ba::ImageStats s = ba::image_stats(img, &outside);
    EXPECT_NEAR(s.mean_luminance, (228 * 1.5 + 3 * 0.75) / 231.0, 1e-12);
    EXPECT_EQ(s.negative_fraction, 0.0);
    // The energy of the image against an input of Y = 1.25 everywhere: mean Y / 1.25 - 1.
    const ba::ImageStats si = ba::image_stats(img), sc = ba::image_stats(ImageF(w, h, 1, 1.25f));
    EXPECT_NEAR(si.mean_luminance / sc.mean_luminance - 1.0, (228 * 1.5 + 3 * 0.75 + 25 * 3.0) / 256.0 / 1.25 - 1.0,
                1e-12);
}

// With BNR_ANALYZE_EMITTER_OUT (a folder) set, writes the 16 x 16 scene of the CLI tests of
// `bnr analyze` with an emitter (tests/cli_tests.cmake): reference.exr (grey 1), input.exr (grey
// 1.25), image.exr (grey 3 within 2 px of the emitter at (4, 4), 1.5 elsewhere; (4, 4) is (3, 3, -1)
// and (10..12, 0) are (-0.5, 1.5, 1.5)), and the G-buffers gbuffer.exr (normal, depth, emission:
// (1, 1, 1) at (4, 4), (-1, 0, 0) at (12, 12), which does not emit), gbuffer_emission_only.exr (the
// emission alone), gbuffer_emission_r.exr (normal, depth, emission.R only) and
// gbuffer_no_emission.exr (normal, depth), and reference_step.exr (grey 1 in columns 0..7, grey 2 in
// 8..15: a radiance step of 1 / (3 + 0.05 * 1.5) = 0.325, whose 3 px disc covers columns 4..11, 128 px,
// with no G-buffer edge in any of the G-buffers). Skipped otherwise.
TEST(AnalysisCliFixture, WriteEmitterScene) {
    const char* out = std::getenv("BNR_ANALYZE_EMITTER_OUT");
    if (!out) GTEST_SKIP() << "only used by the CLI tests";
    const std::string dir = out;
    std::filesystem::create_directories(dir);
    const int w = 16, h = 16;
    auto grey = [&](float v) {
        ImageF im(w, h, 3, v);
        return im;
    };
    auto write = [&](const std::string& name, const ImageF& im, const std::vector<std::string>& names) {
        bnr::io::ExrImage ex;
        ex.add(im, names);
        bnr::io::write_exr(dir + "/" + name, ex);
    };
    write("reference.exr", grey(1.0f), {"R", "G", "B"});
    write("input.exr", grey(1.25f), {"R", "G", "B"});
    ImageF step = grey(1.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 8; x < w; ++x)
            for (int c = 0; c < 3; ++c) step.at(x, y, c) = 2.0f;
    write("reference_step.exr", step, {"R", "G", "B"});
    ImageF img = grey(1.5f);
    for (int y = 2; y <= 6; ++y)
        for (int x = 2; x <= 6; ++x)
            for (int c = 0; c < 3; ++c) img.at(x, y, c) = 3.0f;
    img.at(4, 4, 2) = -1.0f;
    for (int x = 10; x <= 12; ++x) img.at(x, 0, 0) = -0.5f;
    write("image.exr", img, {"R", "G", "B"});

    ImageF normal(w, h, 3, 0.0f), depth(w, h, 1, 1.0f), em(w, h, 3, 0.0f);
    for (std::size_t p = 0; p < normal.pixel_count(); ++p) normal.data[p * 3 + 2] = 1.0f;
    for (int c = 0; c < 3; ++c) em.at(4, 4, c) = 1.0f;
    em.at(12, 12, 0) = -1.0f;
    ImageF em_r(w, h, 1, 0.0f);
    em_r.at(4, 4, 0) = 1.0f;
    bnr::io::ExrImage full, only, red, none;
    for (bnr::io::ExrImage* ex : {&full, &red, &none}) {
        ex->add(normal, {"normal.X", "normal.Y", "normal.Z"});
        ex->add(depth, {"depth"});
    }
    full.add(em, {"emission.R", "emission.G", "emission.B"});
    only.add(em, {"emission.R", "emission.G", "emission.B"});
    red.add(em_r, {"emission.R"});
    bnr::io::write_exr(dir + "/gbuffer.exr", full);
    bnr::io::write_exr(dir + "/gbuffer_emission_only.exr", only);
    bnr::io::write_exr(dir + "/gbuffer_emission_r.exr", red);
    bnr::io::write_exr(dir + "/gbuffer_no_emission.exr", none);
}
