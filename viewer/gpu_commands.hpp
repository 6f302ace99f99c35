// Small command-recording helpers: barriers, image <-> buffer copies, one-time submits.
#pragma once

#include <cstdint>
#include <functional>

#include <vulkan/vulkan.h>

namespace bnr::viewer {

// How long the viewer waits for the device before it reports it as hung instead of waiting on
// (10 minutes: far more than any frame takes, even on lavapipe).
inline constexpr std::uint64_t kDeviceWaitTimeoutNs = 600ull * 1000 * 1000 * 1000;

// vkWaitForFences on one fence, at most kDeviceWaitTimeoutNs: a timeout is thrown as "the device
// did not finish <what> within 600 s", any other failure as a Vulkan error.
void wait_for_fence(VkDevice device, VkFence fence, const char* what);

// Every earlier command's writes visible to every later command (used once at the start of each
// frame: with one frame in flight it costs nothing and orders this frame after the last one).
void full_barrier(VkCommandBuffer cmd);

// A plain memory barrier between two stages.
void memory_barrier(VkCommandBuffer cmd, VkPipelineStageFlags src_stage, VkAccessFlags src_access, VkPipelineStageFlags dst_stage,
                    VkAccessFlags dst_access);

void image_barrier(VkCommandBuffer cmd, VkImage image, VkImageLayout old_layout, VkImageLayout new_layout,
                   VkPipelineStageFlags src_stage, VkAccessFlags src_access, VkPipelineStageFlags dst_stage, VkAccessFlags dst_access);

// Copies a whole 2D colour image (in `layout`: GENERAL or TRANSFER_SRC_OPTIMAL) to `buffer` at `offset`.
void copy_image_to_buffer(VkCommandBuffer cmd, VkImage image, VkImageLayout layout, VkBuffer buffer, VkDeviceSize offset,
                          std::uint32_t width, std::uint32_t height);

// Records `fn` into a fresh command buffer from `pool`, submits it and waits for the queue.
void submit_and_wait(VkDevice device, VkQueue queue, VkCommandPool pool, const std::function<void(VkCommandBuffer)>& fn);

}  // namespace bnr::viewer
