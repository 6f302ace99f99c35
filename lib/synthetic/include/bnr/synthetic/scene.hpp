#pragma once
// Synthetic test scenes with a known ground truth: a piecewise-smooth radiance image whose pieces
// have G-buffer edges (normal and depth jumps), rendered with per-sample noise of a chosen
// distribution. Used by the statistical tests and by the built-in demo.
#include <cstdint>

#include "bnr/image.hpp"

namespace bnr::synthetic {

enum class NoiseKind {
    Exponential,  // x = mean * Exp(1): heavy-tailed, variance = mean^2
    Uniform,      // x = mean * 2U: variance = mean^2 / 3
};

struct SceneSpec {
    int width = 256;
    int height = 256;
    int spp = 4;                    // N samples per pixel
    std::uint64_t seed = 1;
    NoiseKind noise = NoiseKind::Exponential;
};

struct Scene {
    ImageF reference;     // the exact expected value per pixel, RGBA (A = 1)
    ImageF mean;          // M1 of N samples, RGBA
    ImageF second_moment; // M2 of N samples, RGBA
    ImageF normal_depth;  // normal XYZ + linear depth
    ImageF albedo;        // RGBA
    ImageF variance;      // the exact per-sample variance per channel, RGBA
};

// The scene: a tilted floor plane and a back wall (a depth and normal edge), a raised box and a
// disc in front (depth edges), smooth shading gradients, a few hard albedo edges.
Scene render(const SceneSpec& spec);

}  // namespace bnr::synthetic
