// Small command-recording helpers: barriers, image <-> buffer copies, one-time submits.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include <vulkan/vulkan.h>

namespace bnr::viewer {

// How long the viewer waits for the device before it reports it as hung instead of waiting on:
// --device-timeout SECONDS, 600 by default (far more than any frame takes, even on lavapipe). 0
// makes every wait a poll (for tests).
void set_device_timeout(double seconds);
double device_timeout_seconds();

// A wait that timed out: the device looks hung. Prints "bnr_viewer: error: the device did not
// finish <what> within <t> s: it looks hung ..." and exits at once with code 1, skipping every
// destructor: what a hung device may still use cannot be destroyed, and waiting would never end.
[[noreturn]] void exit_on_hung_device(const std::string& what);

// vkWaitForFences on one fence, at most the device timeout (exit_on_hung_device after it); any
// other failure is thrown as a Vulkan error.
void wait_for_fence(VkDevice device, VkFence fence, const char* what);

// Everything submitted to `queue` so far has finished: a fence submitted after it, waited for like
// wait_for_fence. What vkQueueWaitIdle / vkDeviceWaitIdle do, without their unbounded wait.
void wait_queue_idle(VkDevice device, VkQueue queue, const char* what);
// The same for destructors: never throws (a failure other than the timeout is ignored).
void wait_queue_idle_noexcept(VkDevice device, VkQueue queue, const char* what) noexcept;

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
