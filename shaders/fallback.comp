#version 450
#extension GL_GOOGLE_include_directive : require
// The perceptual fallback (Settings::fallback_window, bnr_math.h "The perceptual fallback"): after
// the remap (and the noise balance), each pixel's output O is blended towards B, the Monte Carlo
// input with the same emission added back (fallback_base, written by prepare.comp and remap.comp),
// wherever Stein's estimate says that over the window around it O's perceptual error exceeds B's.
//   BLUR_X    scratch 0 = (A_x (Y(O) - Y(B)), gain density g or -1 where O is kept)
//   BLUR_Y    scratch 1 = (l, g, g^2, |l|): the loss density l = (A (Y(O) - Y(B)))^2 - g, the gain
//             density, its square (for the gain's standard error, Settings::fallback_confidence)
//             and the loss's magnitude (for the precision of its running sum, window_sums)
//   WINDOW_X  scratch 0 = their sums over the window's row (one invocation per row)
//   WINDOW_Y  scratch 1 = those summed over the window's column (one invocation per column)
//   BLEND     alpha = fallback_blend of the window's sums; colour = B + alpha (O - B), scratch 1 = Y(O)
//   SUM_BLOCKS, SUM (on the block grid, ping-ponging the balance images, until one texel):
//             the image's sums of Y(O) and of Y(blend), and over the pixels whose input is finite
//             those of Y(input) and of Y(blend)
//   SCALE     colour *= their ratio (with a non-negative marginal), and by the energy limit
//             (Settings::energy_tolerance, bnr_math.h energy_limit_scale)
// These last three also run without the fallback, for the energy limit alone (FLAG_FALLBACK off:
// O is then the colour as it is).
// A is the eye's Gaussian (clamp-to-edge, like the metric); the window counts only pixels inside
// the image. Pixels whose input is not usable (holes) keep O and add nothing. The scale: where a
// window sent back to the input meets one that kept the filter's spread of it, the blend counts
// that energy twice (or not at all); the filter and the input have the same total, and the image
// keeps it.
#include "bnr_bindings.glsl"
#include "bnr_math.h"

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D mean_in;     // the Monte Carlo input, for the energy limit
layout(set = 0, binding = 12, rgba32f) uniform image2D color_io;  // BLEND: each invocation its own texel
layout(set = 0, binding = 28, rgba32f) uniform image2D debug_io;  // BLEND: alpha into the last layer
layout(set = 0, binding = 29, rgba32f) uniform image2D scratch0;
layout(set = 0, binding = 30, rgba32f) uniform image2D scratch1;
layout(set = 0, binding = 31, rgba32f) uniform readonly image2D fallback_base;
layout(set = 0, binding = 23, rgba32f) uniform readonly image2D sums_in;  // the balance images' block grid
layout(set = 0, binding = 24, rgba32f) uniform writeonly image2D sums_out;

bool finite_value(float v) {
    return !isnan(v) && !isinf(v);
}

ivec2 clamped(ivec2 p) {
    return clamp(p, ivec2(0), ivec2(params.width - 1, params.height - 1));
}

// Y(O) - Y(B) at p, 0 where either is not finite or the pixel keeps O.
float difference_at(ivec2 p) {
    vec4 base = imageLoad(fallback_base, p);
    vec3 o = imageLoad(color_io, p).rgb;
    float d = fallback_difference(luminance(o), luminance(base.rgb));
    return base.w >= 0.0 && !isnan(d) && !isinf(d) ? d : 0.0;
}

// Entry t of the line that window_sums reads (rows: scratch 1's row, else scratch 0's column).
vec4 line_entry(bool rows, int t, int line) {
    return rows ? imageLoad(scratch1, ivec2(t, line)) : imageLoad(scratch0, ivec2(line, t));
}

// The window sums along one line of pixels (a row for WINDOW_X: scratch 1 -> scratch 0; a column
// for WINDOW_Y: scratch 0 -> scratch 1), one invocation per line: a running sum, restarted from the
// whole window every BNR_FALLBACK_RESTART pixels so that float rounding cannot build up along the
// line, and wherever an entry that leaves the window dwarfs what stays in it (the gain, its square
// and the loss's magnitude are non-negative: a firefly's squared gain can be ten orders above a
// quiet wall's, and subtracting it would leave its rounding error in the sum for the rest of the
// line). The window counts only pixels inside the image.
void window_sums(bool rows) {
    int line = int(gl_GlobalInvocationID.x) * 8 + int(gl_GlobalInvocationID.y);  // the dispatch is 8 high
    int length = rows ? params.width : params.height;
    if (line >= (rows ? params.height : params.width)) return;
    int r = params.fallback_radius;
    vec4 sums = vec4(0.0);
    for (int i = 0; i < length; ++i) {
        bool afresh = i % BNR_FALLBACK_RESTART == 0;
        if (!afresh) {
            int enter = i + r, leave = i - r - 1;
            if (enter < length) sums += line_entry(rows, enter, line);
            if (leave >= 0) {
                vec4 gone = line_entry(rows, leave, line);
                sums -= gone;
                afresh = any(greaterThan(gone.yzw, BNR_FALLBACK_CANCELLATION * max(sums.yzw, vec3(0.0))));
            }
        }
        if (afresh) {
            sums = vec4(0.0);
            for (int t = max(i - r, 0); t <= min(i + r, length - 1); ++t) sums += line_entry(rows, t, line);
        }
        if (rows) {
            imageStore(scratch0, ivec2(i, line), sums);
        } else {
            imageStore(scratch1, ivec2(line, i), sums);
        }
    }
}

void main() {
    ivec2 q = ivec2(gl_GlobalInvocationID.xy);
    int stage = stage_or(params.fallback_stage);
    if (stage == BNR_FALLBACK_SUM_BLOCKS || stage == BNR_FALLBACK_SUM) {
        // q is a texel of the sums' grid; the source is the image (SUM_BLOCKS) or the previous
        // stage's grid of params.step_px x params.level texels (SUM).
        ivec2 source = stage == BNR_FALLBACK_SUM_BLOCKS ? ivec2(params.width, params.height) : ivec2(params.step_px, params.level);
        ivec2 first = q * BNR_FALLBACK_SUM_BLOCK;
        if (first.x >= source.x || first.y >= source.y) return;
        vec4 sums = vec4(0.0);
        for (int y = 0; y < BNR_FALLBACK_SUM_BLOCK; ++y)
            for (int x = 0; x < BNR_FALLBACK_SUM_BLOCK; ++x) {
                ivec2 p = first + ivec2(x, y);
                if (p.x >= source.x || p.y >= source.y) continue;
                if (stage == BNR_FALLBACK_SUM) {
                    sums += imageLoad(sums_in, p);
                    continue;
                }
                float yb = luminance(imageLoad(color_io, p).rgb);
                float yo = has(FLAG_FALLBACK) ? imageLoad(scratch1, p).x : yb;
                // The input counts where prepare could use it (|x| <= 1e19 as well as finite).
                vec3 input_mean = imageLoad(mean_in, p).rgb;
                float yi = luminance(input_mean);
                if (finite_value(yo) && finite_value(yb)) sums.xy += vec2(yo, yb);
                if (usable3(input_mean) && finite_value(yb)) sums.zw += vec2(yi, yb);
            }
        imageStore(sums_out, q, sums);
        return;
    }
    if (stage == BNR_FALLBACK_WINDOW_X || stage == BNR_FALLBACK_WINDOW_Y) {
        window_sums(stage == BNR_FALLBACK_WINDOW_X);
        return;
    }
    if (!inside(q)) return;
    if (stage == BNR_FALLBACK_SCALE) {
        vec4 total = imageLoad(sums_in, ivec2(0, 0));
        vec4 c = imageLoad(color_io, q);
        float scale = params.marginal != BNR_MARGINAL_UNIFORM && has(FLAG_FALLBACK) ? fallback_energy_scale(total.x, total.y) : 1.0;
        scale *= energy_limit_scale(total.w * scale, total.z, params.energy_tolerance);
        imageStore(color_io, q, vec4(c.rgb * scale, c.a));
        return;
    }
    if (stage == BNR_FALLBACK_BLUR_X || stage == BNR_FALLBACK_BLUR_Y) {
        ivec2 axis = stage == BNR_FALLBACK_BLUR_X ? ivec2(1, 0) : ivec2(0, 1);
        float sum = 0.0;
        for (int t = -BNR_FALLBACK_EYE_RADIUS; t <= BNR_FALLBACK_EYE_RADIUS; ++t) {
            ivec2 p = clamped(q + t * axis);
            float d = stage == BNR_FALLBACK_BLUR_X ? difference_at(p) : imageLoad(scratch0, p).x;
            sum += fallback_eye_weight(t) * d;
        }
        sum /= fallback_eye_weight_sum();
        if (stage == BNR_FALLBACK_BLUR_X) {
            imageStore(scratch0, q, vec4(sum, imageLoad(fallback_base, q).w, 0.0, 0.0));
        } else {
            float g = max(imageLoad(scratch0, q).y, 0.0);
            imageStore(scratch1, q, vec4(sum * sum - g, g, g * g, abs(sum * sum - g)));
        }
        return;
    }
    // BLEND: the column sums (WINDOW_Y) at the pixel.
    vec3 sums = imageLoad(scratch1, q).xyz;
    // BLEND
    vec4 base = imageLoad(fallback_base, q);
    vec4 o = imageLoad(color_io, q);
    float alpha = fallback_blend(sums.x, sums.y, sums.z, params.fallback_confidence);
    bool usable = base.w >= 0.0 && !any(isnan(o.rgb)) && !any(isinf(o.rgb)) && !any(isnan(base.rgb)) && !any(isinf(base.rgb));
    if (!usable) alpha = 1.0;
    vec3 blended = alpha >= 1.0 ? o.rgb : alpha <= 0.0 ? base.rgb : base.rgb + alpha * (o.rgb - base.rgb);
    imageStore(color_io, q, vec4(blended, o.a));
    imageStore(scratch1, q, vec4(luminance(o.rgb), 0.0, 0.0, 0.0));
    if (has(FLAG_WRITE_DEBUG)) {
        vec4 layers = imageLoad(debug_io, q);
        imageStore(debug_io, q, vec4(layers.xyz, alpha));
    }
}
