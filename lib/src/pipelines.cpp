#include "pipelines.hpp"

#include "bnr/context.hpp"
#include "device_functions.hpp"

// SPIR-V compiled from shaders/ at build time (glslangValidator --vn).
#include "spirv/atrous.h"
#include "spirv/emission_balance.h"
#include "spirv/risk.h"
#include "spirv/prepare.h"
#include "spirv/remap.h"

namespace bnr {

namespace {

VkPipeline create_compute(const Context& ctx, VkPipelineLayout layout, const std::uint32_t* code, std::size_t bytes,
                          const char* what) {
    const DeviceFunctions& fn = ctx.functions();
    VkShaderModuleCreateInfo smci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    smci.codeSize = bytes;
    smci.pCode = code;
    VkShaderModule module = VK_NULL_HANDLE;
    check_vk(fn.vkCreateShaderModule(ctx.device(), &smci, nullptr, &module), what);
    VkComputePipelineCreateInfo cpci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    cpci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    cpci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    cpci.stage.module = module;
    cpci.stage.pName = "main";
    cpci.layout = layout;
    VkPipeline pipeline = VK_NULL_HANDLE;
    VkResult r = fn.vkCreateComputePipelines(ctx.device(), VK_NULL_HANDLE, 1, &cpci, nullptr, &pipeline);
    fn.vkDestroyShaderModule(ctx.device(), module, nullptr);
    check_vk(r, what);
    return pipeline;
}

}  // namespace

Pipelines create_pipelines(const Context& ctx) {
    const DeviceFunctions& fn = ctx.functions();
    Pipelines p;
    try {
        VkDescriptorSetLayoutBinding bindings[kBindingCount] = {};
        for (std::uint32_t i = 0; i < kBindingCount; ++i) {
            bindings[i].binding = i;
            bindings[i].descriptorType = i == kMask ? VK_DESCRIPTOR_TYPE_STORAGE_BUFFER : VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
            bindings[i].descriptorCount = 1;
            bindings[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
        }
        VkDescriptorSetLayoutCreateInfo dslci{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
        dslci.bindingCount = kBindingCount;
        dslci.pBindings = bindings;
        check_vk(fn.vkCreateDescriptorSetLayout(ctx.device(), &dslci, nullptr, &p.set_layout), "vkCreateDescriptorSetLayout");

        VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(PushParams)};
        VkPipelineLayoutCreateInfo plci{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
        plci.setLayoutCount = 1;
        plci.pSetLayouts = &p.set_layout;
        plci.pushConstantRangeCount = 1;
        plci.pPushConstantRanges = &range;
        check_vk(fn.vkCreatePipelineLayout(ctx.device(), &plci, nullptr, &p.layout), "vkCreatePipelineLayout");

        p.prepare = create_compute(ctx, p.layout, bnr_spirv_prepare, sizeof(bnr_spirv_prepare), "creating the prepare pipeline");
        p.atrous = create_compute(ctx, p.layout, bnr_spirv_atrous, sizeof(bnr_spirv_atrous), "creating the a-trous pipeline");
        p.remap = create_compute(ctx, p.layout, bnr_spirv_remap, sizeof(bnr_spirv_remap), "creating the remap pipeline");
        p.emission_balance = create_compute(ctx, p.layout, bnr_spirv_emission_balance, sizeof(bnr_spirv_emission_balance),
                                            "creating the emission balance pipeline");
        p.risk = create_compute(ctx, p.layout, bnr_spirv_risk, sizeof(bnr_spirv_risk), "creating the risk pipeline");
    } catch (...) {
        destroy_pipelines(ctx, p);
        throw;
    }
    return p;
}

void destroy_pipelines(const Context& ctx, Pipelines& p) {
    const DeviceFunctions& fn = ctx.functions();
    for (VkPipeline pl : {p.prepare, p.atrous, p.remap, p.emission_balance, p.risk})
        if (pl) fn.vkDestroyPipeline(ctx.device(), pl, nullptr);
    if (p.layout) fn.vkDestroyPipelineLayout(ctx.device(), p.layout, nullptr);
    if (p.set_layout) fn.vkDestroyDescriptorSetLayout(ctx.device(), p.set_layout, nullptr);
    p = Pipelines{};
}

}  // namespace bnr
