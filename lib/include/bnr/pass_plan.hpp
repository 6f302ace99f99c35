#pragma once
// What to dispatch for one frame, as a plain computation (no GPU needed): tests inspect it, and
// the reconstructor and the CPU reference both follow it.
#include "bnr/settings.hpp"

namespace bnr {

struct PassPlan {
    double max_kernel_variance = 0.0;  // sigma^2 (px^2) of the widest kernel in the frame
    int levels = 0;                    // a-trous levels that kernel needs (0: identity)
    int dispatched_levels = 1;         // levels actually dispatched: at least 1, to fill holes
};

// `smallest_spp`: the frame's N, or the lower bound of a per-pixel N image.
PassPlan plan_passes(const Settings& settings, double smallest_spp);

}  // namespace bnr
