// The path tracer example run as a process: its outputs exist and are finite, it is clean under the
// validation layer (with synchronization validation), and its accumulators converge: mean
// luminance agrees across sample counts, seeds, samplers (white / BNDS) and with next-event
// estimation on and off, and M2 >= M1^2 everywhere.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>
#include <sys/wait.h>

#include "bnr/io/exr.hpp"

namespace {

// Luminance plane of the R,G,B channels of an EXR.
std::vector<double> luminance(const bnr::io::ExrImage& img) {
    const auto& r = img.channel("R");
    const auto& g = img.channel("G");
    const auto& b = img.channel("B");
    std::vector<double> y(r.size());
    for (std::size_t i = 0; i < y.size(); ++i) y[i] = 0.2126 * r[i] + 0.7152 * g[i] + 0.0722 * b[i];
    return y;
}

// Fraction of the error's energy left after a 3x3 box blur (wrap-around): about 1/9 for white
// noise, less for blue noise (its energy is at high frequencies).
double low_frequency_fraction(const std::vector<double>& e, int w, int h) {
    double all = 0, low = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double sum = 0;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) sum += e[static_cast<std::size_t>((y + dy + h) % h) * w + (x + dx + w) % w];
            low += (sum / 9) * (sum / 9);
            all += e[static_cast<std::size_t>(y) * w + x] * e[static_cast<std::size_t>(y) * w + x];
        }
    return low / all;
}

struct PtRun {
    int rc = -1;
    std::string output;
    double mean_lum = NAN;
    double bnr_mean_lum = NAN;
    std::string dir;
};

// Runs bnr_pathtracer with `args` on lavapipe; fills rc and output.
PtRun run_pathtracer_command(const std::string& args) {
    PtRun r;
    const std::string cmd = std::string("VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json MESA_SHADER_CACHE_DIR='") +
                            BNR_PATHTRACER_SHADER_CACHE + "' '" + BNR_PATHTRACER_EXE + "' " + args + " 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return r;
    char buf[4096];
    while (std::fgets(buf, sizeof buf, p)) r.output += buf;
    const int status = pclose(p);
    r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

PtRun run_pathtracer(const std::string& name, const std::string& args) {
    const std::string dir = std::string(BNR_PATHTRACER_OUT_DIR) + "/" + name;
    std::filesystem::remove_all(dir);
    PtRun r = run_pathtracer_command("--quiet --out '" + dir + "' " + args);
    r.dir = dir;
    const auto at = r.output.find("stats:");
    if (at != std::string::npos) {
        const auto lum = r.output.find("mean_lum=", at);
        const auto blum = r.output.find("bnr_mean_lum=", at);
        if (lum != std::string::npos) r.mean_lum = std::stod(r.output.substr(lum + 9));
        if (blum != std::string::npos) r.bnr_mean_lum = std::stod(r.output.substr(blum + 13));
    }
    return r;
}

// Every output exists with its channels, every value is finite, M2 >= M1^2 (up to float rounding).
void check_outputs(const PtRun& r, int size) {
    for (const char* f : {"frame.exr", "gbuffer.exr", "bnr.exr", "mc.png", "bnr.png"})
        ASSERT_TRUE(std::filesystem::exists(r.dir + "/" + f)) << f << "\n" << r.output;
    const bnr::io::ExrImage frame = bnr::io::read_exr(r.dir + "/frame.exr");
    const bnr::io::ExrImage gb = bnr::io::read_exr(r.dir + "/gbuffer.exr");
    const bnr::io::ExrImage out = bnr::io::read_exr(r.dir + "/bnr.exr");
    for (const auto* img : {&frame, &gb, &out}) {
        EXPECT_EQ(img->width, size);
        EXPECT_EQ(img->height, size);
        for (const auto& [name, plane] : img->channels)
            for (float v : plane) ASSERT_TRUE(std::isfinite(v)) << name;
    }
    for (const char* c : {"normal.X", "normal.Y", "normal.Z", "depth", "albedo.R", "albedo.G", "albedo.B", "position.X",
                          "position.Y", "position.Z"})
        EXPECT_TRUE(gb.has(c)) << c;
    for (float d : gb.channel("depth")) ASSERT_GT(d, 0.0f);
    int violations = 0;
    for (const char* c : {"R", "G", "B"}) {
        const auto& m1 = frame.channel(c);
        const auto& m2 = frame.channel(std::string("m2.") + c);
        for (std::size_t i = 0; i < m1.size(); ++i) {
            ASSERT_GE(m1[i], 0.0f);
            const double var = double(m2[i]) - double(m1[i]) * m1[i];
            if (var < -1e-4 * std::max(1e-6, double(m2[i]))) ++violations;
        }
    }
    EXPECT_EQ(violations, 0) << "pixels with M2 < M1^2";
    // The frame's visible emission is a part of every sample: 0 <= mean e <= M1, and its share of
    // M2, mean(L^2 - (L - e)^2) = mean(e (2L - e)), lies in [0, M2].
    int emission_violations = 0;
    for (const char* c : {"R", "G", "B"}) {
        const auto& m1 = frame.channel(c);
        const auto& m2 = frame.channel(std::string("m2.") + c);
        const auto& e1 = frame.channel(std::string("emission.") + c);
        const auto& e2 = frame.channel(std::string("m2.emission.") + c);
        for (std::size_t i = 0; i < m1.size(); ++i) {
            const float tol1 = 1e-5f * std::max(1.0f, m1[i]), tol2 = 1e-5f * std::max(1.0f, m2[i]);
            if (e1[i] < 0 || e1[i] > m1[i] + tol1 || e2[i] < -tol2 || e2[i] > m2[i] + tol2) ++emission_violations;
        }
    }
    EXPECT_EQ(emission_violations, 0) << "pixels whose visible emission is not a part of their radiance";
}

void expect_close(double a, double b, double rel, const std::string& what) {
    ASSERT_TRUE(std::isfinite(a) && std::isfinite(b)) << what;
    EXPECT_LT(std::abs(a - b), rel * b) << what << ": " << a << " vs " << b;
}

void validation_run(const std::string& name, const std::string& args) {
    const PtRun r = run_pathtracer("validation_" + name, "--validation --size 32 --spp 7 " + args);
    ASSERT_EQ(r.rc, 0) << r.output;
    EXPECT_NE(r.output.find("validation_messages=0"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("validation:"), std::string::npos) << r.output;
    check_outputs(r, 32);
    EXPECT_GT(r.mean_lum, 0.0);
}

TEST(PathtracerValidation, Cornell) { validation_run("cornell", "--scene cornell"); }
TEST(PathtracerValidation, Fog) { validation_run("fog", "--scene fog"); }
TEST(PathtracerValidation, Caustics) { validation_run("caustics", "--scene caustics"); }
TEST(PathtracerValidation, Textures) { validation_run("textures", "--scene textures"); }
TEST(PathtracerValidation, CornellBnds) { validation_run("cornell_bnds", "--scene cornell --sampler bnds"); }
TEST(PathtracerValidation, CornellNoNee) { validation_run("cornell_no_nee", "--scene cornell --nee off --bnr-every 2"); }
// several frames, each with its reconstruction, in one command buffer
// The emission-only pass (what a renderer's G-buffer pass gives) converges to the expected visible
// emission of the full render's own samples; in the fog only unscattered camera rays see the light,
// which the emission-only pass accounts for with the medium's transmittance.
void expect_emission_pass_matches(const std::string& scene) {
    const PtRun full = run_pathtracer("emission_full_" + scene, "--size 32 --spp 256 --seed 5 --scene " + scene);
    const PtRun only = run_pathtracer("emission_only_" + scene, "--size 32 --spp 64 --seed 6 --emission-only --scene " + scene);
    ASSERT_EQ(full.rc, 0) << full.output;
    ASSERT_EQ(only.rc, 0) << only.output;
    const bnr::io::ExrImage frame = bnr::io::read_exr(full.dir + "/frame.exr");
    double e = 0;
    const auto& r = frame.channel("emission.R");
    const auto& g = frame.channel("emission.G");
    const auto& b = frame.channel("emission.B");
    for (std::size_t i = 0; i < r.size(); ++i) e += 0.2126 * r[i] + 0.7152 * g[i] + 0.0722 * b[i];
    e /= double(r.size());
    ASSERT_GT(e, 0.0);
    expect_close(only.mean_lum, e, scene == "fog" ? 0.05 : 0.02, scene + ": emission-only mean vs the frame's visible emission");
    EXPECT_LT(only.mean_lum, 0.9 * full.mean_lum) << "the emission pass must not contain the reflected light";
}
TEST(Pathtracer, EmissionOnlyPassMatchesVisibleEmissionCornell) { expect_emission_pass_matches("cornell"); }
TEST(Pathtracer, EmissionOnlyPassMatchesVisibleEmissionFog) { expect_emission_pass_matches("fog"); }

TEST(PathtracerValidation, FramesPerSubmit) { validation_run("frames_per_submit", "--scene cornell --frames-per-submit 3"); }

TEST(Pathtracer, ConvergesAcrossSampleCountsSeedsAndSamplers) {
    const PtRun ref = run_pathtracer("converge_ref", "--scene cornell --size 64 --spp 256 --seed 2 --bnr-every 0");
    ASSERT_EQ(ref.rc, 0) << ref.output;
    check_outputs(ref, 64);
    const PtRun white = run_pathtracer("converge_white", "--scene cornell --size 64 --spp 64 --seed 1 --bnr-every 0");
    ASSERT_EQ(white.rc, 0) << white.output;
    check_outputs(white, 64);
    const PtRun bnds = run_pathtracer("converge_bnds", "--scene cornell --size 64 --spp 64 --seed 1 --sampler bnds --bnr-every 0");
    ASSERT_EQ(bnds.rc, 0) << bnds.output;
    check_outputs(bnds, 64);
    expect_close(white.mean_lum, ref.mean_lum, 0.02, "white 64 spp vs 256 spp");
    expect_close(bnds.mean_lum, ref.mean_lum, 0.02, "bnds 64 spp vs white 256 spp");

    // BNDS puts the low-sample-count error at high frequencies: less of its energy survives a blur
    // than with the white sampler (error against the 256 spp reference).
    const auto ref_y = luminance(bnr::io::read_exr(ref.dir + "/frame.exr"));
    double fraction[2] = {0, 0};
    for (int k = 0; k < 2; ++k) {
        const PtRun low = run_pathtracer(k == 0 ? "lowspp_white" : "lowspp_bnds",
                                         std::string("--scene cornell --size 64 --spp 2 --seed 5 --bnr-every 0 --sampler ") +
                                             (k == 0 ? "white" : "bnds"));
        ASSERT_EQ(low.rc, 0) << low.output;
        auto y = luminance(bnr::io::read_exr(low.dir + "/frame.exr"));
        for (std::size_t i = 0; i < y.size(); ++i) y[i] -= ref_y[i];
        fraction[k] = low_frequency_fraction(y, 64, 64);
    }
    std::printf("low-frequency error fraction at 2 spp: white %.4f, bnds %.4f\n", fraction[0], fraction[1]);
    EXPECT_LT(fraction[1], 0.8 * fraction[0]) << "white " << fraction[0] << ", bnds " << fraction[1];

    // bnr moves error, it does not change the mean
    expect_close(ref.bnr_mean_lum, ref.mean_lum, 0.02, "bnr output vs M1");
    expect_close(white.bnr_mean_lum, white.mean_lum, 0.02, "bnr output vs M1");
}

TEST(Pathtracer, NextEventEstimationAgreesWithPlainPathTracing) {
    // (plain path tracing in fog is the noisiest estimator here: a looser bound)
    for (const auto& [scene, tolerance] : {std::pair{"cornell", 0.03}, std::pair{"fog", 0.05}}) {
        const std::string s = scene;
        const PtRun nee = run_pathtracer("nee_on_" + s, "--scene " + s + " --size 32 --spp 128 --seed 3 --bnr-every 0");
        const PtRun plain = run_pathtracer("nee_off_" + s, "--scene " + s + " --size 32 --spp 128 --seed 4 --nee off --bnr-every 0");
        ASSERT_EQ(nee.rc, 0) << nee.output;
        ASSERT_EQ(plain.rc, 0) << plain.output;
        expect_close(plain.mean_lum, nee.mean_lum, tolerance, s + ": NEE off vs on");
    }
}

// `compare` (the main job as a mode of the path tracer): MC, BNDS and MC + bnr at each N against a
// cached converged reference; files present, the table has the three methods at both N, clean under
// validation, and the second run reuses the cached reference.
TEST(PathtracerCompare, WritesComparisonAndReusesCachedReference) {
    const std::string dir = std::string(BNR_PATHTRACER_OUT_DIR) + "/compare";
    std::filesystem::remove_all(dir);
    auto run_compare = [&]() {
        return run_pathtracer_command("compare --validation --size 32 --spp 2,4 --ref-spp 64 --out '" + dir + "'");
    };
    const PtRun first = run_compare();
    ASSERT_EQ(first.rc, 0) << first.output;
    EXPECT_EQ(first.output.find("validation:"), std::string::npos) << first.output;
    EXPECT_NE(first.output.find("reference: 64/64"), std::string::npos) << first.output;
    EXPECT_EQ(first.output.find("reference: cached"), std::string::npos) << first.output;
    for (const char* f : {"reference.exr", "compare_n2.png", "compare_n4.png", "spectra_n2.png", "spectra_n4.png", "mc_n2.exr",
                          "mc_n4.exr", "bnds_n2.exr", "bnds_n4.exr", "ours_n2.exr", "ours_n4.exr"})
        EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f << "\n" << first.output;
    EXPECT_TRUE(std::filesystem::exists(dir + "/cache")) << first.output;
    // the table: one row per N and method, "N method mse pmse_s1 lf_025 ratios..."
    for (const char* n : {"2", "4"})
        for (const char* method : {"mc", "bnds", "ours"}) {
            bool found = false;
            std::size_t at = 0;
            while ((at = first.output.find("\n", at)) != std::string::npos) {
                ++at;
                char row_n[16] = {}, row_m[16] = {};
                double mse = NAN;
                if (std::sscanf(first.output.c_str() + at, "%15s %15s %lf", row_n, row_m, &mse) == 3 &&
                    std::string(row_n) == n && std::string(row_m) == method) {
                    found = true;
                    EXPECT_TRUE(std::isfinite(mse) && mse > 0) << n << " " << method;
                }
            }
            EXPECT_TRUE(found) << "no row for N=" << n << " " << method << "\n" << first.output;
        }
    // metrics.json: a row per N and method with every metric
    {
        FILE* f = std::fopen((dir + "/metrics.json").c_str(), "rb");
        ASSERT_NE(f, nullptr) << "no metrics.json";
        std::string json;
        char buf[4096];
        std::size_t got;
        while ((got = std::fread(buf, 1, sizeof buf, f)) > 0) json.append(buf, got);
        std::fclose(f);
        std::size_t rows = 0;
        for (std::size_t at = 0; (at = json.find("\"method\": ", at)) != std::string::npos; ++at) ++rows;
        EXPECT_EQ(rows, 6u) << json;
        for (const char* key : {"\"mse\"", "\"pmse_s1\"", "\"pmse_s1_48\"", "\"pmse_s2\"", "\"lf_010\"", "\"lf_025\"",
                                "\"hf_lf_db\"", "\"negative_fraction\"", "\"energy\"", "\"method\": \"ours\""})
            EXPECT_NE(json.find(key), std::string::npos) << key << "\n" << json;
        EXPECT_EQ(json.find("nan"), std::string::npos) << json;
    }
    const bnr::io::ExrImage ref = bnr::io::read_exr(dir + "/reference.exr");
    EXPECT_EQ(ref.width, 32);
    for (float v : ref.channel("G")) ASSERT_TRUE(std::isfinite(v));

    const PtRun second = run_compare();
    ASSERT_EQ(second.rc, 0) << second.output;
    EXPECT_NE(second.output.find("reference: cached"), std::string::npos) << second.output;
    EXPECT_EQ(second.output.find("reference: 64/64"), std::string::npos) << second.output;
    EXPECT_EQ(second.output.find("validation:"), std::string::npos) << second.output;
}

#ifdef BNR_CLI_EXE
// The EXRs are the generic layout: `bnr reconstruct` on them gives what the embedded record gave.
// The value of `key` in the metrics.json row of N = n and `method` (NaN when absent).
double metric(const std::string& json, int n, const std::string& method, const std::string& key) {
    const std::string row = "{\"n\": " + std::to_string(n) + ", \"method\": \"" + method + "\"";
    const std::size_t at = json.find(row);
    if (at == std::string::npos) return NAN;
    const std::size_t end = json.find('}', at);
    const std::size_t k = json.find("\"" + key + "\": ", at);
    if (k == std::string::npos || k > end) return NAN;
    return std::strtod(json.c_str() + k + key.size() + 4, nullptr);
}

std::string read_text(const std::string& path) {
    std::string text;
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) return text;
    char buf[4096];
    std::size_t got;
    while ((got = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, got);
    std::fclose(f);
    return text;
}

// The fast quality subset (CI): bnr with its defaults and the emission inputs on the Cornell box
// and the fog at 128x128, N = 4, against a 512 spp reference of the same tracer. The thresholds are
// the quality issue's bars at N = 4 (pMSE <= 0.40 on average, <= 0.85 per case, MSE <= 1.05, no
// negative pixels, and a mean luminance no more than 0.3% of the reference's farther from it than
// MC's) with room for other drivers' rounding: pMSE 0.35 (cornell) and 0.45 (fog), energy 0.5%.
// The energy is judged against the reference: the converged emission added back as it is (the
// default) is closer to it than the frame's noisy emission, and its total differs from the MC
// input's by that input's emission noise (+1.5% in the fog, measured).
void expect_quality(const std::string& scene, double max_pmse_ratio) {
    const std::string dir = std::string(BNR_PATHTRACER_OUT_DIR) + "/quality_" + scene;
    std::filesystem::remove_all(dir);
    const PtRun r = run_pathtracer_command("compare --quiet --scene " + scene + " --size 128 --spp 4 --ref-spp 512 --out '" + dir + "'");
    ASSERT_EQ(r.rc, 0) << r.output;
    const std::string json = read_text(dir + "/metrics.json");
    const double pmse = metric(json, 4, "ours", "pmse_s1") / metric(json, 4, "mc", "pmse_s1");
    const double mse = metric(json, 4, "ours", "mse") / metric(json, 4, "mc", "mse");
    const double lf = metric(json, 4, "ours", "lf_025") / metric(json, 4, "mc", "lf_025");
    std::printf("%s, 128x128, N = 4: pMSE ratio %.3f, MSE ratio %.3f, LF(0.25) ratio %.3f, negative %.4f, energy %+.4f "
                "(farther from the reference than MC by %+.4f)\n",
                scene.c_str(), pmse, mse, lf, metric(json, 4, "ours", "negative_fraction"), metric(json, 4, "ours", "energy"),
                metric(json, 4, "ours", "energy_vs_ref_excess"));
    EXPECT_LT(pmse, max_pmse_ratio) << json;
    EXPECT_LT(mse, 1.05) << json;
    EXPECT_LT(lf, 0.8) << json;
    EXPECT_EQ(metric(json, 4, "ours", "negative_fraction"), 0.0) << json;
    EXPECT_LT(metric(json, 4, "ours", "energy_vs_ref_excess"), 0.005) << json;
}
TEST(PathtracerQuality, CornellAtFourSamples) { expect_quality("cornell", 0.35); }
TEST(PathtracerQuality, FogAtFourSamples) { expect_quality("fog", 0.45); }

// `bnr reconstruct` on the written EXRs (which carry the emission channels when the embedded run
// used them) reproduces the embedded reconstruction.
void expect_offline_matches_embedded(const std::string& name, const std::string& args) {
    const PtRun r = run_pathtracer(name, "--scene cornell --size 48 --spp 8 --bnr-every 0 " + args);
    ASSERT_EQ(r.rc, 0) << r.output;
    const std::string cmd = std::string("VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json '") + BNR_CLI_EXE +
                            "' reconstruct --input '" + r.dir + "/frame.exr' --gbuffer '" + r.dir + "/gbuffer.exr' --spp 8 -o '" +
                            r.dir + "/cli.exr' > '" + r.dir + "/cli.log' 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const bnr::io::ExrImage embedded = bnr::io::read_exr(r.dir + "/bnr.exr");
    const bnr::io::ExrImage offline = bnr::io::read_exr(r.dir + "/cli.exr");
    double max_diff = 0, max_value = 0;
    for (const char* c : {"R", "G", "B"}) {
        const auto& a = embedded.channel(c);
        const auto& b = offline.channel(c);
        ASSERT_EQ(a.size(), b.size());
        for (std::size_t i = 0; i < a.size(); ++i) {
            max_diff = std::max(max_diff, double(std::abs(a[i] - b[i])));
            max_value = std::max(max_value, double(std::abs(a[i])));
        }
    }
    EXPECT_LT(max_diff, 1e-4 * std::max(1.0, max_value)) << "max |embedded - offline| = " << max_diff;
}
TEST(Pathtracer, OfflineReconstructionMatchesEmbedded) { expect_offline_matches_embedded("offline", ""); }
TEST(Pathtracer, OfflineReconstructionMatchesEmbeddedWithoutEmissionInputs) {
    expect_offline_matches_embedded("offline_no_emission", "--emission off");
}
#endif

}  // namespace
