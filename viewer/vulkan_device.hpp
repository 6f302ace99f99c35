// The viewer's Vulkan instance, window surface and device: one queue family that does graphics,
// compute and presentation. With validation on, the Khronos layer runs with synchronization
// validation and every warning or error is counted (the automation mode exits non-zero on any).
#pragma once

#include <cstdint>
#include <string>

#include <vulkan/vulkan.h>

#include "vk_util.hpp"

struct GLFWwindow;

namespace bnr::viewer {

class VulkanDevice {
public:
    VulkanDevice(GLFWwindow* window, bool validation, const std::string& device_name);
    ~VulkanDevice();
    VulkanDevice(const VulkanDevice&) = delete;
    VulkanDevice& operator=(const VulkanDevice&) = delete;

    VkInstance instance = VK_NULL_HANDLE;
    VkSurfaceKHR surface = VK_NULL_HANDLE;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;
    std::uint32_t queue_family = 0;
    std::string name;                // the device's name
    float timestamp_period_ns = 0;   // 0: no timestamps on this queue family

    bnr::pt::DeviceRef ref() const { return {physical, device, queue_family}; }

    // Validation warnings and errors reported so far.
    static int validation_messages();

private:
    void release();
    VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
};

}  // namespace bnr::viewer
