// bnr analyze: the error metrics of an image against a reference (and of the MC input, with ratios).
#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>

#include "bnr/analysis/metrics.hpp"
#include "bnr/error.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/io/layout.hpp"
#include "common.hpp"

namespace bnr::cli {

namespace {

struct Options {
    std::string image, reference, input, gbuffer, json;
    int edge_radius = 3;
    bool quiet = false;
};

// The colour of an EXR: R,G,B (a 3-channel image), or Y alone (1 channel, taken as luminance).
ImageF read_colour(const std::string& path, const std::string& option) {
    const io::ExrImage exr = io::read_exr(path);
    std::vector<std::string> names;
    if (exr.has("R") && exr.has("G") && exr.has("B"))
        names = {"R", "G", "B"};
    else if (exr.has("Y"))
        names = {"Y"};
    else {
        std::string have;
        for (const std::string& n : exr.channel_names()) have += (have.empty() ? "" : ", ") + n;
        throw Error(ErrorCode::InvalidInput, path + " (" + option + "): needs channels R,G,B or Y; the file has " + have);
    }
    ImageF im(exr.width, exr.height, static_cast<int>(names.size()));
    for (std::size_t c = 0; c < names.size(); ++c) {
        const std::vector<float>& plane = exr.channel(names[c]);
        for (std::size_t i = 0; i < plane.size(); ++i) {
            const float v = plane[i];
            if (!std::isfinite(v)) {
                const int w = exr.width;
                throw Error(ErrorCode::InvalidInput,
                            path + ": channel " + names[c] + " is not finite at pixel (x=" +
                                std::to_string(static_cast<int>(i % static_cast<std::size_t>(w))) + ", y=" +
                                std::to_string(static_cast<int>(i / static_cast<std::size_t>(w))) + ")");
            }
            im.data[i * names.size() + c] = v;
        }
    }
    return im;
}

void check_match(const ImageF& a, const std::string& pa, const ImageF& b, const std::string& pb) {
    if (a.width != b.width || a.height != b.height)
        throw Error(ErrorCode::InvalidInput, "size mismatch: " + pa + " is " + std::to_string(a.width) + " x " +
                                                 std::to_string(a.height) + " but " + pb + " is " +
                                                 std::to_string(b.width) + " x " + std::to_string(b.height));
    if (a.channels != b.channels)
        throw Error(ErrorCode::InvalidInput, pa + " has " + (a.channels == 3 ? "R,G,B" : "Y only") + " but " + pb +
                                                 " has " + (b.channels == 3 ? "R,G,B" : "Y only"));
}

std::string ratio_json(const analysis::ErrorMetrics& a, const analysis::ErrorMetrics& b) {
    std::ostringstream s;
    s << "{\"mse\": " << json_number(ratio(a.mse, b.mse)) << ", \"pmse_s1\": " << json_number(ratio(a.pmse_s1, b.pmse_s1))
      << ", \"pmse_s1_48\": " << json_number(ratio(a.pmse_s1_48, b.pmse_s1_48))
      << ", \"pmse_s2\": " << json_number(ratio(a.pmse_s2, b.pmse_s2))
      << ", \"lf_010\": " << json_number(ratio(a.lf_010, b.lf_010))
      << ", \"lf_025\": " << json_number(ratio(a.lf_025, b.lf_025))
      << ", \"hf_lf_db\": " << json_number(a.hf_lf_db - b.hf_lf_db) << "}";
    return s.str();
}

void run(const Options& o) {
    check_range("--edge-radius", o.edge_radius, 0, 64);
    NamedPaths inputs = {{"--image", o.image}, {"--reference", o.reference}, {"--input", o.input}, {"--gbuffer", o.gbuffer}};
    check_outputs({{"--json", o.json}}, inputs);

    const ImageF image = read_colour(o.image, "--image");
    const ImageF reference = read_colour(o.reference, "--reference");
    check_match(image, o.image, reference, o.reference);
    ImageF input;
    if (!o.input.empty()) {
        input = read_colour(o.input, "--input");
        check_match(input, o.input, reference, o.reference);
    }

    // Regions: the whole image, and with --gbuffer the edge pixels (G-buffer discontinuity within
    // --edge-radius pixels) and the flat rest.
    std::vector<std::pair<std::string, const ImageF*>> regions = {{"all", nullptr}};
    ImageF edge, flat;
    if (!o.gbuffer.empty()) {
        const io::ExrImage gb = io::read_exr(o.gbuffer);
        const std::vector<io::LayoutFile> files = {{o.gbuffer, io::FileKind::GBuffer, &gb}};
        io::LayoutOptions lo;
        lo.required = {io::Role::Normal, io::Role::Depth};
        const io::Layout layout = io::resolve_layout(files, lo);
        const ImageF n = io::gather(files, layout, io::Role::Normal, 3);
        const ImageF d = io::gather(files, layout, io::Role::Depth, 1);
        if (n.width != image.width || n.height != image.height)
            throw Error(ErrorCode::InvalidInput, "size mismatch: " + o.image + " is " + std::to_string(image.width) +
                                                     " x " + std::to_string(image.height) + " but " + o.gbuffer +
                                                     " is " + std::to_string(n.width) + " x " + std::to_string(n.height));
        ImageF nd(n.width, n.height, 4);
        for (std::size_t i = 0; i < nd.pixel_count(); ++i) {
            for (int c = 0; c < 3; ++c) nd.data[i * 4 + c] = n.data[i * 3 + c];
            nd.data[i * 4 + 3] = d.data[i];
        }
        try {
            edge = analysis::edge_mask(nd, o.edge_radius);
        } catch (const Error& e) {
            throw Error(e.code(), o.gbuffer + ": " + e.what());
        }
        flat = edge;
        for (float& v : flat.data) v = v > 0.5f ? 0.0f : 1.0f;
        regions.push_back({"edge", &edge});
        regions.push_back({"flat", &flat});
    }

    std::ostringstream js;
    js << "{\n  \"image\": \"" << json_string(o.image) << "\",\n  \"reference\": \"" << json_string(o.reference) << "\"";
    if (!o.input.empty()) js << ",\n  \"input\": \"" << json_string(o.input) << "\"";
    for (const auto& [name, region] : regions) {
        const analysis::ErrorMetrics mi = analysis::error_metrics(image, reference, region);
        js << ",\n  \"" << name << "\": {\n    \"image\": " << metrics_json(mi);
        if (!o.input.empty()) {
            const analysis::ErrorMetrics mc = analysis::error_metrics(input, reference, region);
            js << ",\n    \"input\": " << metrics_json(mc) << ",\n    \"ratio\": " << ratio_json(mi, mc);
        }
        js << "\n  }";
    }
    js << "\n}\n";
    if (!o.json.empty()) io::write_file_atomic(o.json, js.str());
    if (!o.quiet) std::cout << js.str();
}

}  // namespace

void add_analyze(CLI::App& app) {
    auto o = std::make_shared<Options>();
    CLI::App* sub = app.add_subcommand("analyze", "Error metrics of an image against a reference (JSON)");
    sub->add_option("--image", o->image, "The image to measure (EXR, R,G,B or Y)")->required();
    sub->add_option("--reference", o->reference, "The converged reference (EXR, R,G,B or Y)")->required();
    sub->add_option("--input", o->input, "The plain MC input: its metrics and the ratios image / input are added");
    sub->add_option("--gbuffer", o->gbuffer,
                    "G-buffer EXR (normal, depth): adds the regions 'edge' and 'flat' beside 'all'");
    sub->add_option("--edge-radius", o->edge_radius, "Edge region: pixels within this distance of a G-buffer edge")
        ->capture_default_str();
    sub->add_option("--json", o->json, "Also write the JSON to this file");
    sub->add_flag("--quiet,-q", o->quiet, "Do not print the JSON");
    sub->callback([o] { run(*o); });
}

}  // namespace bnr::cli
