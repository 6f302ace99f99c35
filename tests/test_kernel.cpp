// The filter's shape: the effective kernel's width, edge stopping, energy conservation, the plan.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "bnr/pass_plan.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr_math.h"
#include "support/gpu_test.hpp"
#include "support/random_frame.hpp"

namespace bnr::test {
namespace {

struct Frame {
    ImageF mean, m2, nd;
};

Frame flat_frame(int w, int h) {
    Frame f{ImageF(w, h, 4, 0.0f), ImageF(w, h, 4, 0.0f), ImageF(w, h, 4, 0.0f)};
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            f.nd.at(x, y, 2) = 1.0f;
            f.nd.at(x, y, 3) = 2.0f;
        }
    return f;
}

HostFrame host_frame(const Frame& f, float spp) {
    HostFrame h;
    h.mean = &f.mean;
    h.second_moment = &f.m2;
    h.normal_depth = &f.nd;
    h.spp = spp;
    return h;
}

// The names the tools use for the settings' enums: each parses back to itself, others are refused.
TEST(SettingsNames, RoundTripAndUnknownNames) {
    for (ChannelMode m : {ChannelMode::Shared, ChannelMode::Decorrelated, ChannelMode::Matched}) {
        ChannelMode back = m == ChannelMode::Shared ? ChannelMode::Matched : ChannelMode::Shared;
        EXPECT_TRUE(parse_name(name_of(m), back));
        EXPECT_EQ(back, m);
    }
    for (VarianceEstimate v : {VarianceEstimate::Pooled, VarianceEstimate::WithinPixel}) {
        VarianceEstimate back = v == VarianceEstimate::Pooled ? VarianceEstimate::WithinPixel : VarianceEstimate::Pooled;
        EXPECT_TRUE(parse_name(name_of(v), back));
        EXPECT_EQ(back, v);
    }
    for (Marginal m : {Marginal::Uniform, Marginal::Power, Marginal::Lognormal}) {
        Marginal back = m == Marginal::Uniform ? Marginal::Power : Marginal::Uniform;
        EXPECT_TRUE(parse_name(name_of(m), back));
        EXPECT_EQ(back, m);
    }
    ChannelMode mode = ChannelMode::Decorrelated;
    EXPECT_FALSE(parse_name("Shared", mode));  // names are lower case
    EXPECT_FALSE(parse_name("", mode));
    EXPECT_EQ(mode, ChannelMode::Decorrelated) << "a refused name leaves the value alone";
    Marginal marginal = Marginal::Power;
    EXPECT_FALSE(parse_name("gamma", marginal));
    EXPECT_EQ(marginal, Marginal::Power);
}

TEST(PassPlan, LevelsFollowSigma) {
    Settings s;
    s.sigma0 = 8.0f;
    s.sigma_exponent = 0.5f;
    EXPECT_EQ(plan_passes(s, 1.0).levels, 4);          // sigma^2 = 64: 1 + 4 + 16 < 64 <= 85
    EXPECT_DOUBLE_EQ(plan_passes(s, 4.0).max_kernel_variance, 16.0);
    EXPECT_EQ(plan_passes(s, 4.0).levels, 3);          // 16: 5 < 16 <= 21
    EXPECT_EQ(plan_passes(s, 64.0).levels, 1);         // sigma = 1
    EXPECT_EQ(plan_passes(s, 1024.0).levels, 0);       // sigma = 0.25 px: identity
    EXPECT_EQ(plan_passes(s, 1024.0).dispatched_levels, 1);
    s.sigma0 = 64.0f;
    EXPECT_EQ(plan_passes(s, 1.0).levels, 7);
    s.sigma0 = 10.0f;
    s.sigma_exponent = 0.7f;                           // the defaults: sigma = 10 / N^0.7
    EXPECT_EQ(plan_passes(s, 4.0).levels, 3);          // 3.79^2 = 14.4: 5 < 14.4 <= 21
    EXPECT_EQ(plan_passes(s, 64.0).levels, 1);         // 0.54 px: one fractional level
    EXPECT_EQ(plan_passes(s, 72.0).levels, 1);         // 0.501 px
    EXPECT_EQ(plan_passes(s, 73.0).levels, 0);         // 0.497 px: the identity from N = 73 on

    EXPECT_THROW(plan_passes(s, 0.0), Error);
    EXPECT_THROW(plan_passes(s, NAN), Error);
}

// The cascade's taps (shaders/bnr_math.h, level_taps, the CPU build of the shaders' code): each
// level's taps are normalised and non-negative, and the levels' variances add up to sigma^2 to
// 1e-12 (the fractional level's g is the root of a quartic, by Newton's steps), for kernels from
// just above the identity to eight levels, fractions near 0 and near 1 included.
TEST(KernelTaps, CascadeVarianceIsSigmaSquared) {
    std::vector<double> sigma2s;
    for (double s2 = 0.26; s2 < 20000.0; s2 *= 1.07) sigma2s.push_back(s2);
    for (int levels = 1; levels <= 7; ++levels)
        for (double t : {1e-9, 1e-6, 1e-3, 0.5, 1.0 - 1e-6, 1.0 - 1e-12})
            sigma2s.push_back(math::cascade_variance(levels) + t * std::pow(4.0, levels));
    for (double s2 : sigma2s) {
        double total = 0.0;
        for (int level = 0; level < 16; ++level) {
            const math::real4 h = math::level_taps(s2, level);
            if (h.w == 0.0) {
                EXPECT_EQ(h.x, 1.0);
                EXPECT_FALSE(math::level_is_active(s2, level));
                continue;
            }
            EXPECT_TRUE(math::level_is_active(s2, level));
            EXPECT_GE(h.y, 0.0);
            EXPECT_GE(h.z, 0.0);
            EXPECT_NEAR(h.x + 2.0 * h.y + 2.0 * h.z, 1.0, 1e-14) << "sigma^2 " << s2 << " level " << level;
            total += (2.0 * h.y + 8.0 * h.z) * std::pow(4.0, level);  // 1D variance in steps^2, times step^2
        }
        EXPECT_NEAR(total, s2, 1e-12 * s2) << "sigma^2 " << s2;
    }
}

class Kernel : public GpuTest, public ::testing::WithParamInterface<float> {};

// On a flat G-buffer the response to an impulse is the effective kernel; its standard deviation
// must match sigma (here N = 1, so sigma = sigma0) within 10%.
TEST_P(Kernel, StandardDeviationMatchesSigma) {
    const float sigma = GetParam();
    const int radius = static_cast<int>(std::ceil(4.5 * sigma)) + 4;
    const int size = 2 * radius + 1;
    Frame f = flat_frame(size, size);
    f.mean.at(radius, radius, 0) = 1.0f;
    f.m2.at(radius, radius, 0) = 1.0f;
    Settings s;
    s.sigma0 = sigma;
    s.firefly_ratio = 0.0f;  // an impulse is a firefly: measure the bare kernel
    Reconstructor rec(ctx, static_cast<std::uint32_t>(size), static_cast<std::uint32_t>(size));
    HostResult r = rec.run(host_frame(f, 1.0f), s);
    double total = 0.0, vx = 0.0, vy = 0.0;
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            double e = r.mean.at(x, y, 0);
            total += e;
            vx += e * (x - radius) * (x - radius);
            vy += e * (y - radius) * (y - radius);
        }
    EXPECT_NEAR(total, 1.0, 1e-4) << "the kernel must keep the impulse's energy";
    EXPECT_NEAR(std::sqrt(vx / total), sigma, 0.1 * sigma);
    EXPECT_NEAR(std::sqrt(vy / total), sigma, 0.1 * sigma);
    std::printf("sigma %.1f: measured std x %.3f y %.3f\n", sigma, std::sqrt(vx / total), std::sqrt(vy / total));
}

INSTANTIATE_TEST_SUITE_P(Sigmas, Kernel, ::testing::Values(1.0f, 2.0f, 8.0f, 32.0f, 64.0f));

// Two surfaces side by side; the left one is black. Nothing of the right one may reach it.
void expect_no_leak(const std::shared_ptr<Context>& ctx, bool normal_edge) {
    const int w = 96, h = 32;
    Frame f = flat_frame(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = w / 2; x < w; ++x) {
            for (int c = 0; c < 3; ++c) {
                f.mean.at(x, y, c) = 1.0f;
                f.m2.at(x, y, c) = 3.0f;
            }
            if (normal_edge) {
                f.nd.at(x, y, 0) = 1.0f;
                f.nd.at(x, y, 2) = 0.0f;
            } else {
                f.nd.at(x, y, 3) = 2.5f;  // same normal, a 25% depth step
            }
        }
    Settings s;
    s.sigma0 = 16.0f;
    Reconstructor rec(ctx, w, h);
    HostResult r = rec.run(host_frame(f, 1.0f), s);
    double leaked = 0.0, kept = 0.0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            (x < w / 2 ? leaked : kept) += r.mean.at(x, y, 0);
            if (x < w / 2) {
                EXPECT_LE(std::abs(r.color.at(x, y, 0)), 1e-6f) << "at " << x << "," << y;
            }
        }
    EXPECT_LE(leaked, 1e-6);
    EXPECT_NEAR(kept, w / 2 * h, 1e-2);
}

class Edges : public GpuTest {};

TEST_F(Edges, NoLeakAcrossNormalEdge) { expect_no_leak(ctx, true); }

// An area light mounted a little under a ceiling: same normal, nearly the same depth, a parallel
// plane 0.5% of the depth away. With positions the plane term keeps them apart.
TEST_F(Edges, NoLeakBetweenParallelPlanesWithPositions) {
    const int w = 96, h = 32;
    Frame f = flat_frame(w, h);
    ImageF position(w, h, 4, 1.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const bool light = x >= w / 2;
            position.at(x, y, 0) = 0.02f * static_cast<float>(x);
            position.at(x, y, 1) = 0.02f * static_cast<float>(y);
            position.at(x, y, 2) = light ? 0.01f : 0.0f;  // depth 2: a gap of 0.5% of the depth
            for (int c = 0; c < 3; ++c) {
                f.mean.at(x, y, c) = light ? 50.0f : 0.5f;
                f.m2.at(x, y, c) = light ? 2500.0f : 0.5f;
            }
        }
    HostFrame hf = host_frame(f, 1.0f);
    hf.position = &position;
    Settings s;
    s.sigma0 = 16.0f;
    Reconstructor rec(ctx, w, h);
    HostResult r = rec.run(hf, s);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w / 2; ++x) EXPECT_NEAR(r.mean.at(x, y, 0), 0.5f, 1e-4f) << "at " << x << "," << y;
    // Without positions the depth term alone cannot see a gap this small: the light leaks.
    hf.position = nullptr;
    HostResult leaky = rec.run(hf, s);
    EXPECT_GT(leaky.mean.at(w / 2 - 1, h / 2, 0), 1.0f);
}

// A curved surface (a cylinder seen from the side) is one surface for the plane term.
TEST_F(Edges, PlaneTermFiltersAlongCurvedSurfaces) {
    const int w = 64, h = 16;
    Frame f = flat_frame(w, h);
    ImageF position(w, h, 4, 1.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double a = 0.004 * (x - w / 2);  // radius 5, 0.02 per pixel
            position.at(x, y, 0) = static_cast<float>(5.0 * std::sin(a));
            position.at(x, y, 1) = 0.02f * static_cast<float>(y);
            position.at(x, y, 2) = static_cast<float>(5.0 * std::cos(a) - 7.0);
            f.nd.at(x, y, 0) = static_cast<float>(std::sin(a));
            f.nd.at(x, y, 2) = static_cast<float>(std::cos(a));
            f.mean.at(x, y, 0) = (x + y) % 2 ? 1.0f : 0.0f;
            f.m2.at(x, y, 0) = f.mean.at(x, y, 0);
        }
    HostFrame hf = host_frame(f, 1.0f);
    hf.position = &position;
    Settings s;
    s.sigma0 = 4.0f;
    s.edges.normal_power = 0.0f;  // only the plane term
    s.firefly_ratio = 0.0f;       // the checkerboard's bright pixels stand among dark ones
    Reconstructor rec(ctx, w, h);
    HostResult r = rec.run(hf, s);
    // The checkerboard is averaged out in the middle of the surface.
    EXPECT_NEAR(r.mean.at(w / 2, h / 2, 0), 0.5f, 0.05f);
    EXPECT_NEAR(r.mean.at(w / 4, h / 2, 0), 0.5f, 0.05f);
}
TEST_F(Edges, NoLeakAcrossDepthEdge) { expect_no_leak(ctx, false); }

// With one N for the frame every level is doubly stochastic: the image's total M1 and M2 are kept.
TEST_F(Edges, FilterConservesEnergy) {
    RandomFrame rf = random_frame(80, 60, 7);
    HostFrame h;
    h.mean = &rf.mean;
    h.second_moment = &rf.m2;
    h.normal_depth = &rf.normal_depth;
    h.albedo = &rf.albedo;
    h.spp = 2.0f;
    Settings s;
    s.sigma0 = 12.0f;
    Reconstructor rec(ctx, 80, 60);
    HostResult r = rec.run(h, s);
    // Forgetting the cached descriptor sets and running again gives the same result.
    rec.forget_image_views();
    HostResult again = rec.run(h, s);
    EXPECT_EQ(again.mean.data, r.mean.data);
    for (int c = 0; c < 3; ++c) {
        double in = 0.0, out = 0.0;
        for (int y = 0; y < 60; ++y)
            for (int x = 0; x < 80; ++x) {
                in += rf.mean.at(x, y, c);
                out += r.mean.at(x, y, c);
            }
        EXPECT_NEAR(out / in, 1.0, 1e-5) << "channel " << c;
    }
}

// Settings compare every field: a host that reconstructs only when the settings changed (the
// viewer does) must see a change of any one of them. Each line changes one field alone; the size
// check fails when a field is added without a line here (unless it fits in padding, as a second
// bool beside the first would).
TEST(SettingsEquality, EveryFieldCounts) {
    using Change = void (*)(Settings&);
    const Change changes[] = {
        [](Settings& s) { s.sigma0 = 11.0f; },
        [](Settings& s) { s.sigma_exponent = 0.5f; },
        [](Settings& s) { s.edges.normal_power = 64.0f; },
        [](Settings& s) { s.edges.depth_sigma = 0.01f; },
        [](Settings& s) { s.edges.plane_sigma = 0.01f; },
        [](Settings& s) { s.edges.albedo_sigma = 0.2f; },
        [](Settings& s) { s.edges.color_sigma = 1.0f; },
        [](Settings& s) { s.channel_mode = ChannelMode::Shared; },
        [](Settings& s) { s.variance_estimate = VarianceEstimate::Pooled; },
        [](Settings& s) { s.residual_variance_correction = false; },
        [](Settings& s) { s.residual_bias_correction = true; },
        [](Settings& s) { s.mask_offset_x = 3; },
        [](Settings& s) { s.mask_offset_y = 3; },
        [](Settings& s) { s.marginal = Marginal::Lognormal; },
        [](Settings& s) { s.firefly_ratio = 8.0f; },
        [](Settings& s) { s.firefly_scope = FireflyScope::Always; },
        [](Settings& s) { s.emission_balance_levels = 2; },
        [](Settings& s) { s.noise_balance_levels = 1; },
        [](Settings& s) { s.emission_semantics = EmissionSemantics::SquaredOnly; },
        [](Settings& s) { s.scale_selection = ScaleSelection::Fixed; },
        [](Settings& s) { s.risk_tolerance = 0.5f; },
        [](Settings& s) { s.fallback_window = 0; },
        [](Settings& s) { s.fallback_confidence = 1.0f; },
        [](Settings& s) { s.energy_tolerance = 0.0f; },
        [](Settings& s) { s.local_variance_ratio = 4.0f; },
        [](Settings& s) { s.noise_match_blocks = s.noise_match_blocks == 5 ? 3 : 5; },
    };
    static_assert(sizeof(Settings) == 25 * 4, "a field was added to Settings: add its line above");
    EXPECT_EQ(Settings{}, Settings{});
    for (std::size_t i = 0; i < std::size(changes); ++i) {
        Settings changed;
        changes[i](changed);
        EXPECT_NE(changed, Settings{}) << "change " << i << " is not seen by operator==";
        EXPECT_EQ(changed, changed);
    }
}

}  // namespace
}  // namespace bnr::test
