#include "tracer.hpp"

#include <array>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "bnr/mask.hpp"
#include "spirv/pt_trace.h"

namespace bnr::pt {
namespace {

// The shader's push constants (pt_trace.comp, `Params`).
struct PushConstants {
    std::int32_t width, height, frame;
    std::uint32_t seed;
    std::int32_t sampler_kind, max_depth, object_count, use_medium;
    float sigma_t, medium_albedo;
    std::int32_t mask_width, mask_height, mask_channels;
    float tan_half_fov, cam_z, environment;
    std::int32_t use_nee, emission_only, pad2, pad3;
    float medium_min[4];
    float medium_max[4];
};
static_assert(sizeof(PushConstants) == 112, "push constant layout");

// Bindings: the accumulators at 0..5 and 8, the scene and the mask as storage buffers at 6 and 7.
constexpr std::uint32_t kImageBindings[Tracer::kImageCount] = {0, 1, 2, 3, 4, 5, 8};
constexpr std::uint32_t kObjectsBinding = 6, kMaskBinding = 7, kBindingCount = 9;

}  // namespace

Sampler parse_sampler(const std::string& name) {
    if (name == "white") return Sampler::White;
    if (name == "bnds") return Sampler::Bnds;
    throw std::runtime_error("unknown sampler '" + name + "' (white, bnds)");
}

const char* sampler_name(Sampler sampler) { return sampler == Sampler::Bnds ? "bnds" : "white"; }

Tracer::Tracer(const DeviceRef& device, const TracerConfig& config, VkImageUsageFlags extra_usage)
    : device_(device), config_(config), scene_(make_scene(config.scene)) {
    if (config.width == 0 || config.height == 0) throw std::runtime_error("tracer: zero image size");
    if (config.max_depth < 1) throw std::runtime_error("tracer: max_depth must be at least 1");
    const VkDevice dev = device_.device;
    try {
        for (auto& img : images_) img = make_storage_image(device_, config.width, config.height, extra_usage);
        const VkDeviceSize object_bytes = sizeof(SceneObject) * scene_.objects.size();
        objects_ = make_host_buffer(device_, object_bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
        std::memcpy(objects_.mapped, scene_.objects.data(), object_bytes);
        const bnr::Mask& mask = bnr::Mask::builtin();
        mask_ = make_host_buffer(device_, sizeof(float) * mask.values().size(), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
        std::memcpy(mask_.mapped, mask.values().data(), sizeof(float) * mask.values().size());

        std::array<VkDescriptorSetLayoutBinding, kBindingCount> bindings{};
        for (std::uint32_t i = 0; i < kBindingCount; ++i) {
            bindings[i].binding = i;
            bindings[i].descriptorType = i == kObjectsBinding || i == kMaskBinding ? VK_DESCRIPTOR_TYPE_STORAGE_BUFFER
                                                                                   : VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
            bindings[i].descriptorCount = 1;
            bindings[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
        }
        VkDescriptorSetLayoutCreateInfo dslci{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
        dslci.bindingCount = kBindingCount;
        dslci.pBindings = bindings.data();
        check(vkCreateDescriptorSetLayout(dev, &dslci, nullptr, &set_layout_), "vkCreateDescriptorSetLayout");
        VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(PushConstants)};
        VkPipelineLayoutCreateInfo plci{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
        plci.setLayoutCount = 1;
        plci.pSetLayouts = &set_layout_;
        plci.pushConstantRangeCount = 1;
        plci.pPushConstantRanges = &range;
        check(vkCreatePipelineLayout(dev, &plci, nullptr, &pipeline_layout_), "vkCreatePipelineLayout");
        VkShaderModuleCreateInfo smci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
        smci.codeSize = sizeof(bnr_spirv_pt_trace);
        smci.pCode = bnr_spirv_pt_trace;
        VkShaderModule module;
        check(vkCreateShaderModule(dev, &smci, nullptr, &module), "vkCreateShaderModule");
        VkComputePipelineCreateInfo cpci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
        cpci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
        cpci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
        cpci.stage.module = module;
        cpci.stage.pName = "main";
        cpci.layout = pipeline_layout_;
        const VkResult r = vkCreateComputePipelines(dev, VK_NULL_HANDLE, 1, &cpci, nullptr, &pipeline_);
        vkDestroyShaderModule(dev, module, nullptr);
        check(r, "vkCreateComputePipelines");

        const VkDescriptorPoolSize pool_sizes[2] = {{VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, kImageCount},
                                                    {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 2}};
        VkDescriptorPoolCreateInfo dpci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
        dpci.maxSets = 1;
        dpci.poolSizeCount = 2;
        dpci.pPoolSizes = pool_sizes;
        check(vkCreateDescriptorPool(dev, &dpci, nullptr, &pool_), "vkCreateDescriptorPool");
        VkDescriptorSetAllocateInfo dsai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
        dsai.descriptorPool = pool_;
        dsai.descriptorSetCount = 1;
        dsai.pSetLayouts = &set_layout_;
        check(vkAllocateDescriptorSets(dev, &dsai, &set_), "vkAllocateDescriptorSets");
        std::array<VkDescriptorImageInfo, kImageCount> image_infos{};
        const VkDescriptorBufferInfo object_info{objects_.buffer, 0, VK_WHOLE_SIZE}, mask_info{mask_.buffer, 0, VK_WHOLE_SIZE};
        std::array<VkWriteDescriptorSet, kBindingCount> writes{};
        for (std::uint32_t i = 0; i < kBindingCount; ++i) {
            writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
            writes[i].dstSet = set_;
            writes[i].dstBinding = i;
            writes[i].descriptorCount = 1;
            writes[i].descriptorType = bindings[i].descriptorType;
        }
        for (int k = 0; k < kImageCount; ++k) {
            image_infos[k] = {VK_NULL_HANDLE, images_[k].view, VK_IMAGE_LAYOUT_GENERAL};
            writes[kImageBindings[k]].pImageInfo = &image_infos[k];
        }
        writes[kObjectsBinding].pBufferInfo = &object_info;
        writes[kMaskBinding].pBufferInfo = &mask_info;
        vkUpdateDescriptorSets(dev, kBindingCount, writes.data(), 0, nullptr);
    } catch (...) {
        release();
        throw;
    }
}

Tracer::~Tracer() { release(); }

void Tracer::release() {
    const VkDevice dev = device_.device;
    if (pool_) vkDestroyDescriptorPool(dev, pool_, nullptr);
    if (pipeline_) vkDestroyPipeline(dev, pipeline_, nullptr);
    if (pipeline_layout_) vkDestroyPipelineLayout(dev, pipeline_layout_, nullptr);
    if (set_layout_) vkDestroyDescriptorSetLayout(dev, set_layout_, nullptr);
    pool_ = VK_NULL_HANDLE;
    pipeline_ = VK_NULL_HANDLE;
    pipeline_layout_ = VK_NULL_HANDLE;
    set_layout_ = VK_NULL_HANDLE;
    destroy(device_, objects_);
    destroy(device_, mask_);
    for (auto& img : images_) destroy(device_, img);
}

void Tracer::reset() { frames_ = 0; }

void Tracer::record_frame(VkCommandBuffer cmd) {
    // Before the trace: every earlier use of the accumulators (this tracer's writes, bnr's and the
    // host's reads, copies) has finished, and the previous frame's writes are visible. On frame 0
    // the old contents are discarded (UNDEFINED): the shader overwrites every pixel.
    std::array<VkImageMemoryBarrier, kImageCount> barriers{};
    for (int i = 0; i < kImageCount; ++i) {
        VkImageMemoryBarrier& b = barriers[i];
        b = {VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
        b.srcAccessMask = initialised_ ? VK_ACCESS_SHADER_WRITE_BIT : 0;
        b.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
        b.oldLayout = frames_ == 0 ? VK_IMAGE_LAYOUT_UNDEFINED : VK_IMAGE_LAYOUT_GENERAL;
        b.newLayout = VK_IMAGE_LAYOUT_GENERAL;
        b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
        b.image = images_[i].image;
        b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    }
    vkCmdPipelineBarrier(cmd, initialised_ ? VK_PIPELINE_STAGE_ALL_COMMANDS_BIT : VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT,
                         VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr, 0, nullptr, kImageCount, barriers.data());

    const bnr::Mask& mask = bnr::Mask::builtin();
    PushConstants pc{};
    pc.width = static_cast<std::int32_t>(config_.width);
    pc.height = static_cast<std::int32_t>(config_.height);
    pc.frame = frames_;
    pc.seed = config_.seed;
    pc.sampler_kind = config_.sampler == Sampler::Bnds ? 1 : 0;
    pc.max_depth = config_.max_depth;
    pc.object_count = static_cast<std::int32_t>(scene_.objects.size());
    pc.use_medium = scene_.medium ? 1 : 0;
    pc.sigma_t = scene_.sigma_t;
    pc.medium_albedo = scene_.medium_albedo;
    pc.mask_width = mask.width();
    pc.mask_height = mask.height();
    pc.mask_channels = mask.channels();
    pc.tan_half_fov = std::tan(0.5f * scene_.fov_degrees * 3.14159265f / 180.0f);
    pc.cam_z = scene_.camera_z;
    pc.environment = scene_.environment;
    pc.use_nee = config_.nee ? 1 : 0;
    pc.emission_only = config_.emission_only ? 1 : 0;
    for (int c = 0; c < 3; ++c) {
        pc.medium_min[c] = scene_.medium_min[c];
        pc.medium_max[c] = scene_.medium_max[c];
    }
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_layout_, 0, 1, &set_, 0, nullptr);
    vkCmdPushConstants(cmd, pipeline_layout_, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(pc), &pc);
    vkCmdDispatch(cmd, (config_.width + 7) / 8, (config_.height + 7) / 8, 1);
    ++frames_;
    initialised_ = true;
}

void Tracer::record_visibility(VkCommandBuffer cmd, VkPipelineStageFlags stage, VkAccessFlags access) const {
    std::array<VkImageMemoryBarrier, kImageCount> barriers{};
    for (int i = 0; i < kImageCount; ++i) {
        VkImageMemoryBarrier& b = barriers[i];
        b = {VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
        b.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
        b.dstAccessMask = access;
        b.oldLayout = b.newLayout = VK_IMAGE_LAYOUT_GENERAL;
        b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
        b.image = images_[i].image;
        b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    }
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, stage, 0, 0, nullptr, 0, nullptr, kImageCount,
                         barriers.data());
}

bnr::Inputs Tracer::bnr_inputs() const {
    const VkFormat f32 = VK_FORMAT_R32G32B32A32_SFLOAT;
    auto ref = [&](ImageId id) { return bnr::ImageRef{images_[id].image, images_[id].view, f32, VK_IMAGE_LAYOUT_GENERAL}; };
    bnr::Inputs in;
    in.mean = ref(kMean);
    in.second_moment = ref(kSecondMoment);
    in.normal_depth = ref(kNormalDepth);
    in.albedo = ref(kAlbedo);
    in.position = ref(kPosition);
    in.spp = static_cast<float>(frames_);
    in.final_layout = VK_IMAGE_LAYOUT_GENERAL;
    return in;
}

}  // namespace bnr::pt
