// The spectra of `bnr analyze`: radially averaged power spectra of the errors, as CSV and as a plot.
#include <cstddef>
#include <sstream>
#include <string>
#include <vector>

#include "bnr/analysis/analyze.hpp"
#include "bnr/analysis/metrics.hpp"
#include "bnr/error.hpp"
#include "bnr/analysis/json_text.hpp"

namespace bnr::analysis {

AnalyzeSpectra analyze_spectra(const AnalyzeResult& result) {
    if (result.errors.empty()) throw Error(ErrorCode::InvalidArgument, "analyze_spectra: no error images");
    AnalyzeSpectra s;
    const ImageF& first = result.errors.front();
    s.tile = effective_tile(first.width, first.height, 64);
    for (const ImageF& e : result.errors) {
        const std::vector<double> p = radial_power_spectrum(e, 64);
        if (s.image.empty()) s.image.assign(p.size(), 0.0);
        for (std::size_t b = 0; b < p.size(); ++b) s.image[b] += p[b];
    }
    for (double& v : s.image) v /= static_cast<double>(result.errors.size());
    if (!result.input_error.data.empty()) s.input = radial_power_spectrum(result.input_error, 64);
    return s;
}

std::string spectra_csv(const AnalyzeSpectra& s) {
    const bool have_input = !s.input.empty();
    std::ostringstream csv;
    csv.precision(9);
    csv << "f_lo,f_hi,frequency,image" << (have_input ? ",input" : "") << "\n";
    for (std::size_t b = 0; b < s.image.size(); ++b) {
        const double t = static_cast<double>(s.tile), fb = static_cast<double>(b);
        csv << fb / t << "," << (fb + 1.0) / t << "," << (fb + 0.5) / t << "," << json::number(s.image[b]);
        if (have_input) csv << "," << json::number(b < s.input.size() ? s.input[b] : 0.0);
        csv << "\n";
    }
    return csv.str();
}

std::vector<std::uint8_t> spectra_plot(const AnalyzeSpectra& s, int width, int height) {
    std::vector<PlotCurve> curves;
    curves.push_back({s.image, 31, 119, 180, "image"});                    // blue
    if (!s.input.empty()) curves.push_back({s.input, 214, 39, 40, "input"});  // red
    return plot_radial_spectra(curves, s.tile, width, height);
}

}  // namespace bnr::analysis
