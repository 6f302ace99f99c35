#pragma once
// The Vulkan functions bnr calls, loaded through vkGetInstanceProcAddr / vkGetDeviceProcAddr into
// one table per context. bnr never uses the loader's global entry points for device work.
#include <vulkan/vulkan.h>

#define BNR_INSTANCE_FUNCTIONS(X)          \
    X(vkGetPhysicalDeviceProperties)       \
    X(vkGetPhysicalDeviceMemoryProperties) \
    X(vkGetPhysicalDeviceFormatProperties) \
    X(vkGetPhysicalDeviceQueueFamilyProperties)

#define BNR_DEVICE_FUNCTIONS(X)        \
    X(vkGetDeviceQueue)                \
    X(vkCreateImage)                   \
    X(vkDestroyImage)                  \
    X(vkCreateImageView)               \
    X(vkDestroyImageView)              \
    X(vkCreateBuffer)                  \
    X(vkDestroyBuffer)                 \
    X(vkGetImageMemoryRequirements)    \
    X(vkGetImageSubresourceLayout)     \
    X(vkGetBufferMemoryRequirements)   \
    X(vkAllocateMemory)                \
    X(vkFreeMemory)                    \
    X(vkBindImageMemory)               \
    X(vkBindBufferMemory)              \
    X(vkMapMemory)                     \
    X(vkUnmapMemory)                   \
    X(vkCreateShaderModule)            \
    X(vkDestroyShaderModule)           \
    X(vkCreateDescriptorSetLayout)     \
    X(vkDestroyDescriptorSetLayout)    \
    X(vkCreatePipelineLayout)          \
    X(vkDestroyPipelineLayout)         \
    X(vkCreateComputePipelines)        \
    X(vkDestroyPipeline)               \
    X(vkCreateDescriptorPool)          \
    X(vkDestroyDescriptorPool)         \
    X(vkAllocateDescriptorSets)        \
    X(vkUpdateDescriptorSets)          \
    X(vkCreateCommandPool)             \
    X(vkDestroyCommandPool)            \
    X(vkAllocateCommandBuffers)        \
    X(vkBeginCommandBuffer)            \
    X(vkEndCommandBuffer)              \
    X(vkResetCommandBuffer)            \
    X(vkCreateFence)                   \
    X(vkDestroyFence)                  \
    X(vkWaitForFences)                 \
    X(vkResetFences)                   \
    X(vkQueueSubmit)                   \
    X(vkDeviceWaitIdle)                \
    X(vkCmdPipelineBarrier)            \
    X(vkCmdBindPipeline)               \
    X(vkCmdBindDescriptorSets)         \
    X(vkCmdPushConstants)              \
    X(vkCmdDispatch)                   \
    X(vkCmdDispatchIndirect)           \
    X(vkCmdCopyBuffer)                 \
    X(vkCmdCopyBufferToImage)          \
    X(vkCmdCopyImage)                  \
    X(vkCmdCopyImageToBuffer)          \
    X(vkCreateQueryPool)               \
    X(vkDestroyQueryPool)              \
    X(vkGetQueryPoolResults)           \
    X(vkCmdResetQueryPool)             \
    X(vkCmdWriteTimestamp)

namespace bnr {

struct DeviceFunctions {
#define BNR_DECLARE(name) PFN_##name name = nullptr;
    BNR_INSTANCE_FUNCTIONS(BNR_DECLARE)
    BNR_DEVICE_FUNCTIONS(BNR_DECLARE)
#undef BNR_DECLARE

    // Loads every function; throws bnr::Error(VulkanError) naming the first one missing.
    void load(VkInstance instance, PFN_vkGetInstanceProcAddr gipa, VkDevice device,
              PFN_vkGetDeviceProcAddr gdpa);
};

// Throws bnr::Error(VulkanError) with the call's name and the result if result is not VK_SUCCESS.
void check_vk(VkResult result, const char* what);
const char* vk_result_name(VkResult result);

}  // namespace bnr
