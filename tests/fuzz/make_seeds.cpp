// Writes the seed corpus of the fuzz targets: fuzz_make_seeds <folder> creates
// <folder>/<target>/... (scripts/fuzz.sh --seeds writes tests/fuzz/corpus). Small files: 4x4 EXRs
// in the layouts bnr recognises and in the encodings OpenEXR has, channel lists, command lines.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <ImfChannelList.h>
#include <ImfDeepFrameBuffer.h>
#include <ImfDeepScanLineOutputFile.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfMultiPartOutputFile.h>
#include <ImfOutputFile.h>
#include <ImfOutputPart.h>
#include <ImfPartType.h>
#include <ImfTiledOutputFile.h>
#include <half.h>

namespace {

namespace fs = std::filesystem;

constexpr int kSize = 4;

// A plausible value of a channel at pixel i: normals unit Z, m2 >= mean^2, spp 4.
float value_of(const std::string& name, int i) {
    const float t = static_cast<float>(i) / (kSize * kSize);
    const auto has = [&](const char* s) { return name.find(s) != std::string::npos; };
    if (has("spp")) return 4.0f;
    if (has("normal") || has("nn.")) return name.back() == 'Z' ? 1.0f : 0.0f;
    if (has("depth") || has("dd.")) return 2.0f + t;
    if (has("m2")) return 0.5f + t;
    if (has("emission")) return 0.1f * t;
    return 0.25f + 0.5f * t;
}

struct Channels {
    std::vector<std::string> names;
    Imf::PixelType type = Imf::FLOAT;  // UINT: the spp channel UINT, the others FLOAT
};

// Planes in the type of the file, kept alive until the file is written.
struct Planes {
    std::vector<std::vector<float>> f;
    std::vector<std::vector<half>> h;
    std::vector<std::vector<unsigned>> u;

    Imf::Slice slice(const std::string& name, Imf::PixelType type, int w, int h_, int origin_x, int origin_y,
                     int sampling = 1) {
        const int n = (w / sampling) * (h_ / sampling);
        const std::size_t row = static_cast<std::size_t>(w / sampling);
        char* base = nullptr;
        std::size_t size = 0;
        if (type == Imf::FLOAT) {
            f.emplace_back(static_cast<std::size_t>(n));
            for (int i = 0; i < n; ++i) f.back()[static_cast<std::size_t>(i)] = value_of(name, i);
            base = reinterpret_cast<char*>(f.back().data());
            size = sizeof(float);
        } else if (type == Imf::HALF) {
            h.emplace_back(static_cast<std::size_t>(n));
            for (int i = 0; i < n; ++i) h.back()[static_cast<std::size_t>(i)] = half(value_of(name, i));
            base = reinterpret_cast<char*>(h.back().data());
            size = sizeof(half);
        } else {
            u.emplace_back(static_cast<std::size_t>(n));
            for (int i = 0; i < n; ++i) u.back()[static_cast<std::size_t>(i)] = static_cast<unsigned>(value_of(name, i));
            base = reinterpret_cast<char*>(u.back().data());
            size = sizeof(unsigned);
        }
        // OpenEXR addresses pixel (x, y) of the data window at base + x * xs + y * ys.
        const std::ptrdiff_t offset = static_cast<std::ptrdiff_t>(origin_x / sampling) * static_cast<std::ptrdiff_t>(size) +
                                      static_cast<std::ptrdiff_t>(origin_y / sampling) * static_cast<std::ptrdiff_t>(size * row);
        return Imf::Slice(type, base - offset, size, size * row, sampling, sampling);
    }
};

Imf::Header header(const Channels& c, Imf::Compression comp, int origin_x = 0, int origin_y = 0, int sampling = 1,
                   const std::string& sampled = "") {
    Imath::Box2i dw(Imath::V2i(origin_x, origin_y), Imath::V2i(origin_x + kSize - 1, origin_y + kSize - 1));
    Imf::Header h(dw, dw);
    h.compression() = comp;
    for (const std::string& n : c.names) {
        const int s = n == sampled ? sampling : 1;
        const Imf::PixelType t = c.type != Imf::UINT ? c.type : n == "spp" ? Imf::UINT : Imf::FLOAT;
        h.channels().insert(n, Imf::Channel(t, s, s));
    }
    return h;
}

void scanline(const fs::path& path, const Channels& c, Imf::Compression comp, int ox = 0, int oy = 0,
              int sampling = 1, const std::string& sampled = "") {
    const Imf::Header h = header(c, comp, ox, oy, sampling, sampled);
    Planes planes;
    Imf::FrameBuffer fb;
    for (auto it = h.channels().begin(); it != h.channels().end(); ++it)
        fb.insert(it.name(), planes.slice(it.name(), it.channel().type, kSize, kSize, ox, oy, it.channel().xSampling));
    Imf::OutputFile out(path.c_str(), h);
    out.setFrameBuffer(fb);
    out.writePixels(kSize);
}

void tiled(const fs::path& path, const Channels& c, Imf::Compression comp, Imf::LevelMode mode) {
    Imf::Header h = header(c, comp);
    h.setTileDescription(Imf::TileDescription(2, 2, mode));
    Imf::TiledOutputFile out(path.c_str(), h);
    for (int ly = 0; ly < out.numYLevels(); ++ly)
        for (int lx = 0; lx < out.numXLevels(); ++lx) {
            if (mode != Imf::RIPMAP_LEVELS && lx != ly) continue;
            const Imath::Box2i dw = out.dataWindowForLevel(lx, ly);
            const int w = dw.max.x - dw.min.x + 1, hh = dw.max.y - dw.min.y + 1;
            Planes planes;
            Imf::FrameBuffer fb;
            for (auto it = h.channels().begin(); it != h.channels().end(); ++it)
                fb.insert(it.name(), planes.slice(it.name(), it.channel().type, w, hh, dw.min.x, dw.min.y));
            out.setFrameBuffer(fb);
            out.writeTiles(0, out.numXTiles(lx) - 1, 0, out.numYTiles(ly) - 1, lx, ly);
        }
}

void multipart(const fs::path& path, const Channels& a, const Channels& b) {
    std::vector<Imf::Header> headers = {header(a, Imf::ZIP_COMPRESSION), header(b, Imf::PIZ_COMPRESSION)};
    headers[0].setName("frame");
    headers[1].setName("gbuffer");
    for (Imf::Header& h : headers) h.setType(Imf::SCANLINEIMAGE);
    Imf::MultiPartOutputFile out(path.c_str(), headers.data(), static_cast<int>(headers.size()));
    for (int p = 0; p < 2; ++p) {
        Planes planes;
        Imf::FrameBuffer fb;
        for (auto it = headers[p].channels().begin(); it != headers[p].channels().end(); ++it)
            fb.insert(it.name(), planes.slice(it.name(), it.channel().type, kSize, kSize, 0, 0));
        Imf::OutputPart part(out, p);
        part.setFrameBuffer(fb);
        part.writePixels(kSize);
    }
}

void deep(const fs::path& path) {
    Imf::Header h = header({{"Z"}, Imf::FLOAT}, Imf::ZIPS_COMPRESSION);
    h.setType(Imf::DEEPSCANLINE);
    std::vector<unsigned> counts(kSize * kSize, 1);
    std::vector<float> z(kSize * kSize, 1.0f);
    std::vector<float*> ptrs(kSize * kSize);
    for (std::size_t i = 0; i < ptrs.size(); ++i) ptrs[i] = &z[i];
    Imf::DeepFrameBuffer fb;
    fb.insertSampleCountSlice(Imf::Slice(Imf::UINT, reinterpret_cast<char*>(counts.data()), sizeof(unsigned),
                                         sizeof(unsigned) * kSize));
    fb.insert("Z", Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(ptrs.data()), sizeof(float*),
                                  sizeof(float*) * kSize, sizeof(float)));
    Imf::DeepScanLineOutputFile out(path.c_str(), h);
    out.setFrameBuffer(fb);
    out.writePixels(kSize);
}

std::vector<std::string> rgb(const std::string& prefix, const char* s = "RGB") {
    std::vector<std::string> v;
    for (const char* c = s; *c; ++c) v.push_back(prefix + *c);
    return v;
}
std::vector<std::string> cat(std::initializer_list<std::vector<std::string>> parts) {
    std::vector<std::string> v;
    for (const auto& p : parts) v.insert(v.end(), p.begin(), p.end());
    return v;
}

void write_text(const fs::path& path, const std::string& text) {
    std::ofstream(path, std::ios::binary) << text;
}

std::string read_bytes(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: fuzz_make_seeds <corpus folder>\n");
        return 2;
    }
    const fs::path root = argv[1];
    const fs::path exr = root / "fuzz_exr_reader", layout = root / "fuzz_channel_layout",
                   mask = root / "fuzz_mask_loader", cli = root / "fuzz_cli_options";
    for (const fs::path& d : {exr, layout, mask, cli}) fs::create_directories(d);

    // --- EXR files ---
    const auto generic_in = cat({rgb(""), rgb("m2."), {"spp"}});
    const auto generic_gb = cat({rgb("normal.", "XYZ"), {"depth"}, rgb("albedo."), rgb("position.", "XYZ")});
    const auto generic_all = cat({generic_in, rgb("normal.", "XYZ"), {"depth"}});
    const auto emission = cat({generic_all, rgb("emission."), rgb("m2.emission.")});
    const auto moment = cat({rgb(""), rgb("nested.img."), rgb("m2_nested.img."), rgb("nested.emission."),
                             rgb("m2_nested.emission."), rgb("nn.", "XYZ"), {"dd.T"}});
    const auto aov = cat({rgb(""), rgb("m2."), rgb("nn.", "XYZ"), {"dd.T"}, rgb("alb."), rgb("pp.", "XYZ")});
    scanline(exr / "generic_zip_float.exr", {generic_all, Imf::FLOAT}, Imf::ZIP_COMPRESSION);
    scanline(exr / "generic_none_half.exr", {generic_all, Imf::HALF}, Imf::NO_COMPRESSION);
    scanline(exr / "generic_uint_spp_rle.exr", {generic_all, Imf::UINT}, Imf::RLE_COMPRESSION);
    scanline(exr / "gbuffer_zips_half.exr", {generic_gb, Imf::HALF}, Imf::ZIPS_COMPRESSION);
    scanline(exr / "emission_piz_half.exr", {emission, Imf::HALF}, Imf::PIZ_COMPRESSION);
    scanline(exr / "moment_pxr24.exr", {moment, Imf::FLOAT}, Imf::PXR24_COMPRESSION);
    scanline(exr / "aov_b44_half.exr", {aov, Imf::HALF}, Imf::B44_COMPRESSION);
    scanline(exr / "aov_b44a_half.exr", {aov, Imf::HALF}, Imf::B44A_COMPRESSION);
    scanline(exr / "rgb_dwaa.exr", {rgb(""), Imf::HALF}, Imf::DWAA_COMPRESSION);
    scanline(exr / "rgb_dwab_origin.exr", {rgb(""), Imf::FLOAT}, Imf::DWAB_COMPRESSION, -3, 5);
    scanline(exr / "subsampled.exr", {{"Y", "RY", "BY"}, Imf::HALF}, Imf::ZIP_COMPRESSION, 0, 0, 2, "RY");
    tiled(exr / "tiled_one_level.exr", {generic_in, Imf::HALF}, Imf::ZIP_COMPRESSION, Imf::ONE_LEVEL);
    tiled(exr / "tiled_mipmap.exr", {rgb(""), Imf::FLOAT}, Imf::PIZ_COMPRESSION, Imf::MIPMAP_LEVELS);
    tiled(exr / "tiled_ripmap.exr", {{"Y"}, Imf::HALF}, Imf::NO_COMPRESSION, Imf::RIPMAP_LEVELS);
    multipart(exr / "multipart.exr", {generic_in, Imf::HALF}, {generic_gb, Imf::HALF});
    deep(exr / "deep_scanline.exr");

    // --- masks: an EXR file after a mode byte 1, or raw values after a mode byte 0 / 2 ---
    const fs::path tmp = root / "mask_tmp.exr";
    const std::vector<std::pair<std::string, Channels>> masks = {
        {"rgba", {rgb("", "RGBA"), Imf::FLOAT}}, {"y", {{"Y"}, Imf::HALF}}, {"rg", {rgb("", "RG"), Imf::HALF}},
        {"no_r", {rgb("", "GBA"), Imf::HALF}}};
    for (const auto& [name, c] : masks) {
        scanline(tmp, c, Imf::ZIP_COMPRESSION);
        write_text(mask / ("exr_" + name + ".bin"), "\x01" + read_bytes(tmp));
    }
    fs::remove(tmp);
    {
        std::string raw = {'\0', 4, 4, 4, 0};
        for (int i = 0; i < 64; ++i) raw += static_cast<char>(i * 4);
        write_text(mask / "raw_bytes_4x4x4.bin", raw);
        std::string fl = {'\x02', 2, 3, 1, 0};
        for (int i = 0; i < 6; ++i) {
            const float v = static_cast<float>(i) / 6.0f;
            fl.append(reinterpret_cast<const char*>(&v), sizeof v);
        }
        write_text(mask / "raw_floats_2x3x1.bin", fl);
    }

    // --- channel lists: a flag byte, then lines (fuzz_channel_layout.cpp) ---
    auto lines = [](const std::vector<std::string>& v) {
        std::string s;
        for (const std::string& n : v) s += n + "\n";
        return s;
    };
    write_text(layout / "generic_two_files.txt", std::string(1, '\0') + lines(generic_in) + "#g\n" + lines(generic_gb));
    write_text(layout / "generic_one_file_spp.txt", std::string(1, '\x02') + lines(generic_all));
    write_text(layout / "emission_converged.txt",
               std::string(1, '\x80') + lines(emission) + "#g\n" + lines(cat({generic_gb, rgb("emission.")})));
    write_text(layout / "moment.txt", std::string(1, '\x02') + lines(moment));
    write_text(layout / "moment_xyz.txt",
               std::string(1, '\x02') + lines(cat({rgb(""), rgb("img.", "XYZ"), rgb("m2_img.", "XYZ")})) + "#g\n" +
                   lines(generic_gb));
    write_text(layout / "aov_nonfinite.txt", std::string(1, '\x13') + lines(aov));
    write_text(layout / "overrides.txt", std::string(1, '\x06') + lines(cat({rgb("a."), rgb("sq."), {"n.x", "n.y", "n.z", "zz"}})) +
                                             "@mean=a\n@m2=sq.R,sq.G,sq.B\n@normal=n.x,n.y,n.z\n@depth=zz\n@albedo=none\n");
    write_text(layout / "mismatch.txt", std::string(1, '\x22') + lines(generic_in) + "#g\n" + lines(generic_gb));
    write_text(layout / "names_utf8_control.txt",
               std::string(1, '\x01') + "R\nG\nB\nm2.R\nm2.G\nm2.B\nnormal.\x1b[31mX\nd\xc3\xa9pth\n\xff\xfe\n");

    // --- command lines: one argument per line ---
    const std::vector<std::string> commands = {
        "reconstruct\n--input\nframe.exr\n--gbuffer\ngbuffer.exr\n--spp\n16\n-o\nout.exr\n--preview\nout.png",
        "reconstruct\n-i\nin.exr\n-o\nin.exr",
        "reconstruct\n-i\na.exr\n-i\nb.exr\n-o\nout.exr\n--channels\nmean=R,G,B\nm2=none\n--nonfinite\nrepair\n--emission-semantics\nsquared",
        "reconstruct\n-i\nf.exr\n-o\nx/out.exr\n--settings\nposter\n--sigma0\n32\n--mask-offset\n3,-4\n--exposure\n1.5",
        "reconstruct\n-i\nf.exr\n-o\no.exr\n--marginal\npower\n--scale-selection\nrisk\n--risk-tolerance\n0.5\n--fallback-window\n9\n--channel-mode\nmatched",
        "reconstruct\n-i\nf.exr\n-o\no.exr\n--emission-balance-levels\n13\n--noise-balance-levels\n-1\n--variance-estimate\nwithin\n--no-variance-correction",
        "reconstruct\n-i\nf.exr\n-o\no.exr\n--mean\nm.exr\n--mask\nmask.exr\n--debug-layers\n--pass-times\n--device\nllvmpipe\n-q",
        "mask\n-o\nmask.exr\n--size\n64\n--channels\n2\n--seed\n7\n--sigma\n1.5",
        "mask\n-o\n/nonexistent/mask.exr\n--size\n2000",
        "demo\n--spp\n4,16,64\n--size\n64\n--out\ndemo\n--noise\nuniform\n--seed\n3",
        "demo\n--spp\n\n--size\nnan",
        "analyze\n--image\na.exr\nb.exr\n--reference\nref.exr\n--input\nmc.exr\n--gbuffer\ngb.exr\n--spp\n4\n--json\nm.json\n--table",
        "analyze\n--image\na.exr\n--reference\nref.exr\n--spectrum-csv\ns.csv\n--spectrum-png\ns.png\n--error-exr\ne.exr\n--edge-radius\n65",
        "--help",
        "reconstruct\n--help",
        "--version",
        "frobnicate\n--x",
    };
    for (std::size_t i = 0; i < commands.size(); ++i) write_text(cli / ("cmd_" + std::to_string(i) + ".txt"), commands[i]);
    return 0;
}
