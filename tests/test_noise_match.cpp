// The noise match (Settings::noise_match_blocks): the remap's variance follows the noise the input
// really has. Over a window of 4x4 blocks, the input's realised residual from the filtered mean is
// compared with what the remap's variance expects of it, and their ratio scales the variance
// (docs/method.md "The noise match"). A flat wall with a known truth whose second moments state the
// noise wrongly on purpose: the output's error then follows the input's, not the moments'.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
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

// A wall of 0.5, N = 4, uniform noise of relative deviation 0.5, whose second moments say the
// samples' variance is `stated` times what it is.
WallScene misstated_wall(double stated, std::uint64_t seed) {
    WallScene s = wall_scene(kSize, 4, seed, [](int, int) { return 0.5; }, 0.0, -1, -1, 0.5);
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x)
            for (int c = 0; c < 3; ++c) {
                const double m1 = s.mean.at(x, y, c), m2 = s.m2.at(x, y, c);
                s.m2.at(x, y, c) = static_cast<float>(m1 * m1 + stated * (m2 - m1 * m1));
            }
    return s;
}

// The fixed scale and no fallback: what the remap draws is what its variance says.
Settings plain(int blocks) {
    Settings s;
    s.scale_selection = ScaleSelection::Fixed;
    s.fallback_window = 0;
    s.noise_match_blocks = blocks;
    return s;
}

double mse(const ImageF& img, const ImageF& truth) {
    double sum = 0.0;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const double d = img.at(x, y, 0) - truth.at(x, y, 0);
            sum += d * d;
        }
    return sum / (kSize * kSize);
}

class NoiseMatch : public GpuTest {};

// Second moments that state half or twice the noise: without the noise match the output's error is
// that much below or above the input's; with it, the input's.
TEST_F(NoiseMatch, FollowsTheRealisedNoiseWhereTheMomentsMisstateIt) {
    Reconstructor rec(ctx, kSize, kSize);
    for (double stated : {0.5, 2.0}) {
        double off_sum = 0.0, on_sum = 0.0;
        for (std::uint64_t seed : {3u, 4u, 5u}) {
            const WallScene s = misstated_wall(stated, seed);
            const double mc = mse(s.mean, s.truth);
            off_sum += mse(rec.run(frame_of(s), plain(0)).color, s.truth) / mc;
            on_sum += mse(rec.run(frame_of(s), plain(5)).color, s.truth) / mc;
        }
        const double off = off_sum / 3.0, on = on_sum / 3.0;
        std::printf("moments stating %.1fx the noise: MSE ratio %.3f without the noise match, %.3f with it\n", stated, off, on);
        EXPECT_NEAR(off, stated, 0.25 * stated) << "the scene must be one where the moments mislead";
        EXPECT_NEAR(on, 1.0, 0.06) << stated;
    }
}

// Where the moments are right (the same wall as rendered), the noise match changes little.
TEST_F(NoiseMatch, LeavesRightMomentsNearlyAlone) {
    Reconstructor rec(ctx, kSize, kSize);
    const WallScene s = misstated_wall(1.0, 6);
    const double mc = mse(s.mean, s.truth);
    const double off = mse(rec.run(frame_of(s), plain(0)).color, s.truth) / mc;
    const double on = mse(rec.run(frame_of(s), plain(5)).color, s.truth) / mc;
    std::printf("moments as rendered: MSE ratio %.3f without, %.3f with the noise match\n", off, on);
    EXPECT_NEAR(on, off, 0.03);
    EXPECT_NEAR(on, 1.0, 0.06);
}

// The GPU and the CPU reference agree, with the defaults (scale selection by risk, the fallback) and
// with the fixed scale, on a wall with a firefly (the gain's clamp) and misstated moments.
TEST_F(NoiseMatch, MatchesTheCpuReference) {
    Reconstructor rec(ctx, kSize, kSize);
    WallScene s = misstated_wall(0.5, 8);
    for (int c = 0; c < 3; ++c) {  // a firefly: one sample of 40 among four
        const double m1 = s.mean.at(20, 20, c), m2 = s.m2.at(20, 20, c);
        s.mean.at(20, 20, c) = static_cast<float>(m1 + 40.0 / 4.0);
        s.m2.at(20, 20, c) = static_cast<float>(m2 + 1600.0 / 4.0);
    }
    auto apart = [](const ImageF& gpu, const ImageF& cpu) {
        double worst = 0.0;
        for (std::size_t i = 0; i < gpu.data.size(); ++i)
            if (i % 4 != 3) worst = std::fmax(worst, std::fabs(gpu.data[i] - cpu.data[i]) / (std::fabs(cpu.data[i]) + 0.05));
        return worst;
    };
    for (ScaleSelection selection : {ScaleSelection::Fixed, ScaleSelection::Risk}) {
        Settings off = Settings{}, on = Settings{};
        off.scale_selection = on.scale_selection = selection;
        off.noise_match_blocks = 0;
        on.noise_match_blocks = 5;
        const HostResult gpu_off = rec.run(frame_of(s), off), cpu_off = reference::reconstruct(frame_of(s), off);
        const HostResult gpu = rec.run(frame_of(s), on), cpu = reference::reconstruct(frame_of(s), on);
        const double colour_off = apart(gpu_off.color, cpu_off.color), colour_on = apart(gpu.color, cpu.color);
        const double variance_off = apart(gpu_off.variance, cpu_off.variance), variance_on = apart(gpu.variance, cpu.variance);
        double changed = 0.0;  // how far the noise match moved the variance (it must, for the test to mean anything)
        for (std::size_t i = 0; i < cpu.variance.data.size(); ++i)
            if (i % 4 != 3)
                changed = std::fmax(changed, std::fabs(cpu.variance.data[i] - cpu_off.variance.data[i]) /
                                                 (std::fabs(cpu_off.variance.data[i]) + 1e-6));
        std::printf("%s: GPU and CPU colours apart by %.2e without, %.2e with the noise match; variances %.2e and %.2e "
                    "(the noise match moved the variance by up to %.0f%%)\n",
                    name_of(selection), colour_off, colour_on, variance_off, variance_on, 100.0 * changed);
        EXPECT_GT(changed, 0.3);
        EXPECT_LT(variance_on, std::fmax(2e-3, 1.25 * variance_off)) << name_of(selection);
        EXPECT_LT(colour_on, std::fmax(2e-3, colour_off + 5e-4)) << name_of(selection);
    }
}

// A step that no G-buffer term shows: with the fixed scale the kernels blur it, its residual is
// bias, and the noise match counts it as noise (the gain near the step rises, up to its clamp);
// with scale selection by risk (the default) the kernels stop at it and the noise level stays.
TEST_F(NoiseMatch, AnUnseenStepRaisesTheNoiseOnlyWhereTheFilterBlursIt) {
    Reconstructor rec(ctx, kSize, kSize);
    const WallScene s = wall_scene(kSize, 16, 12, [](int x, int) { return x < kSize / 2 ? 0.2 : 0.8; }, 0.0, -1, -1, 0.5);
    auto band = [&](const HostResult& r, int x0, int x1) {  // mean remap variance (green) in columns [x0, x1)
        double sum = 0;
        for (int y = 0; y < kSize; ++y)
            for (int x = x0; x < x1; ++x) sum += r.variance.at(x, y, 1);
        return sum / (kSize * (x1 - x0));
    };
    double near_far[2][2];  // [scale selection][noise match]
    for (int risk = 0; risk < 2; ++risk)
        for (int match = 0; match < 2; ++match) {
            Settings st;
            st.scale_selection = risk ? ScaleSelection::Risk : ScaleSelection::Fixed;
            st.fallback_window = 0;
            st.noise_match_blocks = match ? 5 : 0;
            const HostResult r = rec.run(frame_of(s), st);
            near_far[risk][match] = band(r, kSize / 2 - 3, kSize / 2) / band(r, 4, kSize / 2 - 16);
        }
    std::printf("remap variance next to the step / far from it: fixed scale %.3f without, %.3f with the noise match; "
                "risk %.3f without, %.3f with\n",
                near_far[0][0], near_far[0][1], near_far[1][0], near_far[1][1]);
    EXPECT_GT(near_far[0][1], 1.5 * near_far[0][0]);
    EXPECT_LT(near_far[1][1], 1.25 * near_far[1][0]);
}

// The host's own mean is not bnr's filter: the noise match does not run with it.
TEST_F(NoiseMatch, DoesNotRunWithTheHostsMean) {
    Reconstructor rec(ctx, kSize, kSize);
    const WallScene s = misstated_wall(0.5, 9);
    HostFrame f = frame_of(s);
    f.host_mean = &s.truth;
    const HostResult off = rec.run(f, plain(0)), on = rec.run(f, plain(5));
    EXPECT_EQ(off.color.data, on.color.data);
}

TEST(NoiseMatchSettings, BlocksAreZeroOrOddInRange) {
    for (int ok : {0, 1, 5, 63}) {
        Settings s;
        s.noise_match_blocks = ok;
        EXPECT_NO_THROW(s.validate()) << ok;
    }
    for (int bad : {-1, 2, 4, 65, 1000}) {
        Settings s;
        s.noise_match_blocks = bad;
        try {
            s.validate();
            ADD_FAILURE() << bad << " was accepted";
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
            EXPECT_NE(std::string(e.what()).find("noise_match_blocks"), std::string::npos) << e.what();
        }
    }
    EXPECT_EQ(Settings::poster().noise_match_blocks, 0);
}

// The ratio of the sums, within [1/4, 4]; 1 where nothing counted.
TEST(NoiseMatchMath, GainIsTheClampedRatio) {
    EXPECT_DOUBLE_EQ(math::noise_match_gain(3.0, 2.0), 1.5);
    EXPECT_DOUBLE_EQ(math::noise_match_gain(100.0, 1.0), 4.0);
    EXPECT_DOUBLE_EQ(math::noise_match_gain(0.0, 1.0), 0.25);
    EXPECT_DOUBLE_EQ(math::noise_match_gain(5.0, 0.0), 1.0);
    EXPECT_DOUBLE_EQ(math::noise_match_gain(std::nan(""), 1.0), 1.0);
    const double flat = 0.3;  // the flat kernel's 2 w - K: 1 - 2 w + K = 0.7
    EXPECT_DOUBLE_EQ(math::noise_match_residual_factor(0.01, flat), 0.7);   // its own kernel
    EXPECT_DOUBLE_EQ(math::noise_match_residual_factor(0.2, flat), 1.0 - 0.6);  // cut by an edge: 1 - 3 kappa
    EXPECT_TRUE(math::noise_match_counts(0.25, flat));   // 1 - 0.75 = 0.25
    EXPECT_FALSE(math::noise_match_counts(0.26, flat));  // 0.22
    EXPECT_FALSE(math::noise_match_counts(-1.0, flat));
    EXPECT_FALSE(math::noise_match_counts(0.01, 0.8));  // the residual holds a fifth of the noise
}

// The flat kernel's deficit 2 w - K of E (y - f)^2 / v: exact (the 1D composite of every level) up
// to three levels, within 10% beyond (where it is below 0.02). The kappa the levels track on a flat
// region (the product of each level's sum of squared weights) is at most K.
TEST(NoiseMatchMath, FlatResidualIsTheCascades) {
    for (double sigma : {0.6, 0.9, 1.0, 1.2, 1.44, 2.0, 2.5, 3.79, 4.5, 6.0, 10.0, 20.0}) {
        const double sigma2 = sigma * sigma;
        const int levels = math::levels_for_variance(sigma2);
        const int reach = 2 * ((1 << levels) - 1);
        std::vector<double> k(static_cast<std::size_t>(2 * reach + 1), 0.0), next(k.size());
        k[static_cast<std::size_t>(reach)] = 1.0;
        double tracked = 1.0;
        for (int level = 0; level < levels; ++level) {
            const math::real4 h = math::level_taps(sigma2, level);
            const int s = math::level_step(level);
            for (int i = 0; i < static_cast<int>(k.size()); ++i) {
                double acc = h.x * k[static_cast<std::size_t>(i)];
                for (int j = 1; j <= 2; ++j)
                    for (int sign : {-1, 1}) {
                        const int t = i + sign * j * s;
                        if (t >= 0 && t < static_cast<int>(k.size())) acc += (j == 1 ? h.y : h.z) * k[static_cast<std::size_t>(t)];
                    }
                next[static_cast<std::size_t>(i)] = acc;
            }
            k = next;
            const double s1 = h.x * h.x + 2.0 * h.y * h.y + 2.0 * h.z * h.z;
            tracked *= s1 * s1;
        }
        double kappa1 = 0.0;
        for (double v : k) kappa1 += v * v;
        const double w = std::pow(k[static_cast<std::size_t>(reach)], 2.0), kappa = kappa1 * kappa1;
        const double deficit = math::flat_residual_deficit(sigma2);
        EXPECT_LE(tracked, kappa * (1.0 + 1e-9)) << "the levels' kappa is at most the composite's, sigma " << sigma;
        if (levels <= 3)
            EXPECT_NEAR(deficit, 2.0 * w - kappa, 1e-9) << "sigma " << sigma;
        else
            EXPECT_NEAR(deficit, 2.0 * w - kappa, 0.1 * (2.0 * w - kappa)) << "sigma " << sigma;
        // On a flat region (the tracked kappa) the factor is the composite's own 1 - 2 w + K, or
        // 1 - 3 kappa where that is less (a single narrow level).
        EXPECT_NEAR(math::noise_match_residual_factor(tracked, deficit), std::fmin(1.0 - 2.0 * w + kappa, 1.0 - 3.0 * tracked),
                    levels <= 3 ? 1e-9 : 2e-3) << sigma;
    }
}

}  // namespace
}  // namespace bnr::test
