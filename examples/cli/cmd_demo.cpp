// bnr demo: the whole job on a built-in scene with a known ground truth. Renders the synthetic scene
// at a few sample counts, reconstructs each, writes the EXRs (the inputs in the generic layout, so
// `bnr reconstruct` runs on them), a side-by-side PNG per N and a metrics table.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>

#include "bnr/analysis/metrics.hpp"
#include "bnr/context.hpp"
#include "bnr/error.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/io/png.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr/synthetic/scene.hpp"
#include "common.hpp"

namespace bnr::cli {

namespace {

namespace fs = std::filesystem;

struct Options {
    std::vector<int> spp = {4, 16};
    int size = 256;
    std::uint64_t seed = 1;
    std::string out = "bnr-demo", device, noise = "exponential";
    bool quiet = false;
    SettingsOptions settings;
};

struct Row {
    int n;
    analysis::ErrorMetrics mc, ours;
    double ms;
};

std::string g(double v) {
    if (!std::isfinite(v)) return "n/a";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", v);
    return buf;
}

void run(const Options& o, bool parse_only) {
    check_range("--size", o.size, 16, 4096);
    if (o.spp.empty()) throw UsageError("--spp needs at least one sample count");
    for (int n : o.spp) check_range("--spp", n, 1, 1 << 20);
    const Settings settings = make_settings(o.settings);
    if (parse_only) return;

    std::error_code ec;
    fs::create_directories(o.out, ec);
    if (ec || !fs::is_directory(o.out))
        throw Error(ErrorCode::IoError, o.out + ": cannot create the output folder" + (ec ? ": " + ec.message() : ""));
    const auto file = [&](const std::string& name) { return (fs::path(o.out) / name).string(); };

    ContextOptions co;
    co.device = o.device;
    std::shared_ptr<Context> ctx = Context::create(co);
    info(o.quiet, "device: " + ctx->device_name());
    Reconstructor rec(ctx, static_cast<std::uint32_t>(o.size), static_cast<std::uint32_t>(o.size));

    std::vector<Row> rows;
    bool wrote_common = false;
    for (int n : o.spp) {
        synthetic::SceneSpec spec;
        spec.width = spec.height = o.size;
        spec.spp = n;
        spec.seed = o.seed;
        spec.noise = o.noise == "uniform" ? synthetic::NoiseKind::Uniform : synthetic::NoiseKind::Exponential;
        const synthetic::Scene scene = synthetic::render(spec);

        if (!wrote_common) {
            io::ExrImage gb;
            gb.add(scene.normal_depth, {"normal.X", "normal.Y", "normal.Z", "depth"});
            gb.add(scene.albedo, {"albedo.R", "albedo.G", "albedo.B"});
            io::write_exr(file("gbuffer.exr"), gb);
            io::ExrImage ref;
            ref.add(scene.reference, {"R", "G", "B"});
            io::write_exr(file("reference.exr"), ref);
            wrote_common = true;
        }
        io::ExrImage in;
        in.add(scene.mean, {"R", "G", "B"});
        in.add(scene.second_moment, {"m2.R", "m2.G", "m2.B"});
        const std::string input_path = file("input_" + std::to_string(n) + ".exr");
        io::write_exr(input_path, in);

        HostFrame frame;
        frame.mean = &scene.mean;
        frame.second_moment = &scene.second_moment;
        frame.normal_depth = &scene.normal_depth;
        frame.albedo = &scene.albedo;
        frame.spp = static_cast<float>(n);
        const auto t0 = std::chrono::steady_clock::now();
        const HostResult result = rec.run(frame, settings);
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

        io::ExrImage out;
        out.add(result.color, {"R", "G", "B"});
        io::write_exr(file("output_" + std::to_string(n) + ".exr"), out);
        const ImageF strip = side_by_side({&scene.mean, &result.color, &scene.reference});
        io::write_png_preview(file("compare_" + std::to_string(n) + ".png"), strip, 0.0f);

        rows.push_back({n, analysis::error_metrics(scene.mean, scene.reference),
                        analysis::error_metrics(result.color, scene.reference), ms});
        info(o.quiet, "N = " + std::to_string(n) + ": reconstructed in " + fixed(ms, 1) + " ms");
    }

    if (!o.quiet) {
        std::printf("\n%6s  %10s %10s %7s  %10s %10s %7s  %8s %8s\n", "N", "mse MC", "mse ours", "ratio",
                    "pmse1 MC", "pmse1 ours", "ratio", "lf25 MC", "lf25 ours");
        for (const Row& r : rows)
            std::printf("%6d  %10s %10s %7s  %10s %10s %7s  %8s %8s\n", r.n, g(r.mc.mse).c_str(),
                        g(r.ours.mse).c_str(), g(ratio(r.ours.mse, r.mc.mse)).c_str(), g(r.mc.pmse_s1).c_str(),
                        g(r.ours.pmse_s1).c_str(), g(ratio(r.ours.pmse_s1, r.mc.pmse_s1)).c_str(),
                        g(r.mc.lf_025).c_str(), g(r.ours.lf_025).c_str());
        std::printf("(luminance error against the exact reference; ratio = ours / MC; white noise lf25 ~ 0.196)\n\n");
    }

    std::ostringstream js;
    js << "{\n  \"size\": " << o.size << ",\n  \"device\": \"" << json_string(ctx->device_name()) << "\",\n  \"runs\": [";
    for (std::size_t i = 0; i < rows.size(); ++i) {
        const Row& r = rows[i];
        js << (i ? "," : "") << "\n    {\"spp\": " << r.n << ", \"ms\": " << json_number(r.ms)
           << ",\n     \"mc\": " << metrics_json(r.mc) << ",\n     \"ours\": " << metrics_json(r.ours)
           << ",\n     \"ratio\": {\"mse\": " << json_number(ratio(r.ours.mse, r.mc.mse))
           << ", \"pmse_s1\": " << json_number(ratio(r.ours.pmse_s1, r.mc.pmse_s1))
           << ", \"lf_025\": " << json_number(ratio(r.ours.lf_025, r.mc.lf_025)) << "}}";
    }
    js << "\n  ]\n}\n";
    io::write_file_atomic(file("metrics.json"), js.str());

    info(o.quiet, "wrote " + o.out + "/: gbuffer.exr, reference.exr, input_N.exr, output_N.exr, compare_N.png "
                  "(MC | ours | reference), metrics.json");
    info(o.quiet, "try: bnr reconstruct --input " + file("input_" + std::to_string(o.spp.front()) + ".exr") +
                      " --gbuffer " + file("gbuffer.exr") + " --spp " + std::to_string(o.spp.front()) +
                      " -o out.exr --preview out.png");
}

}  // namespace

void add_demo(CLI::App& app, bool parse_only) {
    auto o = std::make_shared<Options>();
    CLI::App* sub = app.add_subcommand("demo", "Render the built-in synthetic scene, reconstruct it, report metrics");
    sub->add_option("--spp", o->spp, "Sample counts, comma-separated")->delimiter(',')->capture_default_str();
    sub->add_option("--size", o->size, "Image width and height")->capture_default_str();
    sub->add_option("--out", o->out, "Output folder (created if missing)")->capture_default_str();
    sub->add_option("--seed", o->seed, "Random seed of the synthetic render")->capture_default_str();
    sub->add_option("--noise", o->noise, "Per-sample noise: exponential (heavy-tailed) or uniform")
        ->check(CLI::IsMember({"exponential", "uniform"}))
        ->capture_default_str();
    add_settings_options(*sub, o->settings);
    sub->add_option("--device", o->device, "Vulkan device: case-insensitive substring of its name");
    sub->add_flag("--quiet,-q", o->quiet, "Print nothing but warnings and errors");
    sub->callback([o, parse_only] { run(*o, parse_only); });
}

}  // namespace bnr::cli
