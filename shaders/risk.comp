#version 450
#extension GL_GOOGLE_include_directive : require
// Scale selection by risk (Settings::scale_selection == Risk), after the trial run of an a-trous
// level: how much each pixel takes part in that level. The trial wrote every pixel's risk entry
// (atrous.comp: what Stein's estimate of the squared bias of its filtered mean needs); here the
// estimates, each against the pixel's variance or the window's typical one if larger (bnr_math.h
// risk_variance), and the variances are summed over the (2 BNR_RISK_RADIUS + 1)^2 window around the
// pixel without the two of largest variance, and bnr_math.h risk_gate turns their ratio into a gate in [0, 1]:
//   allowance = (a gate, levels taken + a gate [the level does anything here], ratio, beta),
// a being the allowance so far and beta the squared bias over variance of the pixel's output so far
// (bnr_math.h applied_bias_ratio; the remap's bias correction reads it). The level then runs again with the new allowances; a pixel whose
// first level would be biased stays as rendered. Each invocation reads and writes only its own
// allowance texel, and marks its 8 x 8 tile where it changed the allowance (gate_tiles.glsl).
#include "bnr_bindings.glsl"
#include "bnr_math.h"
#include "gate_tiles.glsl"

layout(set = 0, binding = 6, rgba32f) uniform readonly image2D aux_in;
layout(set = 0, binding = 26, rgba32f) uniform readonly image2D risk_pixel;
layout(set = 0, binding = 27, rgba32f) uniform image2D allowance;

void main() {
    ivec2 q = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(q)) return;

    // First the window's typical variance: the mean without the BNR_RISK_TRIMMED (2) largest.
    float sum_v = 0.0;
    int count = 0;
    float top1 = 0.0;
    float top2 = 0.0;
    ivec2 at1 = ivec2(-1000);
    ivec2 at2 = ivec2(-1000);
    for (int dy = -BNR_RISK_RADIUS; dy <= BNR_RISK_RADIUS; ++dy) {
        for (int dx = -BNR_RISK_RADIUS; dx <= BNR_RISK_RADIUS; ++dx) {
            ivec2 p = q + ivec2(dx, dy);
            if (!inside(p)) continue;
            float v = imageLoad(risk_pixel, p).y;
            if (v < 0.0) continue;  // holes and isolated fireflies are not counted
            sum_v += v;
            count += 1;
            if (v > top1) {
                top2 = top1;
                at2 = at1;
                top1 = v;
                at1 = p;
            } else if (v > top2) {
                top2 = v;
                at2 = p;
            }
        }
    }
    float typical = count > BNR_RISK_TRIMMED ? (sum_v - top1 - top2) / float(count - BNR_RISK_TRIMMED) : 0.0;
    // Then the sums of the squared bias estimates and of the variances they are measured against,
    // without the two largest variances too: a firefly's own estimate is large and negative (its
    // variance exceeds its deviation), and would cancel the bias its spreading makes around it.
    bool trim = count > BNR_RISK_TRIMMED;
    float sum_b = 0.0;
    float sum_wv = 0.0;
    float sum_e2 = 0.0;
    for (int dy = -BNR_RISK_RADIUS; dy <= BNR_RISK_RADIUS; ++dy) {
        for (int dx = -BNR_RISK_RADIUS; dx <= BNR_RISK_RADIUS; ++dx) {
            ivec2 p = q + ivec2(dx, dy);
            if (!inside(p)) continue;
            vec4 r = imageLoad(risk_pixel, p);
            if (r.y < 0.0 || (trim && (p == at1 || p == at2))) continue;
            float v = risk_variance(r.y, typical);
            float entry = r.x - r.z * v;
            sum_b += entry;
            sum_e2 += entry * entry;
            sum_wv += v;
        }
    }
    float gate = risk_gate(sum_b, sum_wv, params.risk_tolerance);
    float ratio = sum_wv > 0.0 ? sum_b / sum_wv : 0.0;
    vec4 a = imageLoad(allowance, q);
    float allow = a.x * gate;
    float level_active = level_is_active(imageLoad(aux_in, q).z, params.level) ? 1.0 : 0.0;
    float taken = allow * level_active;
    // The gated run recomputes only around the allowances that changed (gate_tiles.glsl).
    if (allow != a.x) atomicOr(gate_tiles[gate_mark_index(q >> GATE_TILE_SHIFT)], 1u);
    imageStore(allowance, q, vec4(allow, a.y + taken, ratio, applied_bias_ratio(a.w, clear_bias_ratio(sum_b, sum_e2, sum_wv), taken)));
}
