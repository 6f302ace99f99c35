// libFuzzer target: the channel-layout detection and read_frame on in-memory 2x2 images.
//
// Input: one flag byte, then lines ('\n'):
//   "#i" / "#g"  starts a new input / G-buffer file (the first file, an input file, is implicit)
//   "@TEXT"      a --channels override (parse_channel_override)
//   other        a channel name of the current file
// Flags: bit 0 --nonfinite repair, bit 1 --spp 4, bits 2-3 --emission-semantics (auto, exact,
// squared, independent), bit 4 NaN and Inf among the values, bit 5 the G-buffer files are 2x3,
// bit 6 resolve_layout with no required role, bit 7 two emission balance levels.
// A channel's values are picked from a table by a hash of its name.
// Expected outcomes: success or bnr::Error. Findings: anything else, and the invariants below
// (sizes, channel counts, printable messages).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bnr/error.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/io/frame.hpp"
#include "bnr/io/layout.hpp"
#include "fuzz_support.hpp"

namespace {

using namespace bnr;
using namespace bnr::io;

constexpr std::size_t kMaxFiles = 6, kMaxChannelsPerFile = 64, kMaxOverrides = 16;

std::uint32_t hash(std::string_view s) {
    std::uint32_t h = 2166136261u;
    for (unsigned char c : s) h = (h ^ c) * 16777619u;
    return h;
}

std::vector<float> plane(std::string_view name, int pixels, bool nonfinite) {
    static const float finite[] = {1.0f, 0.5f, 4.0f, 0.0f, 2.0f, -1.0f, 0.25f, 8.0f, 1e-3f, 1e6f, 0.9f};
    static const float special[] = {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                                    -std::numeric_limits<float>::infinity()};
    const std::size_t nf = std::size(finite), ns = nonfinite ? std::size(special) : 0;
    std::vector<float> v(static_cast<std::size_t>(pixels));
    const std::uint32_t h = hash(name);
    for (int p = 0; p < pixels; ++p) {
        const std::size_t k = (h + static_cast<std::uint32_t>(p) * ((h >> 8) | 1u)) % (nf + ns);
        v[static_cast<std::size_t>(p)] = k < nf ? finite[k] : special[k - nf];
    }
    return v;
}

void check_message(const std::string& text, bool checked) {
    if (checked && !fuzz::printable_lines(text)) fuzz::finding("unprintable text in a message: " + printable(text));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    const std::uint8_t flags = data[0];
    const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);

    struct FileSpec {
        FileKind kind;
        std::vector<std::string> names;
    };
    std::vector<FileSpec> specs = {{FileKind::Input, {}}};
    std::vector<std::string> override_texts;
    for (std::size_t start = 0; start <= text.size();) {
        std::size_t nl = text.find('\n', start);
        if (nl == std::string_view::npos) nl = text.size();
        const std::string_view line = text.substr(start, nl - start);
        start = nl + 1;
        if (line == "#i" || line == "#g") {
            if (specs.size() < kMaxFiles) specs.push_back({line == "#i" ? FileKind::Input : FileKind::GBuffer, {}});
        } else if (!line.empty() && line[0] == '@') {
            if (override_texts.size() < kMaxOverrides) override_texts.emplace_back(line.substr(1));
        } else if (!line.empty() && specs.back().names.size() < kMaxChannelsPerFile) {
            // An EXR file cannot hold an empty channel name.
            specs.back().names.emplace_back(line);
        }
    }

    // The printable-message check holds only where the override texts (typed by the user and
    // quoted as they are) are printable themselves.
    bool checked = true;
    for (const std::string& t : override_texts) checked = checked && fuzz::printable_lines(t) && t.find('\n') == std::string::npos;

    const bool nonfinite = (flags & 16) != 0;
    std::vector<ExrImage> images(specs.size());
    std::vector<LayoutFile> files;
    for (std::size_t i = 0; i < specs.size(); ++i) {
        ExrImage& im = images[i];
        im.width = 2;
        im.height = specs[i].kind == FileKind::GBuffer && (flags & 32) ? 3 : 2;
        for (const std::string& n : specs[i].names) im.channels[n] = plane(n, im.width * im.height, nonfinite);
        files.push_back({(specs[i].kind == FileKind::Input ? "in" : "gb") + std::to_string(i) + ".exr", specs[i].kind, &im});
    }

    std::vector<ChannelOverride> overrides;
    for (const std::string& t : override_texts) {
        try {
            const ChannelOverride o = parse_channel_override(t);
            if (!o.names.empty() && o.names.size() != static_cast<std::size_t>(role_components(o.role)) &&
                !(o.names.size() == 1 && role_components(o.role) == 3))
                fuzz::finding("parse_channel_override: wrong number of names");
            for (const std::string& n : o.names)
                if (n.empty()) fuzz::finding("parse_channel_override: an empty name");
            overrides.push_back(o);
        } catch (const Error& e) {
            if (e.code() != ErrorCode::InvalidArgument) fuzz::finding("parse_channel_override: not InvalidArgument");
            check_message(e.what(), checked);
        }
    }

    // The layout alone.
    try {
        LayoutOptions lo;
        lo.overrides = overrides;
        if (flags & 64) lo.required = {};
        const Layout layout = resolve_layout(files, lo);
        for (Role r : lo.required)
            if (!layout.has(r)) fuzz::finding(std::string("resolve_layout: required role missing: ") + role_name(r));
        check_message(layout.describe(files), checked);
        for (const std::string& n : layout.notes) check_message(n, checked);
        for (Role r : kAllRoles) {
            if (!layout.has(r)) continue;
            const RoleBinding& b = layout.binding(r);
            if (b.channels.size() != static_cast<std::size_t>(role_components(r)))
                fuzz::finding(std::string("resolve_layout: wrong channel count for ") + role_name(r));
            for (const ChannelRef& c : b.channels)
                if (c.file >= files.size() || !files[c.file].image->has(c.name))
                    fuzz::finding(std::string("resolve_layout: a binding to an absent channel for ") + role_name(r));
            const ImageF g = gather(files, layout, r, 4);
            if (g.width != layout.width || g.height != layout.height || g.channels != 4)
                fuzz::finding("gather: wrong shape");
        }
        const EmissionSemanticsChoice c = choose_emission_semantics(files, layout, std::nullopt);
        for (const std::string& n : c.notes) check_message(n, checked);
        const NonFiniteReport nf = scan_nonfinite(files, layout);
        if (!nonfinite && nf.pixels != 0) fuzz::finding("scan_nonfinite: non-finite values where there are none");
    } catch (const Error& e) {
        check_message(e.what(), checked);
    }

    // read_frame, as `bnr reconstruct` calls it.
    try {
        FrameReadOptions fo;
        fo.overrides = overrides;
        fo.repair_nonfinite = (flags & 1) != 0;
        if (flags & 2) fo.spp = 4.0f;
        static const std::optional<EmissionSemantics> semantics[] = {
            std::nullopt, EmissionSemantics::Exact, EmissionSemantics::SquaredOnly, EmissionSemantics::Independent};
        fo.emission_semantics = semantics[(flags >> 2) & 3];
        const FrameImages f = read_frame(files, fo, (flags & 128) ? 2 : 0);
        if (f.mean.channels != 4 || f.mean.width != f.width || f.mean.height != f.height ||
            f.normal_depth.pixel_count() != f.mean.pixel_count())
            fuzz::finding("read_frame: wrong shapes");
        if (!fo.spp && f.spp_image.empty()) fuzz::finding("read_frame: no spp image without --spp");
        if (f.emission_separate && (f.emission.empty() || f.emission_second_moment.empty()))
            fuzz::finding("read_frame: emission separated without its images");
        for (const FrameMessage& m : f.messages) check_message(m.text, checked);
    } catch (const Error& e) {
        check_message(e.what(), checked);
    }

    // printable() itself: idempotent.
    for (const FileSpec& s : specs)
        for (const std::string& n : s.names) {
            const std::string p = printable(n);
            if (printable(p) != p) fuzz::finding("printable is not idempotent");
        }
    return 0;
}
