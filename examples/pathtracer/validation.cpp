#include "validation.hpp"

#include <atomic>
#include <cstdio>
#include <stdexcept>

#include "vk_util.hpp"

namespace bnr::pt {
namespace {

std::atomic<int> g_validation_messages{0};

VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT,
                                              const VkDebugUtilsMessengerCallbackDataEXT* data, void*) {
    if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
        ++g_validation_messages;
        std::fprintf(stderr, "validation: %s\n", data->pMessage);
    }
    return VK_FALSE;
}

}  // namespace

int validation_message_count() { return g_validation_messages.load(); }

void enable_validation(VkInstanceCreateInfo& ici, std::vector<const char*>& extensions, ValidationSetup& setup) {
    setup.features.enabledValidationFeatureCount = 1;
    setup.features.pEnabledValidationFeatures = setup.enables;
    setup.messenger_info.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    setup.messenger_info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    setup.messenger_info.pfnUserCallback = debug_callback;
    setup.features.pNext = &setup.messenger_info;  // also reports during vkCreateInstance / vkDestroyInstance
    ici.pNext = &setup.features;
    ici.enabledLayerCount = 1;
    ici.ppEnabledLayerNames = &setup.layer;
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
}

VkDebugUtilsMessengerEXT create_validation_messenger(VkInstance instance, const ValidationSetup& setup) {
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT"));
    if (!create) throw std::runtime_error("vkCreateDebugUtilsMessengerEXT not available");
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    check(create(instance, &setup.messenger_info, nullptr, &messenger), "vkCreateDebugUtilsMessengerEXT");
    return messenger;
}

void destroy_validation_messenger(VkInstance instance, VkDebugUtilsMessengerEXT messenger) {
    if (!messenger) return;
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance, messenger, nullptr);
}

}  // namespace bnr::pt
