// Benchmark (not a test): the GPU time of every pass of a reconstruction, its wall time, and two
// yardsticks measured in the same run (docs/benchmarks.md).
//   bnr_bench_reconstruct [--sizes 256x256,1920x1080,2560x1440] [--spp 1,4,16,64] [--runs 10]
//                         [--inputs plain,full] [--variants] [--staging] [--reuse] [--json FILE]
//   bnr_bench_reconstruct --write-frame DIR [--sizes WxH] [--spp N]   the "full" frame as EXR files
//   bnr_bench_reconstruct --floor-only [--sizes WxH,...]             the floor alone, in ms
// For each size, N and input set (plain: M1, M2, normal+depth; full: also world positions and the
// directly visible emission, its second moment and a converged emission), after one warm-up run it
// takes the median over `runs` runs of Reconstructor::run: its wall time, and the GPU time of each
// pass from timestamp queries (Reconstructor::set_pass_timing); run() brings back only the colour.
// The yardsticks, per size:
//   floor        a host copy (memcpy) of four RGBA32F images of that size: M1, M2, normal+depth in,
//                the result out (133 MB at 1920x1080);
//   trivial pass one compute pass on the same device that reads M1, M2 and normal+depth once and
//                writes one image (trivial_pass.comp), GPU time.
// --variants adds, per configuration, the passes with scale selection Fixed, without the noise
// balance and without the perceptual fallback; --staging the run's overhead with
// HostTransfer::Staging too (where the default writes mapped images directly); --reuse the passes
// of a live sigma0 change with level reuse (Reconstructor::set_level_reuse: the same frame, sigma0
// alternating between 10% above the default and the default, each run told it is the previous
// frame). Everything is printed as a markdown table; --json writes all medians.
// --write-frame writes the first size's and N's "full" frame in the CLI's generic layout
// (DIR/frame.exr, DIR/gbuffer.exr) for timing `bnr reconstruct` (tests/bench/cli_bench.sh), and
// --floor-only prints the floor of each size (one line "floor WxH: X ms").
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "bnr/bnr.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/synthetic/scene.hpp"
#include "trivial_pass.hpp"

namespace {

struct Options {
    std::vector<std::pair<int, int>> sizes{{256, 256}, {1920, 1080}, {2560, 1440}};
    std::vector<int> spps{1, 4, 16, 64};
    std::vector<std::string> inputs{"plain", "full"};
    int runs = 10;
    bool variants = false;
    bool staging = false;  // also time run() with HostTransfer::Staging
    bool reuse = false;    // also time a sigma0 change with level reuse
    std::string json;
    std::string write_frame;  // a folder: write the frame, do not benchmark
    bool floor_only = false;
};

std::vector<std::string> split(const std::string& s) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    for (std::string item; std::getline(ss, item, ',');)
        if (!item.empty()) out.push_back(item);
    return out;
}

[[noreturn]] void usage(const std::string& problem) {
    std::fprintf(stderr,
                 "bnr_bench_reconstruct: %s\nusage: bnr_bench_reconstruct [--sizes WxH,...] [--spp N,...] [--runs R >= 1] "
                 "[--inputs plain,full] [--variants] [--staging] [--reuse] [--json FILE] | --write-frame DIR | --floor-only\n",
                 problem.c_str());
    std::exit(2);
}

Options parse(int argc, char** argv) {
    Options o;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) usage(a + " needs a value");
            return argv[++i];
        };
        if (a == "--sizes") {
            o.sizes.clear();
            for (const std::string& s : split(value())) {
                int w = 0, h = 0;
                if (std::sscanf(s.c_str(), "%dx%d", &w, &h) != 2 || w < 1 || h < 1 || w > 16384 || h > 16384)
                    usage("bad size '" + s + "' (WxH, 1..16384)");
                o.sizes.push_back({w, h});
            }
        } else if (a == "--spp") {
            o.spps.clear();
            for (const std::string& s : split(value())) {
                const int n = std::atoi(s.c_str());
                if (n < 1 || n > 1 << 20) usage("bad N '" + s + "'");
                o.spps.push_back(n);
            }
        } else if (a == "--runs") {
            o.runs = std::atoi(value().c_str());
            if (o.runs < 1) usage("--runs must be >= 1");
        } else if (a == "--inputs") {
            o.inputs = split(value());
            for (const std::string& s : o.inputs)
                if (s != "plain" && s != "full") usage("bad input set '" + s + "' (plain or full)");
        } else if (a == "--variants") {
            o.variants = true;
        } else if (a == "--reuse") {
            o.reuse = true;
        } else if (a == "--staging") {
            o.staging = true;
        } else if (a == "--json") {
            o.json = value();
        } else if (a == "--write-frame") {
            o.write_frame = value();
        } else if (a == "--floor-only") {
            o.floor_only = true;
        } else {
            usage("unknown argument '" + a + "'");
        }
    }
    if (o.sizes.empty() || o.spps.empty() || o.inputs.empty()) usage("empty list");
    return o;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double ms_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// The floor: a host copy of four RGBA32F images of w x h.
double floor_ms(int w, int h, int runs) {
    const std::size_t n = static_cast<std::size_t>(w) * h * 4 * 4;
    std::vector<float> src(n, 1.0f), dst(n, 0.0f);
    std::vector<double> t;
    for (int i = 0; i <= runs; ++i) {
        src[static_cast<std::size_t>(i) % n] = static_cast<float>(i);
        const auto t0 = std::chrono::steady_clock::now();
        std::memcpy(dst.data(), src.data(), n * sizeof(float));
        const double ms = ms_since(t0);
        if (dst[static_cast<std::size_t>(i) % n] != static_cast<float>(i)) std::abort();  // keeps the copy
        if (i > 0) t.push_back(ms);
    }
    return median(t);
}

// The synthetic scene, and for "full" positions and a visible light's emission.
struct Frame {
    bnr::synthetic::Scene scene;
    bnr::ImageF position, emission, emission_m2, converged_emission;
    bnr::HostFrame host;
};

void make_frame(Frame& f, int w, int h, int spp, bool full) {
    bnr::synthetic::SceneSpec spec;
    spec.width = w;
    spec.height = h;
    spec.spp = spp;
    f.scene = bnr::synthetic::render(spec);
    f.host = {};
    f.host.mean = &f.scene.mean;
    f.host.second_moment = &f.scene.second_moment;
    f.host.normal_depth = &f.scene.normal_depth;
    f.host.spp = static_cast<float>(spp);
    if (!full) return;
    f.position = bnr::ImageF(w, h, 4);
    f.emission = bnr::ImageF(w, h, 4);
    f.emission_m2 = bnr::ImageF(w, h, 4);
    f.converged_emission = bnr::ImageF(w, h, 4);
    const float fw = static_cast<float>(w), fh = static_cast<float>(h);
    const float cx = 0.7f * fw, cy = 0.2f * fh, r = 0.05f * std::min(fw, fh);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float fx = static_cast<float>(x), fy = static_cast<float>(y);
            const std::size_t i = (static_cast<std::size_t>(y) * w + x) * 4;
            const float depth = f.scene.normal_depth.data[i + 3];
            const float px = (fx + 0.5f) / fw - 0.5f, py = (fy + 0.5f) / fh - 0.5f;
            f.position.data[i + 0] = px * depth;
            f.position.data[i + 1] = py * depth;
            f.position.data[i + 2] = depth;
            f.position.data[i + 3] = 1.0f;
            const bool light = std::hypot(fx - cx, fy - cy) < r;
            for (int c = 0; c < 3; ++c) {
                const float e = light ? 20.0f : 0.0f;
                f.emission.data[i + c] = e;
                f.emission_m2.data[i + c] = e * e;
                f.converged_emission.data[i + c] = e;
                if (light) {  // the light's pixels carry its emission in M1 and M2 too
                    const float m1 = f.scene.mean.data[i + c];
                    f.scene.mean.data[i + c] = m1 + e;
                    f.scene.second_moment.data[i + c] += e * e + 2.0f * e * m1;
                }
            }
            for (bnr::ImageF* img : {&f.emission, &f.emission_m2, &f.converged_emission}) img->data[i + 3] = 1.0f;
        }
    f.host.position = &f.position;
    f.host.emission = &f.emission;
    f.host.emission_second_moment = &f.emission_m2;
    f.host.converged_emission = &f.converged_emission;
}

struct Measured {
    double wall_ms = 0.0;       // Reconstructor::run, host wall time
    double gpu_total_ms = 0.0;  // every timed pass, upload and download included
    double passes_ms = 0.0;     // every pass but upload and download: what record() records
    double overhead_ms = 0.0;   // run() around its passes: the median over runs of wall - passes (each from one run)
    std::vector<std::string> order;
    std::map<std::string, double> per_pass;  // medians
};

Measured measure(bnr::Reconstructor& rec, const bnr::HostFrame& f, const bnr::Settings& s, int runs) {
    const bnr::HostOutputs color = bnr::HostOutputs::color_only();  // what a host needs back
    // As a host that runs every frame: the same HostResult each time (no allocation per run).
    bnr::HostResult result;
    rec.run(f, s, color, result);  // warm-up: pipelines and descriptor sets are made at the first use
    std::vector<double> wall, total, passes, overhead;
    std::map<std::string, std::vector<double>> per;
    Measured m;
    for (int i = 0; i < runs; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        rec.run(f, s, color, result);
        wall.push_back(ms_since(t0));
        const bnr::PassTimings t = rec.pass_timings();
        if (!t.available) throw std::runtime_error("pass timings not available after run()");
        total.push_back(t.total_ms);
        passes.push_back(t.total_ms - t.sum("upload") - t.sum("download"));
        overhead.push_back(wall.back() - passes.back());
        for (const bnr::PassTime& p : t.passes) {
            if (i == 0) m.order.push_back(p.name);
            per[p.name].push_back(p.ms);
        }
    }
    m.wall_ms = median(wall);
    m.gpu_total_ms = median(total);
    m.passes_ms = median(passes);
    m.overhead_ms = median(overhead);
    for (auto& [name, v] : per) m.per_pass[name] = median(v);
    return m;
}

// A live sigma0 change: level reuse on, the same frame told to be the previous one, sigma0
// alternating between 1.1 s.sigma0 and s.sigma0. The passes' median, and the levels the runs took
// (their smallest and largest).
struct ReuseMeasured {
    double passes_ms = 0.0;
    int reused_min = 0, reused_max = 0;
};

ReuseMeasured measure_reuse(bnr::Reconstructor& rec, const bnr::HostFrame& f, const bnr::Settings& s, int runs) {
    const bnr::HostOutputs color = bnr::HostOutputs::color_only();
    bnr::HostResult result;
    rec.set_level_reuse(true);
    bnr::HostFrame frame = f;
    rec.run(frame, s, color, result);  // the frame as first reconstructed
    frame.same_as_previous = true;
    std::vector<double> passes;
    ReuseMeasured m{0.0, 1 << 30, 0};
    for (int i = 0; i < runs; ++i) {
        bnr::Settings changed = s;
        if (i % 2 == 0) changed.sigma0 = s.sigma0 * 1.1f;
        rec.run(frame, changed, color, result);
        const bnr::PassTimings t = rec.pass_timings();
        if (!t.available) throw std::runtime_error("pass timings not available after run()");
        passes.push_back(t.total_ms - t.sum("upload") - t.sum("download"));
        m.reused_min = std::min(m.reused_min, rec.reused_levels());
        m.reused_max = std::max(m.reused_max, rec.reused_levels());
    }
    rec.set_level_reuse(false);
    m.passes_ms = median(passes);
    return m;
}

std::string json_escape(const std::string& s) {
    std::string o;
    for (char c : s) o += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
    return o;
}

}  // namespace

// The "full" frame in the CLI's generic layout: frame.exr (moments and the frame's emission),
// gbuffer.exr (normal, depth, position, converged emission).
void write_frame(const Options& o) {
    const auto [w, h] = o.sizes.front();
    Frame f;
    make_frame(f, w, h, o.spps.front(), true);
    bnr::io::ExrImage frame, gbuffer;
    frame.add(f.scene.mean, {"R", "G", "B"});
    frame.add(f.scene.second_moment, {"m2.R", "m2.G", "m2.B"});
    frame.add(f.emission, {"emission.R", "emission.G", "emission.B"});
    frame.add(f.emission_m2, {"m2.emission.R", "m2.emission.G", "m2.emission.B"});
    gbuffer.add(f.scene.normal_depth, {"normal.X", "normal.Y", "normal.Z", "depth"});
    gbuffer.add(f.position, {"position.X", "position.Y", "position.Z"});
    gbuffer.add(f.converged_emission, {"emission.R", "emission.G", "emission.B"});
    bnr::io::write_exr(o.write_frame + "/frame.exr", frame);
    bnr::io::write_exr(o.write_frame + "/gbuffer.exr", gbuffer);
    std::printf("wrote %s/frame.exr and %s/gbuffer.exr (%dx%d, N = %d, positions and emission)\n", o.write_frame.c_str(),
                o.write_frame.c_str(), w, h, o.spps.front());
}

int main(int argc, char** argv) {
    const Options o = parse(argc, argv);
    try {
        if (!o.write_frame.empty()) {
            write_frame(o);
            return 0;
        }
        if (o.floor_only) {
            for (auto [w, h] : o.sizes) std::printf("floor %dx%d: %.2f ms\n", w, h, floor_ms(w, h, std::max(o.runs, 10)));
            return 0;
        }
        auto ctx = bnr::Context::create();
        std::time_t now = std::time(nullptr);
        char date[32];
        std::strftime(date, sizeof date, "%Y-%m-%d", std::gmtime(&now));
        std::printf("device: %s; medians of %d runs after a warm-up; %s\n\n", ctx->device_name().c_str(), o.runs, date);
        std::printf("| size | N | inputs | sigma (px) | levels | floor (ms) | trivial pass (ms) | passes (ms) | passes / floor | "
                    "levels (ms) | remap (ms) | upload + download (ms) | run, wall (ms) | (run - passes) / floor, median of runs |%s%s",
                    o.variants ? " passes, fixed scale (ms) | passes, no noise balance (ms) | passes, no fallback (ms) |" : "",
                    o.staging ? " (run - passes) / floor, staging |" : "");
        if (o.reuse) std::printf(" passes, sigma0 +-10%% with level reuse (ms) | levels reused |");
        std::printf("\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|%s%s%s\n", o.variants ? "---|---|---|" : "",
                    o.staging ? "---|" : "", o.reuse ? "---|---|" : "");
        std::ostringstream js;
        js << "{\n  \"device\": \"" << json_escape(ctx->device_name()) << "\",\n  \"date\": \"" << date
           << "\",\n  \"runs\": " << o.runs << ",\n  \"configs\": [";
        bool first_config = true;
        for (auto [w, h] : o.sizes) {
            const double floor = floor_ms(w, h, std::max(o.runs, 10));
            bnr_bench::TrivialPass trivial(ctx, static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h));
            trivial.run_ms();
            std::vector<double> tt;
            for (int i = 0; i < std::max(o.runs, 10); ++i) tt.push_back(trivial.run_ms());
            const double trivial_ms = median(tt);
            bnr::Reconstructor rec(ctx, static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h));
            rec.set_pass_timing(true);
            for (const std::string& inputs : o.inputs) {
                for (int spp : o.spps) {
                    Frame f;
                    make_frame(f, w, h, spp, inputs == "full");
                    const bnr::Settings s;
                    const bnr::PassPlan plan = bnr::plan_passes(s, static_cast<float>(spp));
                    const Measured m = measure(rec, f.host, s, o.runs);
                    const bool mapped = rec.run_used_mapped_images();
                    Measured staged;
                    if (o.staging) {
                        rec.set_host_transfer(bnr::HostTransfer::Staging);
                        staged = measure(rec, f.host, s, o.runs);
                        rec.set_host_transfer(bnr::HostTransfer::Automatic);
                    }
                    double levels = 0.0;
                    for (auto& [name, ms] : m.per_pass)
                        if (name.rfind("level", 0) == 0) levels += ms;
                    const double remap = m.per_pass.count("remap") ? m.per_pass.at("remap") : 0.0;
                    const double transfer = m.per_pass.at("upload") + m.per_pass.at("download");
                    Measured fixed, no_noise, no_fallback;
                    if (o.variants) {
                        bnr::Settings sf = s;
                        sf.scale_selection = bnr::ScaleSelection::Fixed;
                        fixed = measure(rec, f.host, sf, o.runs);
                        bnr::Settings sn = s;
                        sn.noise_balance_levels = 0;
                        no_noise = measure(rec, f.host, sn, o.runs);
                        bnr::Settings sb = s;
                        sb.fallback_window = 0;
                        no_fallback = measure(rec, f.host, sb, o.runs);
                    }
                    std::printf("| %dx%d | %d | %s | %.2f | %d | %.1f | %.1f | %.1f | %.0f | %.1f | %.1f | %.1f | %.1f | %.1f |", w, h,
                                spp, inputs.c_str(), std::sqrt(plan.max_kernel_variance), plan.levels, floor, trivial_ms,
                                m.passes_ms, m.passes_ms / floor, levels, remap, transfer, m.wall_ms,
                                m.overhead_ms / floor);
                    if (o.variants) std::printf(" %.1f | %.1f | %.1f |", fixed.passes_ms, no_noise.passes_ms, no_fallback.passes_ms);
                    if (o.staging) std::printf(" %.1f |", staged.overhead_ms / floor);
                    ReuseMeasured reused;
                    if (o.reuse) {
                        reused = measure_reuse(rec, f.host, s, o.runs);
                        std::printf(" %.1f | %d-%d |", reused.passes_ms, reused.reused_min, reused.reused_max);
                    }
                    std::printf("\n");
                    std::fflush(stdout);
                    js << (first_config ? "\n" : ",\n") << "    {\"width\": " << w << ", \"height\": " << h << ", \"spp\": " << spp
                       << ", \"inputs\": \"" << inputs << "\", \"sigma_px\": " << std::sqrt(plan.max_kernel_variance)
                       << ", \"levels\": " << plan.levels << ", \"floor_ms\": " << floor << ", \"trivial_pass_ms\": " << trivial_ms
                       << ", \"passes_ms\": " << m.passes_ms << ", \"gpu_total_ms\": " << m.gpu_total_ms
                       << ", \"run_wall_ms\": " << m.wall_ms << ", \"run_overhead_ms\": " << m.overhead_ms
                       << ", \"host_transfer\": \"" << (mapped ? "mapped" : "staging") << "\"" << ", \"levels_ms\": " << levels << ", \"remap_ms\": " << remap
                       << ", \"transfer_ms\": " << transfer;
                    if (o.variants)
                        js << ", \"passes_fixed_scale_ms\": " << fixed.passes_ms
                           << ", \"passes_no_noise_balance_ms\": " << no_noise.passes_ms
                           << ", \"passes_no_fallback_ms\": " << no_fallback.passes_ms;
                    if (o.staging) js << ", \"run_overhead_staging_ms\": " << staged.overhead_ms;
                    if (o.reuse)
                        js << ", \"passes_sigma0_change_reuse_ms\": " << reused.passes_ms << ", \"levels_reused_min\": " << reused.reused_min
                           << ", \"levels_reused_max\": " << reused.reused_max;
                    js << ",\n     \"per_pass_ms\": {";
                    for (std::size_t i = 0; i < m.order.size(); ++i)
                        js << (i ? ", " : "") << "\"" << json_escape(m.order[i]) << "\": " << m.per_pass.at(m.order[i]);
                    js << "}}";
                    first_config = false;
                }
            }
        }
        js << "\n  ]\n}\n";
        if (!o.json.empty()) {
            const std::string tmp = o.json + ".tmp";
            {
                std::ofstream out(tmp);
                out << js.str();
                if (!out) throw std::runtime_error("cannot write " + tmp);
            }
            if (std::rename(tmp.c_str(), o.json.c_str()) != 0) throw std::runtime_error("cannot rename " + tmp + " to " + o.json);
            std::printf("\nwrote %s\n", o.json.c_str());
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bnr_bench_reconstruct: %s\n", e.what());
        return 1;
    }
    return 0;
}
