#pragma once
// Random but well-formed inputs for comparing the GPU passes with the CPU reference.
#include <cmath>
#include <cstdint>

#include "bnr/image.hpp"
#include "bnr/synthetic/rng.hpp"

namespace bnr::test {

using Rng = synthetic::SplitMix64;

struct RandomFrame {
    ImageF mean, m2, normal_depth, albedo, spp, position;
    // Directly visible emission in about a quarter of the pixels (part of M1 and M2), its second
    // moment, and a "converged" emission that differs from the frame's.
    ImageF emission, emission_m2, converged_emission;
};

// Piecewise G-buffer (a few planes with random normals and depths) so that edge weights vary,
// moments with M2 >= M1^2, per-pixel N in [1, 16], emission in some pixels.
inline RandomFrame random_frame(int w, int h, std::uint64_t seed) {
    Rng rng{seed};
    RandomFrame f{ImageF(w, h, 4), ImageF(w, h, 4), ImageF(w, h, 4), ImageF(w, h, 4), ImageF(w, h, 1), ImageF(w, h, 4),
                  ImageF(w, h, 4, 0.0f), ImageF(w, h, 4, 0.0f), ImageF(w, h, 4, 0.0f)};
    double planes[4][4];
    for (auto& p : planes) {
        double nx = rng.uniform() - 0.5, ny = rng.uniform() - 0.5, nz = 0.5 + rng.uniform();
        double l = std::sqrt(nx * nx + ny * ny + nz * nz);
        p[0] = nx / l, p[1] = ny / l, p[2] = nz / l, p[3] = 2.0 + 8.0 * rng.uniform();
    }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            int k = (x * 3 > w * 2 ? 1 : 0) + (y * 2 > h ? 2 : 0);
            for (int c = 0; c < 3; ++c) {
                double m = 0.05 + rng.uniform() * 2.0;
                f.mean.at(x, y, c) = static_cast<float>(m);
                f.m2.at(x, y, c) = static_cast<float>(m * m * (1.0 + 3.0 * rng.uniform()));
                f.albedo.at(x, y, c) = static_cast<float>(0.2 + 0.2 * k + 0.05 * rng.uniform());
                f.normal_depth.at(x, y, c) = static_cast<float>(planes[k][c]);
            }
            // Depth of a tilted plane (inverse depth affine in x, y) with a little noise.
            double u = 1.0 / planes[k][3] + 0.002 * (x + 0.5 * y) / (w + h);
            f.normal_depth.at(x, y, 3) = static_cast<float>(1.0 / u * (1.0 + 0.001 * rng.uniform()));
            f.mean.at(x, y, 3) = f.m2.at(x, y, 3) = f.albedo.at(x, y, 3) = 1.0f;
            f.spp.at(x, y, 0) = static_cast<float>(1 + static_cast<int>(rng.uniform() * 16.0));
            // World positions on the pixel's plane (a pinhole looking down -z, 1 px = 0.01 at depth 1).
            const double depth = f.normal_depth.at(x, y, 3);
            f.position.at(x, y, 0) = static_cast<float>(depth * 0.01 * (x - 0.5 * w));
            f.position.at(x, y, 1) = static_cast<float>(depth * 0.01 * (y - 0.5 * h));
            f.position.at(x, y, 2) = static_cast<float>(-depth + 0.001 * rng.uniform());
            f.position.at(x, y, 3) = 1.0f;
            const double share = rng.uniform() < 0.25 ? 0.9 * rng.uniform() : 0.0;  // of M1 that is emission
            for (int c = 0; c < 3; ++c) {
                f.emission.at(x, y, c) = static_cast<float>(share * f.mean.at(x, y, c));
                f.emission_m2.at(x, y, c) = static_cast<float>(share * f.m2.at(x, y, c));
                f.converged_emission.at(x, y, c) = static_cast<float>(f.emission.at(x, y, c) * (0.5 + rng.uniform()));
            }
        }
    return f;
}

}  // namespace bnr::test
