// The noise balance (Settings::noise_balance_levels): with a heavy-tailed non-negative marginal the
// remap puts a pixel's variance into a few large values, and the realised noise of a frame sums to
// a visible share of its energy; balanced, the output's total is the filtered mean's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"
#include "bnr/synthetic/rng.hpp"
#include "support/gpu_test.hpp"

namespace bnr::test {
namespace {

constexpr int kSize = 64;

struct Frame {
    ImageF mean, m2, normal_depth;
};

// A flat wall at N = 1 whose samples are heavy-tailed (Pareto, tail index 1.5, mean 0.5): many
// pixels have a relative variance far above 1, where the power marginal is a steep power law.
Frame heavy_tailed_wall(std::uint64_t seed) {
    Frame f{ImageF(kSize, kSize, 4), ImageF(kSize, kSize, 4), ImageF(kSize, kSize, 4)};
    synthetic::SplitMix64 rng{seed};
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const double v = 0.5 / 3.0 * std::pow(rng.uniform(), -1.0 / 1.5);
            for (int c = 0; c < 3; ++c) {
                f.mean.at(x, y, c) = static_cast<float>(v);
                f.m2.at(x, y, c) = static_cast<float>(v * v);
            }
            f.mean.at(x, y, 3) = f.m2.at(x, y, 3) = 1.0f;
            const float nd[4] = {0.0f, 0.0f, 1.0f, 5.0f};
            for (int c = 0; c < 4; ++c) f.normal_depth.at(x, y, c) = nd[c];
        }
    return f;
}

double total(const ImageF& img, int c) {
    double t = 0.0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) t += img.at(x, y, c);
    return t;
}

class NoiseBalance : public GpuTest {};

TEST_F(NoiseBalance, OutputKeepsTheFilteredEnergy) {
    Reconstructor rec(ctx, kSize, kSize);
    for (std::uint64_t seed : {3u, 4u, 5u}) {
        const Frame f = heavy_tailed_wall(seed);
        HostFrame frame;
        frame.mean = &f.mean;
        frame.second_moment = &f.m2;
        frame.normal_depth = &f.normal_depth;
        frame.spp = 1.0f;
        // The balance alone: the fallback would send part of the output back to the input, and the
        // firefly test (on at N = 1 by default) would leave the heaviest pixels as rendered.
        Settings on;
        on.fallback_window = 0;
        on.firefly_ratio = 0.0f;
        Settings off = on;
        off.noise_balance_levels = 0;
        const HostResult unbalanced = rec.run(frame, off);
        const HostResult balanced = rec.run(frame, on);
        const HostResult cpu = reference::reconstruct(frame, on);
        const double mean = total(balanced.mean, 0);
        const double drift_off = total(unbalanced.color, 0) / mean - 1.0, drift_on = total(balanced.color, 0) / mean - 1.0;
        std::printf("seed %d: output total / filtered mean total - 1: unbalanced %+.4f%%, balanced %+.6f%% (CPU %+.6f%%)\n",
                    static_cast<int>(seed), 100.0 * drift_off, 100.0 * drift_on, 100.0 * (total(cpu.color, 0) / mean - 1.0));
        EXPECT_NEAR(total(unbalanced.mean, 0) / mean, 1.0, 1e-6) << "the balance changes the colour only";
        EXPECT_NEAR(drift_on, 0.0, 1e-4);
        int negative = 0;
        double worst = 0.0;
        for (int y = 0; y < kSize; ++y)
            for (int x = 0; x < kSize; ++x) {
                negative += balanced.color.at(x, y, 0) < 0.0f ? 1 : 0;
                const double a = balanced.color.at(x, y, 0), b = cpu.color.at(x, y, 0);
                worst = std::fmax(worst, std::abs(a - b) / (std::abs(b) + 0.05));
            }
        EXPECT_EQ(negative, 0);
        // The power law is steep here (relative variances up to ~1e3), so float and double differ
        // more than on ordinary frames (as for matched channels in test_gpu_vs_reference.cpp).
        EXPECT_LT(worst, 1e-2) << "GPU against the CPU reference";
        if (seed == 3u) {
            EXPECT_GT(std::abs(drift_off), 1e-3) << "the scene must show the drift";
        }
    }
}

// The uniform marginal (the poster's) can go negative, so there is nothing to scale: the balance
// does not apply, and the output is the same with or without it.
TEST_F(NoiseBalance, NotAppliedWithTheUniformMarginal) {
    const Frame f = heavy_tailed_wall(9);
    HostFrame frame;
    frame.mean = &f.mean;
    frame.second_moment = &f.m2;
    frame.normal_depth = &f.normal_depth;
    frame.spp = 1.0f;
    Reconstructor rec(ctx, kSize, kSize);
    Settings on;
    on.marginal = Marginal::Uniform;
    Settings off = on;
    off.noise_balance_levels = 0;
    const HostResult a = rec.run(frame, on), b = rec.run(frame, off);
    for (std::size_t i = 0; i < a.color.data.size(); ++i) ASSERT_EQ(a.color.data[i], b.color.data[i]);
}

TEST(NoiseBalanceSettings, OutOfRangeLevelsAreNamed) {
    for (int levels : {-1, 13}) {
        Settings s;
        s.noise_balance_levels = levels;
        try {
            s.validate();
            ADD_FAILURE() << "no error for " << levels;
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("noise_balance_levels"), std::string::npos) << e.what();
        }
    }
    EXPECT_EQ(Settings::poster().noise_balance_levels, 0);
}

}  // namespace
}  // namespace bnr::test
