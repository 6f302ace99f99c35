// libFuzzer target: the bytes are an EXR file. read_exr_header and read_exr must either succeed or
// throw bnr::Error; what they read goes through the channel-layout detection and read_frame, which
// must do the same. Findings: crashes, sanitizer reports, any other exception, and the invariants
// checked below.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bnr/error.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/io/frame.hpp"
#include "bnr/io/layout.hpp"
#include "fuzz_support.hpp"

namespace {

using namespace bnr;
using namespace bnr::io;

// The layout and frame code is linear in the values; larger images (valid, but slow to go through
// for every input) are only read.
constexpr std::size_t kMaxLayoutValues = std::size_t{1} << 16;

void check_message(const std::string& text) {
    if (!fuzz::printable_lines(text)) fuzz::finding("unprintable text in a message: " + printable(text));
}

void check_frame(const FrameImages& f, const ExrImage& image) {
    if (f.width != image.width || f.height != image.height) fuzz::finding("read_frame: wrong size");
    for (const ImageF* im : {&f.mean, &f.second_moment, &f.normal_depth})
        if (im->width != image.width || im->height != image.height || im->channels != 4 ||
            im->data.size() != image.pixel_count() * 4)
            fuzz::finding("read_frame: a required image has the wrong shape");
    for (const FrameMessage& m : f.messages) check_message(m.text);
    check_message(f.channels_description);
}

void run_layout(const ExrImage& image) {
    const std::vector<LayoutFile> one = {{"in.exr", FileKind::Input, &image}};
    const std::vector<LayoutFile> two = {{"in.exr", FileKind::Input, &image}, {"gb.exr", FileKind::GBuffer, &image}};
    for (const std::vector<LayoutFile>* files : {&one, &two}) {
        try {
            LayoutOptions lo;
            lo.required = {};
            const Layout layout = resolve_layout(*files, lo);
            if (layout.width != image.width || layout.height != image.height) fuzz::finding("resolve_layout: wrong size");
            check_message(layout.describe(*files));
            for (const std::string& n : layout.notes) check_message(n);
            for (Role r : kAllRoles) {
                if (!layout.has(r)) continue;
                if (layout.binding(r).channels.size() != static_cast<std::size_t>(role_components(r)))
                    fuzz::finding(std::string("resolve_layout: wrong channel count for ") + role_name(r));
                const ImageF g = gather(*files, layout, r, 4);
                if (g.data.size() != image.pixel_count() * 4) fuzz::finding("gather: wrong size");
            }
            const EmissionSemanticsChoice c = choose_emission_semantics(*files, layout, std::nullopt);
            for (const std::string& n : c.notes) check_message(n);
            (void)scan_nonfinite(*files, layout);
        } catch (const Error& e) {
            check_message(e.what());
        }
        // As `bnr reconstruct --spp 4 --nonfinite repair`, and as `bnr reconstruct` (spp channel
        // required, NaN/Inf an error).
        for (int mode = 0; mode < 2; ++mode) {
            try {
                FrameReadOptions fo;
                if (mode == 0) {
                    fo.spp = 4.0f;
                    fo.repair_nonfinite = true;
                }
                check_frame(read_frame(*files, fo, mode == 0 ? 2 : 0), image);
            } catch (const Error& e) {
                check_message(e.what());
            }
        }
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static fuzz::TempFile file("exr");
    const std::string& path = file.write(data, size);

    std::optional<ExrImage> header, full;
    try {
        header = read_exr_header(path);
    } catch (const Error&) {
    }
    try {
        full = read_exr(path);
    } catch (const Error&) {
    }
    if (!full) return 0;
    if (!header) fuzz::finding("read_exr succeeded where read_exr_header failed");
    if (header->width != full->width || header->height != full->height ||
        header->channel_names() != full->channel_names() || header->parts != full->parts)
        fuzz::finding("read_exr_header and read_exr disagree");
    if (full->width < 1 || full->height < 1 || full->channels.empty()) fuzz::finding("read_exr: an empty image");
    for (const auto& [name, plane] : full->channels)
        if (plane.size() != full->pixel_count()) fuzz::finding("read_exr: a plane of the wrong size");
    if (full->pixel_count() * full->channels.size() <= kMaxLayoutValues) run_layout(*full);
    return 0;
}
