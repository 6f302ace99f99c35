#include "trivial_pass.hpp"

#include <stdexcept>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "spirv/trivial_pass.h"

namespace bnr_bench {

namespace {

void check(VkResult r, const char* what) {
    if (r != VK_SUCCESS) throw std::runtime_error(std::string("trivial pass: ") + what + " failed (" + std::to_string(r) + ")");
}

}  // namespace

struct TrivialPass::State {
    std::shared_ptr<bnr::Context> ctx;
    std::uint32_t width = 0, height = 0;
    VkImage images[4] = {};
    VkImageView views[4] = {};
    VkDeviceMemory memory[4] = {};
    VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
    VkPipelineLayout layout = VK_NULL_HANDLE;
    VkPipeline pipeline = VK_NULL_HANDLE;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    VkDescriptorSet set = VK_NULL_HANDLE;
    VkCommandPool cmd_pool = VK_NULL_HANDLE;
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    VkFence fence = VK_NULL_HANDLE;
    VkQueryPool queries = VK_NULL_HANDLE;
    double period_ns = 1.0;
    bool first = true;  // the images start UNDEFINED
};

TrivialPass::TrivialPass(std::shared_ptr<bnr::Context> ctx, std::uint32_t width, std::uint32_t height)
    : state_(std::make_unique<State>()) {
    State& s = *state_;
    s.ctx = std::move(ctx);
    s.width = width;
    s.height = height;
    VkDevice dev = s.ctx->device();
    VkPhysicalDeviceMemoryProperties mp;
    vkGetPhysicalDeviceMemoryProperties(s.ctx->physical_device(), &mp);
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(s.ctx->physical_device(), &props);
    s.period_ns = props.limits.timestampPeriod;
    for (int i = 0; i < 4; ++i) {
        VkImageCreateInfo ici{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
        ici.imageType = VK_IMAGE_TYPE_2D;
        ici.format = VK_FORMAT_R32G32B32A32_SFLOAT;
        ici.extent = {width, height, 1};
        ici.mipLevels = 1;
        ici.arrayLayers = 1;
        ici.samples = VK_SAMPLE_COUNT_1_BIT;
        ici.tiling = VK_IMAGE_TILING_OPTIMAL;
        ici.usage = VK_IMAGE_USAGE_STORAGE_BIT;
        check(vkCreateImage(dev, &ici, nullptr, &s.images[i]), "vkCreateImage");
        VkMemoryRequirements req;
        vkGetImageMemoryRequirements(dev, s.images[i], &req);
        std::uint32_t type = UINT32_MAX;
        for (std::uint32_t t = 0; t < mp.memoryTypeCount && type == UINT32_MAX; ++t)
            if ((req.memoryTypeBits & (1u << t)) && (mp.memoryTypes[t].propertyFlags & VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT)) type = t;
        if (type == UINT32_MAX) throw std::runtime_error("trivial pass: no device-local memory type");
        VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        mai.allocationSize = req.size;
        mai.memoryTypeIndex = type;
        check(vkAllocateMemory(dev, &mai, nullptr, &s.memory[i]), "vkAllocateMemory");
        check(vkBindImageMemory(dev, s.images[i], s.memory[i], 0), "vkBindImageMemory");
        VkImageViewCreateInfo vci{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
        vci.image = s.images[i];
        vci.viewType = VK_IMAGE_VIEW_TYPE_2D;
        vci.format = ici.format;
        vci.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        check(vkCreateImageView(dev, &vci, nullptr, &s.views[i]), "vkCreateImageView");
    }
    VkDescriptorSetLayoutBinding b[4];
    for (std::uint32_t i = 0; i < 4; ++i) b[i] = {i, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
    VkDescriptorSetLayoutCreateInfo dl{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    dl.bindingCount = 4;
    dl.pBindings = b;
    check(vkCreateDescriptorSetLayout(dev, &dl, nullptr, &s.set_layout), "vkCreateDescriptorSetLayout");
    VkPipelineLayoutCreateInfo pl{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    pl.setLayoutCount = 1;
    pl.pSetLayouts = &s.set_layout;
    check(vkCreatePipelineLayout(dev, &pl, nullptr, &s.layout), "vkCreatePipelineLayout");
    VkShaderModuleCreateInfo smi{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    smi.codeSize = sizeof(bnr_spirv_trivial_pass);
    smi.pCode = bnr_spirv_trivial_pass;
    VkShaderModule module;
    check(vkCreateShaderModule(dev, &smi, nullptr, &module), "vkCreateShaderModule");
    VkComputePipelineCreateInfo cpi{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    cpi.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_COMPUTE_BIT, module, "main", nullptr};
    cpi.layout = s.layout;
    const VkResult pr = vkCreateComputePipelines(dev, VK_NULL_HANDLE, 1, &cpi, nullptr, &s.pipeline);
    vkDestroyShaderModule(dev, module, nullptr);
    check(pr, "vkCreateComputePipelines");
    VkDescriptorPoolSize ps{VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 4};
    VkDescriptorPoolCreateInfo dpi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    dpi.maxSets = 1;
    dpi.poolSizeCount = 1;
    dpi.pPoolSizes = &ps;
    check(vkCreateDescriptorPool(dev, &dpi, nullptr, &s.pool), "vkCreateDescriptorPool");
    VkDescriptorSetAllocateInfo dai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    dai.descriptorPool = s.pool;
    dai.descriptorSetCount = 1;
    dai.pSetLayouts = &s.set_layout;
    check(vkAllocateDescriptorSets(dev, &dai, &s.set), "vkAllocateDescriptorSets");
    VkDescriptorImageInfo infos[4];
    VkWriteDescriptorSet writes[4];
    for (std::uint32_t i = 0; i < 4; ++i) {
        infos[i] = {VK_NULL_HANDLE, s.views[i], VK_IMAGE_LAYOUT_GENERAL};
        writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET, nullptr, s.set, i, 0, 1, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, &infos[i], nullptr, nullptr};
    }
    vkUpdateDescriptorSets(dev, 4, writes, 0, nullptr);
    VkCommandPoolCreateInfo cpci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    cpci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    cpci.queueFamilyIndex = s.ctx->queue_family();
    check(vkCreateCommandPool(dev, &cpci, nullptr, &s.cmd_pool), "vkCreateCommandPool");
    VkCommandBufferAllocateInfo cbai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    cbai.commandPool = s.cmd_pool;
    cbai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    cbai.commandBufferCount = 1;
    check(vkAllocateCommandBuffers(dev, &cbai, &s.cmd), "vkAllocateCommandBuffers");
    VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    check(vkCreateFence(dev, &fci, nullptr, &s.fence), "vkCreateFence");
    VkQueryPoolCreateInfo qci{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qci.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qci.queryCount = 2;
    check(vkCreateQueryPool(dev, &qci, nullptr, &s.queries), "vkCreateQueryPool");
}

TrivialPass::~TrivialPass() {
    State& s = *state_;
    VkDevice dev = s.ctx->device();
    vkDeviceWaitIdle(dev);
    vkDestroyQueryPool(dev, s.queries, nullptr);
    vkDestroyFence(dev, s.fence, nullptr);
    vkDestroyCommandPool(dev, s.cmd_pool, nullptr);
    vkDestroyDescriptorPool(dev, s.pool, nullptr);
    vkDestroyPipeline(dev, s.pipeline, nullptr);
    vkDestroyPipelineLayout(dev, s.layout, nullptr);
    vkDestroyDescriptorSetLayout(dev, s.set_layout, nullptr);
    for (int i = 0; i < 4; ++i) {
        vkDestroyImageView(dev, s.views[i], nullptr);
        vkDestroyImage(dev, s.images[i], nullptr);
        vkFreeMemory(dev, s.memory[i], nullptr);
    }
}

double TrivialPass::run_ms() {
    State& s = *state_;
    VkDevice dev = s.ctx->device();
    check(vkResetCommandBuffer(s.cmd, 0), "vkResetCommandBuffer");
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    check(vkBeginCommandBuffer(s.cmd, &begin), "vkBeginCommandBuffer");
    // GENERAL from UNDEFINED the first time (content is irrelevant), then ordered after the last run.
    std::vector<VkImageMemoryBarrier> barriers;
    for (int i = 0; i < 4; ++i) {
        VkImageMemoryBarrier b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
        b.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
        b.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
        b.oldLayout = s.first ? VK_IMAGE_LAYOUT_UNDEFINED : VK_IMAGE_LAYOUT_GENERAL;
        b.newLayout = VK_IMAGE_LAYOUT_GENERAL;
        b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
        b.image = s.images[i];
        b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        barriers.push_back(b);
    }
    s.first = false;
    vkCmdPipelineBarrier(s.cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr, 0,
                         nullptr, 4, barriers.data());
    vkCmdResetQueryPool(s.cmd, s.queries, 0, 2);
    vkCmdWriteTimestamp(s.cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, s.queries, 0);
    vkCmdBindPipeline(s.cmd, VK_PIPELINE_BIND_POINT_COMPUTE, s.pipeline);
    vkCmdBindDescriptorSets(s.cmd, VK_PIPELINE_BIND_POINT_COMPUTE, s.layout, 0, 1, &s.set, 0, nullptr);
    vkCmdDispatch(s.cmd, (s.width + 7) / 8, (s.height + 7) / 8, 1);
    vkCmdWriteTimestamp(s.cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, s.queries, 1);
    check(vkEndCommandBuffer(s.cmd), "vkEndCommandBuffer");
    VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    si.commandBufferCount = 1;
    si.pCommandBuffers = &s.cmd;
    check(vkQueueSubmit(s.ctx->queue(), 1, &si, s.fence), "vkQueueSubmit");
    check(vkWaitForFences(dev, 1, &s.fence, VK_TRUE, UINT64_MAX), "vkWaitForFences");
    check(vkResetFences(dev, 1, &s.fence), "vkResetFences");
    std::uint64_t t[2];
    check(vkGetQueryPoolResults(dev, s.queries, 0, 2, sizeof(t), t, sizeof(std::uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
          "vkGetQueryPoolResults");
    return static_cast<double>(t[1] - t[0]) * s.period_ns * 1e-6;
}

}  // namespace bnr_bench
