#pragma once
// Screen-space blue-noise masks: the library's own void-and-cluster generator (Ulichney 1993) with a
// toroidal Gaussian energy, exact ranks (r + 1/2)/n per channel, 1-4 independent channels.
#include <cstdint>
#include <string>
#include <vector>

#include "bnr/image.hpp"

namespace bnr {

struct MaskSpec {
    int size = 128;            // the mask is size x size texels, tiled with wrap-around
    int channels = 4;          // 1..4 independent channels
    std::uint64_t seed = 1;    // same spec and seed give the same mask, on every platform
    double energy_sigma = 1.9; // std of the toroidal Gaussian energy, in texels
};

class Mask {
public:
    Mask() = default;

    // Generates a mask; throws bnr::Error(InvalidArgument) for a size < 4 or > 1024,
    // channels outside 1..4, or a sigma that is non-finite, <= 0 or above max(2, size/16).
    static Mask generate(const MaskSpec& spec);

    // The default 128x128x4 mask (seed 1, sigma 1.9), generated at build time and embedded.
    static const Mask& builtin();

    // Takes a user's mask: width == height not required, 1..4 channels, every value finite and in
    // [0, 1]. Values are used as given (ranks are not re-derived). Throws bnr::Error(InvalidInput).
    static Mask from_image(const ImageF& image);

    int width() const { return width_; }
    int height() const { return height_; }
    int channels() const { return channels_; }
    const std::vector<float>& values() const { return values_; }  // interleaved, row-major
    float at(int x, int y, int c) const { return values_[(static_cast<std::size_t>(y) * width_ + x) * channels_ + c]; }
    ImageF to_image() const;

private:
    Mask(int w, int h, int c, std::vector<float> v) : width_(w), height_(h), channels_(c), values_(std::move(v)) {}
    int width_ = 0;
    int height_ = 0;
    int channels_ = 0;
    std::vector<float> values_;
};

}  // namespace bnr
