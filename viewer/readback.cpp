#include "readback.hpp"

#include <stdexcept>

#include "gpu_commands.hpp"

namespace bnr::viewer {

Readback::Readback(const bnr::pt::DeviceRef& device, std::uint32_t width, std::uint32_t height, std::uint32_t bytes_per_pixel,
                   std::uint32_t slots)
    : device_(device), width_(width), height_(height), bpp_(bytes_per_pixel), slots_(slots) {
    buffer_ = bnr::pt::make_host_buffer(device, VkDeviceSize(width) * height * bytes_per_pixel * slots, VK_BUFFER_USAGE_TRANSFER_DST_BIT);
}

Readback::~Readback() { bnr::pt::destroy(device_, buffer_); }

void Readback::record_copy(VkCommandBuffer cmd, VkImage image, VkImageLayout layout, std::uint32_t slot) {
    if (slot >= slots_) throw std::logic_error("Readback: no such slot");
    const bool general = layout == VK_IMAGE_LAYOUT_GENERAL;
    if (general)
        image_barrier(cmd, image, VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                      VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
    copy_image_to_buffer(cmd, image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, buffer_.buffer, VkDeviceSize(width_) * height_ * bpp_ * slot,
                         width_, height_);
    if (general)
        image_barrier(cmd, image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_TRANSFER_BIT, 0,
                      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                      VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT);
}

void Readback::record_finish(VkCommandBuffer cmd) {
    memory_barrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                   VK_PIPELINE_STAGE_HOST_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                   VK_ACCESS_HOST_READ_BIT);
}

const void* Readback::slot_data(std::uint32_t slot) const {
    return static_cast<const std::uint8_t*>(buffer_.mapped) + std::size_t(width_) * height_ * bpp_ * slot;
}

bnr::ImageF Readback::image(std::uint32_t slot, int channels) const {
    bnr::ImageF img(static_cast<int>(width_), static_cast<int>(height_), channels);
    const auto* src = static_cast<const float*>(slot_data(slot));
    for (std::size_t i = 0; i < img.pixel_count(); ++i)
        for (int c = 0; c < channels; ++c) img.data[i * channels + c] = src[i * 4 + c];
    return img;
}

}  // namespace bnr::viewer
