// Every GPU pass against the double-precision CPU reference on random inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <tuple>
#include <utility>

#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"
#include "support/gpu_test.hpp"
#include "support/random_frame.hpp"

namespace bnr::test {
namespace {

struct Case {
    int w, h;
    float sigma0;
    float spp;
    bool albedo, per_pixel_spp, color_term;
    int channels;  // 0 (false): decorrelated, 1 (true): shared, 2: matched
    bool position = false;
    int emission = 0;  // 0: none, 1: the frame's (added back), 2: also the converged one
    Marginal marginal = Marginal::Power;
    bool host_mean = false;  // the host's mean (here: 3x the albedo) replaces the filtered one
    VarianceEstimate estimate = VarianceEstimate::WithinPixel;
    ScaleSelection selection = ScaleSelection::Risk;
    EmissionSemantics semantics = EmissionSemantics::Exact;
    // The normal term's power: a power of two is built into the pipeline (squarings), any other is
    // read at run time (pow); the CPU reference computes both the same way.
    float normal_power = 128.0f;
};

// `skip(x, y)`: pixels left out of the comparison; `channels`: how many are compared.
template <class Skip>
void expect_close(const ImageF& gpu, const ImageF& cpu, const char* what, double tol, const Skip& skip, int channels = 4) {
    ASSERT_EQ(gpu.width, cpu.width);
    ASSERT_EQ(gpu.height, cpu.height);
    double worst = 0.0;
    int wx = 0, wy = 0, wc = 0;
    for (int y = 0; y < cpu.height; ++y)
        for (int x = 0; x < cpu.width; ++x)
            for (int c = 0; c < channels; ++c) {
                if (skip(x, y)) continue;
                double a = gpu.at(x, y, c), b = cpu.at(x, y, c);
                double err = std::abs(a - b) / (std::abs(b) + 0.05);
                if (!(err <= worst)) worst = err, wx = x, wy = y, wc = c;
            }
    EXPECT_LE(worst, tol) << what << ": worst relative difference at (" << wx << "," << wy << ") channel " << wc
                          << ": gpu " << gpu.at(wx, wy, wc) << " cpu " << cpu.at(wx, wy, wc);
}
void expect_close(const ImageF& gpu, const ImageF& cpu, const char* what, double tol) {
    expect_close(gpu, cpu, what, tol, [](int, int) { return false; });
}

class GpuVsReference : public GpuTest, public ::testing::WithParamInterface<Case> {};

TEST_P(GpuVsReference, MatchesCpuReference) {
    const Case c = GetParam();
    RandomFrame f = random_frame(c.w, c.h, 1000u + static_cast<unsigned>(c.w * 31 + c.h) + static_cast<unsigned>(c.sigma0));
    Settings s;
    s.sigma0 = c.sigma0;
    s.edges.color_sigma = c.color_term ? 2.0f : 0.0f;
    s.channel_mode = c.channels == 1 ? ChannelMode::Shared : c.channels == 0 ? ChannelMode::Decorrelated : ChannelMode::Matched;
    s.variance_estimate = c.estimate;
    s.mask_offset_x = 5;
    s.mask_offset_y = -3;
    s.marginal = c.marginal;
    s.scale_selection = c.selection;
    s.emission_semantics = c.semantics;
    s.edges.normal_power = c.normal_power;
    HostFrame frame;
    frame.mean = &f.mean;
    frame.second_moment = &f.m2;
    frame.normal_depth = &f.normal_depth;
    frame.albedo = c.albedo ? &f.albedo : nullptr;
    frame.spp_image = c.per_pixel_spp ? &f.spp : nullptr;
    frame.spp = c.spp;
    frame.position = c.position ? &f.position : nullptr;
    if (c.emission > 0) {
        frame.emission = &f.emission;
        frame.emission_second_moment = &f.emission_m2;
    }
    if (c.emission > 1) frame.converged_emission = &f.converged_emission;
    ImageF host_mean = f.albedo;
    for (float& v : host_mean.data) v *= 3.0f;
    if (c.host_mean) frame.host_mean = &host_mean;
    Reconstructor rec(ctx, static_cast<std::uint32_t>(c.w), static_cast<std::uint32_t>(c.h));
    // Every case without and with the perceptual fallback (on by default).
    for (int window : {0, 33}) {
        SCOPED_TRACE(window ? "with the fallback" : "without the fallback");
        s.fallback_window = window;
        HostResult gpu = rec.run(frame, s);
        HostResult cpu = reference::reconstruct(frame, s);
        expect_close(gpu.mean, cpu.mean, "mean", 2e-4);
        expect_close(gpu.variance, cpu.variance, "variance", 2e-3);
        // The perceptual fallback's share (debug layer 3) is a steep function of window sums of a loss
        // and a gain that nearly cancel, and its gain has float's M2 - M1^2 in it: between 0 and 1 the
        // GPU and the CPU may differ by a few tenths. It must agree within 0.01 in 99% of the pixels
        // and within 0.3 everywhere; the colour is compared where it agrees within 1e-4 (0 and 1
        // included: the output and the input as rendered). Where bnr's output equals the input as
        // rendered (an identity kernel), the share changes nothing, and the window sums' float residue
        // may tip it between 0 and 1 (seen at 97 x 1 with albedo and positions: 12 pixels, colour
        // identical): such pixels do not count.
        auto same_colour = [&](int x, int y) {
            for (int ch = 0; ch < 3; ++ch)
                if (std::abs(gpu.color.at(x, y, ch) - cpu.color.at(x, y, ch)) > 1e-5 * (std::abs(cpu.color.at(x, y, ch)) + 0.05))
                    return false;
            return true;
        };
        int shares_apart = 0, shares_apart_same_colour = 0;
        double worst_share = 0.0;
        for (int y = 0; y < c.h; ++y)
            for (int x = 0; x < c.w; ++x) {
                const double d = std::abs(gpu.debug.at(x, y, 3) - cpu.debug.at(x, y, 3));
                if (d > 0.01 && same_colour(x, y)) {
                    ++shares_apart_same_colour;
                    continue;
                }
                worst_share = std::fmax(worst_share, d);
                shares_apart += d > 0.01 ? 1 : 0;
            }
        if (shares_apart_same_colour > 0)
            std::printf("%d pixels: the fallback's share differs, the colour does not\n", shares_apart_same_colour);
        EXPECT_LE(shares_apart, c.w * c.h / 100) << "pixels whose fallback share differs by more than 0.01";
        EXPECT_LE(worst_share, 0.3);
        auto share_apart = [&](int x, int y) { return std::abs(gpu.debug.at(x, y, 3) - cpu.debug.at(x, y, 3)) > 1e-4; };
        int skipped = 0;
        for (int y = 0; y < c.h; ++y)
            for (int x = 0; x < c.w; ++x) skipped += share_apart(x, y) ? 1 : 0;
        // On these random frames (noise of every size, kernels from the identity to wide) up to 55%
        // of the pixels sit on the ramp between 0 and 1; at least 40% must be compared.
        EXPECT_LE(skipped, c.w * c.h * 3 / 5) << "pixels whose colour is not compared";
        // Matched: the channel correlation r is a ratio of differences of filtered sums, so float and
        // double differ in its last digits, and the copula is steep in r (0.6% measured on these
        // random frames, whose kernels are often nearly the identity).
        expect_close(gpu.color, cpu.color, "color", c.channels == 2 ? 1e-2 : 2e-3, share_apart);
        expect_close(gpu.debug, cpu.debug, "debug layers", 2e-2, [](int, int) { return false; }, 3);
    }
}

INSTANTIATE_TEST_SUITE_P(
    Sizes, GpuVsReference,
    ::testing::Values(Case{1, 1, 8.0f, 1.0f, false, false, false, false},
                      // One pixel wide or high, and odd sizes (issue 14's limits): most taps leave the image.
                      Case{1, 97, 8.0f, 4.0f, false, false, false, 2},
                      Case{97, 1, 8.0f, 4.0f, false, false, false, 2},
                      // With albedo and positions the share differs at 12 of the 97 pixels, where the
                      // output is the input as rendered (see above).
                      Case{97, 1, 8.0f, 4.0f, true, false, false, 2, true},
                      Case{97, 2, 8.0f, 4.0f, true, false, false, 2, true},
                      Case{251, 3, 8.0f, 1.0f, false, false, false, 2, false, 2},
                      Case{7, 5, 8.0f, 1.0f, true, false, false, false},
                      Case{7, 5, 2.0f, 4.0f, false, true, false, true},
                      Case{13, 9, 16.0f, 2.0f, true, false, true, false},
                      Case{33, 17, 1.0f, 1.0f, false, false, false, true},   // sigma 1: one level
                      Case{33, 17, 0.4f, 1.0f, false, false, false, false},  // below half a pixel: identity
                      Case{64, 48, 8.0f, 4.0f, true, true, true, false},
                      Case{64, 48, 64.0f, 1.0f, false, false, false, false},
                      Case{101, 67, 12.0f, 3.0f, true, false, false, false},
                      Case{7, 5, 8.0f, 1.0f, false, false, false, false, true},
                      Case{64, 48, 8.0f, 4.0f, true, true, false, true, true},
                      Case{101, 67, 16.0f, 2.0f, false, false, true, false, true},
                      Case{33, 17, 8.0f, 2.0f, false, false, false, true, true, 1},
                      Case{64, 48, 8.0f, 4.0f, true, true, true, false, true, 2},
                      Case{13, 9, 0.4f, 1.0f, false, false, false, true, false, 2},  // identity + emission
                      Case{64, 48, 8.0f, 1.0f, true, false, false, true, true, 0, Marginal::Uniform},
                      Case{33, 17, 2.0f, 2.0f, false, true, false, false, false, 2, Marginal::Uniform},
                      Case{64, 48, 8.0f, 1.0f, true, false, false, true, true, 0, Marginal::Lognormal},
                      Case{33, 17, 2.0f, 2.0f, false, true, false, false, false, 2, Marginal::Lognormal},
                      Case{64, 48, 8.0f, 2.0f, true, false, false, true, true, 0, Marginal::Power, true},
                      Case{33, 17, 4.0f, 1.0f, false, true, false, false, false, 2, Marginal::Uniform, true},
                      // matched channels (the default) and the pooled variance estimate
                      Case{64, 48, 8.0f, 4.0f, true, false, false, 2},
                      Case{33, 17, 8.0f, 1.0f, false, false, false, 2, true, 2},
                      Case{64, 48, 8.0f, 3.0f, true, true, true, 2, true, 2, Marginal::Uniform},
                      Case{101, 67, 12.0f, 4.0f, true, false, false, 2, true, 0, Marginal::Power, false,
                           VarianceEstimate::Pooled},
                      Case{33, 17, 4.0f, 2.0f, false, true, false, 0, false, 1, Marginal::Lognormal, true,
                           VarianceEstimate::Pooled},
                      // the fixed scale, and the emission semantics of stock renderers
                      Case{64, 48, 8.0f, 4.0f, true, false, false, 2, true, 2, Marginal::Power, false,
                           VarianceEstimate::WithinPixel, ScaleSelection::Fixed},
                      Case{33, 17, 16.0f, 1.0f, false, true, false, 2, false, 0, Marginal::Power, false,
                           VarianceEstimate::Pooled, ScaleSelection::Fixed},
                      Case{64, 48, 8.0f, 4.0f, true, false, false, 2, true, 2, Marginal::Power, false,
                           VarianceEstimate::WithinPixel, ScaleSelection::Risk, EmissionSemantics::SquaredOnly},
                      Case{64, 48, 8.0f, 2.0f, true, false, false, 2, true, 2, Marginal::Power, false,
                           VarianceEstimate::WithinPixel, ScaleSelection::Risk, EmissionSemantics::Independent},
                      Case{33, 17, 8.0f, 4.0f, false, false, false, 2, true, 1, Marginal::Power, false,
                           VarianceEstimate::WithinPixel, ScaleSelection::Risk, EmissionSemantics::Independent},
                      // normal powers other than the default: folded into the pipeline, and at run time
                      Case{64, 48, 8.0f, 4.0f, true, false, false, 2, false, 0, Marginal::Power, false,
                           VarianceEstimate::WithinPixel, ScaleSelection::Risk, EmissionSemantics::Exact, 32.0f},
                      Case{64, 48, 8.0f, 4.0f, true, false, false, 2, true, 0, Marginal::Power, false,
                           VarianceEstimate::WithinPixel, ScaleSelection::Risk, EmissionSemantics::Exact, 100.0f},
                      Case{33, 17, 8.0f, 2.0f, false, false, false, 2, false, 0, Marginal::Power, false,
                           VarianceEstimate::WithinPixel, ScaleSelection::Risk, EmissionSemantics::Exact, 2.5f}));

// The remap wraps mask coordinates without an integer division (remap.comp, wrap_coordinate):
// a mask whose size is no power of two, one channel (so the other channels are offset copies of
// it), and offsets far beyond the mask's size either way, the texels must still be the reference's.
class MaskWrap : public GpuTest {};

TEST_F(MaskWrap, MaskOfAnySizeAndOffsetMatchesReference) {
    RandomFrame f = random_frame(45, 29, 4242u);
    const Mask mask = Mask::generate({24, 1, 3, 1.9});
    HostFrame frame;
    frame.mean = &f.mean;
    frame.second_moment = &f.m2;
    frame.normal_depth = &f.normal_depth;
    frame.spp = 4.0f;
    Reconstructor rec(ctx, 45, 29, mask);
    for (ChannelMode mode : {ChannelMode::Decorrelated, ChannelMode::Shared}) {
        for (auto offset : {std::pair{-1000, 77777}, std::pair{23, -24}, std::pair{0, 0}}) {
            Settings s;
            s.channel_mode = mode;
            s.mask_offset_x = offset.first;
            s.mask_offset_y = offset.second;
            s.fallback_window = 0;
            SCOPED_TRACE("offset " + std::to_string(offset.first) + ", " + std::to_string(offset.second));
            const HostResult gpu = rec.run(frame, s);
            const HostResult cpu = reference::reconstruct(frame, s, mask);
            expect_close(gpu.color, cpu.color, "color", 2e-3);
        }
    }
}

}  // namespace
}  // namespace bnr::test
