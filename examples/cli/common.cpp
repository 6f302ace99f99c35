#include <limits>
#include "common.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "bnr/analysis/json_text.hpp"
#include "bnr/error.hpp"

namespace bnr::cli {

namespace fs = std::filesystem;

void warn(const std::string& message) { std::cerr << "bnr: warning: " << message << "\n"; }

void info(bool quiet, const std::string& message) {
    if (!quiet) std::cout << message << std::endl;
}

void check_outputs(const NamedPaths& outputs, const NamedPaths& inputs) {
    for (std::size_t i = 0; i < outputs.size(); ++i) {
        const auto& [opt, path] = outputs[i];
        if (path.empty()) continue;
        for (const auto& [in_opt, in_path] : inputs) {
            if (in_path.empty()) continue;
            if (io::same_file(path, in_path))
                throw UsageError(opt + " " + path + " is the same file as the input " + in_opt + " " + in_path +
                                 "; refusing to overwrite an input");
        }
        for (std::size_t j = 0; j < i; ++j) {
            if (!outputs[j].second.empty() && io::same_file(path, outputs[j].second))
                throw UsageError(opt + " and " + outputs[j].first + " name the same file " + path);
        }
        std::error_code ec;
        if (fs::is_directory(path, ec)) throw UsageError(opt + " " + path + " is a directory");
        fs::path dir = fs::path(path).parent_path();
        if (dir.empty()) dir = ".";
        if (!fs::is_directory(dir, ec))
            throw UsageError(opt + " " + path + ": the folder " + dir.string() + " does not exist");
    }
}

void check_range(const std::string& option, double value, double lo, double hi) {
    if (!std::isfinite(value) || value < lo || value > hi) {
        std::ostringstream s;
        s << option << " must be finite and in [" << lo << ", " << hi << "], got " << value;
        throw UsageError(s.str());
    }
}

void add_settings_options(CLI::App& app, SettingsOptions& o) {
    app.add_option("--settings", o.preset,
                   "Settings preset: 'default' (the library's defaults) or 'poster' (the poster's method as "
                   "stated: sigma0 = 64, G-buffer terms only, no variance correction); the options below "
                   "change single members of the preset")
        ->check(CLI::IsMember({"default", "poster"}));
    const Settings d{}, p = Settings::poster();
    auto dflt = [](float a, float b) {
        std::ostringstream t;
        t << " (default " << a << ", poster " << b << ")";
        return t.str();
    };
    o.o_sigma0 = app.add_option("--sigma0", o.sigma0,
                                "Kernel width at N = 1, in pixels: sigma = sigma0 / N^e" + dflt(d.sigma0, p.sigma0));
    o.o_sigma_exponent = app.add_option("--sigma-exponent", o.sigma_exponent,
                                        "The exponent e of N" + dflt(d.sigma_exponent, p.sigma_exponent));
    o.o_normal_power = app.add_option("--normal-power", o.normal_power,
                                      "Normal term max(0, n_p.n_q)^power, 0: off" +
                                          dflt(d.edges.normal_power, p.edges.normal_power));
    o.o_depth_sigma = app.add_option("--depth-sigma", o.depth_sigma,
                                     "Depth term width, used without a position channel (relative distance from the neighbour's tangent plane fitted on inverse depth), 0: off" +
                                         dflt(d.edges.depth_sigma, p.edges.depth_sigma));
    o.o_plane_sigma = app.add_option("--plane-sigma", o.plane_sigma,
                                     "Plane term width, used with a position channel (distance along the mean normal "
                                     "over the distance from the camera), 0: off" +
                                         dflt(d.edges.plane_sigma, p.edges.plane_sigma));
    o.o_albedo_sigma = app.add_option("--albedo-sigma", o.albedo_sigma,
                                      "Albedo term width, 0: off" + dflt(d.edges.albedo_sigma, p.edges.albedo_sigma));
    o.o_color_sigma = app.add_option("--color-sigma", o.color_sigma,
                                     "Noise-normalised luminance term width, 0: off" +
                                         dflt(d.edges.color_sigma, p.edges.color_sigma));
    o.o_firefly_ratio = app.add_option("--firefly-ratio", o.firefly_ratio,
                                       "A pixel brighter than this many times at least 4 of its 8 neighbours is a firefly: "
                                       "it keeps its Monte Carlo value and is not spread, 0: off" +
                                           dflt(d.firefly_ratio, p.firefly_ratio));
    app.add_option("--firefly-scope", o.firefly_scope,
                   std::string("Which pixels the firefly test applies to: single-sample (those with N < 2, which have no "
                               "variance of their own; from N = 2 on the risk estimate decides) or always") +
                       " (default " + name_of(d.firefly_scope) + ")")
        ->check(CLI::IsMember({"single-sample", "always"}));
    o.o_emission_balance_levels =
        app.add_option("--emission-balance-levels", o.emission_balance_levels,
                       "With the frame's and a converged emission: the converged one added back keeps the frame's "
                       "emission energy, each 4x4 block's difference shared among the converged emission within "
                       "8 (2^L - 1) px; 0: added back as it is (default " +
                           std::to_string(d.emission_balance_levels) + ", poster " +
                           std::to_string(p.emission_balance_levels) + ")")
            ->check(CLI::Range(0, 12));
    o.o_noise_balance_levels =
        app.add_option("--noise-balance-levels", o.noise_balance_levels,
                       "With a non-negative marginal: the remap noise sums to zero over each neighbourhood (each 4x4 "
                       "block's noise sum taken off the remapped values within 8 (2^L - 1) px in proportion to them), so "
                       "the output keeps the filtered energy; 0: off (default " +
                           std::to_string(d.noise_balance_levels) + ", poster " + std::to_string(p.noise_balance_levels) + ")")
            ->check(CLI::Range(0, 12));
    app.add_option("--channel-mode", o.channel_mode,
                   std::string("shared (one mask value for R, G, B), decorrelated (mask channels 0, 1, 2) or matched "
                               "(correlated as much as the frame's noise, estimated per pixel)") +
                       " (default " + name_of(d.channel_mode) + ", poster " + name_of(p.channel_mode) + ")")
        ->check(CLI::IsMember({"shared", "decorrelated", "matched"}));
    app.add_option("--variance-estimate", o.variance_estimate,
                   std::string("pooled (sum f M2 - E^2: also counts the signal varying inside the kernel) or within "
                               "(the pixels' own sample variances, pooled at N < 2)") +
                       " (default " + name_of(d.variance_estimate) + ", poster " +
                       name_of(p.variance_estimate) + ")")
        ->check(CLI::IsMember({"pooled", "within"}));
    app.add_option("--marginal", o.marginal,
                   std::string("The remap's marginal: uniform (the poster's, negative where E < sqrt(3 V)), power "
                               "(never negative: the uniform where it stays >= 0, else a power law) or lognormal") +
                       " (default " + name_of(d.marginal) + ", poster " + name_of(p.marginal) + ")")
        ->check(CLI::IsMember({"uniform", "power", "lognormal"}));
    app.add_option("--scale-selection", o.scale_selection,
                   std::string("fixed (every pixel takes the full kernel for its sigma) or risk (each pixel stops "
                               "widening where an unbiased estimate of its filtered mean's bias says it would lose, "
                               "and stays as rendered where even the first level would)") +
                       " (default " + name_of(d.scale_selection) + ", poster " + name_of(p.scale_selection) + ")")
        ->check(CLI::IsMember({"fixed", "risk"}));
    o.o_risk_tolerance = app.add_option("--risk-tolerance", o.risk_tolerance,
                                        "With risk selection: the squared bias, in units of the pixels' own variance over "
                                        "5x5 pixels, from which a pixel stops widening (fully at twice it)" +
                                            dflt(d.risk_tolerance, p.risk_tolerance));
    o.o_fallback_window =
        app.add_option("--fallback-window", o.fallback_window,
                       "The perceptual fallback: over this many pixels around each pixel (odd, 3-255), an unbiased "
                       "estimate compares the eye's view of bnr's error with the Monte Carlo input's, and the "
                       "pixel goes back to the input where bnr would lose; 0: off (default " +
                           std::to_string(d.fallback_window) + ", poster " + std::to_string(p.fallback_window) + ")");
    o.o_fallback_confidence =
        app.add_option("--fallback-confidence", o.fallback_confidence,
                       "The perceptual fallback keeps bnr's output only where its estimated gain exceeds the loss "
                       "by this many standard errors of the gain (large where a few glints hold it); 0: the "
                       "estimate as it is, in [0, 10]" +
                           dflt(d.fallback_confidence, p.fallback_confidence));
    o.o_energy_tolerance =
        app.add_option("--energy-tolerance", o.energy_tolerance,
                       "The energy limit: the output's mean luminance stays within this fraction of the input's "
                       "(0.0025: 0.25%); beyond it the image is scaled to the bound, so the output is never farther "
                       "from the converged image's energy than the input by more than that; 0: off" +
                           dflt(d.energy_tolerance, p.energy_tolerance));
    o.o_local_variance_ratio =
        app.add_option("--local-variance-ratio", o.local_variance_ratio,
                       "Where the kernel's variance estimate and the same over the pixel's 5x5 window differ by "
                       "more than this factor (either way), the remap takes the window's (fully from its square), "
                       "so that one outlier (a firefly, a glint) raises the noise only within 2 px of itself; 0: off" +
                           dflt(d.local_variance_ratio, p.local_variance_ratio));
    o.o_noise_match_blocks =
        app.add_option("--noise-match-blocks", o.noise_match_blocks,
                       "The noise match: over this many 4x4-pixel blocks around each pixel (odd, 1-63), the input's "
                       "realised residual from the filtered mean is compared with what the remap variance expects "
                       "of it, and their ratio (within [1/4, 4]) scales the remap variance, so the output's noise "
                       "has the input's realised level; 0: off (default " +
                           std::to_string(d.noise_match_blocks) + ", poster " + std::to_string(p.noise_match_blocks) + ")");
    app.add_flag("--no-variance-correction", o.no_variance_correction,
                 "Do not subtract the residual noise of the filtered mean from the remap variance");
    app.add_flag("--bias-correction", o.bias_correction,
                 "With scale selection by risk, subtract the filtered mean's estimated squared bias from the "
                 "remap variance too (off by default)");
    app.add_option("--mask-offset", o.mask_offset, "Toroidal offset of the mask in texels, X,Y (default 0,0)");
}

Settings make_settings(const SettingsOptions& o) {
    Settings s = o.preset == "poster" ? Settings::poster() : Settings{};
    if (o.o_sigma0 && o.o_sigma0->count()) s.sigma0 = o.sigma0;
    if (o.o_sigma_exponent && o.o_sigma_exponent->count()) s.sigma_exponent = o.sigma_exponent;
    if (o.o_normal_power && o.o_normal_power->count()) s.edges.normal_power = o.normal_power;
    if (o.o_depth_sigma && o.o_depth_sigma->count()) s.edges.depth_sigma = o.depth_sigma;
    if (o.o_plane_sigma && o.o_plane_sigma->count()) s.edges.plane_sigma = o.plane_sigma;
    if (o.o_albedo_sigma && o.o_albedo_sigma->count()) s.edges.albedo_sigma = o.albedo_sigma;
    if (o.o_color_sigma && o.o_color_sigma->count()) s.edges.color_sigma = o.color_sigma;
    if (o.o_firefly_ratio && o.o_firefly_ratio->count()) s.firefly_ratio = o.firefly_ratio;
    if (o.o_emission_balance_levels && o.o_emission_balance_levels->count())
        s.emission_balance_levels = o.emission_balance_levels;
    // The names were checked by CLI::IsMember; an empty one keeps the preset's.
    parse_name(o.channel_mode, s.channel_mode);
    parse_name(o.variance_estimate, s.variance_estimate);
    parse_name(o.marginal, s.marginal);
    parse_name(o.scale_selection, s.scale_selection);
    parse_name(o.firefly_scope, s.firefly_scope);
    if (o.o_risk_tolerance && o.o_risk_tolerance->count()) s.risk_tolerance = o.risk_tolerance;
    if (o.o_noise_balance_levels && o.o_noise_balance_levels->count()) s.noise_balance_levels = o.noise_balance_levels;
    if (o.o_fallback_window && o.o_fallback_window->count()) s.fallback_window = o.fallback_window;
    if (o.o_fallback_confidence && o.o_fallback_confidence->count()) s.fallback_confidence = o.fallback_confidence;
    if (o.o_energy_tolerance && o.o_energy_tolerance->count()) s.energy_tolerance = o.energy_tolerance;
    if (o.o_local_variance_ratio && o.o_local_variance_ratio->count()) s.local_variance_ratio = o.local_variance_ratio;
    if (o.o_noise_match_blocks && o.o_noise_match_blocks->count()) s.noise_match_blocks = o.noise_match_blocks;
    if (o.no_variance_correction) s.residual_variance_correction = false;
    if (o.bias_correction) s.residual_bias_correction = true;
    if (!o.mask_offset.empty()) {
        long x = 0, y = 0;
        char extra = 0;
        if (std::sscanf(o.mask_offset.c_str(), "%ld,%ld%c", &x, &y, &extra) != 2 || x < -(1L << 30) ||
            x > (1L << 30) || y < -(1L << 30) || y > (1L << 30))
            throw UsageError("--mask-offset expects two integers X,Y, got '" + o.mask_offset + "'");
        s.mask_offset_x = static_cast<std::int32_t>(x);
        s.mask_offset_y = static_cast<std::int32_t>(y);
    }
    try {
        s.validate();
    } catch (const Error& e) {
        throw UsageError(std::string("invalid settings: ") + e.what());
    }
    return s;
}

ImageF side_by_side(const std::vector<const ImageF*>& images, int gap, float gap_value) {
    if (images.empty()) return {};
    const int h = images[0]->height, c = images[0]->channels;
    int w = 0;
    for (const ImageF* im : images) {
        if (im->height != h || im->channels != c)
            throw Error(ErrorCode::InvalidArgument, "side_by_side: images differ in height or channels");
        w += im->width;
    }
    w += gap * static_cast<int>(images.size() - 1);
    ImageF out(w, h, c, gap_value);
    int x0 = 0;
    for (const ImageF* im : images) {
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < im->width; ++x)
                for (int k = 0; k < c; ++k) out.at(x0 + x, y, k) = im->at(x, y, k);
        x0 += im->width + gap;
    }
    return out;
}

std::size_t count_nonfinite(const ImageF& image, int channels) {
    std::size_t n = 0;
    const int cs = std::min(channels, image.channels);
    for (std::size_t i = 0; i < image.pixel_count(); ++i)
        for (int c = 0; c < cs; ++c)
            if (!std::isfinite(image.data[i * image.channels + c])) {
                ++n;
                break;
            }
    return n;
}

std::string json_number(double v) { return analysis::json::number(v); }

std::string fixed(double v, int precision) {
    if (!std::isfinite(v)) return "n/a";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", precision, v);
    return buf;
}

std::string json_string(const std::string& s) { return analysis::json::escape(s); }

double ratio(double a, double b) { return analysis::json::ratio(a, b); }

std::string metrics_json(const analysis::ErrorMetrics& m) { return analysis::json::metrics(m); }

}  // namespace bnr::cli
