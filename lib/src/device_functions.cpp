#include "device_functions.hpp"

#include <string>

#include "bnr/error.hpp"

namespace bnr {

void DeviceFunctions::load(VkInstance instance, PFN_vkGetInstanceProcAddr gipa, VkDevice device,
                           PFN_vkGetDeviceProcAddr gdpa) {
    if (!gipa || !gdpa) throw Error(ErrorCode::InvalidArgument, "vkGetInstanceProcAddr and vkGetDeviceProcAddr must be given");
#define BNR_LOAD_INSTANCE(name)                                                                 \
    name = reinterpret_cast<PFN_##name>(gipa(instance, #name));                                 \
    if (!name) throw Error(ErrorCode::VulkanError, std::string("cannot load Vulkan function ") + #name);
#define BNR_LOAD_DEVICE(name)                                                                   \
    name = reinterpret_cast<PFN_##name>(gdpa(device, #name));                                   \
    if (!name) throw Error(ErrorCode::VulkanError, std::string("cannot load Vulkan function ") + #name);
    BNR_INSTANCE_FUNCTIONS(BNR_LOAD_INSTANCE)
    BNR_DEVICE_FUNCTIONS(BNR_LOAD_DEVICE)
#undef BNR_LOAD_INSTANCE
#undef BNR_LOAD_DEVICE
}

const char* vk_result_name(VkResult result) {
    switch (result) {
        case VK_SUCCESS: return "VK_SUCCESS";
        case VK_NOT_READY: return "VK_NOT_READY";
        case VK_TIMEOUT: return "VK_TIMEOUT";
        case VK_ERROR_OUT_OF_HOST_MEMORY: return "VK_ERROR_OUT_OF_HOST_MEMORY";
        case VK_ERROR_OUT_OF_DEVICE_MEMORY: return "VK_ERROR_OUT_OF_DEVICE_MEMORY";
        case VK_ERROR_INITIALIZATION_FAILED: return "VK_ERROR_INITIALIZATION_FAILED";
        case VK_ERROR_DEVICE_LOST: return "VK_ERROR_DEVICE_LOST";
        case VK_ERROR_LAYER_NOT_PRESENT: return "VK_ERROR_LAYER_NOT_PRESENT";
        case VK_ERROR_EXTENSION_NOT_PRESENT: return "VK_ERROR_EXTENSION_NOT_PRESENT";
        case VK_ERROR_FEATURE_NOT_PRESENT: return "VK_ERROR_FEATURE_NOT_PRESENT";
        case VK_ERROR_INCOMPATIBLE_DRIVER: return "VK_ERROR_INCOMPATIBLE_DRIVER";
        case VK_ERROR_FORMAT_NOT_SUPPORTED: return "VK_ERROR_FORMAT_NOT_SUPPORTED";
        case VK_ERROR_OUT_OF_POOL_MEMORY: return "VK_ERROR_OUT_OF_POOL_MEMORY";
        default: return "VkResult";
    }
}

void check_vk(VkResult result, const char* what) {
    if (result != VK_SUCCESS)
        throw Error(ErrorCode::VulkanError, std::string(what) + " failed: " + vk_result_name(result) + " (" +
                                                std::to_string(static_cast<int>(result)) + ")");
}

}  // namespace bnr
