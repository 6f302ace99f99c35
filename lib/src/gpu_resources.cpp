#include "gpu_resources.hpp"

#include <algorithm>
#include <cstdint>
#include <string>

#include "bnr/context.hpp"
#include "bnr/error.hpp"

namespace bnr {

namespace {

std::uint32_t find_memory_type(const Context& ctx, std::uint32_t type_bits, VkMemoryPropertyFlags wanted) {
    VkPhysicalDeviceMemoryProperties props;
    ctx.functions().vkGetPhysicalDeviceMemoryProperties(ctx.physical_device(), &props);
    for (std::uint32_t i = 0; i < props.memoryTypeCount; ++i)
        if ((type_bits & (1u << i)) && (props.memoryTypes[i].propertyFlags & wanted) == wanted) return i;
    throw Error(ErrorCode::Unsupported, "the device has no memory type with the properties bnr needs");
}

// vkAllocateMemory, with running out of memory reported as such (and how much was asked for).
void allocate(const Context& ctx, const VkMemoryAllocateInfo& info, VkDeviceMemory& memory, const char* what) {
    const VkResult r = ctx.functions().vkAllocateMemory(ctx.device(), &info, nullptr, &memory);
    if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY)
        throw Error(ErrorCode::OutOfMemory, std::string("vkAllocateMemory (") + what + "): out of " +
                                                (r == VK_ERROR_OUT_OF_DEVICE_MEMORY ? "device" : "host") + " memory for " +
                                                (info.allocationSize >= (VkDeviceSize{1} << 20)
                                                     ? std::to_string(info.allocationSize >> 20) + " MiB"
                                                     : std::to_string(info.allocationSize >> 10) + " KiB") +
                                                " (" + std::to_string(info.allocationSize) + " bytes)");
    check_vk(r, "vkAllocateMemory");
}

std::string mib(VkDeviceSize bytes) { return std::to_string((bytes + (1u << 20) - 1) >> 20) + " MiB"; }

VkImageCreateInfo image_info(std::uint32_t width, std::uint32_t height, VkFormat format, VkImageTiling tiling,
                             VkImageUsageFlags usage, VkImageLayout initial) {
    VkImageCreateInfo ici{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
    ici.imageType = VK_IMAGE_TYPE_2D;
    ici.format = format;
    ici.extent = {width, height, 1};
    ici.mipLevels = 1;
    ici.arrayLayers = 1;
    ici.samples = VK_SAMPLE_COUNT_1_BIT;
    ici.tiling = tiling;
    ici.usage = usage;
    ici.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    ici.initialLayout = initial;
    return ici;
}

void create_view(const Context& ctx, GpuImage& img) {
    VkImageViewCreateInfo vci{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    vci.image = img.image;
    vci.viewType = VK_IMAGE_VIEW_TYPE_2D;
    vci.format = img.format;
    vci.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    check_vk(ctx.functions().vkCreateImageView(ctx.device(), &vci, nullptr, &img.view), "vkCreateImageView");
}

}  // namespace

void check_fits_device_memory(const Context& ctx, VkDeviceSize bytes, const std::string& what) {
    VkPhysicalDeviceMemoryProperties props;
    ctx.functions().vkGetPhysicalDeviceMemoryProperties(ctx.physical_device(), &props);
    VkDeviceSize largest = 0;
    for (std::uint32_t i = 0; i < props.memoryHeapCount; ++i)
        if (props.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) largest = std::max(largest, props.memoryHeaps[i].size);
    if (largest > 0 && bytes > largest)
        throw Error(ErrorCode::OutOfMemory, what + " needs " + mib(bytes) + " of device memory, more than the " + mib(largest) +
                                                " of the device's largest device-local heap (" +
                                                ctx.device_name() + ")");
}

GpuImage create_storage_image(const Context& ctx, std::uint32_t width, std::uint32_t height, VkFormat format) {
    const DeviceFunctions& fn = ctx.functions();
    VkDevice dev = ctx.device();
    VkFormatProperties fp;
    fn.vkGetPhysicalDeviceFormatProperties(ctx.physical_device(), format, &fp);
    if (!(fp.optimalTilingFeatures & VK_FORMAT_FEATURE_STORAGE_IMAGE_BIT))
        throw Error(ErrorCode::Unsupported, "the device cannot use format " + std::to_string(static_cast<int>(format)) + " as a storage image");

    GpuImage img;
    img.format = format;
    img.width = width;
    img.height = height;
    const VkImageCreateInfo ici =
        image_info(width, height, format, VK_IMAGE_TILING_OPTIMAL,
                   VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT,
                   VK_IMAGE_LAYOUT_UNDEFINED);
    check_vk(fn.vkCreateImage(dev, &ici, nullptr, &img.image), "vkCreateImage");
    try {
        VkMemoryRequirements req;
        fn.vkGetImageMemoryRequirements(dev, img.image, &req);
        VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        mai.allocationSize = req.size;
        mai.memoryTypeIndex = find_memory_type(ctx, req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
        allocate(ctx, mai, img.memory, "image");
        check_vk(fn.vkBindImageMemory(dev, img.image, img.memory, 0), "vkBindImageMemory");
        create_view(ctx, img);
    } catch (...) {
        destroy_image(ctx, img);
        throw;
    }
    return img;
}

bool has_unified_memory(const Context& ctx) {
    VkPhysicalDeviceProperties props;
    ctx.functions().vkGetPhysicalDeviceProperties(ctx.physical_device(), &props);
    return props.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU || props.deviceType == VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU;
}

GpuImage create_mapped_storage_image(const Context& ctx, std::uint32_t width, std::uint32_t height, VkFormat format) {
    const DeviceFunctions& fn = ctx.functions();
    VkDevice dev = ctx.device();
    VkFormatProperties fp;
    fn.vkGetPhysicalDeviceFormatProperties(ctx.physical_device(), format, &fp);
    if (!(fp.linearTilingFeatures & VK_FORMAT_FEATURE_STORAGE_IMAGE_BIT)) return GpuImage{};

    GpuImage img;
    img.format = format;
    img.width = width;
    img.height = height;
    const VkImageCreateInfo ici = image_info(width, height, format, VK_IMAGE_TILING_LINEAR, VK_IMAGE_USAGE_STORAGE_BIT,
                                             VK_IMAGE_LAYOUT_PREINITIALIZED);
    // A device may refuse this combination (linear storage images are optional beyond the format
    // feature): then there is no mapped image, not an error.
    if (fn.vkCreateImage(dev, &ici, nullptr, &img.image) != VK_SUCCESS) return GpuImage{};
    try {
        VkMemoryRequirements req;
        fn.vkGetImageMemoryRequirements(dev, img.image, &req);
        VkPhysicalDeviceMemoryProperties props;
        fn.vkGetPhysicalDeviceMemoryProperties(ctx.physical_device(), &props);
        const VkMemoryPropertyFlags wanted =
            VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
        std::uint32_t type = UINT32_MAX;
        for (std::uint32_t i = 0; i < props.memoryTypeCount && type == UINT32_MAX; ++i)
            if ((req.memoryTypeBits & (1u << i)) && (props.memoryTypes[i].propertyFlags & wanted) == wanted) type = i;
        if (type == UINT32_MAX) {
            destroy_image(ctx, img);
            return GpuImage{};
        }
        VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        mai.allocationSize = req.size;
        mai.memoryTypeIndex = type;
        allocate(ctx, mai, img.memory, "mapped image");
        check_vk(fn.vkBindImageMemory(dev, img.image, img.memory, 0), "vkBindImageMemory");
        const VkImageSubresource sub{VK_IMAGE_ASPECT_COLOR_BIT, 0, 0};
        VkSubresourceLayout layout;
        fn.vkGetImageSubresourceLayout(dev, img.image, &sub, &layout);
        void* base = nullptr;
        check_vk(fn.vkMapMemory(dev, img.memory, 0, VK_WHOLE_SIZE, 0, &base), "vkMapMemory");
        img.mapped = static_cast<char*>(base) + layout.offset;
        img.row_pitch = layout.rowPitch;
        create_view(ctx, img);
    } catch (...) {
        destroy_image(ctx, img);
        throw;
    }
    return img;
}

void destroy_image(const Context& ctx, GpuImage& img) {
    const DeviceFunctions& fn = ctx.functions();
    if (img.mapped) fn.vkUnmapMemory(ctx.device(), img.memory);
    if (img.view) fn.vkDestroyImageView(ctx.device(), img.view, nullptr);
    if (img.image) fn.vkDestroyImage(ctx.device(), img.image, nullptr);
    if (img.memory) fn.vkFreeMemory(ctx.device(), img.memory, nullptr);
    img = GpuImage{};
}

namespace {

GpuBuffer create_buffer(const Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage, VkMemoryPropertyFlags properties) {
    const DeviceFunctions& fn = ctx.functions();
    VkDevice dev = ctx.device();
    GpuBuffer buf;
    buf.size = size;
    VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    bci.size = size;
    bci.usage = usage;
    bci.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    check_vk(fn.vkCreateBuffer(dev, &bci, nullptr, &buf.buffer), "vkCreateBuffer");
    try {
        VkMemoryRequirements req;
        fn.vkGetBufferMemoryRequirements(dev, buf.buffer, &req);
        VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        mai.allocationSize = req.size;
        mai.memoryTypeIndex = find_memory_type(ctx, req.memoryTypeBits, properties);
        allocate(ctx, mai, buf.memory, "buffer");
        check_vk(fn.vkBindBufferMemory(dev, buf.buffer, buf.memory, 0), "vkBindBufferMemory");
        if (properties & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT)
            check_vk(fn.vkMapMemory(dev, buf.memory, 0, VK_WHOLE_SIZE, 0, &buf.mapped), "vkMapMemory");
    } catch (...) {
        destroy_buffer(ctx, buf);
        throw;
    }
    return buf;
}

}  // namespace

GpuBuffer create_host_buffer(const Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage) {
    return create_buffer(ctx, size, usage, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
}

GpuBuffer create_device_buffer(const Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage) {
    return create_buffer(ctx, size, usage, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
}

void destroy_buffer(const Context& ctx, GpuBuffer& buf) {
    const DeviceFunctions& fn = ctx.functions();
    if (buf.mapped) fn.vkUnmapMemory(ctx.device(), buf.memory);
    if (buf.buffer) fn.vkDestroyBuffer(ctx.device(), buf.buffer, nullptr);
    if (buf.memory) fn.vkFreeMemory(ctx.device(), buf.memory, nullptr);
    buf = GpuBuffer{};
}

}  // namespace bnr
