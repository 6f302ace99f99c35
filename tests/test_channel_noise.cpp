// The remap's noise across colour channels and its variance estimate:
// - ChannelMode::Matched correlates the channels' mask values as much as the frame's own noise is
//   correlated, so the *luminance* error variance stays the MC error's (Shared overshoots it,
//   Decorrelated undershoots it, by the amounts the correlation predicts);
// - VarianceEstimate::WithinPixel does not count an edge that no G-buffer term sees as variance
//   (Pooled does, which is what the test shows it can tell apart).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "bnr/reconstructor.hpp"
#include "bnr/settings.hpp"
#include "bnr/synthetic/rng.hpp"
#include "bnr_math.h"
#include "support/gpu_test.hpp"

namespace bnr::test {
namespace {

constexpr double kLum[3] = {0.2126, 0.7152, 0.0722};

double gaussian(synthetic::SplitMix64& rng) {
    const double u1 = rng.uniform(), u2 = rng.uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

TEST(ChannelNoiseMath, NormalCdfMatchesErfc) {
    double worst = 0.0;
    for (double x = -6.0; x <= 6.0; x += 0.01) worst = std::max(worst, std::abs(math::normal_cdf(x) - 0.5 * std::erfc(-x / std::sqrt(2.0))));
    EXPECT_LT(worst, 2e-7);
}

TEST(ChannelNoiseMath, ChannelCorrelationRecoversACommonCorrelation) {
    const double sd[3] = {0.3, 0.5, 0.2};
    for (double r : {0.0, 0.3, 0.7, 1.0}) {
        double by = 0.0;
        for (int c = 0; c < 3; ++c)
            for (int d = 0; d < 3; ++d) by += kLum[c] * kLum[d] * (c == d ? 1.0 : r) * sd[c] * sd[d];
        EXPECT_NEAR(math::channel_correlation(math::real3(sd[0] * sd[0], sd[1] * sd[1], sd[2] * sd[2]), by, math::real3(1.0)), r, 1e-12);
    }
    // Undetermined (one channel only) and out-of-range inputs stay in [0, 1].
    const math::real3 scale(1.0);
    EXPECT_EQ(math::channel_correlation(math::real3(0.0, 1.0, 0.0), 0.5, scale), 1.0);
    EXPECT_EQ(math::channel_correlation(math::real3(1.0, 1.0, 1.0), 10.0, scale), 1.0);
    EXPECT_EQ(math::channel_correlation(math::real3(1.0, 1.0, 1.0), 0.0, scale), 0.0);
    // A spread at float-rounding level relative to the sums is no spread: undetermined.
    EXPECT_EQ(math::channel_correlation(math::real3(1e-6, 1e-6, 1e-6), 0.0, math::real3(1.0)), 1.0);
}

// The copula keeps each channel's values uniform and correlates two channels by r (Pearson).
TEST(ChannelNoiseMath, CorrelatedMaskValuesAreUniformWithCorrelationR) {
    synthetic::SplitMix64 rng{7};
    for (double r : {0.25, 0.5, 0.9}) {
        const int n = 200000;
        double s1 = 0, s2 = 0, s11 = 0, s22 = 0, s12 = 0;
        for (int i = 0; i < n; ++i) {
            const double shared = rng.uniform();
            const double a = math::correlated_mask_value(shared, rng.uniform(), r, 1e9);
            const double b = math::correlated_mask_value(shared, rng.uniform(), r, 1e9);
            ASSERT_TRUE(a >= 0.0 && a <= 1.0 && b >= 0.0 && b <= 1.0);
            s1 += a, s2 += b, s11 += a * a, s22 += b * b, s12 += a * b;
        }
        const double m1 = s1 / n, m2 = s2 / n;
        const double v1 = s11 / n - m1 * m1, v2 = s22 / n - m2 * m2;
        const double corr = (s12 / n - m1 * m2) / std::sqrt(v1 * v2);
        EXPECT_NEAR(m1, 0.5, 0.003) << "r = " << r;
        EXPECT_NEAR(v1 * 12.0, 1.0, 0.01) << "r = " << r;
        EXPECT_NEAR(corr, r, 0.01) << "r = " << r;
    }
    EXPECT_EQ(math::correlated_mask_value(0.3, 0.8, 1.0, 16384.0), 0.3);
    EXPECT_EQ(math::correlated_mask_value(0.3, 0.8, 0.0, 16384.0), 0.8);
    // Never beyond the mask's own extremes: two top texels mixed stay at the top texel's value.
    const double top = 1.0 - 0.5 / 16384.0;
    EXPECT_EQ(math::correlated_mask_value(top, top, 0.5, 16384.0), top);
    EXPECT_EQ(math::correlated_mask_value(1.0 - top, 1.0 - top, 0.5, 16384.0), 1.0 - top);
}

// A flat plane whose samples are x_c = mu_c (1 + s (sqrt(r) z0 + sqrt(1 - r) z_c)): every channel
// has the same relative noise and the channels correlate by r.
struct FlatFrame {
    ImageF mean, m2, normal_depth;
    double mu[3] = {0.5, 0.4, 0.3};
};

FlatFrame flat_frame(int size, int spp, double r, double s, std::uint64_t seed, bool step_edge = false) {
    FlatFrame f{ImageF(size, size, 4), ImageF(size, size, 4), ImageF(size, size, 4)};
    synthetic::SplitMix64 rng{seed};
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            // An edge no G-buffer shows: the mean steps up, the noise stays the same.
            const double offset = step_edge && x >= size / 2 ? 3.0 : 0.0;
            double sum[3] = {0, 0, 0}, sum2[3] = {0, 0, 0};
            for (int k = 0; k < spp; ++k) {
                const double z0 = gaussian(rng);
                for (int c = 0; c < 3; ++c) {
                    const double v = f.mu[c] * (1.0 + offset + s * (std::sqrt(r) * z0 + std::sqrt(1.0 - r) * gaussian(rng)));
                    sum[c] += v;
                    sum2[c] += v * v;
                }
            }
            for (int c = 0; c < 3; ++c) {
                f.mean.at(x, y, c) = static_cast<float>(sum[c] / spp);
                f.m2.at(x, y, c) = static_cast<float>(sum2[c] / spp);
            }
            f.mean.at(x, y, 3) = f.m2.at(x, y, 3) = 1.0f;
            f.normal_depth.at(x, y, 2) = 1.0f;
            f.normal_depth.at(x, y, 3) = 2.0f;
        }
    return f;
}

HostFrame host_frame(const FlatFrame& f, int spp) {
    HostFrame frame;
    frame.mean = &f.mean;
    frame.second_moment = &f.m2;
    frame.normal_depth = &f.normal_depth;
    frame.spp = static_cast<float>(spp);
    return frame;
}

class ChannelNoise : public GpuTest {};

// Luminance MSE of bnr over that of MC, and the worst per-channel MSE ratio's distance from 1.
struct Ratios {
    double luminance, channel_worst;
};

Ratios mse_ratios(const FlatFrame& f, const HostResult& r) {
    double mc_y = 0, ours_y = 0, mc_c[3] = {0, 0, 0}, ours_c[3] = {0, 0, 0};
    const int w = f.mean.width, h = f.mean.height;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double ey_mc = 0, ey_ours = 0;
            for (int c = 0; c < 3; ++c) {
                const double e_mc = f.mean.at(x, y, c) - f.mu[c], e_ours = r.color.at(x, y, c) - f.mu[c];
                mc_c[c] += e_mc * e_mc;
                ours_c[c] += e_ours * e_ours;
                ey_mc += kLum[c] * e_mc;
                ey_ours += kLum[c] * e_ours;
            }
            mc_y += ey_mc * ey_mc;
            ours_y += ey_ours * ey_ours;
        }
    Ratios out{ours_y / mc_y, 0.0};
    for (int c = 0; c < 3; ++c) out.channel_worst = std::max(out.channel_worst, std::abs(ours_c[c] / mc_c[c] - 1.0));
    return out;
}

TEST_F(ChannelNoise, MatchedKeepsTheLuminanceErrorVariance) {
    const int size = 128, spp = 4;
    for (double r : {0.2, 0.5, 0.9}) {
        FlatFrame f = flat_frame(size, spp, r, 0.5, 11u + static_cast<std::uint64_t>(r * 10));
        const HostFrame frame = host_frame(f, spp);
        Reconstructor rec(ctx, size, size);
        // The luminance variance each mode predicts relative to MC's: sum_cd w_c w_d rho_cd mu_c mu_d.
        double s1 = 0, s2 = 0;
        for (int c = 0; c < 3; ++c) s1 += kLum[c] * f.mu[c], s2 += kLum[c] * kLum[c] * f.mu[c] * f.mu[c];
        const double mc = s2 + r * (s1 * s1 - s2);
        Ratios got[3];
        const ChannelMode modes[3] = {ChannelMode::Shared, ChannelMode::Decorrelated, ChannelMode::Matched};
        for (int m = 0; m < 3; ++m) {
            Settings s;
            s.channel_mode = modes[m];
            got[m] = mse_ratios(f, rec.run(frame, s));
        }
        std::printf("r = %.1f: luminance MSE ratio shared %.3f (predicted %.3f), decorrelated %.3f (%.3f), matched %.3f (1)\n",
                    r, got[0].luminance, s1 * s1 / mc, got[1].luminance, s2 / mc, got[2].luminance);
        EXPECT_NEAR(got[2].luminance, 1.0, 0.06) << "r = " << r;
        EXPECT_NEAR(got[0].luminance, s1 * s1 / mc, 0.08) << "r = " << r;
        EXPECT_NEAR(got[1].luminance, s2 / mc, 0.08) << "r = " << r;
        for (int m = 0; m < 3; ++m) EXPECT_LT(got[m].channel_worst, 0.08) << "mode " << m << ", r = " << r;
    }
}

TEST_F(ChannelNoise, WithinPixelVarianceIgnoresAnEdgeNoGBufferShows) {
    const int size = 96, spp = 16;
    FlatFrame f = flat_frame(size, spp, 0.8, 0.5, 5u, true);
    const HostFrame frame = host_frame(f, spp);
    Reconstructor rec(ctx, size, size);
    // Mean remap variance (green) in columns [x0, x1), all on the dark side of the edge at size/2.
    auto band = [&](const HostResult& r, int x0, int x1) {
        double sum = 0;
        for (int y = 0; y < size; ++y)
            for (int x = x0; x < x1; ++x) sum += r.variance.at(x, y, 1);
        return sum / (size * (x1 - x0));
    };
    for (VarianceEstimate e : {VarianceEstimate::WithinPixel, VarianceEstimate::Pooled}) {
        Settings s;
        s.sigma0 = 16.0f;  // sigma 4 px at N = 16
        s.variance_estimate = e;
        s.scale_selection = ScaleSelection::Fixed;  // risk selection stops at the step: no kernel crosses it
        s.noise_match_blocks = 0;  // it would count the blurred step as noise too (test_noise_match.cpp)
        HostResult r = rec.run(frame, s);
        const double near_edge = band(r, size / 2 - 3, size / 2), far = band(r, 8, size / 2 - 16);
        std::printf("%s: remap variance next to the edge / far from it: %.3f\n",
                    e == VarianceEstimate::WithinPixel ? "within" : "pooled", near_edge / far);
        if (e == VarianceEstimate::WithinPixel)
            EXPECT_NEAR(near_edge / far, 1.0, 0.15);
        else
            EXPECT_GT(near_edge / far, 3.0);  // the signal's step counted as noise
    }
}

}  // namespace
}  // namespace bnr::test
