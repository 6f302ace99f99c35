#pragma once
// Images and buffers that bnr allocates itself (one allocation each: bnr needs only a handful).
#include <cstddef>
#include <cstdint>
#include <string>

#include <vulkan/vulkan.h>

#include "device_functions.hpp"

namespace bnr {

class Context;

struct GpuImage {
    VkImage image = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkFormat format = VK_FORMAT_UNDEFINED;
    std::uint32_t width = 0;
    std::uint32_t height = 0;
    void* mapped = nullptr;      // create_mapped_storage_image: the texels, rows `row_pitch` bytes apart
    VkDeviceSize row_pitch = 0;
};

struct GpuBuffer {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkDeviceSize size = 0;
    void* mapped = nullptr;  // host-visible buffers stay mapped
};

// Throws Error(OutOfMemory) before anything is allocated when `bytes` of device-local images cannot
// fit the device's largest device-local heap, naming `what`, the memory it needs and the heap.
void check_fits_device_memory(const Context& ctx, VkDeviceSize bytes, const std::string& what);

// A 2D storage image (also a transfer source and destination), device-local. An allocation the
// device refuses for lack of memory is Error(OutOfMemory) with the size asked for.
GpuImage create_storage_image(const Context& ctx, std::uint32_t width, std::uint32_t height, VkFormat format);
void destroy_image(const Context& ctx, GpuImage& image);

// Whether the device shares its memory with the host (a CPU implementation such as lavapipe, or an
// integrated GPU): there a copy through a staging buffer only adds a pass over the data.
bool has_unified_memory(const Context& ctx);

// A 2D storage image in linear tiling, bound to memory that is device-local, host-visible and
// host-coherent, persistently mapped: the host writes and reads its texels in place. It starts in
// VK_IMAGE_LAYOUT_PREINITIALIZED (host writes are defined there and in GENERAL). An empty GpuImage
// (image null) where the device offers no such image for `format`.
GpuImage create_mapped_storage_image(const Context& ctx, std::uint32_t width, std::uint32_t height, VkFormat format);

// A host-visible, host-coherent buffer, persistently mapped.
GpuBuffer create_host_buffer(const Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage);
// A device-local buffer, not mapped (written and read by the device only).
GpuBuffer create_device_buffer(const Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage);
void destroy_buffer(const Context& ctx, GpuBuffer& buffer);

}  // namespace bnr
