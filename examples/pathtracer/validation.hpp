// The Khronos validation layer with synchronization validation, for the example hosts (the path
// tracer's headless device and the viewer): every warning or error is printed and counted.
#pragma once

#include <vector>

#include <vulkan/vulkan.h>

namespace bnr::pt {

// What vkCreateInstance reads through the pNext chain; it must stay where it is (not moved or
// copied) until vkCreateInstance has returned.
struct ValidationSetup {
    VkValidationFeatureEnableEXT enables[1] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
    VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
    VkDebugUtilsMessengerCreateInfoEXT messenger_info{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    const char* layer = "VK_LAYER_KHRONOS_validation";
};

// Enables the layer, synchronization validation and a messenger that also reports during
// vkCreateInstance / vkDestroyInstance on `ici`, and appends VK_EXT_debug_utils to `extensions`
// (the caller then points ici at extensions.data()).
void enable_validation(VkInstanceCreateInfo& ici, std::vector<const char*>& extensions, ValidationSetup& setup);

// The messenger for the instance's lifetime; throws std::runtime_error when debug utils are missing.
VkDebugUtilsMessengerEXT create_validation_messenger(VkInstance instance, const ValidationSetup& setup);
void destroy_validation_messenger(VkInstance instance, VkDebugUtilsMessengerEXT messenger);

// Validation warnings and errors reported so far in this process.
int validation_message_count();

}  // namespace bnr::pt
