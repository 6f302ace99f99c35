// The perceptual fallback (Settings::fallback_window): where Stein's estimate says that bnr's output
// would look worse than the Monte Carlo input (its error blurred as the eye does), the output blends
// back towards the input. Each scene has a known truth; the fixed scale on a textured wall is the
// case where bnr, left alone, loses by far.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "bnr/analysis/metrics.hpp"
#include "bnr/error.hpp"
#include "bnr/pass_timings.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"
#include "bnr_math.h"
#include "support/gpu_test.hpp"
#include "support/wall_scene.hpp"

namespace bnr::test {
namespace {

constexpr int kSize = 64;

using Scene = WallScene;

// Noise of relative deviation rel_std (uniform) or with rel_std >= 1 exponential (test_risk.cpp).
Scene wall(int spp, std::uint64_t seed, const std::function<double(int, int)>& truth, double rel_std) {
    return wall_scene(kSize, spp, seed, truth, 0.0, -1, -1, rel_std);
}

// Stripes of 8 px period (0.125 cycles/px, where the eye's 1-px blur keeps 74% of the amplitude).
double stripes(int x, int) { return (x / 4) % 2 == 0 ? 0.2 : 0.8; }

double pmse(const ImageF& img, const ImageF& truth) {
    return analysis::pmse(analysis::luminance(analysis::difference(img, truth)), 1.0);
}

double mean_alpha(const HostResult& r) {
    double sum = 0.0;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) sum += r.debug.at(x, y, 3);
    return sum / (kSize * kSize);
}

double channel_mean(const ImageF& img) {
    double s = 0.0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) s += img.at(x, y, 0);
    return s / (img.width * img.height);
}

Settings without_fallback(Settings s) {
    s.fallback_window = 0;
    return s;
}

// The defaults with the fallback (its default window, 33 px).
Settings with_fallback(Settings s = Settings{}) {
    s.fallback_window = 33;
    return s;
}

class Fallback : public GpuTest {};

// Noise alone on a flat wall: bnr gains everywhere, and the fallback keeps its output.
TEST_F(Fallback, KeepsTheOutputWhereItGains) {
    const Scene s = wall(4, 5, [](int, int) { return 0.5; }, 1.0);
    Reconstructor rec(ctx, kSize, kSize);
    const HostResult on = rec.run(frame_of(s), with_fallback());
    const HostResult off = rec.run(frame_of(s), without_fallback(Settings{}));
    const double p_mc = pmse(s.mean, s.truth), p_on = pmse(on.color, s.truth), p_off = pmse(off.color, s.truth);
    std::printf("flat wall, N = 4: pMSE ratio %.3f with the fallback, %.3f without; mean share kept %.3f\n", p_on / p_mc,
                p_off / p_mc, mean_alpha(on));
    EXPECT_GT(mean_alpha(on), 0.95);
    EXPECT_LT(p_on / p_mc, 0.5) << "the scene must be one where bnr gains";
    EXPECT_NEAR(p_on / p_off, 1.0, 0.02);
}

// The fixed scale blurs stripes that no G-buffer term sees: a bias the eye sees fully. The
// fallback sends those pixels back to the input, and the output is no worse than MC.
TEST_F(Fallback, ReturnsToTheInputWhereTheFilterLoses) {
    const Scene s = wall(16, 9, stripes, 0.3);
    Reconstructor rec(ctx, kSize, kSize);
    Settings fixed = with_fallback();
    fixed.scale_selection = ScaleSelection::Fixed;
    const HostResult on = rec.run(frame_of(s), fixed);
    const HostResult off = rec.run(frame_of(s), without_fallback(fixed));
    const HostResult defaults = rec.run(frame_of(s), with_fallback());
    const double p_mc = pmse(s.mean, s.truth);
    const double r_on = pmse(on.color, s.truth) / p_mc, r_off = pmse(off.color, s.truth) / p_mc;
    const double r_defaults = pmse(defaults.color, s.truth) / p_mc;
    std::printf("stripes, N = 16, fixed scale: pMSE ratio %.3f with the fallback (share kept %.3f), %.3f without; "
                "risk and the fallback %.3f\n",
                r_on, mean_alpha(on), r_off, r_defaults);
    EXPECT_GT(r_off, 5.0) << "the scene must be one where the fixed scale loses";
    EXPECT_LT(r_on, 1.02);
    EXPECT_LT(mean_alpha(on), 0.2);
    EXPECT_LT(r_defaults, 1.02);
    // The image keeps the input's total.
    EXPECT_NEAR(channel_mean(on.color) / channel_mean(s.mean), 1.0, 1e-4);
}

double luminance_total(const ImageF& img) {
    double t = 0.0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x)
            t += 0.2126 * img.at(x, y, 0) + 0.7152 * img.at(x, y, 1) + 0.0722 * img.at(x, y, 2);
    return t;
}

// Where the share is 1 a pixel is bnr's output, where it is 0 the input, each times the one scale
// that gives the image its total back; the GPU agrees with the CPU reference.
TEST_F(Fallback, BlendsBetweenTheOutputAndTheInput) {
    // Stripes on the left half, a flat wall on the right: both shares occur.
    const Scene s = wall(16, 3, [](int x, int y) { return x < kSize / 2 ? stripes(x, y) : 0.5; }, 0.3);
    Reconstructor rec(ctx, kSize, kSize);
    Settings fixed = with_fallback();
    fixed.scale_selection = ScaleSelection::Fixed;
    const HostResult on = rec.run(frame_of(s), fixed);
    const HostResult off = rec.run(frame_of(s), without_fallback(fixed));
    const HostResult cpu = reference::reconstruct(frame_of(s), fixed);
    const double scale = luminance_total(off.color) / (luminance_total(on.color) / 1.0);
    int kept = 0, returned = 0;
    double worst = 0.0, worst_kept = 0.0, worst_returned = 0.0, scale_on = 0.0;
    // The scale the blend was given: from the pixels that kept bnr's output.
    for (int y = 0; y < kSize && scale_on == 0.0; ++y)
        for (int x = 0; x < kSize; ++x)
            if (on.debug.at(x, y, 3) == 1.0f) {
                scale_on = static_cast<double>(on.color.at(x, y, 0)) / off.color.at(x, y, 0);
                break;
            }
    ASSERT_GT(scale_on, 0.0);
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const float alpha = on.debug.at(x, y, 3);
            ASSERT_TRUE(alpha >= 0.0f && alpha <= 1.0f) << alpha;
            for (int c = 0; c < 3; ++c) {
                const double got = on.color.at(x, y, c);
                if (alpha == 1.0f) worst_kept = std::fmax(worst_kept, std::abs(got / (scale_on * off.color.at(x, y, c)) - 1.0));
                if (alpha == 0.0f) worst_returned = std::fmax(worst_returned, std::abs(got / (scale_on * s.mean.at(x, y, c)) - 1.0));
                const double b = cpu.color.at(x, y, c);
                worst = std::fmax(worst, std::abs(got - b) / (std::abs(b) + 0.05));
            }
            kept += alpha == 1.0f ? 1 : 0;
            returned += alpha == 0.0f ? 1 : 0;
        }
    std::printf("kept %d, returned to the input %d of %d pixels; scale %.6f; GPU against the CPU reference %.2g\n", kept,
                returned, kSize * kSize, scale_on, worst);
    EXPECT_GT(kept, kSize * kSize / 8);
    EXPECT_GT(returned, kSize * kSize / 8);
    EXPECT_LT(worst_kept, 1e-6);
    EXPECT_LT(worst_returned, 1e-6);
    EXPECT_NEAR(scale, 1.0, 1e-5) << "the image keeps the output's total luminance";
    EXPECT_LT(std::abs(scale_on - 1.0), 0.01);
    // The share comes from window sums of a loss and a gain that nearly cancel (float against
    // double); the colour moves with it by the share's difference times |O - B|.
    EXPECT_LT(worst, 5e-3);
}

// It compares with bnr's own filter; a host's mean is not that, so there it does not run.
TEST_F(Fallback, DoesNotRunWithTheHostsMean) {
    const Scene s = wall(16, 4, stripes, 0.3);
    Reconstructor rec(ctx, kSize, kSize);
    HostFrame f = frame_of(s);
    f.host_mean = &s.truth;
    const HostResult on = rec.run(f, with_fallback());
    const HostResult off = rec.run(f, without_fallback(Settings{}));
    EXPECT_EQ(on.color.data, off.color.data);
    EXPECT_EQ(mean_alpha(on), 1.0);
}

TEST(FallbackSettings, WindowIsZeroOrOddInRange) {
    for (int w : {0, 3, 33, 255}) {
        Settings s;
        s.fallback_window = w;
        EXPECT_NO_THROW(s.validate()) << w;
    }
    for (int w : {-1, 1, 2, 32, 257, 1 << 20}) {
        Settings s;
        s.fallback_window = w;
        try {
            s.validate();
            ADD_FAILURE() << "window " << w << " accepted";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("fallback_window"), std::string::npos) << e.what();
        }
    }
    EXPECT_EQ(Settings::poster().fallback_window, 0);
    EXPECT_EQ(Settings{}.fallback_window, 33) << "on by default";
}

TEST(FallbackSettings, ConfidenceIsInRange) {
    for (float c : {0.0f, 0.5f, 1.0f, 10.0f}) {
        Settings s;
        s.fallback_confidence = c;
        EXPECT_NO_THROW(s.validate()) << c;
    }
    for (float c : {-0.5f, 10.5f, std::nanf(""), INFINITY}) {
        Settings s;
        s.fallback_confidence = c;
        try {
            s.validate();
            ADD_FAILURE() << "confidence " << c << " accepted";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("fallback_confidence"), std::string::npos) << e.what();
        }
    }
    EXPECT_EQ(Settings{}.fallback_confidence, 0.25f) << "a quarter of the gain's standard error by default";
}

// The blend asks the gain to exceed the loss by `confidence` standard errors sqrt(sum g_i^2): a
// gain spread over many pixels needs little more than the loss, one held by a single pixel its
// own size again.
TEST(FallbackSettings, MarginIsTheGainsStandardError) {
    const double gain = 100.0, loss = -0.2 * gain;  // the window gains by a fifth of its gain
    const double spread = gain * gain / 1000.0;      // 1000 pixels share it equally
    const double one_pixel = gain * gain;            // one pixel holds it
    EXPECT_EQ(math::fallback_blend(loss, gain, one_pixel, 0.0), 1.0) << "without the margin it keeps bnr's output";
    EXPECT_EQ(math::fallback_blend(loss, gain, spread, 1.0), 1.0) << "margin 3% of the gain: still kept";
    EXPECT_EQ(math::fallback_blend(loss, gain, one_pixel, 1.0), 0.0) << "margin the whole gain: back to the input";
    // The ramp: centred on loss + margin = 0, 5% of the gain either side.
    EXPECT_NEAR(math::fallback_blend(-std::sqrt(spread), gain, spread, 1.0), 0.5, 1e-12);
    EXPECT_NEAR(math::fallback_blend(-std::sqrt(spread) - 0.025 * gain, gain, spread, 1.0), 0.75, 1e-12);
    EXPECT_EQ(math::fallback_blend(1.0, 0.0, 0.0, 1.0), 0.0) << "no gain: any loss returns to the input";
    EXPECT_EQ(math::fallback_blend(0.0, 0.0, 0.0, 1.0), 1.0);
}

// A flat wall with little noise and one firefly, the fixed scale (risk selection would leave the
// firefly as rendered): nearly all of the firefly's windows' gain is its own pixel (the squared
// change the filter made to it), so the estimate rests on one pixel. With the margin those windows
// go back to the input, and the output is MC's; without it they keep part of bnr's spread of the
// firefly, which here (pure noise) is the better image: the price of the margin where a lone
// pixel's gain is real. The GPU agrees with the CPU reference.
TEST_F(Fallback, OnePixelsGainNeedsMoreThanTheLoss) {
    const Scene s = wall_scene(kSize, 4, 21, [](int, int) { return 0.5; }, 400.0, 32, 32, 0.05);
    Reconstructor rec(ctx, kSize, kSize);
    Settings margin = with_fallback();
    margin.scale_selection = ScaleSelection::Fixed;
    margin.fallback_confidence = 1.0f;  // one standard error: the margin is the firefly's whole gain
    // The noise match raises the remap's noise around the firefly (its residual fills the window),
    // and the fallback then sends the window back either way: this tests the margin alone.
    margin.noise_match_blocks = 0;
    Settings none = margin;
    none.fallback_confidence = 0.0f;
    const HostResult with_margin = rec.run(frame_of(s), margin);
    const HostResult without = rec.run(frame_of(s), none);
    const HostResult cpu = reference::reconstruct(frame_of(s), margin);
    const double near_margin = with_margin.debug.at(32, 32, 3), near_none = without.debug.at(32, 32, 3);
    const double p_mc = pmse(s.mean, s.truth);
    const double r_margin = pmse(with_margin.color, s.truth) / p_mc, r_none = pmse(without.color, s.truth) / p_mc;
    std::printf("firefly on a quiet wall: share kept at the firefly %.3f with the margin, %.3f without; "
                "mean share %.3f and %.3f; CPU reference at the firefly %.3f; pMSE ratio %.3f and %.3f\n",
                near_margin, near_none, mean_alpha(with_margin), mean_alpha(without), cpu.debug.at(32, 32, 3), r_margin,
                r_none);
    EXPECT_EQ(near_margin, 0.0f) << "with the margin the firefly's window goes back to the input";
    EXPECT_GT(near_none, 0.25f) << "without it the estimate says the window gains";
    EXPECT_LT(r_margin, 1.01) << "back to the input: MC's perceptual error";
    EXPECT_LT(r_none, 0.75 * r_margin) << "the price: bnr's spread of a lone firefly was the better image";
    EXPECT_NEAR(cpu.debug.at(32, 32, 3), near_margin, 1e-3);
}

// The window sums run along each line; a firefly's squared gain is many orders above a quiet
// wall's, and a running sum that subtracts it when it leaves the window would keep its rounding
// error for the rest of the line (a spurious margin, or loss, on windows the firefly never
// reached). Beyond its reach (the fixed scale's three levels spread it up to 14 px, the window
// adds 4) the shares agree with the CPU reference, which sums each window afresh in double.
// Within it, float against double decides windows whose loss and gain are sums of terms of 1e9
// that nearly cancel, and the two may differ there.
TEST_F(Fallback, AFireflyLeavesNoMarginBehind) {
    const int fx = 20, fy = 32;
    const Scene s = wall_scene(kSize, 4, 23, [](int, int) { return 0.5; }, 1.0e5, fx, fy, 0.05);
    Reconstructor rec(ctx, kSize, kSize);
    Settings settings = with_fallback();
    settings.scale_selection = ScaleSelection::Fixed;
    settings.fallback_confidence = 1.0f;
    settings.fallback_window = 9;  // the firefly's windows end well before the line does
    const HostResult gpu = rec.run(frame_of(s), settings);
    const HostResult cpu = reference::reconstruct(frame_of(s), settings);
    double worst = 0.0;
    int beyond = 0, differ_within = 0;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const double d = std::abs(gpu.debug.at(x, y, 3) - cpu.debug.at(x, y, 3));
            if (std::abs(x - fx) >= 20 || std::abs(y - fy) >= 20) {
                worst = std::fmax(worst, d);
                ++beyond;
            } else if (d > 0.01) {
                ++differ_within;
            }
        }
    std::printf("firefly of 1e5: shares kept beyond its reach (%d px), GPU against the CPU reference: worst "
                "difference %.3g; within its reach %d px differ by more than 0.01\n",
                beyond, worst, differ_within);
    EXPECT_LT(worst, 1e-2);
}

// Timed, the fallback is one pass after the noise balance (its five stages), then the energy pass:
// the sums and the scale that keep the image's total.
TEST_F(Fallback, IsTimedAsOnePass) {
    const Scene s = wall(4, 6, [](int, int) { return 0.5; }, 1.0);
    Reconstructor rec(ctx, kSize, kSize);
    rec.set_pass_timing(true);
    rec.run(frame_of(s), with_fallback());
    const PassTimings t = rec.pass_timings();
    ASSERT_TRUE(t.available);
    ASSERT_GE(t.passes.size(), 4u);
    EXPECT_EQ(t.passes[t.passes.size() - 4].name, "noise balance");
    EXPECT_EQ(t.passes[t.passes.size() - 3].name, "fallback");
    EXPECT_EQ(t.passes[t.passes.size() - 3].dispatches, 5) << "5 stages";
    EXPECT_EQ(t.passes[t.passes.size() - 2].name, "energy");
    EXPECT_EQ(t.passes[t.passes.size() - 2].dispatches, 3 + 1) << "64 px: 16, 4, 1 texels of sums; the scale";
    EXPECT_EQ(t.passes.back().name, "download");
    rec.run(frame_of(s), without_fallback(Settings{}));
    for (const PassTime& p : rec.pass_timings().passes) EXPECT_NE(p.name, "fallback");
}

// c(kappa), the eye-visible share of the noise a kernel removes, against the discrete sums for
// Gaussian kernels: sum_j G2(j) K(j) with G2 the eye's blur applied twice (as the shader does:
// 9 taps, normalised), kappa = sum_j K(j)^2.
TEST(FallbackSettings, GainFactorMatchesTheDiscreteSums) {
    constexpr int r = 30;
    const int n = 2 * r + 1;
    std::vector<double> eye(9);
    double eye_sum = 0.0;
    for (int t = -4; t <= 4; ++t) eye_sum += eye[static_cast<std::size_t>(t + 4)] = std::exp(-0.5 * t * t);
    std::vector<double> g2(n, 0.0);  // the 1-D eye blur applied twice
    for (int a = -4; a <= 4; ++a)
        for (int b = -4; b <= 4; ++b)
            g2[static_cast<std::size_t>(a + b + r)] += eye[static_cast<std::size_t>(a + 4)] * eye[static_cast<std::size_t>(b + 4)] /
                                                       (eye_sum * eye_sum);
    double worst = 0.0;
    for (double sigma : {0.2, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0}) {
        std::vector<double> k(n);
        double ks = 0.0;
        for (int t = -r; t <= r; ++t) ks += k[static_cast<std::size_t>(t + r)] = std::exp(-0.5 * t * t / (sigma * sigma));
        double kappa1 = 0.0, u1 = 0.0;
        for (int t = 0; t < n; ++t) {
            k[static_cast<std::size_t>(t)] /= ks;
            kappa1 += k[static_cast<std::size_t>(t)] * k[static_cast<std::size_t>(t)];
            u1 += g2[static_cast<std::size_t>(t)] * k[static_cast<std::size_t>(t)];
        }
        const double h2 = g2[r] * g2[r];
        const double exact = h2 - u1 * u1, kappa = kappa1 * kappa1;
        const double c = math::fallback_gain_factor(kappa);
        worst = std::fmax(worst, std::abs(c - exact));
        EXPECT_NEAR(c, exact, 6.5e-4) << "sigma " << sigma << " kappa " << kappa;
    }
    std::printf("c(kappa): worst absolute difference from the discrete sums %.2g\n", worst);
    EXPECT_EQ(math::fallback_gain_factor(1.0), 0.0) << "the identity removes nothing";
}

}  // namespace
}  // namespace bnr::test
