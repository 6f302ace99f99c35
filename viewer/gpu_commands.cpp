#include "gpu_commands.hpp"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "vk_util.hpp"

namespace bnr::viewer {

void full_barrier(VkCommandBuffer cmd) {
    memory_barrier(cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_ACCESS_MEMORY_WRITE_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT,
                   VK_ACCESS_MEMORY_READ_BIT | VK_ACCESS_MEMORY_WRITE_BIT);
}

void memory_barrier(VkCommandBuffer cmd, VkPipelineStageFlags src_stage, VkAccessFlags src_access, VkPipelineStageFlags dst_stage,
                    VkAccessFlags dst_access) {
    VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    b.srcAccessMask = src_access;
    b.dstAccessMask = dst_access;
    vkCmdPipelineBarrier(cmd, src_stage, dst_stage, 0, 1, &b, 0, nullptr, 0, nullptr);
}

void image_barrier(VkCommandBuffer cmd, VkImage image, VkImageLayout old_layout, VkImageLayout new_layout,
                   VkPipelineStageFlags src_stage, VkAccessFlags src_access, VkPipelineStageFlags dst_stage, VkAccessFlags dst_access) {
    VkImageMemoryBarrier b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
    b.srcAccessMask = src_access;
    b.dstAccessMask = dst_access;
    b.oldLayout = old_layout;
    b.newLayout = new_layout;
    b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.image = image;
    b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    vkCmdPipelineBarrier(cmd, src_stage, dst_stage, 0, 0, nullptr, 0, nullptr, 1, &b);
}

void copy_image_to_buffer(VkCommandBuffer cmd, VkImage image, VkImageLayout layout, VkBuffer buffer, VkDeviceSize offset,
                          std::uint32_t width, std::uint32_t height) {
    VkBufferImageCopy region{};
    region.bufferOffset = offset;
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {width, height, 1};
    vkCmdCopyImageToBuffer(cmd, image, layout, buffer, 1, &region);
}

namespace {
std::atomic<std::uint64_t> g_timeout_ns{600ull * 1000 * 1000 * 1000};
}

void set_device_timeout(double seconds) {
    if (!(seconds >= 0 && seconds <= 86400)) throw std::runtime_error("--device-timeout: 0 to 86400 seconds");
    g_timeout_ns = static_cast<std::uint64_t>(seconds * 1e9);
}

double device_timeout_seconds() { return static_cast<double>(g_timeout_ns.load()) * 1e-9; }

void exit_on_hung_device(const std::string& what) {
    std::fprintf(stderr,
                 "bnr_viewer: error: the device did not finish %s within %g s: it looks hung (--device-timeout); exiting "
                 "at once, since what a hung device may still use cannot be torn down\n",
                 what.c_str(), device_timeout_seconds());
    std::fflush(stderr);
    std::fflush(stdout);
    std::_Exit(1);
}

void wait_for_fence(VkDevice device, VkFence fence, const char* what) {
    const VkResult r = vkWaitForFences(device, 1, &fence, VK_TRUE, g_timeout_ns.load());
    if (r == VK_TIMEOUT) exit_on_hung_device(what);
    bnr::pt::check(r, "vkWaitForFences");
}

void wait_queue_idle(VkDevice device, VkQueue queue, const char* what) {
    VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    VkFence fence = VK_NULL_HANDLE;
    bnr::pt::check(vkCreateFence(device, &fci, nullptr, &fence), "vkCreateFence");
    // An empty submission's fence signals once everything submitted to the queue before it has.
    const VkResult r = vkQueueSubmit(queue, 0, nullptr, fence);
    if (r == VK_SUCCESS) {
        const VkResult w = vkWaitForFences(device, 1, &fence, VK_TRUE, g_timeout_ns.load());
        if (w == VK_TIMEOUT) exit_on_hung_device(what);
        vkDestroyFence(device, fence, nullptr);
        bnr::pt::check(w, "vkWaitForFences");
        return;
    }
    vkDestroyFence(device, fence, nullptr);
    bnr::pt::check(r, "vkQueueSubmit");
}

void wait_queue_idle_noexcept(VkDevice device, VkQueue queue, const char* what) noexcept {
    try {
        wait_queue_idle(device, queue, what);
    } catch (...) {
        // a lost device or no memory for a fence: nothing left to wait for
    }
}

void submit_and_wait(VkDevice device, VkQueue queue, VkCommandPool pool, const std::function<void(VkCommandBuffer)>& fn) {
    VkCommandBufferAllocateInfo cbai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    cbai.commandPool = pool;
    cbai.commandBufferCount = 1;
    VkCommandBuffer cmd;
    bnr::pt::check(vkAllocateCommandBuffers(device, &cbai, &cmd), "vkAllocateCommandBuffers");
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    bnr::pt::check(vkBeginCommandBuffer(cmd, &begin), "vkBeginCommandBuffer");
    full_barrier(cmd);
    fn(cmd);
    full_barrier(cmd);
    bnr::pt::check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
    VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    si.commandBufferCount = 1;
    si.pCommandBuffers = &cmd;
    bnr::pt::check(vkQueueSubmit(queue, 1, &si, VK_NULL_HANDLE), "vkQueueSubmit");
    wait_queue_idle(device, queue, "a one-time upload");
    vkFreeCommandBuffers(device, pool, 1, &cmd);
}

}  // namespace bnr::viewer
