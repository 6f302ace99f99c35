// The shortest complete embedding of bnr: a "renderer" that owns its Vulkan instance, device and
// command buffer hands bnr its handles, and bnr records the reconstruction into that command buffer
// between the renderer's own commands. Here the renderer's "frame" is a constant image written by
// vkCmdClearColorImage; a real one writes M1, M2 and the G-buffer from its shaders.
#include <cstdio>
#include <cstring>
#include <vector>

#include <vulkan/vulkan.h>

#include "bnr/bnr.hpp"

struct Image {
    VkImage image;
    VkImageView view;
    VkDeviceMemory memory;
};

static std::uint32_t memory_type(VkPhysicalDevice pd, std::uint32_t bits, VkMemoryPropertyFlags flags) {
    VkPhysicalDeviceMemoryProperties mp;
    vkGetPhysicalDeviceMemoryProperties(pd, &mp);
    for (std::uint32_t i = 0; i < mp.memoryTypeCount; ++i)
        if ((bits & (1u << i)) && (mp.memoryTypes[i].propertyFlags & flags) == flags) return i;
    return 0;
}

static Image make_image(VkPhysicalDevice pd, VkDevice dev, std::uint32_t w, std::uint32_t h) {
    Image img{};
    VkImageCreateInfo ici{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
    ici.imageType = VK_IMAGE_TYPE_2D;
    ici.format = VK_FORMAT_R32G32B32A32_SFLOAT;  // what bnr reads and writes
    ici.extent = {w, h, 1};
    ici.mipLevels = ici.arrayLayers = 1;
    ici.samples = VK_SAMPLE_COUNT_1_BIT;
    ici.usage = VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
    vkCreateImage(dev, &ici, nullptr, &img.image);
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(dev, img.image, &req);
    VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    mai.allocationSize = req.size;
    mai.memoryTypeIndex = memory_type(pd, req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    vkAllocateMemory(dev, &mai, nullptr, &img.memory);
    vkBindImageMemory(dev, img.image, img.memory, 0);
    VkImageViewCreateInfo vci{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    vci.image = img.image;
    vci.viewType = VK_IMAGE_VIEW_TYPE_2D;
    vci.format = ici.format;
    vci.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    vkCreateImageView(dev, &vci, nullptr, &img.view);
    return img;
}

int main() {
    // --- The renderer's own setup (bnr is not involved). ---
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.apiVersion = VK_API_VERSION_1_1;
    VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    ici.pApplicationInfo = &app;
    VkInstance instance;
    if (vkCreateInstance(&ici, nullptr, &instance) != VK_SUCCESS) return std::fprintf(stderr, "no Vulkan\n"), 1;
    std::uint32_t count = 1;
    VkPhysicalDevice pd;
    vkEnumeratePhysicalDevices(instance, &count, &pd);
    if (count == 0) return std::fprintf(stderr, "no Vulkan device\n"), 1;
    float priority = 1.0f;
    VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    qci.queueCount = 1;  // family 0: graphics + compute on every common driver
    qci.pQueuePriorities = &priority;
    VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    dci.queueCreateInfoCount = 1;
    dci.pQueueCreateInfos = &qci;
    VkDevice device;
    vkCreateDevice(pd, &dci, nullptr, &device);
    VkQueue queue;
    vkGetDeviceQueue(device, 0, 0, &queue);
    const std::uint32_t w = 64, h = 64;
    Image mean = make_image(pd, device, w, h), m2 = make_image(pd, device, w, h), gbuf = make_image(pd, device, w, h),
          out = make_image(pd, device, w, h);
    VkCommandPoolCreateInfo cpci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    VkCommandPool pool;
    vkCreateCommandPool(device, &cpci, nullptr, &pool);
    VkCommandBufferAllocateInfo cbai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    cbai.commandPool = pool;
    cbai.commandBufferCount = 1;
    VkCommandBuffer cmd;
    vkAllocateCommandBuffers(device, &cbai, &cmd);

    int status = 0;
    try {
        // --- bnr: borrow the renderer's device, size a reconstructor once. ---
        bnr::ExternalDevice ext{instance, pd, device, 0, queue, vkGetInstanceProcAddr, vkGetDeviceProcAddr};
        bnr::Reconstructor reconstructor(bnr::Context::borrow(ext), w, h);

        VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
        vkBeginCommandBuffer(cmd, &begin);
        // The renderer's frame: M1, M2 (mean of squares) and normal + depth.
        const VkClearColorValue values[3] = {{{0.5f, 0.4f, 0.3f, 1}}, {{0.5f, 0.3f, 0.2f, 1}}, {{0, 0, 1, 3}}};
        const Image* targets[3] = {&mean, &m2, &gbuf};
        VkImageSubresourceRange range{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        for (int i = 0; i < 3; ++i) {
            VkImageMemoryBarrier b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
            b.dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
            b.newLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
            b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
            b.image = targets[i]->image;
            b.subresourceRange = range;
            vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, nullptr, 0, nullptr, 1, &b);
            vkCmdClearColorImage(cmd, targets[i]->image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &values[i], 1, &range);
        }

        // --- bnr records its passes, with their barriers, into the renderer's command buffer. ---
        const VkFormat f = VK_FORMAT_R32G32B32A32_SFLOAT;
        const VkImageLayout written = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
        bnr::Inputs in;
        in.mean = {mean.image, mean.view, f, written};
        in.second_moment = {m2.image, m2.view, f, written};
        in.normal_depth = {gbuf.image, gbuf.view, f, written};
        in.spp = 4.0f;
        bnr::Outputs outs;
        outs.color = {out.image, out.view, f, VK_IMAGE_LAYOUT_UNDEFINED};
        outs.final_layout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;  // ready for the renderer's copy or blit
        reconstructor.record(cmd, in, outs, bnr::Settings{});

        // The renderer goes on using `out` (here: nothing more) and submits once.
        vkEndCommandBuffer(cmd);
        VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
        si.commandBufferCount = 1;
        si.pCommandBuffers = &cmd;
        vkQueueSubmit(queue, 1, &si, VK_NULL_HANDLE);
        vkQueueWaitIdle(queue);
        std::printf("bnr reconstructed a %ux%u frame on %s inside the host's command buffer\n", w, h,
                    reconstructor.width() == w ? "the host's device" : "?");
    } catch (const bnr::Error& e) {
        std::fprintf(stderr, "bnr: error: %s\n", e.what());
        status = 1;
    }
    vkDestroyCommandPool(device, pool, nullptr);
    for (Image* img : {&mean, &m2, &gbuf, &out}) {
        vkDestroyImageView(device, img->view, nullptr);
        vkDestroyImage(device, img->image, nullptr);
        vkFreeMemory(device, img->memory, nullptr);
    }
    vkDestroyDevice(device, nullptr);
    vkDestroyInstance(instance, nullptr);
    return status;
}
