// The path tracer's built-in scenes: analytic shapes (spheres, axis-aligned boxes) with their
// materials, the camera and the optional homogeneous medium. The layout of SceneObject is the
// shader's `Object` (std430).
#pragma once

#include <string>
#include <vector>

namespace bnr::pt {

struct SceneObject {
    float a[4];         // sphere: centre, radius; box: min corner
    float b[4];         // box: max corner; w: index of refraction (dielectric)
    float albedo[4];    // rgb; w: material (0 diffuse, 1 dielectric, 2 checkered, 3 finely checkered diffuse)
    float emission[4];  // rgb; w: shape (0 sphere, 1 box)
};

struct Scene {
    std::string name;
    std::vector<SceneObject> objects;
    float fov_degrees = 38.0f;  // vertical field of view of the pinhole camera at (0, 0, camera_z) looking down -z
    float camera_z = 3.8f;
    float environment = 0.0f;  // uniform radiance of escaping rays
    bool medium = false;       // a homogeneous medium inside [medium_min, medium_max]
    float sigma_t = 0.5f;
    float medium_albedo = 0.85f;
    float medium_min[3] = {-1, -1, -1};
    float medium_max[3] = {1, 1, 1};
};

// The names make_scene accepts, in the order the docs list them.
const std::vector<std::string>& scene_names();

// The scene called `name`; throws std::runtime_error listing the valid names otherwise.
Scene make_scene(const std::string& name);

}  // namespace bnr::pt
