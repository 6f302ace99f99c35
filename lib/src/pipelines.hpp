#pragma once
// The compute pipelines (prepare, a-trous level, risk, gate tiles, remap, emission balance, fallback) with their embedded SPIR-V, one
// descriptor set layout shared by all of them, and the push constants of shaders/bnr_bindings.glsl.
#include <cstdint>
#include <map>
#include <tuple>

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
    kOrigin = 25,      // the pixel's own luminance and variance (prepare), for the risk
    kRiskPixel = 26,   // per pixel after each level: squared bias estimate, variance, self weight
    kAllowance = 27,   // per pixel: how much it takes part in the next level (risk.comp)
    kDebugOut = 28,    // Outputs::debug
    kRemapValue = 29,     // the remap's marginal value per pixel (the noise balance's base)
    kRemapExpected = 30,  // its expected value (the filtered mean it was drawn around)
                          // (29 and 30 are then the fallback's scratch images, fallback.comp)
    kFallbackBase = 31,   // the Monte Carlo input with the emission added back, and the gain density
    kGateTiles = 32,      // storage buffer: the tiles each gated run recomputes (shaders/gate_tiles.glsl)
    kNoiseMatchResidual = 33,  // the noise match's block grid (remap.comp): per block sum (y - f)^2 per channel
    kNoiseMatchExpected = 34,  // ... sum v (1 - 3 kappa)
    kNoiseMatchGain = 35,      // ... the window's ratio, which the remap reads
    kBindingCount = 36,
};

// Must match `Params` in shaders/bnr_bindings.glsl, member for member.
struct PushParams {
    std::int32_t width, height, level, step_px;
    float spp, sigma0, sigma_exponent, spp_lower_bound;
    float normal_power, depth_sigma, albedo_sigma, color_sigma;
    std::int32_t flags;  // kFlag* below
    std::int32_t mask_width, mask_height, mask_channels, mask_offset_x, mask_offset_y;
    float plane_sigma;
    std::int32_t marginal;            // BNR_MARGINAL_* of shaders/bnr_math.h
    float firefly_ratio;              // Settings::firefly_ratio
    std::int32_t balance_stage;       // BNR_BALANCE_* of shaders/bnr_math.h (emission_balance.comp)
    std::int32_t emission_semantics;  // BNR_EMISSION_* of shaders/bnr_math.h
    float risk_tolerance;             // Settings::risk_tolerance
    std::int32_t fallback_stage;      // BNR_FALLBACK_* of shaders/bnr_math.h (fallback.comp)
    std::int32_t fallback_radius;     // Settings::fallback_window / 2 (0: off)
    float energy_tolerance;           // Settings::energy_tolerance (0: the energy limit does not run)
    float local_variance_ratio;       // Settings::local_variance_ratio (0: the local variance does not run)
    float fallback_confidence;        // Settings::fallback_confidence
};

// Bits of PushParams::flags (FLAG_* in shaders/bnr_bindings.glsl).
enum PushFlag : std::int32_t {
    kFlagSppImage = 1,
    kFlagAlbedo = 2,
    kFlagVarianceCorrection = 4,
    kFlagPosition = 8,
    kFlagHostMean = 16,
    kFlagVarianceWithin = 32,
    kFlagSquaredMeans = 64,
    kFlagEmissionBalance = 128,
    kFlagRisk = 256,
    kFlagTrial = 512,
    kFlagNoiseBalance = 1024,
    kFlagFallback = 2048,
    kFlagLocalVariance = 4096,
    kFlagColorWeight = 8192,
    kFlagFirefly = 16384,
    kFlagChannelsShared = 32768,
    kFlagChannelsDecorrelated = 65536,
    kFlagFrameEmission = 131072,
    kFlagConvergedEmission = 262144,
    kFlagWriteMean = 524288,
    kFlagWriteVariance = 1048576,
    kFlagWriteDebug = 2097152,
    kFlagFireflyAlways = 4194304,
    kFlagBiasCorrection = 8388608,
    kFlagTileGating = 16777216,
    kFlagNoiseMatch = 33554432,
};
// At most 128 bytes: the most push constant space Vulkan guarantees.
static_assert(sizeof(PushParams) <= 128, "PushParams must fit the push constant space every device has");

enum class Pass { Prepare, Atrous, Risk, Remap, EmissionBalance, Fallback, LocalVariance, GateTiles };
constexpr int kPassKinds = 8;

// The descriptor type of each binding: the mask and the gate tiles are storage buffers, the rest
// storage images.
constexpr VkDescriptorType binding_type(std::uint32_t binding) {
    return binding == kMask || binding == kGateTiles ? VK_DESCRIPTOR_TYPE_STORAGE_BUFFER : VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
}
constexpr std::uint32_t kBufferBindings = 2;

struct Pipelines {
    VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
    VkPipelineLayout layout = VK_NULL_HANDLE;
    VkShaderModule modules[kPassKinds] = {};
    // Built at first use, one per pass and specialization (flags, normal power, stage).
    std::map<std::tuple<int, std::int32_t, float, std::int32_t>, VkPipeline> specialized;
};

// The layouts and shader modules; pipelines are made by pipeline_for.
Pipelines create_pipelines(const Context& ctx);
void destroy_pipelines(const Context& ctx, Pipelines& p);
// The pipeline of `pass` specialized for these flags (PushParams::flags), normal power (only the
// a-trous pass reads it) and stage (PushParams::fallback_stage or balance_stage, for the passes of
// several stages; -1 for the others), built the first time it is asked for (throws bnr::Error if
// that fails).
VkPipeline pipeline_for(const Context& ctx, Pipelines& p, Pass pass, std::int32_t flags, float normal_power, std::int32_t stage);

}  // namespace bnr
