// What the canvas shows: which image (or two, split by a draggable divider), how it is tone mapped,
// and where it sits (zoom and pan). Pure data, shared by the UI, the compositor and the options.
#pragma once

#include <string>

namespace bnr::viewer {

// The images the compositor can show. The order is the shader's (composite.comp, `view_*`).
enum class View : int {
    Mc = 0,         // plain Monte Carlo: the source's mean M1
    Ours = 1,       // bnr's reconstruction
    Reference = 2,  // the converged reference (when there is one)
    ErrorMc = 3,    // signed luminance error MC - reference
    ErrorOurs = 4,  // signed luminance error ours - reference
    Mean = 5,       // bnr's filtered mean E (debug output)
    Variance = 6,   // bnr's remap variance Var (debug output)
};
inline constexpr int kViewCount = 7;

const char* view_name(View v);   // short name used on the command line: mc, ours, ref, err-mc, ...
const char* view_label(View v);  // what the UI shows
bool needs_reference(View v);
// Parses a short name; throws std::runtime_error listing the names otherwise.
View parse_view(const std::string& name);

enum class ToneMap : int { Clamp = 0, Reinhard = 1, Aces = 2 };
const char* tone_map_name(ToneMap t);  // clamp, reinhard, aces
ToneMap parse_tone_map(const std::string& name);

struct ViewState {
    View left = View::Mc;
    View right = View::Ours;
    bool split = true;            // false: only `left` is shown
    float divider = 0.5f;         // split position, as a fraction of the canvas width
    float exposure_ev = 0.0f;     // linear scale 2^ev before tone mapping
    ToneMap tone_map = ToneMap::Aces;
    float error_scale_ev = 0.0f;  // extra gain for the signed error views (2^ev)
    float zoom = 0.0f;            // screen pixels per image pixel; 0: fit the canvas (resolved by the app)
    float pan_x = 0.0f, pan_y = 0.0f;  // screen position of the image's top-left corner
    bool pixel_grid = true;       // outline pixels when zoomed in to >= 8x

    bool operator==(const ViewState&) const = default;
};

// Parses "mc", "split:mc,ours" etc. into `state`; throws std::runtime_error on a bad spec.
void parse_view_spec(const std::string& spec, ViewState& state);

}  // namespace bnr::viewer
