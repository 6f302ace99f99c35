#pragma once
// Level reuse (Reconstructor::set_level_reuse): what decides whether a record() may take its first
// a-trous levels from the previous record() instead of running them again. A level's result
// depends on sigma only through its taps, and every level but the last of the cascade is a full
// B3 level whatever sigma is beyond it: with the inputs and every other parameter of the cascade
// unchanged, the levels that are full for both kernels are the same, bit for bit.
#include "pipelines.hpp"

namespace bnr {

// The leading a-trous levels that are full B3 levels for a kernel of variance sigma2 (px^2), with
// a margin of 1e-4 (relative) so that the shaders' float taps are surely full as well.
int surely_full_levels(double sigma2);

// The push constants with everything cleared that the cascade (prepare, the levels and their
// risk passes) does not read for the levels it shares: sigma0 and the sigma exponent (they reach
// the levels only through their taps, checked by surely_full_levels), the level and stage fields,
// and the settings and flags of the passes after the cascade (remap, noise balance, fallback,
// energy limit, local variance, the outputs written).
PushParams cascade_key(const PushParams& p);
bool same_cascade(const PushParams& a, const PushParams& b);  // of two cascade_key()s

}  // namespace bnr
