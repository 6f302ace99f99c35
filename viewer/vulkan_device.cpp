#include "vulkan_device.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <vector>

#include "validation.hpp"

#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>

namespace bnr::viewer {
namespace {

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
}

}  // namespace

int VulkanDevice::validation_messages() { return bnr::pt::validation_message_count(); }

VulkanDevice::VulkanDevice(GLFWwindow* window, bool validation, const std::string& device_name) {
    std::uint32_t glfw_count = 0;
    const char** glfw_exts = glfwGetRequiredInstanceExtensions(&glfw_count);
    if (!glfw_exts) throw std::runtime_error("GLFW: Vulkan surfaces are not supported on this display");
    std::vector<const char*> exts(glfw_exts, glfw_exts + glfw_count);
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.pApplicationName = "bnr_viewer";
    app.apiVersion = VK_API_VERSION_1_1;
    VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    ici.pApplicationInfo = &app;
    bnr::pt::ValidationSetup setup;
    if (validation) bnr::pt::enable_validation(ici, exts, setup);
    ici.enabledExtensionCount = static_cast<std::uint32_t>(exts.size());
    ici.ppEnabledExtensionNames = exts.data();
    bnr::pt::check(vkCreateInstance(&ici, nullptr, &instance), "vkCreateInstance");
    try {
        if (validation) messenger_ = bnr::pt::create_validation_messenger(instance, setup);
        bnr::pt::check(glfwCreateWindowSurface(instance, window, nullptr, &surface), "glfwCreateWindowSurface");

        std::uint32_t count = 0;
        vkEnumeratePhysicalDevices(instance, &count, nullptr);
        std::vector<VkPhysicalDevice> devices(count);
        vkEnumeratePhysicalDevices(instance, &count, devices.data());
        std::string wanted = device_name;
        if (wanted.empty())
            if (const char* env = std::getenv("BNR_DEVICE")) wanted = env;
        // Candidates: a queue family with graphics + compute that can present to the surface.
        int best_score = -1;
        std::string names;
        for (VkPhysicalDevice pd : devices) {
            VkPhysicalDeviceProperties props;
            vkGetPhysicalDeviceProperties(pd, &props);
            names += std::string(names.empty() ? "" : ", ") + props.deviceName;
            if (!wanted.empty() && lower(props.deviceName).find(lower(wanted)) == std::string::npos) continue;
            std::uint32_t nf = 0;
            vkGetPhysicalDeviceQueueFamilyProperties(pd, &nf, nullptr);
            std::vector<VkQueueFamilyProperties> families(nf);
            vkGetPhysicalDeviceQueueFamilyProperties(pd, &nf, families.data());
            for (std::uint32_t f = 0; f < nf; ++f) {
                VkBool32 present = VK_FALSE;
                vkGetPhysicalDeviceSurfaceSupportKHR(pd, f, surface, &present);
                const VkQueueFlags need = VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT;
                if (!present || (families[f].queueFlags & need) != need) continue;
                const int score = props.deviceType == VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU     ? 3
                                  : props.deviceType == VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU ? 2
                                                                                               : 1;
                if (score > best_score) {
                    best_score = score;
                    physical = pd;
                    queue_family = f;
                    name = props.deviceName;
                    timestamp_period_ns = families[f].timestampValidBits > 0 ? props.limits.timestampPeriod : 0.0f;
                }
                break;
            }
        }
        if (!physical)
            throw std::runtime_error(wanted.empty() ? "no Vulkan device can present to this window (devices: " + names + ")"
                                                    : "no Vulkan device matching '" + wanted + "' can present (devices: " + names + ")");
        device = bnr::pt::create_single_queue_device(physical, queue_family, {VK_KHR_SWAPCHAIN_EXTENSION_NAME});
        vkGetDeviceQueue(device, queue_family, 0, &queue);
    } catch (...) {
        release();
        throw;
    }
}

VulkanDevice::~VulkanDevice() { release(); }

void VulkanDevice::release() {
    if (device) vkDestroyDevice(device, nullptr);
    if (surface) vkDestroySurfaceKHR(instance, surface, nullptr);
    if (instance) bnr::pt::destroy_validation_messenger(instance, messenger_);
    if (instance) vkDestroyInstance(instance, nullptr);
    device = VK_NULL_HANDLE;
    surface = VK_NULL_HANDLE;
    messenger_ = VK_NULL_HANDLE;
    instance = VK_NULL_HANDLE;
}

}  // namespace bnr::viewer
