#pragma once
// The CPU reference: the same passes as the shaders, function for function (prepare,
// atrous_level, remap), in double precision, using the same math header (shaders/bnr_math.h).
// It is slow and exists to check the GPU passes.
#include "bnr/mask.hpp"
#include "bnr/reconstructor.hpp"
#include "bnr/settings.hpp"

namespace bnr::reference {

// Same inputs, outputs and errors as Reconstructor::run.
HostResult reconstruct(const HostFrame& frame, const Settings& settings, const Mask& mask = Mask::builtin());

}  // namespace bnr::reference
