#version 450
#extension GL_GOOGLE_include_directive : require
// The local variance (Settings::local_variance_ratio), right after prepare: per pixel and channel the
// integrand variance of the non-emitted radiance over the 5x5 window around it, with the B3
// weights of the first level and no edge terms, by the remap's own estimator (bnr_math.h,
// integrand_variance: within-pixel where asked for and the pixel's N >= 2, else pooled), from
// prepare's level images (ping 0). Holes and isolated fireflies do not count; a pixel with no
// usable tap gets -1 (not used). Where the kernel's estimate and this one differ by more than
// Settings::local_variance_ratio the remap takes this one (bnr_math.h, local_integrand_variance),
// so that one outlier (a firefly, a glint) cannot raise the remap's noise beyond its own 5x5
// window, however wide the kernel that spreads it, nor lose it there.
// Written into the noise balance's remap_expected image, which nothing uses before the remap; the
// remap reads its own texel before it writes its own value there.
#include "bnr_bindings.glsl"
#include "bnr_math.h"

layout(set = 0, binding = 6, rgba32f) uniform readonly image2D aux_in;
layout(set = 0, binding = 7, rgba32f) uniform readonly image2D level_a_in;
layout(set = 0, binding = 8, rgba32f) uniform readonly image2D level_b_in;
layout(set = 0, binding = 30, rgba32f) uniform writeonly image2D local_variance_out;

void main() {
    ivec2 q = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(q)) return;
    vec3 s1 = vec3(0.0), s2 = vec3(0.0), sq = vec3(0.0);
    float weight = 0.0;
    for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
            ivec2 p = q + ivec2(dx, dy);
            if (!inside(p)) continue;
            vec4 b = imageLoad(level_b_in, p);
            if (b.a != STATE_VALID) continue;
            vec3 m1 = imageLoad(level_a_in, p).rgb;
            float h = local_variance_weight(dx) * local_variance_weight(dy);
            s1 += h * m1;
            s2 += h * b.rgb;
            sq += h * m1 * m1;
            weight += h;
        }
    if (!(weight > 0.0)) {
        imageStore(local_variance_out, q, vec4(-1.0));
        return;
    }
    s1 /= weight;
    s2 /= weight;
    sq /= weight;
    float n = imageLoad(aux_in, q).w;
    bool within = has(FLAG_VARIANCE_WITHIN);
    imageStore(local_variance_out, q, vec4(integrand_variance(s2.r, sq.r, s1.r, n, within), integrand_variance(s2.g, sq.g, s1.g, n, within),
                                           integrand_variance(s2.b, sq.b, s1.b, n, within), 0.0));
}
