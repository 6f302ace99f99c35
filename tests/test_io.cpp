// bnr_io: EXR reading/writing, channel layouts (generic, Mitsuba 3, overrides), PNG previews.
#include <gtest/gtest.h>

#include <cstdio>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfMultiPartOutputFile.h>
#include <ImfOutputFile.h>
#include <ImfOutputPart.h>
#include <ImfPartType.h>
#include <ImfTiledOutputFile.h>
#include <half.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "bnr/error.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/io/layout.hpp"
#include "bnr/io/png.hpp"
#include "support/error_text.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace bnr;
using namespace bnr::io;

namespace {

// A fresh, empty folder per test.
struct TempDir : bnr::test::TempDir {
    TempDir() : bnr::test::TempDir("bnr_io_") {}
};

// An image whose channels have the given names and distinct, recognisable values.
ExrImage named(int w, int h, const std::vector<std::string>& names) {
    ExrImage im;
    im.width = w;
    im.height = h;
    float k = 1.0f;
    for (const std::string& n : names) {
        std::vector<float> plane(im.pixel_count());
        for (std::size_t i = 0; i < plane.size(); ++i) plane[i] = k + 0.001f * static_cast<float>(i);
        im.set(n, plane);
        k += 1.0f;
    }
    return im;
}

std::vector<std::string> generic_names() {
    return {"R",        "G",        "B",        "m2.R",     "m2.G",     "m2.B",     "normal.X",
            "normal.Y", "normal.Z", "depth",    "albedo.R", "albedo.G", "albedo.B", "position.X",
            "position.Y", "position.Z", "spp"};
}

std::vector<std::string> names_of(const Layout& layout, Role role) {
    std::vector<std::string> n;
    for (const ChannelRef& c : layout.binding(role).channels) n.push_back(c.name);
    return n;
}

using bnr::test::contains;
using bnr::test::error_text;

// --- Mitsuba 3 channel names, exactly as Mitsuba 3.9.1 wrote them (hdrfilm, box filter, scalar_rgb and
// llvm_ad_rgb alike; film.bitmap().write(...)). ---

// moment(aov(path)) from a Python dict {'type':'moment','img':{'type':'aov','aovs':'','img':{'type':'path'}}}
const std::vector<std::string> kMitsubaMomentAovDict = {
    "R", "G", "B", "img.img.R", "img.img.G", "img.img.B", "img.img.A", "img.X", "img.Y", "img.Z",
    "m2_img.img.R", "m2_img.img.G", "m2_img.img.B", "m2_img.img.A", "m2_img.X", "m2_img.Y", "m2_img.Z"};
// the same loaded from XML with unnamed nested integrators
const std::vector<std::string> kMitsubaMomentAovXml = {
    "R", "G", "B", "_arg_0._arg_0.R", "_arg_0._arg_0.G", "_arg_0._arg_0.B", "_arg_0._arg_0.A", "_arg_0.X",
    "_arg_0.Y", "_arg_0.Z", "m2__arg_0._arg_0.R", "m2__arg_0._arg_0.G", "m2__arg_0._arg_0.B",
    "m2__arg_0._arg_0.A", "m2__arg_0.X", "m2__arg_0.Y", "m2__arg_0.Z"};
// aov(path) with aovs='nn:sh_normal,dd:depth,alb:albedo,pp:position' (dict key 'img' for the path)
const std::vector<std::string> kMitsubaAov = {"R",    "G",    "B",    "img.R", "img.G", "img.B",
                                              "img.A", "alb.R", "alb.G", "alb.B", "dd.T",  "nn.X",
                                              "nn.Y", "nn.Z", "pp.X", "pp.Y", "pp.Z"};
// moment(aov(path)) with aovs='nn:sh_normal,dd:depth' inside, from XML: one file with everything
const std::vector<std::string> kMitsubaMomentAovGbufferXml = {
    "R", "G", "B", "_arg_0._arg_0.R", "_arg_0._arg_0.G", "_arg_0._arg_0.B", "_arg_0._arg_0.A",
    "_arg_0.nn.X", "_arg_0.nn.Y", "_arg_0.nn.Z", "_arg_0.dd.T", "_arg_0.X", "_arg_0.Y", "_arg_0.Z",
    "m2__arg_0._arg_0.R", "m2__arg_0._arg_0.G", "m2__arg_0._arg_0.B", "m2__arg_0._arg_0.A",
    "m2__arg_0.nn.X", "m2__arg_0.nn.Y", "m2__arg_0.nn.Z", "m2__arg_0.dd.T", "m2__arg_0.X", "m2__arg_0.Y",
    "m2__arg_0.Z"};
// moment(path): XYZ moments only
const std::vector<std::string> kMitsubaMomentPath = {"R",        "G",        "B",        "img.X", "img.Y",
                                                     "img.Z",    "m2_img.X", "m2_img.Y", "m2_img.Z"};

}  // namespace

// --- EXR ---------------------------------------------------------------------------------------------

TEST(Exr, GenericRoundTrip) {
    TempDir dir;
    const ExrImage src = named(7, 5, generic_names());
    write_exr(dir.file("frame.exr"), src);
    const ExrImage back = read_exr(dir.file("frame.exr"));
    EXPECT_EQ(back.width, 7);
    EXPECT_EQ(back.height, 5);
    EXPECT_EQ(back.parts, 1);
    ASSERT_EQ(back.channel_names(), src.channel_names());
    for (const auto& [name, plane] : src.channels) EXPECT_EQ(back.channel(name), plane) << name;

    const ExrImage header = read_exr_header(dir.file("frame.exr"));
    EXPECT_EQ(header.width, 7);
    EXPECT_EQ(header.channel_names(), src.channel_names());

    const std::vector<LayoutFile> files = {{dir.file("frame.exr"), FileKind::Input, &back}};
    const Layout layout = resolve_layout(files);
    EXPECT_EQ(names_of(layout, Role::Mean), (std::vector<std::string>{"R", "G", "B"}));
    EXPECT_EQ(names_of(layout, Role::SecondMoment), (std::vector<std::string>{"m2.R", "m2.G", "m2.B"}));
    EXPECT_EQ(names_of(layout, Role::Normal), (std::vector<std::string>{"normal.X", "normal.Y", "normal.Z"}));
    EXPECT_EQ(names_of(layout, Role::Depth), (std::vector<std::string>{"depth"}));
    EXPECT_EQ(names_of(layout, Role::Albedo), (std::vector<std::string>{"albedo.R", "albedo.G", "albedo.B"}));
    EXPECT_EQ(names_of(layout, Role::Position),
              (std::vector<std::string>{"position.X", "position.Y", "position.Z"}));
    EXPECT_EQ(names_of(layout, Role::Spp), (std::vector<std::string>{"spp"}));
    EXPECT_FALSE(layout.has(Role::Emission));
    EXPECT_EQ(layout.binding(Role::Mean).source, "generic layout");

    const ImageF mean = gather(files, layout, Role::Mean, 4, 1.0f);
    ASSERT_EQ(mean.channels, 4);
    EXPECT_EQ(mean.at(3, 2, 0), back.channel("R")[2 * 7 + 3]);
    EXPECT_EQ(mean.at(3, 2, 2), back.channel("B")[2 * 7 + 3]);
    EXPECT_EQ(mean.at(3, 2, 3), 1.0f);
}

TEST(Exr, ChannelOrderDoesNotMatter) {
    // Channels are found by name: B,G,R stored "out of order" still map to mean R,G,B.
    ExrImage im = named(2, 2, {"B", "m2.B", "G", "depth", "m2.G", "normal.Z", "R", "normal.X", "m2.R", "normal.Y"});
    const std::vector<LayoutFile> files = {{"x.exr", FileKind::Input, &im}};
    const Layout layout = resolve_layout(files);
    const ImageF mean = gather(files, layout, Role::Mean, 3);
    EXPECT_EQ(mean.at(1, 1, 0), im.channel("R")[3]);
    EXPECT_EQ(mean.at(1, 1, 1), im.channel("G")[3]);
}

TEST(Exr, ReadsHalfTiledAndDataWindowOffset) {
    TempDir dir;
    const int w = 9, h = 6;
    // HALF scanline file with a data window that does not start at (0,0).
    {
        Imath::Box2i dw({3, 4}, {3 + w - 1, 4 + h - 1});
        Imf::Header header(Imath::Box2i({0, 0}, {20, 20}), dw);
        header.channels().insert("Y", Imf::Channel(Imf::HALF));
        std::vector<half> px(static_cast<std::size_t>(w) * h);
        for (std::size_t i = 0; i < px.size(); ++i) px[i] = half(0.25f * static_cast<float>(i % 7));
        Imf::FrameBuffer fb;
        fb.insert("Y", Imf::Slice::Make(Imf::HALF, px.data(), dw));
        Imf::OutputFile out(dir.file("half.exr").c_str(), header);
        out.setFrameBuffer(fb);
        out.writePixels(h);
    }
    const ExrImage a = read_exr(dir.file("half.exr"));
    EXPECT_EQ(a.width, w);
    EXPECT_EQ(a.height, h);
    EXPECT_EQ(a.data_origin_x, 3);
    EXPECT_EQ(a.data_origin_y, 4);
    EXPECT_FLOAT_EQ(a.channel("Y")[10], 0.25f * 3);

    // Tiled FLOAT + UINT file.
    {
        Imf::Header header(w, h);
        header.setTileDescription(Imf::TileDescription(4, 4, Imf::ONE_LEVEL));
        header.channels().insert("depth", Imf::Channel(Imf::FLOAT));
        header.channels().insert("spp", Imf::Channel(Imf::UINT));
        std::vector<float> d(static_cast<std::size_t>(w) * h);
        std::vector<unsigned> s(d.size());
        for (std::size_t i = 0; i < d.size(); ++i) {
            d[i] = 1.5f + static_cast<float>(i);
            s[i] = static_cast<unsigned>(i + 1);
        }
        Imf::FrameBuffer fb;
        fb.insert("depth", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(d.data()), 4, 4 * w));
        fb.insert("spp", Imf::Slice(Imf::UINT, reinterpret_cast<char*>(s.data()), 4, 4 * w));
        Imf::TiledOutputFile out(dir.file("tiled.exr").c_str(), header);
        out.setFrameBuffer(fb);
        out.writeTiles(0, out.numXTiles() - 1, 0, out.numYTiles() - 1);
    }
    const ExrImage t = read_exr(dir.file("tiled.exr"));
    EXPECT_EQ(t.width, w);
    EXPECT_FLOAT_EQ(t.channel("depth")[17], 18.5f);
    EXPECT_FLOAT_EQ(t.channel("spp")[17], 18.0f);
}

TEST(Exr, MultiPartReadsFirstPartAndSaysSo) {
    TempDir dir;
    const int w = 4, h = 3;
    std::vector<Imf::Header> headers(2, Imf::Header(w, h));
    headers[0].setName("beauty");
    headers[0].setType(Imf::SCANLINEIMAGE);
    headers[0].channels().insert("R", Imf::Channel(Imf::FLOAT));
    headers[1].setName("other");
    headers[1].setType(Imf::SCANLINEIMAGE);
    headers[1].channels().insert("Q", Imf::Channel(Imf::FLOAT));
    std::vector<float> px(static_cast<std::size_t>(w) * h, 2.0f);
    {
        Imf::MultiPartOutputFile out(dir.file("multi.exr").c_str(), headers.data(), 2);
        for (int p = 0; p < 2; ++p) {
            Imf::OutputPart part(out, p);
            Imf::FrameBuffer fb;
            fb.insert(p == 0 ? "R" : "Q", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(px.data()), 4, 4 * w));
            part.setFrameBuffer(fb);
            part.writePixels(h);
        }
    }
    const ExrImage im = read_exr(dir.file("multi.exr"));
    EXPECT_EQ(im.parts, 2);
    EXPECT_TRUE(im.has("R"));
    EXPECT_FALSE(im.has("Q"));
}

TEST(Exr, NonexistentFile) {
    const std::string msg = error_text([] { read_exr("/nonexistent/dir/frame.exr"); }, ErrorCode::IoError);
    EXPECT_TRUE(contains(msg, "/nonexistent/dir/frame.exr: ")) << msg;
    EXPECT_TRUE(contains(msg, "no such file")) << msg;
}

TEST(Exr, DirectoryEmptyAndNotExr) {
    TempDir dir;
    EXPECT_TRUE(contains(error_text([&] { read_exr(dir.file("")); }, ErrorCode::IoError), "directory"));
    { std::ofstream(dir.file("empty.exr")); }
    EXPECT_TRUE(contains(error_text([&] { read_exr(dir.file("empty.exr")); }, ErrorCode::IoError), "empty"));
    { std::ofstream(dir.file("text.exr")) << "hello, this is not an image"; }
    const std::string msg = error_text([&] { read_exr(dir.file("text.exr")); }, ErrorCode::IoError);
    EXPECT_TRUE(contains(msg, "text.exr: not an OpenEXR file")) << msg;
}

TEST(Exr, TruncatedFileIsAnIoErrorNotACrash) {
    TempDir dir;
    const std::string path = dir.file("frame.exr");
    write_exr(path, named(64, 48, generic_names()));
    std::vector<char> bytes;
    {
        std::ifstream in(path, std::ios::binary);
        bytes.assign(std::istreambuf_iterator<char>(in), {});
    }
    ASSERT_GT(bytes.size(), 1000u);
    std::vector<std::size_t> cuts = {1, 3, 4, 5, 8, 16, 100, 300};
    for (std::size_t k = 1; k < 40; ++k) cuts.push_back(bytes.size() * k / 40);
    cuts.push_back(bytes.size() - 1);
    for (std::size_t cut : cuts) {
        const std::string t = dir.file("cut.exr");
        {
            std::ofstream out(t, std::ios::binary | std::ios::trunc);
            out.write(bytes.data(), static_cast<std::streamsize>(cut));
        }
        try {
            read_exr(t);
            ADD_FAILURE() << "truncated at " << cut << " of " << bytes.size() << " bytes but read without error";
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::IoError) << e.what();
            EXPECT_EQ(std::string(e.what()).rfind(t + ": ", 0), 0u) << e.what();
        }
    }
}

TEST(Exr, CorruptBytesNeverCrash) {
    TempDir dir;
    const std::string path = dir.file("frame.exr");
    write_exr(path, named(32, 32, {"R", "G", "B", "depth"}));
    std::vector<char> bytes;
    {
        std::ifstream in(path, std::ios::binary);
        bytes.assign(std::istreambuf_iterator<char>(in), {});
    }
    std::mt19937 rng(12345);
    int errors = 0;
    for (int trial = 0; trial < 200; ++trial) {
        std::vector<char> bad = bytes;
        const int flips = 1 + trial % 8;
        for (int f = 0; f < flips; ++f)
            bad[rng() % bad.size()] = static_cast<char>(rng() & 0xff);
        const std::string t = dir.file("bad.exr");
        {
            std::ofstream out(t, std::ios::binary | std::ios::trunc);
            out.write(bad.data(), static_cast<std::streamsize>(bad.size()));
        }
        try {
            read_exr(t);  // may succeed (a flipped pixel value) but must not crash
        } catch (const Error&) {
            ++errors;
        }
    }
    EXPECT_GT(errors, 0);
}

TEST(Exr, AtomicWriteLeavesNoTemporaryFiles) {
    TempDir dir;
    write_exr(dir.file("a.exr"), named(4, 4, {"R", "G", "B"}));
    write_exr(dir.file("a.exr"), named(4, 4, {"R", "G", "B", "A"}));  // replaces
    write_png_preview(dir.file("a.png"), ImageF(4, 4, 3, 0.5f));
    EXPECT_EQ(dir.entries(), (std::vector<std::string>{"a.exr", "a.png"}));
    EXPECT_TRUE(read_exr(dir.file("a.exr")).has("A"));

    // A folder that does not exist: an IoError, and nothing written anywhere.
    const std::string msg =
        error_text([&] { write_exr(dir.file("missing/b.exr"), named(4, 4, {"R"})); }, ErrorCode::IoError);
    EXPECT_TRUE(contains(msg, "missing/b.exr")) << msg;
    // A directory as the destination.
    fs::create_directories(dir.file("sub"));
    error_text([&] { write_exr(dir.file("sub"), named(4, 4, {"R"})); }, ErrorCode::IoError);
    EXPECT_EQ(dir.entries(), (std::vector<std::string>{"a.exr", "a.png", "sub"}));
    EXPECT_TRUE(fs::is_empty(dir.file("sub")));
}

TEST(Exr, WriteRejectsBadPlanes) {
    ExrImage im = named(4, 4, {"R"});
    EXPECT_THROW(im.set("G", std::vector<float>(3)), Error);
    ExrImage empty;
    error_text([] { write_exr("/tmp/never.exr", ExrImage{}); }, ErrorCode::InvalidArgument);
    EXPECT_FALSE(fs::exists("/tmp/never.exr"));
}

TEST(Exr, SameFile) {
    TempDir dir;
    write_exr(dir.file("a.exr"), named(2, 2, {"R"}));
    EXPECT_TRUE(same_file(dir.file("a.exr"), dir.file("./a.exr")));
    EXPECT_TRUE(same_file(dir.file("a.exr"), dir.file("sub/../a.exr")) || !fs::exists(dir.file("sub")));
    fs::create_symlink(dir.file("a.exr"), dir.file("link.exr"));
    EXPECT_TRUE(same_file(dir.file("a.exr"), dir.file("link.exr")));
    EXPECT_FALSE(same_file(dir.file("a.exr"), dir.file("b.exr")));
    EXPECT_TRUE(same_file(dir.file("new.exr"), dir.file("./new.exr")));
}

// --- layouts -------------------------------------------------------------------------------------------

TEST(Layout, MitsubaMomentAovDict) {
    const ExrImage frame = named(4, 4, kMitsubaMomentAovDict);
    const ExrImage gb = named(4, 4, kMitsubaAov);
    const std::vector<LayoutFile> files = {{"frame.exr", FileKind::Input, &frame},
                                           {"gbuffer.exr", FileKind::GBuffer, &gb}};
    const Layout layout = resolve_layout(files);
    EXPECT_EQ(names_of(layout, Role::SecondMoment),
              (std::vector<std::string>{"m2_img.img.R", "m2_img.img.G", "m2_img.img.B"}));
    EXPECT_EQ(names_of(layout, Role::Mean), (std::vector<std::string>{"img.img.R", "img.img.G", "img.img.B"}));
    EXPECT_EQ(layout.binding(Role::Mean).channels[0].file, 0u);
    EXPECT_EQ(names_of(layout, Role::Normal), (std::vector<std::string>{"nn.X", "nn.Y", "nn.Z"}));
    EXPECT_EQ(layout.binding(Role::Normal).channels[0].file, 1u);
    EXPECT_EQ(names_of(layout, Role::Depth), (std::vector<std::string>{"dd.T"}));
    EXPECT_EQ(names_of(layout, Role::Albedo), (std::vector<std::string>{"alb.R", "alb.G", "alb.B"}));
    EXPECT_EQ(names_of(layout, Role::Position), (std::vector<std::string>{"pp.X", "pp.Y", "pp.Z"}));
    EXPECT_FALSE(layout.has(Role::Spp));
    EXPECT_EQ(layout.binding(Role::SecondMoment).source, "Mitsuba 3 moment");
    // With positions the ray distance is the right scale for the plane term: no note.
    bool ray_note = false;
    for (const std::string& n : layout.notes) ray_note = ray_note || contains(n, "distance along the camera ray");
    EXPECT_FALSE(ray_note);
    // Without positions the depth fit assumes planar depth: the note says what it got.
    LayoutOptions without;
    without.overrides = {parse_channel_override("position=none")};
    const Layout no_position = resolve_layout(files, without);
    ray_note = false;
    for (const std::string& n : no_position.notes) ray_note = ray_note || contains(n, "distance along the camera ray");
    EXPECT_TRUE(ray_note);
}

TEST(Layout, MitsubaMomentAovXmlNames) {
    const ExrImage frame = named(4, 4, kMitsubaMomentAovXml);
    const ExrImage gb = named(4, 4, kMitsubaAov);
    const std::vector<LayoutFile> files = {{"frame.exr", FileKind::Input, &frame},
                                           {"gbuffer.exr", FileKind::GBuffer, &gb}};
    const Layout layout = resolve_layout(files);
    EXPECT_EQ(names_of(layout, Role::SecondMoment),
              (std::vector<std::string>{"m2__arg_0._arg_0.R", "m2__arg_0._arg_0.G", "m2__arg_0._arg_0.B"}));
    EXPECT_EQ(names_of(layout, Role::Mean),
              (std::vector<std::string>{"_arg_0._arg_0.R", "_arg_0._arg_0.G", "_arg_0._arg_0.B"}));
}

TEST(Layout, MitsubaEverythingInOneMomentFile) {
    const ExrImage frame = named(4, 4, kMitsubaMomentAovGbufferXml);
    const std::vector<LayoutFile> files = {{"frame.exr", FileKind::Input, &frame}};
    const Layout layout = resolve_layout(files);
    EXPECT_EQ(names_of(layout, Role::SecondMoment),
              (std::vector<std::string>{"m2__arg_0._arg_0.R", "m2__arg_0._arg_0.G", "m2__arg_0._arg_0.B"}));
    EXPECT_EQ(names_of(layout, Role::Normal),
              (std::vector<std::string>{"_arg_0.nn.X", "_arg_0.nn.Y", "_arg_0.nn.Z"}));
    EXPECT_EQ(names_of(layout, Role::Depth), (std::vector<std::string>{"_arg_0.dd.T"}));
}

TEST(Layout, MitsubaXyzMomentsOnlyExplainsTheFix) {
    const ExrImage frame = named(4, 4, kMitsubaMomentPath);
    const ExrImage gb = named(4, 4, kMitsubaAov);
    const std::vector<LayoutFile> files = {{"frame.exr", FileKind::Input, &frame},
                                           {"gbuffer.exr", FileKind::GBuffer, &gb}};
    const std::string msg = error_text([&] { resolve_layout(files); }, ErrorCode::InvalidInput);
    EXPECT_TRUE(contains(msg, "m2 (second moment RGB")) << msg;
    EXPECT_TRUE(contains(msg, "m2_img.X/Y/Z")) << msg;
    EXPECT_TRUE(contains(msg, "squares XYZ")) << msg;
    EXPECT_TRUE(contains(msg, "moment(aov(path))")) << msg;
}

TEST(Layout, XyzColourIsNotDepth) {
    // The Z of an XYZ triple is not taken for depth.
    const ExrImage frame = named(4, 4, {"R", "G", "B", "m2.R", "m2.G", "m2.B", "normal.X", "normal.Y",
                                        "normal.Z", "X", "Y", "Z"});
    const std::vector<LayoutFile> files = {{"frame.exr", FileKind::Input, &frame}};
    const std::string msg = error_text([&] { resolve_layout(files); }, ErrorCode::InvalidInput);
    EXPECT_TRUE(contains(msg, "depth")) << msg;
}

TEST(Layout, Overrides) {
    const ExrImage frame = named(4, 4, {"R", "G", "B", "m2_image.R", "m2_image.G", "m2_image.B", "nrm.x",
                                        "nrm.y", "nrm.z", "dd.Y", "alb.R", "alb.G", "alb.B"});
    const std::vector<LayoutFile> files = {{"frame.exr", FileKind::Input, &frame}};
    LayoutOptions opt;
    opt.overrides = {parse_channel_override("m2=m2_image.R,m2_image.G,m2_image.B"),
                     parse_channel_override("depth=dd.Y"), parse_channel_override("normal=nrm"),
                     parse_channel_override("albedo=none")};
    const Layout layout = resolve_layout(files, opt);
    EXPECT_EQ(names_of(layout, Role::SecondMoment),
              (std::vector<std::string>{"m2_image.R", "m2_image.G", "m2_image.B"}));
    EXPECT_EQ(names_of(layout, Role::Depth), (std::vector<std::string>{"dd.Y"}));
    EXPECT_EQ(names_of(layout, Role::Normal), (std::vector<std::string>{"nrm.x", "nrm.y", "nrm.z"}));
    EXPECT_EQ(layout.binding(Role::Depth).source, "--channels");
    EXPECT_FALSE(layout.has(Role::Albedo));

    // Bad overrides.
    EXPECT_TRUE(contains(error_text([] { parse_channel_override("colour=R,G,B"); }, ErrorCode::InvalidArgument),
                         "unknown role 'colour'"));
    EXPECT_TRUE(contains(error_text([] { parse_channel_override("m2"); }, ErrorCode::InvalidArgument),
                         "ROLE=NAME"));
    EXPECT_TRUE(contains(error_text([] { parse_channel_override("m2=a,b"); }, ErrorCode::InvalidArgument),
                         "2 given"));
    LayoutOptions bad;
    bad.overrides = {parse_channel_override("depth=nope.Z")};
    const std::string msg = error_text([&] { resolve_layout(files, bad); }, ErrorCode::InvalidInput);
    EXPECT_TRUE(contains(msg, "no channel 'nope.Z'")) << msg;
    EXPECT_TRUE(contains(msg, "frame.exr has channels: ")) << msg;
    LayoutOptions off;
    off.overrides = {parse_channel_override("normal=none"), parse_channel_override("m2=m2_image")};
    EXPECT_TRUE(contains(error_text([&] { resolve_layout(files, off); }, ErrorCode::InvalidInput), "is required"));
}

TEST(Layout, MissingChannelErrorListsRoleNamesAndChannels) {
    const ExrImage frame = named(4, 4, {"R", "G", "B", "m2.R", "m2.G", "m2.B", "depth", "foo"});
    const std::vector<LayoutFile> files = {{"frame.exr", FileKind::Input, &frame}};
    LayoutOptions opt;
    opt.required = {Role::Mean, Role::SecondMoment, Role::Normal, Role::Depth, Role::Spp};
    const std::string msg = error_text([&] { resolve_layout(files, opt); }, ErrorCode::InvalidInput);
    EXPECT_TRUE(contains(msg, "missing channels for roles normal, spp")) << msg;
    EXPECT_TRUE(contains(msg, "normal (shading normal XYZ): looked for normal.X,normal.Y,normal.Z")) << msg;
    EXPECT_TRUE(contains(msg, "sh_normal")) << msg;
    EXPECT_TRUE(contains(msg, "--spp N")) << msg;
    EXPECT_TRUE(contains(msg, "frame.exr has channels: B, G, R, depth, foo, m2.B, m2.G, m2.R")) << msg;
    EXPECT_TRUE(contains(msg, "--channels ROLE=NAME")) << msg;
}

TEST(Layout, SizeMismatchNamesBothFiles) {
    const ExrImage a = named(64, 48, {"R", "G", "B", "m2.R", "m2.G", "m2.B"});
    const ExrImage b = named(32, 48, {"normal.X", "normal.Y", "normal.Z", "depth"});
    const std::vector<LayoutFile> files = {{"frame.exr", FileKind::Input, &a}, {"gbuffer.exr", FileKind::GBuffer, &b}};
    const std::string msg = error_text([&] { resolve_layout(files); }, ErrorCode::InvalidInput);
    EXPECT_TRUE(contains(msg, "frame.exr is 64 x 48")) << msg;
    EXPECT_TRUE(contains(msg, "gbuffer.exr is 32 x 48")) << msg;
}

TEST(Layout, GBufferFilesFirstForGBufferRoles) {
    // Both files have a depth; the G-buffer file's wins for depth, the input's for the mean.
    const ExrImage a = named(4, 4, {"R", "G", "B", "m2.R", "m2.G", "m2.B", "depth", "normal.X", "normal.Y", "normal.Z"});
    const ExrImage b = named(4, 4, {"R", "G", "B", "depth", "normal.X", "normal.Y", "normal.Z"});
    const std::vector<LayoutFile> files = {{"a.exr", FileKind::Input, &a}, {"b.exr", FileKind::GBuffer, &b}};
    const Layout layout = resolve_layout(files);
    EXPECT_EQ(layout.binding(Role::Depth).channels[0].file, 1u);
    EXPECT_EQ(layout.binding(Role::Mean).channels[0].file, 0u);
    EXPECT_FALSE(layout.describe(files).empty());
}

TEST(Layout, EmissionRolesByKindOfFile) {
    // The frame's emission and its second moment come from the input file, the converged emission
    // from the G-buffer file, although both files name it emission.R/G/B.
    const ExrImage frame = named(4, 4, {"R", "G", "B", "m2.R", "m2.G", "m2.B", "emission.R", "emission.G", "emission.B",
                                        "m2.emission.R", "m2.emission.G", "m2.emission.B"});
    const ExrImage gb = named(4, 4, {"normal.X", "normal.Y", "normal.Z", "depth", "emission.R", "emission.G", "emission.B"});
    const std::vector<LayoutFile> files = {{"frame.exr", FileKind::Input, &frame}, {"gbuffer.exr", FileKind::GBuffer, &gb}};
    const Layout layout = resolve_layout(files);
    const std::vector<std::string> rgb = {"emission.R", "emission.G", "emission.B"};
    EXPECT_EQ(names_of(layout, Role::Emission), rgb);
    EXPECT_EQ(layout.binding(Role::Emission).channels[0].file, 0u);
    EXPECT_EQ(names_of(layout, Role::EmissionSecondMoment),
              (std::vector<std::string>{"m2.emission.R", "m2.emission.G", "m2.emission.B"}));
    EXPECT_EQ(layout.binding(Role::EmissionSecondMoment).source, "generic layout");
    EXPECT_EQ(names_of(layout, Role::ConvergedEmission), rgb);
    EXPECT_EQ(layout.binding(Role::ConvergedEmission).channels[0].file, 1u);
    EXPECT_EQ(names_of(layout, Role::SecondMoment), (std::vector<std::string>{"m2.R", "m2.G", "m2.B"}));
    EXPECT_TRUE(contains(layout.describe(files), "converged_emission"));

    // Emission only in the G-buffer: it is the converged one, never the frame's.
    const ExrImage plain = named(4, 4, {"R", "G", "B", "m2.R", "m2.G", "m2.B"});
    const std::vector<LayoutFile> only_gb = {{"frame.exr", FileKind::Input, &plain}, {"gbuffer.exr", FileKind::GBuffer, &gb}};
    const Layout l2 = resolve_layout(only_gb);
    EXPECT_FALSE(l2.has(Role::Emission));
    EXPECT_FALSE(l2.has(Role::EmissionSecondMoment));
    EXPECT_TRUE(l2.has(Role::ConvergedEmission));

    // One file with everything: its emission is the frame's; nothing is converged.
    const std::vector<LayoutFile> one = {{"frame.exr", FileKind::Input, &frame}};
    LayoutOptions lo;
    lo.required = {Role::Mean, Role::SecondMoment};
    const Layout l3 = resolve_layout(one, lo);
    EXPECT_TRUE(l3.has(Role::Emission));
    EXPECT_FALSE(l3.has(Role::ConvergedEmission));

    // Mitsuba 3's moment integrator over an AOV named "emission": m2_ before the emission's names.
    const ExrImage mitsuba = named(4, 4, {"R", "G", "B", "img.img.R", "img.img.G", "img.img.B", "m2_img.img.R",
                                          "m2_img.img.G", "m2_img.img.B", "img.emission.R", "img.emission.G",
                                          "img.emission.B", "m2_img.emission.R", "m2_img.emission.G", "m2_img.emission.B"});
    const std::vector<LayoutFile> m = {{"frame.exr", FileKind::Input, &mitsuba}};
    const Layout l4 = resolve_layout(m, lo);
    EXPECT_EQ(names_of(l4, Role::SecondMoment), (std::vector<std::string>{"m2_img.img.R", "m2_img.img.G", "m2_img.img.B"}));
    EXPECT_EQ(names_of(l4, Role::Emission), (std::vector<std::string>{"img.emission.R", "img.emission.G", "img.emission.B"}));
    EXPECT_EQ(names_of(l4, Role::EmissionSecondMoment),
              (std::vector<std::string>{"m2_img.emission.R", "m2_img.emission.G", "m2_img.emission.B"}));
    EXPECT_EQ(l4.binding(Role::EmissionSecondMoment).source, "Mitsuba 3 moment");

    // m2.emission.R/G/B is never taken for the emission itself (emission.B missing here).
    const ExrImage rg = named(4, 4, {"R", "G", "B", "m2.R", "m2.G", "m2.B", "emission.R", "emission.G", "m2.emission.R",
                                     "m2.emission.G", "m2.emission.B"});
    const std::vector<LayoutFile> rg_files = {{"frame.exr", FileKind::Input, &rg}};
    const Layout l5 = resolve_layout(rg_files, lo);
    EXPECT_FALSE(l5.has(Role::Emission));
    EXPECT_TRUE(l5.has(Role::EmissionSecondMoment));

    // Overrides and role names.
    EXPECT_EQ(role_from_name("m2_emission"), Role::EmissionSecondMoment);
    EXPECT_EQ(role_from_name("emission_second_moment"), Role::EmissionSecondMoment);
    EXPECT_EQ(role_from_name("converged_emission"), Role::ConvergedEmission);
    LayoutOptions off = lo;
    off.overrides = {parse_channel_override("emission=none")};
    EXPECT_FALSE(resolve_layout(one, off).has(Role::Emission));
}

TEST(Layout, ScanNonFinite) {
    ExrImage im = named(6, 4, {"R", "G", "B", "m2.R", "m2.G", "m2.B", "normal.X", "normal.Y", "normal.Z", "depth", "unused"});
    auto& m2g = im.channels["m2.G"];
    m2g[2 * 6 + 3] = std::numeric_limits<float>::quiet_NaN();
    im.channels["depth"][3 * 6 + 5] = std::numeric_limits<float>::infinity();
    im.channels["depth"][2 * 6 + 3] = std::numeric_limits<float>::infinity();  // same pixel as the NaN
    im.channels["unused"][0] = std::numeric_limits<float>::quiet_NaN();        // not a used channel
    const std::vector<LayoutFile> files = {{"f.exr", FileKind::Input, &im}};
    const Layout layout = resolve_layout(files);
    const NonFiniteReport r = scan_nonfinite(files, layout);
    EXPECT_EQ(r.pixels, 2u);
    EXPECT_EQ(r.x, 3);
    EXPECT_EQ(r.y, 2);
    EXPECT_EQ(r.file, "f.exr");
    EXPECT_EQ(r.channel, "m2.G");
}

// --- PNG ------------------------------------------------------------------------------------------------

TEST(Png, SrgbEncoding) {
    EXPECT_EQ(to_srgb8(0.0f), 0);
    EXPECT_EQ(to_srgb8(-3.0f), 0);
    EXPECT_EQ(to_srgb8(1.0f), 255);
    EXPECT_EQ(to_srgb8(7.0f), 255);
    EXPECT_EQ(to_srgb8(0.5f), 188);  // 1.055 * 0.5^(1/2.4) - 0.055 = 0.7354
    EXPECT_EQ(to_srgb8(0.002f), 7);  // linear segment: 12.92 * 0.002 * 255 = 6.6
    EXPECT_EQ(to_srgb8(std::numeric_limits<float>::quiet_NaN()), 0);
    EXPECT_EQ(to_srgb8(std::numeric_limits<float>::infinity()), 255);

    ImageF im(2, 1, 4, 0.25f);
    const auto px = tonemap_srgb8(im, 1.0f);  // 0.25 * 2 = 0.5
    ASSERT_EQ(px.size(), 6u);
    EXPECT_EQ(px[0], 188);
    EXPECT_THROW(tonemap_srgb8(im, std::numeric_limits<float>::quiet_NaN()), Error);
}

TEST(Png, WritesAPngFile) {
    TempDir dir;
    write_png_preview(dir.file("p.png"), ImageF(5, 3, 4, 0.5f));
    std::ifstream in(dir.file("p.png"), std::ios::binary);
    char sig[8] = {};
    in.read(sig, 8);
    EXPECT_EQ(std::string(sig + 1, 3), "PNG");
    EXPECT_EQ(dir.entries(), (std::vector<std::string>{"p.png"}));
    error_text([&] { write_png_preview(dir.file("nope/p.png"), ImageF(5, 3, 4, 0.5f)); }, ErrorCode::IoError);
}

// --- helper for the CLI tests (tests/cli_tests.cmake) ---------------------------------------------------
// With BNR_NONFINITE_IN / BNR_NONFINITE_OUT set, writes a copy of an EXR with m2.G = NaN at pixel
// (5, 3) and R = +Inf at pixel (10, 7); skipped otherwise.
TEST(CliFixture, WriteNonFiniteCopy) {
    const char* in = std::getenv("BNR_NONFINITE_IN");
    const char* out = std::getenv("BNR_NONFINITE_OUT");
    if (!in || !out) GTEST_SKIP() << "only used by the CLI tests";
    ExrImage im = read_exr(in);
    ASSERT_TRUE(im.has("m2.G") && im.has("R"));
    ASSERT_GT(im.width, 10);
    ASSERT_GT(im.height, 7);
    im.channels["m2.G"][3 * static_cast<std::size_t>(im.width) + 5] = std::numeric_limits<float>::quiet_NaN();
    im.channels["R"][7 * static_cast<std::size_t>(im.width) + 10] = std::numeric_limits<float>::infinity();
    write_exr(out, im);
}

// With BNR_EMISSION_FRAME_IN, BNR_EMISSION_GBUFFER_IN and BNR_EMISSION_OUT (a folder) set, writes
// copies of a frame and a G-buffer with an "emitter" (pixels 20..29 in x and y, 80% of their M1 and
// M2 emitted): frame_emission.exr (emission.R/G/B, m2.emission.R/G/B), frame_emission_no_m2.exr
// (no second moment), frame_emission_rg.exr (emission.R/G only), gbuffer_emission.exr (the
// converged emission: the emitted share of the reference). Skipped otherwise.
TEST(CliFixture, WriteEmissionCopies) {
    const char* frame_in = std::getenv("BNR_EMISSION_FRAME_IN");
    const char* gbuffer_in = std::getenv("BNR_EMISSION_GBUFFER_IN");
    const char* out = std::getenv("BNR_EMISSION_OUT");
    if (!frame_in || !gbuffer_in || !out) GTEST_SKIP() << "only used by the CLI tests";
    const ExrImage frame = read_exr(frame_in);
    ExrImage gbuffer = read_exr(gbuffer_in);
    ASSERT_GT(frame.width, 30);
    ASSERT_GT(frame.height, 30);
    ExrImage with = frame;
    const char* rgb[3] = {"R", "G", "B"};
    for (int c = 0; c < 3; ++c) {
        std::vector<float> e(frame.pixel_count(), 0.0f), e2(frame.pixel_count(), 0.0f), conv(frame.pixel_count(), 0.0f);
        const std::vector<float>& m1 = frame.channel(rgb[c]);
        const std::vector<float>& m2 = frame.channel(std::string("m2.") + rgb[c]);
        for (int y = 20; y < 30; ++y)
            for (int x = 20; x < 30; ++x) {
                const std::size_t i = static_cast<std::size_t>(y) * frame.width + x;
                e[i] = 0.8f * m1[i];
                e2[i] = 0.8f * m2[i];
                conv[i] = 0.8f * m1[i];
            }
        with.set(std::string("emission.") + rgb[c], e);
        with.set(std::string("m2.emission.") + rgb[c], e2);
        gbuffer.set(std::string("emission.") + rgb[c], conv);
    }
    const std::string dir = out;
    write_exr(dir + "/frame_emission.exr", with);
    write_exr(dir + "/gbuffer_emission.exr", gbuffer);
    ExrImage no_m2 = with;
    for (const char* c : rgb) no_m2.channels.erase(std::string("m2.emission.") + c);
    write_exr(dir + "/frame_emission_no_m2.exr", no_m2);
    ExrImage rg = with;
    rg.channels.erase("emission.B");
    write_exr(dir + "/frame_emission_rg.exr", rg);
}

namespace {
// A frame whose mean radiance is 2 everywhere and whose emission is `e` (one pixel `e_at_3` instead).
ExrImage emission_frame(const std::vector<std::string>& names, float e, float e_at_3) {
    ExrImage im;
    im.width = 4;
    im.height = 1;
    for (const std::string& n : names) {
        const bool emission = n.find("emission") != std::string::npos && n.rfind("m2", 0) != 0;
        std::vector<float> plane(4, emission ? e : 2.0f);
        if (emission) plane[3] = e_at_3;
        im.set(n, plane);
    }
    return im;
}
}  // namespace

TEST(Layout, EmissionSemanticsFromTheLayoutAndThePixels) {
    const ExrImage gb = named(4, 1, {"normal.X", "normal.Y", "normal.Z", "depth"});
    const std::vector<std::string> generic = {"R", "G", "B", "m2.R", "m2.G", "m2.B", "emission.R", "emission.G", "emission.B",
                                              "m2.emission.R", "m2.emission.G", "m2.emission.B"};
    const std::vector<std::string> mitsuba = {"R", "G", "B", "nested.img.R", "nested.img.G", "nested.img.B",
                                              "m2_nested.img.R", "m2_nested.img.G", "m2_nested.img.B",
                                              "nested.emission.R", "nested.emission.G", "nested.emission.B",
                                              "m2_nested.emission.R", "m2_nested.emission.G", "m2_nested.emission.B"};
    auto choose = [&](const ExrImage& frame, std::optional<EmissionSemantics> requested) {
        std::vector<LayoutFile> files = {{"frame.exr", FileKind::Input, &frame}, {"gb.exr", FileKind::GBuffer, &gb}};
        return choose_emission_semantics(files, resolve_layout(files), requested);
    };
    const ExrImage generic_ok = emission_frame(generic, 1.0f, 2.0f);  // e <= M1 everywhere (equal at pixel 3)
    EXPECT_EQ(choose(generic_ok, std::nullopt).semantics, EmissionSemantics::Exact);
    const EmissionSemanticsChoice stock = choose(emission_frame(mitsuba, 1.0f, 2.0f), std::nullopt);
    EXPECT_EQ(stock.semantics, EmissionSemantics::SquaredOnly);
    EXPECT_NE(stock.reason.find("Mitsuba 3 moment"), std::string::npos) << stock.reason;
    // One pixel whose emission exceeds its radiance: not the samples' own emission.
    const EmissionSemanticsChoice independent = choose(emission_frame(mitsuba, 1.0f, 2.5f), std::nullopt);
    EXPECT_EQ(independent.semantics, EmissionSemantics::Independent);
    EXPECT_EQ(independent.exceeding_pixels, 1u);
    EXPECT_NE(independent.reason.find("1 pixel where"), std::string::npos) << independent.reason;
    // Float rounding is not an excess.
    EXPECT_EQ(choose(emission_frame(generic, 1.0f, 2.0001f), std::nullopt).semantics, EmissionSemantics::Exact);
    // What the user asks for is kept, with a note where the pixels contradict it.
    const EmissionSemanticsChoice asked = choose(emission_frame(generic, 1.0f, 3.0f), EmissionSemantics::SquaredOnly);
    EXPECT_EQ(asked.semantics, EmissionSemantics::SquaredOnly);
    ASSERT_EQ(asked.notes.size(), 1u);
    EXPECT_NE(asked.notes[0].find("independent"), std::string::npos) << asked.notes[0];
    EXPECT_TRUE(choose(generic_ok, EmissionSemantics::Independent).notes.empty());
    // Without the emission roles nothing is assumed.
    const ExrImage plain = named(4, 1, {"R", "G", "B", "m2.R", "m2.G", "m2.B"});
    EXPECT_EQ(choose(plain, std::nullopt).reason, "no emission inputs");
}

// `bnr reconstruct --debug-layers` writes what the method chose per pixel, by name and in range.
TEST(CliFixture, DebugLayersAreNamed) {
    const char* path = std::getenv("BNR_DEBUG_LAYERS_EXR");
    if (!path) GTEST_SKIP() << "only used by the CLI tests";
    const ExrImage im = read_exr(path);
    for (const char* name : {"mean.R", "variance.R", "debug.allowance", "debug.levels", "debug.risk", "debug.fallback", "debug.within", "variance.kappa"})
        ASSERT_TRUE(im.has(name)) << name;
    double levels = 0.0, kept = 0.0;
    for (std::size_t i = 0; i < im.pixel_count(); ++i) {
        const float a = im.channel("debug.allowance")[i], l = im.channel("debug.levels")[i], w = im.channel("debug.fallback")[i];
        ASSERT_TRUE(a >= 0.0f && a <= 1.0f) << a;
        ASSERT_TRUE(l >= 0.0f && l <= 16.0f) << l;
        ASSERT_TRUE(w >= 0.0f && w <= 1.0f) << w;
        const float within = im.channel("debug.within")[i];
        ASSERT_TRUE(within == 0.0f || within == 1.0f) << within;
        const float kappa = im.channel("variance.kappa")[i];
        ASSERT_TRUE(kappa > 0.0f && kappa <= 1.0f + 1e-6f) << kappa;
        ASSERT_TRUE(std::isfinite(im.channel("debug.risk")[i]));
        levels += l;
        kept += w;
    }
    EXPECT_GT(levels, 0.0) << "some pixel must have taken a level";
    EXPECT_GT(kept, 0.0) << "some pixel must have kept bnr's output";
}

namespace {

// Names read from files are printed escaped: printable ASCII and well-formed UTF-8 as they are,
// every other byte as \xNN (a corrupted file's names would otherwise reach the terminal raw).
TEST(Printable, KeepsTextAndEscapesEveryOtherByte) {
    EXPECT_EQ(bnr::io::printable("m2_nested.img.R"), "m2_nested.img.R");
    EXPECT_EQ(bnr::io::printable("caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80"), "caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80");
    EXPECT_EQ(bnr::io::printable("R\xff"), "R\\xff");
    EXPECT_EQ(bnr::io::printable("\x1b[31mred"), "\\x1b[31mred");
    EXPECT_EQ(bnr::io::printable(std::string("a\0b", 3)), "a\\x00b");
    EXPECT_EQ(bnr::io::printable("\x7f"), "\\x7f");
    EXPECT_EQ(bnr::io::printable("\xc0\xaf"), "\\xc0\\xaf") << "overlong";
    EXPECT_EQ(bnr::io::printable("\xed\xa0\x80"), "\\xed\\xa0\\x80") << "a surrogate";
    EXPECT_EQ(bnr::io::printable("\xc2\x85"), "\\xc2\\x85") << "a C1 control";
    EXPECT_EQ(bnr::io::printable("\xe2\x82"), "\\xe2\\x82") << "cut short";
}

TEST(Printable, ChannelNamesFromAFileAreEscapedInMessages) {
    const std::string dir = ::testing::TempDir();
    const std::string path = dir + "/bnr_io_raw_names.exr";
    bnr::io::ExrImage im;
    im.width = 2;
    im.height = 2;
    im.set("R\xff", std::vector<float>(4, 1.0f));
    im.set("\x1b[31mG", std::vector<float>(4, 1.0f));
    bnr::io::write_exr(path, im);
    const bnr::io::ExrImage back = bnr::io::read_exr(path);
    ASSERT_TRUE(back.has("R\xff")) << "names are read as they are: an override can still name them";
    try {
        bnr::io::resolve_layout({{path, bnr::io::FileKind::Input, &back}});
        ADD_FAILURE() << "a frame without its roles was accepted";
    } catch (const bnr::Error& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("R\\xff"), std::string::npos) << m;
        EXPECT_NE(m.find("\\x1b[31mG"), std::string::npos) << m;
        for (char c : m) {
            const auto u = static_cast<unsigned char>(c);
            EXPECT_TRUE(u == '\n' || (u >= 0x20 && u < 0x7f)) << "raw byte " << static_cast<int>(u) << " in: " << m;
        }
    }
    std::remove(path.c_str());
}

}  // namespace
