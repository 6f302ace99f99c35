// Bad pixels never spread (docs/api.md, "Bad pixels"; docs/reliability.md): a property test over
// random frames with NaN, Inf, negative and huge values in every input, and the rule that a value
// too large to square in float (|x| > 1e19) counts like NaN.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"
#include "support/gpu_test.hpp"
#include "support/random_frame.hpp"

namespace bnr::test {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// Which optional inputs a case gives.
struct Inputs {
    bool albedo = false, spp_image = false, position = false, emission = false, converged = false, host_mean = false;
};

struct Frame {
    RandomFrame f;
    ImageF host_mean;
    Inputs in;
    float spp = 4.0f;
    HostFrame host() const {
        HostFrame h;
        h.mean = &f.mean;
        h.second_moment = &f.m2;
        h.normal_depth = &f.normal_depth;
        h.spp = spp;
        if (in.albedo) h.albedo = &f.albedo;
        if (in.spp_image) h.spp_image = &f.spp;
        if (in.position) h.position = &f.position;
        if (in.emission) {
            h.emission = &f.emission;
            h.emission_second_moment = &f.emission_m2;
        }
        if (in.emission && in.converged) h.converged_emission = &f.converged_emission;
        if (in.host_mean) h.host_mean = &host_mean;
        return h;
    }
    // Every image the case gives, for corrupting.
    std::vector<ImageF*> images() {
        std::vector<ImageF*> v = {&f.mean, &f.m2, &f.normal_depth};
        if (in.albedo) v.push_back(&f.albedo);
        if (in.spp_image) v.push_back(&f.spp);
        if (in.position) v.push_back(&f.position);
        if (in.emission) v.insert(v.end(), {&f.emission, &f.emission_m2});
        if (in.emission && in.converged) v.push_back(&f.converged_emission);
        if (in.host_mean) v.push_back(&host_mean);
        return v;
    }
};

Frame make_frame(int w, int h, std::uint64_t seed, Inputs in) {
    Frame fr{random_frame(w, h, seed), ImageF(), in};
    fr.host_mean = fr.f.mean;
    for (float& v : fr.host_mean.data) v *= 1.1f;
    return fr;
}

bool usable3(const ImageF& im, int x, int y) {
    for (int c = 0; c < std::min(3, im.channels); ++c)
        if (!usable_input_value(im.at(x, y, c))) return false;
    return true;
}

// A pixel the docs call a hole: its own estimate cannot be used (M1, M2, its sample count, the
// emission inputs or the host's mean not usable, or no samples).
bool is_hole(const Frame& fr, int x, int y) {
    if (!usable3(fr.f.mean, x, y) || !usable3(fr.f.m2, x, y)) return true;
    if (fr.in.spp_image && !(usable_input_value(fr.f.spp.at(x, y, 0)) && fr.f.spp.at(x, y, 0) > 0.0f)) return true;
    if (fr.in.emission && (!usable3(fr.f.emission, x, y) || !usable3(fr.f.emission_m2, x, y))) return true;
    if (fr.in.emission && fr.in.converged && !usable3(fr.f.converged_emission, x, y)) return true;
    if (fr.in.host_mean && !usable3(fr.host_mean, x, y)) return true;
    return false;
}

bool finite_pixel(const ImageF& im, int x, int y) {
    for (int c = 0; c < 3; ++c)
        if (!std::isfinite(im.at(x, y, c))) return false;
    return true;
}

// One of the bad values, or a large but usable one (up to 1e19).
float bad_value(Rng& rng, float original) {
    switch (static_cast<int>(rng.uniform() * 8.0)) {
        case 0: return kNaN;
        case 1: return kInf;
        case 2: return -kInf;
        case 3: return static_cast<float>(1e20 * std::pow(10.0, rng.uniform() * 18.0));  // huge: 1e20-1e38
        case 4: return -static_cast<float>(1e20 * std::pow(10.0, rng.uniform() * 18.0));
        case 5: return -original;                                                        // negative
        case 6: return static_cast<float>(std::pow(10.0, 6.0 + rng.uniform() * 13.0));  // large, usable
        default: return 0.0f;
    }
}

class BadPixels : public GpuTest {};

// Random frames (1x1 to 40x33, every combination of inputs) with 0.5-10% of all values replaced by
// NaN, +-Inf, +-huge, negative, zero or large values: run() never throws, no value out of a usable
// pixel is non-finite, and the GPU and the CPU reference agree on which pixels are non-finite.
TEST_F(BadPixels, NeverSpreadOverRandomFramesWithBadValuesInEveryInput) {
    Rng rng{20261217};
    int cases = 0, corrupted = 0, holes = 0, nonfinite_out = 0;
    for (int trial = 0; trial < 24; ++trial) {
        const int w = trial == 0 ? 1 : 1 + static_cast<int>(rng.uniform() * 40);
        const int h = trial == 1 ? 1 : 1 + static_cast<int>(rng.uniform() * 33);
        Inputs in;
        in.albedo = trial & 1;
        in.spp_image = trial & 2;
        in.position = trial & 4;
        in.emission = trial & 8;
        in.converged = trial & 16;
        in.host_mean = trial % 3 == 0;
        Frame fr = make_frame(w, h, 500 + static_cast<std::uint64_t>(trial), in);
        const double rate = 0.005 + 0.095 * rng.uniform();
        for (ImageF* im : fr.images())
            for (float& v : im->data)
                if (rng.uniform() < rate) v = bad_value(rng, v), ++corrupted;
        Settings s;
        s.sigma0 = static_cast<float>(2.0 + 8.0 * rng.uniform());
        s.firefly_ratio = trial % 4 == 1 ? 8.0f : 0.0f;
        s.fallback_window = trial % 5 == 2 ? 0 : s.fallback_window;
        SCOPED_TRACE("trial " + std::to_string(trial) + ": " + std::to_string(w) + " x " + std::to_string(h));

        Reconstructor rec(ctx, static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h));
        HostResult gpu;
        ASSERT_NO_THROW(gpu = rec.run(fr.host(), s));
        const HostResult cpu = reference::reconstruct(fr.host(), s);
        ++cases;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const bool hole = is_hole(fr, x, y);
                holes += hole;
                for (const ImageF* out : {&gpu.color, &gpu.mean, &gpu.variance}) {
                    if (finite_pixel(*out, x, y)) continue;
                    ++nonfinite_out;
                    EXPECT_TRUE(hole) << "non-finite output at (" << x << "," << y << ") of a usable pixel";
                }
                EXPECT_EQ(finite_pixel(gpu.color, x, y), finite_pixel(cpu.color, x, y))
                    << "GPU and CPU reference disagree on whether (" << x << "," << y << ") can be filled: gpu mean " << gpu.mean.at(x, y, 0)
                    << ", cpu mean " << cpu.mean.at(x, y, 0);
            }
    }
    // The cases were not trivial: bad values were there, holes too, and some could not be filled.
    EXPECT_EQ(cases, 24);
    EXPECT_GT(corrupted, 1000);
    EXPECT_GT(holes, 100);
    RecordProperty("corrupted_values", corrupted);
    RecordProperty("holes", holes);
    RecordProperty("nonfinite_outputs", nonfinite_out);
}

// A value too large to square in float is a hole exactly like NaN, in every input: the output with
// 1e20 at a pixel is the output with NaN there, bit for bit; 1e18 is used as a value.
TEST_F(BadPixels, ValuesAboveTenToTheNineteenCountLikeNaN) {
    const int w = 20, h = 14;
    Inputs all;
    all.albedo = all.spp_image = all.position = all.emission = all.converged = true;
    Frame base = make_frame(w, h, 77, all);
    Settings s;
    s.sigma0 = 6.0f;
    Reconstructor rec(ctx, w, h);
    auto with = [&](int image, float value) {
        Frame fr = base;
        ImageF* im = fr.images()[static_cast<std::size_t>(image)];
        im->at(9, 7, 0) = value;
        return rec.run(fr.host(), s);
    };
    const std::vector<std::string> names = {"mean", "m2", "normal_depth", "albedo", "spp", "position",
                                            "emission", "emission_m2", "converged_emission"};
    for (int image = 0; image < static_cast<int>(names.size()); ++image) {
        SCOPED_TRACE(names[static_cast<std::size_t>(image)]);
        const HostResult a = with(image, 1e20f);
        const HostResult b = with(image, kNaN);
        for (std::size_t i = 0; i < a.color.data.size(); ++i) {
            const float x = a.color.data[i], y = b.color.data[i];
            ASSERT_TRUE((std::isnan(x) && std::isnan(y)) || x == y) << "colour value " << i << ": " << x << " vs " << y;
            ASSERT_TRUE((std::isnan(a.mean.data[i]) && std::isnan(b.mean.data[i])) || a.mean.data[i] == b.mean.data[i]);
        }
    }
    // Just below the bound, a value is used: the pixel is not a hole, and nothing is non-finite.
    for (int image : {0, 1, 6, 7}) {
        SCOPED_TRACE(names[static_cast<std::size_t>(image)] + " = 1e18");
        const HostResult big = with(image, 1e18f);
        const HostResult nan = with(image, kNaN);
        for (std::size_t i = 0; i < big.color.data.size(); ++i) ASSERT_TRUE(std::isfinite(big.color.data[i])) << i;
        bool differs = false;
        for (std::size_t i = 0; i < big.mean.data.size(); ++i) differs = differs || big.mean.data[i] != nan.mean.data[i];
        EXPECT_TRUE(differs) << "1e18 was treated as a hole";
    }
}

}  // namespace
}  // namespace bnr::test
