// libFuzzer target: the blue-noise mask loaders.
//
// Input: one mode byte, then
//   mode odd:  an EXR file, loaded as `bnr reconstruct --mask FILE` does (bnr::cli::read_mask);
//   mode even: 4 bytes width, height, channels, size adjustment, then the values for
//              bnr::Mask::from_image: bytes scaled to [0, 1] (mode bit 1 clear; mostly valid masks)
//              or raw little-endian floats (mode bit 1 set).
// Expected outcomes: a mask or bnr::Error (InvalidInput from from_image). Findings: anything else
// and a mask that differs from its image.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "bnr/error.hpp"
#include "bnr/image.hpp"
#include "bnr/mask.hpp"
#include "common.hpp"
#include "fuzz_support.hpp"

namespace {

using namespace bnr;

void check_mask(const Mask& m) {
    if (m.width() < 1 || m.height() < 1 || m.channels() < 1 || m.channels() > 4)
        fuzz::finding("a mask of an invalid shape");
    if (m.values().size() != static_cast<std::size_t>(m.width()) * m.height() * m.channels())
        fuzz::finding("a mask with the wrong number of values");
    for (float v : m.values())
        if (!std::isfinite(v) || v < 0.0f || v > 1.0f) fuzz::finding("a mask value outside [0, 1]");
    const ImageF im = m.to_image();
    if (im.width != m.width() || im.height != m.height() || im.channels != m.channels() || im.data != m.values())
        fuzz::finding("Mask::to_image differs from the mask");
}

void from_raw(const std::uint8_t* data, std::size_t size, bool raw_floats) {
    if (size < 4) return;
    ImageF im;
    im.width = data[0] % 65;  // 0 (empty) to 64
    im.height = data[1] % 65;
    im.channels = data[2] % 6;  // 0 and 5 are refused
    const std::size_t expected = im.pixel_count() * static_cast<std::size_t>(im.channels);
    // Mostly the right number of values; else one or two more or fewer.
    const int adjust = data[3] % 8 < 4 ? 0 : data[3] % 8 - 6;
    const std::size_t n = adjust < 0 && expected < static_cast<std::size_t>(-adjust) ? 0 : expected + adjust;
    im.data.assign(n, 0.5f);
    data += 4;
    size -= 4;
    for (std::size_t i = 0; i < n; ++i) {
        if (raw_floats) {
            if ((i + 1) * 4 > size) break;
            std::memcpy(&im.data[i], data + i * 4, 4);
        } else {
            if (i >= size) break;
            im.data[i] = static_cast<float>(data[i]) / 255.0f;
        }
    }
    try {
        const Mask m = Mask::from_image(im);
        check_mask(m);
        if (m.width() != im.width || m.height() != im.height || m.channels() != im.channels ||
            std::memcmp(m.values().data(), im.data.data(), im.data.size() * sizeof(float)) != 0)
            fuzz::finding("Mask::from_image changed the values");
    } catch (const Error& e) {
        if (e.code() != ErrorCode::InvalidInput) fuzz::finding("Mask::from_image: not InvalidInput");
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    const std::uint8_t mode = data[0];
    if (mode & 1) {
        static fuzz::TempFile file("mask");
        const std::string& path = file.write(data + 1, size - 1);
        try {
            check_mask(cli::read_mask(path));
        } catch (const Error&) {
        }
    } else {
        from_raw(data + 1, size - 1, (mode & 2) != 0);
    }
    return 0;
}
