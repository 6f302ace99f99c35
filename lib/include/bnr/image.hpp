#pragma once
// A plain host-side float image: row-major, channels interleaved, (0,0) at the top left.
#include <cmath>
#include <cstddef>
#include <vector>

namespace bnr {

// The largest magnitude of a pixel value bnr uses: squares of inputs (second moments, variances,
// sums over a kernel) must stay finite in float. A larger value counts like NaN or Inf: the pixel
// is a hole (docs/api.md, "Bad pixels"). The shaders use the same bound (shaders/bnr_math.h).
inline constexpr float kLargestInputValue = 1e19f;
// Finite and at most kLargestInputValue in magnitude.
inline bool usable_input_value(float v) { return std::isfinite(v) && std::fabs(v) <= kLargestInputValue; }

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

// Host pixels the library reads without owning them (the convenience path's inputs, HostFrame):
// row-major, channels interleaved, rows `row_stride` floats apart (0: width * channels). An
// ImageF converts to one implicitly (`frame.mean = &image;`); a default or null view is no image.
struct ImageView {
    const float* data = nullptr;
    int width = 0;
    int height = 0;
    int channels = 0;
    std::size_t row_stride = 0;

    ImageView() = default;
    ImageView(std::nullptr_t) {}
    ImageView(const ImageF* image)
        : data(image && !image->data.empty() ? image->data.data() : nullptr),
          width(image ? image->width : 0),
          height(image ? image->height : 0),
          channels(image ? image->channels : 0) {}
    ImageView(const float* pixels, int w, int h, int c, std::size_t stride = 0)
        : data(pixels), width(w), height(h), channels(c), row_stride(stride) {}

    explicit operator bool() const { return data != nullptr; }
    bool operator==(std::nullptr_t) const { return data == nullptr; }
    std::size_t stride() const { return row_stride ? row_stride : static_cast<std::size_t>(width) * channels; }
    const float* row(int y) const { return data + static_cast<std::size_t>(y) * stride(); }
    float at(int x, int y, int c) const { return row(y)[static_cast<std::size_t>(x) * channels + c]; }
};

}  // namespace bnr
