#include "options.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace bnr::viewer {
namespace {

constexpr const char* kUsage = R"(usage: bnr_viewer [source] [settings] [automation]
source (default: live path tracing of --scene):
  --scene NAME            example scene of the path tracer (cornell, ...; an unknown name lists them)
  --sampler white|bnds    plain MC or blue-noise dithered sampling      (white)
  --size N                image size N x N                               (512)
  --seed S  --max-depth D                                                (1, 6)
  --target N              stop tracing at N samples per pixel (0: never) (0)
  --paused                start paused
  --reference FILE.exr    reference (R,G,B); default: the compare cache, if it has one
  --reference-cache DIR   bnr_pathtracer compare's cache                 (bnr-compare/cache)
  --reference-spp N       samples of a reference rendered in the viewer  (1024)
  --render-reference      render that reference at start if neither the file nor the cache has
                          one (a second tracer: white sampler, seed + 7919; then cached)
  --input FILE.exr        EXR input instead (the CLI's layouts); a run of '#' in the name
                          is a frame number: frame_####.exr is a sequence
  --gbuffer FILE.exr      G-buffer file (may be a sequence too)
  --spp N                 sample count of the EXR input (default: its spp channel)
  --channels role=NAME    channel override, as in the CLI (repeatable)
settings:
  --sigma0 S  --sigma-exponent E  --normal-power P  --plane-sigma S  --depth-sigma S
  --albedo-sigma S  --color-sigma S  --channel-mode shared|decorrelated|matched
  --variance-estimate pooled|within  --poster
  --no-variance-correction  --bias-correction  --mask-size N  --mask-seed S  --mask-offset X,Y  --mask-offset-per-frame
  --marginal uniform|power|lognormal (power)  --firefly-ratio R (0: off; 32)
  --firefly-scope single-sample|always (single-sample: only pixels with N < 2)
  --emission-balance-levels L (0: the converged emission added back as it is)
  --scale-selection risk|fixed (risk)  --risk-tolerance T (1)  --noise-balance-levels L (3)
  --fallback-window W (33, odd; 0: off)  --fallback-confidence C (0.25; 0: the estimate as it is)
  --energy-tolerance T (0.0025; 0: off)
  --local-variance-ratio K (0: off; 4 suggested)
  --noise-match-blocks B  (5; odd, 1-63 blocks of 4x4 px; 0: off)
  --no-emission           do not separate the directly visible emission (live: the emission pass;
                          EXR: emission.R/G/B + m2.emission.R/G/B, G-buffer emission.R/G/B)
  --view V | split:A,B    V in mc, ours, ref, err-mc, err-ours, mean, var  (split:mc,ours)
  --divider F             split position, fraction of the width          (0.5)
  --exposure EV  --tonemap clamp|reinhard|aces  --error-gain EV
  --zoom Z (screen pixels per image pixel, 0: fit)  --center X,Y (image pixel in the middle)
window and device:
  --window WxH (1280x720)  --device NAME  --validation  --no-vsync
  --device-timeout S      seconds to wait for the GPU before calling it hung and exiting (600)
automation:
  --frames K              run until the source has K frames (EXR: K displayed frames)
  --screenshot FILE.png   then write the window (the canvas only with --hide-ui)
  --export-exr FILE.exr   then write the reconstruction (R,G,B)
  --sigma0-change S       then set sigma0 to S and print how long until its reconstruction is on
                          screen (the latency of tuning sigma0 live; before --exit)
  --exit                  then exit (non-zero if --validation saw any message)
  --hide-ui  --no-spectrum (panel closed at start)  --export-dir DIR (where P and E write)  --print-fps
)";

double parse_number(const std::string& flag, const std::string& v, double lo, double hi) {
    char* end = nullptr;
    errno = 0;
    const double x = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || errno != 0 || !std::isfinite(x) || x < lo || x > hi)
        throw std::runtime_error(flag + ": expected a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" +
                                 v + "'");
    return x;
}

long parse_integer(const std::string& flag, const std::string& v, long lo, long hi) {
    char* end = nullptr;
    errno = 0;
    const long x = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || errno != 0 || x < lo || x > hi)
        throw std::runtime_error(flag + ": expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" +
                                 v + "'");
    return x;
}

}  // namespace

Options parse_options(int argc, char** argv) {
    Options o;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) throw std::runtime_error("missing value after " + a);
            return argv[++i];
        };
        auto number = [&](double lo, double hi) { return static_cast<float>(parse_number(a, value(), lo, hi)); };
        auto integer = [&](long lo, long hi) { return parse_integer(a, value(), lo, hi); };
        if (a == "--help" || a == "-h") {
            std::fputs(kUsage, stdout);
            std::exit(0);
        } else if (a == "--scene") o.scene = value();
        else if (a == "--sampler") {
            o.sampler = value();
            if (o.sampler != "white" && o.sampler != "bnds") throw std::runtime_error("--sampler: white or bnds, got '" + o.sampler + "'");
        } else if (a == "--size") o.size = static_cast<std::uint32_t>(integer(8, 4096));
        else if (a == "--seed") o.seed = static_cast<std::uint32_t>(integer(0, 1L << 29));
        else if (a == "--max-depth") o.max_depth = static_cast<int>(integer(1, 64));
        else if (a == "--target") o.target_frames = static_cast<int>(integer(0, 1L << 24));
        else if (a == "--paused") o.start_paused = true;
        else if (a == "--reference") o.reference = value();
        else if (a == "--reference-cache") o.reference_cache = value();
        else if (a == "--reference-spp") o.reference_spp = static_cast<int>(integer(1, 1L << 20));
        else if (a == "--render-reference") o.render_reference = true;
        else if (a == "--input") o.input = value();
        else if (a == "--gbuffer") o.gbuffer = value();
        else if (a == "--spp") o.spp = number(1, 1e9);
        else if (a == "--device-timeout") o.device_timeout_s = parse_number(a, value(), 0, 86400);
        else if (a == "--channels") o.channel_overrides.push_back(bnr::io::parse_channel_override(value()));
        else if (a == "--sigma0") o.settings.sigma0 = number(0, 4096);
        else if (a == "--sigma-exponent") o.settings.sigma_exponent = number(0, 4);
        else if (a == "--normal-power") o.settings.edges.normal_power = number(0, 1e6);
        else if (a == "--plane-sigma") o.settings.edges.plane_sigma = number(0, 1e6);
        else if (a == "--depth-sigma") o.settings.edges.depth_sigma = number(0, 1e6);
        else if (a == "--albedo-sigma") o.settings.edges.albedo_sigma = number(0, 1e6);
        else if (a == "--color-sigma") o.settings.edges.color_sigma = number(0, 1e6);
        else if (a == "--channel-mode") {
            const std::string v = value();
            if (!bnr::parse_name(v, o.settings.channel_mode))
                throw std::runtime_error("--channel-mode: shared, decorrelated or matched, got '" + v + "'");
        } else if (a == "--variance-estimate") {
            const std::string v = value();
            if (!bnr::parse_name(v, o.settings.variance_estimate))
                throw std::runtime_error("--variance-estimate: pooled or within, got '" + v + "'");
        } else if (a == "--poster") {
            const bnr::ChannelMode mode = o.settings.channel_mode;
            o.settings = bnr::Settings::poster();
            o.settings.channel_mode = mode;
        } else if (a == "--no-variance-correction") o.settings.residual_variance_correction = false;
        else if (a == "--bias-correction") o.settings.residual_bias_correction = true;
        else if (a == "--marginal") {
            const std::string v = value();
            if (!bnr::parse_name(v, o.settings.marginal))
                throw std::runtime_error("--marginal: uniform, power or lognormal, got '" + v + "'");
        } else if (a == "--firefly-ratio") o.settings.firefly_ratio = number(0, 1e6);
        else if (a == "--emission-balance-levels") o.settings.emission_balance_levels = static_cast<int>(integer(0, 12));
        else if (a == "--firefly-scope") {
            const std::string v = value();
            if (!bnr::parse_name(v, o.settings.firefly_scope))
                throw std::runtime_error("--firefly-scope: single-sample or always, got '" + v + "'");
        } else if (a == "--scale-selection") {
            const std::string v = value();
            if (!bnr::parse_name(v, o.settings.scale_selection))
                throw std::runtime_error("--scale-selection: risk or fixed, got '" + v + "'");
        } else if (a == "--risk-tolerance") o.settings.risk_tolerance = static_cast<float>(number(1e-3, 100));
        else if (a == "--noise-balance-levels") o.settings.noise_balance_levels = static_cast<int>(integer(0, 12));
        else if (a == "--fallback-window") {
            const long w = integer(0, 255);
            if (w != 0 && (w < 3 || w % 2 == 0)) throw std::runtime_error("--fallback-window: 0 (off) or odd in [3, 255], got " + std::to_string(w));
            o.settings.fallback_window = static_cast<int>(w);
        } else if (a == "--fallback-confidence") o.settings.fallback_confidence = static_cast<float>(number(0, 10));
        else if (a == "--energy-tolerance") o.settings.energy_tolerance = static_cast<float>(number(0, 1));
        else if (a == "--local-variance-ratio") {
            const float k = number(0, 1e6);
            if (k != 0.0f && k <= 1.0f) throw std::runtime_error("--local-variance-ratio: 0 (off) or in (1, 1e6], got " + std::to_string(k));
            o.settings.local_variance_ratio = k;
        } else if (a == "--noise-match-blocks") {
            const long b = integer(0, 63);
            if (b != 0 && b % 2 == 0) throw std::runtime_error("--noise-match-blocks: 0 (off) or odd in [1, 63], got " + std::to_string(b));
            o.settings.noise_match_blocks = static_cast<int>(b);
        }
        else if (a == "--no-emission") o.emission_inputs = false;
        else if (a == "--mask-size") o.mask_size = static_cast<int>(integer(4, 1024));
        else if (a == "--mask-seed") o.mask_seed = static_cast<std::uint64_t>(integer(0, 1L << 40));
        else if (a == "--mask-offset") {
            const std::string v = value();
            const auto comma = v.find(',');
            if (comma == std::string::npos) throw std::runtime_error("--mask-offset: expected X,Y, got '" + v + "'");
            o.settings.mask_offset_x = static_cast<std::int32_t>(parse_integer(a, v.substr(0, comma), 0, 1 << 20));
            o.settings.mask_offset_y = static_cast<std::int32_t>(parse_integer(a, v.substr(comma + 1), 0, 1 << 20));
        } else if (a == "--mask-offset-per-frame") o.mask_offset_per_frame = true;
        else if (a == "--view") parse_view_spec(value(), o.view);
        else if (a == "--divider") o.view.divider = number(0, 1);
        else if (a == "--exposure") o.view.exposure_ev = number(-20, 20);
        else if (a == "--tonemap") o.view.tone_map = parse_tone_map(value());
        else if (a == "--error-gain") o.view.error_scale_ev = number(-20, 20);
        else if (a == "--zoom") o.view.zoom = number(0, 256);
        else if (a == "--center") {
            const std::string v = value();
            const auto comma = v.find(',');
            if (comma == std::string::npos) throw std::runtime_error("--center: expected X,Y, got '" + v + "'");
            o.center_x = static_cast<float>(parse_number(a, v.substr(0, comma), 0, 1e6));
            o.center_y = static_cast<float>(parse_number(a, v.substr(comma + 1), 0, 1e6));
        }
        else if (a == "--window") {
            const std::string v = value();
            const auto x = v.find('x');
            if (x == std::string::npos) throw std::runtime_error("--window: expected WxH, got '" + v + "'");
            o.window_width = static_cast<int>(parse_integer(a, v.substr(0, x), 64, 16384));
            o.window_height = static_cast<int>(parse_integer(a, v.substr(x + 1), 64, 16384));
        } else if (a == "--device") o.device = value();
        else if (a == "--validation") o.validation = true;
        else if (a == "--no-vsync") o.vsync = false;
        else if (a == "--frames") o.frames = static_cast<int>(integer(1, 1L << 24));
        else if (a == "--screenshot") o.screenshot = value();
        else if (a == "--export-exr") o.export_exr = value();
        else if (a == "--exit") o.exit_after = true;
        else if (a == "--sigma0-change") o.sigma0_change = static_cast<float>(number(0.25, 4096));
        else if (a == "--hide-ui") o.hide_ui = true;
        else if (a == "--no-spectrum") o.show_spectrum = false;
        else if (a == "--export-dir") o.export_dir = value();
        else if (a == "--print-fps") o.print_fps = true;
        else throw std::runtime_error("unknown option '" + a + "' (see --help)");
    }
    if (!o.input.empty() && o.frames > 0 && o.target_frames > 0)
        throw std::runtime_error("--target applies to live rendering only, not to --input");
    if (o.exit_after && o.frames == 0) throw std::runtime_error("--exit needs --frames K (what to run before exiting)");
    if (o.sigma0_change > 0 && o.frames == 0) throw std::runtime_error("--sigma0-change needs --frames K (what to run before the change)");
    o.settings.validate();
    return o;
}

}  // namespace bnr::viewer
