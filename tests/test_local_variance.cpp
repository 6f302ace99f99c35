// The local variance (Settings::local_variance_ratio): where the kernel's variance estimate and the
// same estimate over the pixel's own 5x5 window disagree, the remap takes the window's, so that a
// firefly raises the remap's noise only within 2 px of itself and not over the kernel's whole
// footprint (docs/method.md "The local variance"; off by default, docs/results.md). A flat wall
// with a known truth, N = 4.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "bnr/error.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"
#include "bnr_math.h"
#include "support/gpu_test.hpp"
#include "support/wall_scene.hpp"

namespace bnr::test {
namespace {

constexpr int kSize = 64;
constexpr int kFx = 32, kFy = 32;

// A wall of 0.5 with exponential noise, N = 4, optionally one sample of 400 at (kFx, kFy).
WallScene wall(double firefly) { return wall_scene(kSize, 4, 7, [](int, int) { return 0.5; }, firefly, kFx, kFy); }

// The fixed scale and no fallback, so that every pixel's kernel reaches the firefly and what the
// remap draws is what the variance says (the defaults otherwise).
Settings plain(float ratio) {
    Settings s;
    s.scale_selection = ScaleSelection::Fixed;
    s.fallback_window = 0;
    s.local_variance_ratio = ratio;
    // The noise match would spread the firefly's residual over its 20-px window again (its gain
    // there rises): this tests the local variance alone (docs/method.md "The noise match").
    s.noise_match_blocks = 0;
    return s;
}

double variance_y(const HostResult& r, int x, int y) {
    return math::luminance(math::real3(r.variance.at(x, y, 0), r.variance.at(x, y, 1), r.variance.at(x, y, 2)));
}

// The median of the remap variance over the pixels at Chebyshev distance [lo, hi] from the firefly.
double ring_median(const HostResult& r, int lo, int hi) {
    std::vector<double> v;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const int d = std::max(std::abs(x - kFx), std::abs(y - kFy));
            if (d >= lo && d <= hi) v.push_back(variance_y(r, x, y));
        }
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
}

// The share of the image's remap variance above the clean wall's that lies within `radius` of the
// firefly.
double window_share(const HostResult& r, const HostResult& clean, int radius) {
    double inside = 0.0, all = 0.0;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const double excess = variance_y(r, x, y) - variance_y(clean, x, y);
            all += excess;
            if (std::abs(x - kFx) <= radius && std::abs(y - kFy) <= radius) inside += excess;
        }
    return inside / all;
}

class LocalVariance : public GpuTest {};

// Beyond 2 px the firefly no longer raises the remap's variance; within them it keeps it.
TEST_F(LocalVariance, AFireflyRaisesTheNoiseOnlyWithinItsWindow) {
    Reconstructor rec(ctx, kSize, kSize);
    const WallScene clean = wall(0.0), with_firefly = wall(400.0);
    const HostResult clean_out = rec.run(frame_of(clean), plain(4.0f));
    const HostResult kernel_only = rec.run(frame_of(with_firefly), plain(0.0f));
    const HostResult local = rec.run(frame_of(with_firefly), plain(4.0f));
    const double ring_clean = ring_median(clean_out, 3, 8);
    const double ring_kernel = ring_median(kernel_only, 3, 8), ring_local = ring_median(local, 3, 8);
    std::printf("remap variance 3-8 px from the firefly (median): clean wall %.4f, kernel's estimate %.4f, local %.4f\n",
                ring_clean, ring_kernel, ring_local);
    const double share_kernel = window_share(kernel_only, clean_out, 2), share_local = window_share(local, clean_out, 2);
    std::printf("share of the firefly's added remap variance within its 5x5 window: kernel's %.3f, local %.3f\n", share_kernel,
                share_local);
    ASSERT_GT(ring_kernel, 5.0 * ring_clean) << "the case must be one where the kernel's estimate spreads the firefly";
    EXPECT_LT(ring_local, 1.5 * ring_clean);
    EXPECT_GT(share_local, 0.9) << "the firefly's variance stays where it was";
    EXPECT_LT(share_kernel, 0.5);
}

// On stationary noise the two estimates agree nearly everywhere, and the kernel's is kept.
TEST_F(LocalVariance, LeavesStationaryNoiseAlmostEverywhereAsItWas) {
    Reconstructor rec(ctx, kSize, kSize);
    const WallScene clean = wall(0.0);
    const HostResult off = rec.run(frame_of(clean), plain(0.0f));
    const HostResult on = rec.run(frame_of(clean), plain(4.0f));
    int changed = 0;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) changed += std::fabs(variance_y(on, x, y) - variance_y(off, x, y)) > 1e-6 * variance_y(off, x, y);
    std::printf("pixels whose remap variance changed: %d of %d\n", changed, kSize * kSize);
    EXPECT_LT(changed, kSize * kSize / 20);
}

// The GPU and the CPU reference agree with the local variance on (the default settings, which
// test_gpu_vs_reference.cpp compares, have it off): its remap variance and its colour as closely as
// without it, and the variance within 2e-3 where that holds without it (with the fixed scale). This
// frame's firefly of 400 puts float and double 0.3% apart in colour already, and with scale selection
// by risk its neighbours' gates are partly open (the taps' own variance, bnr_math.h
// risk_squared_deviation): the float rounding of a gate then moves the firefly's M2 in their
// kernels' variance by percents, with or without the local variance.
TEST_F(LocalVariance, MatchesTheCpuReference) {
    Reconstructor rec(ctx, kSize, kSize);
    const WallScene s = wall(400.0);
    auto apart = [](const ImageF& gpu, const ImageF& cpu, bool rgb_only) {
        double worst = 0.0;
        for (std::size_t i = 0; i < gpu.data.size(); ++i)
            if (!rgb_only || i % 4 != 3)
                worst = std::fmax(worst, std::fabs(gpu.data[i] - cpu.data[i]) / (std::fabs(cpu.data[i]) + 0.05));
        return worst;
    };
    for (ScaleSelection selection : {ScaleSelection::Fixed, ScaleSelection::Risk}) {
        Settings off = plain(0.0f), on = plain(4.0f);
        off.scale_selection = on.scale_selection = selection;
        const HostResult gpu_off = rec.run(frame_of(s), off), cpu_off = reference::reconstruct(frame_of(s), off);
        const HostResult gpu = rec.run(frame_of(s), on), cpu = reference::reconstruct(frame_of(s), on);
        const double colour_off = apart(gpu_off.color, cpu_off.color, true), colour_on = apart(gpu.color, cpu.color, true);
        const double variance_off = apart(gpu_off.variance, cpu_off.variance, true);
        const double variance_on = apart(gpu.variance, cpu.variance, true);
        std::printf("%s: GPU and CPU colours apart by %.2e without, %.2e with the local variance; variances %.2e and %.2e\n",
                    name_of(selection), colour_off, colour_on, variance_off, variance_on);
        EXPECT_LT(variance_on, std::fmax(2e-3, 1.25 * variance_off)) << name_of(selection);
        if (selection == ScaleSelection::Fixed) {
            EXPECT_LT(variance_on, 2e-3);
        }
        EXPECT_LT(colour_on, std::fmax(2e-3, colour_off + 5e-4)) << name_of(selection);
    }
}

// The blend: the kernel's estimate within a factor `ratio`, the window's from its square on,
// geometric between; no local estimate (-1) or a ratio of 0 leaves the kernel's.
TEST(LocalVarianceMath, TakesTheWindowsEstimateWhereTheyDisagree) {
    EXPECT_DOUBLE_EQ(math::local_integrand_variance(3.0, 1.0, 4.0), 3.0);
    EXPECT_DOUBLE_EQ(math::local_integrand_variance(1.0, 3.0, 4.0), 1.0);
    EXPECT_NEAR(math::local_integrand_variance(16.0, 1.0, 4.0), 1.0, 1e-12);
    EXPECT_NEAR(math::local_integrand_variance(1.0, 40.0, 4.0), 40.0, 1e-12);
    EXPECT_NEAR(math::local_integrand_variance(8.0, 1.0, 4.0), std::sqrt(8.0), 1e-12) << "halfway in log: w = 1/2";
    EXPECT_DOUBLE_EQ(math::local_integrand_variance(8.0, -1.0, 4.0), 8.0);
    EXPECT_DOUBLE_EQ(math::local_integrand_variance(8.0, 1.0, 0.0), 8.0);
    EXPECT_DOUBLE_EQ(math::local_integrand_variance(8.0, 0.0, 4.0), 0.0) << "a window without noise has none";
    double sum = 0.0;
    for (int d = -2; d <= 2; ++d) sum += math::local_variance_weight(d);
    EXPECT_DOUBLE_EQ(sum, 1.0);
}

TEST(LocalVarianceSettings, RefusesARatioOfOneOrBelowByName) {
    for (float bad : {1.0f, 0.5f, -1.0f, 2e6f, NAN}) {
        Settings s;
        s.local_variance_ratio = bad;
        try {
            s.validate();
            ADD_FAILURE() << "ratio " << bad << " accepted";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("local_variance_ratio"), std::string::npos) << e.what();
        }
    }
    EXPECT_EQ(Settings{}.local_variance_ratio, 0.0f) << "off by default (docs/results.md)";
    EXPECT_EQ(Settings::poster().local_variance_ratio, 0.0f);
}

}  // namespace
}  // namespace bnr::test
