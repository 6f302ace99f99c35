#include "display_images.hpp"

#include <cstring>

#include "gpu_commands.hpp"

namespace bnr::viewer {

DisplayImages::DisplayImages(const bnr::pt::DeviceRef& device, std::uint32_t width, std::uint32_t height)
    : device_(device), width_(width), height_(height) {
    for (auto& img : images_) img = bnr::pt::make_storage_image(device, width, height, VK_IMAGE_USAGE_TRANSFER_DST_BIT);
    staging_ = bnr::pt::make_host_buffer(device, VkDeviceSize(width) * height * 16 * kCount, VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
}

void DisplayImages::initialise(VkQueue queue, VkCommandPool pool) {
    // Cleared in GENERAL: the canvas shader may bind them before the first output arrives.
    submit_and_wait(device_.device, queue, pool, [&](VkCommandBuffer cmd) {
        const VkClearColorValue black{};
        const VkImageSubresourceRange range{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        for (auto& img : images_) {
            image_barrier(cmd, img.image, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, 0,
                          VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
            vkCmdClearColorImage(cmd, img.image, VK_IMAGE_LAYOUT_GENERAL, &black, 1, &range);
        }
    });
}

DisplayImages::~DisplayImages() {
    for (auto& img : images_) bnr::pt::destroy(device_, img);
    bnr::pt::destroy(device_, staging_);
}

void DisplayImages::record_upload(VkCommandBuffer cmd, const EngineOutput& out) {
    const std::size_t bytes = std::size_t(width_) * height_ * 16;
    const bnr::ImageF* sources[kCount] = {&out.mc, &out.ours, &out.mean, &out.variance, out.has_reference ? &out.reference : nullptr};
    for (std::uint32_t i = 0; i < kCount; ++i) {
        const bnr::ImageF* src = sources[i];
        if (!src || src->channels != 4 || src->data.size() * sizeof(float) != bytes) continue;
        std::memcpy(static_cast<std::uint8_t*>(staging_.mapped) + bytes * i, src->data.data(), bytes);
        image_barrier(cmd, images_[i].image, VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                      VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT, 0, VK_PIPELINE_STAGE_TRANSFER_BIT,
                      VK_ACCESS_TRANSFER_WRITE_BIT);
        VkBufferImageCopy region{};
        region.bufferOffset = bytes * i;
        region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        region.imageExtent = {width_, height_, 1};
        vkCmdCopyBufferToImage(cmd, staging_.buffer, images_[i].image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
        image_barrier(cmd, images_[i].image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_TRANSFER_BIT,
                      VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
    }
    uploaded_ = true;
    has_reference_ = out.has_reference;
}

}  // namespace bnr::viewer
