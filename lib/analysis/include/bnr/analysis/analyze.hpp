#pragma once
// bnr::analysis::analyze: the report of `bnr analyze` (docs/cli.md) on in-memory images: the error
// metrics of one or more images against a reference, per region, as the JSON document the CLI prints.
// Reading files and choosing channels is the caller's part.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bnr/image.hpp"

namespace bnr::analysis {

// The images of one analysis. images, reference and input: the same size and channel count, 1
// channel (luminance) or >= 3 (R, G, B first); the other images: the reference's size.
struct AnalyzeInputs {
    std::vector<ImageF> images;  // >= 1; several: seeds of the same N (metrics averaged, bias added)
    ImageF reference;            // the converged reference
    std::optional<ImageF> input;         // the plain MC input: its metrics and the ratios image / input
    std::optional<ImageF> normal_depth;  // 4 channels, normal X,Y,Z and depth: regions edge, gbuffer_edges,
                                         // radiance_edges, flat
    std::optional<ImageF> emission;      // converged emission (1 or >= 3 channels): region outside_emitters
    std::optional<ImageF> reference_m2;  // the reference's second moments (3 channels, with
                                         // AnalyzeOptions::spp): the whitened LF (wlf)
    // Names written into the JSON ("image", "reference", "input") and put before error messages;
    // image_names is empty (all "") or one per image. gbuffer_name prefixes the errors of
    // normal_depth and emission.
    std::vector<std::string> image_names;
    std::string reference_name, input_name, gbuffer_name;
};

struct AnalyzeOptions {
    int edge_radius = 3;     // edge regions: Euclidean distance (px) to a G-buffer edge or radiance step, >= 0
    int emitter_radius = 2;  // outside_emitters: Chebyshev distance (px) to an emitting pixel, >= 0
    double spp = 0.0;        // the images' sample count N, > 0 when reference_m2 is given ("spp" in the JSON)
};

struct AnalyzeResult {
    std::string json;             // the JSON document, ending in a newline
    std::string table;            // the regions' mse and pmse_s1 (ratios with input) as a markdown table
    std::vector<ImageF> errors;   // luminance_error(images[k], reference), 1 channel each
    ImageF input_error;           // luminance_error(input, reference); empty without input
};

// Regions: "all"; with normal_depth "edge" (= "gbuffer_edges"), "gbuffer_edges", "radiance_edges",
// "flat" (edge_mask, radiance_edge_mask, edge_regions); with emission "outside_emitters"
// (outside_emitters_mask). Per region: the images' mean metrics and statistics, with input its own
// and the ratios, with >= 2 images the bias. Throws bnr::Error for bad inputs (InvalidInput) or
// options (InvalidArgument).
AnalyzeResult analyze(const AnalyzeInputs& inputs, const AnalyzeOptions& options = {});

// The radially averaged power spectra of an analysis's errors (radial_power_spectrum, 64 px tiles):
// image is the mean over the images, input is empty without an input error.
struct AnalyzeSpectra {
    int tile = 0;  // effective_tile(width, height, 64)
    std::vector<double> image, input;
};
AnalyzeSpectra analyze_spectra(const AnalyzeResult& result);

// The spectra as CSV: f_lo,f_hi,frequency,image[,input], one line per bin.
std::string spectra_csv(const AnalyzeSpectra& spectra);

// The spectra plotted by plot_radial_spectra (image blue, input red): RGB bytes, width x height.
std::vector<std::uint8_t> spectra_plot(const AnalyzeSpectra& spectra, int width = 640, int height = 400);

}  // namespace bnr::analysis
