#pragma once
// What a renderer that embeds bnr already has: its own instance (validation with synchronization
// checks, every message collected), device, queue, images and barriers. bnr only sees handles.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <mutex>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "bnr/context.hpp"

namespace bnr::test {

struct VulkanHost {
    VkInstance instance = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;
    std::uint32_t family = 0;
    VkPhysicalDeviceMemoryProperties mem{};
    std::mutex messages_lock;  // the layer may call back from any thread
    std::vector<std::string> messages;

    std::uint32_t memory_type(std::uint32_t bits, VkMemoryPropertyFlags flags) const {
        for (std::uint32_t i = 0; i < mem.memoryTypeCount; ++i)
            if ((bits & (1u << i)) && (mem.memoryTypes[i].propertyFlags & flags) == flags) return i;
        return 0;
    }
    ExternalDevice external() const {
        ExternalDevice ext;
        ext.instance = instance;
        ext.physical_device = physical;
        ext.device = device;
        ext.queue_family = family;
        ext.queue = queue;
        ext.get_instance_proc_addr = vkGetInstanceProcAddr;
        ext.get_device_proc_addr = vkGetDeviceProcAddr;
        return ext;
    }
};

inline VKAPI_ATTR VkBool32 VKAPI_CALL collect_message(VkDebugUtilsMessageSeverityFlagBitsEXT,
                                                       VkDebugUtilsMessageTypeFlagsEXT,
                                                       const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
    auto* host = static_cast<VulkanHost*>(user);
    std::lock_guard<std::mutex> lock(host->messages_lock);
    host->messages.emplace_back(data->pMessage);
    return VK_FALSE;
}

// Creates the instance (validation + synchronization validation), the first device and its queue
// family 0. Fails the test (fatally) if any step fails.
inline void create_host(VulkanHost& h) {
#ifdef BNR_TEST_SHADER_CACHE
    setenv("MESA_SHADER_CACHE_DIR", BNR_TEST_SHADER_CACHE, 0);
#endif
    VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
    VkDebugUtilsMessengerCreateInfoEXT mci{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    mci.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    mci.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                      VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    mci.pfnUserCallback = collect_message;
    mci.pUserData = &h;
    VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
    features.pNext = &mci;
    features.enabledValidationFeatureCount = 1;
    features.pEnabledValidationFeatures = enables;
    const char* layers[] = {"VK_LAYER_KHRONOS_validation"};
    const char* exts[] = {VK_EXT_DEBUG_UTILS_EXTENSION_NAME, VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME};
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.apiVersion = VK_API_VERSION_1_2;
    VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    ici.pNext = &features;
    ici.pApplicationInfo = &app;
    ici.enabledLayerCount = 1;
    ici.ppEnabledLayerNames = layers;
    ici.enabledExtensionCount = 2;
    ici.ppEnabledExtensionNames = exts;
    ASSERT_EQ(vkCreateInstance(&ici, nullptr, &h.instance), VK_SUCCESS);
    auto create_messenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(h.instance, "vkCreateDebugUtilsMessengerEXT"));
    ASSERT_EQ(create_messenger(h.instance, &mci, nullptr, &h.messenger), VK_SUCCESS);
    std::uint32_t n = 1;
    const VkResult er = vkEnumeratePhysicalDevices(h.instance, &n, &h.physical);
    ASSERT_TRUE(er == VK_SUCCESS || er == VK_INCOMPLETE);
    vkGetPhysicalDeviceMemoryProperties(h.physical, &h.mem);
    float prio = 1.0f;
    VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    qci.queueFamilyIndex = 0;
    qci.queueCount = 1;
    qci.pQueuePriorities = &prio;
    VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    dci.queueCreateInfoCount = 1;
    dci.pQueueCreateInfos = &qci;
    ASSERT_EQ(vkCreateDevice(h.physical, &dci, nullptr, &h.device), VK_SUCCESS);
    vkGetDeviceQueue(h.device, 0, 0, &h.queue);
}

// Destroys what create_host made and fails the test for every validation message collected.
inline void destroy_host(VulkanHost& h) {
    if (h.device) vkDestroyDevice(h.device, nullptr);
    if (h.messenger) {
        auto destroy_messenger = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(h.instance, "vkDestroyDebugUtilsMessengerEXT"));
        destroy_messenger(h.instance, h.messenger, nullptr);
    }
    if (h.instance) vkDestroyInstance(h.instance, nullptr);
    for (const std::string& m : h.messages) ADD_FAILURE() << "validation message: " << m;
}

struct HostImage {
    VkImage image = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
};

// An RGBA32F storage image the host can clear and copy from.
inline HostImage make_image(const VulkanHost& h, std::uint32_t w, std::uint32_t hgt) {
    HostImage img;
    VkImageCreateInfo ici{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
    ici.imageType = VK_IMAGE_TYPE_2D;
    ici.format = VK_FORMAT_R32G32B32A32_SFLOAT;
    ici.extent = {w, hgt, 1};
    ici.mipLevels = ici.arrayLayers = 1;
    ici.samples = VK_SAMPLE_COUNT_1_BIT;
    ici.tiling = VK_IMAGE_TILING_OPTIMAL;
    ici.usage = VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
    vkCreateImage(h.device, &ici, nullptr, &img.image);
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(h.device, img.image, &req);
    VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    mai.allocationSize = req.size;
    mai.memoryTypeIndex = h.memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    vkAllocateMemory(h.device, &mai, nullptr, &img.memory);
    vkBindImageMemory(h.device, img.image, img.memory, 0);
    VkImageViewCreateInfo vci{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    vci.image = img.image;
    vci.viewType = VK_IMAGE_VIEW_TYPE_2D;
    vci.format = ici.format;
    vci.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    vkCreateImageView(h.device, &vci, nullptr, &img.view);
    return img;
}

inline void destroy(const VulkanHost& h, HostImage& img) {
    vkDestroyImageView(h.device, img.view, nullptr);
    vkDestroyImage(h.device, img.image, nullptr);
    vkFreeMemory(h.device, img.memory, nullptr);
}

inline void barrier(VkCommandBuffer cmd, VkImage image, VkImageLayout from, VkImageLayout to, VkPipelineStageFlags src_stage,
                    VkAccessFlags src, VkPipelineStageFlags dst_stage, VkAccessFlags dst) {
    VkImageMemoryBarrier b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
    b.srcAccessMask = src;
    b.dstAccessMask = dst;
    b.oldLayout = from;
    b.newLayout = to;
    b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.image = image;
    b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    vkCmdPipelineBarrier(cmd, src_stage, dst_stage, 0, 0, nullptr, 0, nullptr, 1, &b);
}

}  // namespace bnr::test
