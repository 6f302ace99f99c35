// Fireflies: a few pixels 100x too bright (M1 x 100, M2 x 100^2, as if every sample had been
// scaled) must do their damage locally. With Settings::firefly_ratio = 32 bnr isolates them: a
// firefly keeps exactly its Monte Carlo value and its neighbours never see it (here at every N:
// FireflyScope::Always; by default the test runs only where N < 2). Without it
// (firefly_ratio = 0) the filter spreads a firefly's M1 and M2 over its kernel
// footprint (that is what a filter does, and it conserves the energy): within ~3 sigma the variance
// estimate is inflated by the firefly's M2 and the remap noise there is louder (the firefly's error
// energy, moved). Beyond 4 sigma the error must be that of the frame without outliers, beyond the
// kernel's support exactly, and the total energy must be kept. docs/method.md "Fireflies".
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <tuple>
#include <vector>

#include "bnr/analysis/metrics.hpp"
#include "bnr/pass_plan.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr/synthetic/rng.hpp"
#include "bnr/synthetic/scene.hpp"
#include "support/gpu_test.hpp"

namespace bnr::test {
namespace {

constexpr int kSize = 256;

struct Outlier {
    int x, y;
};

class Fireflies : public GpuTest, public ::testing::WithParamInterface<std::tuple<int, bool>> {};

TEST_P(Fireflies, DamageStaysWithinTheKernelAndEnergyIsKept) {
    const int spp = std::get<0>(GetParam());
    const bool isolate = std::get<1>(GetParam());
    synthetic::SceneSpec spec;
    spec.width = spec.height = kSize;
    spec.spp = spp;
    spec.seed = 31;
    const synthetic::Scene sc = synthetic::render(spec);

    // 0.1% of the pixels, at random in the left 3/8 of the image, so that some pixels lie beyond
    // every outlier's reach even with risk selection (below).
    synthetic::SplitMix64 rng{99};
    std::vector<Outlier> outliers;
    const int count = kSize * kSize / 1000;
    ImageF m1 = sc.mean, m2 = sc.second_moment;
    for (int i = 0; i < count; ++i) {
        const Outlier o{static_cast<int>(rng.uniform() * kSize * 3 / 8), static_cast<int>(rng.uniform() * kSize)};
        outliers.push_back(o);
        for (int c = 0; c < 3; ++c) {
            m1.at(o.x, o.y, c) = 100.0f * sc.mean.at(o.x, o.y, c);
            m2.at(o.x, o.y, c) = 1e4f * sc.second_moment.at(o.x, o.y, c);
        }
    }

    HostFrame clean;
    clean.mean = &sc.mean;
    clean.second_moment = &sc.second_moment;
    clean.normal_depth = &sc.normal_depth;
    clean.albedo = &sc.albedo;
    clean.spp = static_cast<float>(spp);
    HostFrame dirty = clean;
    dirty.mean = &m1;
    dirty.second_moment = &m2;
    Settings settings;
    settings.firefly_ratio = isolate ? 32.0f : 0.0f;
    settings.firefly_scope = FireflyScope::Always;  // the test runs at N = 4 and 16
    // The poster's exponent 1/2 (sigma = 5 px at N = 4, 2.5 at N = 16): its cascade reaches beyond
    // 4 sigma, so the band from 4 sigma to the support below is not empty. The default's kernel
    // (3.8 px at N = 4) ends at 3.7 sigma; what is checked holds for any sigma.
    settings.sigma_exponent = 0.5f;
    // What the filter reaches is checked here; the noise balance evens the remap noise out over a
    // wider neighbourhood on purpose (tests/test_noise_balance.cpp).
    settings.noise_balance_levels = 0;
    // Likewise the fallback: its window and its scale of the whole image (tests/test_fallback.cpp).
    settings.fallback_window = 0;
    ASSERT_EQ(Settings{}.firefly_scope, FireflyScope::SingleSample) << "from N = 2 on, spreading is the default";
    Reconstructor rec(ctx, kSize, kSize);
    const HostResult a = rec.run(clean, settings);
    const HostResult b = rec.run(dirty, settings);

    // The kernel's support: level i has taps at up to 2 * 2^i pixels per axis. With risk selection
    // (the default) each level also runs a trial whose risk entries within BNR_RISK_RADIUS (2) px of
    // a tap decide its gate: what a pixel can be reached from doubles, plus 2 px per level.
    const PassPlan plan = plan_passes(settings, spp);
    const int support = 2 * 2 * ((1 << plan.dispatched_levels) - 1) + 2 * plan.dispatched_levels;
    const double sigma = std::sqrt(plan.max_kernel_variance);

    // Chebyshev distance to the nearest outlier (the support is a square).
    std::vector<int> distance(static_cast<std::size_t>(kSize) * kSize, 1 << 20);
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x)
            for (const Outlier& o : outliers)
                distance[static_cast<std::size_t>(y) * kSize + x] =
                    std::min(distance[static_cast<std::size_t>(y) * kSize + x], std::max(std::abs(x - o.x), std::abs(y - o.y)));

    // Squared luminance error against the reference, by distance from the nearest outlier, in
    // units of sigma, with and without the outliers (the outlier pixels themselves excluded).
    const ImageF ref_y = analysis::luminance(sc.reference);
    const ImageF ya = analysis::luminance(a.color), yb = analysis::luminance(b.color), ymc = analysis::luminance(sc.mean);
    const double edges[] = {1.0, 1.0 * sigma, 2.0 * sigma, 3.0 * sigma, 4.0 * sigma, static_cast<double>(support) + 1.0, 1e9};
    std::printf("N = %d, sigma = %.2f px, kernel support %d px, %d outliers\n", spp, sigma, support, count);
    double outside_clean = 0.0, outside_dirty = 0.0, max_change_outside = 0.0, far_clean = 0.0, far_dirty = 0.0;
    for (int bin = 0; bin + 1 < static_cast<int>(std::size(edges)); ++bin) {
        double ea = 0.0, eb = 0.0, emc = 0.0;
        int n = 0;
        for (std::size_t i = 0; i < distance.size(); ++i) {
            const double d = distance[i];
            if (d < edges[bin] || d >= edges[bin + 1]) continue;
            ea += (ya.data[i] - ref_y.data[i]) * (ya.data[i] - ref_y.data[i]);
            eb += (yb.data[i] - ref_y.data[i]) * (yb.data[i] - ref_y.data[i]);
            emc += (ymc.data[i] - ref_y.data[i]) * (ymc.data[i] - ref_y.data[i]);
            ++n;
        }
        std::printf("  distance [%5.1f, %5.1f) px: %6d pixels, MSE with outliers / without: %8.3f (MC's MSE there %.3g)\n",
                    edges[bin], std::min(edges[bin + 1], 999.0), n, n ? eb / ea : 0.0, n ? emc / n : 0.0);
    }
    for (std::size_t i = 0; i < distance.size(); ++i) {
        if (distance[i] >= 4.0 * sigma && distance[i] <= support) {
            far_clean += (ya.data[i] - ref_y.data[i]) * (ya.data[i] - ref_y.data[i]);
            far_dirty += (yb.data[i] - ref_y.data[i]) * (yb.data[i] - ref_y.data[i]);
        }
        if (distance[i] <= support) continue;
        outside_clean += (ya.data[i] - ref_y.data[i]) * (ya.data[i] - ref_y.data[i]);
        outside_dirty += (yb.data[i] - ref_y.data[i]) * (yb.data[i] - ref_y.data[i]);
        for (int c = 0; c < 3; ++c)
            max_change_outside = std::max(max_change_outside,
                                          static_cast<double>(std::abs(a.color.data[i * 4 + c] - b.color.data[i * 4 + c])));
    }
    // The fireflies' error is never multiplied: over the whole image the output's squared error
    // stays at plain MC's with the outliers (with the fixed scale it was 0.54 at N = 4, 0.19 at
    // N = 16, spread into blotches around each outlier; risk selection keeps them in place).
    {
        const ImageF ymc_dirty = analysis::luminance(m1);
        double e_ours = 0.0, e_mc = 0.0;
        for (std::size_t i = 0; i < distance.size(); ++i) {
            e_ours += (yb.data[i] - ref_y.data[i]) * (yb.data[i] - ref_y.data[i]);
            e_mc += (ymc_dirty.data[i] - ref_y.data[i]) * (ymc_dirty.data[i] - ref_y.data[i]);
        }
        std::printf("  whole image, with the outliers: MSE ratio to MC %.3f\n", e_ours / e_mc);
        if (isolate) {
            // The outliers' error is left where it is (it dominates the image's), nothing is added.
            EXPECT_LT(e_ours / e_mc, 1.01);
            // An outlier that stands firefly_ratio above at least 4 of its 8 neighbours (a dark
            // pixel x 100 beside a bright region may not) keeps exactly its value.
            const ImageF y_dirty = analysis::luminance(m1);
            auto lum_at = [&](int x, int y) {
                return y_dirty.at(std::clamp(x, 0, kSize - 1), std::clamp(y, 0, kSize - 1), 0);
            };
            int isolated = 0;
            for (const Outlier& o : outliers) {
                int darker = 0;
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx)
                        if ((dx || dy) && settings.firefly_ratio * lum_at(o.x + dx, o.y + dy) < lum_at(o.x, o.y)) ++darker;
                if (darker < 4) continue;
                ++isolated;
                for (int c = 0; c < 3; ++c)
                    ASSERT_EQ(b.color.at(o.x, o.y, c), m1.at(o.x, o.y, c)) << "an isolated firefly keeps its value";
            }
            std::printf("  %d of %d outliers isolated\n", isolated, count);
            EXPECT_GT(isolated, count * 3 / 4);
        } else {
            // Risk selection: the outliers' neighbours see the spread radiance as a bias and stop
            // widening, so an outlier stays about where it is: its error is kept, nothing is added.
            EXPECT_LT(e_ours / e_mc, 1.01);
        }
    }
    // From 4 sigma to the support: measured 1.007 (N = 4) and 1.021 (N = 16).
    EXPECT_NEAR(far_dirty / far_clean, 1.0, 0.05);
    // Beyond the support nothing can change: not within a tolerance, exactly.
    EXPECT_GT(outside_clean, 0.0) << "no pixel outside every outlier's support: the test would be empty";
    EXPECT_EQ(max_change_outside, 0.0);
    EXPECT_EQ(outside_dirty, outside_clean);

    // Energy: the filtered mean keeps the total M1 (the filter is doubly stochastic), also with the
    // outliers; the output's total drifts only by the remap noise's own sum over the image, which
    // the loud noise around the fireflies makes larger (measured 0.5e-3 .. 3.4e-3).
    for (int c = 0; c < 3; ++c) {
        double in = 0.0, mean = 0.0, color = 0.0;
        for (std::size_t i = 0; i < m1.pixel_count(); ++i) {
            in += m1.data[i * 4 + c];
            mean += b.mean.data[i * 4 + c];
            color += b.color.data[i * 4 + c];
        }
        std::printf("  channel %d: total filtered mean / total M1 - 1 = %.2e, total output / total M1 - 1 = %.2e\n", c,
                    mean / in - 1.0, color / in - 1.0);
        EXPECT_NEAR(mean / in, 1.0, 1e-5) << "channel " << c;
        EXPECT_NEAR(color / in, 1.0, 5e-3) << "channel " << c;
    }
}

INSTANTIATE_TEST_SUITE_P(SampleCountsAndIsolation, Fireflies, ::testing::Combine(::testing::Values(4, 16), ::testing::Bool()));

}  // namespace
}  // namespace bnr::test
