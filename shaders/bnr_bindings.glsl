// Descriptor bindings and push constants shared by every pass (one descriptor set layout for all).
// Binding numbers must match lib/src/pipelines.cpp (enum Binding).
#ifndef BNR_BINDINGS_GLSL
#define BNR_BINDINGS_GLSL

layout(local_size_x = 32, local_size_y = 8, local_size_z = 1) in;

layout(push_constant) uniform Params {
    int width;
    int height;
    int level;
    int step_px;
    float spp;              // the frame's N (without a per-pixel N image)
    float sigma0;
    float sigma_exponent;
    float spp_lower_bound;  // with a per-pixel N image: N used for pixels below it
    float normal_power;
    float depth_sigma;
    float albedo_sigma;
    float color_sigma;
    int flags;              // FLAG_* below
    int mask_width;
    int mask_height;
    int mask_channels;
    int mask_offset_x;
    int mask_offset_y;
    float plane_sigma;
    int marginal;           // BNR_MARGINAL_* of bnr_math.h
    float firefly_ratio;    // > 0: isolate fireflies (see bnr_math.h, is_firefly)
    int balance_stage;      // emission_balance.comp: BNR_BALANCE_* of bnr_math.h
    int emission_semantics; // BNR_EMISSION_* of bnr_math.h
    float risk_tolerance;   // Settings::risk_tolerance
    int fallback_stage;     // fallback.comp: BNR_FALLBACK_* of bnr_math.h
    int fallback_radius;    // Settings::fallback_window / 2 (0: no fallback)
    float energy_tolerance; // Settings::energy_tolerance, 0 where the energy limit does not run
    float local_variance_ratio; // Settings::local_variance_ratio, 0 where the local variance does not run
    float fallback_confidence; // Settings::fallback_confidence (the block is 128 bytes, the guaranteed push-constant size)
} params;

const int FLAG_SPP_IMAGE = 1;            // a per-pixel N image is given
const int FLAG_ALBEDO = 2;               // an albedo image is given
const int FLAG_VARIANCE_CORRECTION = 4;  // Settings::residual_variance_correction
const int FLAG_POSITION = 8;             // a world-space position image: plane term instead of depth fit
const int FLAG_HOST_MEAN = 16;           // the host's mean replaces the filtered one in the remap
const int FLAG_VARIANCE_WITHIN = 32;     // within-pixel variance where N >= 2, else pooled (bnr_math.h)
const int FLAG_SQUARED_MEANS = 64;       // the levels filter image C (matched channels or within variance)
const int FLAG_EMISSION_BALANCE = 128;   // the remap adds back the balanced emission (emission_balance.comp)
const int FLAG_RISK = 256;               // scale selection by risk: levels are gated and write risk entries
const int FLAG_TRIAL = 512;              // this level pass is the trial run of its level (risk.comp)
const int FLAG_NOISE_BALANCE = 1024;     // the remap writes its values for the noise balance; emission_balance.comp balances them
const int FLAG_LOCAL_VARIANCE = 4096;    // local_variance.comp ran: the remap caps its variance (bnr_math.h)
const int FLAG_FALLBACK = 2048;          // prepare and remap write the fallback's base (the input as rendered); fallback.comp blends
const int FLAG_COLOR_WEIGHT = 8192;      // the levels weigh by luminance (params.color_sigma > 0)
const int FLAG_FIREFLY = 16384;          // prepare isolates fireflies (params.firefly_ratio > 0)
const int FLAG_CHANNELS_SHARED = 32768;        // one mask value for R, G, B (neither channel flag: matched,
const int FLAG_CHANNELS_DECORRELATED = 65536;  // the correlation from the filter); mask channels 0, 1, 2
const int FLAG_FRAME_EMISSION = 131072;        // the frame's emission and its second moment are given
const int FLAG_CONVERGED_EMISSION = 262144;    // a converged emission is given
const int FLAG_WRITE_MEAN = 524288;            // the remap writes the mean image (Outputs::mean)
const int FLAG_WRITE_VARIANCE = 1048576;       // ... the variance image
const int FLAG_WRITE_DEBUG = 2097152;          // ... the debug layers (the fallback its share into them)
const int FLAG_FIREFLY_ALWAYS = 4194304;       // the firefly test at every N, not only where N < 2 (FireflyScope)
const int FLAG_BIAS_CORRECTION = 8388608;      // the remap leaves out the estimated squared bias (Settings::residual_bias_correction)
const int FLAG_TILE_GATING = 16777216;         // the trial run writes the level's result, the gated run recomputes the listed tiles only (gate_tiles.glsl)
const int FLAG_NOISE_MATCH = 33554432;         // the remap scales its variance by the noise match's gain (Settings::noise_match_blocks)

// Specialization constants (lib/src/pipelines.cpp, pipeline_for): every pipeline is built for one
// combination of the flags (the same value as params.flags) and, where it is a power of two, of the
// normal term's power, so that a disabled term costs nothing and max(0, n.n')^128 is seven
// multiplications, not a pow. Any other power is -1 here and read from params.normal_power.
layout(constant_id = 0) const int SPEC_FLAGS = 0;
layout(constant_id = 1) const float SPEC_NORMAL_POWER = -1.0;
// The stage of a pass with several (fallback.comp, emission_balance.comp), -1: read from the push
// constants. One pipeline per stage: llvmpipe runs a stage's code under an empty mask rather than
// jumping past it, so a cheap stage of a large shader paid for the others (the energy limit's
// scale took 138 ms at 1080p in the fallback shader, a pass of its kind 12 ms on its own).
layout(constant_id = 2) const int SPEC_STAGE = -1;

int stage_or(int runtime_stage) {
    return SPEC_STAGE >= 0 ? SPEC_STAGE : runtime_stage;
}

float normal_power() {
    return SPEC_NORMAL_POWER >= 0.0 ? SPEC_NORMAL_POWER : params.normal_power;
}

bool has(int flag) {
    return (SPEC_FLAGS & flag) != 0;
}

// Pixel states kept in the alpha of the second-moment ping-pong images.
const float STATE_VALID = 1.0;       // a pixel with finite samples: it contributes to neighbours
const float STATE_FILLED = 0.25;     // a hole filled from neighbours: it contributes to nobody
const float STATE_HOLE = 0.0;        // a hole not (yet) filled
const float STATE_ISOLATED = 0.75;   // a firefly: it keeps its own value, gives and takes nothing

bool inside(ivec2 p) {
    return p.x >= 0 && p.y >= 0 && p.x < params.width && p.y < params.height;
}

#endif
