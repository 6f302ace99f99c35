#pragma once
// A small synthetic scene at N = 4 (bnr::synthetic) and the HostFrame of its images.
#include <cstdint>

#include "bnr/reconstructor.hpp"
#include "bnr/synthetic/scene.hpp"

namespace bnr::test {

inline synthetic::Scene small_scene(int width, int height, std::uint64_t seed = 1) {
    synthetic::SceneSpec spec;
    spec.width = width;
    spec.height = height;
    spec.spp = 4;
    spec.seed = seed;
    return synthetic::render(spec);
}

inline HostFrame frame_of(const synthetic::Scene& sc) {
    HostFrame f;
    f.mean = &sc.mean;
    f.second_moment = &sc.second_moment;
    f.normal_depth = &sc.normal_depth;
    f.spp = 4.0f;
    return f;
}

}  // namespace bnr::test
