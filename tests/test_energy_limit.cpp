// The energy limit (Settings::energy_tolerance): the output's mean luminance stays within a fraction
// of the Monte Carlo input's. The case it is for: the converged emission replaces the frame's, and
// the frame's emission is off by several percent of the image's energy (at N = 1 a light's emission
// can be; docs/results.md "Energy against the reference"). The truth is known, so the limit's
// promise, |out - truth| <= |input - truth| + tolerance * input in mean luminance, is checked.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "bnr/error.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"
#include "bnr_math.h"
#include "support/gpu_test.hpp"
#include "support/wall_scene.hpp"

namespace bnr::test {
namespace {

constexpr int kSize = 64;
constexpr float kEmitter = 20.0f;  // the converged emission of the patch [24, 40)^2

struct EmissionFrame {
    WallScene wall;
    ImageF emission, emission_m2, converged, truth;
};

// A noisy wall of 0.5 (N = 4) with an emitter patch whose frame emission is kEmitter * frame_gain
// (all its samples saw it, nothing reflected): the frame's emission noise is a shift of the whole
// light, by (frame_gain - 1) of its energy.
EmissionFrame emitter_frame(double frame_gain) {
    EmissionFrame f{wall_scene(kSize, 4, 11, [](int, int) { return 0.5; }), ImageF(kSize, kSize, 4), ImageF(kSize, kSize, 4),
                    ImageF(kSize, kSize, 4), ImageF(kSize, kSize, 4)};
    f.truth = f.wall.truth;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const bool lit = x >= 24 && x < 40 && y >= 24 && y < 40;
            const float e = lit ? static_cast<float>(kEmitter * frame_gain) : 0.0f;
            for (int c = 0; c < 3; ++c) {
                f.emission.at(x, y, c) = e;
                f.emission_m2.at(x, y, c) = e * e;
                f.converged.at(x, y, c) = lit ? kEmitter : 0.0f;
                if (lit) {  // the emitter is all the pixel sees
                    f.wall.mean.at(x, y, c) = e;
                    f.wall.m2.at(x, y, c) = e * e;
                    f.truth.at(x, y, c) = kEmitter;
                }
            }
            for (ImageF* img : {&f.emission, &f.emission_m2, &f.converged}) img->at(x, y, 3) = 1.0f;
        }
    return f;
}

HostFrame host_frame(const EmissionFrame& f) {
    HostFrame h = frame_of(f.wall);
    h.emission = &f.emission;
    h.emission_second_moment = &f.emission_m2;
    h.converged_emission = &f.converged;
    return h;
}

double mean_luminance(const ImageF& img) {
    double sum = 0.0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x)
            sum += math::luminance(math::real3(img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2)));
    return sum / (static_cast<double>(img.width) * img.height);
}

Settings with_tolerance(float tolerance) {
    Settings s;
    s.energy_tolerance = tolerance;
    return s;
}

class EnergyLimit : public GpuTest {};

// The frame's emission 6% too bright: added back converged, the output is 6% of the light's energy
// away from the input, and the limit brings it to the bound by one scale of the whole image.
TEST_F(EnergyLimit, KeepsTheOutputWithinTheToleranceOfTheInputByOneScale) {
    const EmissionFrame f = emitter_frame(1.06);
    Reconstructor rec(ctx, kSize, kSize);
    const HostResult free = rec.run(host_frame(f), with_tolerance(0.0f));
    const HostResult limited = rec.run(host_frame(f), Settings{});
    const double in = mean_luminance(f.wall.mean), truth = mean_luminance(f.truth);
    const double y_free = mean_luminance(free.color), y_limited = mean_luminance(limited.color);
    std::printf("mean Y: input %.5f, truth %.5f, unlimited %.5f (%+.3f%% of the input), limited %.5f (%+.3f%%)\n", in, truth,
                y_free, 100.0 * (y_free / in - 1.0), y_limited, 100.0 * (y_limited / in - 1.0));
    ASSERT_LT(y_free / in - 1.0, -0.03) << "the case must be one the limit acts on";
    EXPECT_NEAR(y_limited / in - 1.0, -0.0025, 2e-5) << "at the bound, on the side the output was";
    // One factor for every pixel and channel.
    const double factor = y_limited / y_free;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x)
            for (int c = 0; c < 3; ++c) {
                const double a = free.color.at(x, y, c), b = limited.color.at(x, y, c);
                ASSERT_NEAR(b, a * factor, 1e-5 * (std::fabs(a) + 1e-3)) << x << "," << y << " channel " << c;
            }
    // The promise, whatever the truth: never farther from it than the input by more than the tolerance.
    EXPECT_LE(std::fabs(y_limited - truth), std::fabs(in - truth) + 0.0025 * in + 1e-6);
}

// Within the tolerance the limit changes nothing: the same bits as without it.
TEST_F(EnergyLimit, LeavesAnOutputWithinTheToleranceAlone) {
    const EmissionFrame f = emitter_frame(1.0);
    Reconstructor rec(ctx, kSize, kSize);
    const HostResult free = rec.run(host_frame(f), with_tolerance(0.0f));
    const HostResult limited = rec.run(host_frame(f), Settings{});
    const double in = mean_luminance(f.wall.mean);
    ASSERT_LT(std::fabs(mean_luminance(free.color) / in - 1.0), 0.0025) << "the case must be within the tolerance";
    EXPECT_EQ(free.color.data, limited.color.data);
}

// A wider tolerance lets more of the converged emission's correction through, and the CPU reference
// scales as the GPU does: its colours are as close to the GPU's with the limit as without it (where
// float and double part already by up to 0.3% on this frame's emitter, as test_gpu_vs_reference.cpp
// allows). Without the perceptual fallback: the limit runs on its own then.
TEST_F(EnergyLimit, FollowsItsToleranceAndMatchesTheCpuReference) {
    const EmissionFrame f = emitter_frame(0.95);
    Reconstructor rec(ctx, kSize, kSize);
    const double in = mean_luminance(f.wall.mean);
    auto gpu_cpu_difference = [&](const HostResult& gpu, const HostResult& cpu) {
        double worst = 0.0;
        for (std::size_t i = 0; i < gpu.color.data.size(); ++i)
            worst = std::fmax(worst, std::fabs(gpu.color.data[i] - cpu.color.data[i]) / (std::fabs(cpu.color.data[i]) + 0.05));
        return worst;
    };
    Settings off = with_tolerance(0.0f);
    off.fallback_window = 0;
    const double apart_without = gpu_cpu_difference(rec.run(host_frame(f), off), reference::reconstruct(host_frame(f), off));
    for (float tolerance : {0.001f, 0.01f}) {
        Settings s = with_tolerance(tolerance);
        s.fallback_window = 0;
        const HostResult gpu = rec.run(host_frame(f), s);
        const HostResult cpu = reference::reconstruct(host_frame(f), s);
        EXPECT_NEAR(mean_luminance(gpu.color) / in - 1.0, tolerance, 2e-5) << "tolerance " << tolerance;
        EXPECT_NEAR(mean_luminance(cpu.color) / in - 1.0, tolerance, 2e-5) << "tolerance " << tolerance;
        EXPECT_LE(gpu_cpu_difference(gpu, cpu), apart_without + 1e-4) << "tolerance " << tolerance;
    }
}

// With the host's own mean the energy is the host's: the limit does not run.
TEST_F(EnergyLimit, DoesNotTouchAHostsOwnMean) {
    const EmissionFrame f = emitter_frame(1.06);
    HostFrame h = host_frame(f);
    h.host_mean = &f.truth;
    Reconstructor rec(ctx, kSize, kSize);
    const HostResult free = rec.run(h, with_tolerance(0.0f));
    const HostResult limited = rec.run(h, Settings{});
    EXPECT_EQ(free.color.data, limited.color.data);
}

TEST(EnergyLimitSettings, RefusesAToleranceOutsideZeroToOneByName) {
    for (float bad : {-0.001f, 1.5f, NAN, INFINITY}) {
        try {
            with_tolerance(bad).validate();
            ADD_FAILURE() << "tolerance " << bad << " accepted";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("energy_tolerance"), std::string::npos) << e.what();
        }
    }
    EXPECT_FLOAT_EQ(Settings{}.energy_tolerance, 0.0025f);
    EXPECT_EQ(Settings::poster().energy_tolerance, 0.0f) << "the poster has no energy limit";
    with_tolerance(1.0f).validate();
}

}  // namespace
}  // namespace bnr::test
