#version 450
// The benchmark's yardstick (not part of bnr): one compute pass that reads the three required
// inputs once per pixel and writes one output, as cheap as a pass over this data can be.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D mean_in;
layout(set = 0, binding = 1, rgba32f) uniform readonly image2D second_moment_in;
layout(set = 0, binding = 2, rgba32f) uniform readonly image2D normal_depth_in;
layout(set = 0, binding = 3, rgba32f) uniform writeonly image2D color_out;

void main() {
    ivec2 q = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(q, imageSize(color_out)))) return;
    vec4 m1 = imageLoad(mean_in, q);
    vec4 m2 = imageLoad(second_moment_in, q);
    vec4 nd = imageLoad(normal_depth_in, q);
    imageStore(color_out, q, vec4(m1.rgb + 1e-3 * (m2.rgb - m1.rgb * m1.rgb) * nd.w, 1.0));
}
