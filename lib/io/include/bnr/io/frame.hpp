#pragma once
// One frame's inputs read from loaded EXR files, with the rules of `bnr reconstruct` (docs/cli.md):
// the channel layout (layout.hpp), which emission inputs are used, their semantics, non-finite
// values, the sample count, and the checks of the moments. Shared by the CLI and the bindings.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "bnr/image.hpp"
#include "bnr/io/layout.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr/settings.hpp"

namespace bnr::io {

struct FrameReadOptions {
    std::vector<ChannelOverride> overrides;               // --channels
    std::optional<float> spp;                             // --spp (finite, >= 1); nullopt: an spp channel is required
    std::optional<EmissionSemantics> emission_semantics;  // --emission-semantics; nullopt: auto
    bool repair_nonfinite = false;                        // --nonfinite repair; else NaN/Inf is an error
};

// Something the user should see, in the order the CLI prints it: warnings on stderr
// ("bnr: warning: <text>"), info lines on stdout (left out with --quiet). Texts have no
// trailing newline; an info text may span several lines.
struct FrameMessage {
    enum class Kind { Warning, Info };
    Kind kind = Kind::Info;
    std::string text;
};

// The frame's images (owned) and what was assumed reading them.
struct FrameImages {
    int width = 0, height = 0;
    ImageF mean, second_moment;  // 4 channels, A = 1
    ImageF normal_depth;         // 4 channels: normal X/Y/Z, depth
    ImageF albedo, position;     // 4 channels, or empty when the layout has none
    ImageF spp_image;            // 1 channel, or empty when FrameReadOptions::spp is given
    float spp = 0.0f;            // FrameReadOptions::spp; 0 with an spp_image
    // Empty unless emission_separate (emission, its second moment) or emission_converged.
    ImageF emission, emission_second_moment, converged_emission;
    bool emission_separate = false, emission_converged = false;
    // For Settings::emission_semantics; Exact (and unused) without emission separation.
    EmissionSemantics emission_semantics = EmissionSemantics::Exact;

    std::string channels_description;  // Layout::describe: one line per role, each ending in '\n'
    std::string emission_summary;      // the text after "emission: "
    std::string semantics_summary;     // "exact (reason)"; empty without emission separation
    std::vector<FrameMessage> messages;  // every warning and info line, in order

    std::vector<std::string> warnings() const;  // the warnings' texts, in order
    // Pointers into this object (nullptr for empty images), spp as above, host_mean nullptr.
    // Valid while this object lives and is not moved.
    HostFrame host_frame() const;
};

// Reads a frame from loaded files (resolve_layout's `files`). `emission_balance_levels`
// (Settings::emission_balance_levels) is only described in the emission summary. Each message is
// passed to `on_message` (if set) as soon as it is known, so the ones before a thrown error are
// seen too. Throws bnr::Error(InvalidInput) for what resolve_layout refuses, an emission without
// its second moment (or the reverse), NaN/Inf in a used channel without repair_nonfinite, and a
// sample count below 1 in the spp channel; bnr::Error(InvalidArgument) for a bad options.spp.
FrameImages read_frame(const std::vector<LayoutFile>& files, const FrameReadOptions& options,
                       int emission_balance_levels,
                       const std::function<void(const FrameMessage&)>& on_message = {});

}  // namespace bnr::io
