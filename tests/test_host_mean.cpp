// Bring your own mean: the host's estimate of the expected value (e.g. a denoiser's output) replaces
// the filtered mean in the remap; the remap variance still comes from bnr's filter.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "bnr/analysis/metrics.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"
#include "bnr/synthetic/scene.hpp"
#include "support/gpu_test.hpp"
#include "support/random_frame.hpp"

namespace bnr::test {
namespace {

class HostMean : public GpuTest {};

HostFrame frame_of(const RandomFrame& f, float spp) {
    HostFrame h;
    h.mean = &f.mean;
    h.second_moment = &f.m2;
    h.normal_depth = &f.normal_depth;
    h.position = &f.position;
    h.emission = &f.emission;
    h.emission_second_moment = &f.emission_m2;
    h.converged_emission = &f.converged_emission;
    h.spp = spp;
    return h;
}

// Handing bnr its own filtered mean back gives exactly its own output: the host's mean enters
// where the filtered one did (emission included), and the variance is untouched.
TEST_F(HostMean, OwnFilteredMeanGivesTheSameOutput) {
    const RandomFrame f = random_frame(48, 40, 41);
    Reconstructor rec(ctx, 48, 40);
    for (Marginal marginal : {Marginal::Uniform, Marginal::Power}) {
        Settings s;
        s.marginal = marginal;
        s.fallback_window = 0;  // it does not run with a host's mean (Settings::fallback_window)
        const HostFrame plain = frame_of(f, 2.0f);
        const HostResult first = rec.run(plain, s);
        HostFrame with = plain;
        with.host_mean = &first.mean;
        const HostResult second = rec.run(with, s);
        EXPECT_EQ(second.mean.data, first.mean.data) << "the output's mean is the host's";
        EXPECT_EQ(second.variance.data, first.variance.data) << "the variance is the filter's";
        double worst = 0.0;
        for (std::size_t i = 0; i < first.color.data.size(); ++i)
            worst = std::fmax(worst, std::abs(second.color.data[i] - first.color.data[i]) / (std::abs(first.color.data[i]) + 0.05));
        EXPECT_LT(worst, 1e-5);
    }
}

// With the true mean (the best a host could give) the error is the remap noise alone: pMSE falls
// far below the filtered mean's, the MSE stays the MC error's less the filtered mean's residual.
TEST_F(HostMean, TrueMeanLeavesOnlyTheRemapNoise) {
    synthetic::SceneSpec spec;
    spec.width = spec.height = 256;
    spec.spp = 4;
    spec.seed = 17;
    const synthetic::Scene sc = synthetic::render(spec);
    HostFrame f;
    f.mean = &sc.mean;
    f.second_moment = &sc.second_moment;
    f.normal_depth = &sc.normal_depth;
    f.albedo = &sc.albedo;
    f.spp = 4.0f;
    Reconstructor rec(ctx, 256, 256);
    const Settings s;
    const HostResult ours = rec.run(f, s);
    HostFrame given = f;
    given.host_mean = &sc.reference;
    const HostResult with_truth = rec.run(given, s);
    Settings uncorrected = s;
    uncorrected.residual_variance_correction = false;
    const HostResult with_truth_full = rec.run(given, uncorrected);
    using namespace analysis;
    const ImageF ref = luminance(sc.reference);
    const ImageF e_mc = difference(luminance(sc.mean), ref);
    const ImageF e_ours = difference(luminance(ours.color), ref);
    const ImageF e_truth = difference(luminance(with_truth.color), ref);
    const ImageF e_truth_full = difference(luminance(with_truth_full.color), ref);
    const double p_mc = pmse(e_mc, 1.0), m_mc = mean_square(e_mc);
    std::printf("pMSE ratio: filtered mean %.3f, true mean %.3f (full variance %.3f); MSE ratio %.3f, %.3f (%.3f)\n",
                pmse(e_ours, 1.0) / p_mc, pmse(e_truth, 1.0) / p_mc, pmse(e_truth_full, 1.0) / p_mc,
                mean_square(e_ours) / m_mc, mean_square(e_truth) / m_mc, mean_square(e_truth_full) / m_mc);
    EXPECT_LT(pmse(e_truth, 1.0) / p_mc, 0.5 * pmse(e_ours, 1.0) / p_mc);
    // Without the correction the remap adds the full MC variance: the MSE is MC's.
    EXPECT_NEAR(mean_square(e_truth_full) / m_mc, 1.0, 0.05);
    EXPECT_EQ(with_truth.mean.data[4 * 1000], sc.reference.data[4 * 1000]);
}

TEST_F(HostMean, BadHostMeanIsNamedOrAHole) {
    RandomFrame f = random_frame(16, 12, 42);
    Reconstructor rec(ctx, 16, 12);
    HostFrame h = frame_of(f, 1.0f);
    ImageF wrong(15, 12, 4, 0.5f), two(16, 12, 2, 0.5f);
    for (const ImageF* bad : {&wrong, &two}) {
        h.host_mean = bad;
        for (bool gpu : {true, false}) {
            try {
                gpu ? (void)rec.run(h, Settings{}) : (void)reference::reconstruct(h, Settings{});
                ADD_FAILURE() << "no error";
            } catch (const Error& e) {
                EXPECT_NE(std::string(e.what()).find("HostFrame::host_mean"), std::string::npos) << e.what();
            }
        }
    }
    ImageF with_nan = f.albedo;
    with_nan.at(5, 6, 2) = std::numeric_limits<float>::quiet_NaN();
    h.host_mean = &with_nan;
    const HostResult r = rec.run(h, Settings{});
    EXPECT_TRUE(std::isnan(r.color.at(5, 6, 0))) << "bnr does not invent the host's mean";
    EXPECT_TRUE(std::isfinite(r.color.at(6, 6, 0)));
    const HostResult cpu = reference::reconstruct(h, Settings{});
    EXPECT_TRUE(std::isnan(cpu.color.at(5, 6, 0)));
}

}  // namespace
}  // namespace bnr::test
