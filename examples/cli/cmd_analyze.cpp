// bnr analyze: reads the images, picks their channels, and writes what analysis::analyze reports.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <iostream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "bnr/analysis/analyze.hpp"
#include "bnr/analysis/metrics.hpp"
#include "bnr/error.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/io/layout.hpp"
#include "bnr/io/png.hpp"
#include "common.hpp"

namespace bnr::cli {

namespace {

struct Options {
    std::vector<std::string> images;
    std::string reference, input, gbuffer, json, spectrum_csv, spectrum_png, error_exr;
    double spp = 0.0;
    bool spp_given = false;
    int edge_radius = 3;
    int emitter_radius = 2;
    bool quiet = false;
    bool table = false;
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
        for (const std::string& n : exr.channel_names()) have += (have.empty() ? "" : ", ") + io::printable(n);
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

// Channels that look like an emission (emission.X, <prefix>.emit.X, ...; not second moments): used
// to report an incomplete set instead of silently leaving out the region outside_emitters.
std::vector<std::string> emission_like_channels(const io::ExrImage& exr) {
    std::vector<std::string> found;
    for (const std::string& name : exr.channel_names()) {
        std::string l = name;
        std::transform(l.begin(), l.end(), l.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
        if (l.rfind("m2.", 0) == 0 || l.rfind("m2_", 0) == 0) continue;
        const std::size_t dot = l.rfind('.');
        if (dot == std::string::npos || dot == 0) continue;
        const std::string stem = l.substr(0, dot);
        const std::size_t d2 = stem.rfind('.');
        const std::string last = d2 == std::string::npos ? stem : stem.substr(d2 + 1);
        if (last == "emission" || last == "emit" || last == "emitted") found.push_back(name);
    }
    return found;
}

std::string join_names(const std::vector<std::string>& names) {
    std::string s;
    for (const std::string& n : names) s += (s.empty() ? "" : ", ") + io::printable(n);
    return s;
}

void run(const Options& o, bool parse_only) {
    check_range("--edge-radius", o.edge_radius, 0, 64);
    check_range("--emitter-radius", o.emitter_radius, 0, 64);
    if (o.spp_given) check_range("--spp", o.spp, 1, 1e9);
    NamedPaths inputs = {{"--reference", o.reference}, {"--input", o.input}, {"--gbuffer", o.gbuffer}};
    for (const std::string& p : o.images) inputs.push_back({"--image", p});
    check_outputs({{"--json", o.json}, {"--spectrum-csv", o.spectrum_csv}, {"--spectrum-png", o.spectrum_png},
                   {"--error-exr", o.error_exr}},
                  inputs);
    if (parse_only) return;

    analysis::AnalyzeInputs in;
    in.reference = read_colour(o.reference, "--reference");
    in.reference_name = o.reference;
    const ImageF& reference = in.reference;
    for (const std::string& p : o.images) {
        in.images.push_back(read_colour(p, "--image"));
        check_match(in.images.back(), p, reference, o.reference);
    }
    in.image_names = o.images;
    if (!o.input.empty()) {
        in.input = read_colour(o.input, "--input");
        check_match(*in.input, o.input, reference, o.reference);
        in.input_name = o.input;
    }

    // Whitened LF: sigma_MC from the reference's second moments and --spp.
    {
        const io::ExrImage ref_exr = io::read_exr_header(o.reference);
        const bool moments = ref_exr.has("m2.R") && ref_exr.has("m2.G") && ref_exr.has("m2.B") && reference.channels == 3;
        if (o.spp_given && !moments)
            warn("--spp is given but " + o.reference +
                 " has no second moments (m2.R, m2.G, m2.B next to R, G, B): no whitened LF (wlf)");
        if (o.spp_given && moments) {
            const io::ExrImage full = io::read_exr(o.reference);
            ImageF m2(reference.width, reference.height, 3);
            const char* names[3] = {"m2.R", "m2.G", "m2.B"};
            for (int c = 0; c < 3; ++c) {
                const std::vector<float>& plane = full.channel(names[c]);
                for (std::size_t i = 0; i < plane.size(); ++i) m2.data[i * 3 + static_cast<std::size_t>(c)] = plane[i];
            }
            in.reference_m2 = std::move(m2);
        }
    }

    // Regions (analysis::analyze): with --gbuffer normal and depth the edge regions, with converged
    // emission (emission.R/G/B) the region outside_emitters.
    if (!o.gbuffer.empty()) {
        in.gbuffer_name = o.gbuffer;
        const io::ExrImage gb = io::read_exr(o.gbuffer);
        if (gb.width != reference.width || gb.height != reference.height)
            throw Error(ErrorCode::InvalidInput, "size mismatch: " + o.reference + " is " +
                                                     std::to_string(reference.width) + " x " +
                                                     std::to_string(reference.height) + " but " + o.gbuffer + " is " +
                                                     std::to_string(gb.width) + " x " + std::to_string(gb.height));
        const std::vector<io::LayoutFile> files = {{o.gbuffer, io::FileKind::GBuffer, &gb}};
        io::LayoutOptions lo;
        lo.required = {};
        io::Layout layout = io::resolve_layout(files, lo);
        const bool have_emission = layout.has(io::Role::ConvergedEmission);
        if (!have_emission) {
            const std::vector<std::string> partial = emission_like_channels(gb);
            if (!partial.empty()) {
                std::vector<std::string> missing;
                for (const char* n : {"emission.R", "emission.G", "emission.B"})
                    if (!gb.has(n)) missing.push_back(n);
                throw Error(ErrorCode::InvalidInput,
                            o.gbuffer + ": incomplete emission channels: has " + join_names(partial) +
                                " but the region outside_emitters needs emission.R, emission.G and emission.B" +
                                (missing.empty() ? std::string() : " (missing " + join_names(missing) + ")") +
                                "; the file has " + join_names(gb.channel_names()));
            }
            // Without emission, normal and depth are required (the message names what is missing).
            lo.required = {io::Role::Normal, io::Role::Depth};
            try {
                layout = io::resolve_layout(files, lo);
            } catch (const Error& e) {
                throw Error(e.code(), std::string(e.what()) +
                                          "\n  (--gbuffer needs normal and depth for the regions edge and flat, "
                                          "or emission.R, emission.G, emission.B for outside_emitters)");
            }
        }
        if (layout.has(io::Role::Normal) && layout.has(io::Role::Depth)) {
            const ImageF n = io::gather(files, layout, io::Role::Normal, 3);
            const ImageF d = io::gather(files, layout, io::Role::Depth, 1);
            ImageF nd(n.width, n.height, 4);
            for (std::size_t i = 0; i < nd.pixel_count(); ++i) {
                for (int c = 0; c < 3; ++c) nd.data[i * 4 + static_cast<std::size_t>(c)] = n.data[i * 3 + static_cast<std::size_t>(c)];
                nd.data[i * 4 + 3] = d.data[i];
            }
            in.normal_depth = std::move(nd);
        } else {
            warn(o.gbuffer + ": no " + (layout.has(io::Role::Normal) ? "depth" : layout.has(io::Role::Depth) ? "normal" : "normal and depth") +
                 " channels: no regions 'edge' and 'flat' (nor 'gbuffer_edges', 'radiance_edges'), only 'outside_emitters'");
        }
        if (have_emission) in.emission = io::gather(files, layout, io::Role::ConvergedEmission, 3);
    }

    analysis::AnalyzeOptions ao;
    ao.edge_radius = o.edge_radius;
    ao.emitter_radius = o.emitter_radius;
    ao.spp = o.spp;
    const analysis::AnalyzeResult r = analysis::analyze(in, ao);

    // Spectra (64 px tiles, as lf_*): the image curve is the mean over the images.
    if (!o.spectrum_csv.empty() || !o.spectrum_png.empty()) {
        const analysis::AnalyzeSpectra spectra = analysis::analyze_spectra(r);
        if (!o.spectrum_csv.empty()) {
            io::write_file_atomic(o.spectrum_csv, analysis::spectra_csv(spectra));
            info(o.quiet, "wrote " + o.spectrum_csv);
        }
        if (!o.spectrum_png.empty()) {
            const int pw = 640, ph = 400;
            io::write_png(o.spectrum_png, pw, ph, 3, analysis::spectra_plot(spectra, pw, ph));
            info(o.quiet, "wrote " + o.spectrum_png);
        }
    }
    if (!o.error_exr.empty()) {
        io::ExrImage ex;
        ex.add(r.errors.front(), {"Y"});
        if (r.errors.size() > 1) ex.add(analysis::mean_image(r.errors), {"mean.Y"});
        if (in.input) ex.add(r.input_error, {"input.Y"});
        io::write_exr(o.error_exr, ex);
        info(o.quiet, "wrote " + o.error_exr);
    }
    if (!o.json.empty()) io::write_file_atomic(o.json, r.json);
    if (!o.quiet && o.table) {
        // The regions' MSE and pMSE (sigma 1 px), and ours / MC with --input, as a markdown table.
        std::cout << r.table;
    } else if (!o.quiet) {
        std::cout << r.json;
    }
}

}  // namespace

void add_analyze(CLI::App& app, bool parse_only) {
    auto o = std::make_shared<Options>();
    CLI::App* sub = app.add_subcommand("analyze", "Error metrics of an image against a reference (JSON)");
    sub->add_option("--image", o->images,
                    "The image to measure (EXR, R,G,B or Y); repeat it for several seeds of the same N: the "
                    "metrics are averaged and the bias is added")
        ->required()
        ->take_all();
    sub->add_option("--reference", o->reference, "The converged reference (EXR, R,G,B or Y)")->required();
    sub->add_option("--input", o->input, "The plain MC input: its metrics and the ratios image / input are added");
    sub->add_option("--gbuffer", o->gbuffer,
                    "G-buffer EXR: normal and depth add the regions 'gbuffer_edges' (also as 'edge'), "
                    "'radiance_edges' (steps of the reference's luminance away from G-buffer edges) and 'flat' "
                    "(neither), converged emission (emission.R/G/B) adds 'outside_emitters', beside 'all'");
    sub->add_option("--edge-radius", o->edge_radius,
                    "Edge regions: pixels within this Euclidean distance of a G-buffer edge or of a radiance step")
        ->capture_default_str();
    sub->add_option("--emitter-radius", o->emitter_radius,
                    "Region outside_emitters: the pixels farther than this (Chebyshev distance, pixels) from "
                    "any pixel whose G-buffer emission luminance is > 0")
        ->capture_default_str();
    CLI::Option* spp = sub->add_option("--spp", o->spp,
                                       "The images' sample count N: with second moments m2.R,G,B in the reference, "
                                       "adds the whitened LF (wlf)");
    sub->add_option("--json", o->json, "Also write the JSON to this file");
    sub->add_option("--spectrum-csv", o->spectrum_csv, "Write the radially averaged power spectra as CSV");
    sub->add_option("--spectrum-png", o->spectrum_png, "Write a plot of the radially averaged power spectra (PNG)");
    sub->add_option("--error-exr", o->error_exr, "Write the signed luminance error as EXR (Y, mean.Y, input.Y)");
    sub->add_flag("--table", o->table,
                  "Print a markdown table of every region's MSE and pMSE (and ratios with --input) instead of the "
                  "JSON (--json still writes the JSON)");
    sub->add_flag("--quiet,-q", o->quiet, "Do not print the JSON (nor the table)");
    sub->callback([o, spp, parse_only] {
        o->spp_given = spp->count() > 0;
        run(*o, parse_only);
    });
}

}  // namespace bnr::cli
