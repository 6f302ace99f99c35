#version 450
// One sample per pixel of a progressive path tracer over analytic shapes (spheres, axis-aligned
// boxes), accumulated on the GPU as running means: M1 (radiance), M2 (radiance squared) and the
// first-hit G-buffer (normal + linear depth, albedo, world position, emission + object id).
// Sample index `frame` (0-based): the accumulators hold `frame` samples before this dispatch.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(binding = 0, rgba32f) uniform image2D img_m1;
layout(binding = 1, rgba32f) uniform image2D img_m2;
layout(binding = 2, rgba32f) uniform image2D img_normal_depth;
layout(binding = 3, rgba32f) uniform image2D img_albedo;
layout(binding = 4, rgba32f) uniform image2D img_position;
layout(binding = 5, rgba32f) uniform image2D img_emission_id;
layout(binding = 8, rgba32f) uniform image2D img_emission_m2;  // the visible emission's share of M2 (see below)

struct Object {
    vec4 a;         // sphere: center, radius; box: min corner
    vec4 b;         // box: max corner; w: index of refraction (dielectric)
    vec4 albedo;    // rgb, w: material (0 diffuse, 1 dielectric, 2 checkered diffuse, 3 fine checkered diffuse)
    vec4 emission;  // rgb, w: shape (0 sphere, 1 box)
};
layout(std430, binding = 6) readonly buffer Objects { Object objects[]; };
layout(std430, binding = 7) readonly buffer MaskValues { float mask[]; };

layout(push_constant) uniform Params {
    int width;
    int height;
    int frame;
    uint seed;
    int sampler_kind;       // 0 white (PCG hash), 1 BNDS (Kronecker sequence shifted by the blue-noise mask)
    int max_depth;
    int object_count;
    int use_medium;
    float sigma_t;
    float medium_albedo;
    int mask_width;
    int mask_height;
    int mask_channels;
    float tan_half_fov;
    float cam_z;
    float environment;  // uniform radiance of escaping rays
    int use_nee;        // next-event estimation at diffuse vertices (emitters: boxes lit on their -y face)
    int emission_only;  // only the directly visible emission, times the medium's transmittance (no bounces)
    int pad2;
    int pad3;
    vec4 medium_min;
    vec4 medium_max;
} pc;

const float PI = 3.14159265358979;
const float FAR = 1000.0;

// --- random numbers ---
uint pcg(uint v) {
    uint state = v * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}
float to_unit(uint x) { return float(x >> 8u) * (1.0 / 16777216.0); }

uint g_pixel_seed;
ivec2 g_pixel;
int g_dim;

// Square roots of the first 32 primes: Kronecker (Weyl) sequence generators, one per dimension.
const float SQRT_PRIMES[32] = float[32](
    1.41421356, 1.73205081, 2.23606798, 2.64575131, 3.31662479, 3.60555128, 4.12310563, 4.35889894,
    4.79583152, 5.38516481, 5.56776436, 6.08276253, 6.40312424, 6.55743852, 6.85565460, 7.28010989,
    7.68114575, 7.81024968, 8.18535277, 8.42614977, 8.54400375, 8.88819442, 9.11043358, 9.43398113,
    9.84885780, 10.04987562, 10.14889157, 10.34408043, 10.44030651, 10.63014581, 11.26942767, 11.44552314);

float rnd() {
    int d = g_dim++;
    uint h = pcg(g_pixel_seed ^ pcg(uint(d) * 0x9E3779B9u + 0x68E31DA4u));
    if (pc.sampler_kind == 1 && d < 32 && pc.mask_channels > 0) {
        // BNDS: per pixel the same low-discrepancy sequence over the sample index, Cranley-Patterson
        // shifted per dimension by the blue-noise mask (channel d % channels, toroidal offset per d).
        uint od = pcg(uint(d) * 2654435761u + pc.seed * 0x85EBCA6Bu + 17u);
        int mx = (g_pixel.x + int(od & 0xFFFFu)) % pc.mask_width;
        int my = (g_pixel.y + int(od >> 16u)) % pc.mask_height;
        float shift = mask[(my * pc.mask_width + mx) * pc.mask_channels + (d % pc.mask_channels)];
        float alpha = fract(SQRT_PRIMES[d]);
        float n = float(pc.frame);
        float base = fract(n * alpha);
        return fract(base + shift);
    }
    return to_unit(h);
}

// --- geometry ---
struct Hit {
    float t;
    vec3 n;   // outward geometric normal
    int id;
};

bool hit_sphere(vec3 o, vec3 d, vec4 s, float tmax, out float t, out vec3 n) {
    vec3 oc = o - s.xyz;
    float b = dot(oc, d);
    float c = dot(oc, oc) - s.w * s.w;
    float disc = b * b - c;
    if (disc < 0.0) return false;
    float sq = sqrt(disc);
    float t0 = -b - sq;
    float t1 = -b + sq;
    float eps = 1e-4;
    t = t0 > eps ? t0 : t1;
    if (t <= eps || t >= tmax) return false;
    n = (o + t * d - s.xyz) / s.w;
    return true;
}

bool slab(vec3 o, vec3 inv_d, vec3 bmin, vec3 bmax, out float tn, out float tf) {
    vec3 t0 = (bmin - o) * inv_d;
    vec3 t1 = (bmax - o) * inv_d;
    vec3 lo = min(t0, t1);
    vec3 hi = max(t0, t1);
    tn = max(max(lo.x, lo.y), lo.z);
    tf = min(min(hi.x, hi.y), hi.z);
    return tn <= tf;
}

bool hit_box(vec3 o, vec3 d, vec3 bmin, vec3 bmax, float tmax, out float t, out vec3 n) {
    vec3 inv_d = 1.0 / d;
    float tn, tf;
    if (!slab(o, inv_d, bmin, bmax, tn, tf)) return false;
    float eps = 1e-4;
    t = tn > eps ? tn : tf;
    if (t <= eps || t >= tmax) return false;
    vec3 p = o + t * d;
    vec3 c = 0.5 * (bmin + bmax);
    vec3 hs = max(0.5 * (bmax - bmin), vec3(1e-6));
    vec3 q = (p - c) / hs;
    vec3 aq = abs(q);
    if (aq.x >= aq.y && aq.x >= aq.z) n = vec3(sign(q.x), 0, 0);
    else if (aq.y >= aq.z) n = vec3(0, sign(q.y), 0);
    else n = vec3(0, 0, sign(q.z));
    return true;
}

Hit trace(vec3 o, vec3 d) {
    Hit h;
    h.t = FAR;
    h.id = -1;
    h.n = vec3(0);
    for (int i = 0; i < pc.object_count; ++i) {
        float t;
        vec3 n;
        bool ok = objects[i].emission.w < 0.5 ? hit_sphere(o, d, objects[i].a, h.t, t, n)
                                              : hit_box(o, d, objects[i].a.xyz, objects[i].b.xyz, h.t, t, n);
        if (ok) {
            h.t = t;
            h.n = n;
            h.id = i;
        }
    }
    return h;
}

vec3 cosine_hemisphere(vec3 n, float u1, float u2) {
    float r = sqrt(u1);
    float phi = 2.0 * PI * u2;
    vec3 t = abs(n.x) > 0.5 ? vec3(0, 1, 0) : vec3(1, 0, 0);
    vec3 b1 = normalize(cross(t, n));
    vec3 b2 = cross(n, b1);
    return normalize(r * cos(phi) * b1 + r * sin(phi) * b2 + sqrt(max(0.0, 1.0 - u1)) * n);
}

vec3 uniform_sphere(float u1, float u2) {
    float z = 1.0 - 2.0 * u1;
    float r = sqrt(max(0.0, 1.0 - z * z));
    float phi = 2.0 * PI * u2;
    return vec3(r * cos(phi), r * sin(phi), z);
}

// Emitters are boxes that emit from their bottom (-y) face only, so that next-event estimation and
// emission hits see the same light.
vec3 emitted(int id, vec3 n) {
    return n.y < -0.5 ? objects[id].emission.rgb : vec3(0);
}

// Transmittance of the homogeneous medium along o + t d, t in [0, tmax].
float transmittance(vec3 o, vec3 d, float tmax) {
    if (pc.use_medium == 0) return 1.0;
    float tn, tf;
    if (!slab(o, 1.0 / d, pc.medium_min.xyz, pc.medium_max.xyz, tn, tf)) return 1.0;
    float len = max(0.0, min(tf, tmax) - max(tn, 0.0));
    return exp(-pc.sigma_t * len);
}

// Direct light at a diffuse point p (normal n facing the incoming ray), or at a scattering point in
// the medium (in_medium: isotropic phase function, n unused): one emitter picked uniformly, a
// uniform point on its emitting face, one shadow ray. Returns Le * f * G / pdf without the albedo
// (surface: f = albedo / pi; medium: f = 1 / (4 pi), the albedo is in the path throughput).
vec3 direct_light(vec3 p, vec3 n, bool in_medium, float u_pick, float u1, float u2) {
    int count = 0;
    for (int i = 0; i < pc.object_count; ++i)
        if (objects[i].emission.w > 0.5 && dot(objects[i].emission.rgb, vec3(1)) > 0.0) ++count;
    if (count == 0) return vec3(0);
    int pick = min(int(u_pick * float(count)), count - 1);
    int id = -1;
    for (int i = 0; i < pc.object_count; ++i)
        if (objects[i].emission.w > 0.5 && dot(objects[i].emission.rgb, vec3(1)) > 0.0) {
            if (pick == 0) {
                id = i;
                break;
            }
            --pick;
        }
    vec3 bmin = objects[id].a.xyz, bmax = objects[id].b.xyz;
    vec3 q = vec3(mix(bmin.x, bmax.x, u1), bmin.y, mix(bmin.z, bmax.z, u2));
    float area = (bmax.x - bmin.x) * (bmax.z - bmin.z);
    vec3 wi = q - p;
    float dist2 = dot(wi, wi);
    float dist = sqrt(dist2);
    wi /= dist;
    float cos_s = in_medium ? 1.0 : dot(n, wi);
    float cos_l = wi.y;  // the face's normal is -y: cos = dot(-wi, -y)
    if (cos_s <= 0.0 || cos_l <= 0.0) return vec3(0);
    vec3 o = in_medium ? p : p + n * 1e-3;
    Hit h = trace(o, wi);
    if (h.id != id || h.n.y > -0.5) return vec3(0);
    float G = cos_s * cos_l / dist2;
    float f = in_medium ? 1.0 / (4.0 * PI) : 1.0 / PI;
    return objects[id].emission.rgb * (G * area * float(count) * f) * transmittance(o, wi, h.t);
}

vec3 surface_albedo(int id, vec3 p) {
    vec3 a = objects[id].albedo.rgb;
    int material = int(objects[id].albedo.w + 0.5);
    if (material == 2 || material == 3) {  // checkered: 4 or (high-frequency) 16 checks per unit
        ivec3 c = ivec3(floor(p * (material == 3 ? 16.0 : 4.0)));
        if (((c.x + c.y + c.z) & 1) != 0) a *= 0.2;
    }
    return a;
}

float fresnel_dielectric(float cos_i, float eta) {  // eta = n_t / n_i, cos_i > 0
    float sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if (sin2_t >= 1.0) return 1.0;
    float cos_t = sqrt(1.0 - sin2_t);
    float rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    float rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    return 0.5 * (rs * rs + rp * rp);
}


void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x >= pc.width || px.y >= pc.height) return;
    g_pixel = px;
    g_dim = 0;
    g_pixel_seed = pcg(uint(px.y * pc.width + px.x) ^ pcg(uint(pc.frame) + pcg(pc.seed)));

    // Camera: pinhole at (0, 0, cam_z) looking down -z, box-filtered pixel jitter.
    float jx = rnd(), jy = rnd();
    float aspect = float(pc.width) / float(pc.height);
    vec2 ndc = vec2((float(px.x) + jx) / float(pc.width) * 2.0 - 1.0, 1.0 - (float(px.y) + jy) / float(pc.height) * 2.0);
    vec3 origin = vec3(0.0, 0.0, pc.cam_z);
    vec3 dir = normalize(vec3(ndc.x * aspect * pc.tan_half_fov, ndc.y * pc.tan_half_fov, -1.0));

    vec3 radiance = vec3(0);
    vec3 throughput = vec3(1);
    bool count_emission = true;  // camera ray, specular bounce or medium scattering: no NEE covered it
    vec3 g_normal = -dir, g_albedo = vec3(0), g_position = origin + FAR * dir, g_emission = vec3(0);
    float g_depth = FAR;
    float g_id = -1.0;

    for (int depth = 0; depth < pc.max_depth; ++depth) {
        Hit h = trace(origin, dir);
        if (pc.emission_only != 0) {
            // The expected visible emission of this camera ray: what a renderer's G-buffer pass gives.
            vec3 e0 = h.id < 0 ? vec3(pc.environment) : emitted(h.id, h.n);
            radiance = e0 * transmittance(origin, dir, h.t);
            g_emission = radiance;
            if (h.id < 0) break;
        }
        if (depth == 0 && h.id >= 0) {
            // The G-buffer: the camera ray's first surface, whether or not the medium scatters first.
            vec3 p0 = origin + h.t * dir;
            int material0 = int(objects[h.id].albedo.w + 0.5);
            g_normal = h.n;
            g_depth = max(pc.cam_z - p0.z, 1e-3);  // linear depth along the view axis
            g_albedo = material0 == 1 ? vec3(1) : surface_albedo(h.id, p0);
            g_position = p0;
            g_id = float(h.id);
        }
        if (pc.emission_only != 0) break;
        float u_dist = rnd();
        float u_choice = rnd();
        float u1 = rnd(), u2 = rnd();
        float u_pick = rnd(), u_l1 = rnd(), u_l2 = rnd();

        if (pc.use_medium != 0) {
            float tn, tf;
            if (slab(origin, 1.0 / dir, pc.medium_min.xyz, pc.medium_max.xyz, tn, tf) && tf > 0.0) {
                float t0 = max(tn, 0.0);
                float t_end = min(tf, h.t);
                float s = t0 - log(max(1.0 - u_dist, 1e-12)) / pc.sigma_t;
                if (s < t_end) {
                    // scattering event: throughput *= sigma_s / sigma_t, isotropic phase
                    origin = origin + s * dir;
                    throughput *= pc.medium_albedo;
                    if (pc.use_nee != 0) {
                        radiance += throughput * direct_light(origin, vec3(0), true, u_pick, u_l1, u_l2);
                        count_emission = false;
                    } else {
                        count_emission = true;
                    }
                    dir = uniform_sphere(u1, u2);
                    continue;
                }
            }
        }
        if (h.id < 0) {
            radiance += throughput * pc.environment;
            if (depth == 0) g_emission = vec3(pc.environment);  // the sky, seen directly
            break;
        }

        vec3 p = origin + h.t * dir;
        vec3 e = emitted(h.id, h.n);
        vec3 alb = surface_albedo(h.id, p);
        int material = int(objects[h.id].albedo.w + 0.5);
        // The directly visible emission of this sample: what the camera ray adds at its first
        // surface when it gets there unscattered (throughput 1).
        if (depth == 0) g_emission = e;
        if (count_emission || pc.use_nee == 0) radiance += throughput * e;

        if (material == 1) {
            float ior = objects[h.id].b.w;
            bool entering = dot(dir, h.n) < 0.0;
            vec3 n = entering ? h.n : -h.n;
            float eta = entering ? ior : 1.0 / ior;
            float cos_i = -dot(dir, n);
            float F = fresnel_dielectric(cos_i, eta);
            if (u_choice < F) {
                dir = reflect(dir, n);
                origin = p + n * 1e-3;
            } else {
                dir = refract(dir, n, 1.0 / eta);
                origin = p - n * 1e-3;
            }
            throughput *= alb;
            count_emission = true;
        } else {
            vec3 n = dot(dir, h.n) < 0.0 ? h.n : -h.n;
            if (pc.use_nee != 0) {
                radiance += throughput * alb * direct_light(p, n, false, u_pick, u_l1, u_l2);
                count_emission = false;
            }
            dir = cosine_hemisphere(n, u1, u2);
            origin = p + n * 1e-3;
            throughput *= alb;  // Lambertian with cosine sampling: f cos / pdf = albedo
        }
        if (max(throughput.r, max(throughput.g, throughput.b)) <= 0.0) break;
    }

    // Running means over the samples 0..frame.
    vec3 r2 = radiance * radiance;
    // The emission's share of the second moment, L^2 - (L - e)^2 = e^2 + 2 e (L - e): with it,
    // M2 minus this image is exactly the second moment of the non-emitted radiance, also where the
    // emitter's surface reflects light.
    vec3 rest = radiance - g_emission;
    vec3 e2 = r2 - rest * rest;
    vec4 nd = vec4(g_normal, g_depth);
    if (pc.frame == 0) {
        imageStore(img_m1, px, vec4(radiance, 1));
        imageStore(img_m2, px, vec4(r2, 1));
        imageStore(img_normal_depth, px, nd);
        imageStore(img_albedo, px, vec4(g_albedo, 1));
        imageStore(img_position, px, vec4(g_position, 1));
        imageStore(img_emission_id, px, vec4(g_emission, g_id));
        imageStore(img_emission_m2, px, vec4(e2, 1));
    } else {
        float w = 1.0 / float(pc.frame + 1);
        vec4 m1 = imageLoad(img_m1, px);
        vec4 m2 = imageLoad(img_m2, px);
        vec4 gnd = imageLoad(img_normal_depth, px);
        vec4 ga = imageLoad(img_albedo, px);
        vec4 gp = imageLoad(img_position, px);
        vec4 ge = imageLoad(img_emission_id, px);
        imageStore(img_m1, px, vec4(m1.rgb + (radiance - m1.rgb) * w, 1));
        imageStore(img_m2, px, vec4(m2.rgb + (r2 - m2.rgb) * w, 1));
        imageStore(img_normal_depth, px, gnd + (nd - gnd) * w);
        imageStore(img_albedo, px, vec4(ga.rgb + (g_albedo - ga.rgb) * w, 1));
        imageStore(img_position, px, vec4(gp.rgb + (g_position - gp.rgb) * w, 1));
        // object id: the first sample's (an id is not averaged)
        imageStore(img_emission_id, px, vec4(ge.rgb + (g_emission - ge.rgb) * w, ge.a));
        vec4 ge2 = imageLoad(img_emission_m2, px);
        imageStore(img_emission_m2, px, vec4(ge2.rgb + (e2 - ge2.rgb) * w, 1));
    }
}
