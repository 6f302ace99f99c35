// Reconstructor::run downloads the colour and only the results HostOutputs asks for; the colour does
// not depend on what else is asked, and 3- and 4-channel host images upload alike.
#include <gtest/gtest.h>

#include "bnr/bnr.hpp"
#include "bnr/reference.hpp"
#include "bnr/synthetic/scene.hpp"
#include "support/gpu_test.hpp"
#include "support/synthetic_frame.hpp"

namespace {

using bnr::test::GpuTest;

class HostOutputs : public GpuTest {};

using bnr::test::frame_of;

bnr::synthetic::Scene scene(int width, int height) { return bnr::test::small_scene(width, height); }

TEST_F(HostOutputs, ColorOnlyLeavesTheOthersEmptyAndTheColorAlike) {
    const bnr::synthetic::Scene sc = scene(40, 32);
    const bnr::HostFrame f = frame_of(sc);
    bnr::Reconstructor rec(ctx, 40, 32);
    const bnr::Settings s;
    const bnr::HostResult all = rec.run(f, s);
    EXPECT_EQ(all.mean.width, 40);
    EXPECT_EQ(all.variance.width, 40);
    EXPECT_EQ(all.debug.width, 40);
    const bnr::HostResult color = rec.run(f, s, bnr::HostOutputs::color_only());
    EXPECT_EQ(color.color.width, 40);
    EXPECT_EQ(color.color.channels, 4);
    EXPECT_EQ(color.mean.width, 0);
    EXPECT_EQ(color.variance.width, 0);
    EXPECT_EQ(color.debug.width, 0);
    EXPECT_EQ(color.color.data, all.color.data);
    bnr::HostOutputs only_debug = bnr::HostOutputs::color_only();
    only_debug.debug = true;
    const bnr::HostResult debug = rec.run(f, s, only_debug);
    EXPECT_EQ(debug.debug.data, all.debug.data);
    EXPECT_EQ(debug.mean.width, 0);

    // The same frame as 3-channel images (alpha 1 is added on upload) gives the same colour.
    bnr::ImageF m1(40, 32, 3), m2(40, 32, 3);
    for (std::size_t i = 0; i < m1.pixel_count(); ++i)
        for (int c = 0; c < 3; ++c) {
            m1.data[i * 3 + c] = sc.mean.data[i * 4 + c];
            m2.data[i * 3 + c] = sc.second_moment.data[i * 4 + c];
        }
    bnr::HostFrame f3 = f;
    f3.mean = &m1;
    f3.second_moment = &m2;
    bnr::ImageF m1a = sc.mean, m2a = sc.second_moment;  // and with alpha 1 in the 4-channel images
    for (std::size_t i = 0; i < m1a.pixel_count(); ++i) m1a.data[i * 4 + 3] = m2a.data[i * 4 + 3] = 1.0f;
    bnr::HostFrame f4 = f;
    f4.mean = &m1a;
    f4.second_moment = &m2a;
    EXPECT_EQ(rec.run(f3, s, bnr::HostOutputs::color_only()).color.data, rec.run(f4, s, bnr::HostOutputs::color_only()).color.data);
}

// HostFrame's images are views: rows with padding (row_stride), and the normal and the depth
// apart instead of normal_depth, upload to the same frame: the same colour on the GPU and in the
// CPU reference; wrong channel counts and both forms at once are refused by name.
TEST_F(HostOutputs, ViewsWithRowStrideAndNormalDepthApartGiveTheSameImage) {
    const bnr::synthetic::Scene sc = scene(37, 21);
    const bnr::HostFrame f = frame_of(sc);
    bnr::Reconstructor rec(ctx, 37, 21);
    const bnr::Settings s;
    const std::vector<float> want = rec.run(f, s, bnr::HostOutputs::color_only()).color.data;

    // The mean as 3 channels inside rows of 120 floats (111 used; the padding holds garbage).
    const std::size_t stride = 120;
    std::vector<float> padded(stride * 21, -1e30f);
    for (int y = 0; y < 21; ++y)
        for (int x = 0; x < 37; ++x)
            for (int c = 0; c < 3; ++c) padded[y * stride + x * 3 + c] = sc.mean.at(x, y, c);
    std::vector<float> normal(37 * 21 * 3), depth(37 * 21);
    for (int y = 0; y < 21; ++y)
        for (int x = 0; x < 37; ++x) {
            for (int c = 0; c < 3; ++c) normal[(y * 37 + x) * 3 + c] = sc.normal_depth.at(x, y, c);
            depth[y * 37 + x] = sc.normal_depth.at(x, y, 3);
        }
    bnr::HostFrame v = f;
    v.mean = bnr::ImageView(padded.data(), 37, 21, 3, stride);
    v.normal_depth = nullptr;
    v.normal = bnr::ImageView(normal.data(), 37, 21, 3);
    v.depth = bnr::ImageView(depth.data(), 37, 21, 1);
    EXPECT_EQ(rec.run(v, s, bnr::HostOutputs::color_only()).color.data, want);
    EXPECT_EQ(bnr::reference::reconstruct(v, s).color.data, bnr::reference::reconstruct(f, s).color.data);

    bnr::HostFrame both = v;
    both.normal_depth = &sc.normal_depth;
    EXPECT_THROW(
        {
            try {
                rec.run(both, s);
            } catch (const bnr::Error& e) {
                EXPECT_NE(std::string(e.what()).find("normal_depth, or normal and depth, not both"), std::string::npos) << e.what();
                throw;
            }
        },
        bnr::Error);
    bnr::HostFrame bad_depth = v;
    bad_depth.depth = bnr::ImageView(normal.data(), 37, 21, 3);
    EXPECT_THROW(
        {
            try {
                rec.run(bad_depth, s);
            } catch (const bnr::Error& e) {
                EXPECT_NE(std::string(e.what()).find("HostFrame::depth: 3 channels, expected 1"), std::string::npos) << e.what();
                throw;
            }
        },
        bnr::Error);
    bnr::HostFrame short_rows = v;
    short_rows.mean.row_stride = 30;  // less than 37 x 3 floats: rows would overlap
    EXPECT_THROW(rec.run(short_rows, s), bnr::Error);
}

}  // namespace
