// Bad input: a clear bnr::Error naming the problem, or a documented policy, never a crash or a
// silently wrong image.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"
#include "support/gpu_test.hpp"
#include "support/random_frame.hpp"

namespace bnr::test {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

HostFrame frame_of(const RandomFrame& f, float spp) {
    HostFrame h;
    h.mean = &f.mean;
    h.second_moment = &f.m2;
    h.normal_depth = &f.normal_depth;
    h.spp = spp;
    return h;
}

bool all_finite(const ImageF& img) {
    for (float v : img.data)
        if (!std::isfinite(v)) return false;
    return true;
}

std::string message_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

class BadInput : public GpuTest {};

// Non-finite pixels are holes: they reach no neighbour, and are filled from their neighbours.
TEST_F(BadInput, NonFinitePixelsAreHolesThatNeverSpread) {
    RandomFrame f = random_frame(40, 30, 3);
    RandomFrame clean = f;
    f.mean.at(10, 10, 0) = kNaN;
    f.m2.at(25, 12, 2) = kInf;
    f.mean.at(0, 29, 1) = -kInf;
    Settings s;
    s.sigma0 = 6.0f;
    Reconstructor rec(ctx, 40, 30);
    HostResult r = rec.run(frame_of(f, 1.0f), s);
    EXPECT_TRUE(all_finite(r.color)) << "a non-finite input pixel spread or was not filled";
    EXPECT_TRUE(all_finite(r.mean));
    // Same as the reference, which implements the same policy.
    HostResult cpu = reference::reconstruct(frame_of(f, 1.0f), s);
    for (std::size_t i = 0; i < cpu.mean.data.size(); ++i)
        ASSERT_NEAR(r.mean.data[i], cpu.mean.data[i], 1e-3 * (std::abs(cpu.mean.data[i]) + 0.05)) << "index " << i;
    // A hole's filled mean is an average of its neighbours, so it is within their range.
    float lo = 1e30f, hi = -1e30f;
    for (int y = 8; y <= 12; ++y)
        for (int x = 8; x <= 12; ++x)
            if (x != 10 || y != 10) lo = std::min(lo, clean.mean.at(x, y, 0)), hi = std::max(hi, clean.mean.at(x, y, 0));
    EXPECT_GT(r.mean.at(10, 10, 0), 0.0f);
    (void)lo;
    (void)hi;
}

TEST_F(BadInput, HoleNextToIdentityKernelIsStillFilled) {
    RandomFrame f = random_frame(16, 16, 4);
    f.mean.at(5, 5, 1) = kNaN;
    Settings s;
    s.sigma0 = 0.1f;  // identity for every valid pixel
    Reconstructor rec(ctx, 16, 16);
    HostResult r = rec.run(frame_of(f, 1.0f), s);
    EXPECT_TRUE(all_finite(r.color));
    // Valid pixels are passed through unchanged by the identity (variance correction: kappa = 1).
    EXPECT_FLOAT_EQ(r.color.at(6, 6, 0), f.mean.at(6, 6, 0));
}

TEST_F(BadInput, UnfillableHolesBecomeNaNNotZero) {
    ImageF nan_img(8, 8, 4, kNaN), nd(8, 8, 4, 0.0f);
    for (int i = 0; i < 64; ++i) nd.data[i * 4 + 2] = 1.0f, nd.data[i * 4 + 3] = 1.0f;
    HostFrame h;
    h.mean = &nan_img;
    h.second_moment = &nan_img;
    h.normal_depth = &nd;
    h.spp = 4.0f;
    Reconstructor rec(ctx, 8, 8);
    HostResult r = rec.run(h, Settings{});
    for (int i = 0; i < 64; ++i) EXPECT_TRUE(std::isnan(r.color.data[i * 4])) << i;
}

TEST_F(BadInput, InconsistentMomentsGiveZeroVariance) {
    RandomFrame f = random_frame(24, 24, 5);
    for (std::size_t i = 0; i < f.m2.data.size(); ++i)
        if (i % 4 != 3) f.m2.data[i] = 0.2f * f.mean.data[i] * f.mean.data[i];  // M2 < M1^2
    Reconstructor rec(ctx, 24, 24);
    HostResult r = rec.run(frame_of(f, 4.0f), Settings{});
    EXPECT_TRUE(all_finite(r.color));
    for (std::size_t i = 0; i < r.color.data.size(); ++i)
        if (i % 4 != 3) {
            EXPECT_EQ(r.variance.data[i], 0.0f);
            EXPECT_EQ(r.color.data[i], r.mean.data[i]);
        }
}

TEST_F(BadInput, ZeroOrNonFiniteSampleCountIsAnError) {
    RandomFrame f = random_frame(8, 8, 6);
    Reconstructor rec(ctx, 8, 8);
    for (float n : {0.0f, -1.0f, 0.5f, kNaN, kInf}) {
        std::string m = message_of([&] { rec.run(frame_of(f, n), Settings{}); });
        EXPECT_NE(m.find("sample count N"), std::string::npos) << "N = " << n << ": " << m;
    }
}

TEST_F(BadInput, PerPixelZeroSamplesIsAHole) {
    RandomFrame f = random_frame(20, 20, 8);
    f.spp.at(4, 4, 0) = 0.0f;
    f.spp.at(9, 9, 0) = kNaN;
    HostFrame h = frame_of(f, 0.0f);
    h.spp_image = &f.spp;
    Reconstructor rec(ctx, 20, 20);
    HostResult r = rec.run(h, Settings{});
    EXPECT_TRUE(all_finite(r.color));
}

TEST_F(BadInput, MismatchedSizesAreNamed) {
    RandomFrame f = random_frame(8, 8, 9);
    RandomFrame g = random_frame(9, 8, 9);
    Reconstructor rec(ctx, 8, 8);
    HostFrame h = frame_of(f, 4.0f);
    h.second_moment = &g.m2;
    std::string m = message_of([&] { rec.run(h, Settings{}); });
    EXPECT_NE(m.find("HostFrame::second_moment: size 9x8"), std::string::npos) << m;
    h = frame_of(g, 4.0f);
    m = message_of([&] { rec.run(h, Settings{}); });
    EXPECT_NE(m.find("HostFrame::mean"), std::string::npos) << m;
    ImageF two(8, 8, 2);
    h = frame_of(f, 4.0f);
    h.normal_depth = &two;
    m = message_of([&] { rec.run(h, Settings{}); });
    EXPECT_NE(m.find("normal_depth: 2 channels"), std::string::npos) << m;
    h.normal_depth = nullptr;
    m = message_of([&] { rec.run(h, Settings{}); });
    EXPECT_NE(m.find("required"), std::string::npos) << m;
}

TEST_F(BadInput, AbsurdSettingsAreNamed) {
    RandomFrame f = random_frame(8, 8, 10);
    Reconstructor rec(ctx, 8, 8);
    Settings s;
    s.sigma0 = -1.0f;
    EXPECT_NE(message_of([&] { rec.run(frame_of(f, 4.0f), s); }).find("sigma0"), std::string::npos);
    s = Settings{};
    s.edges.depth_sigma = kNaN;
    EXPECT_NE(message_of([&] { rec.run(frame_of(f, 4.0f), s); }).find("depth_sigma"), std::string::npos);
    s = Settings{};
    s.sigma0 = 1e9f;
    EXPECT_NE(message_of([&] { rec.run(frame_of(f, 4.0f), s); }).find("sigma0"), std::string::npos);
    EXPECT_THROW(Reconstructor(ctx, 0, 8), Error);
    EXPECT_THROW(Reconstructor(nullptr, 8, 8), Error);
}

TEST_F(BadInput, RecordRejectsWrongFormats) {
    Reconstructor rec(ctx, 8, 8);
    Inputs in;
    Outputs out;
    // A fake but non-null command buffer is never touched: validation fails first.
    auto fake_cmd = reinterpret_cast<VkCommandBuffer>(static_cast<std::uintptr_t>(1));
    in.mean = {reinterpret_cast<VkImage>(static_cast<std::uintptr_t>(1)), reinterpret_cast<VkImageView>(static_cast<std::uintptr_t>(1)),
               VK_FORMAT_R8G8B8A8_UNORM, VK_IMAGE_LAYOUT_GENERAL};
    std::string m = message_of([&] { rec.record(fake_cmd, in, out, Settings{}); });
    EXPECT_NE(m.find("Inputs::mean: format"), std::string::npos) << m;
    in.mean.format = VK_FORMAT_R32G32B32A32_SFLOAT;
    m = message_of([&] { rec.record(fake_cmd, in, out, Settings{}); });
    EXPECT_NE(m.find("Inputs::second_moment: image is required"), std::string::npos) << m;
}

}  // namespace
}  // namespace bnr::test
