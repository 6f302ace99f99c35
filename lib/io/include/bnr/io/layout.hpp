#pragma once
// Which EXR channels hold which input of the reconstruction: the roles (mean, second moment,
// G-buffer, sample count) are found by channel name, never by order, in one file or several.
//
// Three ways a role is found, in this order of precedence:
//  1. an explicit override (`--channels role=NAME[,NAME,NAME]`, see parse_channel_override);
//  2. the generic layout (docs/cli.md):
//       mean      R, G, B                 second moment  m2.R, m2.G, m2.B
//       normal    normal.X/Y/Z            depth          depth
//       albedo    albedo.R/G/B            position       position.X/Y/Z
//       spp       spp
//       emission (the frame's: mean of the directly visible emission over its samples)
//                 emission.R/G/B in an input file (never a G-buffer file)
//       m2_emission (mean over the samples of L^2 - (L - e)^2,
//                 docs/api.md#directly-visible-emission)
//                 m2.emission.R/G/B in an input file, or m2_<name> beside an auto-detected
//                 emission channel <name> (Mitsuba 3's moment integrator)
//       converged_emission (a converged image of the directly visible emission)
//                 emission.R/G/B in a G-buffer file (never an input file)
//  3. auto-detection of what Mitsuba 3 writes (names observed with Mitsuba 3.9.1, hdrfilm):
//       moment(aov(path)):  R,G,B  <K>.X/Y/Z  m2_<K>.X/Y/Z            (XYZ: the moment of the colour)
//                           <K>.<J>.R/G/B/A  m2_<K>.<J>.R/G/B/A        (RGB: what we use)
//                           with <K>, <J> the keys of the nested integrators (`_arg_0` when loaded
//                           from XML without names); every AOV of the inner aov integrator appears
//                           as <K>.<name>.<suffix> and m2_<K>.<name>.<suffix>;
//       aov(path) with aovs='nn:sh_normal,dd:depth,alb:albedo,pp:position':
//                           R,G,B  <J>.R/G/B/A  nn.X/Y/Z  dd.T  alb.R/G/B  pp.X/Y/Z
//     The AOV names are chosen by the user, so G-buffer roles are matched by a list of usual
//     names (case-insensitive), each optionally preceded by a prefix ending in '.':
//       normal   normal normals n nn sh_normal shading_normal sn          suffixes X/Y/Z or R/G/B
//       depth    depth dd z distance                                     suffixes T, Z, Y, V, R
//       albedo   albedo alb diffuse_albedo                                suffixes R/G/B or X/Y/Z
//       position position pos pp p world_position                       suffixes X/Y/Z or R/G/B
//       spp      spp sample_count samples                                 single, or suffix Y/T/V
//       emission emission emit emitted (input files; converged_emission: G-buffer files) as albedo
//     Channels starting with "m2_" are only ever used for the second moment.
//
// Where several files are given, colour roles (mean, m2, spp) are searched in the input files
// first, G-buffer roles (normal, depth, albedo, position) in the G-buffer files first; the first
// file that has a role provides it. The emission roles are found by name only in their own kind of
// file (an override may name a channel in any file). All files must have the same size.
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bnr/image.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/settings.hpp"

namespace bnr::io {

enum class Role { Mean, SecondMoment, Normal, Depth, Albedo, Position, Spp, Emission, EmissionSecondMoment, ConvergedEmission };
inline constexpr int kRoleCount = 10;
inline constexpr std::array<Role, kRoleCount> kAllRoles = {
    Role::Mean,     Role::SecondMoment, Role::Normal,   Role::Depth,                Role::Albedo,
    Role::Position, Role::Spp,          Role::Emission, Role::EmissionSecondMoment, Role::ConvergedEmission};

// "mean", "m2", "normal", "depth", "albedo", "position", "spp", "emission", "m2_emission",
// "converged_emission"
const char* role_name(Role role);
const char* role_description(Role role);  // e.g. "second moment RGB"
int role_components(Role role);           // 3 or 1
// Accepts the role names above and the aliases m1, second_moment, n, z, pos, sample_count,
// emission_m2, emission_second_moment, emission_converged.
std::optional<Role> role_from_name(std::string_view name);

struct ChannelOverride {
    Role role = Role::Mean;
    std::vector<std::string> names;  // empty: the role is switched off ("role=none")
};

// Parses "role=NAME[,NAME,NAME]" or "role=none". A single NAME for a 3-component role that is not
// a channel itself is taken as a prefix: NAME.R/G/B or NAME.X/Y/Z. Throws bnr::Error(InvalidArgument).
ChannelOverride parse_channel_override(std::string_view text);

enum class FileKind { Input, GBuffer };

struct LayoutFile {
    std::string path;
    FileKind kind = FileKind::Input;
    const ExrImage* image = nullptr;  // channel names and size (pixels needed only for gather)
};

struct ChannelRef {
    std::size_t file = 0;  // index into the files given to resolve_layout
    std::string name;
};

struct RoleBinding {
    std::vector<ChannelRef> channels;  // role_components(role) entries
    std::string source;                // "generic layout", "Mitsuba 3 moment", "Mitsuba 3 aov", "--channels"
};

struct Layout {
    int width = 0;
    int height = 0;
    std::array<std::optional<RoleBinding>, kRoleCount> roles;
    std::vector<std::string> notes;  // things the user should know (printed as warnings by the CLI)

    bool has(Role role) const { return roles[static_cast<std::size_t>(role)].has_value(); }
    // Throws bnr::Error(InvalidInput) if the role is not bound.
    const RoleBinding& binding(Role role) const;
    // One line per bound role: "m2        frame.exr: m2_img.img.R, ... (Mitsuba 3 moment)".
    std::string describe(const std::vector<LayoutFile>& files) const;
};

struct LayoutOptions {
    std::vector<ChannelOverride> overrides;
    // Roles that must be found; the CLI adds Role::Spp when no --spp is given.
    std::vector<Role> required = {Role::Mean, Role::SecondMoment, Role::Normal, Role::Depth};
};

// Resolves every role. Throws bnr::Error(InvalidInput) for mismatched file sizes (naming both files
// and sizes), for missing required roles (one message listing every missing role, the names looked
// for and the channels each file has), and for overrides naming absent channels.
Layout resolve_layout(const std::vector<LayoutFile>& files, const LayoutOptions& options = {});

// The planes of a bound role, interleaved into an image with `channels` >= role_components(role)
// channels; the remaining channels are set to `fill`.
ImageF gather(const std::vector<LayoutFile>& files, const Layout& layout, Role role, int channels,
              float fill = 1.0f);

// What the emission inputs of a layout mean (Settings::emission_semantics), and why bnr takes them so.
// `requested`: what the user said (nullopt: decide). Deciding:
//   1. a second moment found as Mitsuba 3's m2_<emission> (the stock moment(aov(...)) layout) is the
//      mean of e^2 only: SquaredOnly; the generic layout's m2.emission.R/G/B is Exact (docs/api.md);
//   2. then the pixels: a sample's own emission never exceeds its radiance, so a frame whose mean
//      emission exceeds its mean radiance in any channel of a pixel (beyond float rounding:
//      e > M1 + 1e-4 |M1| + 1e-6) holds an independent estimate: Independent.
// A requested semantics is kept, with a note where the pixels contradict it. Without both emission
// roles the result is Exact and nothing is read.
struct EmissionSemanticsChoice {
    EmissionSemantics semantics = EmissionSemantics::Exact;
    std::string reason;                  // one line for the user, e.g. "Mitsuba 3 moment layout: ..."
    std::size_t exceeding_pixels = 0;    // pixels whose emission exceeds their mean radiance
    std::vector<std::string> notes;      // warnings
};
EmissionSemanticsChoice choose_emission_semantics(const std::vector<LayoutFile>& files, const Layout& layout,
                                                  std::optional<EmissionSemantics> requested);

// Pixels where any channel of any bound role (or of the roles listed, if not empty) is NaN, Inf or
// huge (|x| > 1e19, bnr::kLargestInputValue).
struct NonFiniteReport {
    std::size_t pixels = 0;  // number of pixels with at least one non-finite value
    int x = -1, y = -1;      // the first such pixel, in row-major order
    std::string file, channel;
    float value = 0.0f;
};
NonFiniteReport scan_nonfinite(const std::vector<LayoutFile>& files, const Layout& layout,
                               const std::vector<Role>& roles = {});

// The report in words, for an error message (the channel name escaped with printable):
// "3 pixels have NaN, Inf or huge (|x| > 1e19) values (the first: FILE, channel C at pixel
// (x=4, y=7) = nan)". Only for a report with pixels > 0.
std::string describe(const NonFiniteReport& report);

}  // namespace bnr::io
