#version 450
// The viewer's canvas, drawn as a full-window triangle under the UI: one or two views (split by a
// divider) of the RGBA32F images, zoomed and panned, exposed and tone mapped, sRGB-encoded (the
// swapchain is UNORM). A fragment shader rather than a compute pass because lavapipe runs compute
// dispatches of every device in one thread pool: a canvas dispatch would wait behind the engine's
// trace. Storage images are declared with their format: lavapipe cannot read format-less ones.

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D img_mc;
layout(set = 0, binding = 1, rgba32f) uniform readonly image2D img_ours;
layout(set = 0, binding = 2, rgba32f) uniform readonly image2D img_ref;
layout(set = 0, binding = 3, rgba32f) uniform readonly image2D img_mean;
layout(set = 0, binding = 4, rgba32f) uniform readonly image2D img_var;
layout(location = 0) out vec4 out_color;

layout(push_constant) uniform Params {
    ivec2 canvas_size;
    ivec2 image_size;
    vec2 pan;        // screen position of the image's top-left corner
    float zoom;      // screen pixels per image pixel
    float divider;   // x of the divider in screen pixels
    int left_view;
    int right_view;
    int split;
    int tone_map;    // 0 clamp, 1 Reinhard, 2 ACES fit
    float exposure;  // linear factor
    float error_gain;
    int has_ref;
    int grid;
    int has_content;  // 0 until the first output arrived
} pc;

// View ids: viewer/view_state.hpp, View.
const int view_mc = 0, view_ours = 1, view_ref = 2, view_err_mc = 3, view_err_ours = 4, view_mean = 5, view_var = 6;

float luminance(vec3 c) { return dot(c, vec3(0.2126, 0.7152, 0.0722)); }

vec3 srgb_encode(vec3 v) {
    v = clamp(v, 0.0, 1.0);
    return mix(12.92 * v, 1.055 * pow(v, vec3(1.0 / 2.4)) - 0.055, greaterThan(v, vec3(0.0031308)));
}

vec3 tone_map(vec3 x) {
    x = max(x, vec3(0.0));
    if (pc.tone_map == 1) return x / (1.0 + x);
    if (pc.tone_map == 2) return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);  // Narkowicz's ACES fit
    return x;
}

bool bad(vec3 v) { return any(isnan(v)) || any(isinf(v)); }

// The display colour (already sRGB-encoded) of `view` at image pixel p.
vec3 shade(int view, ivec2 p) {
    if ((view == view_ref || view == view_err_mc || view == view_err_ours) && pc.has_ref == 0) {
        // No reference: dark red hatching.
        return ((p.x + p.y) / 4) % 2 == 0 ? vec3(0.25, 0.05, 0.05) : vec3(0.1, 0.02, 0.02);
    }
    vec3 v;
    if (view == view_err_mc || view == view_err_ours) {
        vec3 x = (view == view_err_mc ? imageLoad(img_mc, p) : imageLoad(img_ours, p)).rgb;
        float e = (luminance(x) - luminance(imageLoad(img_ref, p).rgb)) * pc.exposure * pc.error_gain;
        if (isnan(e) || isinf(e)) return vec3(1, 0, 1);
        // Signed: positive red, negative blue, zero black.
        float t = clamp(abs(e), 0.0, 1.0);
        return srgb_encode(e > 0.0 ? vec3(t, 0.15 * t, 0.05 * t) : vec3(0.05 * t, 0.35 * t, t));
    }
    if (view == view_mc) v = imageLoad(img_mc, p).rgb;
    else if (view == view_ours) v = imageLoad(img_ours, p).rgb;
    else if (view == view_ref) v = imageLoad(img_ref, p).rgb;
    else if (view == view_mean) v = imageLoad(img_mean, p).rgb;
    else v = imageLoad(img_var, p).rgb;
    if (bad(v)) return vec3(1, 0, 1);  // NaN / Inf in magenta
    return srgb_encode(tone_map(v * pc.exposure));
}

void main() {
    ivec2 s = ivec2(gl_FragCoord.xy);
    vec2 q = (vec2(s) + 0.5 - pc.pan) / pc.zoom;  // position in image pixels
    ivec2 p = ivec2(floor(q));
    vec3 c;
    if (pc.has_content == 0 || p.x < 0 || p.y < 0 || p.x >= pc.image_size.x || p.y >= pc.image_size.y) {
        c = ((s.x / 16 + s.y / 16) % 2 == 0) ? vec3(0.11) : vec3(0.14);  // checkerboard outside the image
    } else {
        int view = (pc.split != 0 && float(s.x) + 0.5 >= pc.divider) ? pc.right_view : pc.left_view;
        c = shade(view, p);
        if (pc.grid != 0 && pc.zoom >= 8.0) {
            vec2 f = fract(q);
            float edge = 1.0 / pc.zoom;
            if (f.x < edge || f.y < edge) c = mix(c, vec3(0.5), 0.35);
        }
    }
    if (pc.split != 0 && abs(float(s.x) + 0.5 - pc.divider) < 1.0) c = vec3(1.0);
    out_color = vec4(c, 1.0);
}
