#include "level_reuse.hpp"

#include <cstring>

#include "bnr_math.h"

namespace bnr {

int surely_full_levels(double sigma2) {
    if (math::kernel_is_identity(sigma2)) return 0;
    int levels = 0;
    // Level l is full where (sigma^2 - cascade_variance(l)) / 4^l >= 1, i.e. sigma^2 >= cascade_variance(l + 1).
    while (levels < 16 && sigma2 >= math::cascade_variance(levels + 1) * (1.0 + 1e-4)) levels += 1;
    return levels;
}

PushParams cascade_key(const PushParams& p) {
    PushParams k;
    std::memset(&k, 0, sizeof k);  // the padding too: keys are compared byte for byte
    k.width = p.width;
    k.height = p.height;
    k.spp = p.spp;
    k.spp_lower_bound = p.spp_lower_bound;
    k.normal_power = p.normal_power;
    k.depth_sigma = p.depth_sigma;
    k.albedo_sigma = p.albedo_sigma;
    k.color_sigma = p.color_sigma;
    constexpr std::int32_t after_cascade = kFlagTrial | kFlagNoiseBalance | kFlagFallback | kFlagLocalVariance |
                                           kFlagChannelsShared | kFlagChannelsDecorrelated | kFlagWriteMean |
                                           kFlagWriteVariance | kFlagWriteDebug | kFlagBiasCorrection | kFlagTileGating;
    k.flags = p.flags & ~after_cascade;
    k.plane_sigma = p.plane_sigma;
    // The ratio matters only where prepare runs the firefly test (at a uniform N >= 2 with the
    // default scope it does not, and a change of the ratio keeps the levels).
    k.firefly_ratio = (p.flags & kFlagFirefly) != 0 ? p.firefly_ratio : 0.0f;
    k.emission_semantics = p.emission_semantics;
    k.risk_tolerance = p.risk_tolerance;
    return k;
}

bool same_cascade(const PushParams& a, const PushParams& b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace bnr
