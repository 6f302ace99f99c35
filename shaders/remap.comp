#version 450
#extension GL_GOOGLE_include_directive : require
// Final pass: P~ = E + (X - 1/2) sqrt(12) sqrt(Var) per channel (or another marginal with the same
// mean and variance, bnr_math.h), X from the tiled mask, plus the
// directly visible emission when the frame's was taken out before filtering (the converged
// emission image if given, else the frame's own emission mean).
// With the host's own mean (of the whole radiance), that mean replaces the filtered one plus the
// emission; the variance is still the filter's.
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

float mask_at(ivec2 p, int channel) {
    ivec2 m = ivec2(params.mask_width, params.mask_height);
    ivec2 t = ((p + ivec2(params.mask_offset_x, params.mask_offset_y)) % m + m) % m;
    return mask_values[(t.y * params.mask_width + t.x) * params.mask_channels + channel];
}

// Channel c's mask value: channel c of the mask, or for a mask with fewer channels a toroidal
// offset copy of channel 0 (offsets of half the mask size).
float mask_for_channel(ivec2 q, int c) {
    if (params.channel_mode == 0) return mask_at(q, 0);
    if (c < params.mask_channels) return mask_at(q, c);
    ivec2 offsets[3] = ivec2[3](ivec2(0, 0), ivec2(params.mask_width / 2, params.mask_height / 2),
                                ivec2(params.mask_width / 2, 0));
    return mask_at(q + offsets[c], 0);
}

void main() {
    ivec2 q = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(q)) return;

    vec4 a = imageLoad(level_a_in, q);
    vec4 b = imageLoad(level_b_in, q);
    float n = imageLoad(aux_in, q).w;
    bool correct = params.variance_correction != 0;

    vec3 variance = vec3(remap_variance(b.r, a.r, n, a.a, correct),
                         remap_variance(b.g, a.g, n, a.a, correct),
                         remap_variance(b.b, a.b, n, a.a, correct));
    if (b.a == STATE_ISOLATED) variance = vec3(0.0);  // a firefly is left as Monte Carlo rendered it
    // The emission to add back (none without the emission inputs).
    vec3 e = vec3(0.0);
    if ((params.emission_inputs & EMISSION_OF_FRAME) != 0) {
        e = (params.emission_inputs & EMISSION_CONVERGED) != 0 ? imageLoad(converged_emission_in, q).rgb
                                                               : imageLoad(emission_in, q).rgb;
        if (any(isnan(e)) || any(isinf(e))) b.a = STATE_HOLE;
    }
    vec3 mean = a.rgb + e;
    if (params.use_host_mean != 0) {
        // The host's mean is of the whole radiance; the remap works on its non-emitted part.
        mean = imageLoad(host_mean_in, q).rgb;
        if (any(isnan(mean)) || any(isinf(mean))) b.a = STATE_HOLE;
        a.rgb = mean - e;
    }
    vec3 color = vec3(remap_value_marginal(a.r, variance.r, mask_for_channel(q, 0), params.marginal),
                      remap_value_marginal(a.g, variance.g, mask_for_channel(q, 1), params.marginal),
                      remap_value_marginal(a.b, variance.b, mask_for_channel(q, 2), params.marginal));
    color += e;
    if (b.a == STATE_HOLE) {
        float nan_value = uintBitsToFloat(0x7fc00000u);
        color = vec3(nan_value);
        mean = vec3(nan_value);
        variance = vec3(nan_value);
    }
    imageStore(color_out, q, vec4(color, 1.0));
    if ((params.write_debug & 1) != 0) imageStore(mean_out, q, vec4(mean, 1.0));
    if ((params.write_debug & 2) != 0) imageStore(variance_out, q, vec4(variance, a.a));
}
