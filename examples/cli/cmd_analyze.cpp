// bnr analyze: the error metrics of an image against a reference (and of the MC input, with ratios).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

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

// The ratios image / input; "energy" is the signed relative change of the mean luminance,
// mean_luminance(image) / mean_luminance(input) - 1, not a ratio; "energy_vs_ref_excess" how much
// farther the image's mean luminance is from the reference's than the input's, over the reference's
// (the quality bar: <= 0.003).
std::string ratio_json(const analysis::ErrorMetrics& a, const analysis::ErrorMetrics& b, const analysis::ImageStats& sa,
                       const analysis::ImageStats& sb, const analysis::ImageStats& sr) {
    std::ostringstream s;
    s << "{\"mse\": " << json_number(ratio(a.mse, b.mse)) << ", \"pmse_s1\": " << json_number(ratio(a.pmse_s1, b.pmse_s1))
      << ", \"pmse_s1_48\": " << json_number(ratio(a.pmse_s1_48, b.pmse_s1_48))
      << ", \"pmse_s2\": " << json_number(ratio(a.pmse_s2, b.pmse_s2))
      << ", \"lf_010\": " << json_number(ratio(a.lf_010, b.lf_010))
      << ", \"lf_025\": " << json_number(ratio(a.lf_025, b.lf_025))
      << ", \"hf_lf_db\": " << json_number(a.hf_lf_db - b.hf_lf_db)
      << ", \"energy\": " << json_number(ratio(sa.mean_luminance, sb.mean_luminance) - 1.0)
      << ", \"energy_vs_ref_excess\": "
      << json_number(ratio(std::abs(sa.mean_luminance - sr.mean_luminance) - std::abs(sb.mean_luminance - sr.mean_luminance),
                           sr.mean_luminance))
      << "}";
    return s.str();
}

// metrics_json(m) with the image's own statistics and, when it was computed, the whitened LF added.
std::string metrics_with_wlf(const analysis::ErrorMetrics& m, const analysis::ImageStats& st, double wlf,
                             bool have_wlf) {
    std::string s = metrics_json(m);
    if (s.empty() || s.back() != '}') return s;
    s.pop_back();
    s += ", \"mean_luminance\": " + json_number(st.mean_luminance) +
         ", \"negative_fraction\": " + json_number(st.negative_fraction);
    if (have_wlf) s += ", \"wlf\": " + json_number(wlf);
    return s + "}";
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
    for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
    return s;
}

std::string join_paths(const std::vector<std::string>& paths) {
    std::string s = "[";
    for (std::size_t i = 0; i < paths.size(); ++i) s += (i ? ", \"" : "\"") + json_string(paths[i]) + "\"";
    return s + "]";
}

void run(const Options& o) {
    check_range("--edge-radius", o.edge_radius, 0, 64);
    check_range("--emitter-radius", o.emitter_radius, 0, 64);
    if (o.spp_given) check_range("--spp", o.spp, 1, 1e9);
    NamedPaths inputs = {{"--reference", o.reference}, {"--input", o.input}, {"--gbuffer", o.gbuffer}};
    for (const std::string& p : o.images) inputs.push_back({"--image", p});
    check_outputs({{"--json", o.json}, {"--spectrum-csv", o.spectrum_csv}, {"--spectrum-png", o.spectrum_png},
                   {"--error-exr", o.error_exr}},
                  inputs);

    const ImageF reference = read_colour(o.reference, "--reference");
    std::vector<ImageF> images;
    for (const std::string& p : o.images) {
        images.push_back(read_colour(p, "--image"));
        check_match(images.back(), p, reference, o.reference);
    }
    const bool have_input = !o.input.empty();
    ImageF input;
    if (have_input) {
        input = read_colour(o.input, "--input");
        check_match(input, o.input, reference, o.reference);
    }

    // The signed luminance errors.
    std::vector<ImageF> errors;
    for (const ImageF& im : images) errors.push_back(analysis::luminance_error(im, reference));
    ImageF input_error;
    if (have_input) input_error = analysis::luminance_error(input, reference);

    // Whitened LF: sigma_MC from the reference's second moments and --spp.
    bool have_wlf = false;
    double wlf_image = 0.0, wlf_input = 0.0;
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
            ImageF sigma;
            try {
                sigma = analysis::mc_sigma_luminance(reference, m2, o.spp);
            } catch (const Error& e) {
                throw Error(e.code(), o.reference + ": " + e.what());
            }
            for (const ImageF& e : errors) wlf_image += analysis::whitened_low_frequency_fraction(e, sigma);
            wlf_image /= static_cast<double>(errors.size());
            if (have_input) wlf_input = analysis::whitened_low_frequency_fraction(input_error, sigma);
            have_wlf = true;
        }
    }

    // Regions: the whole image; with --gbuffer normal and depth the G-buffer edges (a G-buffer
    // discontinuity within --edge-radius pixels; "edge" is the same region under its old name), the
    // radiance-only edges (a step of the reference's luminance within --edge-radius pixels, not a
    // G-buffer edge) and the flat rest (neither); with --gbuffer converged emission (emission.R/G/B)
    // the pixels farther than --emitter-radius (Chebyshev) from any emitting pixel.
    std::vector<std::pair<std::string, const ImageF*>> regions = {{"all", nullptr}};
    ImageF edge, outside;
    analysis::EdgeRegions split;
    if (!o.gbuffer.empty()) {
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
            try {
                edge = analysis::edge_mask(nd, o.edge_radius);
            } catch (const Error& e) {
                throw Error(e.code(), o.gbuffer + ": " + e.what());
            }
            split = analysis::edge_regions(edge, analysis::radiance_edge_mask(reference, o.edge_radius));
            regions.push_back({"edge", &edge});
            regions.push_back({"gbuffer_edges", &split.gbuffer_edges});
            regions.push_back({"radiance_edges", &split.radiance_edges});
            regions.push_back({"flat", &split.flat});
        } else {
            warn(o.gbuffer + ": no " + (layout.has(io::Role::Normal) ? "depth" : layout.has(io::Role::Depth) ? "normal" : "normal and depth") +
                 " channels: no regions 'edge' and 'flat' (nor 'gbuffer_edges', 'radiance_edges'), only 'outside_emitters'");
        }
        if (have_emission) {
            const ImageF em = io::gather(files, layout, io::Role::ConvergedEmission, 3);
            try {
                outside = analysis::outside_emitters_mask(em, o.emitter_radius);
            } catch (const Error& e) {
                throw Error(e.code(), o.gbuffer + ": " + e.what());
            }
            regions.push_back({"outside_emitters", &outside});
        }
    }

    std::ostringstream js;
    js << "{\n  \"image\": " << (o.images.size() == 1 ? "\"" + json_string(o.images.front()) + "\"" : join_paths(o.images))
       << ",\n  \"images\": " << o.images.size() << ",\n  \"reference\": \"" << json_string(o.reference) << "\"";
    if (have_input) js << ",\n  \"input\": \"" << json_string(o.input) << "\"";
    if (have_wlf) js << ",\n  \"spp\": " << json_number(o.spp);
    struct Row {
        std::string name;
        std::size_t pixels = 0;
        double mse = 0.0, pmse = 0.0, mse_ratio = 0.0, pmse_ratio = 0.0;
    };
    std::vector<Row> rows;
    for (const auto& [name, region] : regions) {
        std::vector<analysis::ErrorMetrics> per;
        for (const ImageF& e : errors) per.push_back(analysis::error_metrics(e, ImageF(e.width, e.height, 1, 0.0f), region));
        const analysis::ErrorMetrics mi = analysis::average(per);
        // The images' own statistics, averaged over the images like every other metric.
        std::vector<analysis::ImageStats> per_stats;
        for (const ImageF& im : images) per_stats.push_back(analysis::image_stats(im, region));
        const analysis::ImageStats si = analysis::average_stats(per_stats);
        js << ",\n  \"" << name << "\": {\n    \"image\": " << metrics_with_wlf(mi, si, wlf_image, have_wlf);
        analysis::ErrorMetrics mc;
        rows.push_back({name, mi.pixels, mi.mse, mi.pmse_s1, 0.0, 0.0});
        if (have_input) {
            mc = analysis::error_metrics(input_error, ImageF(input_error.width, input_error.height, 1, 0.0f), region);
            rows.back().mse_ratio = ratio(mi.mse, mc.mse);
            rows.back().pmse_ratio = ratio(mi.pmse_s1, mc.pmse_s1);
            const analysis::ImageStats sc = analysis::image_stats(input, region);
            js << ",\n    \"input\": " << metrics_with_wlf(mc, sc, wlf_input, have_wlf) << ",\n    \"ratio\": ";
            std::string r = ratio_json(mi, mc, si, sc, analysis::image_stats(reference, region));
            if (have_wlf) {
                r.pop_back();
                r += ", \"wlf\": " + json_number(ratio(wlf_image, wlf_input)) + "}";
            }
            js << r;
        }
        if (errors.size() > 1) {
            const double b = analysis::bias_pmse(errors, 1.0, region);
            // An unbiased method's seeds still leave their mean with pMSE / K of noise.
            const double floor = mi.pmse_s1 / static_cast<double>(errors.size());
            js << ",\n    \"bias\": {\"pmse_s1\": " << json_number(b) << ", \"noise_floor\": " << json_number(floor);
            if (have_input)
                js << ", \"relative\": " << json_number(ratio(b, mc.pmse_s1))
                   << ", \"noise_floor_relative\": " << json_number(ratio(floor, mc.pmse_s1));
            js << "}";
        }
        js << "\n  }";
    }
    js << "\n}\n";

    // Spectra (64 px tiles, as lf_*): the image curve is the mean over the images.
    if (!o.spectrum_csv.empty() || !o.spectrum_png.empty()) {
        const int tile = analysis::effective_tile(reference.width, reference.height, 64);
        std::vector<double> spec_image;
        for (const ImageF& e : errors) {
            const std::vector<double> s = analysis::radial_power_spectrum(e, 64);
            if (spec_image.empty()) spec_image.assign(s.size(), 0.0);
            for (std::size_t b = 0; b < s.size(); ++b) spec_image[b] += s[b];
        }
        for (double& v : spec_image) v /= static_cast<double>(errors.size());
        std::vector<double> spec_input;
        if (have_input) spec_input = analysis::radial_power_spectrum(input_error, 64);
        if (!o.spectrum_csv.empty()) {
            std::ostringstream csv;
            csv.precision(9);
            csv << "f_lo,f_hi,frequency,image" << (have_input ? ",input" : "") << "\n";
            for (std::size_t b = 0; b < spec_image.size(); ++b) {
                const double t = static_cast<double>(tile), fb = static_cast<double>(b);
                csv << fb / t << "," << (fb + 1.0) / t << "," << (fb + 0.5) / t << "," << json_number(spec_image[b]);
                if (have_input) csv << "," << json_number(spec_input[b]);
                csv << "\n";
            }
            io::write_file_atomic(o.spectrum_csv, csv.str());
            info(o.quiet, "wrote " + o.spectrum_csv);
        }
        if (!o.spectrum_png.empty()) {
            std::vector<analysis::PlotCurve> curves;
            curves.push_back({spec_image, 31, 119, 180, "image"});  // blue
            if (have_input) curves.push_back({spec_input, 214, 39, 40, "input"});  // red
            const int pw = 640, ph = 400;
            io::write_png(o.spectrum_png, pw, ph, 3, analysis::plot_radial_spectra(curves, tile, pw, ph));
            info(o.quiet, "wrote " + o.spectrum_png);
        }
    }
    if (!o.error_exr.empty()) {
        io::ExrImage ex;
        ex.add(errors.front(), {"Y"});
        if (errors.size() > 1) ex.add(analysis::mean_image(errors), {"mean.Y"});
        if (have_input) ex.add(input_error, {"input.Y"});
        io::write_exr(o.error_exr, ex);
        info(o.quiet, "wrote " + o.error_exr);
    }
    if (!o.json.empty()) io::write_file_atomic(o.json, js.str());
    if (!o.quiet && o.table) {
        // The regions' MSE and pMSE (sigma 1 px), and ours / MC with --input, as a markdown table.
        std::ostringstream t;
        t << "| region | pixels | mse | pmse_s1 |" << (have_input ? " mse ratio | pmse_s1 ratio |" : "") << "\n"
          << "|---|---|---|---|" << (have_input ? "---|---|" : "") << "\n";
        for (const Row& r : rows) {
            t << "| " << r.name << " | " << r.pixels << " | " << json_number(r.mse) << " | " << json_number(r.pmse) << " |";
            if (have_input) t << " " << json_number(r.mse_ratio) << " | " << json_number(r.pmse_ratio) << " |";
            t << "\n";
        }
        std::cout << t.str();
    } else if (!o.quiet) {
        std::cout << js.str();
    }
}

}  // namespace

void add_analyze(CLI::App& app) {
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
    sub->callback([o, spp] {
        o->spp_given = spp->count() > 0;
        run(*o);
    });
}

}  // namespace bnr::cli
