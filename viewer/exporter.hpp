// Export: the canvas (what the view shows, without the UI) as PNG and the reconstruction as EXR.
// Files are written atomically (temporary file + rename, by bnr_io) and never over an input.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bnr/image.hpp"

namespace bnr::viewer {

// A free name "<dir>/<stem>.<ext>", "<dir>/<stem>_1.<ext>", ... that is none of `inputs`.
std::string unique_output_path(const std::string& dir, const std::string& stem, const std::string& ext,
                               const std::vector<std::string>& inputs);

// Throws bnr::Error(InvalidArgument) if `path` names one of `inputs`.
void refuse_input(const std::string& path, const std::vector<std::string>& inputs);

// RGBA8 or BGRA8 pixels (4 bytes each, row-major) as an RGB PNG.
void write_rgba8_png(const std::string& path, std::uint32_t width, std::uint32_t height, const void* pixels, bool bgra);

// The reconstruction (R,G,B) and, when given, bnr's debug outputs as E.R/G/B and Var.R/G/B.
void write_reconstruction_exr(const std::string& path, const bnr::ImageF& ours, const bnr::ImageF* mean = nullptr,
                              const bnr::ImageF* variance = nullptr);

}  // namespace bnr::viewer
