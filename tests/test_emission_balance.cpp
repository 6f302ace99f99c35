// Emission balance (Settings::emission_balance_levels, shaders/emission_balance.comp): with both
// emission inputs, the converged emission that bnr adds back carries the frame's own emission
// energy, the difference moved only among the converged emission nearby.
// The frames here have nothing but emission (the non-emitted radiance is 0, so its remap adds 0):
// the output is exactly the emission added back.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"
#include "bnr/synthetic/rng.hpp"
#include "support/gpu_test.hpp"

namespace bnr::test {
namespace {

constexpr int kWidth = 160;
constexpr int kHeight = 64;

// Axis-aligned emitters with non-integer bounds, so their outlines are partly covered.
struct Emitter {
    double x0, y0, x1, y1;
    double radiance[3];
};

double overlap(int p, double lo, double hi) { return std::fmax(0.0, std::fmin(p + 1.0, hi) - std::fmax(p + 0.0, lo)); }

struct EmissionFrame {
    ImageF mean, m2, normal_depth, emission, emission_m2, converged;
};

// N samples per pixel, each seeing an emitter with the probability of its coverage. The converged
// emission is the coverage times the radiance. A flat wall behind, which reflects nothing.
EmissionFrame render(const std::vector<Emitter>& emitters, int spp, std::uint64_t seed) {
    EmissionFrame f{ImageF(kWidth, kHeight, 4), ImageF(kWidth, kHeight, 4), ImageF(kWidth, kHeight, 4),
                    ImageF(kWidth, kHeight, 4), ImageF(kWidth, kHeight, 4), ImageF(kWidth, kHeight, 4)};
    synthetic::SplitMix64 rng{seed};
    for (int y = 0; y < kHeight; ++y)
        for (int x = 0; x < kWidth; ++x) {
            double e1[3] = {}, e2[3] = {}, conv[3] = {};
            for (const Emitter& em : emitters) {
                const double c = overlap(x, em.x0, em.x1) * overlap(y, em.y0, em.y1);
                int hits = 0;
                for (int k = 0; k < spp; ++k) hits += rng.uniform() < c ? 1 : 0;
                for (int ch = 0; ch < 3; ++ch) {
                    e1[ch] += em.radiance[ch] * hits / spp;
                    e2[ch] += em.radiance[ch] * em.radiance[ch] * hits / spp;
                    conv[ch] += em.radiance[ch] * c;
                }
            }
            for (int ch = 0; ch < 3; ++ch) {
                f.mean.at(x, y, ch) = f.emission.at(x, y, ch) = static_cast<float>(e1[ch]);
                f.m2.at(x, y, ch) = f.emission_m2.at(x, y, ch) = static_cast<float>(e2[ch]);
                f.converged.at(x, y, ch) = static_cast<float>(conv[ch]);
            }
            const float nd[4] = {0.0f, 0.0f, 1.0f, 10.0f};
            for (int ch = 0; ch < 4; ++ch) f.normal_depth.at(x, y, ch) = nd[ch];
            for (ImageF* img : {&f.mean, &f.m2, &f.emission, &f.emission_m2, &f.converged}) img->at(x, y, 3) = 1.0f;
        }
    return f;
}

HostFrame frame_of(const EmissionFrame& f, float spp) {
    HostFrame h;
    h.mean = &f.mean;
    h.second_moment = &f.m2;
    h.normal_depth = &f.normal_depth;
    h.emission = &f.emission;
    h.emission_second_moment = &f.emission_m2;
    h.converged_emission = &f.converged;
    h.spp = spp;
    return h;
}

// Without the energy limit, which would scale the image towards the frame's total whatever the
// balance does (tests/test_energy_limit.cpp).
Settings with_levels(int levels) {
    Settings s;
    s.emission_balance_levels = levels;
    s.energy_tolerance = 0.0f;
    return s;
}

double channel_sum(const ImageF& img, int c) {
    double sum = 0.0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) sum += img.at(x, y, c);
    return sum;
}

// Squared error against the converged emission over the pixels inside [x0, x1).
double mse_columns(const ImageF& img, const ImageF& converged, int x0, int x1) {
    double sum = 0.0;
    int count = 0;
    for (int y = 0; y < kHeight; ++y)
        for (int x = x0; x < x1; ++x)
            for (int c = 0; c < 3; ++c) {
                const double e = img.at(x, y, c) - converged.at(x, y, c);
                sum += e * e;
                ++count;
            }
    return sum / count;
}

const std::vector<Emitter> kTwoLights = {
    {10.3, 12.6, 41.7, 50.2, {30.0, 25.0, 20.0}},   // a large light
    {60.5, 30.5, 62.5, 32.5, {80.0, 80.0, 80.0}},   // a small one (2 x 2 px, each half covered)
    {120.4, 20.2, 140.8, 44.9, {5.0, 10.0, 15.0}},  // far from both: beyond the footprint of 3 levels
};

class EmissionBalance : public GpuTest {};

// The total of each channel is the frame's own emission total (float rounding), not the converged
// one's; nothing is negative; and the light's outline noise is still gone.
TEST_F(EmissionBalance, KeepsTheFramesEmissionEnergy) {
    Reconstructor rec(ctx, kWidth, kHeight);
    for (int spp : {1, 4}) {
        const EmissionFrame f = render(kTwoLights, spp, 40 + spp);
        const HostResult off = rec.run(frame_of(f, static_cast<float>(spp)), with_levels(0));
        const HostResult on = rec.run(frame_of(f, static_cast<float>(spp)), with_levels(3));
        for (int c = 0; c < 3; ++c) {
            const double frame = channel_sum(f.emission, c), converged = channel_sum(f.converged, c);
            std::printf("N = %d, channel %d: frame %.6g, converged %.6g (%+.3f%%), balanced %.6g (%+.5f%%), off %.6g\n", spp,
                        c, frame, converged, 100.0 * (converged / frame - 1.0), channel_sum(on.color, c),
                        100.0 * (channel_sum(on.color, c) / frame - 1.0), channel_sum(off.color, c));
            EXPECT_NEAR(channel_sum(on.color, c) / frame, 1.0, 1e-5);
            EXPECT_NEAR(channel_sum(off.color, c) / converged, 1.0, 1e-5);
            EXPECT_GT(std::abs(converged / frame - 1.0), 1e-3) << "the test needs frames whose emission total is off";
        }
        float lowest = 0.0f;
        for (float v : on.color.data) lowest = std::fmin(lowest, v);
        EXPECT_EQ(lowest, 0.0f);
        // The outline noise stays gone: the balanced image is far closer to the converged emission
        // than the frame's own emission is.
        const double mse_frame = mse_columns(f.emission, f.converged, 0, kWidth);
        const double mse_on = mse_columns(on.color, f.converged, 0, kWidth);
        std::printf("N = %d: MSE against the converged emission: frame %.4g, balanced %.4g\n", spp, mse_frame, mse_on);
        EXPECT_LT(mse_on, 0.05 * mse_frame);
    }
}

// Where the frame saw exactly the converged emission, the balance changes nothing.
TEST_F(EmissionBalance, IsTheConvergedEmissionWhenTheFrameAgrees) {
    EmissionFrame f = render(kTwoLights, 4, 7);
    f.emission = f.converged;
    f.mean = f.converged;
    Reconstructor rec(ctx, kWidth, kHeight);
    const HostResult on = rec.run(frame_of(f, 4.0f), with_levels(3));
    double worst = 0.0;
    for (std::size_t i = 0; i < on.color.data.size(); ++i)
        worst = std::fmax(worst, std::abs(on.color.data[i] - f.converged.data[i]) / (f.converged.data[i] + 1e-3));
    EXPECT_LT(worst, 1e-5);
}

// A difference moves only within the cascade's footprint (2 (2^L - 1) blocks of 4 px per axis, and
// within its block), only onto converged emission, and stays where it is when no converged emission
// is near.
TEST_F(EmissionBalance, MovesTheDifferenceOnlyNearby) {
    const int levels = 1;  // 2 blocks: a difference reaches at most 11 px
    EmissionFrame f = render(kTwoLights, 4, 9);
    // The far light's pixels are exact, so whatever changes there came from elsewhere.
    for (int y = 0; y < kHeight; ++y)
        for (int x = 100; x < kWidth; ++x)
            for (int c = 0; c < 3; ++c) f.emission.at(x, y, c) = f.mean.at(x, y, c) = f.converged.at(x, y, c);
    // A stray emission sample on the bare wall, 28 px (7 blocks) from any converged emission.
    f.emission.at(90, 5, 0) = f.mean.at(90, 5, 0) = 3.0f;
    Reconstructor rec(ctx, kWidth, kHeight);
    const HostResult on = rec.run(frame_of(f, 4.0f), with_levels(levels));
    EXPECT_LT(mse_columns(on.color, f.converged, 100, kWidth), 1e-12) << "the far light took a share";
    EXPECT_NEAR(on.color.at(90, 5, 0), 3.0f, 1e-5) << "with no converged emission near, it stays in place";
    for (int y = 0; y < kHeight; ++y)
        for (int x = 0; x < kWidth; ++x) {
            if (f.converged.at(x, y, 1) != 0.0f || (x == 90 && y == 5)) continue;
            ASSERT_EQ(on.color.at(x, y, 1), 0.0f) << "the wall at " << x << "," << y << " got emission";
        }
    // The CPU reference agrees.
    const HostResult cpu = reference::reconstruct(frame_of(f, 4.0f), with_levels(levels));
    double worst = 0.0;
    for (std::size_t i = 0; i < cpu.color.data.size(); ++i)
        worst = std::fmax(worst, std::abs(cpu.color.data[i] - on.color.data[i]) / (std::abs(cpu.color.data[i]) + 1e-2));
    EXPECT_LT(worst, 1e-4);
}

// The frame's emission missing a small light altogether (N = 1): the energy to take away exceeds
// what the light's neighbourhood has; the emission added back is clamped at 0, never negative.
TEST_F(EmissionBalance, NeverNegative) {
    EmissionFrame f = render(kTwoLights, 1, 11);
    for (int y = 28; y < 36; ++y)
        for (int x = 56; x < 66; ++x)
            for (int c = 0; c < 3; ++c) f.emission.at(x, y, c) = f.mean.at(x, y, c) = f.emission_m2.at(x, y, c) = f.m2.at(x, y, c) = 0.0f;
    Reconstructor rec(ctx, kWidth, kHeight);
    for (int levels : {1, 3}) {
        const HostResult on = rec.run(frame_of(f, 1.0f), with_levels(levels));
        const HostResult cpu = reference::reconstruct(frame_of(f, 1.0f), with_levels(levels));
        // With one level (a footprint of 2 blocks) the clamp is what keeps the small light's pixels at 0,
        // and the total is then above the frame's, by what was clamped.
        const double excess = channel_sum(on.color, 1) / channel_sum(f.emission, 1) - 1.0;
        std::printf("levels %d: total over the frame's %+.4f%%\n", levels, 100.0 * excess);
        if (levels == 1) {
            EXPECT_GT(excess, 1e-4);
        }
        for (std::size_t i = 0; i < on.color.data.size(); ++i) {
            ASSERT_GE(on.color.data[i], 0.0f) << "levels " << levels << ", value " << i;
            ASSERT_NEAR(on.color.data[i], cpu.color.data[i], 1e-4 * (std::abs(cpu.color.data[i]) + 1e-2)) << i;
        }
    }
}

// A non-finite frame emission says nothing of the difference there: its pixel is filled and gets
// the balanced emission; a non-finite converged emission makes its pixel (only) a hole.
TEST_F(EmissionBalance, NonFiniteInputsStayLocal) {
    EmissionFrame f = render(kTwoLights, 4, 13);
    f.emission.at(20, 20, 1) = std::numeric_limits<float>::quiet_NaN();
    f.converged.at(30, 40, 0) = std::numeric_limits<float>::infinity();
    Reconstructor rec(ctx, kWidth, kHeight);
    const HostResult on = rec.run(frame_of(f, 4.0f), with_levels(3));
    const HostResult cpu = reference::reconstruct(frame_of(f, 4.0f), with_levels(3));
    int nan_pixels = 0;
    for (int y = 0; y < kHeight; ++y)
        for (int x = 0; x < kWidth; ++x) nan_pixels += std::isnan(on.color.at(x, y, 1)) ? 1 : 0;
    EXPECT_EQ(nan_pixels, 1);
    EXPECT_TRUE(std::isnan(on.color.at(30, 40, 1)));
    EXPECT_TRUE(std::isnan(cpu.color.at(30, 40, 1)));
    EXPECT_TRUE(std::isfinite(on.color.at(20, 20, 1)));
    EXPECT_NEAR(on.color.at(20, 20, 1), cpu.color.at(20, 20, 1), 1e-3);
}

TEST(EmissionBalanceSettings, OutOfRangeLevelsAreNamed) {
    for (int levels : {-1, 13}) {
        Settings s;
        s.emission_balance_levels = levels;
        try {
            s.validate();
            ADD_FAILURE() << "no error for " << levels;
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
            EXPECT_NE(std::string(e.what()).find("emission_balance_levels"), std::string::npos) << e.what();
        }
    }
    // Off by default: energy is judged against the converged image (docs/results.md).
    EXPECT_EQ(Settings{}.emission_balance_levels, 0);
    EXPECT_EQ(Settings::poster().emission_balance_levels, 0);
}

}  // namespace
}  // namespace bnr::test
