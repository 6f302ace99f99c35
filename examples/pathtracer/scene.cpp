#include "scene.hpp"

#include <stdexcept>

namespace bnr::pt {
namespace {

SceneObject box(float x0, float y0, float z0, float x1, float y1, float z1, float r, float g, float b, float material = 0,
                float er = 0, float eg = 0, float eb = 0) {
    return SceneObject{{x0, y0, z0, 0}, {x1, y1, z1, 1.5f}, {r, g, b, material}, {er, eg, eb, 1}};
}
SceneObject sphere(float x, float y, float z, float radius, float r, float g, float b, float material, float ior = 1.5f) {
    return SceneObject{{x, y, z, radius}, {0, 0, 0, ior}, {r, g, b, material}, {0, 0, 0, 0}};
}

// The Cornell room: [-1, 1]^3, open towards +z where the camera is.
std::vector<SceneObject> cornell_room(bool with_boxes) {
    const float t = 0.05f;  // wall thickness (outside the room)
    std::vector<SceneObject> o;
    o.push_back(box(-1 - t, -1, -1, -1, 1, 1, 0.63f, 0.065f, 0.05f));         // left: red
    o.push_back(box(1, -1, -1, 1 + t, 1, 1, 0.14f, 0.45f, 0.091f));           // right: green
    o.push_back(box(-1 - t, -1 - t, -1, 1 + t, -1, 1, 0.73f, 0.73f, 0.73f));  // floor
    o.push_back(box(-1 - t, 1, -1, 1 + t, 1 + t, 1, 0.73f, 0.73f, 0.73f));    // ceiling
    o.push_back(box(-1 - t, -1 - t, -1 - t, 1 + t, 1 + t, -1, 0.73f, 0.73f, 0.73f));  // back
    // the area light: a thin panel slightly below the ceiling, visible to the camera
    o.push_back(box(-0.3f, 0.94f, -0.3f, 0.3f, 0.95f, 0.3f, 0.78f, 0.78f, 0.78f, 0, 17.0f, 12.0f, 4.0f));
    if (with_boxes) {
        o.push_back(box(-0.65f, -1, -0.7f, -0.05f, 0.2f, -0.1f, 0.73f, 0.73f, 0.73f));  // tall box
        o.push_back(box(0.1f, -1, -0.1f, 0.7f, -0.4f, 0.5f, 0.73f, 0.73f, 0.73f));     // short box
    }
    return o;
}

}  // namespace

const std::vector<std::string>& scene_names() {
    static const std::vector<std::string> names = {"cornell", "fog", "caustics", "textures"};
    return names;
}

Scene make_scene(const std::string& name) {
    Scene s;
    s.name = name;
    if (name == "cornell" || name == "fog") {
        s.objects = cornell_room(true);
        s.medium = name == "fog";
        return s;
    }
    if (name == "caustics") {
        s.objects.push_back(box(-4, -1.05f, -4, 4, -1, 4, 0.8f, 0.8f, 0.8f, 2));    // checkered floor
        s.objects.push_back(box(-4, -1.05f, -2.05f, 4, 4, -2, 0.5f, 0.5f, 0.55f));  // back wall
        s.objects.push_back(sphere(0.0f, -0.4f, -0.2f, 0.6f, 1, 1, 1, 1, 1.5f));    // glass sphere
        s.objects.push_back(box(0.5f, 1.6f, -0.2f, 0.9f, 1.62f, 0.2f, 0.8f, 0.8f, 0.8f, 0, 60, 56, 50));  // small light
        s.environment = 0.03f;  // a dim sky where rays escape
        return s;
    }
    if (name == "textures") {
        // High-frequency texture and many geometric edges: a finely checkered floor and back wall
        // (16 checks per unit: a few pixels per check at 128 px), a grid of small blocks of varying
        // heights and colours, three spheres, a visible area light and a dim sky.
        s.objects.push_back(box(-3, -1.05f, -3, 3, -1, 3, 0.8f, 0.75f, 0.7f, 3));          // floor
        s.objects.push_back(box(-3, -1.05f, -1.55f, 3, 3, -1.5f, 0.6f, 0.65f, 0.7f, 3));  // back wall
        const float colours[5][3] = {{0.75f, 0.2f, 0.15f}, {0.2f, 0.6f, 0.25f}, {0.2f, 0.3f, 0.75f},
                                     {0.8f, 0.7f, 0.2f}, {0.7f, 0.7f, 0.7f}};
        for (int i = 0; i < 5; ++i)
            for (int j = 0; j < 4; ++j) {
                const float x = -1.0f + 0.5f * float(i), z = -1.1f + 0.55f * float(j);
                const float height = 0.15f + 0.12f * float((i * 3 + j * 2) % 5);
                const float* c = colours[(i + 2 * j) % 5];
                s.objects.push_back(box(x - 0.11f, -1, z - 0.11f, x + 0.11f, -1 + height, z + 0.11f, c[0], c[1], c[2]));
            }
        s.objects.push_back(sphere(-0.75f, -0.75f, -0.6f, 0.25f, 0.9f, 0.9f, 0.9f, 0));
        s.objects.push_back(sphere(0.3f, -0.82f, 0.25f, 0.18f, 1, 1, 1, 1, 1.5f));
        s.objects.push_back(sphere(0.85f, -0.78f, -0.9f, 0.22f, 0.3f, 0.5f, 0.8f, 2));
        s.objects.push_back(box(-0.5f, 1.5f, -0.6f, 0.5f, 1.52f, 0.2f, 0.8f, 0.8f, 0.8f, 0, 12, 11, 9));  // area light
        s.environment = 0.15f;
        return s;
    }
    std::string valid;
    for (const auto& n : scene_names()) valid += (valid.empty() ? "" : ", ") + n;
    throw std::runtime_error("unknown scene '" + name + "' (" + valid + ")");
}

}  // namespace bnr::pt
