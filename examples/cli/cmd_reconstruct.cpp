// bnr reconstruct: reads a renderer's first and second moments and G-buffer from EXR files, runs the
// reconstruction and writes the result (docs/cli.md).
#include <chrono>
#include <cmath>
#include <memory>

#include "bnr/context.hpp"
#include "bnr/error.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/io/frame.hpp"
#include "bnr/io/layout.hpp"
#include "bnr/io/png.hpp"
#include "bnr/mask.hpp"
#include "bnr/reconstructor.hpp"
#include "common.hpp"

namespace bnr::cli {

namespace {

struct Options {
    std::vector<std::string> inputs, gbuffers, channels;
    std::string output, preview, mask, device, nonfinite = "error", host_mean;
    double spp = 0.0;
    float exposure = 0.0f;
    bool debug_layers = false, quiet = false, pass_times = false;
    std::string emission_semantics = "auto";
    CLI::Option* o_spp = nullptr;
    CLI::Option* o_exposure = nullptr;
    SettingsOptions settings;
};

double luminance_of(float r, float g, float b) { return 0.2126 * r + 0.7152 * g + 0.0722 * b; }  // as bnr_math.h

// Says how far the output's mean luminance is from the input's, and whether the energy limit
// (Settings::energy_tolerance; 0: off or not run) held it at its bound; over the pixels whose
// input bnr could use (finite, |x| <= 1e19) and whose output is finite, as the limit counts them.
void report_energy(bool quiet, const ImageView& input, const ImageF& output, float tolerance) {
    double sum_in = 0.0, sum_out = 0.0;
    for (int y = 0; y < output.height; ++y)
        for (int x = 0; x < output.width; ++x) {
            bool usable = true;
            for (int c = 0; c < 3; ++c) usable = usable && std::isfinite(input.at(x, y, c)) && std::fabs(input.at(x, y, c)) <= 1e19f;
            const double yi = luminance_of(input.at(x, y, 0), input.at(x, y, 1), input.at(x, y, 2));
            const double yo = luminance_of(output.at(x, y, 0), output.at(x, y, 1), output.at(x, y, 2));
            if (usable && std::isfinite(yo)) sum_in += yi, sum_out += yo;
        }
    if (!(sum_in > 0.0) || !std::isfinite(sum_out)) return;
    const double change = sum_out / sum_in - 1.0;
    std::string line = "energy: the output's mean luminance is " + std::string(change >= 0.0 ? "+" : "") +
                       fixed(100.0 * change, 3) + "% from the input's";
    const std::string bound = "+/-" + fixed(100.0 * tolerance, 3) + "%";
    if (!(tolerance > 0.0f))
        line += " (no energy limit)";
    else if (std::fabs(change) >= tolerance * (1.0 - 1e-3))
        line += ": at the energy limit (" + bound +
                "); the emission added back moved it farther, and the image was scaled to the bound";
    else
        line += ", within the energy limit (" + bound + ")";
    info(quiet, line);
}

}  // namespace

Mask read_mask(const std::string& path) {
    const io::ExrImage exr = io::read_exr(path);
    std::vector<std::string> names;
    for (const char* n : {"R", "G", "B", "A"}) {
        if (!exr.has(n)) break;
        names.push_back(n);
    }
    if (names.empty() && exr.has("Y")) names.push_back("Y");
    if (names.empty()) {
        std::string have;
        for (const std::string& n : exr.channel_names()) have += (have.empty() ? "" : ", ") + io::printable(n);
        throw Error(ErrorCode::InvalidInput,
                    path + ": a mask needs channels R[,G[,B[,A]]] or Y; the file has " + have);
    }
    ImageF im(exr.width, exr.height, static_cast<int>(names.size()));
    for (std::size_t c = 0; c < names.size(); ++c) {
        const std::vector<float>& plane = exr.channel(names[c]);
        for (std::size_t i = 0; i < plane.size(); ++i) im.data[i * names.size() + c] = plane[i];
    }
    try {
        return Mask::from_image(im);
    } catch (const Error& e) {
        throw Error(e.code(), path + ": " + e.what());
    }
}

namespace {

// The host's own mean (--mean): channels R, G, B of an EXR of the frame's size.
ImageF read_host_mean(const std::string& path, int width, int height, bool repair) {
    const io::ExrImage exr = io::read_exr(path);
    if (!exr.has("R") || !exr.has("G") || !exr.has("B")) {
        std::string have;
        for (const std::string& n : exr.channel_names()) have += (have.empty() ? "" : ", ") + io::printable(n);
        throw Error(ErrorCode::InvalidInput, "--mean " + path + ": needs channels R, G, B; the file has " + have);
    }
    if (exr.width != width || exr.height != height)
        throw Error(ErrorCode::InvalidInput, "--mean " + path + " is " + std::to_string(exr.width) + " x " +
                                                 std::to_string(exr.height) + " but the frame is " +
                                                 std::to_string(width) + " x " + std::to_string(height));
    ImageF im(width, height, 4, 1.0f);
    std::size_t bad = 0;
    for (int c = 0; c < 3; ++c) {
        const std::vector<float>& plane = exr.channel(std::string(1, "RGB"[c]));
        for (std::size_t i = 0; i < plane.size(); ++i) {
            im.data[i * 4 + c] = plane[i];
            if (!usable_input_value(plane[i])) ++bad;
        }
    }
    if (bad > 0) {
        const std::string what = "--mean " + path + ": " + std::to_string(bad) + " values are NaN, Inf or huge (|x| > 1e19)";
        if (!repair) throw Error(ErrorCode::InvalidInput, what + "; pass --nonfinite repair to leave those pixels NaN");
        warn(what + "; those output pixels are NaN");
    }
    return im;
}

void run(const Options& o, bool parse_only) {
    // Everything about the command line first, before any file is read.
    if (o.o_spp->count()) check_range("--spp", o.spp, 1.0, 1e9);
    if (o.o_exposure->count()) check_range("--exposure", o.exposure, -100.0, 100.0);
    if (o.preview.empty() && o.o_exposure->count()) warn("--exposure has no effect without --preview");
    Settings settings = make_settings(o.settings);
    std::vector<io::ChannelOverride> overrides;
    for (const std::string& c : o.channels) {
        try {
            overrides.push_back(io::parse_channel_override(c));
        } catch (const Error& e) {
            throw UsageError(e.what());
        }
    }
    NamedPaths inputs;
    for (const std::string& p : o.inputs) inputs.push_back({"--input", p});
    for (const std::string& p : o.gbuffers) inputs.push_back({"--gbuffer", p});
    if (!o.mask.empty()) inputs.push_back({"--mask", o.mask});
    if (!o.host_mean.empty()) inputs.push_back({"--mean", o.host_mean});
    check_outputs({{"-o", o.output}, {"--preview", o.preview}}, inputs);
    if (parse_only) return;

    // Read the files, then the frame (bnr/io/frame.hpp).
    std::vector<io::ExrImage> images;
    images.reserve(o.inputs.size() + o.gbuffers.size());
    std::vector<io::LayoutFile> files;
    for (const std::string& p : o.inputs) images.push_back(io::read_exr(p));
    for (const std::string& p : o.gbuffers) images.push_back(io::read_exr(p));
    for (std::size_t i = 0; i < images.size(); ++i)
        files.push_back({i < o.inputs.size() ? o.inputs[i] : o.gbuffers[i - o.inputs.size()],
                         i < o.inputs.size() ? io::FileKind::Input : io::FileKind::GBuffer, &images[i]});
    io::FrameReadOptions fo;
    fo.overrides = overrides;
    if (o.o_spp->count()) fo.spp = static_cast<float>(o.spp);
    if (o.emission_semantics != "auto") {
        EmissionSemantics s = EmissionSemantics::Exact;
        parse_name(o.emission_semantics, s);
        fo.emission_semantics = s;
    }
    fo.repair_nonfinite = o.nonfinite == "repair";
    const io::FrameImages frame_images =
        io::read_frame(files, fo, settings.emission_balance_levels, [&](const io::FrameMessage& m) {
            if (m.kind == io::FrameMessage::Kind::Warning)
                warn(m.text);
            else
                info(o.quiet, m.text);
        });
    if (frame_images.emission_separate) settings.emission_semantics = frame_images.emission_semantics;
    const int width = frame_images.width, height = frame_images.height;

    const Mask mask = o.mask.empty() ? Mask::builtin() : read_mask(o.mask);
    ImageF host_mean;
    if (!o.host_mean.empty()) {
        host_mean = read_host_mean(o.host_mean, width, height, o.nonfinite == "repair");
        info(o.quiet, "mean: the host's (" + o.host_mean +
                          ": R, G, B) replaces the filtered mean; the remap variance is bnr's filtered one");
    }

    ContextOptions co;
    co.device = o.device;
    std::shared_ptr<Context> ctx = Context::create(co);
    info(o.quiet, "device: " + ctx->device_name());
    const auto t0 = std::chrono::steady_clock::now();
    Reconstructor rec(ctx, static_cast<std::uint32_t>(width), static_cast<std::uint32_t>(height), mask);
    const auto t1 = std::chrono::steady_clock::now();
    HostFrame frame = frame_images.host_frame();
    frame.host_mean = host_mean.empty() ? nullptr : &host_mean;
    // The debug layers' images are downloaded only when they are written.
    if (o.pass_times) rec.set_pass_timing(true);
    const HostResult result = rec.run(frame, settings, o.debug_layers ? HostOutputs{} : HostOutputs::color_only());
    const auto t2 = std::chrono::steady_clock::now();
    const double ms_setup = std::chrono::duration<double, std::milli>(t1 - t0).count();
    const double ms_run = std::chrono::duration<double, std::milli>(t2 - t1).count();
    info(o.quiet, "reconstruction: " + fixed(ms_run, 1) + " ms (" + std::to_string(width) + " x " +
                      std::to_string(height) + ", upload + passes + download; setup " + fixed(ms_setup, 1) +
                      " ms)");

    if (o.pass_times) {
        const PassTimings t = rec.pass_timings();
        std::string line = "pass times (GPU ms):";
        for (const PassTime& p : t.passes) line += " " + p.name + " " + fixed(p.ms, 2) + ";";
        info(o.quiet, line + " total " + fixed(t.total_ms, 1));
    }

    const std::size_t out_bad = count_nonfinite(result.color, 3);
    if (out_bad > 0) warn(std::to_string(out_bad) + " output pixels are NaN or Inf");
    report_energy(o.quiet, frame.mean, result.color, host_mean.empty() ? settings.energy_tolerance : 0.0f);

    io::ExrImage out;
    out.add(result.color, {"R", "G", "B"});
    if (o.debug_layers) {
        out.add(result.mean, {"mean.R", "mean.G", "mean.B"});
        out.add(result.variance, {"variance.R", "variance.G", "variance.B", "variance.kappa"});
        out.add(result.debug, {"debug.allowance", "debug.levels", "debug.risk", "debug.fallback"});
        // Which variance estimate the remap used: the within-pixel one where asked for and N >= 2
        // (per pixel with an spp channel; holes and N < 2 pooled).
        ImageF within(result.debug.width, result.debug.height, 1);
        const bool asks_within = settings.variance_estimate == VarianceEstimate::WithinPixel;
        for (int y = 0; y < within.height; ++y)
            for (int x = 0; x < within.width; ++x) {
                const float n = frame.spp_image ? frame.spp_image.at(x, y, 0) : frame.spp;
                within.at(x, y, 0) = asks_within && n >= 2.0f ? 1.0f : 0.0f;
            }
        out.add(within, {"debug.within"});
    }
    io::write_exr(o.output, out);
    info(o.quiet, "wrote " + o.output);
    if (!o.preview.empty()) {
        io::write_png_preview(o.preview, result.color, o.exposure);
        info(o.quiet, "wrote " + o.preview);
    }
}

}  // namespace

void add_reconstruct(CLI::App& app, bool parse_only) {
    auto o = std::make_shared<Options>();
    CLI::App* sub = app.add_subcommand("reconstruct", "Reconstruct a render's MC noise as blue noise");
    sub->add_option("--input,-i", o->inputs,
                    "EXR file(s) with the first and second moments (and anything else; channels are found by name)")
        ->required()
        ->expected(1, 64);
    sub->add_option("--gbuffer,-g", o->gbuffers, "EXR file(s) with the G-buffer (normal, depth, albedo, position)")
        ->expected(1, 64);
    sub->add_option("--output,-o", o->output, "Output EXR: the reconstruction in R,G,B")->required();
    o->o_spp = sub->add_option("--spp,-n", o->spp,
                               "The frame's sample count N (>= 1); required unless an 'spp' channel exists");
    sub->add_option("--channels", o->channels,
                    "Channel override ROLE=NAME[,NAME,NAME] or ROLE=none (roles: mean, m2, normal, depth, albedo, "
                    "position, spp, emission, m2_emission, converged_emission); repeat for several roles")
        ->expected(1, 16);
    add_settings_options(*sub, o->settings);
    sub->add_option("--mask", o->mask, "Blue-noise mask EXR (channels R,G,B,A or Y, values in [0,1])");
    sub->add_option("--mean", o->host_mean,
                    "The host's own mean (e.g. a denoiser's output) as EXR channels R,G,B: it replaces the filtered "
                    "mean; the remap variance is still bnr's");
    sub->add_flag("--pass-times", o->pass_times,
                  "Print the GPU time of each pass (upload, prepare, each level's trial, risk, tiles and gated run, noise "
                  "match, remap, noise balance, fallback, energy, download) from timestamp queries");
    sub->add_flag("--debug-layers", o->debug_layers,
                  "Also write mean.R/G/B (filtered mean), variance.R/G/B (and variance.kappa, the sum of the squared "
                  "filter weights) and what the method chose per pixel: "
                  "debug.allowance (1: full kernel, 0: stopped widening), debug.levels (levels taken, 0: left as "
                  "rendered), debug.risk (squared bias over variance), debug.fallback (how much of bnr's output the "
                  "perceptual fallback kept: 1 all, 0 the input as rendered), debug.within (1: the within-pixel "
                  "variance estimate, 0: pooled)");
    sub->add_option("--emission-semantics", o->emission_semantics,
                    "What the emission channels mean: auto (default: Mitsuba 3's moment layout is 'squared', the "
                    "generic one 'exact', and an emission exceeding the radiance anywhere 'independent'), exact "
                    "(m2.emission = mean of L^2 - (L - e)^2), squared (= mean of e^2, no cross term) or "
                    "independent (the emission is an independent estimate on the same rays)")
        ->check(CLI::IsMember({"auto", "exact", "squared", "independent"}));
    sub->add_option("--nonfinite", o->nonfinite,
                    "NaN/Inf in a used channel: 'error' (default: stop, naming the first pixel) or 'repair' (the "
                    "library treats those pixels as holes)")
        ->check(CLI::IsMember({"error", "repair"}));
    sub->add_option("--preview", o->preview, "Also write a tone-mapped sRGB PNG of the result");
    o->o_exposure = sub->add_option("--exposure", o->exposure, "Preview exposure in EV (the image is scaled by 2^EV)");
    sub->add_option("--device", o->device, "Vulkan device: case-insensitive substring of its name");
    sub->add_flag("--quiet,-q", o->quiet, "Print nothing but warnings and errors");
    sub->callback([o, parse_only] { run(*o, parse_only); });
}

}  // namespace bnr::cli
