// Helper of the viewer's tests (tests/viewer_tests.cmake):
//   viewer_test_tool check-split MC_OURS.png MC_MC.png OURS_OURS.png
//     Screenshots of the same render with split views mc|ours, mc|mc and ours|ours: none is blank;
//     the left halves of mc|ours and mc|mc are the same image (MC) and its right half differs from
//     mc|mc's (ours is not MC); the right halves of mc|ours and ours|ours are the same (ours) and the
//     left halves differ. A viewer that ignores the split, or shows one view on both sides, fails.
//   viewer_test_tool write-exr-without-m2 OUT.exr
//     A 16x16 EXR with R,G,B and a G-buffer but no second moment (for the bad-input test).
//   viewer_test_tool write-exr-with-nan OUT.exr
//     A complete 16x16 input (R,G,B, m2.*, G-buffer) with one NaN: channel G at pixel (3, 2).
//   viewer_test_tool exr-differ A.exr B.exr
//     Two exported reconstructions of the same size: both finite, and their R,G,B differ (e.g. with
//     and without emission inputs).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "bnr/io/exr.hpp"

#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wunused-but-set-variable"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#endif
#include <stb_image.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace {

struct Png {
    int w = 0, h = 0;
    std::vector<unsigned char> rgb;
};

Png load(const char* path) {
    Png p;
    int n = 0;
    unsigned char* data = stbi_load(path, &p.w, &p.h, &n, 3);
    if (!data) {
        std::fprintf(stderr, "%s: cannot read PNG\n", path);
        return p;
    }
    p.rgb.assign(data, data + static_cast<std::size_t>(p.w) * p.h * 3);
    stbi_image_free(data);
    return p;
}

// Mean absolute difference over the columns [x0, x1).
double mean_abs_diff(const Png& a, const Png& b, int x0, int x1) {
    double s = 0;
    long n = 0;
    for (int y = 0; y < a.h; ++y)
        for (int x = x0; x < x1; ++x)
            for (int c = 0; c < 3; ++c) {
                const std::size_t i = (static_cast<std::size_t>(y) * a.w + x) * 3 + c;
                s += std::abs(int(a.rgb[i]) - int(b.rgb[i]));
                ++n;
            }
    return n ? s / double(n) : 0.0;
}

double stddev(const Png& a) {
    double s = 0, s2 = 0;
    const double n = double(a.rgb.size());
    for (unsigned char v : a.rgb) {
        s += v;
        s2 += double(v) * v;
    }
    return std::sqrt(std::max(0.0, s2 / n - (s / n) * (s / n)));
}

int check_split(const char* mc_ours_path, const char* mc_mc_path, const char* ours_ours_path) {
    const Png a = load(mc_ours_path), b = load(mc_mc_path), c = load(ours_ours_path);
    if (a.rgb.empty() || b.rgb.empty() || c.rgb.empty()) return 1;
    if (a.w != b.w || a.h != b.h || a.w != c.w || a.h != c.h) {
        std::fprintf(stderr, "the screenshots differ in size\n");
        return 1;
    }
    int failures = 0;
    auto expect = [&](bool ok, const std::string& what) {
        std::printf("%s: %s\n", ok ? "ok  " : "FAIL", what.c_str());
        if (!ok) ++failures;
    };
    for (const auto& [name, img] : {std::pair{"mc|ours", &a}, std::pair{"mc|mc", &b}, std::pair{"ours|ours", &c}}) {
        const double sd = stddev(*img);
        expect(sd > 10.0, std::string(name) + " is not blank (std of the values " + std::to_string(sd) + " > 10)");
    }
    // Columns away from the divider (the canvas centre) on each side.
    const int mid = a.w / 2, band = 4;
    const double left_ab = mean_abs_diff(a, b, 0, mid - band), right_ab = mean_abs_diff(a, b, mid + band, a.w);
    const double left_ac = mean_abs_diff(a, c, 0, mid - band), right_ac = mean_abs_diff(a, c, mid + band, a.w);
    expect(left_ab < 0.25, "left halves of mc|ours and mc|mc agree (mean |diff| " + std::to_string(left_ab) + " < 0.25)");
    expect(right_ab > 1.0, "right halves of mc|ours and mc|mc differ (mean |diff| " + std::to_string(right_ab) + " > 1)");
    expect(right_ac < 0.25, "right halves of mc|ours and ours|ours agree (mean |diff| " + std::to_string(right_ac) + " < 0.25)");
    expect(left_ac > 1.0, "left halves of mc|ours and ours|ours differ (mean |diff| " + std::to_string(left_ac) + " > 1)");
    return failures == 0 ? 0 : 1;
}

// A G-buffer of one plane facing the camera at depth 1.
void set_flat_gbuffer(bnr::io::ExrImage& e) {
    const std::size_t n = static_cast<std::size_t>(e.width) * static_cast<std::size_t>(e.height);
    const std::vector<float> one(n, 1.0f), zero(n, 0.0f);
    e.set("normal.X", zero);
    e.set("normal.Y", zero);
    e.set("normal.Z", one);
    e.set("depth", one);
}

int write_exr_without_m2(const char* path) {
    const int n = 16;
    bnr::io::ExrImage e;
    e.width = e.height = n;
    const std::vector<float> half(n * n, 0.5f);
    for (const char* ch : {"R", "G", "B"}) e.set(ch, half);
    set_flat_gbuffer(e);
    bnr::io::write_exr(path, e);
    return 0;
}

int write_exr_with_nan(const char* path) {
    const int n = 16;
    bnr::io::ExrImage e;
    e.width = e.height = n;
    const std::vector<float> half(n * n, 0.5f), quarter(n * n, 0.25f);
    for (const char* ch : {"R", "G", "B"}) e.set(ch, half);
    for (const char* ch : {"m2.R", "m2.G", "m2.B"}) e.set(ch, quarter);
    std::vector<float> g = half;
    g[2 * n + 3] = std::nanf("");
    e.set("G", g);
    set_flat_gbuffer(e);
    bnr::io::write_exr(path, e);
    return 0;
}

int exr_differ(const char* a_path, const char* b_path) {
    const bnr::io::ExrImage a = bnr::io::read_exr(a_path), b = bnr::io::read_exr(b_path);
    if (a.width != b.width || a.height != b.height) {
        std::fprintf(stderr, "FAIL: %s and %s differ in size\n", a_path, b_path);
        return 1;
    }
    double diff = 0, sum = 0;
    std::size_t count = 0;
    for (const char* ch : {"R", "G", "B"}) {
        const auto ia = a.channels.find(ch), ib = b.channels.find(ch);
        if (ia == a.channels.end() || ib == b.channels.end()) {
            std::fprintf(stderr, "FAIL: channel %s missing\n", ch);
            return 1;
        }
        for (std::size_t i = 0; i < ia->second.size(); ++i) {
            const double x = ia->second[i], y = ib->second[i];
            if (!std::isfinite(x) || !std::isfinite(y)) {
                std::fprintf(stderr, "FAIL: a non-finite value in channel %s\n", ch);
                return 1;
            }
            diff += std::fabs(x - y);
            sum += std::fabs(x);
            ++count;
        }
    }
    const double rel = sum > 0 ? diff / sum : 0.0;
    std::printf("%s: mean |A - B| / mean |A| = %.4g\n", rel > 1e-4 ? "ok" : "FAIL", rel);
    return rel > 1e-4 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
    const std::string mode = argc > 1 ? argv[1] : "";
    if (mode == "check-split" && argc == 5) return check_split(argv[2], argv[3], argv[4]);
    if (mode == "write-exr-without-m2" && argc == 3) return write_exr_without_m2(argv[2]);
    if (mode == "write-exr-with-nan" && argc == 3) return write_exr_with_nan(argv[2]);
    if (mode == "exr-differ" && argc == 4) return exr_differ(argv[2], argv[3]);
    std::fprintf(stderr, "usage: viewer_test_tool check-split MC_OURS.png MC_MC.png OURS_OURS.png\n"
                         "       viewer_test_tool write-exr-without-m2 OUT.exr\n"
                         "       viewer_test_tool write-exr-with-nan OUT.exr\n"
                         "       viewer_test_tool exr-differ A.exr B.exr\n");
    return 2;
}
