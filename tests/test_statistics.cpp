// Statistics against a known ground truth: synthetic piecewise-smooth scenes with G-buffer edges
// and heavy-tailed (exponential) per-sample noise. Thresholds were set from measurement (the
// measured values are printed) with a margin, tight enough that a broken filter fails them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "bnr/analysis/metrics.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr/settings.hpp"
#include "bnr/synthetic/scene.hpp"
#include "support/gpu_test.hpp"

namespace bnr::test {
namespace {

struct Measured {
    double pmse_ratio, mse_ratio, lf_mc, lf_ours, rmse_mc, rmse_ours, whitened_mc, whitened_ours;
    double negative_fraction;      // pixels with a negative channel in the output
    double mean_luminance_change;  // (mean Y(output) - mean Y(MC)) / mean Y(reference)
};

Measured measure(const std::shared_ptr<Context>& ctx, int spp, std::uint64_t seed, const Settings& s, int size = 256) {
    synthetic::SceneSpec spec;
    spec.width = spec.height = size;
    spec.spp = spp;
    spec.seed = seed;
    synthetic::Scene sc = synthetic::render(spec);
    HostFrame f;
    f.mean = &sc.mean;
    f.second_moment = &sc.second_moment;
    f.normal_depth = &sc.normal_depth;
    f.albedo = &sc.albedo;
    f.spp = static_cast<float>(spp);
    Reconstructor rec(ctx, static_cast<std::uint32_t>(size), static_cast<std::uint32_t>(size));
    HostResult r = rec.run(f, s);
    using namespace analysis;
    ImageF e_mc = difference(luminance(sc.mean), luminance(sc.reference));
    ImageF e_ours = difference(luminance(r.color), luminance(sc.reference));
    // sigma_MC from the exact per-sample variance: luminance std of an N-sample mean.
    ImageF sigma(size, size, 1);
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            double v = 0.0;
            const double L[3] = {0.2126, 0.7152, 0.0722};
            for (int c = 0; c < 3; ++c) v += L[c] * std::sqrt(static_cast<double>(sc.variance.at(x, y, c)) / spp);
            sigma.at(x, y, 0) = static_cast<float>(v);
        }
    Measured m;
    m.pmse_ratio = pmse(e_ours, 1.0) / pmse(e_mc, 1.0);
    m.mse_ratio = mean_square(e_ours) / mean_square(e_mc);
    m.lf_mc = low_frequency_fraction(e_mc, 0.25);
    m.lf_ours = low_frequency_fraction(e_ours, 0.25);
    m.rmse_mc = std::sqrt(mean_square(e_mc));
    m.rmse_ours = std::sqrt(mean_square(e_ours));
    m.whitened_mc = whitened_low_frequency_fraction(e_mc, sigma);
    m.whitened_ours = whitened_low_frequency_fraction(e_ours, sigma);
    std::size_t negative = 0;
    for (std::size_t i = 0; i < r.color.pixel_count(); ++i)
        if (r.color.data[i * 4] < 0.0f || r.color.data[i * 4 + 1] < 0.0f || r.color.data[i * 4 + 2] < 0.0f) ++negative;
    m.negative_fraction = static_cast<double>(negative) / static_cast<double>(r.color.pixel_count());
    auto mean_of = [](const ImageF& y) {
        double sum = 0.0;
        for (float v : y.data) sum += v;
        return sum / static_cast<double>(y.data.size());
    };
    m.mean_luminance_change =
        (mean_of(luminance(r.color)) - mean_of(luminance(sc.mean))) / mean_of(luminance(sc.reference));
    std::printf("N=%4d seed=%llu: pMSE ratio %.3f, MSE ratio %.3f, LF(0.25) MC %.3f ours %.3f, whitened LF MC %.3f ours %.3f, "
                "RMSE MC %.5f ours %.5f\n",
                spp, static_cast<unsigned long long>(seed), m.pmse_ratio, m.mse_ratio, m.lf_mc, m.lf_ours, m.whitened_mc,
                m.whitened_ours, m.rmse_mc, m.rmse_ours);
    return m;
}

class Statistics : public GpuTest, public ::testing::WithParamInterface<int> {};

// A real blue-noise effect against plain MC at N = 4 and 16, with the MC error's variance.
TEST_P(Statistics, BlueNoiseEffectAgainstPlainMc) {
    const int spp = GetParam();
    Measured m = measure(ctx, spp, 11, Settings{});
    // Measured with the defaults (seed 11): N = 4: pMSE ratio 0.223, LF 0.026, whitened LF 0.211,
    // MSE ratio 1.005; N = 16: 0.445, 0.055, 0.595, 1.014. Without the filter all would be ~1 / 0.196.
    // (With the poster's exponent 1/2, sigma = 2.5 px instead of 1.4 at N = 16, this scene gives
    // 0.274 / 0.328 there: it has no emitter and no edge the G-buffer misses, so it prefers wider
    // kernels than the real renders the defaults were chosen on, docs/results.md.)
    EXPECT_LT(m.pmse_ratio, spp == 4 ? 0.28 : 0.52);
    EXPECT_NEAR(m.mse_ratio, 1.0, 0.10) << "error variance must stay within 10% of MC's";
    EXPECT_NEAR(m.lf_mc, 0.19, 0.02) << "plain MC error is white";
    EXPECT_LT(m.lf_ours, spp == 4 ? 0.05 : 0.07);
    EXPECT_NEAR(m.whitened_mc, 1.0, 0.06);
    EXPECT_LT(m.whitened_ours, spp == 4 ? 0.3 : 0.7);
}

INSTANTIATE_TEST_SUITE_P(SampleCounts, Statistics, ::testing::Values(4, 16));

// The poster's uncorrected remap adds Ê's residual noise on top of the full variance: the
// correction must bring the MSE ratio closer to 1 than the uncorrected remap at the same sigma.
TEST_F(GpuTest, ResidualVarianceCorrectionKeepsTheErrorVariance) {
    Settings corrected;
    Settings uncorrected;
    uncorrected.residual_variance_correction = false;
    Measured a = measure(ctx, 16, 12, corrected, 128);
    Measured b = measure(ctx, 16, 12, uncorrected, 128);
    // Measured: corrected 1.014, uncorrected 1.089.
    EXPECT_NEAR(a.mse_ratio, 1.0, 0.04);
    EXPECT_LT(std::abs(a.mse_ratio - 1.0), std::abs(b.mse_ratio - 1.0));
}

// RMSE falls with N like plain MC's, N = 1 ... 4096.
TEST_F(GpuTest, RmseFallsWithSampleCountLikeMc) {
    double previous = 1e30;
    for (int spp = 1; spp <= 4096; spp *= 4) {
        Measured m = measure(ctx, spp, 13, Settings{}, 128);
        EXPECT_NEAR(m.rmse_ours / m.rmse_mc, 1.0, 0.05) << "N = " << spp;  // measured 0.988-1.025
        EXPECT_LT(m.rmse_ours, previous) << "N = " << spp;
        previous = m.rmse_ours;
    }
}

// The marginal of the remap on the synthetic scene (exponential per-sample noise: the variance of
// one sample is the square of its mean, so at N = 1 the uniform marginal goes negative nearly
// everywhere, at N = 4 only where the variance estimate is inflated). docs/results.md "Marginal of
// the remap" has the table this prints.
TEST_F(GpuTest, NonNegativeMarginalKeepsTheErrorEnergyAndItsSpectrum) {
    std::printf("| N | marginal | negative pixels | MSE ratio | mean Y change | LF(0.25) | whitened LF | pMSE ratio |\n");
    for (int spp : {1, 2, 4, 16}) {
        Measured m[3];
        const Marginal marginals[3] = {Marginal::Uniform, Marginal::Power, Marginal::Lognormal};
        const char* names[3] = {"Uniform", "Power", "Lognormal"};
        for (int k = 0; k < 3; ++k) {
            Settings s;
            s.marginal = marginals[k];
            s.fallback_window = 0;  // the marginals themselves (the fallback treats each differently)
            m[k] = measure(ctx, spp, 11, s);
            std::printf("| %d | %s | %.2f%% | %.3f | %+.3f%% | %.3f | %.3f | %.3f |\n", spp, names[k],
                        100.0 * m[k].negative_fraction, m[k].mse_ratio, 100.0 * m[k].mean_luminance_change, m[k].lf_ours,
                        m[k].whitened_ours, m[k].pmse_ratio);
        }
        const Measured& uniform = m[0];
        const Measured& power = m[1];
        EXPECT_EQ(power.negative_fraction, 0.0) << "N = " << spp;
        if (spp == 1) {
            EXPECT_GT(uniform.negative_fraction, 0.2) << "the scene must exercise the marginal";
        }
        // Error energy moved, not removed: the MSE stays within a few percent of the uniform's (which
        // is MC's), the mean does not drift, the error stays blue.
        EXPECT_NEAR(power.mse_ratio, uniform.mse_ratio, 0.05) << "N = " << spp;
        EXPECT_LT(std::abs(power.mean_luminance_change), 0.005) << "N = " << spp;
        EXPECT_LT(power.whitened_ours, uniform.whitened_ours + 0.05) << "N = " << spp;
        EXPECT_LT(power.lf_ours, uniform.lf_ours + 0.02) << "N = " << spp;
    }
}

}  // namespace
}  // namespace bnr::test
