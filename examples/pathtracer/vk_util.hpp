// Small Vulkan helpers shared by the path tracer, its CLI and the viewer: error checks, storage
// images and host-visible buffers on a device the caller owns.
#pragma once

#include <cstdint>
#include <vector>

#include <vulkan/vulkan.h>

namespace bnr::pt {

// Throws std::runtime_error naming `what` when `r` is not VK_SUCCESS.
void check(VkResult r, const char* what);

// The device a tracer (or any helper here) works on; the caller owns all of it.
struct DeviceRef {
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    std::uint32_t queue_family = 0;
};

struct GpuImage {
    VkImage image = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
};

struct GpuBuffer {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    void* mapped = nullptr;  // host-visible, coherent, persistently mapped
    VkDeviceSize size = 0;
};

std::uint32_t memory_type(const DeviceRef& d, std::uint32_t bits, VkMemoryPropertyFlags flags);

// A logical device with one queue of `queue_family` and the given device extensions.
VkDevice create_single_queue_device(VkPhysicalDevice physical, std::uint32_t queue_family,
                                    const std::vector<const char*>& extensions = {});

// A device-local RGBA32F image usable as a storage image and as a copy source (and, with
// `extra_usage`, whatever else the caller needs, e.g. sampling in the viewer).
GpuImage make_storage_image(const DeviceRef& d, std::uint32_t width, std::uint32_t height, VkImageUsageFlags extra_usage = 0);
void destroy(const DeviceRef& d, GpuImage& image);

GpuBuffer make_host_buffer(const DeviceRef& d, VkDeviceSize size, VkBufferUsageFlags usage);
void destroy(const DeviceRef& d, GpuBuffer& buffer);

}  // namespace bnr::pt
