// Tile gating (Reconstructor::set_tile_gating): with scale selection by risk, a level's trial run
// may write the level's result and its gated run recompute only the tiles near a changed
// allowance. The output must be the same, bit for bit, in every mode and whatever the last frame
// was (TileGating::Auto decides each level from the last frame's count of listed tiles).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>

#include "bnr/error.hpp"
#include "bnr/pass_plan.hpp"
#include "bnr/reconstructor.hpp"
#include "support/gpu_test.hpp"
#include "support/wall_scene.hpp"

namespace bnr::test {
namespace {

constexpr int kSize = 96;  // 12 x 12 tiles of 8 x 8

// Few allowances change: a flat wall, a step and a small bright square, N = 16.
WallScene sparse_frame() {
    return wall_scene(kSize, 16, 11, [](int x, int y) { return (x > 60 ? 2.0 : 0.5) + (x / 3 == 8 && y / 3 == 8 ? 20.0 : 0.0); },
                      0.0, -1, -1, 0.3);
}

// Nearly every allowance changes at the first level: 1-px checkers of 0.1 and 5 on a G-buffer that
// sees a flat wall, N = 2.
WallScene dense_frame() {
    return wall_scene(kSize, 2, 12, [](int x, int y) { return (x + y) % 2 == 0 ? 0.1 : 5.0; });
}

bool same_bits(const ImageF& a, const ImageF& b) {
    return a.width == b.width && a.height == b.height && a.channels == b.channels && a.data.size() == b.data.size() &&
           std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(float)) == 0;
}

void expect_same(const HostResult& a, const HostResult& b, const char* what) {
    EXPECT_TRUE(same_bits(a.color, b.color)) << what << ": colour";
    EXPECT_TRUE(same_bits(a.mean, b.mean)) << what << ": mean";
    EXPECT_TRUE(same_bits(a.variance, b.variance)) << what << ": variance";
    EXPECT_TRUE(same_bits(a.debug, b.debug)) << what << ": debug layers";
}

HostOutputs every_output() {
    HostOutputs o;
    o.mean = o.variance = o.debug = true;
    return o;
}

class TileGatingTest : public GpuTest {};

TEST_F(TileGatingTest, EveryModeGivesTheSameOutput) {
    const Settings settings;
    ASSERT_EQ(settings.scale_selection, ScaleSelection::Risk);
    for (const WallScene& s : {sparse_frame(), dense_frame()}) {
        const int levels = plan_passes(settings, static_cast<float>(s.spp)).dispatched_levels;
        HostResult results[3];
        const TileGating modes[3] = {TileGating::Off, TileGating::On, TileGating::Auto};
        for (int m = 0; m < 3; ++m) {
            Reconstructor rec(ctx, kSize, kSize);
            EXPECT_EQ(rec.tile_gating(), TileGating::Auto) << "the default";
            rec.set_tile_gating(modes[m]);
            results[m] = rec.run(frame_of(s), settings, every_output());
            const int expected = modes[m] == TileGating::On ? levels : modes[m] == TileGating::Off ? 0 : s.spp >= 4 ? levels : 0;
            EXPECT_EQ(rec.tile_gated_levels(), expected) << "N = " << s.spp << ", mode " << m << " (Auto at first: from N = 4)";
        }
        expect_same(results[0], results[1], "Off against On");
        expect_same(results[0], results[2], "Off against Auto");
    }
}

// Auto decides each level from the listed tiles of the last frame that ran it (a level not run
// before: on from N = 4): after the dense frame its levels run without tile gating, after the
// sparse one with it; the outputs stay those of a reconstructor without tile gating.
TEST_F(TileGatingTest, AutoFollowsTheLastFrameAndKeepsTheOutput) {
    const Settings settings;
    const WallScene sparse = sparse_frame(), dense = dense_frame();
    HostResult fresh_sparse, fresh_dense;
    {
        Reconstructor rec(ctx, kSize, kSize);
        rec.set_tile_gating(TileGating::Off);
        fresh_sparse = rec.run(frame_of(sparse), settings, every_output());
        fresh_dense = rec.run(frame_of(dense), settings, every_output());
    }
    const int sparse_levels = plan_passes(settings, static_cast<float>(sparse.spp)).dispatched_levels;
    const int dense_levels = plan_passes(settings, static_cast<float>(dense.spp)).dispatched_levels;
    Reconstructor rec(ctx, kSize, kSize);
    const WallScene* order[] = {&sparse, &dense, &dense, &sparse, &dense};
    int gated[5] = {};
    for (int i = 0; i < 5; ++i) {
        const HostResult r = rec.run(frame_of(*order[i]), settings, every_output());
        gated[i] = rec.tile_gated_levels();
        expect_same(r, order[i] == &sparse ? fresh_sparse : fresh_dense, order[i] == &sparse ? "sparse" : "dense");
    }
    std::printf("levels with tile gating: sparse %d of %d, dense %d, dense %d, sparse %d, dense %d of %d\n", gated[0],
                sparse_levels, gated[1], gated[2], gated[3], gated[4], dense_levels);
    ASSERT_LT(sparse_levels, dense_levels);
    EXPECT_EQ(gated[0], sparse_levels) << "at first, N = 16: every level";
    EXPECT_EQ(gated[1], sparse_levels) << "after the sparse frame: its levels; the others as at first (N = 2: off)";
    EXPECT_LT(gated[2], dense_levels) << "after the dense frame: its dense levels without";
    EXPECT_LT(gated[3], sparse_levels) << "after the dense frame, whose first levels listed most tiles";
}

TEST_F(TileGatingTest, FixedScaleHasNoTileGating) {
    Settings settings;
    settings.scale_selection = ScaleSelection::Fixed;
    Reconstructor rec(ctx, kSize, kSize);
    rec.set_tile_gating(TileGating::On);
    (void)rec.run(frame_of(sparse_frame()), settings);
    EXPECT_EQ(rec.tile_gated_levels(), 0);
}

TEST_F(TileGatingTest, RejectsAnUnknownMode) {
    Reconstructor rec(ctx, kSize, kSize);
    try {
        rec.set_tile_gating(static_cast<TileGating>(7));
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
        EXPECT_NE(std::string(e.what()).find("TileGating"), std::string::npos) << e.what();
    }
    EXPECT_EQ(rec.tile_gating(), TileGating::Auto);
}

}  // namespace
}  // namespace bnr::test
