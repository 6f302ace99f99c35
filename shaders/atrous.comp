#version 450
#extension GL_GOOGLE_include_directive : require
// One a-trous level: 5x5 taps at step 2^level, edge-avoiding weights; M1, M2 and the squared-means
// image C (bnr_math.h, squared_means_entry) filtered together.
// Off-centre weight f(q,p) = h(p-q) w(p,q) with w symmetric; the centre keeps 1 - sum f. With one N
// for the frame the level matrix is symmetric and doubly stochastic, so the image's total M1 and
// M2 are preserved exactly. kappa tracks the sum of squared weights (the residual noise of E).
// With scale selection by risk (FLAG_RISK) each off-centre weight is scaled by
// min(allowance(q), allowance(p)), which keeps the level symmetric, so a pixel that stopped widening
// neither gives nor takes; and every level runs twice: a trial run (FLAG_TRIAL) writes each
// pixel's risk entry: ((f - y)^2 less the part of Var(f) that the taps' own variances add beyond
// kappa v [bnr_math.h, risk_squared_deviation], its variance v or -1 where it does not count,
// c = 1 + kappa - 2 w_self, the self weight of the levels so far times this one's) (bnr_math.h,
// "Stein's unbiased estimate"), risk.comp turns the entries into new allowances, and the gated run
// computes, with those, the level's result and the self weight in the entry (from the levels
// before, which the trial left in origin.w). With tile gating (FLAG_TILE_GATING) the trial also
// writes the level's result and the gated run recomputes only the tiles where an allowance that
// its taps read changed (gate_tiles.glsl); the output is the same either way.
#include "bnr_bindings.glsl"
#include "bnr_math.h"
#include "gate_tiles.glsl"

layout(set = 0, binding = 3, rgba32f) uniform readonly image2D albedo_in;
layout(set = 0, binding = 5, rgba32f) uniform readonly image2D guide_in;
layout(set = 0, binding = 6, rgba32f) uniform readonly image2D aux_in;
layout(set = 0, binding = 7, rgba32f) uniform readonly image2D level_a_in;
layout(set = 0, binding = 8, rgba32f) uniform readonly image2D level_b_in;
layout(set = 0, binding = 9, rgba32f) uniform writeonly image2D level_a_out;
layout(set = 0, binding = 10, rgba32f) uniform writeonly image2D level_b_out;
layout(set = 0, binding = 16, rgba32f) uniform readonly image2D position_guide_in;
layout(set = 0, binding = 21, rgba32f) uniform readonly image2D level_c_in;
layout(set = 0, binding = 22, rgba32f) uniform writeonly image2D level_c_out;
layout(set = 0, binding = 25, rgba32f) uniform image2D origin_io;  // each invocation reads and writes its own texel
layout(set = 0, binding = 26, rgba32f) uniform image2D risk_pixel;  // each invocation reads and writes its own texel
layout(set = 0, binding = 27, rgba32f) uniform readonly image2D allowance_in;

float luminance_variance(vec4 a, vec4 b, float n) {
    return luminance(max(b.rgb - a.rgb * a.rgb, vec3(0.0))) / max(n, 1.0);
}

// Whether this run writes the level's result: every run but a trial, and a trial with tile gating
// (then the gated run recomputes only the tiles where an allowance changed, gate_tiles.glsl).
bool writes_result() {
    return !has(FLAG_TRIAL) || has(FLAG_TILE_GATING);
}

// Writes the level's result for q, and with FLAG_RISK its risk entry; fc is the weight q kept,
// var_f the variance of its filtered value from its taps' own (< 0: not known).
// A trial run without tile gating writes only the risk entry (from the filtered A and B, and the
// taps' C for their own variance where N >= 2): the gated run rewrites every pixel's result.
void store(ivec2 q, vec4 a, vec4 b, vec4 c, float fc, float n, float var_f) {
    if (writes_result()) {
        imageStore(level_a_out, q, a);
        imageStore(level_b_out, q, b);
        if (has(FLAG_SQUARED_MEANS)) imageStore(level_c_out, q, c);
    }
    if (!has(FLAG_RISK)) return;
    if (!has(FLAG_TRIAL)) {
        // The gated run's entry: the trial's with this run's self weight, which the next level's
        // trial reads (risk.comp reads the entries of trial runs alone).
        float w_before = imageLoad(origin_io, q).w;
        imageStore(risk_pixel, q, vec4(imageLoad(risk_pixel, q).xyz, fc * w_before));
        return;
    }
    float w_before = params.level == 0 ? 1.0 : imageLoad(risk_pixel, q).w;  // the levels before this one
    float w_self = fc * w_before;
    vec4 origin = imageLoad(origin_io, q);
    imageStore(origin_io, q, vec4(origin.xyz, w_before));  // for the gated run
    float v = origin.y >= 0.0 ? origin.y : luminance_variance_correlated(max(b.rgb - a.rgb * a.rgb, vec3(0.0))) / max(n, 1.0);
    v = risk_pixel_variance(v, origin.x);
    bool counted = b.a == STATE_VALID;
    float d = luminance(a.rgb) - origin.x;
    if (!(origin.y >= 0.0)) var_f = -1.0;  // N < 2: v is the pooled variance, already the kernel's
    imageStore(risk_pixel, q, vec4(risk_squared_deviation(d, var_f, a.a, v), counted ? v : -1.0,
                                   risk_variance_factor(a.a, w_self), w_self));
}

// The pixel of this invocation: with tile gating the gated run's from its list of tiles, the
// others' from the grid. The trial run clears the list and the marks that risk.comp sets
// (gate_tiles.glsl; with or without tile gating, which the next frame chooses by their count).
bool pixel_of_invocation(out ivec2 q) {
    q = ivec2(gl_GlobalInvocationID.xy);
    if (has(FLAG_RISK) && !has(FLAG_TRIAL) && has(FLAG_TILE_GATING)) {
        uint i = gl_WorkGroupID.x * uint(GATE_TILES_PER_GROUP) + (gl_LocalInvocationID.x >> GATE_TILE_SHIFT);
        if (i >= gate_tiles[3]) return false;
        uint t = gate_tiles[gate_list_index(i)];
        q = ivec2(int(t & 0xffffu), int(t >> 16)) * GATE_TILE +
            ivec2(gl_LocalInvocationID.xy & uvec2(GATE_TILE - 1));
    } else if (has(FLAG_TRIAL)) {
        if (q == ivec2(0)) {
            gate_tiles[0] = 0u;  // the gated run's dispatch: (listed tiles / 4, 1, 1)
            gate_tiles[1] = 1u;
            gate_tiles[2] = 1u;
            gate_tiles[3] = 0u;
            gate_tiles[gate_level_count_index(params.level)] = 0u;
        }
        if (inside(q) && ((q.x | q.y) & (GATE_TILE - 1)) == 0) gate_tiles[gate_mark_index(q >> GATE_TILE_SHIFT)] = 0u;
    }
    return inside(q);
}

void main() {
    ivec2 q;
    if (!pixel_of_invocation(q)) return;

    vec4 aq = imageLoad(level_a_in, q);
    vec4 bq = imageLoad(level_b_in, q);
    vec4 cq = has(FLAG_SQUARED_MEANS) ? imageLoad(level_c_in, q) : vec4(0.0);
    vec4 auxq = imageLoad(aux_in, q);
    bool hole = bq.a < 0.5;
    // A hole is filled whatever the gates say (it gives nothing to anyone).
    float allow_q = has(FLAG_RISK) && !hole ? imageLoad(allowance_in, q).x : 1.0;
    if (bq.a == STATE_ISOLATED || allow_q <= 0.0) {  // a firefly, or a pixel that stopped: keeps its value
        store(q, aq, bq, cq, 1.0, auxq.w, -1.0);
        return;
    }

    vec4 taps = level_taps(auxq.z, params.level);
    if (taps.w == 0.0) {
        // Identity at this level; a hole is still filled from its nearest ring (B3 at this step).
        if (!hole || bq.a > 0.0) {
            store(q, aq, bq, cq, 1.0, auxq.w, -1.0);
            return;
        }
        taps = vec4(0.375, 0.25, 0.0625, 1.0);
    }
    float h[3] = float[3](taps.x, taps.y, taps.z);

    vec4 gq = imageLoad(guide_in, q);
    vec3 xq = has(FLAG_POSITION) ? imageLoad(position_guide_in, q).xyz : vec3(0.0);
    vec3 albq = has(FLAG_ALBEDO) ? imageLoad(albedo_in, q).rgb : vec3(0.0);
    float yq = luminance(aq.rgb);
    float vq = has(FLAG_COLOR_WEIGHT) ? luminance_variance(aq, bq, auxq.w) : 0.0;

    vec3 sum_mean = vec3(0.0);
    vec3 sum_m2 = vec3(0.0);
    vec4 sum_c = vec4(0.0);
    float sum_w = 0.0;
    float sum_kappa = 0.0;
    // The trial run's Var(f) from its taps' own variances (where the pixels have their own, N >= 2).
    bool tap_variances = has(FLAG_TRIAL) && has(FLAG_SQUARED_MEANS) && auxq.w >= 2.0;
    float sum_var = 0.0;
    for (int dy = -2; dy <= 2; ++dy) {
        for (int dx = -2; dx <= 2; ++dx) {
            if (dx == 0 && dy == 0) continue;
            ivec2 d = ivec2(dx, dy) * params.step_px;
            ivec2 p = q + d;
            if (!inside(p)) continue;  // the weight of a tap outside the image stays with the centre
            vec4 bp = imageLoad(level_b_in, p);
            if (bp.a != STATE_VALID) continue;  // holes, filled holes and fireflies contribute nothing
            float gate = has(FLAG_RISK) && !hole ? min(allow_q, imageLoad(allowance_in, p).x) : 1.0;
            if (gate <= 0.0) continue;
            vec4 ap = imageLoad(level_a_in, p);
            vec4 gp = imageLoad(guide_in, p);
            // Load only what the enabled terms read: image loads dominate the cost on CPUs.
            float w;
            if (has(FLAG_POSITION)) {
                w = geometry_weight_position(gq.xyz, gq.w, xq, gp.xyz, gp.w, imageLoad(position_guide_in, p).xyz,
                                             normal_power(), params.plane_sigma);
            } else {
                w = geometry_weight(gq.xyz, gq.w, auxq.xy, gp.xyz, gp.w, imageLoad(aux_in, p).xy, vec2(d),
                                    normal_power(), params.depth_sigma);
            }
            if (has(FLAG_ALBEDO)) w *= albedo_weight(albq, imageLoad(albedo_in, p).rgb, params.albedo_sigma);
            if (has(FLAG_COLOR_WEIGHT))
                w *= color_weight(yq, luminance(ap.rgb), vq, luminance_variance(ap, bp, imageLoad(aux_in, p).w),
                                  params.color_sigma);
            float f = h[abs(dx)] * h[abs(dy)] * w * gate;
            sum_mean += f * ap.rgb;
            sum_m2 += f * bp.rgb;
            if (has(FLAG_SQUARED_MEANS) && (tap_variances || writes_result())) {
                vec4 cp = imageLoad(level_c_in, p);
                sum_c += f * cp;
                if (tap_variances) sum_var += f * f * tap_variance_term(ap.a, bp.rgb, cp.rgb);
            }
            sum_w += f;
            sum_kappa += f * f * ap.a;
        }
    }

    if (!hole) {
        float fc = 1.0 - sum_w;
        float var_f = tap_variances ? (sum_var + fc * fc * tap_variance_term(aq.a, bq.rgb, cq.rgb)) / (auxq.w - 1.0) : -1.0;
        store(q, vec4(fc * aq.rgb + sum_mean, fc * fc * aq.a + sum_kappa), vec4(fc * bq.rgb + sum_m2, STATE_VALID),
              fc * cq + sum_c, fc, auxq.w, var_f);
    } else if (sum_w >= BNR_HOLE_FILL_MIN_WEIGHT) {
        store(q, vec4(sum_mean / sum_w, sum_kappa / (sum_w * sum_w)), vec4(sum_m2 / sum_w, STATE_FILLED), sum_c / sum_w, 1.0,
              auxq.w, -1.0);
    } else {
        store(q, aq, bq, cq, 1.0, auxq.w, -1.0);
    }
}
