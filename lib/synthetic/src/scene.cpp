#include "bnr/synthetic/scene.hpp"

#include <cmath>
#include <string>

#include "bnr/error.hpp"
#include "bnr/synthetic/rng.hpp"

namespace bnr::synthetic {

namespace {

struct Surface {
    double r, g, b;      // expected radiance
    double nx, ny, nz;   // normal
    double depth;
    double ar, ag, ab;   // albedo
};

Surface shade(double x, double y) {
    // Floor below the horizon, wall above: a normal and a depth edge along y = 0.55.
    Surface s{};
    if (y < 0.55) {
        double light = 0.5 + 0.5 * x;
        s = {0.6 * light, 0.55 * light, 0.5 * light, 0.0, 0.0, 1.0, 10.0, 0.6, 0.55, 0.5};
    } else {
        double t = (y - 0.55) / 0.45;                     // 0 at the horizon, 1 at the bottom
        double u = 0.1 + t * (1.0 / 3.0 - 0.1);           // inverse depth affine in screen y: a plane
        bool stripe = std::fmod(std::floor(x * 8.0), 2.0) == 0.0;
        double a = stripe ? 0.8 : 0.3;                    // hard albedo edges
        double light = 0.4 + 0.6 * t;
        s = {a * light, a * light * 0.9, a * light * 0.7, 0.0, 0.8, 0.6, 1.0 / u, a, a * 0.9, a * 0.7};
    }
    // A box in front: a depth and normal edge, a brighter surface.
    if (x > 0.15 && x < 0.4 && y > 0.35 && y < 0.75) {
        double light = 0.8 + 0.4 * (y - 0.35);
        s = {1.2 * light, 0.4 * light, 0.3 * light, 0.5, 0.0, 0.8660254, 5.0, 0.9, 0.3, 0.25};
    }
    // A lit sphere-like disc: smoothly varying normals and depth.
    double dx = (x - 0.7) / 0.14, dy = (y - 0.6) / 0.14;
    double rr = dx * dx + dy * dy;
    if (rr < 1.0) {
        double nz = std::sqrt(1.0 - rr);
        double lambert = std::fmax(0.0, (-0.4 * dx - 0.5 * dy + 0.77 * nz));
        double l = 0.05 + 1.6 * lambert;
        s = {0.3 * l, 0.7 * l, 0.4 * l, dx, -dy, nz, 4.0 - 0.5 * nz, 0.3, 0.7, 0.4};
    }
    return s;
}

}  // namespace

Scene render(const SceneSpec& spec) {
    if (spec.width < 1 || spec.height < 1 || spec.width > 8192 || spec.height > 8192)
        throw Error(ErrorCode::InvalidArgument, "synthetic scene: size must be 1..8192 per side");
    if (spec.spp < 1) throw Error(ErrorCode::InvalidArgument, "synthetic scene: spp must be >= 1, got " + std::to_string(spec.spp));
    const int w = spec.width, h = spec.height;
    Scene sc{ImageF(w, h, 4), ImageF(w, h, 4), ImageF(w, h, 4), ImageF(w, h, 4), ImageF(w, h, 4), ImageF(w, h, 4)};
    SplitMix64 rng{spec.seed * 0x2545F4914F6CDD1Dull + 12345};
    const double var_factor = spec.noise == NoiseKind::Exponential ? 1.0 : 1.0 / 3.0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            Surface s = shade((x + 0.5) / w, (y + 0.5) / h);
            const double mean[3] = {s.r, s.g, s.b};
            double m1[3] = {0, 0, 0}, m2[3] = {0, 0, 0};
            for (int k = 0; k < spec.spp; ++k) {
                // One draw for all three channels: correlated colour noise, as in a real renderer.
                double factor = spec.noise == NoiseKind::Exponential ? -std::log(rng.uniform()) : 2.0 * rng.uniform();
                for (int c = 0; c < 3; ++c) {
                    double v = mean[c] * factor;
                    m1[c] += v;
                    m2[c] += v * v;
                }
            }
            for (int c = 0; c < 3; ++c) {
                sc.reference.at(x, y, c) = static_cast<float>(mean[c]);
                sc.mean.at(x, y, c) = static_cast<float>(m1[c] / spec.spp);
                sc.second_moment.at(x, y, c) = static_cast<float>(m2[c] / spec.spp);
                sc.variance.at(x, y, c) = static_cast<float>(mean[c] * mean[c] * var_factor);
            }
            double nl = std::sqrt(s.nx * s.nx + s.ny * s.ny + s.nz * s.nz);
            sc.normal_depth.at(x, y, 0) = static_cast<float>(s.nx / nl);
            sc.normal_depth.at(x, y, 1) = static_cast<float>(s.ny / nl);
            sc.normal_depth.at(x, y, 2) = static_cast<float>(s.nz / nl);
            sc.normal_depth.at(x, y, 3) = static_cast<float>(s.depth);
            sc.albedo.at(x, y, 0) = static_cast<float>(s.ar);
            sc.albedo.at(x, y, 1) = static_cast<float>(s.ag);
            sc.albedo.at(x, y, 2) = static_cast<float>(s.ab);
            for (ImageF* img : {&sc.reference, &sc.mean, &sc.second_moment, &sc.albedo, &sc.variance}) img->at(x, y, 3) = 1.0f;
        }
    return sc;
}

}  // namespace bnr::synthetic
