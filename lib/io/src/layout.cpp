#include "bnr/io/layout.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>
#include <sstream>
#include <tuple>

#include "bnr/error.hpp"

namespace bnr::io {

namespace {

using Names = std::vector<std::string>;

std::string lower(std::string_view s) {
    std::string r(s);
    for (char& c : r) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return r;
}

bool starts_with(std::string_view s, std::string_view p) { return s.substr(0, p.size()) == p; }

// The names as printed in messages (bnr::io::printable: a file's names may hold any bytes).
std::string join(const Names& names, const char* sep = ",") {
    std::string r;
    for (std::size_t i = 0; i < names.size(); ++i) {
        if (i) r += sep;
        r += printable(names[i]);
    }
    return r;
}

std::string trim(std::string_view s) {
    std::size_t b = 0, e = s.size();
    while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
    while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
    return std::string(s.substr(b, e - b));
}

std::size_t idx(Role r) { return static_cast<std::size_t>(r); }

// --- what each role is looked for as -------------------------------------------------------------

struct RoleSpec {
    const char* name;
    const char* description;
    int components;
    Names generic;                  // the generic layout's exact names
    Names bases;                    // usual (lower-case) names for auto-detection
    std::vector<Names> suffixes;    // suffix sets (one suffix per component)
    bool bare = false;              // a single-channel role may be a bare name ("depth", "spp")
    bool colour = false;            // searched in the input files first
    bool own_kind_only = false;     // found by name only in files of its kind (colour: input files)
};

const std::vector<Names> kXYZ = {{"X", "Y", "Z"}, {"x", "y", "z"}, {"R", "G", "B"}, {"r", "g", "b"}};
const std::vector<Names> kRGB = {{"R", "G", "B"}, {"r", "g", "b"}, {"X", "Y", "Z"}, {"x", "y", "z"}};

const std::array<RoleSpec, kRoleCount>& specs() {
    static const std::array<RoleSpec, kRoleCount> s = {{
        {"mean", "first moment RGB (the mean of the samples)", 3, {"R", "G", "B"}, {}, kRGB, false, true},
        {"m2", "second moment RGB (the mean of the squared samples)", 3, {"m2.R", "m2.G", "m2.B"}, {}, kRGB, false,
         true},
        {"normal", "shading normal XYZ", 3, {"normal.X", "normal.Y", "normal.Z"},
         {"normal", "normals", "n", "nn", "sh_normal", "shading_normal", "sn"}, kXYZ, false, false},
        {"depth", "linear depth", 1, {"depth"}, {"depth", "dd", "z", "distance"},
         {{"T"}, {"Z"}, {"Y"}, {"V"}, {"R"}}, true, false},
        {"albedo", "albedo RGB", 3, {"albedo.R", "albedo.G", "albedo.B"}, {"albedo", "alb", "aa", "diffuse_albedo"}, kRGB,
         false, false},
        {"position", "world position XYZ", 3, {"position.X", "position.Y", "position.Z"},
         {"position", "pos", "pp", "p", "world_position"}, kXYZ, false, false},
        {"spp", "per-pixel sample count", 1, {"spp"}, {"spp", "sample_count", "samples"}, {{"Y"}, {"T"}, {"V"}}, true,
         true},
        {"emission", "the frame's directly visible emission RGB (mean over its samples)", 3,
         {"emission.R", "emission.G", "emission.B"}, {"emission", "emit", "emitted"}, kRGB, false, true, true},
        {"m2_emission", "second moment of the emission RGB (mean of L^2 - (L - e)^2 over the samples)", 3,
         {"m2.emission.R", "m2.emission.G", "m2.emission.B"}, {}, kRGB, false, true, true},
        {"converged_emission", "converged directly visible emission RGB (G-buffer)", 3,
         {"emission.R", "emission.G", "emission.B"}, {"emission", "emit", "emitted"}, kRGB, false, false, true},
    }};
    return s;
}

const RoleSpec& spec(Role r) { return specs()[idx(r)]; }

std::string looked_for(Role r) {
    const RoleSpec& s = spec(r);
    std::string text = join(s.generic) + " (generic layout)";
    if (r == Role::Mean) return text + ", or <K>.<J>.R/G/B beside m2_<K>.<J>.R/G/B (Mitsuba 3 moment(aov(...)))";
    if (r == Role::SecondMoment) return text + ", or m2_<K>.<J>.R/G/B (Mitsuba 3 moment(aov(...)))";
    if (r == Role::EmissionSecondMoment) return text + " in an input file, or m2_<emission channel>";
    std::string suffixes;
    for (const Names& set : s.suffixes) {
        if (!suffixes.empty()) suffixes += " or ";
        suffixes += join(set, "/");
    }
    text += ", or [<prefix>.]NAME." + suffixes;
    if (s.bare) text += " or a bare NAME";
    text += " with NAME one of " + join(s.bases, ", ") + " (any case)";
    return text;
}

// --- matching ---------------------------------------------------------------------------------------

struct Candidate {
    std::tuple<int, int, int, std::size_t, std::string> rank;
    Names names;
    bool generic = false;
};

// Finds a role's channels in one file by the usual names. Never uses "m2_" channels, nor "m2."
// ones (the generic layout's second moments: m2.emission.R is not an emission).
std::optional<Candidate> detect_in_file(Role role, const ExrImage& image) {
    const RoleSpec& s = spec(role);
    std::optional<Candidate> best;
    auto offer = [&](Candidate c) {
        if (!best || c.rank < best->rank) best = std::move(c);
    };

    // The generic layout's exact names.
    bool all = true;
    for (const std::string& n : s.generic) all = all && image.has(n);
    if (all) offer({{0, 0, 0, 0, ""}, s.generic, true});

    for (const auto& [name, plane] : image.channels) {
        (void)plane;
        if (starts_with(name, "m2_") || starts_with(name, "m2.")) continue;
        const std::size_t dot = name.rfind('.');
        // Bare single-channel names: [<prefix>.]BASE
        if (s.bare) {
            const std::string prefix = dot == std::string::npos ? "" : name.substr(0, dot + 1);
            const std::string base = dot == std::string::npos ? name : name.substr(dot + 1);
            const auto it = std::find(s.bases.begin(), s.bases.end(), lower(base));
            if (it != s.bases.end()) {
                // "Z" beside "X" and "Y" is the Z of an XYZ colour, not depth.
                const bool xyz = lower(base) == "z" && (image.has(prefix + "X") || image.has(prefix + "Y"));
                if (!xyz)
                    offer({{1, static_cast<int>(it - s.bases.begin()), 0, prefix.size(), name}, {name}, false});
            }
        }
        if (dot == std::string::npos || dot == 0) continue;
        const std::string suffix = name.substr(dot + 1);
        const std::string head = name.substr(0, dot);  // [<prefix>.]BASE
        const std::size_t dot2 = head.rfind('.');
        const std::string base = dot2 == std::string::npos ? head : head.substr(dot2 + 1);
        const std::size_t prefix_len = dot2 == std::string::npos ? 0 : dot2 + 1;
        const auto it = std::find(s.bases.begin(), s.bases.end(), lower(base));
        if (it == s.bases.end()) continue;
        for (std::size_t set = 0; set < s.suffixes.size(); ++set) {
            const Names& sfx = s.suffixes[set];
            if (sfx[0] != suffix) continue;
            Names names;
            bool ok = true;
            for (const std::string& c : sfx) {
                names.push_back(head + "." + c);
                ok = ok && image.has(names.back());
            }
            if (ok)
                offer({{1, static_cast<int>(it - s.bases.begin()), static_cast<int>(set), prefix_len, name}, names,
                       false});
        }
    }
    return best;
}

// Mitsuba 3's moment integrator: m2_<P>.R/G/B (RGB, from an inner aov integrator) beside <P>.R/G/B.
struct MomentCandidate {
    std::string prefix;  // <P>
    Names m2, mean;      // mean empty if <P>.R/G/B is absent
};

bool is_gbuffer_base(const std::string& component) {
    const std::string l = lower(component);
    for (Role r : {Role::Normal, Role::Depth, Role::Albedo, Role::Position, Role::Spp, Role::Emission,
                   Role::ConvergedEmission})
        for (const std::string& b : spec(r).bases)
            if (l == b) return true;
    return false;
}

std::optional<MomentCandidate> detect_moment(const ExrImage& image, Names* xyz_only) {
    std::optional<MomentCandidate> best;
    std::tuple<int, std::size_t, std::string> best_rank;
    for (const auto& [name, plane] : image.channels) {
        (void)plane;
        if (!starts_with(name, "m2_")) continue;
        const std::size_t dot = name.rfind('.');
        if (dot == std::string::npos) continue;
        const std::string suffix = name.substr(dot + 1);
        const std::string p = name.substr(3, dot - 3);
        if (p.empty()) continue;
        const std::size_t last = p.rfind('.');
        if (is_gbuffer_base(last == std::string::npos ? p : p.substr(last + 1))) continue;
        if (suffix == "X" && image.has("m2_" + p + ".Y") && image.has("m2_" + p + ".Z") && xyz_only)
            xyz_only->push_back("m2_" + p + ".X/Y/Z");
        if (suffix != "R" || !image.has("m2_" + p + ".G") || !image.has("m2_" + p + ".B")) continue;
        const bool alpha = image.has("m2_" + p + ".A") || image.has(p + ".A");
        const auto rank = std::make_tuple(alpha ? 0 : 1, p.size(), p);
        if (best && !(rank < best_rank)) continue;
        MomentCandidate c;
        c.prefix = p;
        c.m2 = {"m2_" + p + ".R", "m2_" + p + ".G", "m2_" + p + ".B"};
        if (image.has(p + ".R") && image.has(p + ".G") && image.has(p + ".B")) c.mean = {p + ".R", p + ".G", p + ".B"};
        best = c;
        best_rank = rank;
    }
    return best;
}

// `by_name`: for finding a role by its usual names, where a role of one kind of file only
// (the emission roles) is not looked for in the other kind.
std::vector<std::size_t> search_order(const std::vector<LayoutFile>& files, Role role, bool by_name = false) {
    std::vector<std::size_t> order;
    const FileKind first = spec(role).colour ? FileKind::Input : FileKind::GBuffer;
    for (std::size_t i = 0; i < files.size(); ++i)
        if (files[i].kind == first) order.push_back(i);
    if (by_name && spec(role).own_kind_only) return order;
    for (std::size_t i = 0; i < files.size(); ++i)
        if (files[i].kind != first) order.push_back(i);
    return order;
}

RoleBinding bind(std::size_t file, const Names& names, std::string source) {
    RoleBinding b;
    for (const std::string& n : names) b.channels.push_back({file, n});
    b.source = std::move(source);
    return b;
}

std::string channel_list(const ExrImage& image) {
    const Names names = image.channel_names();
    constexpr std::size_t kMax = 200;
    Names shown(names.begin(), names.begin() + static_cast<std::ptrdiff_t>(std::min(names.size(), kMax)));
    std::string text = names.empty() ? "(none)" : join(shown, ", ");
    if (names.size() > kMax) text += ", ... and " + std::to_string(names.size() - kMax) + " more";
    return text;
}

std::string file_list(const std::vector<LayoutFile>& files) {
    Names paths;
    for (const LayoutFile& f : files) paths.push_back(f.path);
    return join(paths, ", ");
}

RoleBinding resolve_override(const std::vector<LayoutFile>& files, const ChannelOverride& o) {
    const RoleSpec& s = spec(o.role);
    const std::vector<std::size_t> order = search_order(files, o.role);
    auto find = [&](const std::string& name) -> std::optional<std::size_t> {
        for (std::size_t f : order)
            if (files[f].image->has(name)) return f;
        return std::nullopt;
    };
    const std::string what = std::string("--channels ") + s.name + "=" + join(o.names);
    const std::string have = [&] {
        std::string t;
        for (const LayoutFile& f : files) t += "\n  " + f.path + " has channels: " + channel_list(*f.image);
        return t;
    }();

    Names names = o.names;
    if (names.size() == 1 && s.components == 3) {
        const std::string prefix = names[0];
        if (find(prefix))
            throw Error(ErrorCode::InvalidInput, what + ": " + s.name + " needs " + std::to_string(s.components) +
                                                     " channels (" + s.description + "), one given");
        std::optional<Names> hit;
        Names tried;
        for (const Names& set : s.suffixes) {
            Names cand;
            bool ok = true;
            for (const std::string& sfx : set) {
                cand.push_back(prefix + "." + sfx);
                ok = ok && find(cand.back()).has_value();
            }
            tried.push_back(prefix + "." + join(set, "/"));
            if (ok) {
                hit = cand;
                break;
            }
        }
        if (!hit)
            throw Error(ErrorCode::InvalidInput, what + ": no channels " + join(tried, " or ") + " in " +
                                                     file_list(files) + have);
        names = *hit;
    }
    if (static_cast<int>(names.size()) != s.components)
        throw Error(ErrorCode::InvalidInput, what + ": " + s.name + " needs " + std::to_string(s.components) +
                                                 " channel name" + (s.components == 1 ? "" : "s") + " (" +
                                                 s.description + "), " + std::to_string(names.size()) + " given");
    RoleBinding b;
    b.source = "--channels";
    for (const std::string& n : names) {
        const auto f = find(n);
        if (!f)
            throw Error(ErrorCode::InvalidInput,
                        what + ": no channel '" + n + "' in " + file_list(files) + have);
        b.channels.push_back({*f, n});
    }
    return b;
}

}  // namespace

const char* role_name(Role role) { return spec(role).name; }
const char* role_description(Role role) { return spec(role).description; }
int role_components(Role role) { return spec(role).components; }

std::optional<Role> role_from_name(std::string_view name) {
    const std::string l = lower(trim(name));
    for (Role r : kAllRoles)
        if (l == spec(r).name) return r;
    if (l == "m1") return Role::Mean;
    if (l == "second_moment") return Role::SecondMoment;
    if (l == "n") return Role::Normal;
    if (l == "z") return Role::Depth;
    if (l == "pos") return Role::Position;
    if (l == "sample_count") return Role::Spp;
    if (l == "emission_m2" || l == "emission_second_moment") return Role::EmissionSecondMoment;
    if (l == "emission_converged") return Role::ConvergedEmission;
    return std::nullopt;
}

ChannelOverride parse_channel_override(std::string_view text) {
    const std::size_t eq = text.find('=');
    auto roles = [] {
        Names n;
        for (Role r : kAllRoles) n.push_back(role_name(r));
        return join(n, ", ");
    };
    if (eq == std::string_view::npos)
        throw Error(ErrorCode::InvalidArgument, "--channels '" + std::string(text) +
                                                    "': expected ROLE=NAME[,NAME,NAME] with ROLE one of " + roles());
    const auto role = role_from_name(text.substr(0, eq));
    if (!role)
        throw Error(ErrorCode::InvalidArgument, "--channels '" + std::string(text) + "': unknown role '" +
                                                    trim(text.substr(0, eq)) + "' (roles: " + roles() + ")");
    ChannelOverride o;
    o.role = *role;
    const std::string value = trim(text.substr(eq + 1));
    if (lower(value) == "none") return o;
    std::size_t start = 0;
    for (;;) {
        const std::size_t comma = value.find(',', start);
        const std::string name = trim(value.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
        if (name.empty())
            throw Error(ErrorCode::InvalidArgument, "--channels '" + std::string(text) + "': empty channel name");
        o.names.push_back(name);
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    const int n = static_cast<int>(o.names.size());
    if (n != role_components(o.role) && !(n == 1 && role_components(o.role) == 3))
        throw Error(ErrorCode::InvalidArgument,
                    "--channels '" + std::string(text) + "': " + role_name(o.role) + " takes " +
                        std::to_string(role_components(o.role)) + " channel name" +
                        (role_components(o.role) == 1 ? "" : "s (or one prefix)") + ", " + std::to_string(n) +
                        " given");
    return o;
}

const RoleBinding& Layout::binding(Role role) const {
    const auto& b = roles[idx(role)];
    if (!b) throw Error(ErrorCode::InvalidInput, std::string("no channels bound for role '") + role_name(role) + "'");
    return *b;
}

std::string Layout::describe(const std::vector<LayoutFile>& files) const {
    std::ostringstream out;
    for (Role r : kAllRoles) {
        const auto& b = roles[idx(r)];
        if (!b) continue;
        std::string name = role_name(r);
        name.resize(std::max<std::size_t>(10, name.size() + 1), ' ');
        out << name;
        std::size_t last_file = static_cast<std::size_t>(-1);
        for (std::size_t i = 0; i < b->channels.size(); ++i) {
            const ChannelRef& c = b->channels[i];
            if (c.file != last_file) {
                out << (i ? "; " : "") << (c.file < files.size() ? files[c.file].path : "?") << ": ";
                last_file = c.file;
            } else {
                out << ", ";
            }
            out << printable(c.name);
        }
        out << " (" << b->source << ")\n";
    }
    return out.str();
}

Layout resolve_layout(const std::vector<LayoutFile>& files, const LayoutOptions& options) {
    if (files.empty()) throw Error(ErrorCode::InvalidArgument, "no input files");
    for (const LayoutFile& f : files)
        if (!f.image) throw Error(ErrorCode::InvalidArgument, f.path + ": no image given to resolve_layout");

    Layout layout;
    const LayoutFile& first = files.front();
    layout.width = first.image->width;
    layout.height = first.image->height;
    for (const LayoutFile& f : files) {
        const ExrImage& im = *f.image;
        if (im.width != layout.width || im.height != layout.height)
            throw Error(ErrorCode::InvalidInput,
                        "size mismatch: " + first.path + " is " + std::to_string(layout.width) + " x " +
                            std::to_string(layout.height) + " but " + f.path + " is " + std::to_string(im.width) +
                            " x " + std::to_string(im.height));
        if (im.data_origin_x != first.image->data_origin_x || im.data_origin_y != first.image->data_origin_y)
            throw Error(ErrorCode::InvalidInput,
                        "data windows differ: " + first.path + " starts at (" +
                            std::to_string(first.image->data_origin_x) + ", " +
                            std::to_string(first.image->data_origin_y) + ") but " + f.path + " at (" +
                            std::to_string(im.data_origin_x) + ", " + std::to_string(im.data_origin_y) + ")");
        if (im.parts > 1)
            layout.notes.push_back(f.path + " has " + std::to_string(im.parts) +
                                   " parts; only the first part is read");
    }

    // Overrides (the last one given for a role wins).
    std::array<std::optional<ChannelOverride>, kRoleCount> overrides;
    for (const ChannelOverride& o : options.overrides) overrides[idx(o.role)] = o;
    std::array<bool, kRoleCount> off{};
    for (Role r : kAllRoles) {
        const auto& o = overrides[idx(r)];
        if (!o) continue;
        if (o->names.empty()) {
            off[idx(r)] = true;
            continue;
        }
        layout.roles[idx(r)] = resolve_override(files, *o);
    }

    Names xyz_only;
    // Second moment, then the mean beside it.
    std::optional<std::size_t> m2_file;
    std::optional<Names> paired_mean;
    if (!layout.has(Role::SecondMoment) && !off[idx(Role::SecondMoment)]) {
        for (std::size_t f : search_order(files, Role::SecondMoment)) {
            const ExrImage& im = *files[f].image;
            if (im.has("m2.R") && im.has("m2.G") && im.has("m2.B")) {
                layout.roles[idx(Role::SecondMoment)] = bind(f, spec(Role::SecondMoment).generic, "generic layout");
                m2_file = f;
                break;
            }
            Names xyz;
            if (auto c = detect_moment(im, &xyz)) {
                layout.roles[idx(Role::SecondMoment)] = bind(f, c->m2, "Mitsuba 3 moment");
                m2_file = f;
                if (!c->mean.empty()) paired_mean = c->mean;
                break;
            }
            for (const std::string& x : xyz) xyz_only.push_back(files[f].path + ": " + x);
        }
    } else if (layout.has(Role::SecondMoment)) {
        m2_file = layout.binding(Role::SecondMoment).channels.front().file;
    }
    if (!layout.has(Role::Mean) && !off[idx(Role::Mean)]) {
        if (paired_mean) {
            layout.roles[idx(Role::Mean)] = bind(*m2_file, *paired_mean, "Mitsuba 3 moment");
        } else {
            std::vector<std::size_t> order = search_order(files, Role::Mean);
            if (m2_file) {
                order.erase(std::find(order.begin(), order.end(), *m2_file));
                order.insert(order.begin(), *m2_file);
            }
            for (std::size_t f : order) {
                const ExrImage& im = *files[f].image;
                if (im.has("R") && im.has("G") && im.has("B")) {
                    layout.roles[idx(Role::Mean)] = bind(f, spec(Role::Mean).generic, "generic layout");
                    break;
                }
            }
        }
    }

    // The other roles by name.
    for (Role r : {Role::Normal, Role::Depth, Role::Albedo, Role::Position, Role::Spp, Role::Emission,
                   Role::ConvergedEmission}) {
        if (layout.has(r) || off[idx(r)]) continue;
        for (std::size_t f : search_order(files, r, true)) {
            if (auto c = detect_in_file(r, *files[f].image)) {
                layout.roles[idx(r)] = bind(f, c->names, c->generic ? "generic layout" : "auto-detected");
                break;
            }
        }
    }
    // The emission's second moment: the generic names, else m2_ before the emission's own names
    // (what Mitsuba 3's moment integrator writes for an AOV called emission).
    if (!layout.has(Role::EmissionSecondMoment) && !off[idx(Role::EmissionSecondMoment)]) {
        for (std::size_t f : search_order(files, Role::EmissionSecondMoment, true)) {
            const Names& generic = spec(Role::EmissionSecondMoment).generic;
            if (std::all_of(generic.begin(), generic.end(), [&](const std::string& n) { return files[f].image->has(n); })) {
                layout.roles[idx(Role::EmissionSecondMoment)] = bind(f, generic, "generic layout");
                break;
            }
        }
        if (!layout.has(Role::EmissionSecondMoment) && layout.has(Role::Emission)) {
            const RoleBinding& e = layout.binding(Role::Emission);
            const std::size_t f = e.channels.front().file;
            Names names;
            for (const ChannelRef& c : e.channels) names.push_back("m2_" + c.name);
            if (std::all_of(names.begin(), names.end(), [&](const std::string& n) { return files[f].image->has(n); }))
                layout.roles[idx(Role::EmissionSecondMoment)] = bind(f, names, "Mitsuba 3 moment");
        }
    }

    // Missing required roles: one message for all of them.
    std::vector<Role> missing;
    for (Role r : options.required) {
        if (off[idx(r)])
            throw Error(ErrorCode::InvalidInput,
                        std::string("--channels ") + role_name(r) + "=none: " + role_name(r) + " (" +
                            role_description(r) + ") is required");
        if (!layout.has(r) && std::find(missing.begin(), missing.end(), r) == missing.end()) missing.push_back(r);
    }
    if (!missing.empty()) {
        std::string msg = file_list(files) + ": missing channel" + (missing.size() > 1 ? "s for roles " : "s for role ");
        for (std::size_t i = 0; i < missing.size(); ++i) msg += (i ? ", " : "") + std::string(role_name(missing[i]));
        for (Role r : missing) {
            msg += std::string("\n  ") + role_name(r) + " (" + role_description(r) + "): looked for " + looked_for(r);
            if (r == Role::SecondMoment && !xyz_only.empty())
                msg += "\n    found only " + join(xyz_only, ", ") +
                       ": Mitsuba's moment integrator squares XYZ, not RGB; render moment(aov(path)) with the "
                       "aov integrator passing the colour through (docs/cli.md)";
            if (r == Role::Spp) msg += "\n    or give the frame's sample count with --spp N";
        }
        for (const LayoutFile& f : files) msg += "\n  " + f.path + " has channels: " + channel_list(*f.image);
        msg += "\n  name the channels with --channels ROLE=NAME[,NAME,NAME]";
        throw Error(ErrorCode::InvalidInput, msg);
    }

    // Notes.
    // With positions the depth is only the plane term's distance scale, for which the distance along
    // the ray is right; only the depth fit (no positions) assumes planar depth.
    if (layout.has(Role::Depth) && !layout.has(Role::Position)) {
        const std::string& n = layout.binding(Role::Depth).channels.front().name;
        if (n.size() > 2 && n.compare(n.size() - 2, 2, ".T") == 0)
            layout.notes.push_back("depth '" + printable(n) +
                                   "' looks like Mitsuba's depth AOV: the distance along the camera ray, not planar "
                                   "depth; the depth-fit term treats it as planar depth (give positions to use the plane term)");
    }
    return layout;
}

ImageF gather(const std::vector<LayoutFile>& files, const Layout& layout, Role role, int channels, float fill) {
    const RoleBinding& b = layout.binding(role);
    if (channels < static_cast<int>(b.channels.size()))
        throw Error(ErrorCode::InvalidArgument, std::string("gather: ") + role_name(role) + " needs at least " +
                                                    std::to_string(b.channels.size()) + " channels");
    ImageF image(layout.width, layout.height, channels, fill);
    for (std::size_t c = 0; c < b.channels.size(); ++c) {
        const ChannelRef& ref = b.channels[c];
        if (ref.file >= files.size() || !files[ref.file].image)
            throw Error(ErrorCode::InvalidArgument, "gather: bad file index");
        const ExrImage& im = *files[ref.file].image;
        const std::vector<float>& plane = im.channel(ref.name);
        if (plane.size() != image.pixel_count())
            throw Error(ErrorCode::InvalidInput, files[ref.file].path + ": channel '" + printable(ref.name) +
                                                     "' has no pixel data (" + std::to_string(plane.size()) +
                                                     " values for " + std::to_string(image.pixel_count()) +
                                                     " pixels)");
        for (std::size_t i = 0; i < plane.size(); ++i) image.data[i * channels + c] = plane[i];
    }
    return image;
}

NonFiniteReport scan_nonfinite(const std::vector<LayoutFile>& files, const Layout& layout,
                               const std::vector<Role>& roles) {
    struct Plane {
        const std::vector<float>* data;
        const ChannelRef* ref;
    };
    std::vector<Plane> planes;
    for (Role r : kAllRoles) {
        if (!layout.has(r)) continue;
        if (!roles.empty() && std::find(roles.begin(), roles.end(), r) == roles.end()) continue;
        for (const ChannelRef& ref : layout.binding(r).channels)
            planes.push_back({&files.at(ref.file).image->channel(ref.name), &ref});
    }
    NonFiniteReport report;
    const std::size_t n = static_cast<std::size_t>(layout.width) * layout.height;
    for (std::size_t i = 0; i < n; ++i) {
        for (const Plane& p : planes) {
            if (i >= p.data->size()) continue;
            const float v = (*p.data)[i];
            if (usable_input_value(v)) continue;
            if (report.pixels == 0) {
                report.x = static_cast<int>(i % static_cast<std::size_t>(layout.width));
                report.y = static_cast<int>(i / static_cast<std::size_t>(layout.width));
                report.file = files[p.ref->file].path;
                report.channel = p.ref->name;
                report.value = v;
            }
            ++report.pixels;
            break;
        }
    }
    return report;
}

std::string describe(const NonFiniteReport& report) {
    std::ostringstream value;
    value << report.value;
    return std::to_string(report.pixels) + " pixel" + (report.pixels == 1 ? " has" : "s have") +
           " NaN, Inf or huge (|x| > 1e19) values (the first: " + report.file + ", channel " +
           printable(report.channel) + " at pixel (x=" + std::to_string(report.x) + ", y=" + std::to_string(report.y) +
           ") = " + value.str() + ")";
}

EmissionSemanticsChoice choose_emission_semantics(const std::vector<LayoutFile>& files, const Layout& layout,
                                                  std::optional<EmissionSemantics> requested) {
    EmissionSemanticsChoice choice;
    if (!layout.has(Role::Emission) || !layout.has(Role::EmissionSecondMoment)) {
        choice.reason = "no emission inputs";
        return choice;
    }
    const bool mitsuba = layout.binding(Role::EmissionSecondMoment).source == "Mitsuba 3 moment";
    const ImageF mean = gather(files, layout, Role::Mean, 3);
    const ImageF emission = gather(files, layout, Role::Emission, 3);
    for (std::size_t i = 0; i < mean.pixel_count(); ++i) {
        bool exceeds = false;
        for (int c = 0; c < 3; ++c) {
            const float m = mean.data[i * 3 + c], e = emission.data[i * 3 + c];
            exceeds = exceeds || (std::isfinite(m) && std::isfinite(e) && e > m + 1e-4f * std::abs(m) + 1e-6f);
        }
        choice.exceeding_pixels += exceeds ? 1 : 0;
    }
    const std::string exceeding = std::to_string(choice.exceeding_pixels) + " pixel" +
                                  (choice.exceeding_pixels == 1 ? "" : "s") +
                                  " where the frame's emission exceeds its mean radiance";
    if (requested) {
        choice.semantics = *requested;
        choice.reason = "as requested";
        if (choice.exceeding_pixels > 0 && *requested != EmissionSemantics::Independent)
            choice.notes.push_back(exceeding + ": a sample's own emission cannot exceed its radiance, so the emission "
                                   "looks like an independent estimate (--emission-semantics independent)");
        return choice;
    }
    if (choice.exceeding_pixels > 0) {
        choice.semantics = EmissionSemantics::Independent;
        choice.reason = exceeding + ": not the samples' own emission, taken as an independent estimate on the same rays "
                        "(e.g. a volpath emission pass in a medium)";
    } else if (mitsuba) {
        choice.semantics = EmissionSemantics::SquaredOnly;
        choice.reason = "Mitsuba 3 moment layout: the emission's second moment is the mean of e^2, without the cross term "
                        "2 e (L - e), which is approximated as 2 e (M1 - e)";
    } else {
        choice.semantics = EmissionSemantics::Exact;
        choice.reason = "generic layout: m2.emission is the mean of L^2 - (L - e)^2 (docs/api.md)";
    }
    return choice;
}

}  // namespace bnr::io
