#include "image_upload.hpp"

#include <stdexcept>

#include "gpu_commands.hpp"

namespace bnr::viewer {

void upload_image(const UploadContext& ctx, const bnr::pt::GpuImage& target, const bnr::ImageF& image, float fill) {
    if (image.channels < 1 || image.channels > 4) throw std::runtime_error("upload_image: 1 to 4 channels expected");
    const std::size_t n = image.pixel_count();
    bnr::pt::GpuBuffer staging = bnr::pt::make_host_buffer(ctx.device, n * 4 * sizeof(float), VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
    auto* dst = static_cast<float*>(staging.mapped);
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 4; ++c) dst[i * 4 + c] = c < image.channels ? image.data[i * image.channels + c] : fill;
    const auto w = static_cast<std::uint32_t>(image.width), h = static_cast<std::uint32_t>(image.height);
    try {
        submit_and_wait(ctx.device.device, ctx.queue, ctx.pool, [&](VkCommandBuffer cmd) {
            image_barrier(cmd, target.image, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                          VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, 0, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
            VkBufferImageCopy region{};
            region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
            region.imageExtent = {w, h, 1};
            vkCmdCopyBufferToImage(cmd, staging.buffer, target.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
            image_barrier(cmd, target.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_GENERAL,
                          VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT,
                          VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT);
        });
    } catch (...) {
        bnr::pt::destroy(ctx.device, staging);
        throw;
    }
    bnr::pt::destroy(ctx.device, staging);
}

}  // namespace bnr::viewer
