#version 450
#extension GL_GOOGLE_include_directive : require
// Emission balance (bnr_math.h, balanced_emission): the emission that the remap adds back is the
// converged emission image with the frame's own emission energy, d = e_frame - e_conv shared among
// the converged emission nearby. Four stages, in this order, ping-ponging level image A (before the
// prepare pass, which rewrites it):
//   SPREAD_CONVERGED  D = K^T e_conv: the B3 levels at steps 2^(L-1) ... 1 (the first reads e_conv)
//   RATIO             Q = d / D per channel, 0 where d stays in place; alpha = those channels' bits
//   SPREAD_RATIO      K Q: the B3 levels at steps 1 ... 2^(L-1) (alpha kept)
//   FINISH            e = e_conv (1 + K Q), or e_frame where d stays in place -> balanced emission
// Each level is h(p - q) off the centre for taps inside the image, the centre keeping the rest:
// symmetric and doubly stochastic, so K^T is the same levels in the reverse order.
// A non-finite emission is not spread (see main).
#include "bnr_bindings.glsl"
#include "bnr_math.h"

layout(set = 0, binding = 7, rgba32f) uniform readonly image2D level_a_in;
layout(set = 0, binding = 9, rgba32f) uniform writeonly image2D level_a_out;
layout(set = 0, binding = 17, rgba32f) uniform readonly image2D emission_in;
layout(set = 0, binding = 19, rgba32f) uniform readonly image2D converged_emission_in;
layout(set = 0, binding = 23, rgba32f) uniform writeonly image2D balanced_emission_out;

bool finite3(vec3 v) {
    return !any(isnan(v)) && !any(isinf(v));
}

vec3 finite_or_zero(vec3 v) {
    return finite3(v) ? v : vec3(0.0);
}

// The stage's input at p: the converged emission for the first level of the first cascade.
vec3 spread_input(ivec2 p) {
    if (params.balance_stage == BNR_BALANCE_SPREAD_CONVERGED && params.level == 0)
        return finite_or_zero(imageLoad(converged_emission_in, p).rgb);
    return imageLoad(level_a_in, p).rgb;
}

void main() {
    ivec2 q = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(q)) return;

    if (params.balance_stage == BNR_BALANCE_SPREAD_CONVERGED || params.balance_stage == BNR_BALANCE_SPREAD_RATIO) {
        const float h[3] = float[3](0.375, 0.25, 0.0625);
        vec3 centre = spread_input(q);
        vec3 sum = vec3(0.0);
        float sum_w = 0.0;
        for (int dy = -2; dy <= 2; ++dy) {
            for (int dx = -2; dx <= 2; ++dx) {
                if (dx == 0 && dy == 0) continue;
                ivec2 p = q + ivec2(dx, dy) * params.step_px;
                if (!inside(p)) continue;  // the weight of a tap outside the image stays with the centre
                float f = h[abs(dx)] * h[abs(dy)];
                sum += f * spread_input(p);
                sum_w += f;
            }
        }
        float alpha = params.balance_stage == BNR_BALANCE_SPREAD_RATIO ? imageLoad(level_a_in, q).a : 0.0;
        imageStore(level_a_out, q, vec4((1.0 - sum_w) * centre + sum, alpha));
        return;
    }

    vec3 frame = imageLoad(emission_in, q).rgb;
    vec3 converged = imageLoad(converged_emission_in, q).rgb;
    vec4 s = imageLoad(level_a_in, q);
    // A non-finite frame emission tells nothing of the difference there (the prepare pass makes the
    // pixel a hole, filled from its neighbours); a non-finite converged one stays where it is, and the
    // remap makes its pixel a hole.
    bool known = finite3(converged);
    vec3 d = finite3(frame) ? frame - converged : vec3(0.0);
    if (params.balance_stage == BNR_BALANCE_RATIO) {
        vec3 ratio = vec3(0.0);
        int in_place = 0;
        for (int c = 0; c < 3; ++c) {
            if (!known || balance_keeps_in_place(d[c], s[c])) {
                in_place |= 1 << c;
            } else {
                ratio[c] = d[c] / s[c];
            }
        }
        imageStore(level_a_out, q, vec4(ratio, float(in_place)));
        return;
    }
    // FINISH: s = (K Q, in-place bits).
    vec3 e = converged;
    int in_place = int(s.a);
    if (known)
        for (int c = 0; c < 3; ++c) e[c] = balanced_emission(converged[c], d[c], s[c], (in_place & (1 << c)) != 0);
    imageStore(balanced_emission_out, q, vec4(e, 1.0));
}
