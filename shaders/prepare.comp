#version 450
#extension GL_GOOGLE_include_directive : require
// Pass 0: validate and pack the inputs into what every a-trous level reads per tap.
//   level input A = (M1.rgb, kappa = 1), B = (M2.rgb, state), C = (M1.rgb^2, Y(M1)^2)
//   guide = (unit normal, inverse depth u)     (all 0 for background)
//   aux   = (du/dx, du/dy, sigma^2, N)      (the gradient 0 with positions, which do not use it)
//   position guide = (world position, 0) when a position image is given
// With the frame's emission given, the levels filter the non-emitted radiance only (M1 - s and the
// rest's second moment, bnr_math.h rest_second_moment, with s the emission as the semantics say);
// the remap adds the emission back.
// With scale selection by risk: origin = (Y of the pixel's own rest mean, the variance of its own
// estimate or -1 at N < 2), and every pixel's allowance starts at 1.
// Non-finite M1/M2 (or emission) or a per-pixel N <= 0 make the pixel a hole: it contributes to
// nobody and is filled from its neighbours by the levels. A firefly (Settings::firefly_ratio) is
// marked isolated: the levels leave it alone and the remap adds no noise to it.
// With the perceptual fallback: fallback base = (the rest's mean M1 - s, the variance of its own
// estimate, -1 at N < 2, or -2 where the pixel is a hole); the remap completes it.
#include "bnr_bindings.glsl"
#include "bnr_math.h"

layout(set = 0, binding = 0, rgba32f) uniform readonly image2D mean_in;
layout(set = 0, binding = 1, rgba32f) uniform readonly image2D m2_in;
layout(set = 0, binding = 2, rgba32f) uniform readonly image2D normal_depth_in;
layout(set = 0, binding = 4, r32f) uniform readonly image2D spp_in;
layout(set = 0, binding = 5, rgba32f) uniform writeonly image2D guide_out;
layout(set = 0, binding = 6, rgba32f) uniform writeonly image2D aux_out;
layout(set = 0, binding = 9, rgba32f) uniform writeonly image2D level_a_out;
layout(set = 0, binding = 10, rgba32f) uniform writeonly image2D level_b_out;
layout(set = 0, binding = 15, rgba32f) uniform readonly image2D position_in;
layout(set = 0, binding = 16, rgba32f) uniform writeonly image2D position_guide_out;
layout(set = 0, binding = 17, rgba32f) uniform readonly image2D emission_in;
layout(set = 0, binding = 18, rgba32f) uniform readonly image2D emission_m2_in;
layout(set = 0, binding = 19, rgba32f) uniform readonly image2D converged_emission_in;
layout(set = 0, binding = 22, rgba32f) uniform writeonly image2D level_c_out;
layout(set = 0, binding = 25, rgba32f) uniform writeonly image2D origin_out;
layout(set = 0, binding = 27, rgba32f) uniform writeonly image2D allowance_out;
layout(set = 0, binding = 31, rgba32f) uniform writeonly image2D fallback_base_out;

// What is taken out of M1 at p before filtering (bnr_math.h, subtracted_emission).
vec3 subtracted_at(ivec2 p) {
    bool converged = has(FLAG_CONVERGED_EMISSION);
    return subtracted_emission(imageLoad(emission_in, p).rgb, converged ? imageLoad(converged_emission_in, p).rgb : vec3(0.0),
                               params.emission_semantics, converged);
}

// Luminance of the non-emitted mean at p (0 where it is not finite), for the firefly test.
float filtered_luminance(ivec2 p) {
    vec3 m1 = imageLoad(mean_in, p).rgb;
    if (has(FLAG_FRAME_EMISSION)) m1 = non_emitted_mean(m1, subtracted_at(p));
    return usable3(m1) ? luminance(m1) : 0.0;
}

bool is_firefly(ivec2 q, float yq) {
    if (!(yq > 0.0)) return false;
    int darker = 0;
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
            if (dx == 0 && dy == 0) continue;
            ivec2 p = clamp(q + ivec2(dx, dy), ivec2(0), ivec2(params.width - 1, params.height - 1));
            if (firefly_darker_neighbour(yq, filtered_luminance(p), params.firefly_ratio)) ++darker;
        }
    return darker >= BNR_FIREFLY_DARKER_NEIGHBOURS;
}

// Inverse depth of pixel p, 0 for background (no geometry, or an unusable G-buffer value).
float inverse_depth(ivec2 p) {
    vec4 nd = imageLoad(normal_depth_in, p);
    if (!usable3(nd.xyz) || !usable_value(nd.w) || nd.w <= 0.0 || dot(nd.xyz, nd.xyz) < 1e-12) return 0.0;
    return 1.0 / nd.w;
}

// One-sided difference of u with the smaller magnitude, so that a neighbour across an edge does
// not tilt the plane.
float gradient_1d(float u, ivec2 q, ivec2 axis) {
    ivec2 pm = q - axis;
    ivec2 pp = q + axis;
    bool has_m = inside(pm);
    bool has_p = inside(pp);
    float um = has_m ? inverse_depth(pm) : 0.0;
    float up = has_p ? inverse_depth(pp) : 0.0;
    has_m = has_m && um > 0.0;
    has_p = has_p && up > 0.0;
    float back = u - um;
    float fwd = up - u;
    if (has_m && has_p) return abs(back) < abs(fwd) ? back : fwd;
    if (has_m) return back;
    if (has_p) return fwd;
    return 0.0;
}

void main() {
    ivec2 q = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(q)) return;

    vec3 m1 = imageLoad(mean_in, q).rgb;
    vec3 m2 = imageLoad(m2_in, q).rgb;
    float n = has(FLAG_SPP_IMAGE) ? imageLoad(spp_in, q).r : params.spp;
    bool valid = usable3(m1) && usable3(m2) && usable_value(n) && n > 0.0;
    if (has(FLAG_FRAME_EMISSION)) {
        vec3 e = imageLoad(emission_in, q).rgb;
        vec3 e2 = imageLoad(emission_m2_in, q).rgb;
        vec3 sub = subtracted_at(q);
        bool converged_subtracted = params.emission_semantics == BNR_EMISSION_INDEPENDENT &&
                                    has(FLAG_CONVERGED_EMISSION);
        valid = valid && usable3(e) && usable3(e2) && usable3(sub);
        m2 = rest_second_moment(m1, m2, e, e2, sub, params.emission_semantics, converged_subtracted);
        m1 = non_emitted_mean(m1, sub);
    }
    if (has(FLAG_FALLBACK) || has(FLAG_NOISE_MATCH))  // the input as rendered (the noise match's y too)
        imageStore(fallback_base_out, q, valid ? vec4(m1, own_estimate_variance(m1, m2, n)) : vec4(0.0, 0.0, 0.0, -2.0));
    if (!valid) {
        m1 = vec3(0.0);
        m2 = vec3(0.0);
        n = max(params.spp_lower_bound, has(FLAG_SPP_IMAGE) ? 1.0 : params.spp);
    }
    float n_kernel = has(FLAG_SPP_IMAGE) ? max(n, params.spp_lower_bound) : n;

    vec4 nd = imageLoad(normal_depth_in, q);
    float u = inverse_depth(q);
    vec3 normal = u > 0.0 ? normalize(nd.xyz) : vec3(0.0);
    vec2 grad = vec2(0.0);
    // The depth fit's gradient (four more G-buffer loads): the plane term of positions does not read it.
    if (u > 0.0 && !has(FLAG_POSITION)) grad = vec2(gradient_1d(u, q, ivec2(1, 0)), gradient_1d(u, q, ivec2(0, 1)));

    imageStore(level_a_out, q, vec4(m1, 1.0));
    float state = valid ? STATE_VALID : STATE_HOLE;
    // FireflyScope::SingleSample: only where the pixel has no variance of its own (N < 2).
    if (valid && has(FLAG_FIREFLY) && (has(FLAG_FIREFLY_ALWAYS) || n < 2.0) && is_firefly(q, luminance(m1))) state = STATE_ISOLATED;
    imageStore(level_b_out, q, vec4(m2, state));
    if (has(FLAG_SQUARED_MEANS)) imageStore(level_c_out, q, squared_means_entry(m1));
    imageStore(guide_out, q, vec4(normal, u));
    imageStore(aux_out, q, vec4(grad, kernel_variance(n_kernel, params.sigma0, params.sigma_exponent), n));
    if (has(FLAG_RISK)) {
        imageStore(origin_out, q, vec4(luminance(m1), valid ? own_estimate_variance(m1, m2, n) : 0.0, 0.0, 0.0));
        imageStore(allowance_out, q, vec4(1.0, 0.0, 0.0, 0.0));
    }
    if (has(FLAG_POSITION)) {
        vec3 x = imageLoad(position_in, q).xyz;
        if (!usable3(x)) {  // no usable position: background for the filter
            x = vec3(0.0);
            imageStore(guide_out, q, vec4(0.0));
        }
        imageStore(position_guide_out, q, vec4(x, 0.0));
    }
}
