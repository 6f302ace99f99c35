// bnr_io: reading a frame from EXR files (bnr/io/frame.hpp), as `bnr reconstruct` does.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "bnr/error.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/io/frame.hpp"
#include "support/error_text.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace bnr;
using namespace bnr::io;

namespace {

constexpr int kW = 5, kH = 3;

// A fresh, empty folder per test.
struct TempDir : bnr::test::TempDir {
    TempDir() : bnr::test::TempDir("bnr_frame_") {}
};

// Plane values by channel name: f(pixel index).
using Planes = std::map<std::string, std::function<float(std::size_t)>>;

// Writes the planes to `path` with write_exr and reads the file back.
ExrImage write_and_read(const std::string& path, const Planes& planes) {
    ExrImage im;
    im.width = kW;
    im.height = kH;
    for (const auto& [name, f] : planes) {
        std::vector<float> plane(im.pixel_count());
        for (std::size_t i = 0; i < plane.size(); ++i) plane[i] = f(i);
        im.set(name, plane);
    }
    write_exr(path, im);
    return read_exr(path);
}

float mean_of(std::size_t i, int c) { return 1.0f + 0.1f * static_cast<float>(i) + static_cast<float>(c); }
float m2_of(std::size_t i, int c) { return 2.0f * mean_of(i, c) * mean_of(i, c); }

// The generic layout's colour channels (mean, m2) and, if `spp`, an spp channel.
Planes generic_frame(std::optional<float> spp) {
    Planes p;
    for (int c = 0; c < 3; ++c) {
        const std::string n(1, "RGB"[c]);
        p[n] = [c](std::size_t i) { return mean_of(i, c); };
        p["m2." + n] = [c](std::size_t i) { return m2_of(i, c); };
    }
    if (spp) p["spp"] = [s = *spp](std::size_t i) { return s + static_cast<float>(i); };
    return p;
}

Planes generic_gbuffer() {
    Planes p;
    p["normal.X"] = [](std::size_t) { return 0.0f; };
    p["normal.Y"] = [](std::size_t) { return 0.6f; };
    p["normal.Z"] = [](std::size_t) { return 0.8f; };
    p["depth"] = [](std::size_t i) { return 10.0f + static_cast<float>(i); };
    for (const char* n : {"albedo.R", "albedo.G", "albedo.B"}) p[n] = [](std::size_t) { return 0.5f; };
    return p;
}

std::vector<LayoutFile> files_of(const std::vector<std::pair<std::string, const ExrImage*>>& inputs,
                                 const std::vector<std::pair<std::string, const ExrImage*>>& gbuffers = {}) {
    std::vector<LayoutFile> files;
    for (const auto& [p, im] : inputs) files.push_back({p, FileKind::Input, im});
    for (const auto& [p, im] : gbuffers) files.push_back({p, FileKind::GBuffer, im});
    return files;
}

using bnr::test::contains;
using bnr::test::error_text;

}  // namespace

TEST(Frame, GenericLayoutWithGBufferFile) {
    TempDir dir;
    const ExrImage frame = write_and_read(dir.file("frame.exr"), generic_frame(2.0f));
    const ExrImage gb = write_and_read(dir.file("gbuffer.exr"), generic_gbuffer());
    const auto files = files_of({{dir.file("frame.exr"), &frame}}, {{dir.file("gbuffer.exr"), &gb}});
    std::vector<FrameMessage> seen;
    const FrameImages f = read_frame(files, {}, 0, [&](const FrameMessage& m) { seen.push_back(m); });

    EXPECT_EQ(f.width, kW);
    EXPECT_EQ(f.height, kH);
    ASSERT_EQ(f.mean.channels, 4);
    ASSERT_EQ(f.normal_depth.channels, 4);
    for (std::size_t i = 0; i < f.mean.pixel_count(); ++i) {
        for (int c = 0; c < 3; ++c) {
            EXPECT_FLOAT_EQ(f.mean.data[i * 4 + c], mean_of(i, c));
            EXPECT_FLOAT_EQ(f.second_moment.data[i * 4 + c], m2_of(i, c));
            EXPECT_FLOAT_EQ(f.albedo.data[i * 4 + c], 0.5f);
        }
        EXPECT_FLOAT_EQ(f.mean.data[i * 4 + 3], 1.0f);
        EXPECT_FLOAT_EQ(f.normal_depth.data[i * 4 + 0], 0.0f);
        EXPECT_FLOAT_EQ(f.normal_depth.data[i * 4 + 1], 0.6f);
        EXPECT_FLOAT_EQ(f.normal_depth.data[i * 4 + 2], 0.8f);
        EXPECT_FLOAT_EQ(f.normal_depth.data[i * 4 + 3], 10.0f + static_cast<float>(i));
        EXPECT_FLOAT_EQ(f.spp_image.data[i], 2.0f + static_cast<float>(i));
    }
    EXPECT_TRUE(f.position.empty());
    EXPECT_FALSE(f.emission_separate);
    EXPECT_FALSE(f.emission_converged);
    EXPECT_EQ(f.spp, 0.0f);

    EXPECT_TRUE(contains(f.channels_description, "mean      " + dir.file("frame.exr") + ": R, G, B (generic layout)\n"))
        << f.channels_description;
    EXPECT_TRUE(contains(f.channels_description, "normal    " + dir.file("gbuffer.exr") + ": normal.X"))
        << f.channels_description;
    EXPECT_TRUE(contains(f.channels_description, "spp       " + dir.file("frame.exr") + ": spp"))
        << f.channels_description;
    EXPECT_EQ(f.emission_summary, "none separated (the frame has no emission channels)");
    EXPECT_TRUE(f.semantics_summary.empty());
    EXPECT_TRUE(f.warnings().empty());
    // The messages, in order, also passed to the callback.
    ASSERT_EQ(f.messages.size(), 2u);
    EXPECT_EQ(f.messages[0].kind, FrameMessage::Kind::Info);
    EXPECT_EQ(f.messages[0].text, "channels:\n" + f.channels_description.substr(0, f.channels_description.size() - 1));
    EXPECT_EQ(f.messages[1].text, "emission: none separated (the frame has no emission channels)");
    ASSERT_EQ(seen.size(), 2u);
    EXPECT_EQ(seen[1].text, f.messages[1].text);

    const HostFrame h = f.host_frame();
    EXPECT_EQ(h.mean.data, f.mean.data.data());
    EXPECT_EQ(h.second_moment.data, f.second_moment.data.data());
    EXPECT_EQ(h.normal_depth.data, f.normal_depth.data.data());
    EXPECT_EQ(h.albedo.data, f.albedo.data.data());
    EXPECT_EQ(h.spp_image.data, f.spp_image.data.data());
    EXPECT_EQ(h.spp, 0.0f);
    EXPECT_EQ(h.position, nullptr);
    EXPECT_EQ(h.emission, nullptr);
    EXPECT_EQ(h.emission_second_moment, nullptr);
    EXPECT_EQ(h.converged_emission, nullptr);
    EXPECT_EQ(h.host_mean, nullptr);
}

TEST(Frame, SppGivenOrFromAChannel) {
    TempDir dir;
    const ExrImage gb = write_and_read(dir.file("gbuffer.exr"), generic_gbuffer());
    FrameReadOptions given;
    given.spp = 4.0f;

    // A channel and --spp: the channel is ignored, with a warning.
    const ExrImage with = write_and_read(dir.file("with.exr"), generic_frame(1.0f));
    const FrameImages a = read_frame(files_of({{"with.exr", &with}}, {{"gb.exr", &gb}}), given, 0);
    EXPECT_TRUE(a.spp_image.empty());
    EXPECT_EQ(a.spp, 4.0f);
    EXPECT_EQ(a.warnings(),
              std::vector<std::string>{"--spp 4 given: the per-pixel sample count channel 'spp' is ignored"});
    EXPECT_EQ(a.messages.front().kind, FrameMessage::Kind::Warning);  // before the channels block
    const HostFrame ha = a.host_frame();
    EXPECT_EQ(ha.spp_image, nullptr);
    EXPECT_EQ(ha.spp, 4.0f);
    EXPECT_EQ(ha.albedo.data, a.albedo.data.data());

    // No channel: --spp without a warning; without --spp the channel is required.
    const ExrImage without = write_and_read(dir.file("without.exr"), generic_frame(std::nullopt));
    const auto files = files_of({{"without.exr", &without}}, {{"gb.exr", &gb}});
    const FrameImages b = read_frame(files, given, 0);
    EXPECT_TRUE(b.warnings().empty());
    EXPECT_EQ(b.host_frame().spp, 4.0f);
    const std::string msg = error_text([&] { read_frame(files, {}, 0); }, ErrorCode::InvalidInput);
    EXPECT_TRUE(contains(msg, "missing channels for role spp")) << msg;
    EXPECT_TRUE(contains(msg, "--spp N")) << msg;

    // A channel with a count below 1.
    Planes low = generic_frame(1.0f);
    low["spp"] = [](std::size_t i) { return i == 7 ? 0.5f : 1.0f; };
    const ExrImage bad = write_and_read(dir.file("low.exr"), low);
    EXPECT_EQ(error_text([&] { read_frame(files_of({{"low.exr", &bad}}, {{"gb.exr", &gb}}), {}, 0); },
                         ErrorCode::InvalidInput),
              "spp: 1 pixel has a sample count below 1 (the first: pixel (x=2, y=1) = 0.5); every pixel needs "
              "N >= 1, or give one count for the frame with --spp N");

    FrameReadOptions zero;
    zero.spp = 0.0f;
    error_text([&] { read_frame(files, zero, 0); }, ErrorCode::InvalidArgument);
}

TEST(Frame, MissingRequiredRoleIsNamed) {
    TempDir dir;
    const ExrImage frame = write_and_read(dir.file("frame.exr"), generic_frame(1.0f));
    const std::string msg =
        error_text([&] { read_frame(files_of({{"frame.exr", &frame}}), {}, 0); }, ErrorCode::InvalidInput);
    EXPECT_TRUE(contains(msg, "missing channels for roles normal, depth")) << msg;
    EXPECT_TRUE(contains(msg, "normal (shading normal XYZ): looked for normal.X,normal.Y,normal.Z")) << msg;
    EXPECT_TRUE(contains(msg, "frame.exr has channels: B, G, R, m2.B, m2.G, m2.R, spp")) << msg;
}

TEST(Frame, MitsubaStockMomentLayoutIsSquaredOnly) {
    TempDir dir;
    // moment(aov(path)) with an emission AOV beside the path tracer: m2_<K>.<J> second moments.
    Planes p;
    for (int c = 0; c < 3; ++c) {
        const std::string n(1, "RGB"[c]);
        p[n] = [c](std::size_t i) { return mean_of(i, c); };
        p["nested.img." + n] = [c](std::size_t i) { return mean_of(i, c); };
        p["m2_nested.img." + n] = [c](std::size_t i) { return m2_of(i, c); };
        p["nested.emission." + n] = [c](std::size_t i) { return 0.25f * mean_of(i, c); };
        p["m2_nested.emission." + n] = [c](std::size_t i) { return 0.25f * m2_of(i, c); };
    }
    const ExrImage frame = write_and_read(dir.file("frame.exr"), p);
    const ExrImage gb = write_and_read(dir.file("gbuffer.exr"), generic_gbuffer());
    FrameReadOptions o;
    o.spp = 16.0f;
    const FrameImages f = read_frame(files_of({{"frame.exr", &frame}}, {{"gbuffer.exr", &gb}}), o, 2);
    EXPECT_TRUE(f.emission_separate);
    EXPECT_FALSE(f.emission_converged);
    EXPECT_EQ(f.emission_semantics, EmissionSemantics::SquaredOnly);
    EXPECT_TRUE(contains(f.semantics_summary, "squared (Mitsuba 3 moment layout")) << f.semantics_summary;
    EXPECT_EQ(f.emission_summary, "the frame's (frame.exr: nested.emission.*, frame.exr: m2_nested.emission.*) taken "
                                  "out before filtering; added back: the frame's own (no converged emission in a "
                                  "--gbuffer file)");
    EXPECT_FLOAT_EQ(f.mean.data[4 * 3 + 1], mean_of(3, 1));
    EXPECT_FLOAT_EQ(f.emission.data[4 * 3 + 1], 0.25f * mean_of(3, 1));
    EXPECT_FLOAT_EQ(f.emission_second_moment.data[4 * 3 + 2], 0.25f * m2_of(3, 2));
    ASSERT_GE(f.messages.size(), 3u);
    EXPECT_EQ(f.messages.back().kind, FrameMessage::Kind::Info);
    EXPECT_EQ(f.messages.back().text, "emission semantics: " + f.semantics_summary);

    const HostFrame h = f.host_frame();
    EXPECT_EQ(h.emission.data, f.emission.data.data());
    EXPECT_EQ(h.emission_second_moment.data, f.emission_second_moment.data.data());
    EXPECT_EQ(h.converged_emission, nullptr);
    EXPECT_EQ(h.spp_image, nullptr);
    EXPECT_EQ(h.spp, 16.0f);

    // What is asked for is kept.
    o.emission_semantics = EmissionSemantics::Exact;
    const FrameImages asked = read_frame(files_of({{"frame.exr", &frame}}, {{"gbuffer.exr", &gb}}), o, 2);
    EXPECT_EQ(asked.emission_semantics, EmissionSemantics::Exact);
}

TEST(Frame, EmissionWithoutSecondMomentIsAnError) {
    TempDir dir;
    Planes p = generic_frame(1.0f);
    for (const char* n : {"emission.R", "emission.G", "emission.B"}) p[n] = [](std::size_t) { return 0.1f; };
    const ExrImage frame = write_and_read(dir.file("frame.exr"), p);
    const ExrImage gb = write_and_read(dir.file("gbuffer.exr"), generic_gbuffer());
    const auto files = files_of({{"frame.exr", &frame}}, {{"gbuffer.exr", &gb}});
    const std::string msg = error_text([&] { read_frame(files, {}, 0); }, ErrorCode::InvalidInput);
    EXPECT_TRUE(contains(msg, "the frame's emission (frame.exr: emission.*) has no second moment")) << msg;
    // emission=none switches the separation off.
    FrameReadOptions off;
    off.overrides = {parse_channel_override("emission=none")};
    const FrameImages f = read_frame(files, off, 0);
    EXPECT_FALSE(f.emission_separate);
    EXPECT_EQ(f.emission_summary, "none separated (--channels emission=none)");
    EXPECT_EQ(f.host_frame().emission, nullptr);
}

TEST(Frame, NonFiniteAndSecondMomentChecks) {
    TempDir dir;
    Planes p = generic_frame(1.0f);
    p["G"] = [](std::size_t i) { return i == 6 ? std::numeric_limits<float>::infinity() : 1.0f; };
    p["m2.G"] = [](std::size_t) { return 1.0f; };
    const ExrImage frame = write_and_read(dir.file("frame.exr"), p);
    const ExrImage gb = write_and_read(dir.file("gbuffer.exr"), generic_gbuffer());
    const auto files = files_of({{"frame.exr", &frame}}, {{"gbuffer.exr", &gb}});
    std::vector<FrameMessage> seen;
    const std::string msg = error_text([&] { read_frame(files, {}, 0, [&](const FrameMessage& m) { seen.push_back(m); }); },
                                       ErrorCode::InvalidInput);
    EXPECT_EQ(msg, "1 pixel has NaN, Inf or huge (|x| > 1e19) values (the first: frame.exr, channel G at pixel (x=1, y=1) = inf); fix "
                   "the render, or pass --nonfinite repair to treat these pixels as holes");
    ASSERT_EQ(seen.size(), 2u);  // the messages before the error
    EXPECT_EQ(seen[1].text, "emission: none separated (the frame has no emission channels)");

    FrameReadOptions repair;
    repair.repair_nonfinite = true;
    const FrameImages f = read_frame(files, repair, 0);
    EXPECT_TRUE(std::isinf(f.mean.data[6 * 4 + 1]));
    EXPECT_EQ(f.warnings(), std::vector<std::string>{
                                "1 pixel has NaN, Inf or huge (|x| > 1e19) values (the first: frame.exr, channel G at pixel (x=1, y=1) "
                                "= inf); --nonfinite repair: they are treated as holes"});

    // M2 < M1^2 in G: a warning naming the first pixel and the share of the image.
    p["G"] = [](std::size_t i) { return i < 2 ? 2.0f : 1.0f; };
    const ExrImage low = write_and_read(dir.file("low.exr"), p);
    const FrameImages g = read_frame(files_of({{"low.exr", &low}}, {{"gbuffer.exr", &gb}}), {}, 0);
    ASSERT_EQ(g.warnings().size(), 1u);
    EXPECT_EQ(g.warnings()[0], "2 pixels have a second moment below the squared mean (the first: pixel (x=0, y=0) G: "
                               "M1 = 2, M2 = 1 < M1^2); their variance is clamped to 0. That is 13% of the image: is "
                               "the m2 channel really the mean of the squared samples (not a variance or a standard "
                               "deviation)?");
}
