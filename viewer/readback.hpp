// GPU images to the host: a persistently mapped buffer with one slot per image; copies are recorded
// into the frame's command buffer and the host reads the slots after the frame's fence.
#pragma once

#include <cstdint>
#include <vector>

#include <vulkan/vulkan.h>

#include "bnr/image.hpp"
#include "vk_util.hpp"

namespace bnr::viewer {

class Readback {
public:
    // `slots` images of width x height x bytes_per_pixel.
    Readback(const bnr::pt::DeviceRef& device, std::uint32_t width, std::uint32_t height, std::uint32_t bytes_per_pixel,
             std::uint32_t slots);
    ~Readback();
    Readback(const Readback&) = delete;
    Readback& operator=(const Readback&) = delete;

    std::uint32_t width() const { return width_; }
    std::uint32_t height() const { return height_; }
    // Records the copy of `image` into slot `slot`. An image in GENERAL goes to TRANSFER_SRC_OPTIMAL for
    // the copy and back (after earlier compute or transfer writes); one in TRANSFER_SRC_OPTIMAL is
    // copied as it is.
    void record_copy(VkCommandBuffer cmd, VkImage image, VkImageLayout layout, std::uint32_t slot);
    // After all copies of the frame: their results visible to the host, and later compute / transfer
    // writes ordered after the copies' reads.
    static void record_finish(VkCommandBuffer cmd);

    const void* slot_data(std::uint32_t slot) const;
    // Slot `slot` as an RGBA32F image (the slots must have 16 bytes per pixel).
    bnr::ImageF image(std::uint32_t slot, int channels = 4) const;

private:
    bnr::pt::DeviceRef device_;
    std::uint32_t width_, height_, bpp_, slots_;
    bnr::pt::GpuBuffer buffer_{};
};

}  // namespace bnr::viewer
