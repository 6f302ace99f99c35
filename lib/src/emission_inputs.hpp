#pragma once
// Which of the optional emission inputs are given decides what bnr does with them (shared by the
// GPU path and the CPU reference): the frame's emission and its second moment come as a pair and
// switch the separation on; a converged emission image only replaces what is added back.
namespace bnr {

// Which emission inputs are given (the GPU path turns them into pipeline flags).
inline constexpr int kEmissionOfFrame = 1;
inline constexpr int kEmissionConverged = 2;

// The bits for the images given; throws bnr::Error(InvalidArgument) naming the missing image for an
// incomplete combination. `owner` is "Inputs" or "HostFrame".
int emission_inputs(bool emission, bool emission_second_moment, bool converged_emission, const char* owner);

}  // namespace bnr
