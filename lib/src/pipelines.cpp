#include "pipelines.hpp"

#include <cmath>
#include <cstddef>
#include <string>

#include "bnr/context.hpp"
#include "device_functions.hpp"

// SPIR-V compiled from shaders/ at build time (glslangValidator --vn).
#include "spirv/atrous.h"
#include "spirv/emission_balance.h"
#include "spirv/fallback.h"
#include "spirv/gate_tiles.h"
#include "spirv/local_variance.h"
#include "spirv/risk.h"
#include "spirv/prepare.h"
#include "spirv/remap.h"

namespace bnr {

namespace {

VkShaderModule create_module(const Context& ctx, const std::uint32_t* code, std::size_t bytes, const char* what) {
    VkShaderModuleCreateInfo smci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    smci.codeSize = bytes;
    smci.pCode = code;
    VkShaderModule module = VK_NULL_HANDLE;
    check_vk(ctx.functions().vkCreateShaderModule(ctx.device(), &smci, nullptr, &module), what);
    return module;
}

const char* pass_name(Pass pass) {
    switch (pass) {
        case Pass::Prepare: return "prepare";
        case Pass::Atrous: return "a-trous";
        case Pass::Risk: return "risk";
        case Pass::Remap: return "remap";
        case Pass::EmissionBalance: return "emission balance";
        case Pass::Fallback: return "fallback";
        case Pass::LocalVariance: return "local variance";
        case Pass::GateTiles: return "gate tiles";
    }
    return "?";
}

}  // namespace

Pipelines create_pipelines(const Context& ctx) {
    const DeviceFunctions& fn = ctx.functions();
    Pipelines p;
    try {
        VkDescriptorSetLayoutBinding bindings[kBindingCount] = {};
        for (std::uint32_t i = 0; i < kBindingCount; ++i) {
            bindings[i].binding = i;
            bindings[i].descriptorType = binding_type(i);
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

        p.modules[static_cast<int>(Pass::Prepare)] =
            create_module(ctx, bnr_spirv_prepare, sizeof(bnr_spirv_prepare), "creating the prepare shader");
        p.modules[static_cast<int>(Pass::Atrous)] =
            create_module(ctx, bnr_spirv_atrous, sizeof(bnr_spirv_atrous), "creating the a-trous shader");
        p.modules[static_cast<int>(Pass::Risk)] = create_module(ctx, bnr_spirv_risk, sizeof(bnr_spirv_risk), "creating the risk shader");
        p.modules[static_cast<int>(Pass::Remap)] =
            create_module(ctx, bnr_spirv_remap, sizeof(bnr_spirv_remap), "creating the remap shader");
        p.modules[static_cast<int>(Pass::EmissionBalance)] = create_module(
            ctx, bnr_spirv_emission_balance, sizeof(bnr_spirv_emission_balance), "creating the emission balance shader");
        p.modules[static_cast<int>(Pass::Fallback)] =
            create_module(ctx, bnr_spirv_fallback, sizeof(bnr_spirv_fallback), "creating the fallback shader");
        p.modules[static_cast<int>(Pass::LocalVariance)] = create_module(
            ctx, bnr_spirv_local_variance, sizeof(bnr_spirv_local_variance), "creating the local variance shader");
        p.modules[static_cast<int>(Pass::GateTiles)] =
            create_module(ctx, bnr_spirv_gate_tiles, sizeof(bnr_spirv_gate_tiles), "creating the gate tiles shader");
    } catch (...) {
        destroy_pipelines(ctx, p);
        throw;
    }
    return p;
}

void destroy_pipelines(const Context& ctx, Pipelines& p) {
    const DeviceFunctions& fn = ctx.functions();
    for (auto& [key, pl] : p.specialized)
        if (pl) fn.vkDestroyPipeline(ctx.device(), pl, nullptr);
    for (VkShaderModule m : p.modules)
        if (m) fn.vkDestroyShaderModule(ctx.device(), m, nullptr);
    if (p.layout) fn.vkDestroyPipelineLayout(ctx.device(), p.layout, nullptr);
    if (p.set_layout) fn.vkDestroyDescriptorSetLayout(ctx.device(), p.set_layout, nullptr);
    p = Pipelines{};
}

VkPipeline pipeline_for(const Context& ctx, Pipelines& p, Pass pass, std::int32_t flags, float normal_power, std::int32_t stage) {
    // Only the levels read the power, and only a power of two folds into squarings: any other value
    // (-1) is read from the push constants, so that a slider dragged through the values does not
    // build a pipeline for each.
    const bool folds = normal_power >= 1.0f && normal_power <= 4096.0f && std::floor(normal_power) == normal_power &&
                       (static_cast<int>(normal_power) & (static_cast<int>(normal_power) - 1)) == 0;
    normal_power = pass != Pass::Atrous ? 0.0f : folds ? normal_power : -1.0f;
    if (pass != Pass::Fallback && pass != Pass::EmissionBalance && pass != Pass::Remap) stage = -1;
    // Flags only some passes read do not make new pipelines of the others.
    if (pass != Pass::Remap && pass != Pass::Fallback) flags &= ~(kFlagWriteMean | kFlagWriteVariance | kFlagWriteDebug);
    if (pass != Pass::Remap) flags &= ~(kFlagChannelsShared | kFlagChannelsDecorrelated);
    if (pass != Pass::Remap && pass != Pass::Prepare) flags &= ~(kFlagFrameEmission | kFlagConvergedEmission);
    if (pass != Pass::Remap && pass != Pass::Prepare) flags &= ~kFlagNoiseMatch;
    if (pass != Pass::Atrous) flags &= ~kFlagTileGating;
    if (pass == Pass::GateTiles) flags = 0;  // reads no flag
    const auto key = std::make_tuple(static_cast<int>(pass), flags, normal_power, stage);
    auto it = p.specialized.find(key);
    if (it != p.specialized.end()) return it->second;
    struct Constants {
        std::int32_t flags;
        float normal_power;
        std::int32_t stage;
    } constants{flags, normal_power, stage};
    const VkSpecializationMapEntry entries[3] = {{0, offsetof(Constants, flags), sizeof(std::int32_t)},
                                                 {1, offsetof(Constants, normal_power), sizeof(float)},
                                                 {2, offsetof(Constants, stage), sizeof(std::int32_t)}};
    VkSpecializationInfo spec{3, entries, sizeof(Constants), &constants};
    VkComputePipelineCreateInfo cpci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    cpci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    cpci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    cpci.stage.module = p.modules[static_cast<int>(pass)];
    cpci.stage.pName = "main";
    cpci.stage.pSpecializationInfo = &spec;
    cpci.layout = p.layout;
    VkPipeline pipeline = VK_NULL_HANDLE;
    const std::string what = std::string("creating the ") + pass_name(pass) + " pipeline";
    check_vk(ctx.functions().vkCreateComputePipelines(ctx.device(), VK_NULL_HANDLE, 1, &cpci, nullptr, &pipeline), what.c_str());
    p.specialized.emplace(key, pipeline);
    return pipeline;
}

}  // namespace bnr
