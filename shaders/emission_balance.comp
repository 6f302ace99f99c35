#version 450
#extension GL_GOOGLE_include_directive : require
// Emission balance (bnr_math.h, balanced_emission): the emission that the remap adds back is the
// converged emission image carrying the frame's own emission energy. Every stage runs on the grid of
// BNR_BALANCE_BLOCK x BNR_BALANCE_BLOCK pixel blocks, ping-ponging the two block images:
//   DOWNSAMPLE        P e_conv: each block's sum
//   SPREAD_CONVERGED  D = K^T P e_conv: the B3 levels at steps 2^(L-1) ... 1 (in blocks)
//   RATIO             Q = P d / D per channel, 0 where the block keeps d in place; alpha = those bits
//   SPREAD_RATIO      K Q: the B3 levels at steps 1 ... 2^(L-1) (alpha kept); the remap reads it
// Each level is h(b - b') off the centre for taps inside the grid, the centre keeping the rest:
// symmetric, so K^T is the same levels in the reverse order.
// With FLAG_NOISE_BALANCE the same stages balance the remap's noise instead: the base is the remap's
// marginal value (remap_value_in) and the "frame" its expected value (remap_expected_in), so that
// the balanced values sum to the expected ones; APPLY_NOISE (on the full-resolution grid) then adds
// remapped (K Q) to the output colour, or expected - remapped where a block keeps it in place.
// A non-finite frame emission tells nothing of the difference there (d = 0: the prepare pass makes
// the pixel a hole, filled from its neighbours); a non-finite converged emission adds nothing to
// the sums, and the remap makes its pixel a hole.
#include "bnr_bindings.glsl"
#include "bnr_math.h"

layout(set = 0, binding = 17, rgba32f) uniform readonly image2D emission_in;
layout(set = 0, binding = 19, rgba32f) uniform readonly image2D converged_emission_in;
layout(set = 0, binding = 23, rgba32f) uniform readonly image2D balance_in;
layout(set = 0, binding = 24, rgba32f) uniform writeonly image2D balance_out;
layout(set = 0, binding = 12, rgba32f) uniform image2D color_io;  // APPLY_NOISE: each invocation its own texel
layout(set = 0, binding = 29, rgba32f) uniform readonly image2D remap_value_in;
layout(set = 0, binding = 30, rgba32f) uniform readonly image2D remap_expected_in;


ivec2 grid_size() {
    return (ivec2(params.width, params.height) + BNR_BALANCE_BLOCK - 1) / BNR_BALANCE_BLOCK;
}

bool inside_grid(ivec2 b) {
    ivec2 g = grid_size();
    return b.x >= 0 && b.y >= 0 && b.x < g.x && b.y < g.y;
}

// The block's sums of the converged emission and of d (its pixels inside the image).
void block_sums(ivec2 b, out vec3 converged_sum, out vec3 d_sum) {
    converged_sum = vec3(0.0);
    d_sum = vec3(0.0);
    for (int y = 0; y < BNR_BALANCE_BLOCK; ++y) {
        for (int x = 0; x < BNR_BALANCE_BLOCK; ++x) {
            ivec2 p = b * BNR_BALANCE_BLOCK + ivec2(x, y);
            if (!inside(p)) continue;
            bool noise = has(FLAG_NOISE_BALANCE);
            vec3 conv = noise ? imageLoad(remap_value_in, p).rgb : imageLoad(converged_emission_in, p).rgb;
            if (!usable3(conv)) continue;
            vec3 frame = noise ? imageLoad(remap_expected_in, p).rgb : imageLoad(emission_in, p).rgb;
            converged_sum += conv;
            if (usable3(frame)) d_sum += frame - conv;
        }
    }
}

void main() {
    int stage = stage_or(params.balance_stage);
    if (stage == BNR_BALANCE_APPLY_NOISE) {
        ivec2 q = ivec2(gl_GlobalInvocationID.xy);
        if (!inside(q)) return;
        vec4 gain = imageLoad(balance_in, q / BNR_BALANCE_BLOCK);
        vec3 value = imageLoad(remap_value_in, q).rgb;
        vec3 expected = imageLoad(remap_expected_in, q).rgb;
        vec4 color = imageLoad(color_io, q);
        int in_place = int(gain.a);
        for (int c = 0; c < 3; ++c)
            color[c] += balanced_emission(value[c], expected[c] - value[c], gain[c], (in_place & (1 << c)) != 0) - value[c];
        imageStore(color_io, q, color);
        return;
    }
    ivec2 b = ivec2(gl_GlobalInvocationID.xy);
    if (!inside_grid(b)) return;

    if (stage == BNR_BALANCE_DOWNSAMPLE) {
        vec3 converged_sum, d_sum;
        block_sums(b, converged_sum, d_sum);
        imageStore(balance_out, b, vec4(converged_sum, 0.0));
        return;
    }
    if (stage == BNR_BALANCE_RATIO) {
        vec3 converged_sum, d_sum;
        block_sums(b, converged_sum, d_sum);
        vec3 spread = imageLoad(balance_in, b).rgb;
        vec3 ratio = vec3(0.0);
        int in_place = 0;
        for (int c = 0; c < 3; ++c) {
            if (balance_keeps_in_place(d_sum[c], spread[c])) {
                in_place |= 1 << c;
            } else {
                ratio[c] = d_sum[c] / spread[c];
            }
        }
        imageStore(balance_out, b, vec4(ratio, float(in_place)));
        return;
    }
    // SPREAD_CONVERGED, SPREAD_RATIO: one B3 level on the block grid at step params.step_px.
    const float h[3] = float[3](0.375, 0.25, 0.0625);
    vec4 centre = imageLoad(balance_in, b);
    vec3 sum = vec3(0.0);
    float sum_w = 0.0;
    for (int dy = -2; dy <= 2; ++dy) {
        for (int dx = -2; dx <= 2; ++dx) {
            if (dx == 0 && dy == 0) continue;
            ivec2 n = b + ivec2(dx, dy) * params.step_px;
            if (!inside_grid(n)) continue;  // the weight of a tap outside the grid stays with the centre
            float f = h[abs(dx)] * h[abs(dy)];
            sum += f * imageLoad(balance_in, n).rgb;
            sum_w += f;
        }
    }
    imageStore(balance_out, b, vec4((1.0 - sum_w) * centre.rgb + sum, centre.a));
}
