// Reconstructor::run's two ways of moving the host's pixels (HostTransfer): straight into mapped
// images on a device with unified memory (lavapipe here), or through staging buffers. Both give the
// same bits; a HostResult handed back to run() is reused.
#include <gtest/gtest.h>

#include <string>

#include "bnr/bnr.hpp"
#include "bnr/synthetic/scene.hpp"
#include "support/gpu_test.hpp"
#include "support/synthetic_frame.hpp"

namespace {

using bnr::test::GpuTest;

class HostTransfer : public GpuTest {};

bool is_lavapipe(const bnr::Context& ctx) { return ctx.device_name().find("llvmpipe") != std::string::npos; }

void expect_same(const bnr::HostResult& a, const bnr::HostResult& b) {
    EXPECT_EQ(a.color.data, b.color.data);
    EXPECT_EQ(a.mean.data, b.mean.data);
    EXPECT_EQ(a.variance.data, b.variance.data);
    EXPECT_EQ(a.debug.data, b.debug.data);
}

// An odd width, so that a mapped image's rows may be padded; 3-channel colours, a separate normal
// and depth and a per-pixel N, so that every way of packing an input is taken.
struct OddFrame {
    static constexpr int kWidth = 37;
    static constexpr int kHeight = 23;
    bnr::synthetic::Scene scene = bnr::test::small_scene(kWidth, kHeight, 3);
    bnr::ImageF mean3{kWidth, kHeight, 3}, second3{kWidth, kHeight, 3}, normal{kWidth, kHeight, 3}, depth{kWidth, kHeight, 1},
        spp{kWidth, kHeight, 1, 4.0f};
    bnr::HostFrame frame;
    OddFrame() {
        for (std::size_t i = 0; i < scene.mean.pixel_count(); ++i) {
            for (int c = 0; c < 3; ++c) {
                mean3.data[i * 3 + c] = scene.mean.data[i * 4 + c];
                second3.data[i * 3 + c] = scene.second_moment.data[i * 4 + c];
                normal.data[i * 3 + c] = scene.normal_depth.data[i * 4 + c];
            }
            depth.data[i] = scene.normal_depth.data[i * 4 + 3];
        }
        frame.mean = &mean3;
        frame.second_moment = &second3;
        frame.normal = &normal;
        frame.depth = &depth;
        frame.albedo = &scene.albedo;
        frame.spp_image = &spp;
    }
};

TEST_F(HostTransfer, MappedAndStagingGiveTheSameBits) {
    const OddFrame f;
    bnr::Reconstructor rec(ctx, OddFrame::kWidth, OddFrame::kHeight);
    const bnr::Settings s;
    EXPECT_FALSE(rec.run_used_mapped_images());  // nothing run yet
    EXPECT_EQ(rec.host_transfer(), bnr::HostTransfer::Automatic);
    const bnr::HostResult automatic = rec.run(f.frame, s);
    // lavapipe is a CPU device: Automatic writes and reads its images in place.
    if (is_lavapipe(*ctx)) {
        EXPECT_TRUE(rec.run_used_mapped_images());
    }
    EXPECT_GT(automatic.color.width, 0);

    rec.set_host_transfer(bnr::HostTransfer::Staging);
    EXPECT_EQ(rec.host_transfer(), bnr::HostTransfer::Staging);
    const bnr::HostResult staging = rec.run(f.frame, s);
    EXPECT_FALSE(rec.run_used_mapped_images());
    expect_same(automatic, staging);

    rec.set_host_transfer(bnr::HostTransfer::Automatic);  // and back: new mapped images again
    const bnr::HostResult again = rec.run(f.frame, s);
    if (is_lavapipe(*ctx)) {
        EXPECT_TRUE(rec.run_used_mapped_images());
    }
    expect_same(automatic, again);
}

TEST_F(HostTransfer, AResultHandedBackIsReused) {
    const bnr::synthetic::Scene sc = bnr::test::small_scene(40, 32);
    const bnr::HostFrame f = bnr::test::frame_of(sc);
    bnr::Reconstructor rec(ctx, 40, 32);
    const bnr::Settings s;
    const bnr::HostResult by_value = rec.run(f, s);

    bnr::HostResult reused;
    rec.run(f, s, {}, reused);
    expect_same(by_value, reused);
    const float* color_storage = reused.color.data.data();
    const float* debug_storage = reused.debug.data.data();
    rec.run(f, s, {}, reused);
    EXPECT_EQ(reused.color.data.data(), color_storage);  // the same allocation, overwritten
    EXPECT_EQ(reused.debug.data.data(), debug_storage);
    expect_same(by_value, reused);

    // An image of another shape is replaced; an output not asked for is emptied.
    reused.color = bnr::ImageF(7, 5, 4, -1.0f);
    bnr::HostOutputs color_only = bnr::HostOutputs::color_only();
    rec.run(f, s, color_only, reused);
    EXPECT_EQ(reused.color.width, 40);
    EXPECT_EQ(reused.color.height, 32);
    EXPECT_EQ(reused.color.data, by_value.color.data);
    EXPECT_TRUE(reused.mean.empty());
    EXPECT_TRUE(reused.variance.empty());
    EXPECT_TRUE(reused.debug.empty());
}

}  // namespace
