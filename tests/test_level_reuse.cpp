// Level reuse (Reconstructor::set_level_reuse): a record() told that its inputs are those of the
// previous one takes the a-trous levels both kernels share from it, and its output is the same,
// bit for bit, as a fresh reconstructor's; where anything the cascade reads changed, it runs
// every level.
#include <gtest/gtest.h>

#include <string>

#include "bnr/bnr.hpp"
#include "bnr/synthetic/scene.hpp"
#include "support/gpu_test.hpp"
#include "support/random_frame.hpp"
#include "support/synthetic_frame.hpp"

namespace {

using bnr::test::frame_of;
using bnr::test::GpuTest;

class LevelReuse : public GpuTest {};

constexpr int kW = 64, kH = 48;

// N = 4: sigma0 20 gives sigma^2 57 (levels 0-2 full, 4 dispatched), 40 gives 230 (0-3 full, 5
// dispatched), 44 gives 278 (0-3 full).
bnr::Settings with_sigma0(float sigma0) {
    bnr::Settings s;
    s.sigma0 = sigma0;
    return s;
}

void expect_same(const bnr::HostResult& a, const bnr::HostResult& b, const std::string& what) {
    EXPECT_EQ(a.color.data, b.color.data) << what << ": colour";
    EXPECT_EQ(a.mean.data, b.mean.data) << what << ": mean";
    EXPECT_EQ(a.variance.data, b.variance.data) << what << ": variance";
    EXPECT_EQ(a.debug.data, b.debug.data) << what << ": debug layers";
}

bnr::HostResult fresh(const std::shared_ptr<bnr::Context>& ctx, const bnr::HostFrame& f, const bnr::Settings& s) {
    bnr::Reconstructor rec(ctx, kW, kH);
    return rec.run(f, s);
}

TEST_F(LevelReuse, TakesTheSharedFullLevelsAndGivesTheSameOutput) {
    const bnr::synthetic::Scene sc = bnr::test::small_scene(kW, kH);
    bnr::HostFrame f = frame_of(sc);
    bnr::Reconstructor rec(ctx, kW, kH);
    EXPECT_FALSE(rec.level_reuse());
    rec.set_level_reuse(true);
    EXPECT_TRUE(rec.level_reuse());
    rec.run(f, with_sigma0(20.0f));
    EXPECT_EQ(rec.reused_levels(), 0) << "nothing to take from before the first frame";

    f.same_as_previous = true;
    expect_same(rec.run(f, with_sigma0(40.0f)), fresh(ctx, f, with_sigma0(40.0f)), "sigma0 20 -> 40");
    EXPECT_EQ(rec.reused_levels(), 3) << "levels 0-2 are full for both kernels";
    // The checkpoint is now after the four full levels of sigma0 40.
    expect_same(rec.run(f, with_sigma0(44.0f)), fresh(ctx, f, with_sigma0(44.0f)), "sigma0 40 -> 44");
    EXPECT_EQ(rec.reused_levels(), 4);
    // Back to a kernel with three full levels: the checkpoint after four is of no use.
    expect_same(rec.run(f, with_sigma0(20.0f)), fresh(ctx, f, with_sigma0(20.0f)), "sigma0 44 -> 20");
    EXPECT_EQ(rec.reused_levels(), 0);
    // The sigma exponent changes the kernel the same way.
    bnr::Settings flatter = with_sigma0(20.0f);
    flatter.sigma_exponent = 0.3f;  // sigma^2 262: four full levels
    expect_same(rec.run(f, flatter), fresh(ctx, f, flatter), "sigma exponent 0.7 -> 0.3");
    EXPECT_EQ(rec.reused_levels(), 3);
    // Without the promise nothing is reused.
    f.same_as_previous = false;
    rec.run(f, with_sigma0(44.0f));
    EXPECT_EQ(rec.reused_levels(), 0);
}

// The settings of the passes after the cascade may change with reuse (each alone here, from a
// frame at sigma0 40 to one at 44); anything the cascade reads may not.
TEST_F(LevelReuse, OnlySettingsAfterTheCascadeKeepTheLevels) {
    const bnr::synthetic::Scene sc = bnr::test::small_scene(kW, kH);
    bnr::HostFrame f = frame_of(sc);
    using Change = void (*)(bnr::Settings&);
    struct Case {
        const char* name;
        Change change;
        bool keeps;
    };
    const Case cases[] = {
        {"marginal", [](bnr::Settings& s) { s.marginal = bnr::Marginal::Lognormal; }, true},
        {"channel mode", [](bnr::Settings& s) { s.channel_mode = bnr::ChannelMode::Decorrelated; }, true},
        {"mask offset", [](bnr::Settings& s) { s.mask_offset_x = 17; }, true},
        {"noise balance", [](bnr::Settings& s) { s.noise_balance_levels = 0; }, true},
        {"fallback window", [](bnr::Settings& s) { s.fallback_window = 9; }, true},
        {"fallback confidence", [](bnr::Settings& s) { s.fallback_confidence = 2.0f; }, true},
        {"energy tolerance", [](bnr::Settings& s) { s.energy_tolerance = 0.0f; }, true},
        {"local variance", [](bnr::Settings& s) { s.local_variance_ratio = 4.0f; }, true},
        {"variance correction", [](bnr::Settings& s) { s.residual_variance_correction = false; }, false},
        {"bias correction", [](bnr::Settings& s) { s.residual_bias_correction = true; }, true},
        {"normal power", [](bnr::Settings& s) { s.edges.normal_power = 64.0f; }, false},
        {"depth sigma", [](bnr::Settings& s) { s.edges.depth_sigma = 0.01f; }, false},
        {"colour sigma", [](bnr::Settings& s) { s.edges.color_sigma = 2.0f; }, false},
        {"risk tolerance", [](bnr::Settings& s) { s.risk_tolerance = 0.25f; }, false},
        {"scale selection", [](bnr::Settings& s) { s.scale_selection = bnr::ScaleSelection::Fixed; }, false},
        {"variance estimate", [](bnr::Settings& s) { s.variance_estimate = bnr::VarianceEstimate::Pooled; }, false},
        // At N = 4 the firefly test runs only with FireflyScope::Always: the ratio alone changes nothing.
        {"firefly ratio", [](bnr::Settings& s) { s.firefly_ratio = 4.0f; }, true},
        {"firefly ratio, every N", [](bnr::Settings& s) {
             s.firefly_ratio = 4.0f;
             s.firefly_scope = bnr::FireflyScope::Always;
         }, false},
        {"firefly scope", [](bnr::Settings& s) { s.firefly_scope = bnr::FireflyScope::Always; }, false},
    };
    bnr::Reconstructor rec(ctx, kW, kH);
    rec.set_level_reuse(true);
    for (const Case& c : cases) {
        f.same_as_previous = false;
        rec.run(f, with_sigma0(40.0f));
        bnr::Settings changed = with_sigma0(44.0f);
        c.change(changed);
        f.same_as_previous = true;
        expect_same(rec.run(f, changed), fresh(ctx, f, changed), c.name);
        EXPECT_EQ(rec.reused_levels(), c.keeps ? 4 : 0) << c.name;
    }
}

// Reuse works without scale selection by risk too (no risk images to carry), and not with a
// per-pixel N (sigma is then not one value), nor after the inputs' views changed.
TEST_F(LevelReuse, FixedScalesPerPixelCountsAndOtherImages) {
    const bnr::synthetic::Scene sc = bnr::test::small_scene(kW, kH);
    bnr::HostFrame f = frame_of(sc);
    bnr::Reconstructor rec(ctx, kW, kH);
    rec.set_level_reuse(true);
    bnr::Settings fixed20 = with_sigma0(20.0f), fixed40 = with_sigma0(40.0f);
    fixed20.scale_selection = fixed40.scale_selection = bnr::ScaleSelection::Fixed;
    rec.run(f, fixed20);
    f.same_as_previous = true;
    expect_same(rec.run(f, fixed40), fresh(ctx, f, fixed40), "fixed scales");
    EXPECT_EQ(rec.reused_levels(), 3);

    bnr::ImageF spp(kW, kH, 1);
    for (float& v : spp.data) v = 4.0f;
    bnr::HostFrame per_pixel = f;
    per_pixel.spp = 0.0f;
    per_pixel.spp_image = &spp;
    per_pixel.same_as_previous = false;
    rec.run(per_pixel, with_sigma0(40.0f));
    per_pixel.same_as_previous = true;
    expect_same(rec.run(per_pixel, with_sigma0(44.0f)), fresh(ctx, per_pixel, with_sigma0(44.0f)), "per-pixel N");
    EXPECT_EQ(rec.reused_levels(), 0);

    // forget_image_views() drops the checkpoint (new views may reuse the old handles), and so does
    // level reuse switched off and on again.
    f.same_as_previous = false;
    rec.run(f, with_sigma0(40.0f));
    rec.forget_image_views();
    f.same_as_previous = true;
    rec.run(f, with_sigma0(44.0f));
    EXPECT_EQ(rec.reused_levels(), 0) << "after forget_image_views";
    rec.run(f, with_sigma0(40.0f));
    EXPECT_EQ(rec.reused_levels(), 4) << "the checkpoint taken by the run after it";
    rec.set_level_reuse(false);
    rec.set_level_reuse(true);
    rec.run(f, with_sigma0(44.0f));
    EXPECT_EQ(rec.reused_levels(), 0);
}

// Every optional input at once (albedo, positions, the emission inputs with a converged emission,
// the emission balance): each enters the cascade, and a step of sigma0 still gives the same output.
// (The balance needs a frame's emission and a converged one.)
TEST_F(LevelReuse, EveryOptionalInput) {
    const bnr::test::RandomFrame r = bnr::test::random_frame(kW, kH, 77);
    bnr::HostFrame f;
    f.mean = &r.mean;
    f.second_moment = &r.m2;
    f.normal_depth = &r.normal_depth;
    f.albedo = &r.albedo;
    f.position = &r.position;
    f.emission = &r.emission;
    f.emission_second_moment = &r.emission_m2;
    f.converged_emission = &r.converged_emission;
    f.spp = 4.0f;
    bnr::Settings s40 = with_sigma0(40.0f), s44 = with_sigma0(44.0f);
    s40.emission_balance_levels = s44.emission_balance_levels = 2;
    s40.firefly_ratio = s44.firefly_ratio = 8.0f;
    bnr::Reconstructor rec(ctx, kW, kH);
    rec.set_level_reuse(true);
    rec.run(f, s40);
    f.same_as_previous = true;
    expect_same(rec.run(f, s44), fresh(ctx, f, s44), "every optional input");
    EXPECT_EQ(rec.reused_levels(), 4);
    // The emission balance runs before the cascade and only the remap reads it: its levels may change.
    bnr::Settings wider = s40;
    wider.emission_balance_levels = 3;
    expect_same(rec.run(f, wider), fresh(ctx, f, wider), "emission balance levels 2 -> 3");
    EXPECT_EQ(rec.reused_levels(), 4);
    // Switching it on or off is a flag the key keeps (conservatively: the levels do not read it).
    bnr::Settings off = s44;
    off.emission_balance_levels = 0;
    expect_same(rec.run(f, off), fresh(ctx, f, off), "emission balance off");
    EXPECT_EQ(rec.reused_levels(), 0);
}

TEST_F(LevelReuse, TimedPassesNameTheCopies) {
    const bnr::synthetic::Scene sc = bnr::test::small_scene(kW, kH);
    bnr::HostFrame f = frame_of(sc);
    bnr::Reconstructor rec(ctx, kW, kH);
    rec.set_level_reuse(true);
    rec.set_pass_timing(true);
    rec.run(f, with_sigma0(20.0f));
    auto names = [&] {
        std::vector<std::string> n;
        for (const bnr::PassTime& p : rec.pass_timings().passes) n.push_back(p.name);
        return n;
    };
    auto has = [](const std::vector<std::string>& n, const std::string& name) { return std::find(n.begin(), n.end(), name) != n.end(); };
    std::vector<std::string> first = names();
    EXPECT_TRUE(has(first, "level checkpoint"));
    EXPECT_TRUE(has(first, "level 0 trial"));
    EXPECT_FALSE(has(first, "level reuse"));
    f.same_as_previous = true;
    rec.run(f, with_sigma0(40.0f));
    std::vector<std::string> second = names();
    EXPECT_TRUE(has(second, "level reuse"));
    EXPECT_FALSE(has(second, "level 0 trial"));
    EXPECT_FALSE(has(second, "level 2"));
    EXPECT_TRUE(has(second, "level 3 trial"));
    EXPECT_TRUE(has(second, "level 4"));
}

}  // namespace
