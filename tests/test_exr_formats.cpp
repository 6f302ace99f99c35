// bnr_io's EXR reader on every kind of file OpenEXR can write (pixel types, compressions, tiles,
// mipmaps, parts, data windows) and on headers that claim more than their file holds
// (docs/reliability.md, "Files").
#include <gtest/gtest.h>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfMultiPartOutputFile.h>
#include <ImfOutputFile.h>
#include <ImfOutputPart.h>
#include <ImfPartType.h>
#include <ImfTiledOutputFile.h>
#include <ImfTiledOutputPart.h>
#include <half.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "bnr/error.hpp"
#include "bnr/io/exr.hpp"
#include "support/error_text.hpp"
#include "support/temp_dir.hpp"

using namespace bnr;
using namespace bnr::io;
using bnr::test::error_text;
using bnr::test::TempDir;

namespace {

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// The value the test files hold at pixel i of channel c: exact in half, float and uint.
float pattern(std::size_t i, int c) { return static_cast<float>((i * 7 + static_cast<std::size_t>(c) * 3) % 61); }

// Pixels of one channel in the file's own type, as OpenEXR's frame buffer wants them.
struct Plane {
    Imf::PixelType type;
    std::vector<half> h;
    std::vector<float> f;
    std::vector<unsigned> u;
    Plane(Imf::PixelType t, std::size_t n, int c) : type(t) {
        for (std::size_t i = 0; i < n; ++i) {
            if (t == Imf::HALF) h.push_back(half(pattern(i, c)));
            if (t == Imf::FLOAT) f.push_back(pattern(i, c));
            if (t == Imf::UINT) u.push_back(static_cast<unsigned>(pattern(i, c)));
        }
    }
    char* data() {
        return type == Imf::HALF ? reinterpret_cast<char*>(h.data())
               : type == Imf::FLOAT ? reinterpret_cast<char*>(f.data())
                                    : reinterpret_cast<char*>(u.data());
    }
};

const std::vector<Imf::PixelType> kTypes = {Imf::HALF, Imf::FLOAT, Imf::UINT};
const char* const kNames[] = {"H", "F", "U"};

// A frame buffer over `planes` for the data window `dw`.
Imf::FrameBuffer frame_buffer(std::vector<Plane>& planes, const Imath::Box2i& dw) {
    Imf::FrameBuffer fb;
    for (std::size_t c = 0; c < planes.size(); ++c)
        fb.insert(kNames[c], Imf::Slice::Make(planes[c].type, planes[c].data(), dw));
    return fb;
}

std::vector<Plane> planes_for(std::size_t pixels) {
    std::vector<Plane> planes;
    for (std::size_t c = 0; c < kTypes.size(); ++c) planes.emplace_back(kTypes[c], pixels, static_cast<int>(c));
    return planes;
}

// Every channel of `im` holds the pattern (lossy compressions: within `tolerance`).
void expect_pattern(const ExrImage& im, float tolerance, const std::string& what) {
    for (int c = 0; c < 3; ++c) {
        ASSERT_TRUE(im.has(kNames[c])) << what;
        const std::vector<float>& p = im.channel(kNames[c]);
        ASSERT_EQ(p.size(), im.pixel_count()) << what;
        std::size_t wrong = 0;
        float worst = 0;
        for (std::size_t i = 0; i < p.size(); ++i) {
            wrong += std::fabs(p[i] - pattern(i, c)) > tolerance;
            worst = std::max(worst, std::fabs(p[i] - pattern(i, c)));
        }
        EXPECT_EQ(wrong, 0u) << what << ", channel " << kNames[c] << ": worst error " << worst;
    }
}

std::uintmax_t file_size(const std::string& path) { return std::filesystem::file_size(path); }

// The process's peak resident memory (VmHWM) in MiB, after resetting it to the current use.
long resident_peak_mib() {
    std::ifstream status("/proc/self/status");
    std::string line;
    while (std::getline(status, line))
        if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6)) / 1024;
    return -1;
}
bool reset_resident_peak() {
    std::ofstream clear("/proc/self/clear_refs");
    clear << "5";
    return static_cast<bool>(clear);
}

}  // namespace

TEST(ExrFormats, EveryPixelTypeAndCompressionInScanlineFiles) {
    TempDir dir;
    const int w = 37, h = 45;  // more rows than any compression's chunk, not a multiple of them
    const std::vector<std::pair<Imf::Compression, float>> compressions = {
        {Imf::NO_COMPRESSION, 0}, {Imf::RLE_COMPRESSION, 0}, {Imf::ZIPS_COMPRESSION, 0},
        {Imf::ZIP_COMPRESSION, 0}, {Imf::PIZ_COMPRESSION, 0},
        // Lossy ones, on half channels only (float and uint stay exact): PXR24 rounds to 24 bits, which
        // the pattern's small integers survive; DWAA quantises within 2 of the pattern's 0-60; B44
        // keeps each 4x4 block's values as 6-bit steps from its largest, and the pattern jumps by up
        // to 60 within a block (worst error measured: 16).
        {Imf::PXR24_COMPRESSION, 0.01f}, {Imf::B44_COMPRESSION, 16.0f}, {Imf::DWAA_COMPRESSION, 2.0f}};
    for (const auto& [compression, tolerance] : compressions) {
        // A data window with a negative origin, inside a larger display window.
        const Imath::Box2i dw({-5, 7}, {-5 + w - 1, 7 + h - 1});
        Imf::Header header(Imath::Box2i({-10, 0}, {60, 60}), dw);
        header.compression() = compression;
        for (std::size_t c = 0; c < kTypes.size(); ++c) header.channels().insert(kNames[c], Imf::Channel(kTypes[c]));
        std::vector<Plane> planes = planes_for(static_cast<std::size_t>(w) * h);
        const std::string path = dir.file("scan_" + std::to_string(static_cast<int>(compression)) + ".exr");
        {
            Imf::OutputFile out(path.c_str(), header);
            out.setFrameBuffer(frame_buffer(planes, dw));
            out.writePixels(h);
        }
        const ExrImage im = read_exr(path);
        const std::string what = "compression " + std::to_string(static_cast<int>(compression));
        EXPECT_EQ(im.width, w) << what;
        EXPECT_EQ(im.height, h) << what;
        EXPECT_EQ(im.data_origin_x, -5) << what;
        EXPECT_EQ(im.data_origin_y, 7) << what;
        EXPECT_EQ(im.parts, 1) << what;
        // B44 and DWAA are lossy on half channels only; float and uint channels stay exact there.
        expect_pattern(im, tolerance, what);
    }
}

TEST(ExrFormats, TiledFilesWithAndWithoutMipmapsReadTheFullResolution) {
    TempDir dir;
    const int w = 50, h = 33;
    for (Imf::LevelMode mode : {Imf::ONE_LEVEL, Imf::MIPMAP_LEVELS, Imf::RIPMAP_LEVELS}) {
        const Imath::Box2i dw({3, -2}, {3 + w - 1, -2 + h - 1});
        Imf::Header header(dw, dw);
        header.setTileDescription(Imf::TileDescription(16, 8, mode));
        header.compression() = Imf::ZIP_COMPRESSION;
        for (std::size_t c = 0; c < kTypes.size(); ++c) header.channels().insert(kNames[c], Imf::Channel(kTypes[c]));
        const std::string path = dir.file("tiled_" + std::to_string(static_cast<int>(mode)) + ".exr");
        {
            Imf::TiledOutputFile out(path.c_str(), header);
            // Every level gets the same pattern at its own size; only level 0 is read back.
            for (int ly = 0; ly < (mode == Imf::RIPMAP_LEVELS ? out.numYLevels() : 1); ++ly) {
                for (int lx = 0; lx < (mode == Imf::ONE_LEVEL ? 1 : out.numXLevels()); ++lx) {
                    if (mode == Imf::MIPMAP_LEVELS) ly = lx;
                    const Imath::Box2i lw = out.dataWindowForLevel(lx, ly);
                    const std::size_t n = static_cast<std::size_t>(lw.max.x - lw.min.x + 1) * (lw.max.y - lw.min.y + 1);
                    std::vector<Plane> planes = planes_for(n);
                    out.setFrameBuffer(frame_buffer(planes, lw));
                    out.writeTiles(0, out.numXTiles(lx) - 1, 0, out.numYTiles(ly) - 1, lx, ly);
                }
                if (mode == Imf::MIPMAP_LEVELS) break;
            }
        }
        const ExrImage im = read_exr(path);
        const std::string what = "level mode " + std::to_string(static_cast<int>(mode));
        EXPECT_EQ(im.width, w) << what;
        EXPECT_EQ(im.height, h) << what;
        EXPECT_EQ(im.data_origin_x, 3) << what;
        EXPECT_EQ(im.data_origin_y, -2) << what;
        expect_pattern(im, 0, what);
    }
}

TEST(ExrFormats, ImagesLargerThanOneBandOfRowsAreReadWhole) {
    // The reader decodes 2^22 values at a time; this file takes three bands.
    TempDir dir;
    const int w = 2048, h = 1500;
    Imf::Header header(w, h);
    header.compression() = Imf::ZIP_COMPRESSION;
    for (std::size_t c = 0; c < kTypes.size(); ++c) header.channels().insert(kNames[c], Imf::Channel(kTypes[c]));
    std::vector<Plane> planes = planes_for(static_cast<std::size_t>(w) * h);
    const std::string path = dir.file("large.exr");
    {
        Imf::OutputFile out(path.c_str(), header);
        out.setFrameBuffer(frame_buffer(planes, header.dataWindow()));
        out.writePixels(h);
    }
    expect_pattern(read_exr(path), 0, "2048 x 1500");
}

TEST(ExrFormats, MultiPartFilesReadTheFirstPartAndCountTheParts) {
    TempDir dir;
    std::vector<Imf::Header> headers;
    const int sizes[3][2] = {{6, 5}, {3, 3}, {9, 2}};
    for (int p = 0; p < 3; ++p) {
        // Every part of a multi-part file shares the display window; the data windows differ.
        Imf::Header header(Imath::Box2i({0, 0}, {9, 5}), Imath::Box2i({0, 0}, {sizes[p][0] - 1, sizes[p][1] - 1}));
        header.setName("part" + std::to_string(p));
        header.setType(p == 1 ? Imf::TILEDIMAGE : Imf::SCANLINEIMAGE);
        if (p == 1) header.setTileDescription(Imf::TileDescription(2, 2));
        for (std::size_t c = 0; c < kTypes.size(); ++c)
            header.channels().insert(std::string(kNames[c]) + (p == 0 ? "" : std::to_string(p)), Imf::Channel(kTypes[c]));
        headers.push_back(header);
    }
    const std::string path = dir.file("multi.exr");
    {
        Imf::MultiPartOutputFile out(path.c_str(), headers.data(), 3);
        for (int p = 0; p < 3; ++p) {
            std::vector<Plane> planes = planes_for(static_cast<std::size_t>(sizes[p][0]) * sizes[p][1]);
            Imf::FrameBuffer fb;
            for (std::size_t c = 0; c < planes.size(); ++c)
                fb.insert(std::string(kNames[c]) + (p == 0 ? "" : std::to_string(p)),
                          Imf::Slice::Make(planes[c].type, planes[c].data(), headers[p].dataWindow()));
            if (p == 1) {
                Imf::TiledOutputPart part(out, p);
                part.setFrameBuffer(fb);
                part.writeTiles(0, part.numXTiles() - 1, 0, part.numYTiles() - 1);
            } else {
                Imf::OutputPart part(out, p);
                part.setFrameBuffer(fb);
                part.writePixels(sizes[p][1]);
            }
        }
    }
    const ExrImage im = read_exr(path);
    EXPECT_EQ(im.parts, 3);
    EXPECT_EQ(im.width, 6);
    EXPECT_EQ(im.height, 5);
    EXPECT_EQ(im.channel_names(), (std::vector<std::string>{"F", "H", "U"}));
    expect_pattern(im, 0, "first part");
}

TEST(ExrFormats, SubsampledChannelsAreRefusedByName) {
    TempDir dir;
    Imf::Header header(8, 8);
    header.channels().insert("Y", Imf::Channel(Imf::HALF));
    header.channels().insert("RY", Imf::Channel(Imf::HALF, 2, 2));
    std::vector<half> y(64, half(1.0f)), ry(16, half(0.5f));
    const std::string path = dir.file("sub.exr");
    {
        Imf::FrameBuffer fb;
        fb.insert("Y", Imf::Slice(Imf::HALF, reinterpret_cast<char*>(y.data()), 2, 16));
        fb.insert("RY", Imf::Slice(Imf::HALF, reinterpret_cast<char*>(ry.data()), 2, 8, 2, 2));
        Imf::OutputFile out(path.c_str(), header);
        out.setFrameBuffer(fb);
        out.writePixels(8);
    }
    const std::string msg = error_text([&] { read_exr(path); }, ErrorCode::Unsupported);
    EXPECT_TRUE(contains(msg, "channel 'RY' is subsampled (2 x 2)")) << msg;
}

// A file whose header describes a large image but that holds one block of it: what a writer leaves
// when it is killed, or a header corrupted into a larger data window.
std::string write_partial_file(const TempDir& dir, const std::string& name, int w, int h, Imf::Compression compression,
                               int rows_written) {
    const std::string path = dir.file(name);
    Imf::Header header(w, h);
    header.compression() = compression;
    header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
    std::vector<float> rows(static_cast<std::size_t>(w) * rows_written, 0.5f);
    Imf::FrameBuffer fb;
    fb.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(rows.data()), 4, 4 * static_cast<std::size_t>(w)));
    Imf::OutputFile out(path.c_str(), header);
    out.setFrameBuffer(fb);
    out.writePixels(rows_written);
    return path;  // the destructor writes the offset table, with the missing blocks at 0
}

TEST(ExrFormats, AHeaderClaimingMoreThanTheFileHoldsIsRefusedBeforeAllocating) {
    TempDir dir;
    struct Case {
        std::string name;
        int w, h;
        Imf::Compression compression;
    };
    for (const Case& c : {Case{"zip.exr", 20000, 20000, Imf::ZIP_COMPRESSION},
                          Case{"raw.exr", 4096, 4096, Imf::NO_COMPRESSION}}) {
        const std::string path = write_partial_file(dir, c.name, c.w, c.h, c.compression, 16);
        ASSERT_LT(file_size(path), 1u << 20) << c.name;
        ASSERT_TRUE(reset_resident_peak());
        const long before = resident_peak_mib();
        const std::string msg = error_text([&] { read_exr(path); }, ErrorCode::IoError);
        EXPECT_TRUE(contains(msg, path + ": the header claims " + std::to_string(c.w) + " x " + std::to_string(c.h) +
                                      " pixels"))
            << msg;
        EXPECT_TRUE(contains(msg, "but the file holds " + std::to_string(file_size(path)))) << msg;
        EXPECT_LT(resident_peak_mib() - before, 64) << c.name;  // the whole image would be 1.5 GiB / 64 MiB
    }
}

TEST(ExrFormats, MissingBlocksPastTheFirstBandFailWithoutAllocatingTheClaimedImage) {
    // Enough bytes for the header's chunk count, but most chunks are missing: the reader decodes
    // band by band, so it fails in the first incomplete band, not after allocating 1 GiB.
    TempDir dir;
    const int w = 16384, h = 16384;
    const std::string path = write_partial_file(dir, "partial.exr", w, h, Imf::ZIP_COMPRESSION, 1024);
    ASSERT_TRUE(reset_resident_peak());
    const long before = resident_peak_mib();
    const std::string msg = error_text([&] { read_exr(path); }, ErrorCode::IoError);
    EXPECT_TRUE(contains(msg, path + ": cannot read EXR: ")) << msg;
    const long grown = resident_peak_mib() - before;
    // 1024 rows decoded (64 MiB) and one band (16 MiB) at most (212 MiB measured under
    // AddressSanitizer, whose quarantine keeps freed blocks); the claimed image is 1024 MiB.
    EXPECT_LT(grown, 400) << "peak resident memory grew by " << grown << " MiB";
}

TEST(ExrFormats, AWideWindowOfTallTilesIsRefusedBeforeOpenExrCachesARowOfThem) {
    // Found by fuzzing: OpenEXR reads a tiled file by scanlines through a per-channel cache of one
    // row of tiles across the whole data window (width x tile height floats), allocated before any
    // tile is read. A real file 65536 x 1 in 16 tiles of 4096 x 1, its tile height then patched to
    // 4096, keeps the same tile count (so the file still seems to hold them) and would make that
    // cache 1 GiB per channel.
    TempDir dir;
    const int w = 65536, h = 1;
    const std::string path = dir.file("tall_tiles.exr");
    {
        Imf::Header header(w, h);
        header.setTileDescription(Imf::TileDescription(4096, 1, Imf::ONE_LEVEL));
        header.compression() = Imf::ZIP_COMPRESSION;
        header.channels().insert("Y", Imf::Channel(Imf::HALF));
        std::vector<half> row(w, half(0.5f));
        Imf::FrameBuffer fb;
        fb.insert("Y", Imf::Slice(Imf::HALF, reinterpret_cast<char*>(row.data()), sizeof(half), 0));
        Imf::TiledOutputFile out(path.c_str(), header);
        out.setFrameBuffer(fb);
        out.writeTiles(0, out.numXTiles() - 1, 0, out.numYTiles() - 1);
    }
    ASSERT_EQ(read_exr(path).width, w);  // the file as written reads

    std::vector<char> bytes;
    {
        std::ifstream in(path, std::ios::binary);
        bytes.assign(std::istreambuf_iterator<char>(in), {});
    }
    const std::string attribute("tiles\0tiledesc\0", 15);
    const auto at = std::search(bytes.begin(), bytes.end(), attribute.begin(), attribute.end());
    ASSERT_NE(at, bytes.end());
    const std::size_t y_size_at = static_cast<std::size_t>(at - bytes.begin()) + attribute.size() + 4 + 4;
    const std::uint32_t tall = 4096;  // little-endian, as EXR stores it
    for (int b = 0; b < 4; ++b) bytes[y_size_at + b] = static_cast<char>((tall >> (8 * b)) & 0xff);
    {
        std::ofstream out(path, std::ios::binary | std::ios::trunc);
        out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    }
    ASSERT_TRUE(reset_resident_peak());
    const long before = resident_peak_mib();
    const std::string msg = error_text([&] { read_exr(path); }, ErrorCode::IoError);
    EXPECT_TRUE(contains(msg, path + ": one row of tiles of the image (65536 x 4096 pixels) would take 1024 MiB to "
                                     "decode, from a file of " + std::to_string(bytes.size()) + " bytes (corrupt?)"))
        << msg;
    EXPECT_LT(resident_peak_mib() - before, 64);
}
