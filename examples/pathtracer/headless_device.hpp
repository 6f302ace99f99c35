// A compute-only Vulkan instance and device for the path tracer's command-line modes, optionally
// with the Khronos validation layer and synchronization validation; it counts the messages.
#pragma once

#include <cstdint>

#include <vulkan/vulkan.h>

#include "vk_util.hpp"

namespace bnr::pt {

class HeadlessDevice {
public:
    explicit HeadlessDevice(bool validation);
    ~HeadlessDevice();
    HeadlessDevice(const HeadlessDevice&) = delete;
    HeadlessDevice& operator=(const HeadlessDevice&) = delete;

    VkInstance instance = VK_NULL_HANDLE;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;
    std::uint32_t queue_family = 0;

    DeviceRef ref() const { return DeviceRef{physical, device, queue_family}; }

    // Validation warnings and errors reported so far in this process (validation.hpp).
    static int validation_messages();

private:
    void release();

    VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
};

}  // namespace bnr::pt
