// The marginal of the remap (shaders/bnr_math.h, shared by the shaders and the CPU reference): over
// the values of a real mask, every marginal must give the target mean E and variance V, and the
// non-negative ones must never give a negative value, on the GPU as well.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "bnr/mask.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"
#include "bnr/settings.hpp"
#include "bnr_math.h"
#include "support/gpu_test.hpp"
#include "support/random_frame.hpp"

namespace bnr::test {
namespace {

struct Moments {
    double mean = 0.0, variance = 0.0, min = 1e300;
};

Moments moments_over_mask(double e, double v, int marginal) {
    const Mask& mask = Mask::builtin();
    Moments m;
    const int n = mask.width() * mask.height();
    double sum = 0.0, sum2 = 0.0;
    for (int i = 0; i < n; ++i) {
        const double x = mask.values()[static_cast<std::size_t>(i) * mask.channels()];
        const double p = math::remap_value_marginal(e, v, x, marginal);
        sum += p;
        sum2 += p * p;
        m.min = std::fmin(m.min, p);
    }
    m.mean = sum / n;
    m.variance = sum2 / n - m.mean * m.mean;
    return m;
}

// c = V / E^2 from nearly noise-free to a firefly-like 100 (the variance of one sample of a
// pixel whose radiance comes from rare bright paths).
TEST(Marginal, MeanAndVarianceOverTheMaskValues) {
    const double e = 0.7;
    for (double c : {0.01, 0.1, 1.0 / 3.0, 0.5, 1.0, 3.0, 10.0, 100.0}) {
        const double v = c * e * e;
        const Moments uniform = moments_over_mask(e, v, BNR_MARGINAL_UNIFORM);
        const Moments power = moments_over_mask(e, v, BNR_MARGINAL_POWER);
        const Moments lognormal = moments_over_mask(e, v, BNR_MARGINAL_LOGNORMAL);
        std::printf("c = %7.3f: mean/E, var/V, min/E: uniform %.4f %.4f %+.3f, power %.4f %.4f %+.3f, lognormal %.4f %.4f %+.3f\n",
                    c, uniform.mean / e, uniform.variance / v, uniform.min / e, power.mean / e, power.variance / v,
                    power.min / e, lognormal.mean / e, lognormal.variance / v, lognormal.min / e);
        EXPECT_NEAR(uniform.mean / e, 1.0, 1e-9);
        EXPECT_NEAR(uniform.variance / v, 1.0, 1e-6);  // exact ranks: exactly 1 - 1/n^2
        EXPECT_NEAR(power.mean / e, 1.0, 1e-3) << "c = " << c;
        EXPECT_NEAR(power.variance / v, 1.0, 0.01) << "c = " << c;
        EXPECT_GE(power.min, 0.0) << "c = " << c;
        EXPECT_GE(lognormal.min, 0.0) << "c = " << c;
        // The lognormal's tail lies beyond the mask's last quantile: its mean and variance fall
        // short as c grows (measured mean/E, var/V: 0.9995 / 0.97 at c = 3, 0.988 / 0.50 at c = 100).
        if (c <= 1.0) {
            EXPECT_NEAR(lognormal.mean / e, 1.0, 2e-3) << "c = " << c;
            EXPECT_NEAR(lognormal.variance / v, 1.0, 0.1) << "c = " << c;
        }
        if (c > 1.0 / 3.0 + 1e-9) {
            EXPECT_LT(uniform.min, 0.0) << "the uniform goes negative here";
        }
    }
    // The power law continues the uniform: equal at c = 1/3 for every X.
    const double v = 0.7 * 0.7 / 3.0;
    for (double x : {0.01, 0.3, 0.5, 0.99})
        EXPECT_NEAR(math::remap_value_power(0.7, v * (1.0 + 1e-9), x), math::remap_value(0.7, v, x), 1e-6);
    // The documented edge cases: E <= 0 gives 0, V = 0 gives E, an absurd c stays finite.
    for (int marginal : {BNR_MARGINAL_POWER, BNR_MARGINAL_LOGNORMAL}) {
        EXPECT_EQ(math::remap_value_marginal(-0.2, 1.0, 0.9, marginal), 0.0);
        EXPECT_EQ(math::remap_value_marginal(0.0, 1.0, 0.9, marginal), 0.0);
        EXPECT_EQ(math::remap_value_marginal(0.4, 0.0, 0.9, marginal), 0.4);
        for (double x : {0.0, 1e-9, 0.5, 1.0}) {
            const double p = math::remap_value_marginal(1e-20, 1e10, x, marginal);
            EXPECT_TRUE(std::isfinite(p) && p >= 0.0) << "x = " << x << ": " << p;
        }
    }
    // Phi^-1 against known quantiles.
    EXPECT_NEAR(math::normal_quantile(0.5), 0.0, 1e-9);
    EXPECT_NEAR(math::normal_quantile(0.975), 1.959963985, 1e-8);
    EXPECT_NEAR(math::normal_quantile(0.001), -3.090232306, 1e-8);
}

TEST(Marginal, DefaultsAndValidation) {
    EXPECT_EQ(Settings{}.marginal, Marginal::Power);
    EXPECT_EQ(Settings::poster().marginal, Marginal::Uniform) << "the poster as stated";
    Settings s;
    s.marginal = static_cast<Marginal>(7);
    try {
        s.validate();
        ADD_FAILURE() << "no error for an invalid marginal";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("marginal"), std::string::npos) << e.what();
    }
}

class MarginalOnGpu : public GpuTest {};

// No negative output on the GPU with a non-negative marginal, even at N = 1 with the emission
// taken out (M1 - e close to 0); the uniform marginal does go negative on the same frame.
TEST_F(MarginalOnGpu, NonNegativeMarginalsGiveNoNegativePixels) {
    RandomFrame f = random_frame(64, 48, 77);
    HostFrame h;
    h.mean = &f.mean;
    h.second_moment = &f.m2;
    h.normal_depth = &f.normal_depth;
    h.emission = &f.emission;
    h.emission_second_moment = &f.emission_m2;
    h.spp = 1.0f;
    Reconstructor rec(ctx, 64, 48);
    for (Marginal marginal : {Marginal::Uniform, Marginal::Power, Marginal::Lognormal}) {
        Settings s;
        s.sigma0 = 6.0f;
        s.marginal = marginal;
        const HostResult r = rec.run(h, s);
        std::size_t negative = 0;
        for (std::size_t i = 0; i < r.color.data.size(); ++i)
            if (i % 4 != 3 && r.color.data[i] < 0.0f) ++negative;
        if (marginal == Marginal::Uniform) {
            EXPECT_GT(negative, 100u);
        } else {
            EXPECT_EQ(negative, 0u) << static_cast<int>(marginal);
        }
    }
}

}  // namespace
}  // namespace bnr::test
