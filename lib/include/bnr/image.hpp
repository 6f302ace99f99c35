#pragma once
// A plain host-side float image: row-major, channels interleaved, (0,0) at the top left.
#include <cstddef>
#include <vector>

namespace bnr {

struct ImageF {
    int width = 0;
    int height = 0;
    int channels = 0;
    std::vector<float> data;  // width * height * channels values

    ImageF() = default;
    ImageF(int w, int h, int c, float fill = 0.0f)
        : width(w), height(h), channels(c), data(static_cast<std::size_t>(w) * h * c, fill) {}

    bool empty() const { return data.empty(); }
    std::size_t pixel_count() const { return static_cast<std::size_t>(width) * height; }
    float& at(int x, int y, int c) { return data[(static_cast<std::size_t>(y) * width + x) * channels + c]; }
    float at(int x, int y, int c) const { return data[(static_cast<std::size_t>(y) * width + x) * channels + c]; }
};

}  // namespace bnr
