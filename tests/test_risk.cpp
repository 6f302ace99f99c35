// Scale selection by risk (Settings::scale_selection == Risk): the cascade stops widening where its
// own risk estimate says the filtered mean is biased, and leaves a pixel as rendered where even the
// first level would be. Each scene here has a known truth and a fault that the fixed scale shows.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>

#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"
#include "bnr/synthetic/rng.hpp"
#include "support/gpu_test.hpp"
#include "support/wall_scene.hpp"

namespace bnr::test {
namespace {

constexpr int kSize = 64;

using Scene = WallScene;

Scene wall(int spp, std::uint64_t seed, const std::function<double(int, int)>& truth, double firefly = 0.0, int fx = -1,
           int fy = -1, double rel_std = 1.0) {
    return wall_scene(kSize, spp, seed, truth, firefly, fx, fy, rel_std);
}

Settings with(ScaleSelection selection) {
    Settings s;
    s.scale_selection = selection;
    return s;
}

// Mean squared error of channel 0 over the pixels whose distance from (cx, cy) is in [r0, r1).
double ring_mse(const ImageF& img, const ImageF& truth, int cx, int cy, double r0, double r1) {
    double sum = 0.0;
    int count = 0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const double r = std::hypot(x - cx, y - cy);
            if (r < r0 || r >= r1) continue;
            const double e = img.at(x, y, 0) - truth.at(x, y, 0);
            sum += e * e;
            ++count;
        }
    return sum / count;
}

double channel_sum(const ImageF& img, int c) {
    double s = 0.0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) s += img.at(x, y, c);
    return s;
}

class Risk : public GpuTest {};

// Noise alone, no structure: the risk sees no bias, so nearly every pixel keeps the full kernel.
TEST_F(Risk, FlatNoiseKeepsTheFullKernel) {
    const Scene s = wall(4, 7, [](int, int) { return 0.5; });
    Reconstructor rec(ctx, kSize, kSize);
    const HostResult r = rec.run(frame_of(s), Settings{});
    const int full = 3;  // sigma = 10 / 4^0.7 = 3.8 px: levels of variance 1 + 4 + 16 >= 14.5
    int kept = 0;
    double levels = 0.0;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            kept += r.debug.at(x, y, 0) >= 0.999f ? 1 : 0;
            levels += r.debug.at(x, y, 1);
        }
    const double share = static_cast<double>(kept) / (kSize * kSize), mean_levels = levels / (kSize * kSize);
    std::printf("flat noise, N = 4: %.1f%% of the pixels keep the full kernel, %.2f levels taken on average (of %d)\n",
                100.0 * share, mean_levels, full);
    EXPECT_GT(share, 0.9);
    EXPECT_GT(mean_levels, 0.95 * full);
}

// One sample of 2000x the wall's mean in one pixel at N = 4: with the fixed scale it spreads into a
// blotch (its neighbours' error grows many times); with risk selection it stays where it is, exactly
// as rendered, and the neighbourhood's error stays about Monte Carlo's.
TEST_F(Risk, FireflyStaysWhereItIs) {
    const int fx = 30, fy = 33;
    const Scene s = wall(4, 11, [](int, int) { return 0.5; }, 1000.0, fx, fy);
    Reconstructor rec(ctx, kSize, kSize);
    // The fixed scale's own blotch, without the perceptual fallback (which may send it back).
    Settings fixed_alone = with(ScaleSelection::Fixed);
    fixed_alone.fallback_window = 0;
    const HostResult fixed = rec.run(frame_of(s), fixed_alone);
    const HostResult risk = rec.run(frame_of(s), Settings{});
    const double mc = ring_mse(s.mean, s.truth, fx, fy, 1.0, 6.0);
    const double got_fixed = ring_mse(fixed.color, s.truth, fx, fy, 1.0, 6.0);
    const double got_risk = ring_mse(risk.color, s.truth, fx, fy, 1.0, 6.0);
    std::printf("firefly: neighbourhood (1-6 px) MSE: MC %.4g, fixed %.4g, risk %.4g; the firefly: MC %.4g, risk %.4g "
                "(levels %.2f)\n",
                mc, got_fixed, got_risk, s.mean.at(fx, fy, 0), risk.color.at(fx, fy, 0), risk.debug.at(fx, fy, 1));
    EXPECT_GT(got_fixed, 20.0 * mc) << "the scene must show the blotch that the fixed scale makes";
    EXPECT_LT(got_risk, 1.5 * mc);
    EXPECT_NEAR(risk.color.at(fx, fy, 0), s.mean.at(fx, fy, 0), 1e-4 * s.mean.at(fx, fy, 0));
    EXPECT_EQ(risk.debug.at(fx, fy, 1), 0.0f) << "the firefly takes no level";
}

// A small bright highlight (3 px across, 70 over 20) on a smooth surface that no G-buffer term sees,
// at N = 64 (sigma 0.54 px: one fractional level), the samples within 30% of their mean (a sun's
// highlight on smooth metal is bright in every sample): the fixed scale lowers the peak; risk
// selection leaves it as rendered.
TEST_F(Risk, SmallHighlightKeepsItsPeak) {
    const int cx = 32, cy = 32;
    auto truth = [&](int x, int y) { return std::abs(x - cx) <= 1 && std::abs(y - cy) <= 1 ? 70.0 : 20.0; };
    Scene s = wall(64, 5, truth, 0.0, -1, -1, 0.3);
    Reconstructor rec(ctx, kSize, kSize);
    const HostResult fixed = rec.run(frame_of(s), with(ScaleSelection::Fixed));
    const HostResult risk = rec.run(frame_of(s), Settings{});
    double in = 0.0, out_fixed = 0.0, out_risk = 0.0;
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
            in += s.mean.at(cx + dx, cy + dy, 0);
            out_fixed += fixed.mean.at(cx + dx, cy + dy, 0);
            out_risk += risk.mean.at(cx + dx, cy + dy, 0);
        }
    std::printf("highlight, N = 64: filtered mean over the peak / its input: fixed %.4f, risk %.4f\n", out_fixed / in,
                out_risk / in);
    EXPECT_LT(out_fixed / in, 0.93) << "the scene must show the peak that the fixed scale lowers";
    EXPECT_GT(out_risk / in, 0.98);
}

// Whatever the gates are, every level stays doubly stochastic: the filtered means' total is the
// input's (here with a firefly, a highlight and a step, so that many gates are partly closed).
TEST_F(Risk, KeepsTheImagesEnergy) {
    auto truth = [](int x, int y) { return (x > 40 ? 3.0 : 0.4) + (std::abs(x - 20) <= 1 && std::abs(y - 20) <= 1 ? 30.0 : 0.0); };
    for (int spp : {1, 4, 16}) {
        const Scene s = wall(spp, 100 + spp, truth, 500.0, 10, 50);
        Reconstructor rec(ctx, kSize, kSize);
        const HostResult r = rec.run(frame_of(s), Settings{});
        double closed = 0.0;
        for (int y = 0; y < kSize; ++y)
            for (int x = 0; x < kSize; ++x) closed += r.debug.at(x, y, 0) < 0.999f ? 1.0 : 0.0;
        std::printf("N = %d: %.1f%% of the gates partly or fully closed, total %.7g vs input %.7g\n", spp,
                    100.0 * closed / (kSize * kSize), channel_sum(r.mean, 0), channel_sum(s.mean, 0));
        EXPECT_GT(closed, 20.0) << "the scene must close some gates";
        EXPECT_NEAR(channel_sum(r.mean, 0) / channel_sum(s.mean, 0), 1.0, 1e-5) << "N = " << spp;
    }
}

// The firefly test runs where a pixel has a single sample (FireflyScope::SingleSample, the
// default): one sample of 400 on a wall of 0.5 is left exactly as rendered at N = 1 and spread at
// N = 4 (the fixed scale here, so that only the firefly test decides); with FireflyScope::Always it
// is kept at N = 4 too. The CPU reference agrees.
TEST_F(Risk, FirefliesAreIsolatedWhereTheyHaveOneSample) {
    constexpr int fx = 40, fy = 40;
    for (int spp : {1, 4}) {
        for (FireflyScope scope : {FireflyScope::SingleSample, FireflyScope::Always}) {
            const Scene s = wall(spp, 300 + spp, [](int, int) { return 0.5; }, 400.0, fx, fy, 0.3);
            Settings settings = with(ScaleSelection::Fixed);
            settings.fallback_window = 0;
            settings.firefly_scope = scope;
            ASSERT_EQ(settings.firefly_ratio, 32.0f);
            Reconstructor rec(ctx, kSize, kSize);
            const HostResult gpu = rec.run(frame_of(s), settings);
            const HostResult cpu = reference::reconstruct(frame_of(s), settings);
            const double input = s.mean.at(fx, fy, 0);
            const double kept = gpu.mean.at(fx, fy, 0) / input, kept_cpu = cpu.mean.at(fx, fy, 0) / input;
            std::printf("N = %d, %s: the firefly's filtered mean is %.4f of its input (CPU %.4f), levels %.2f\n", spp,
                        name_of(scope), kept, kept_cpu, gpu.debug.at(fx, fy, 1));
            if (spp < 2 || scope == FireflyScope::Always) {
                EXPECT_NEAR(kept, 1.0, 1e-6) << "isolated: N = " << spp << ", " << name_of(scope);
                EXPECT_EQ(gpu.debug.at(fx, fy, 1), 0.0f) << "no level taken";
                EXPECT_NEAR(gpu.color.at(fx, fy, 0), input, 1e-6 * input) << "no remap noise";
            } else {
                EXPECT_LT(kept, 0.9) << "spread: N = " << spp << ", " << name_of(scope);
            }
            EXPECT_NEAR(kept_cpu, kept, 1e-4);
        }
    }
}

// The same scenes on the GPU and in the double-precision reference, debug layers included. The
// scene has fireflies of 500x the wall: where the taps' own variance (bnr_math.h,
// risk_squared_deviation) leaves a firefly's neighbours' gates partly open, the firefly's weight
// turns the float rounding of a gate (about 1e-3) into its neighbour's mean 500 times over, so the
// mean is held to 5e-3 and the gates themselves to 2e-2.
// The bias correction (Settings::residual_bias_correction, off by default): where the window's
// estimate clearly shows a bias (a step in the radiance that no G-buffer term sees, at N = 4), the
// remap adds less noise than the residual-variance correction alone would; away from it the
// variance is that of the correction alone. The GPU's variance matches the reference's with it.
TEST_F(Risk, BiasCorrectionLeavesTheBiasOutOfTheNoise) {
    auto truth = [](int x, int) { return x > 40 ? 3.0 : 0.4; };
    const Scene s = wall(4, 31, truth);
    Reconstructor rec(ctx, kSize, kSize);
    Settings with_it;
    with_it.residual_bias_correction = true;
    const HostResult on = rec.run(frame_of(s), with_it);
    const HostResult off = rec.run(frame_of(s), Settings{});
    const HostResult cpu = reference::reconstruct(frame_of(s), with_it);
    double near_on = 0.0, near_off = 0.0, far_on = 0.0, far_off = 0.0, worst = 0.0;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const double a = on.variance.at(x, y, 0), b = off.variance.at(x, y, 0);
            if (std::abs(x - 40) <= 2) {
                near_on += a;
                near_off += b;
            } else if (x < 30) {
                far_on += a;
                far_off += b;
            }
            const double c = cpu.variance.at(x, y, 0);
            worst = std::fmax(worst, std::abs(a - c) / (std::abs(c) + 1e-3));
        }
    std::printf("step, N = 4: remap variance near the step with / without the bias correction %.4g / %.4g (%.3f), "
                "away from it %.4g / %.4g (%.3f); GPU against the reference: worst relative difference %.2g\n",
                near_on, near_off, near_on / near_off, far_on, far_off, far_on / far_off, worst);
    EXPECT_LT(near_on, 0.96 * near_off) << "the step's bias must take noise out of the remap";
    EXPECT_NEAR(far_on / far_off, 1.0, 0.01);
    EXPECT_LT(worst, 5e-3);
}

TEST_F(Risk, GpuMatchesTheReference) {
    auto truth = [](int x, int y) { return (x > 40 ? 3.0 : 0.4) + (std::abs(x - 20) <= 1 && std::abs(y - 20) <= 1 ? 30.0 : 0.0); };
    for (int spp : {1, 4, 64}) {
        const Scene s = wall(spp, 200 + spp, truth, 500.0, 10, 50);
        Reconstructor rec(ctx, kSize, kSize);
        const HostResult gpu = rec.run(frame_of(s), Settings{});
        const HostResult cpu = reference::reconstruct(frame_of(s), Settings{});
        double worst_mean = 0.0, worst_allowance = 0.0;
        for (int y = 0; y < kSize; ++y)
            for (int x = 0; x < kSize; ++x) {
                const double a = gpu.mean.at(x, y, 0), b = cpu.mean.at(x, y, 0);
                worst_mean = std::fmax(worst_mean, std::abs(a - b) / (std::abs(b) + 0.05));
                worst_allowance = std::fmax(worst_allowance, std::abs(gpu.debug.at(x, y, 0) - cpu.debug.at(x, y, 0)));
            }
        std::printf("N = %d: worst relative difference of the mean %.2g, of the allowance %.2g\n", spp, worst_mean,
                    worst_allowance);
        EXPECT_LT(worst_mean, 5e-3) << "N = " << spp;
        EXPECT_LT(worst_allowance, 2e-2) << "N = " << spp;
    }
}

}  // namespace
}  // namespace bnr::test
