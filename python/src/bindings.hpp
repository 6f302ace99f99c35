#pragma once
// The pieces of the bnr Python module (bnr._bnr), one binding function per concept.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>

#include "bnr/error.hpp"
#include "bnr/image.hpp"
#include "bnr/settings.hpp"

namespace bnr::python {

namespace py = pybind11;

void bind_errors(py::module_& m);
void bind_settings(py::module_& m);
void bind_reconstruction(py::module_& m);  // Context, Reconstructor, masks
void bind_io(py::module_& m);              // EXR files, read_frame
void bind_analysis(py::module_& m);        // analyze

// An input array as a host image: float32, shape (H, W) or (H, W, C) with C in `channels` (a
// C-contiguous copy is made where the array is not). Raises bnr.Error(InvalidInput) naming
// `argument` for another dtype, rank, channel count or size (width/height > 0: must match).
ImageF image_from_array(const py::handle& array, const std::string& argument, std::initializer_list<int> channels,
                        int width = 0, int height = 0);

// The same checks, returning the C-contiguous float32 array itself (a copy only where the given
// one is not C-contiguous) instead of copying it into an image.
py::array checked_array(const py::handle& array, const std::string& argument, std::initializer_list<int> channels,
                        int width = 0, int height = 0);

// Channel `c` of an (H, W, C) array as an (H, W) view sharing its memory.
py::array channel_view(const py::array& array, int c);

// A host image as an array of shape (H, W, channels) (or (H, W) for 1), a view of `image`'s first
// `channels` channels that owns it (no copy).
py::array array_from_image(ImageF&& image, int channels);

}  // namespace bnr::python
