// Reading a reference image (the converged render) from an EXR: its colour channels found by the
// CLI's layout rules (R,G,B, Mitsuba names, ...), as a 3-channel image.
#pragma once

#include <string>

#include "bnr/image.hpp"

namespace bnr::viewer {

// Throws bnr::Error naming the file for a missing/corrupt file or missing colour channels, and for
// non-finite values.
bnr::ImageF read_reference_exr(const std::string& path);

}  // namespace bnr::viewer
