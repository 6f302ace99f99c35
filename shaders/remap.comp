#version 450
#extension GL_GOOGLE_include_directive : require
// Final pass: P~ = E + (X - 1/2) sqrt(12) sqrt(Var), per channel, X from the tiled mask.
// A hole that no level could fill is written as NaN: bnr never invents a value silently.
#include "bnr_bindings.glsl"
#include "bnr_math.h"

layout(set = 0, binding = 6, rgba32f) uniform readonly image2D aux_in;
layout(set = 0, binding = 7, rgba32f) uniform readonly image2D level_a_in;
layout(set = 0, binding = 8, rgba32f) uniform readonly image2D level_b_in;
layout(set = 0, binding = 11, std430) readonly buffer MaskValues { float mask_values[]; };
layout(set = 0, binding = 12, rgba32f) uniform writeonly image2D color_out;
layout(set = 0, binding = 13, rgba32f) uniform writeonly image2D mean_out;
layout(set = 0, binding = 14, rgba32f) uniform writeonly image2D variance_out;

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
    vec3 color = vec3(remap_value(a.r, variance.r, mask_for_channel(q, 0)),
                      remap_value(a.g, variance.g, mask_for_channel(q, 1)),
                      remap_value(a.b, variance.b, mask_for_channel(q, 2)));
    if (b.a == STATE_HOLE) {
        float nan_value = uintBitsToFloat(0x7fc00000u);
        color = vec3(nan_value);
        a.rgb = vec3(nan_value);
        variance = vec3(nan_value);
    }
    imageStore(color_out, q, vec4(color, 1.0));
    if ((params.write_debug & 1) != 0) imageStore(mean_out, q, vec4(a.rgb, 1.0));
    if ((params.write_debug & 2) != 0) imageStore(variance_out, q, vec4(variance, a.a));
}
