// bnr._bnr: the compiled part of the bnr Python package (python/bnr/__init__.py wraps it).
#include <cstring>

#include <pybind11/eval.h>

#include "bindings.hpp"

namespace bnr::python {

namespace {

PyObject* g_error_type = nullptr;  // bnr.Error, created in bind_errors

// The ErrorCode's C++ name, bnr.Error.code.
const char* code_name(ErrorCode code) {
    switch (code) {
        case ErrorCode::InvalidArgument: return "InvalidArgument";
        case ErrorCode::InvalidInput: return "InvalidInput";
        case ErrorCode::Unsupported: return "Unsupported";
        case ErrorCode::DeviceNotFound: return "DeviceNotFound";
        case ErrorCode::VulkanError: return "VulkanError";
        case ErrorCode::IoError: return "IoError";
        case ErrorCode::OutOfMemory: return "OutOfMemory";
    }
    return "Unknown";
}

}  // namespace

void bind_errors(py::module_& m) {
    // bnr.Error(RuntimeError) with .code: the library's ErrorCode name ("InvalidInput", ...).
    py::object builtins = py::module_::import("builtins");
    py::dict ns;
    ns["__doc__"] = "Every failure of bnr: .code is the library's error code (InvalidArgument, InvalidInput, "
                    "Unsupported, DeviceNotFound, VulkanError, IoError, OutOfMemory), str(e) the message naming the problem.";
    ns["__module__"] = "bnr";
    py::exec(R"(
def __init__(self, message, code="InvalidArgument"):
    RuntimeError.__init__(self, message)
    self.code = code
)",
             py::globals(), ns);
    py::object error = builtins.attr("type")("Error", py::make_tuple(builtins.attr("RuntimeError")), ns);
    m.attr("Error") = error;
    g_error_type = error.ptr();
    Py_INCREF(g_error_type);
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const Error& e) {
            py::object inst = py::reinterpret_borrow<py::object>(g_error_type)(e.what(), code_name(e.code()));
            PyErr_SetObject(g_error_type, inst.ptr());
        }
    });
}

py::array checked_array(const py::handle& object, const std::string& argument, std::initializer_list<int> channels,
                        int width, int height) {
    auto fail = [&](const std::string& what) { throw Error(ErrorCode::InvalidInput, argument + ": " + what); };
    if (!py::isinstance<py::array>(object)) fail("expected a numpy array (or anything numpy.asarray accepts)");
    py::array array = py::reinterpret_borrow<py::array>(object);
    if (!array.dtype().is(py::dtype::of<float>()))
        fail("dtype " + std::string(py::str(array.dtype())) + ", expected float32 (convert with .astype(numpy.float32))");
    const py::ssize_t rank = array.ndim();
    if (rank != 2 && rank != 3) fail("shape with " + std::to_string(rank) + " dimensions, expected (H, W) or (H, W, C)");
    const int h = static_cast<int>(array.shape(0)), w = static_cast<int>(array.shape(1));
    const int c = rank == 3 ? static_cast<int>(array.shape(2)) : 1;
    bool channels_ok = false;
    std::string allowed;
    for (int k : channels) {
        channels_ok = channels_ok || k == c;
        allowed += (allowed.empty() ? "" : " or ") + std::to_string(k);
    }
    if (!channels_ok) fail(std::to_string(c) + " channels, expected " + allowed);
    if (w <= 0 || h <= 0) fail("empty image (shape " + std::to_string(h) + " x " + std::to_string(w) + ")");
    if ((width > 0 && w != width) || (height > 0 && h != height))
        fail("size " + std::to_string(w) + " x " + std::to_string(h) + " (W x H) does not match the reconstructor's " +
             std::to_string(width) + " x " + std::to_string(height));
    auto packed = py::array_t<float, py::array::c_style>::ensure(array);  // copies only when not C-contiguous
    if (!packed) fail("could not read the array as C-contiguous float32");
    return packed;
}

ImageF image_from_array(const py::handle& object, const std::string& argument, std::initializer_list<int> channels,
                        int width, int height) {
    const py::array packed = checked_array(object, argument, channels, width, height);
    const int h = static_cast<int>(packed.shape(0)), w = static_cast<int>(packed.shape(1));
    const int c = packed.ndim() == 3 ? static_cast<int>(packed.shape(2)) : 1;
    ImageF image(w, h, c);
    std::memcpy(image.data.data(), packed.data(), image.data.size() * sizeof(float));
    return image;
}

py::array channel_view(const py::array& array, int c) {
    return array[py::make_tuple(py::ellipsis(), c)];
}

py::array array_from_image(ImageF&& image, int channels) {
    auto* owned = new ImageF(std::move(image));
    py::capsule free_when_done(owned, [](void* p) { delete static_cast<ImageF*>(p); });
    const py::ssize_t h = owned->height, w = owned->width, c = owned->channels, f = sizeof(float);
    if (channels == 1)
        return py::array(py::dtype::of<float>(), {h, w}, {w * c * f, c * f}, owned->data.data(), free_when_done);
    return py::array(py::dtype::of<float>(), {h, w, static_cast<py::ssize_t>(channels)}, {w * c * f, c * f, f},
                     owned->data.data(), free_when_done);
}

}  // namespace bnr::python

PYBIND11_MODULE(_bnr, m) {
    m.doc() = "bnr's compiled core; use the bnr package (import bnr).";
    bnr::python::bind_errors(m);
    bnr::python::bind_settings(m);
    bnr::python::bind_reconstruction(m);
    bnr::python::bind_io(m);
    bnr::python::bind_analysis(m);
}
