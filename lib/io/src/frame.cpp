#include "bnr/io/frame.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include "bnr/error.hpp"

namespace bnr::io {

namespace {

std::string pixel_text(int x, int y) { return "pixel (x=" + std::to_string(x) + ", y=" + std::to_string(y) + ")"; }

std::string value_text(float v) {
    std::ostringstream s;
    s << v;
    return s.str();
}

// What the emission channels found are used for. The frame's emission and its second moment come
// as a pair; the G-buffer's converged emission is added back in place of the frame's, so it needs
// the pair.
struct EmissionUse {
    bool separate = false, converged = false;
    std::string summary;             // shown as "emission: <summary>"
    std::vector<std::string> notes;  // warnings
};

// `switched_off`: an override emission=none, which switches the separation off (the second moment
// and the converged emission are then unused, not an error).
EmissionUse emission_use(const Layout& layout, const std::vector<LayoutFile>& files, bool switched_off,
                         int balance_levels) {
    auto where = [&](Role r) {
        const ChannelRef& c = layout.binding(r).channels.front();
        return files[c.file].path + ": " +
               printable(c.name.substr(0, c.name.rfind('.') == std::string::npos ? c.name.size() : c.name.rfind('.'))) +
               ".*";
    };
    EmissionUse u;
    const bool e = layout.has(Role::Emission), c = layout.has(Role::ConvergedEmission);
    const bool m2 = layout.has(Role::EmissionSecondMoment) && !switched_off;
    if (e && !m2)
        throw Error(ErrorCode::InvalidInput,
                    "the frame's emission (" + where(Role::Emission) +
                        ") has no second moment: give m2.emission.R/G/B (the mean over the samples of L^2 - (L - e)^2, "
                        "docs/cli.md), or --channels emission=none to reconstruct without separating the emission");
    if (m2 && !e)
        throw Error(ErrorCode::InvalidInput,
                    "a second moment of the emission (" + where(Role::EmissionSecondMoment) +
                        ") but no emission.R/G/B in the input files: give the frame's emission too, or --channels "
                        "m2_emission=none");
    u.separate = e && m2;
    u.converged = u.separate && c;
    if (c && !u.separate && !switched_off)
        u.notes.push_back("the converged emission (" + where(Role::ConvergedEmission) +
                          ") is not used: the frame has no emission channels to take out (emission.R/G/B and "
                          "m2.emission.R/G/B in an input file)");
    if (switched_off)
        u.summary = "none separated (--channels emission=none)";
    else if (!u.separate)
        u.summary = "none separated (the frame has no emission channels)";
    else
        u.summary = "the frame's (" + where(Role::Emission) + ", " + where(Role::EmissionSecondMoment) +
                    ") taken out before filtering; added back: " +
                    (u.converged ? "the converged emission (" + where(Role::ConvergedEmission) + ")" +
                                       (balance_levels > 0 ? " with the frame's emission energy (balanced over " +
                                                                 std::to_string(balance_levels) + " levels)"
                                                           : std::string(" as it is"))
                                 : std::string("the frame's own (no converged emission in a --gbuffer file)"));
    return u;
}

// Every spp value (finite) must be >= 1.
void check_spp(const ImageF& spp_image, const std::string& channel) {
    std::size_t bad = 0;
    int bx = -1, by = -1;
    float bv = 0.0f;
    const auto w = static_cast<std::size_t>(spp_image.width);
    for (std::size_t i = 0; i < spp_image.pixel_count(); ++i) {
        const float v = spp_image.data[i];
        if (std::isfinite(v) && v < 1.0f) {
            if (bad++ == 0) {
                bx = static_cast<int>(i % w);
                by = static_cast<int>(i / w);
                bv = v;
            }
        }
    }
    if (bad > 0)
        throw Error(ErrorCode::InvalidInput,
                    channel + ": " + std::to_string(bad) + " pixel" + (bad == 1 ? " has" : "s have") +
                        " a sample count below 1 (the first: " + pixel_text(bx, by) + " = " + value_text(bv) +
                        "); every pixel needs N >= 1, or give one count for the frame with --spp N");
}

// M2 < M1^2 beyond rounding (the library clamps the variance there to 0): a warning, or "".
std::string second_moment_warning(const ImageF& mean, const ImageF& m2) {
    std::size_t bad = 0;
    int bx = -1, by = -1, bc = 0;
    float b1 = 0, b2 = 0;
    const auto w = static_cast<std::size_t>(mean.width);
    for (std::size_t i = 0; i < mean.pixel_count(); ++i) {
        for (int c = 0; c < 3; ++c) {
            const float a = mean.data[i * 4 + c], s = m2.data[i * 4 + c];
            if (!std::isfinite(a) || !std::isfinite(s)) continue;
            const double sq = static_cast<double>(a) * a;
            // Rounding: float accumulation and half-float storage give ~1e-3 relative error.
            if (static_cast<double>(s) < sq - 2e-3 * std::max(sq, std::fabs(static_cast<double>(s))) - 1e-30) {
                if (bad++ == 0) {
                    bx = static_cast<int>(i % w);
                    by = static_cast<int>(i / w);
                    bc = c;
                    b1 = a;
                    b2 = s;
                }
                break;
            }
        }
    }
    if (bad == 0) return {};
    const char* ch[] = {"R", "G", "B"};
    std::string msg = std::to_string(bad) + " pixel" + (bad == 1 ? " has" : "s have") +
                      " a second moment below the squared mean (the first: " + pixel_text(bx, by) + " " + ch[bc] +
                      ": M1 = " + value_text(b1) + ", M2 = " + value_text(b2) +
                      " < M1^2); their variance is clamped to 0";
    if (bad * 10 > mean.pixel_count())
        msg += ". That is " + std::to_string(100 * bad / mean.pixel_count()) +
               "% of the image: is the m2 channel really the mean of the squared samples (not a variance "
               "or a standard deviation)?";
    return msg;
}

}  // namespace

std::vector<std::string> FrameImages::warnings() const {
    std::vector<std::string> r;
    for (const FrameMessage& m : messages)
        if (m.kind == FrameMessage::Kind::Warning) r.push_back(m.text);
    return r;
}

HostFrame FrameImages::host_frame() const {
    auto ptr = [](const ImageF& im) { return im.empty() ? nullptr : &im; };
    HostFrame f;
    f.mean = ptr(mean);
    f.second_moment = ptr(second_moment);
    f.normal_depth = ptr(normal_depth);
    f.albedo = ptr(albedo);
    f.position = ptr(position);
    f.spp_image = ptr(spp_image);
    f.spp = spp_image.empty() ? spp : 0.0f;
    f.emission = ptr(emission);
    f.emission_second_moment = ptr(emission_second_moment);
    f.converged_emission = ptr(converged_emission);
    return f;
}

FrameImages read_frame(const std::vector<LayoutFile>& files, const FrameReadOptions& options,
                       int emission_balance_levels, const std::function<void(const FrameMessage&)>& on_message) {
    if (options.spp && !(std::isfinite(*options.spp) && *options.spp >= 1.0f))
        throw Error(ErrorCode::InvalidArgument,
                    "spp must be finite and >= 1, got " + value_text(*options.spp));
    FrameImages f;
    auto say = [&](FrameMessage::Kind kind, std::string text) {
        f.messages.push_back({kind, std::move(text)});
        if (on_message) on_message(f.messages.back());
    };
    auto warn = [&](std::string text) { say(FrameMessage::Kind::Warning, std::move(text)); };
    auto info = [&](std::string text) { say(FrameMessage::Kind::Info, std::move(text)); };

    LayoutOptions lo;
    lo.overrides = options.overrides;
    const bool use_spp_image = !options.spp;
    if (use_spp_image) lo.required.push_back(Role::Spp);
    const Layout layout = resolve_layout(files, lo);
    f.width = layout.width;
    f.height = layout.height;
    for (const std::string& n : layout.notes) warn(n);
    if (!use_spp_image && layout.has(Role::Spp))
        warn("--spp " + value_text(*options.spp) + " given: the per-pixel sample count channel '" +
             printable(layout.binding(Role::Spp).channels[0].name) + "' is ignored");
    bool emission_off = false;
    for (const ChannelOverride& c : options.overrides)
        emission_off = c.role == Role::Emission ? c.names.empty() : emission_off;
    const EmissionUse emission = emission_use(layout, files, emission_off, emission_balance_levels);
    f.emission_separate = emission.separate;
    f.emission_converged = emission.converged;
    for (const std::string& n : emission.notes) warn(n);
    f.channels_description = layout.describe(files);
    std::string block = "channels:\n" + f.channels_description;
    if (!block.empty() && block.back() == '\n') block.pop_back();
    info(block);
    f.emission_summary = emission.summary;
    info("emission: " + emission.summary);
    if (emission.separate) {
        const EmissionSemanticsChoice choice = choose_emission_semantics(files, layout, options.emission_semantics);
        for (const std::string& n : choice.notes) warn(n);
        f.emission_semantics = choice.semantics;
        f.semantics_summary = std::string(name_of(choice.semantics)) + " (" + choice.reason + ")";
        info("emission semantics: " + f.semantics_summary);
    }

    // Non-finite values in any channel used.
    std::vector<Role> used = {Role::Mean, Role::SecondMoment, Role::Normal, Role::Depth};
    if (layout.has(Role::Albedo)) used.push_back(Role::Albedo);
    if (use_spp_image) used.push_back(Role::Spp);
    if (emission.separate) used.insert(used.end(), {Role::Emission, Role::EmissionSecondMoment});
    if (emission.converged) used.push_back(Role::ConvergedEmission);
    const NonFiniteReport nf = scan_nonfinite(files, layout, used);
    if (nf.pixels > 0) {
        const std::string what = describe(nf);
        if (!options.repair_nonfinite)
            throw Error(ErrorCode::InvalidInput,
                        what + "; fix the render, or pass --nonfinite repair to treat these pixels as holes");
        warn(what + "; --nonfinite repair: they are treated as holes");
    }

    f.mean = gather(files, layout, Role::Mean, 4, 1.0f);
    f.second_moment = gather(files, layout, Role::SecondMoment, 4, 1.0f);
    f.normal_depth = ImageF(layout.width, layout.height, 4);
    {
        const ImageF n = gather(files, layout, Role::Normal, 3);
        const ImageF d = gather(files, layout, Role::Depth, 1);
        for (std::size_t i = 0; i < f.normal_depth.pixel_count(); ++i) {
            for (int c = 0; c < 3; ++c) f.normal_depth.data[i * 4 + c] = n.data[i * 3 + c];
            f.normal_depth.data[i * 4 + 3] = d.data[i];
        }
    }
    if (layout.has(Role::Albedo)) f.albedo = gather(files, layout, Role::Albedo, 4, 1.0f);
    if (layout.has(Role::Position)) f.position = gather(files, layout, Role::Position, 4, 1.0f);
    if (emission.separate) {
        f.emission = gather(files, layout, Role::Emission, 4, 1.0f);
        f.emission_second_moment = gather(files, layout, Role::EmissionSecondMoment, 4, 1.0f);
    }
    if (emission.converged) f.converged_emission = gather(files, layout, Role::ConvergedEmission, 4, 1.0f);
    if (use_spp_image) {
        f.spp_image = gather(files, layout, Role::Spp, 1);
        check_spp(f.spp_image, printable(layout.binding(Role::Spp).channels[0].name));
    } else {
        f.spp = *options.spp;
    }

    const std::string m2_warning = second_moment_warning(f.mean, f.second_moment);
    if (!m2_warning.empty()) warn(m2_warning);
    return f;
}

}  // namespace bnr::io
