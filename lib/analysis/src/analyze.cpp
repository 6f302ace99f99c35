// The report of `bnr analyze`: per-region metrics of images against a reference, as JSON and a table.
#include "bnr/analysis/analyze.hpp"

#include <cmath>
#include <cstddef>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "bnr/analysis/metrics.hpp"
#include "bnr/error.hpp"
#include "bnr/analysis/json_text.hpp"

namespace bnr::analysis {
namespace {

using json::number;
using json::ratio;

// An error of `fn` with "name: " before its message (unchanged when name is empty).
template <typename F>
auto prefixed(const std::string& name, F&& fn) {
    try {
        return fn();
    } catch (const Error& e) {
        if (name.empty()) throw;
        throw Error(e.code(), name + ": " + e.what());
    }
}

std::string label(const std::string& name, const std::string& fallback) { return name.empty() ? fallback : name; }

void check_size(const ImageF& a, const std::string& na, const ImageF& ref, const std::string& nr) {
    if (a.width != ref.width || a.height != ref.height)
        throw Error(ErrorCode::InvalidInput, "size mismatch: " + na + " is " + std::to_string(a.width) + " x " +
                                                 std::to_string(a.height) + " but " + nr + " is " +
                                                 std::to_string(ref.width) + " x " + std::to_string(ref.height));
}

void check_colour(const ImageF& a, const std::string& na, const ImageF& ref, const std::string& nr) {
    check_size(a, na, ref, nr);
    if (a.channels != ref.channels)
        throw Error(ErrorCode::InvalidInput, na + " has " + std::to_string(a.channels) + " channels but " + nr +
                                                 " has " + std::to_string(ref.channels));
}

void validate(const AnalyzeInputs& in, const AnalyzeOptions& o) {
    if (in.images.empty()) throw Error(ErrorCode::InvalidArgument, "analyze: no images");
    if (!in.image_names.empty() && in.image_names.size() != in.images.size())
        throw Error(ErrorCode::InvalidArgument, "analyze: " + std::to_string(in.image_names.size()) +
                                                    " image names for " + std::to_string(in.images.size()) +
                                                    " images");
    if (o.edge_radius < 0 || o.emitter_radius < 0)
        throw Error(ErrorCode::InvalidArgument, "analyze: edge_radius and emitter_radius must be >= 0, got " +
                                                    std::to_string(o.edge_radius) + " and " +
                                                    std::to_string(o.emitter_radius));
    const std::string ref = label(in.reference_name, "reference");
    for (std::size_t k = 0; k < in.images.size(); ++k)
        check_colour(in.images[k], label(in.image_names.empty() ? "" : in.image_names[k], "image " + std::to_string(k)),
                     in.reference, ref);
    if (in.input) check_colour(*in.input, label(in.input_name, "input"), in.reference, ref);
    if (in.normal_depth) check_size(*in.normal_depth, label(in.gbuffer_name, "normal_depth"), in.reference, ref);
    if (in.emission) check_size(*in.emission, label(in.gbuffer_name, "emission"), in.reference, ref);
    if (in.reference_m2) check_size(*in.reference_m2, "reference_m2", in.reference, ref);
}

// The ratios image / input; "energy" is the signed relative change of the mean luminance,
// mean_luminance(image) / mean_luminance(input) - 1, not a ratio; "energy_vs_ref_excess" how much
// farther the image's mean luminance is from the reference's than the input's, over the reference's
// (the quality bar: <= 0.003).
std::string ratio_json(const ErrorMetrics& a, const ErrorMetrics& b, const ImageStats& sa, const ImageStats& sb,
                       const ImageStats& sr) {
    std::ostringstream s;
    s << "{\"mse\": " << number(ratio(a.mse, b.mse)) << ", \"pmse_s1\": " << number(ratio(a.pmse_s1, b.pmse_s1))
      << ", \"pmse_s1_48\": " << number(ratio(a.pmse_s1_48, b.pmse_s1_48))
      << ", \"pmse_s2\": " << number(ratio(a.pmse_s2, b.pmse_s2))
      << ", \"lf_010\": " << number(ratio(a.lf_010, b.lf_010))
      << ", \"lf_025\": " << number(ratio(a.lf_025, b.lf_025))
      << ", \"hf_lf_db\": " << number(a.hf_lf_db - b.hf_lf_db)
      << ", \"energy\": " << number(ratio(sa.mean_luminance, sb.mean_luminance) - 1.0)
      << ", \"energy_vs_ref_excess\": "
      << number(ratio(std::abs(sa.mean_luminance - sr.mean_luminance) - std::abs(sb.mean_luminance - sr.mean_luminance),
                      sr.mean_luminance))
      << "}";
    return s.str();
}

// json::metrics(m) with the image's own statistics and, when it was computed, the whitened LF added.
std::string metrics_with_wlf(const ErrorMetrics& m, const ImageStats& st, double wlf, bool have_wlf) {
    std::string s = json::metrics(m);
    if (s.empty() || s.back() != '}') return s;
    s.pop_back();
    s += ", \"mean_luminance\": " + number(st.mean_luminance) + ", \"negative_fraction\": " + number(st.negative_fraction);
    if (have_wlf) s += ", \"wlf\": " + number(wlf);
    return s + "}";
}

std::string join_names(const std::vector<std::string>& names) {
    std::string s = "[";
    for (std::size_t i = 0; i < names.size(); ++i) s += (i ? ", \"" : "\"") + json::escape(names[i]) + "\"";
    return s + "]";
}

struct Row {
    std::string name;
    std::size_t pixels = 0;
    double mse = 0.0, pmse = 0.0, mse_ratio = 0.0, pmse_ratio = 0.0;
};

std::string table_text(const std::vector<Row>& rows, bool have_input) {
    std::ostringstream t;
    t << "| region | pixels | mse | pmse_s1 |" << (have_input ? " mse ratio | pmse_s1 ratio |" : "") << "\n"
      << "|---|---|---|---|" << (have_input ? "---|---|" : "") << "\n";
    for (const Row& r : rows) {
        t << "| " << r.name << " | " << r.pixels << " | " << number(r.mse) << " | " << number(r.pmse) << " |";
        if (have_input) t << " " << number(r.mse_ratio) << " | " << number(r.pmse_ratio) << " |";
        t << "\n";
    }
    return t.str();
}

}  // namespace

AnalyzeResult analyze(const AnalyzeInputs& in, const AnalyzeOptions& o) {
    validate(in, o);
    const std::vector<ImageF>& images = in.images;
    const ImageF& reference = in.reference;
    const bool have_input = in.input.has_value();
    std::vector<std::string> names = in.image_names;
    names.resize(images.size());

    // The signed luminance errors.
    AnalyzeResult res;
    std::vector<ImageF>& errors = res.errors;
    for (const ImageF& im : images) errors.push_back(luminance_error(im, reference));
    if (have_input) res.input_error = luminance_error(*in.input, reference);
    const ImageF& input_error = res.input_error;

    // Whitened LF: sigma_MC from the reference's second moments and spp.
    const bool have_wlf = in.reference_m2.has_value();
    double wlf_image = 0.0, wlf_input = 0.0;
    if (have_wlf) {
        const ImageF sigma =
            prefixed(in.reference_name, [&] { return mc_sigma_luminance(reference, *in.reference_m2, o.spp); });
        for (const ImageF& e : errors) wlf_image += whitened_low_frequency_fraction(e, sigma);
        wlf_image /= static_cast<double>(errors.size());
        if (have_input) wlf_input = whitened_low_frequency_fraction(input_error, sigma);
    }

    // Regions: the whole image; with normal and depth the G-buffer edges (a G-buffer discontinuity
    // within edge_radius pixels; "edge" is the same region under its old name), the radiance-only
    // edges (a step of the reference's luminance within edge_radius pixels, not a G-buffer edge) and
    // the flat rest (neither); with emission the pixels farther than emitter_radius (Chebyshev) from
    // any emitting pixel.
    std::vector<std::pair<std::string, const ImageF*>> regions = {{"all", nullptr}};
    ImageF edge, outside;
    EdgeRegions split;
    if (in.normal_depth) {
        edge = prefixed(in.gbuffer_name, [&] { return edge_mask(*in.normal_depth, o.edge_radius); });
        split = edge_regions(edge, radiance_edge_mask(reference, o.edge_radius));
        regions.push_back({"edge", &edge});
        regions.push_back({"gbuffer_edges", &split.gbuffer_edges});
        regions.push_back({"radiance_edges", &split.radiance_edges});
        regions.push_back({"flat", &split.flat});
    }
    if (in.emission) {
        outside = prefixed(in.gbuffer_name, [&] { return outside_emitters_mask(*in.emission, o.emitter_radius); });
        regions.push_back({"outside_emitters", &outside});
    }

    std::ostringstream js;
    js << "{\n  \"image\": " << (names.size() == 1 ? "\"" + json::escape(names.front()) + "\"" : join_names(names))
       << ",\n  \"images\": " << images.size() << ",\n  \"reference\": \"" << json::escape(in.reference_name) << "\"";
    if (have_input) js << ",\n  \"input\": \"" << json::escape(in.input_name) << "\"";
    if (have_wlf) js << ",\n  \"spp\": " << number(o.spp);
    std::vector<Row> rows;
    for (const auto& [name, region] : regions) {
        std::vector<ErrorMetrics> per;
        for (const ImageF& e : errors) per.push_back(error_metrics(e, ImageF(e.width, e.height, 1, 0.0f), region));
        const ErrorMetrics mi = average(per);
        // The images' own statistics, averaged over the images like every other metric.
        std::vector<ImageStats> per_stats;
        for (const ImageF& im : images) per_stats.push_back(image_stats(im, region));
        const ImageStats si = average_stats(per_stats);
        js << ",\n  \"" << name << "\": {\n    \"image\": " << metrics_with_wlf(mi, si, wlf_image, have_wlf);
        ErrorMetrics mc;
        rows.push_back({name, mi.pixels, mi.mse, mi.pmse_s1, 0.0, 0.0});
        if (have_input) {
            mc = error_metrics(input_error, ImageF(input_error.width, input_error.height, 1, 0.0f), region);
            rows.back().mse_ratio = ratio(mi.mse, mc.mse);
            rows.back().pmse_ratio = ratio(mi.pmse_s1, mc.pmse_s1);
            const ImageStats sc = image_stats(*in.input, region);
            js << ",\n    \"input\": " << metrics_with_wlf(mc, sc, wlf_input, have_wlf) << ",\n    \"ratio\": ";
            std::string r = ratio_json(mi, mc, si, sc, image_stats(reference, region));
            if (have_wlf) {
                r.pop_back();
                r += ", \"wlf\": " + number(ratio(wlf_image, wlf_input)) + "}";
            }
            js << r;
        }
        if (errors.size() > 1) {
            const double b = bias_pmse(errors, 1.0, region);
            // An unbiased method's seeds still leave their mean with pMSE / K of noise.
            const double floor = mi.pmse_s1 / static_cast<double>(errors.size());
            js << ",\n    \"bias\": {\"pmse_s1\": " << number(b) << ", \"noise_floor\": " << number(floor);
            if (have_input)
                js << ", \"relative\": " << number(ratio(b, mc.pmse_s1))
                   << ", \"noise_floor_relative\": " << number(ratio(floor, mc.pmse_s1));
            js << "}";
        }
        js << "\n  }";
    }
    js << "\n}\n";
    res.json = js.str();
    res.table = table_text(rows, have_input);
    return res;
}

}  // namespace bnr::analysis
