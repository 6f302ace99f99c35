// A host that owns its instance, device and command buffer: its own work, bnr's record(), more
// of its own work, one submit. Must be clean under synchronization validation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "bnr/pass_plan.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr/reference.hpp"

namespace {

std::vector<std::string> g_messages;

VKAPI_ATTR VkBool32 VKAPI_CALL host_callback(VkDebugUtilsMessageSeverityFlagBitsEXT, VkDebugUtilsMessageTypeFlagsEXT,
                                             const VkDebugUtilsMessengerCallbackDataEXT* data, void*) {
    g_messages.emplace_back(data->pMessage);
    return VK_FALSE;
}

#define VK_OK(call) ASSERT_EQ((call), VK_SUCCESS) << #call

// Everything below is what a renderer already has; bnr only sees handles.
struct Host {
    VkInstance instance = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;
    std::uint32_t family = 0;
    VkPhysicalDeviceMemoryProperties mem{};

    std::uint32_t memory_type(std::uint32_t bits, VkMemoryPropertyFlags flags) const {
        for (std::uint32_t i = 0; i < mem.memoryTypeCount; ++i)
            if ((bits & (1u << i)) && (mem.memoryTypes[i].propertyFlags & flags) == flags) return i;
        return 0;
    }
};

struct HostImage {
    VkImage image = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
};

HostImage make_image(const Host& h, std::uint32_t w, std::uint32_t hgt) {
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

void destroy(const Host& h, HostImage& img) {
    vkDestroyImageView(h.device, img.view, nullptr);
    vkDestroyImage(h.device, img.image, nullptr);
    vkFreeMemory(h.device, img.memory, nullptr);
}

void barrier(VkCommandBuffer cmd, VkImage image, VkImageLayout from, VkImageLayout to, VkPipelineStageFlags src_stage,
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

// Recorded twice into the one command buffer, as a host with two views would.
TEST(Embedding, HostCommandBufferIsCleanUnderSynchronizationValidation) {
#ifdef BNR_TEST_SHADER_CACHE
    setenv("MESA_SHADER_CACHE_DIR", BNR_TEST_SHADER_CACHE, 0);
#endif
    Host h;
    VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
    VkDebugUtilsMessengerCreateInfoEXT mci{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    mci.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    mci.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                      VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    mci.pfnUserCallback = host_callback;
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
    VK_OK(vkCreateInstance(&ici, nullptr, &h.instance));
    auto create_messenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(h.instance, "vkCreateDebugUtilsMessengerEXT"));
    VK_OK(create_messenger(h.instance, &mci, nullptr, &h.messenger));
    std::uint32_t n = 1;
    VkResult er = vkEnumeratePhysicalDevices(h.instance, &n, &h.physical);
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
    VK_OK(vkCreateDevice(h.physical, &dci, nullptr, &h.device));
    vkGetDeviceQueue(h.device, 0, 0, &h.queue);

    const std::uint32_t w = 37, hgt = 21;
    {
        bnr::ExternalDevice ext;
        ext.instance = h.instance;
        ext.physical_device = h.physical;
        ext.device = h.device;
        ext.queue_family = 0;
        ext.get_instance_proc_addr = vkGetInstanceProcAddr;
        ext.get_device_proc_addr = vkGetDeviceProcAddr;
        auto ctx = bnr::Context::borrow(ext);
        EXPECT_FALSE(ctx->owns_device());
        bnr::Reconstructor rec(ctx, w, hgt);
        rec.set_pass_timing(true);  // timestamps in the host's command buffer must be clean too
        EXPECT_FALSE(rec.pass_timings().available);

        HostImage mean = make_image(h, w, hgt), m2 = make_image(h, w, hgt), nd = make_image(h, w, hgt),
                  out = make_image(h, w, hgt);
        VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
        bci.size = VkDeviceSize(w) * hgt * 16;
        bci.usage = VK_BUFFER_USAGE_TRANSFER_DST_BIT;
        VkBuffer readback;
        VK_OK(vkCreateBuffer(h.device, &bci, nullptr, &readback));
        VkMemoryRequirements req;
        vkGetBufferMemoryRequirements(h.device, readback, &req);
        VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        mai.allocationSize = req.size;
        mai.memoryTypeIndex = h.memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
        VkDeviceMemory readback_mem;
        VK_OK(vkAllocateMemory(h.device, &mai, nullptr, &readback_mem));
        VK_OK(vkBindBufferMemory(h.device, readback, readback_mem, 0));

        VkCommandPoolCreateInfo cpci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
        VkCommandPool pool;
        VK_OK(vkCreateCommandPool(h.device, &cpci, nullptr, &pool));
        VkCommandBufferAllocateInfo cbai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
        cbai.commandPool = pool;
        cbai.commandBufferCount = 1;
        VkCommandBuffer cmd;
        VK_OK(vkAllocateCommandBuffers(h.device, &cbai, &cmd));
        VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
        VK_OK(vkBeginCommandBuffer(cmd, &begin));

        // The host's own work: "render" constant inputs by clearing its images.
        const VkClearColorValue mean_value{{0.5f, 0.25f, 1.0f, 1.0f}};
        const VkClearColorValue m2_value{{0.5f, 0.25f, 3.0f, 1.0f}};
        const VkClearColorValue nd_value{{0.0f, 0.0f, 1.0f, 2.0f}};
        VkImageSubresourceRange range{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        for (auto [img, value] : {std::pair{&mean, mean_value}, std::pair{&m2, m2_value}, std::pair{&nd, nd_value}}) {
            barrier(cmd, img->image, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                    VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, 0, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
            vkCmdClearColorImage(cmd, img->image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &value, 1, &range);
        }

        bnr::Inputs in;
        in.mean = {mean.image, mean.view, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL};
        in.second_moment = {m2.image, m2.view, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL};
        in.normal_depth = {nd.image, nd.view, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL};
        in.spp = 2.0f;
        bnr::Outputs outputs;
        outputs.color = {out.image, out.view, VK_FORMAT_R32G32B32A32_SFLOAT, VK_IMAGE_LAYOUT_UNDEFINED};
        outputs.final_layout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
        bnr::Settings first_settings;
        first_settings.mask_offset_x = 17;
        rec.record(cmd, in, outputs, first_settings);
        // A second reconstruction in the same command buffer (e.g. a second view or a debug pass):
        // the images are now in the layouts the first call left them in.
        bnr::Inputs in_again = in;
        for (bnr::ImageRef* r : {&in_again.mean, &in_again.second_moment, &in_again.normal_depth}) r->layout = in.final_layout;
        bnr::Outputs outputs_again = outputs;
        outputs_again.color.layout = outputs.final_layout;
        bnr::Settings settings;
        rec.record(cmd, in_again, outputs_again, settings);

        // More of the host's own work: read the output back, which bnr left in TRANSFER_SRC_OPTIMAL
        // behind a barrier, so the host needs none of its own.
        VkBufferImageCopy region{};
        region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        region.imageExtent = {w, hgt, 1};
        vkCmdCopyImageToBuffer(cmd, out.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback, 1, &region);
        VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0, nullptr, 0, nullptr);
        VK_OK(vkEndCommandBuffer(cmd));
        VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
        si.commandBufferCount = 1;
        si.pCommandBuffers = &cmd;
        VK_OK(vkQueueSubmit(h.queue, 1, &si, VK_NULL_HANDLE));
        VK_OK(vkQueueWaitIdle(h.queue));

        // The timings are those of the last record(): its passes only, no upload or download.
        const bnr::PassTimings timings = rec.pass_timings();
        ASSERT_TRUE(timings.available);
        ASSERT_FALSE(timings.passes.empty());
        EXPECT_EQ(timings.passes.front().name, "prepare");
        const bnr::PassPlan plan = bnr::plan_passes(settings, in.spp);
        // + remap, noise balance, fallback
        EXPECT_EQ(timings.passes.size(), 1 + 3 * static_cast<std::size_t>(plan.dispatched_levels) + 3);
        EXPECT_EQ(timings.passes.back().name, "fallback");
        for (const bnr::PassTime& p : timings.passes) EXPECT_GE(p.ms, 0.0) << p.name;

        // Against the CPU reference on the same constant inputs.
        bnr::ImageF hm(w, hgt, 4), hm2(w, hgt, 4), hnd(w, hgt, 4);
        for (std::size_t i = 0; i < hm.pixel_count(); ++i)
            for (int c = 0; c < 4; ++c) {
                hm.data[i * 4 + c] = mean_value.float32[c];
                hm2.data[i * 4 + c] = m2_value.float32[c];
                hnd.data[i * 4 + c] = nd_value.float32[c];
            }
        bnr::HostFrame frame;
        frame.mean = &hm;
        frame.second_moment = &hm2;
        frame.normal_depth = &hnd;
        frame.spp = 2.0f;
        bnr::HostResult expected = bnr::reference::reconstruct(frame, settings);
        void* mapped = nullptr;
        VK_OK(vkMapMemory(h.device, readback_mem, 0, VK_WHOLE_SIZE, 0, &mapped));
        const float* got = static_cast<const float*>(mapped);
        double worst = 0.0;
        for (std::size_t i = 0; i < expected.color.data.size(); ++i)
            worst = std::max(worst, std::abs(double(got[i]) - expected.color.data[i]));
        EXPECT_LT(worst, 1e-4);
        vkUnmapMemory(h.device, readback_mem);

        vkDestroyCommandPool(h.device, pool, nullptr);
        vkDestroyBuffer(h.device, readback, nullptr);
        vkFreeMemory(h.device, readback_mem, nullptr);
        for (HostImage* img : {&mean, &m2, &nd, &out}) destroy(h, *img);
    }
    vkDestroyDevice(h.device, nullptr);
    auto destroy_messenger = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(h.instance, "vkDestroyDebugUtilsMessengerEXT"));
    destroy_messenger(h.instance, h.messenger, nullptr);
    vkDestroyInstance(h.instance, nullptr);
    for (const std::string& m : g_messages) ADD_FAILURE() << "validation message: " << m;
}

}  // namespace
