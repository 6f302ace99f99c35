// Emission separation on a scene where it matters: a bright emitter patch in the middle of a flat
// wall, with no G-buffer edge around it (like an area light mounted flush with a ceiling), so no
// edge term can keep its radiance out of the wall's neighbourhood estimates.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"
#include "bnr/synthetic/rng.hpp"
#include "support/gpu_test.hpp"

namespace bnr::test {
namespace {

constexpr int kSize = 96;
constexpr int kSpp = 4;
// The emitter covers [kLo, kHi) in x and y: non-integer bounds, so its outline pixels are partly
// covered (antialiasing: a sample sees the emitter with the probability of its coverage).
constexpr double kLo = 40.3, kHi = 51.6;
constexpr double kEmitterRadiance = 40.0;  // ~100x the wall

struct EmitterScene {
    ImageF mean, m2, normal_depth, emission, emission_m2, converged_emission, reference;
    ImageF non_emitted_mean, non_emitted_m2;  // the same samples without their emission
};

double coverage_1d(int p) { return std::fmax(0.0, std::fmin(p + 1.0, kHi) - std::fmax(p + 0.0, kLo)); }
double coverage(int x, int y) { return coverage_1d(x) * coverage_1d(y); }

// Distance (px) of a pixel's centre from the emitter's square.
double distance_to_emitter(int x, int y) {
    const double dx = std::fmax(0.0, std::fmax(kLo - (x + 0.5), (x + 0.5) - kHi));
    const double dy = std::fmax(0.0, std::fmax(kLo - (y + 0.5), (y + 0.5) - kHi));
    return std::sqrt(dx * dx + dy * dy);
}

EmitterScene render_emitter_scene(std::uint64_t seed) {
    const int n = kSize;
    EmitterScene s{ImageF(n, n, 4), ImageF(n, n, 4), ImageF(n, n, 4), ImageF(n, n, 4), ImageF(n, n, 4),
                   ImageF(n, n, 4), ImageF(n, n, 4), ImageF(n, n, 4), ImageF(n, n, 4)};
    synthetic::SplitMix64 rng{seed};
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            const double wall[3] = {0.3 + 0.2 * x / n, 0.35, 0.3 + 0.1 * y / n};  // smooth shading
            const double c = coverage(x, y);
            double m1[3] = {}, m2[3] = {}, e1 = 0, e2 = 0, r1[3] = {}, r2[3] = {};
            for (int k = 0; k < kSpp; ++k) {
                const bool hit = rng.uniform() < c;        // the sample sees the emitter (no reflection)
                const double factor = -std::log(rng.uniform());  // exponential noise on the wall
                for (int ch = 0; ch < 3; ++ch) {
                    const double reflected = hit ? 0.0 : wall[ch] * factor;
                    const double emitted = hit ? kEmitterRadiance : 0.0;
                    const double l = reflected + emitted;
                    m1[ch] += l;
                    m2[ch] += l * l;
                    r1[ch] += reflected;
                    r2[ch] += reflected * reflected;
                }
                e1 += hit ? kEmitterRadiance : 0.0;
                e2 += hit ? kEmitterRadiance * kEmitterRadiance : 0.0;
            }
            for (int ch = 0; ch < 3; ++ch) {
                s.mean.at(x, y, ch) = static_cast<float>(m1[ch] / kSpp);
                s.m2.at(x, y, ch) = static_cast<float>(m2[ch] / kSpp);
                s.non_emitted_mean.at(x, y, ch) = static_cast<float>(r1[ch] / kSpp);
                s.non_emitted_m2.at(x, y, ch) = static_cast<float>(r2[ch] / kSpp);
                s.emission.at(x, y, ch) = static_cast<float>(e1 / kSpp);
                s.emission_m2.at(x, y, ch) = static_cast<float>(e2 / kSpp);  // L^2 - (L-e)^2 = e^2: no reflection
                s.converged_emission.at(x, y, ch) = static_cast<float>(c * kEmitterRadiance);
                s.reference.at(x, y, ch) = static_cast<float>(c * kEmitterRadiance + (1.0 - c) * wall[ch]);
            }
            const float nd[4] = {0.0f, 0.0f, 1.0f, 10.0f};  // one flat wall: no edge anywhere
            for (int ch = 0; ch < 4; ++ch) s.normal_depth.at(x, y, ch) = nd[ch];
            for (ImageF* img : {&s.mean, &s.m2, &s.non_emitted_mean, &s.non_emitted_m2, &s.emission, &s.emission_m2,
                                &s.converged_emission, &s.reference})
                img->at(x, y, 3) = 1.0f;
        }
    return s;
}

double luminance_at(const ImageF& img, int x, int y) {
    return 0.2126 * img.at(x, y, 0) + 0.7152 * img.at(x, y, 1) + 0.0722 * img.at(x, y, 2);
}

// Mean squared luminance error against the reference over the pixels whose distance from the
// emitter is in [lo, hi).
double ring_mse(const ImageF& img, const ImageF& reference, double lo, double hi) {
    double sum = 0.0;
    int count = 0;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const double d = distance_to_emitter(x, y);
            if (d < lo || d >= hi) continue;
            const double e = luminance_at(img, x, y) - luminance_at(reference, x, y);
            sum += e * e;
            ++count;
        }
    return sum / count;
}

HostFrame frame_of(const EmitterScene& s) {
    HostFrame f;
    f.mean = &s.mean;
    f.second_moment = &s.m2;
    f.normal_depth = &s.normal_depth;
    f.spp = static_cast<float>(kSpp);
    return f;
}

class Emission : public GpuTest {};

// Without separation the emitter floods its neighbourhood; with it (and the converged emission
// added back) the neighbourhood's error is that of the wall alone, and the emitter's outline is
// exact; with the emission balance (the default) nearly so: the frame's emission energy is kept,
// spread smoothly over the emitter (tests/test_emission_balance.cpp).
TEST_F(Emission, SeparationKeepsTheEmitterOutOfItsNeighbourhood) {
    const EmitterScene s = render_emitter_scene(21);
    Reconstructor rec(ctx, kSize, kSize);
    Settings settings;  // sigma = 10 / 4^0.7 = 3.8 px
    settings.emission_balance_levels = 0;  // the converged emission added back as it is
    // The leak is that of the fixed scale without the fallback (risk selection stops at the emitter
    // by itself, and the fallback undoes what is left: below).
    settings.scale_selection = ScaleSelection::Fixed;
    settings.fallback_window = 0;
    // The image is compared pixel for pixel with its parts below: no energy limit, whose scale of
    // the whole image tests/test_energy_limit.cpp checks.
    settings.energy_tolerance = 0.0f;
    Settings risk_only;
    risk_only.fallback_window = 0;

    const HostResult plain = rec.run(frame_of(s), settings);
    HostFrame own = frame_of(s);
    own.emission = &s.emission;
    own.emission_second_moment = &s.emission_m2;
    const HostResult with_own = rec.run(own, settings);
    HostFrame converged = own;
    converged.converged_emission = &s.converged_emission;
    const HostResult with_converged = rec.run(converged, settings);
    Settings balance = settings;
    balance.emission_balance_levels = 3;
    const HostResult balanced = rec.run(converged, balance);
    const HostResult risk_plain = rec.run(frame_of(s), risk_only);
    const HostResult risk_converged = rec.run(converged, risk_only);
    const HostResult default_plain = rec.run(frame_of(s), Settings{});

    const double ring_mc = ring_mse(s.mean, s.reference, 1.0, 16.0);
    const double ring_plain = ring_mse(plain.color, s.reference, 1.0, 16.0);
    const double ring_own = ring_mse(with_own.color, s.reference, 1.0, 16.0);
    const double ring_converged = ring_mse(with_converged.color, s.reference, 1.0, 16.0);
    const double outline_mc = ring_mse(s.mean, s.reference, 0.0, 1.0);
    const double outline_plain = ring_mse(plain.color, s.reference, 0.0, 1.0);
    const double outline_own = ring_mse(with_own.color, s.reference, 0.0, 1.0);
    const double outline_converged = ring_mse(with_converged.color, s.reference, 0.0, 1.0);
    const double ring_balanced = ring_mse(balanced.color, s.reference, 1.0, 16.0);
    const double outline_balanced = ring_mse(balanced.color, s.reference, 0.0, 1.0);
    std::printf("neighbourhood (1-16 px) MSE: MC %.4g, no separation %.4g, own emission %.4g, converged %.4g, balanced %.4g\n"
                "emitter and outline (< 1 px) MSE: MC %.4g, no separation %.4g, own emission %.4g, converged %.4g, balanced %.4g\n",
                ring_mc, ring_plain, ring_own, ring_converged, ring_balanced, outline_mc, outline_plain, outline_own,
                outline_converged, outline_balanced);
    // The leak: the emitter's radiance (and variance) spread over the wall around it.
    EXPECT_GT(ring_plain, 5.0 * ring_mc);
    EXPECT_LT(ring_converged, 0.02 * ring_plain);
    EXPECT_LT(ring_converged, 1.2 * ring_mc);  // what MC has on the wall alone, moved not added
    EXPECT_LT(outline_converged, 0.01 * outline_mc);
    EXPECT_LT(outline_converged, 0.01 * outline_own);  // the frame's own emission keeps its coverage noise
    // Balanced: the frame's emission total is off the converged one's by its outline noise; spread
    // over the emitter it is a small smooth error (measured 0.016 x MC's).
    EXPECT_LT(ring_balanced, 1.2 * ring_mc);
    EXPECT_LT(outline_balanced, 0.04 * outline_mc);
    // Risk selection without the emission inputs: the emitter's neighbours see its spread radiance
    // as a bias and stop widening, which cuts the leak several times (measured 7.7x) but not to MC's
    // error: the outline is a group of high-variance pixels, and the window's typical variance
    // cannot tell it from a firefly-heavy region (docs/method.md). With them, as the fixed scale.
    const double ring_risk_plain = ring_mse(risk_plain.color, s.reference, 1.0, 16.0);
    const double ring_risk_converged = ring_mse(risk_converged.color, s.reference, 1.0, 16.0);
    std::printf("risk selection: neighbourhood MSE without the emission inputs %.4g, with them %.4g\n", ring_risk_plain,
                ring_risk_converged);
    EXPECT_LT(ring_risk_plain, 0.25 * ring_plain);
    EXPECT_LT(ring_risk_converged, 1.2 * ring_mc);
    // The defaults (risk and the perceptual fallback) without the emission inputs: where the leak
    // would make the wall look worse than MC, the fallback sends it back to the input.
    const double ring_default_plain = ring_mse(default_plain.color, s.reference, 1.0, 16.0);
    std::printf("defaults without the emission inputs: neighbourhood MSE %.4g\n", ring_default_plain);
    EXPECT_LT(ring_default_plain, 1.01 * ring_mc);

    // Output = converged emission + the reconstruction of the non-emitted samples alone, pixel for
    // pixel (the emitter's own pixels included).
    HostFrame rest = frame_of(s);
    rest.mean = &s.non_emitted_mean;
    rest.second_moment = &s.non_emitted_m2;
    const HostResult rest_only = rec.run(rest, settings);
    double worst = 0.0;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x)
            for (int c = 0; c < 3; ++c) {
                const double expected = rest_only.color.at(x, y, c) + s.converged_emission.at(x, y, c);
                worst = std::fmax(worst, std::abs(with_converged.color.at(x, y, c) - expected) / (std::abs(expected) + 0.05));
                const double expected_mean = rest_only.mean.at(x, y, c) + s.converged_emission.at(x, y, c);
                worst = std::fmax(worst, std::abs(with_converged.mean.at(x, y, c) - expected_mean) / (std::abs(expected_mean) + 0.05));
            }
    // Float rounding of M1 - e, M2 - m2_e on the emitter (values ~40 and ~1600).
    EXPECT_LT(worst, 2e-3);
    // The CPU reference agrees on this scene too.
    const HostResult cpu = reference::reconstruct(converged, settings);
    double worst_cpu = 0.0;
    for (std::size_t i = 0; i < cpu.color.data.size(); ++i)
        worst_cpu = std::fmax(worst_cpu, std::abs(cpu.color.data[i] - with_converged.color.data[i]) / (std::abs(cpu.color.data[i]) + 0.05));
    EXPECT_LT(worst_cpu, 2e-3);
}

// Incomplete emission inputs are errors naming the missing image, on both paths.
TEST_F(Emission, IncompleteInputsAreNamed) {
    const EmitterScene s = render_emitter_scene(22);
    Reconstructor rec(ctx, kSize, kSize);
    auto message = [&](const HostFrame& f, bool gpu) -> std::string {
        try {
            if (gpu)
                rec.run(f, Settings{});
            else
                reference::reconstruct(f, Settings{});
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
            return e.what();
        }
        return "(no error)";
    };
    for (bool gpu : {true, false}) {
        HostFrame f = frame_of(s);
        f.emission_second_moment = &s.emission_m2;
        EXPECT_NE(message(f, gpu).find("HostFrame::emission_second_moment given without HostFrame::emission"),
                  std::string::npos)
            << message(f, gpu);
        f = frame_of(s);
        f.emission = &s.emission;
        EXPECT_NE(message(f, gpu).find("HostFrame::emission given without HostFrame::emission_second_moment"),
                  std::string::npos)
            << message(f, gpu);
        f = frame_of(s);
        f.converged_emission = &s.converged_emission;
        EXPECT_NE(message(f, gpu).find("HostFrame::converged_emission given without HostFrame::emission"),
                  std::string::npos)
            << message(f, gpu);
        // A wrong size or channel count is named like every other image.
        ImageF small(kSize - 1, kSize, 4), two(kSize, kSize, 2);
        f = frame_of(s);
        f.emission = &s.emission;
        f.emission_second_moment = &small;
        try {
            gpu ? (void)rec.run(f, Settings{}) : (void)reference::reconstruct(f, Settings{});
            ADD_FAILURE() << "no error for a wrong-size emission_second_moment";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("HostFrame::emission_second_moment: size"), std::string::npos) << e.what();
        }
        f.emission_second_moment = &s.emission_m2;
        f.converged_emission = &two;
        try {
            gpu ? (void)rec.run(f, Settings{}) : (void)reference::reconstruct(f, Settings{});
            ADD_FAILURE() << "no error for a 2-channel converged_emission";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("HostFrame::converged_emission"), std::string::npos) << e.what();
        }
    }
    // record() checks the pair before touching the command buffer.
    Inputs in;
    Outputs out;
    auto fake = [](std::uintptr_t v) { return v; };
    const VkImage image = reinterpret_cast<VkImage>(fake(1));
    const VkImageView view = reinterpret_cast<VkImageView>(fake(1));
    const ImageRef ok{image, view, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_LAYOUT_GENERAL};
    in.mean = in.second_moment = in.normal_depth = ok;
    in.spp = 4.0f;
    out.color = ok;
    in.converged_emission = ok;
    try {
        rec.record(reinterpret_cast<VkCommandBuffer>(fake(1)), in, out, Settings{});
        ADD_FAILURE() << "no error for converged_emission alone";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("Inputs::converged_emission given without Inputs::emission"), std::string::npos)
            << e.what();
    }
}

// A non-finite emission value makes its pixel a hole (like a non-finite M1); a non-finite
// converged emission leaves its pixel NaN: bnr does not invent the emission it would add back.
TEST_F(Emission, NonFiniteEmissionIsAHole) {
    EmitterScene s = render_emitter_scene(23);
    s.emission.at(10, 10, 1) = std::numeric_limits<float>::quiet_NaN();
    s.converged_emission.at(60, 20, 0) = std::numeric_limits<float>::infinity();
    Reconstructor rec(ctx, kSize, kSize);
    HostFrame f = frame_of(s);
    f.emission = &s.emission;
    f.emission_second_moment = &s.emission_m2;
    const HostResult own = rec.run(f, Settings{});
    EXPECT_TRUE(std::isnan(own.color.at(10, 10, 0))) << "the emission to add back is unknown there";
    EXPECT_TRUE(std::isfinite(own.color.at(11, 10, 0))) << "a hole must not spread";
    f.converged_emission = &s.converged_emission;
    const HostResult converged = rec.run(f, Settings{});
    EXPECT_TRUE(std::isfinite(converged.color.at(10, 10, 0))) << "filled from the neighbours, converged emission added";
    EXPECT_TRUE(std::isnan(converged.color.at(60, 20, 1)));
    EXPECT_TRUE(std::isfinite(converged.color.at(61, 20, 1)));
    const HostResult cpu = reference::reconstruct(f, Settings{});
    EXPECT_TRUE(std::isnan(cpu.color.at(60, 20, 1)));
    EXPECT_NEAR(cpu.color.at(10, 10, 0), converged.color.at(10, 10, 0), 1e-3);
}

// What stock renderers write (Settings::emission_semantics). An emitter that also reflects light
// (L = e + r per sample, as a ceiling light with the ceiling's BSDF), rendered three ways: the exact
// second moment mean(L^2 - (L - e)^2); the mean of e^2 only (Mitsuba's moment(aov(...))); and an
// emission estimated independently on the same rays (a volpath emission pass in a medium).
struct StockScene {
    ImageF mean, m2, normal_depth, e_own, m2_exact, m2_squared, e_independent, m2_independent, converged, reference;
};

StockScene render_stock_scene(std::uint64_t seed) {
    const int n = kSize;
    StockScene s;
    for (ImageF* img : {&s.mean, &s.m2, &s.normal_depth, &s.e_own, &s.m2_exact, &s.m2_squared, &s.e_independent,
                        &s.m2_independent, &s.converged, &s.reference})
        *img = ImageF(n, n, 4, 1.0f);
    synthetic::SplitMix64 rng{seed};
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            const double c = coverage(x, y), wall = 0.4;
            double m1 = 0, m2 = 0, e1 = 0, e2 = 0, cross = 0, i1 = 0, i2 = 0;
            for (int k = 0; k < kSpp; ++k) {
                const bool hit = rng.uniform() < c;
                const double r = wall * -std::log(rng.uniform());  // reflected everywhere, the light too
                const double e = hit ? kEmitterRadiance : 0.0, l = e + r;
                const double ei = rng.uniform() < c ? kEmitterRadiance : 0.0;  // another ray's draw
                m1 += l, m2 += l * l, e1 += e, e2 += e * e, cross += l * l - r * r, i1 += ei, i2 += ei * ei;
            }
            for (int ch = 0; ch < 3; ++ch) {
                s.mean.at(x, y, ch) = static_cast<float>(m1 / kSpp);
                s.m2.at(x, y, ch) = static_cast<float>(m2 / kSpp);
                s.e_own.at(x, y, ch) = static_cast<float>(e1 / kSpp);
                s.m2_exact.at(x, y, ch) = static_cast<float>(cross / kSpp);
                s.m2_squared.at(x, y, ch) = static_cast<float>(e2 / kSpp);
                s.e_independent.at(x, y, ch) = static_cast<float>(i1 / kSpp);
                s.m2_independent.at(x, y, ch) = static_cast<float>(i2 / kSpp);
                s.converged.at(x, y, ch) = static_cast<float>(c * kEmitterRadiance);
                s.reference.at(x, y, ch) = static_cast<float>(c * kEmitterRadiance + wall);
            }
            const float nd[4] = {0.0f, 0.0f, 1.0f, 10.0f};
            for (int ch = 0; ch < 4; ++ch) s.normal_depth.at(x, y, ch) = nd[ch];
        }
    return s;
}

// The stock scene's frame with the given emission images and the converged emission.
HostFrame stock_frame(const StockScene& s, const ImageF& emission, const ImageF& emission_m2) {
    HostFrame f;
    f.mean = &s.mean;
    f.second_moment = &s.m2;
    f.normal_depth = &s.normal_depth;
    f.spp = static_cast<float>(kSpp);
    f.emission = &emission;
    f.emission_second_moment = &emission_m2;
    f.converged_emission = &s.converged;
    return f;
}

double remap_variance_on_emitter(const HostResult& r) {
    double sum = 0.0;
    int count = 0;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x)
            if (distance_to_emitter(x, y) == 0.0) sum += r.variance.at(x, y, 1), ++count;
    return sum / count;
}

// The mean of e^2 without the cross term, read as exact, overstates the rest's variance on the light
// (2 E[e r] too much); SquaredOnly's approximation 2 e (M1 - e) puts it back.
TEST_F(Emission, SquaredOnlyRestoresTheCrossTerm) {
    const StockScene s = render_stock_scene(31);
    Reconstructor rec(ctx, kSize, kSize);
    HostFrame f = stock_frame(s, s.e_own, s.m2_exact);
    const HostResult exact = rec.run(f, Settings{});
    f.emission_second_moment = &s.m2_squared;
    const HostResult naive = rec.run(f, Settings{});
    Settings squared;
    squared.emission_semantics = EmissionSemantics::SquaredOnly;
    const HostResult approximated = rec.run(f, squared);
    const double v_exact = remap_variance_on_emitter(exact), v_naive = remap_variance_on_emitter(naive),
                 v_squared = remap_variance_on_emitter(approximated);
    std::printf("remap variance on the light: exact inputs %.4g, e^2 read as exact %.4g, e^2 as squared %.4g\n", v_exact,
                v_naive, v_squared);
    EXPECT_GT(std::abs(v_naive - v_exact), 10.0 * v_exact) << "the scene must show the missing cross term";
    EXPECT_LT(std::abs(v_squared - v_exact), 0.5 * v_exact);
    const HostResult cpu = reference::reconstruct(f, squared);
    EXPECT_NEAR(remap_variance_on_emitter(cpu), v_squared, 1e-3 * v_squared);
}

// An independent emission estimate: the converged emission is what is taken out (a control variate),
// so the rest keeps only the frame's own noise; nothing is negative and the energy is the input's.
TEST_F(Emission, IndependentEstimateKeepsTheEnergy) {
    const StockScene s = render_stock_scene(37);
    Reconstructor rec(ctx, kSize, kSize);
    const HostFrame f = stock_frame(s, s.e_independent, s.m2_independent);
    auto total = [](const ImageF& img) {
        double t = 0.0;
        for (int y = 0; y < kSize; ++y)
            for (int x = 0; x < kSize; ++x) t += luminance_at(img, x, y);
        return t;
    };
    auto negatives = [](const ImageF& img) {
        int count = 0;
        for (float v : img.data) count += v < 0.0f ? 1 : 0;
        return count;
    };
    Settings independent;
    independent.emission_semantics = EmissionSemantics::Independent;
    const HostResult got = rec.run(f, independent);
    const HostResult as_exact = rec.run(f, Settings{});
    const double mc = total(s.mean), truth = total(s.reference);
    std::printf("independent emission: total luminance MC %+.3f%%, as independent %+.3f%% (mean %+.4f%%), read as exact "
                "%+.3f%% (of the truth)\n",
                100.0 * (mc / truth - 1.0), 100.0 * (total(got.color) / truth - 1.0), 100.0 * (total(got.mean) / truth - 1.0),
                100.0 * (total(as_exact.color) / truth - 1.0));
    EXPECT_NEAR(total(got.mean) / mc, 1.0, 1e-5) << "the filter keeps the rest's total, the converged emission is added";
    EXPECT_NEAR(total(got.color) / mc, 1.0, 0.01);
    EXPECT_EQ(negatives(got.color), 0);
    const HostResult cpu = reference::reconstruct(f, independent);
    EXPECT_NEAR(total(cpu.color) / total(got.color), 1.0, 1e-3);
}

}  // namespace
}  // namespace bnr::test
