// Pass timing (Reconstructor::set_pass_timing): the GPU time of every pass, named in the order
// the passes run, without changing the output.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "bnr/bnr.hpp"
#include "bnr/synthetic/scene.hpp"
#include "support/gpu_test.hpp"

namespace {

using bnr::test::GpuTest;

struct Frame {
    bnr::synthetic::Scene scene;
    bnr::HostFrame host;
    explicit Frame(int spp) {
        bnr::synthetic::SceneSpec spec;
        spec.width = 48;
        spec.height = 40;
        spec.spp = spp;
        scene = bnr::synthetic::render(spec);
        host.mean = &scene.mean;
        host.second_moment = &scene.second_moment;
        host.normal_depth = &scene.normal_depth;
        host.spp = static_cast<float>(spp);
    }
};

std::vector<std::string> names(const bnr::PassTimings& t) {
    std::vector<std::string> n;
    for (const bnr::PassTime& p : t.passes) n.push_back(p.name);
    return n;
}

class PassTiming : public GpuTest {};

TEST_F(PassTiming, IsOffByDefault) {
    bnr::Reconstructor rec(ctx, 48, 40);
    Frame f(4);
    rec.run(f.host, bnr::Settings{});
    EXPECT_FALSE(rec.pass_timing());
    EXPECT_FALSE(rec.pass_timings().available);
    EXPECT_TRUE(rec.pass_timings().passes.empty());
}

TEST_F(PassTiming, NamesEveryPassOfRunInOrder) {
    bnr::Reconstructor rec(ctx, 48, 40);
    rec.set_pass_timing(true);
    EXPECT_TRUE(rec.pass_timing());
    Frame f(4);
    const bnr::Settings s;
    rec.run(f.host, s);
    const bnr::PassTimings t = rec.pass_timings();
    ASSERT_TRUE(t.available);
    std::vector<std::string> expected{"upload", "prepare"};
    const int levels = bnr::plan_passes(s, 4.0f).dispatched_levels;
    ASSERT_GE(levels, 2);
    for (int l = 0; l < levels; ++l) {
        const std::string level = "level " + std::to_string(l);
        for (const std::string& n : {level + " trial", level + " risk", level + " tiles", level}) expected.push_back(n);
    }
    for (const char* n : {"noise match", "remap", "noise balance", "fallback", "energy", "download"}) expected.push_back(n);
    EXPECT_EQ(names(t), expected);
    double sum = 0.0;
    for (const bnr::PassTime& p : t.passes) {
        EXPECT_GE(p.ms, 0.0) << p.name;
        EXPECT_GE(p.dispatches, 1) << p.name;
        sum += p.ms;
    }
    EXPECT_NEAR(t.total_ms, sum, 1e-9);
    EXPECT_GT(t.total_ms, 0.0);
    // The noise match's two stages, the noise balance's cascade, the fallback's stages and the
    // energy pass's sums are several dispatches, counted as one pass each.
    EXPECT_EQ(t.passes[t.passes.size() - 6].dispatches, 2);
    EXPECT_GT(t.passes[t.passes.size() - 4].dispatches, 1);
    EXPECT_EQ(t.passes[t.passes.size() - 3].dispatches, 5);
    EXPECT_GE(t.passes[t.passes.size() - 2].dispatches, 2);
    EXPECT_NEAR(t.sum("level"), t.total_ms - t.sum("upload") - t.sum("prepare") - t.sum("local variance") - t.sum("noise match") -
                                    t.sum("remap") - t.sum("noise balance") -
                                    t.sum("fallback") - t.sum("energy") - t.sum("download"),
                1e-9);
}

TEST_F(PassTiming, FollowsTheSettingsPasses) {
    bnr::Reconstructor rec(ctx, 48, 40);
    rec.set_pass_timing(true);
    Frame f(16);
    bnr::Settings s;
    s.scale_selection = bnr::ScaleSelection::Fixed;
    s.noise_balance_levels = 0;
    s.fallback_window = 0;
    s.local_variance_ratio = 0.0f;
    s.noise_match_blocks = 0;
    rec.run(f.host, s);
    const bnr::PassTimings t = rec.pass_timings();
    ASSERT_TRUE(t.available);
    std::vector<std::string> expected{"upload", "prepare"};
    for (int l = 0; l < bnr::plan_passes(s, 16.0f).dispatched_levels; ++l) expected.push_back("level " + std::to_string(l));
    expected.push_back("remap");
    expected.push_back("energy");  // the energy limit (on by default) runs without the fallback too
    expected.push_back("download");
    EXPECT_EQ(names(t), expected);
    s.energy_tolerance = 0.0f;
    rec.run(f.host, s);
    expected.erase(expected.end() - 2);
    EXPECT_EQ(names(rec.pass_timings()), expected);
    s.local_variance_ratio = 4.0f;  // its own pass, right after prepare
    rec.run(f.host, s);
    expected.insert(expected.begin() + 2, "local variance");
    EXPECT_EQ(names(rec.pass_timings()), expected);
    s.noise_match_blocks = 5;  // its own pass, right before the remap
    rec.run(f.host, s);
    expected.insert(expected.end() - 2, "noise match");
    EXPECT_EQ(names(rec.pass_timings()), expected);
}

TEST_F(PassTiming, DoesNotChangeTheOutput) {
    bnr::Reconstructor plain(ctx, 48, 40), timed(ctx, 48, 40);
    timed.set_pass_timing(true);
    Frame f(4);
    const bnr::Settings s;
    const bnr::HostResult a = plain.run(f.host, s);
    const bnr::HostResult b = timed.run(f.host, s);
    EXPECT_EQ(a.color.data, b.color.data);
    // Off again: later frames are not timed, and nothing stale is reported.
    timed.set_pass_timing(false);
    timed.run(f.host, s);
    EXPECT_FALSE(timed.pass_timings().available);
}

}  // namespace
