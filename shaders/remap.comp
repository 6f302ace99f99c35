#version 450
#extension GL_GOOGLE_include_directive : require
// Final pass: P~ = E + (X - 1/2) sqrt(12) sqrt(Var) per channel (or another marginal with the same
// mean and variance, bnr_math.h), X from the tiled mask (per channel: shared, decorrelated, or
// correlated as the frame's noise, ChannelMode::Matched), plus the
// directly visible emission when the frame's was taken out before filtering (the converged
// emission image if given, with the frame's emission energy when balanced (emission_balance.comp),
// else the frame's own emission mean).
// With the host's own mean (of the whole radiance), that mean replaces the filtered one plus the
// emission; the variance is still the filter's.
// With the noise balance (Settings::noise_balance_levels) it also writes the marginal's value and
// its expected value per pixel, which emission_balance.comp evens out afterwards.
// With independent emission estimates the rest can be negative by construction, so the marginal
// applies to the whole radiance (rest plus what is added back).
// The debug layers (Outputs::debug): R = the allowance of the last level (1: the full kernel, 0:
// stopped), G = how many levels the pixel took part in (0: left as Monte Carlo rendered it),
// B = the last risk ratio (squared bias over variance in its window), A = how much of bnr's output
// the perceptual fallback kept (fallback.comp writes it; 1 without the fallback).
// With the fallback, the fallback base becomes B = (the rest as rendered plus the emission added
// back, the gain density 2 v c(kappa)), v the pixel's own estimate's variance or at N < 2 the
// pooled one (-1: the pixel keeps its output; fallback.comp).
// A hole that no level could fill is written as NaN: bnr never invents a value silently; so is a
// pixel whose emission to add back, or whose host mean, is not finite.
#include "bnr_bindings.glsl"
#include "bnr_math.h"

layout(set = 0, binding = 6, rgba32f) uniform readonly image2D aux_in;
layout(set = 0, binding = 7, rgba32f) uniform readonly image2D level_a_in;
layout(set = 0, binding = 8, rgba32f) uniform readonly image2D level_b_in;
layout(set = 0, binding = 11, std430) readonly buffer MaskValues { float mask_values[]; };
layout(set = 0, binding = 12, rgba32f) uniform writeonly image2D color_out;
layout(set = 0, binding = 13, rgba32f) uniform writeonly image2D mean_out;
layout(set = 0, binding = 14, rgba32f) uniform writeonly image2D variance_out;
layout(set = 0, binding = 17, rgba32f) uniform readonly image2D emission_in;
layout(set = 0, binding = 19, rgba32f) uniform readonly image2D converged_emission_in;
layout(set = 0, binding = 20, rgba32f) uniform readonly image2D host_mean_in;
layout(set = 0, binding = 21, rgba32f) uniform readonly image2D level_c_in;
layout(set = 0, binding = 23, rgba32f) uniform readonly image2D balance_in;  // block gains (emission_balance.comp)
layout(set = 0, binding = 27, rgba32f) uniform readonly image2D allowance_in;
layout(set = 0, binding = 28, rgba32f) uniform writeonly image2D debug_out;
layout(set = 0, binding = 29, rgba32f) uniform writeonly image2D remap_value_out;
layout(set = 0, binding = 30, rgba32f) uniform image2D remap_expected_io;  // first the local variance (own texel)
layout(set = 0, binding = 31, rgba32f) uniform image2D fallback_base_io;  // each invocation its own texel
// The noise match's block grids (Settings::noise_match_blocks; bnr_math.h): the stages
// BNR_NOISE_MATCH_BLOCKS and _WINDOW of this shader write them, the remap reads the gain.
layout(set = 0, binding = 33, rgba32f) uniform image2D noise_match_residual;
layout(set = 0, binding = 34, rgba32f) uniform image2D noise_match_expected;
layout(set = 0, binding = 35, rgba32f) uniform image2D noise_match_gain_grid;

// t mod m in [0, m) for |t| < 2^24, without an integer division: CPUs have no vector one, and
// llvmpipe's eight scalar divisions per use took 40% of the remap. The float quotient is off by at
// most one. (The host wraps the mask offsets into [0, size), so t stays below 2^24.)
int wrap_coordinate(int t, int m) {
    int r = t - m * int(float(t) / float(m));
    r += r < 0 ? m : 0;
    return r >= m ? r - m : r;
}

// The mask's value at pixel p.
float mask_at(ivec2 p, int channel) {
    ivec2 o = p + ivec2(params.mask_offset_x, params.mask_offset_y);
    ivec2 t = ivec2(wrap_coordinate(o.x, params.mask_width), wrap_coordinate(o.y, params.mask_height));
    return mask_values[(t.y * params.mask_width + t.x) * params.mask_channels + channel];
}

// Independent copy i (0..3) of the mask: channel i of the mask, or for a mask with fewer channels a
// toroidal offset copy of channel 0 (offsets of half the mask size).
float mask_copy(ivec2 q, int i) {
    if (i < params.mask_channels) return mask_at(q, i);
    ivec2 offsets[4] = ivec2[4](ivec2(0, 0), ivec2(params.mask_width / 2, params.mask_height / 2),
                                ivec2(params.mask_width / 2, 0), ivec2(0, params.mask_height / 2));
    return mask_at(q + offsets[i], 0);
}

// Channel c's mask value; r is the channels' estimated noise correlation (Matched only).
float mask_for_channel(ivec2 q, int c, float r) {
    if (has(FLAG_CHANNELS_SHARED)) return mask_copy(q, 0);
    if (has(FLAG_CHANNELS_DECORRELATED)) return mask_copy(q, c);
    return correlated_mask_value(mask_copy(q, 3), mask_copy(q, c), r, float(params.mask_width * params.mask_height));
}

// The integrand's variance per channel at q, as the remap takes it (with the local variance's cap).
vec3 integrand_variances(ivec2 q, vec4 a, vec4 b, vec4 sq, float n) {
    bool within = has(FLAG_VARIANCE_WITHIN);
    vec3 v_int = vec3(integrand_variance(b.r, sq.r, a.r, n, within), integrand_variance(b.g, sq.g, a.g, n, within),
                      integrand_variance(b.b, sq.b, a.b, n, within));
    if (has(FLAG_LOCAL_VARIANCE)) {  // local_variance.comp: no outlier raises the noise beyond its 5x5 window
        vec4 local = imageLoad(remap_expected_io, q);
        float ratio = params.local_variance_ratio;
        v_int = vec3(local_integrand_variance(v_int.r, local.r, ratio), local_integrand_variance(v_int.g, local.g, ratio),
                     local_integrand_variance(v_int.b, local.b, ratio));
    }
    return v_int;
}

ivec2 block_grid_size() {
    return (ivec2(params.width, params.height) + BNR_BALANCE_BLOCK - 1) / BNR_BALANCE_BLOCK;
}

// BNR_NOISE_MATCH_BLOCKS, one invocation per block: its pixels' sums of the realised residual
// (y - f)^2 and of its expected value v c, per channel, over the pixels that count (the filter
// widened them enough; not holes, filled holes or isolated fireflies; a usable input). The flat
// kernel's part of c is that of the sigma of the block's first pixel.
void noise_match_block_sums(ivec2 blk) {
    vec3 residual = vec3(0.0), expected = vec3(0.0);
    float deficit = flat_residual_deficit(imageLoad(aux_in, blk * BNR_BALANCE_BLOCK).z);
    for (int y = 0; y < BNR_BALANCE_BLOCK; ++y) {
        for (int x = 0; x < BNR_BALANCE_BLOCK; ++x) {
            ivec2 q = blk * BNR_BALANCE_BLOCK + ivec2(x, y);
            if (!inside(q)) continue;
            vec4 a = imageLoad(level_a_in, q);
            vec4 b = imageLoad(level_b_in, q);
            vec4 base = imageLoad(fallback_base_io, q);  // the input as rendered (prepare.comp)
            if (b.a != STATE_VALID || base.w < -1.5 || !noise_match_counts(a.a, deficit)) continue;
            vec4 sq = has(FLAG_SQUARED_MEANS) ? imageLoad(level_c_in, q) : vec4(0.0);
            float n = imageLoad(aux_in, q).w;
            vec3 v = integrand_variances(q, a, b, sq, n) / n;
            vec3 d = base.rgb - a.rgb;
            vec3 r = d * d;
            vec3 e = v * noise_match_residual_factor(a.a, deficit);
            if (!usable3(r) || !usable3(e)) continue;
            residual += r;
            expected += e;
        }
    }
    imageStore(noise_match_residual, blk, vec4(residual, 0.0));
    imageStore(noise_match_expected, blk, vec4(expected, 0.0));
}

// BNR_NOISE_MATCH_WINDOW, one invocation per block: the sums over the (2 R + 1)^2 blocks around
// it (R = params.step_px; blocks inside the grid), and their ratio per channel.
void noise_match_window(ivec2 blk) {
    ivec2 g = block_grid_size();
    int radius = params.step_px;
    vec3 residual = vec3(0.0), expected = vec3(0.0);
    for (int dy = -radius; dy <= radius; ++dy) {
        for (int dx = -radius; dx <= radius; ++dx) {
            ivec2 o = blk + ivec2(dx, dy);
            if (o.x < 0 || o.y < 0 || o.x >= g.x || o.y >= g.y) continue;
            residual += imageLoad(noise_match_residual, o).rgb;
            expected += imageLoad(noise_match_expected, o).rgb;
        }
    }
    imageStore(noise_match_gain_grid, blk, vec4(noise_match_gain(residual.r, expected.r), noise_match_gain(residual.g, expected.g),
                                           noise_match_gain(residual.b, expected.b), 1.0));
}

// The gain at pixel q: bilinear between the centres of the blocks around it (clamped to the grid).
vec3 noise_match_gain_at(ivec2 q) {
    ivec2 g = block_grid_size();
    vec2 t = (vec2(q) + 0.5) / float(BNR_BALANCE_BLOCK) - 0.5;
    ivec2 b0 = ivec2(floor(t));
    vec2 f = t - vec2(b0);
    ivec2 lo = clamp(b0, ivec2(0), g - 1), hi = clamp(b0 + 1, ivec2(0), g - 1);
    vec3 top = mix(imageLoad(noise_match_gain_grid, ivec2(lo.x, lo.y)).rgb, imageLoad(noise_match_gain_grid, ivec2(hi.x, lo.y)).rgb, f.x);
    vec3 bottom = mix(imageLoad(noise_match_gain_grid, ivec2(lo.x, hi.y)).rgb, imageLoad(noise_match_gain_grid, ivec2(hi.x, hi.y)).rgb, f.x);
    return mix(top, bottom, f.y);
}

void main() {
    int stage = stage_or(params.balance_stage);
    if (stage == BNR_NOISE_MATCH_BLOCKS || stage == BNR_NOISE_MATCH_WINDOW) {
        ivec2 blk = ivec2(gl_GlobalInvocationID.xy);
        ivec2 g = block_grid_size();
        if (blk.x >= g.x || blk.y >= g.y) return;
        if (stage == BNR_NOISE_MATCH_BLOCKS)
            noise_match_block_sums(blk);
        else
            noise_match_window(blk);
        return;
    }
    ivec2 q = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(q)) return;

    vec4 a = imageLoad(level_a_in, q);
    vec4 b = imageLoad(level_b_in, q);
    vec4 sq = has(FLAG_SQUARED_MEANS) ? imageLoad(level_c_in, q) : vec4(0.0);
    float n = imageLoad(aux_in, q).w;
    bool correct = has(FLAG_VARIANCE_CORRECTION);
    bool within = has(FLAG_VARIANCE_WITHIN);

    vec3 v_int = integrand_variances(q, a, b, sq, n);
    // The residual noise, and with the bias correction the estimated squared bias, are left out.
    float kappa = has(FLAG_BIAS_CORRECTION) ? kappa_with_bias(a.a, imageLoad(allowance_in, q).w) : a.a;
    vec3 variance = vec3(remap_variance(v_int.r, n, kappa, correct), remap_variance(v_int.g, n, kappa, correct),
                         remap_variance(v_int.b, n, kappa, correct));
    if (has(FLAG_NOISE_MATCH)) variance *= noise_match_gain_at(q);  // the input's realised noise level
    // The spread of the pixel means around E (sum f M1^2 - E^2), per channel and of the luminance.
    float y = luminance(a.rgb);
    float r = !has(FLAG_CHANNELS_SHARED) && !has(FLAG_CHANNELS_DECORRELATED) ? channel_correlation(sq.rgb - a.rgb * a.rgb, sq.a - y * y, sq.rgb) : 1.0;
    if (b.a == STATE_ISOLATED) variance = vec3(0.0);  // a firefly is left as Monte Carlo rendered it
    // The emission to add back (none without the emission inputs).
    vec3 e = vec3(0.0);
    if (has(FLAG_FRAME_EMISSION)) {
        e = has(FLAG_CONVERGED_EMISSION) ? imageLoad(converged_emission_in, q).rgb
                                                               : imageLoad(emission_in, q).rgb;
        bool usable_emission = usable3(e);
        if (has(FLAG_EMISSION_BALANCE) && usable_emission) {
            // The converged emission with the frame's energy: the block's gain, or the pixel's own
            // difference where its block keeps it in place.
            vec3 frame = imageLoad(emission_in, q).rgb;
            vec3 d = usable3(frame) ? frame - e : vec3(0.0);
            vec4 gain = imageLoad(balance_in, q / BNR_BALANCE_BLOCK);
            int in_place = int(gain.a);
            for (int c = 0; c < 3; ++c) e[c] = balanced_emission(e[c], d[c], gain[c], (in_place & (1 << c)) != 0);
        }
        if (!usable_emission) b.a = STATE_HOLE;
    }
    vec3 mean = a.rgb + e;
    if (has(FLAG_HOST_MEAN)) {
        // The host's mean is of the whole radiance; the remap works on its non-emitted part.
        mean = imageLoad(host_mean_in, q).rgb;
        if (!usable3(mean)) b.a = STATE_HOLE;
        a.rgb = mean - e;
    }
    bool total = params.emission_semantics == BNR_EMISSION_INDEPENDENT && has(FLAG_FRAME_EMISSION);
    vec3 shift = total ? e : vec3(0.0);
    vec3 value = vec3(remap_value_marginal(a.r + shift.r, variance.r, mask_for_channel(q, 0, r), params.marginal),
                      remap_value_marginal(a.g + shift.g, variance.g, mask_for_channel(q, 1, r), params.marginal),
                      remap_value_marginal(a.b + shift.b, variance.b, mask_for_channel(q, 2, r), params.marginal));
    vec3 color = value + e - shift;
    if (has(FLAG_NOISE_BALANCE)) {
        // What the noise balance (emission_balance.comp) evens out: the marginal's values and the
        // means they were drawn around (non-negative marginals send a mean <= 0 to 0). Holes and
        // non-finite values add nothing.
        // Only values that carry noise take part, fully from a relative deviation of 1% on and less
        // below (continuous, so that float rounding of a near-zero variance changes nearly nothing):
        // a pixel left as rendered (variance 0) stays exact.
        vec3 expected = max(a.rgb + shift, vec3(0.0));
        bool usable = b.a != STATE_HOLE && !any(isnan(value)) && !any(isinf(value)) && !any(isnan(expected)) && !any(isinf(expected));
        vec3 noisy = vec3(noise_balance_share(variance.r, expected.r), noise_balance_share(variance.g, expected.g),
                          noise_balance_share(variance.b, expected.b));
        imageStore(remap_value_out, q, vec4(usable ? value * noisy : vec3(0.0), 0.0));
        imageStore(remap_expected_io, q, vec4(usable ? expected * noisy : vec3(0.0), 0.0));
    }
    if (has(FLAG_FALLBACK)) {
        vec4 base = imageLoad(fallback_base_io, q);
        float v = base.w >= -1.5 && base.w < 0.0
                      ? luminance_variance_correlated(vec3(integrand_variance(b.r, sq.r, a.r, n, within),
                                                           integrand_variance(b.g, sq.g, a.g, n, within),
                                                           integrand_variance(b.b, sq.b, a.b, n, within)) / n)
                      : base.w;
        v = fallback_noise_variance(v, luminance(base.rgb), luminance(a.rgb));
        bool keep = base.w < -1.5 || b.a == STATE_HOLE || has(FLAG_HOST_MEAN);
        imageStore(fallback_base_io, q, keep ? vec4(color, -1.0) : vec4(base.rgb + e, 2.0 * v * fallback_gain_factor(a.a)));
    }
    if (b.a == STATE_HOLE) {
        float nan_value = uintBitsToFloat(0x7fc00000u);
        color = vec3(nan_value);
        mean = vec3(nan_value);
        variance = vec3(nan_value);
    }
    imageStore(color_out, q, vec4(color, 1.0));
    if (has(FLAG_WRITE_MEAN)) imageStore(mean_out, q, vec4(mean, 1.0));
    if (has(FLAG_WRITE_VARIANCE)) imageStore(variance_out, q, vec4(variance, a.a));
    if (has(FLAG_WRITE_DEBUG)) {
        vec4 layers;
        if (has(FLAG_RISK)) {
            vec4 allow = imageLoad(allowance_in, q);
            layers = vec4(allow.x, allow.y, allow.z, 1.0);
        } else {
            layers = vec4(1.0, float(levels_for_variance(imageLoad(aux_in, q).z)), 0.0, 1.0);
        }
        if (b.a == STATE_ISOLATED) layers.xy = vec2(0.0);
        imageStore(debug_out, q, layers);
    }
}
