#pragma once
// A flat wall with a known truth (the scale-selection and fallback tests): no G-buffer edge
// anywhere, expected radiance truth(x, y), per-sample noise of a chosen shape, an optional firefly.
#include <cmath>
#include <cstdint>
#include <functional>

#include "bnr/image.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr/synthetic/rng.hpp"

namespace bnr::test {

struct WallScene {
    ImageF mean, m2, normal_depth, truth;
    int spp = 4;
};

// size x size pixels; each sample is truth * Exp(1) noise (a diffuse surface's typical heavy-ish
// tail), or with rel_std < 1 truth times a uniform factor of mean 1 and that relative deviation;
// plus an optional firefly: one sample of `firefly` at (fx, fy).
inline WallScene wall_scene(int size, int spp, std::uint64_t seed, const std::function<double(int, int)>& truth,
                            double firefly = 0.0, int fx = -1, int fy = -1, double rel_std = 1.0) {
    WallScene s{ImageF(size, size, 4), ImageF(size, size, 4), ImageF(size, size, 4), ImageF(size, size, 4), spp};
    synthetic::SplitMix64 rng{seed};
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const double t = truth(x, y);
            double m1 = 0.0, m2 = 0.0;
            for (int k = 0; k < spp; ++k) {
                const double u = rng.uniform();
                double v = rel_std < 1.0 ? t * (1.0 + rel_std * std::sqrt(3.0) * (2.0 * u - 1.0)) : t * -std::log(u);
                if (x == fx && y == fy && k == 0) v = firefly;
                m1 += v;
                m2 += v * v;
            }
            for (int c = 0; c < 3; ++c) {
                s.mean.at(x, y, c) = static_cast<float>(m1 / spp);
                s.m2.at(x, y, c) = static_cast<float>(m2 / spp);
                s.truth.at(x, y, c) = static_cast<float>(t);
            }
            s.mean.at(x, y, 3) = s.m2.at(x, y, 3) = s.truth.at(x, y, 3) = 1.0f;
            const float nd[4] = {0.0f, 0.0f, 1.0f, 5.0f};
            for (int c = 0; c < 4; ++c) s.normal_depth.at(x, y, c) = nd[c];
        }
    return s;
}

inline HostFrame frame_of(const WallScene& s) {
    HostFrame f;
    f.mean = &s.mean;
    f.second_moment = &s.m2;
    f.normal_depth = &s.normal_depth;
    f.spp = static_cast<float>(s.spp);
    return f;
}

}  // namespace bnr::test
