// Reconstructor::run downloads the colour and only the results HostOutputs asks for; the colour does
// not depend on what else is asked, and 3- and 4-channel host images upload alike.
#include <gtest/gtest.h>

#include "bnr/bnr.hpp"
#include "bnr/synthetic/scene.hpp"
#include "support/gpu_test.hpp"

namespace {

using bnr::test::GpuTest;

class HostOutputs : public GpuTest {};

TEST_F(HostOutputs, ColorOnlyLeavesTheOthersEmptyAndTheColorAlike) {
    bnr::synthetic::SceneSpec spec;
    spec.width = 40;
    spec.height = 32;
    spec.spp = 4;
    const bnr::synthetic::Scene sc = bnr::synthetic::render(spec);
    bnr::HostFrame f;
    f.mean = &sc.mean;
    f.second_moment = &sc.second_moment;
    f.normal_depth = &sc.normal_depth;
    f.spp = 4.0f;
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

}  // namespace
