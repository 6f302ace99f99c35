// Host images to the GPU: an RGBA32F storage image filled from a bnr::ImageF (1..4 channels; missing
// channels are filled), left in GENERAL. Used for EXR inputs and file references.
#pragma once

#include <vulkan/vulkan.h>

#include "bnr/image.hpp"
#include "vk_util.hpp"

namespace bnr::viewer {

struct UploadContext {
    bnr::pt::DeviceRef device;
    VkQueue queue = VK_NULL_HANDLE;
    VkCommandPool pool = VK_NULL_HANDLE;
};

// Writes `image` into `target` (created with make_storage_image at the image's size, with
// TRANSFER_DST usage; its previous
// contents and layout are discarded). Submits and waits: the GPU must not be using `target`.
void upload_image(const UploadContext& ctx, const bnr::pt::GpuImage& target, const bnr::ImageF& image, float fill = 1.0f);

}  // namespace bnr::viewer
