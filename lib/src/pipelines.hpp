#pragma once
// The compute pipelines (prepare, a-trous level, remap, emission balance) with their embedded SPIR-V, one
// descriptor set layout shared by all of them, and the push constants of shaders/bnr_bindings.glsl.
#include <cstdint>

#include <vulkan/vulkan.h>

namespace bnr {

class Context;

// Must match the binding numbers in shaders/*.comp.
enum Binding : std::uint32_t {
    kMeanIn = 0,
    kSecondMomentIn = 1,
    kNormalDepthIn = 2,
    kAlbedoIn = 3,
    kSppIn = 4,
    kGuide = 5,
    kAux = 6,
    kLevelAIn = 7,
    kLevelBIn = 8,
    kLevelAOut = 9,
    kLevelBOut = 10,
    kMask = 11,
    kColorOut = 12,
    kMeanOut = 13,
    kVarianceOut = 14,
    kPositionIn = 15,
    kPositionGuide = 16,
    kEmissionIn = 17,
    kEmissionSecondMomentIn = 18,
    kConvergedEmissionIn = 19,
    kHostMeanIn = 20,
    kLevelCIn = 21,
    kLevelCOut = 22,
    kBalanceIn = 23,
    kBalanceOut = 24,
    kBindingCount = 25,
};

// Must match `Params` in shaders/bnr_bindings.glsl, member for member.
struct PushParams {
    std::int32_t width, height, level, step_px;
    float spp, sigma0, sigma_exponent, spp_lower_bound;
    float normal_power, depth_sigma, albedo_sigma, color_sigma;
    std::int32_t use_spp_image, use_albedo, channel_mode, variance_correction;
    std::int32_t mask_width, mask_height, mask_channels, mask_offset_x;
    std::int32_t mask_offset_y, write_debug, use_position;
    float plane_sigma;
    std::int32_t emission_inputs;  // bit 0: frame emission + its second moment, bit 1: converged emission
    std::int32_t marginal;         // BNR_MARGINAL_* of shaders/bnr_math.h
    std::int32_t use_host_mean;    // the host's mean replaces the filtered one in the remap
    float firefly_ratio;           // Settings::firefly_ratio
    std::int32_t variance_within;  // Settings::variance_estimate == WithinPixel
    std::int32_t use_squared_means;  // the levels filter the third image (matched or within)
    std::int32_t emission_balance;   // the remap adds back the balanced emission
    std::int32_t balance_stage;      // BNR_BALANCE_* of shaders/bnr_math.h (emission_balance.comp)
};
// 128 bytes: the most push constant space Vulkan guarantees.
static_assert(sizeof(PushParams) == 128, "PushParams must match the GLSL push constant block");

struct Pipelines {
    VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
    VkPipelineLayout layout = VK_NULL_HANDLE;
    VkPipeline prepare = VK_NULL_HANDLE;
    VkPipeline atrous = VK_NULL_HANDLE;
    VkPipeline remap = VK_NULL_HANDLE;
    VkPipeline emission_balance = VK_NULL_HANDLE;
};

Pipelines create_pipelines(const Context& ctx);
void destroy_pipelines(const Context& ctx, Pipelines& p);

}  // namespace bnr
