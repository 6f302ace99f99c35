#pragma once
// Shared pieces of the `bnr` command-line tool: the error channel, messages, output-path checks and
// small image helpers.
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "bnr/analysis/metrics.hpp"
#include "bnr/image.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/mask.hpp"
#include "bnr/settings.hpp"

namespace bnr::cli {

// A problem with the command line itself (a value out of range, an output equal to an input):
// printed as "bnr: error: <message>", exit code 2. Every other failure is a bnr::Error (exit 1).
class UsageError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

void warn(const std::string& message);  // "bnr: warning: ..." on stderr, always
void info(bool quiet, const std::string& message);  // stdout unless quiet

// Refuses an output that is one of the inputs (or another output), or whose folder does not exist.
// `outputs` and `inputs` are (option, path) pairs; empty paths are skipped.
using NamedPaths = std::vector<std::pair<std::string, std::string>>;
void check_outputs(const NamedPaths& outputs, const NamedPaths& inputs);

// The settings options shared by `reconstruct` and `demo`.
struct SettingsOptions {
    std::string preset = "default";
    float sigma0 = 0, sigma_exponent = 0, normal_power = 0, depth_sigma = 0, plane_sigma = 0, albedo_sigma = 0, color_sigma = 0, firefly_ratio = 0;
    int emission_balance_levels = 0, noise_balance_levels = 0, fallback_window = 0, noise_match_blocks = 0;
    float risk_tolerance = 0, energy_tolerance = 0, local_variance_ratio = 0, fallback_confidence = 0;
    std::string channel_mode, mask_offset, marginal, variance_estimate, scale_selection, firefly_scope;
    bool no_variance_correction = false;
    bool bias_correction = false;
    CLI::Option *o_sigma0 = nullptr, *o_sigma_exponent = nullptr, *o_normal_power = nullptr,
                *o_depth_sigma = nullptr, *o_plane_sigma = nullptr, *o_albedo_sigma = nullptr, *o_color_sigma = nullptr, *o_firefly_ratio = nullptr,
                *o_emission_balance_levels = nullptr, *o_risk_tolerance = nullptr, *o_noise_balance_levels = nullptr,
                *o_fallback_window = nullptr, *o_fallback_confidence = nullptr, *o_energy_tolerance = nullptr,
                *o_local_variance_ratio = nullptr, *o_noise_match_blocks = nullptr;
};
void add_settings_options(CLI::App& app, SettingsOptions& o);
// The preset with every option given applied, validated; a bad value is a UsageError.
Settings make_settings(const SettingsOptions& o);

// A number from the command line: finite and within [lo, hi], else a UsageError naming the option.
void check_range(const std::string& option, double value, double lo, double hi);

// Images side by side (same height), separated by `gap` columns of `gap_value`.
ImageF side_by_side(const std::vector<const ImageF*>& images, int gap = 4, float gap_value = 0.0f);

// Pixels with a non-finite value in the first `channels` channels.
std::size_t count_nonfinite(const ImageF& image, int channels);

// Formats a double for JSON (null for NaN / Inf) and for tables.
std::string json_number(double v);
// a / b, NaN when b is 0.
double ratio(double a, double b);
// The ErrorMetrics as one JSON object.
std::string metrics_json(const analysis::ErrorMetrics& m);
std::string fixed(double v, int precision);
std::string json_string(const std::string& s);  // escaped, without the quotes

// Reads a user's mask (--mask) from the EXR channels R,G,B,A (or the first of them present) or Y.
Mask read_mask(const std::string& path);

// The subcommands. parse_only: the callback validates the options and returns (app.hpp).
struct ReconstructOptions;
void add_reconstruct(CLI::App& app, bool parse_only = false);
void add_mask(CLI::App& app, bool parse_only = false);
void add_demo(CLI::App& app, bool parse_only = false);
void add_analyze(CLI::App& app, bool parse_only = false);

}  // namespace bnr::cli
