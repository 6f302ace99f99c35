#include "view_state.hpp"

#include <array>
#include <stdexcept>

namespace bnr::viewer {
namespace {

struct ViewInfo {
    const char* name;
    const char* label;
    bool reference;
};
constexpr std::array<ViewInfo, kViewCount> kViews = {{
    {"mc", "MC (plain Monte Carlo)", false},
    {"ours", "ours (bnr)", false},
    {"ref", "reference", true},
    {"err-mc", "signed error MC - ref", true},
    {"err-ours", "signed error ours - ref", true},
    {"mean", "E (filtered mean)", false},
    {"var", "Var (remap variance)", false},
}};

std::string all_names() {
    std::string s;
    for (const ViewInfo& v : kViews) s += (s.empty() ? "" : ", ") + std::string(v.name);
    return s;
}

}  // namespace

const char* view_name(View v) { return kViews[static_cast<std::size_t>(v)].name; }
const char* view_label(View v) { return kViews[static_cast<std::size_t>(v)].label; }
bool needs_reference(View v) { return kViews[static_cast<std::size_t>(v)].reference; }

View parse_view(const std::string& name) {
    for (int i = 0; i < kViewCount; ++i)
        if (name == kViews[static_cast<std::size_t>(i)].name) return static_cast<View>(i);
    throw std::runtime_error("unknown view '" + name + "' (" + all_names() + ")");
}

const char* tone_map_name(ToneMap t) {
    switch (t) {
        case ToneMap::Clamp: return "clamp";
        case ToneMap::Reinhard: return "reinhard";
        case ToneMap::Aces: return "aces";
    }
    return "?";
}

ToneMap parse_tone_map(const std::string& name) {
    if (name == "clamp") return ToneMap::Clamp;
    if (name == "reinhard") return ToneMap::Reinhard;
    if (name == "aces") return ToneMap::Aces;
    throw std::runtime_error("unknown tone map '" + name + "' (clamp, reinhard, aces)");
}

void parse_view_spec(const std::string& spec, ViewState& state) {
    const std::string prefix = "split:";
    if (spec.rfind(prefix, 0) == 0) {
        const std::string rest = spec.substr(prefix.size());
        const auto comma = rest.find(',');
        if (comma == std::string::npos) throw std::runtime_error("--view split:A,B: expected two views, got '" + spec + "'");
        state.left = parse_view(rest.substr(0, comma));
        state.right = parse_view(rest.substr(comma + 1));
        state.split = true;
    } else {
        state.left = parse_view(spec);
        state.split = false;
    }
}

}  // namespace bnr::viewer
