// bnr.Context, bnr.Reconstructor (its run() on numpy arrays, the GIL released while the device
// works) and the blue-noise masks.
#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "bnr/context.hpp"
#include "bnr/mask.hpp"
#include "bnr/reconstructor.hpp"

namespace bnr::python {

namespace {

// A Context plus the validation messages it has seen (with validation on).
struct PyContext {
    std::shared_ptr<Context> ctx;
    std::shared_ptr<std::mutex> mutex = std::make_shared<std::mutex>();
    std::shared_ptr<std::vector<std::string>> messages = std::make_shared<std::vector<std::string>>();
};

PyContext make_context(const std::optional<std::string>& device, bool validation) {
    PyContext c;
    ContextOptions options;
    options.device = device.value_or("");
    options.validation = validation;
    if (validation) {
        auto mutex = c.mutex;
        auto messages = c.messages;
        options.on_validation_message = [mutex, messages](const std::string& msg) {
            std::lock_guard<std::mutex> lock(*mutex);
            messages->push_back(msg);
        };
    }
    c.ctx = Context::create(options);
    return c;
}

Mask mask_from(const py::object& mask) {
    if (mask.is_none()) return Mask::builtin();
    ImageF image = image_from_array(py::module_::import("numpy").attr("asarray")(mask), "mask", {1, 2, 3, 4});
    return Mask::from_image(image);
}

struct PyReconstructor {
    PyContext context;
    std::unique_ptr<Reconstructor> rec;
    double last_run_ms = 0.0;  // the library's Reconstructor::run alone, in the last _run
};

// One input of run() as a view of a C-contiguous float32 array (copied only when the given one is
// not), the array kept alive in `keep`; an empty view when absent. Checked here, naming the
// argument; the library checks again.
ImageView input_view(const py::dict& in, const char* name, std::initializer_list<int> channels, int w, int h,
                     py::list& keep) {
    if (!in.contains(name) || in[name].is_none()) return {};
    const std::string argument = std::string("run(") + name + "=...)";
    py::array array = checked_array(in[name], argument, channels, w, h);
    keep.append(array);
    const int c = array.ndim() == 3 ? static_cast<int>(array.shape(2)) : 1;
    return ImageView(static_cast<const float*>(array.data()), w, h, c);
}

py::tuple run(PyReconstructor& self, const py::dict& in, const py::object& spp, const Settings& settings,
              bool debug_layers) {
    const int w = static_cast<int>(self.rec->width()), h = static_cast<int>(self.rec->height());
    py::list keep;
    HostFrame f;
    f.mean = input_view(in, "mean", {3, 4}, w, h, keep);
    f.second_moment = input_view(in, "second_moment", {3, 4}, w, h, keep);
    if (!f.mean) throw Error(ErrorCode::InvalidInput, "run(mean=...): required");
    if (!f.second_moment) throw Error(ErrorCode::InvalidInput, "run(second_moment=...): required");
    f.normal = input_view(in, "normal", {3}, w, h, keep);
    f.depth = input_view(in, "depth", {1}, w, h, keep);
    if (!f.normal) throw Error(ErrorCode::InvalidInput, "run(normal=...): required, (H, W, 3) shading normals");
    if (!f.depth) throw Error(ErrorCode::InvalidInput, "run(depth=...): required, (H, W) linear depth");
    f.albedo = input_view(in, "albedo", {3, 4}, w, h, keep);
    f.position = input_view(in, "position", {3, 4}, w, h, keep);
    f.spp_image = input_view(in, "spp_image", {1}, w, h, keep);
    f.emission = input_view(in, "emission", {3, 4}, w, h, keep);
    f.emission_second_moment = input_view(in, "emission_second_moment", {3, 4}, w, h, keep);
    f.converged_emission = input_view(in, "converged_emission", {3, 4}, w, h, keep);
    f.host_mean = input_view(in, "host_mean", {3, 4}, w, h, keep);
    if (spp.is_none()) {
        if (!f.spp_image) throw Error(ErrorCode::InvalidInput, "run(): give spp= (the frame's sample count) or spp_image=");
        f.spp = 0.0f;
    } else {
        if (f.spp_image) throw Error(ErrorCode::InvalidInput, "run(): give spp= or spp_image=, not both");
        f.spp = spp.cast<float>();
    }

    HostOutputs wanted = HostOutputs::color_only();
    wanted.mean = wanted.variance = true;
    wanted.debug = debug_layers;
    HostResult r;
    {
        py::gil_scoped_release release;
        const auto t0 = std::chrono::steady_clock::now();
        r = self.rec->run(f, settings, wanted);
        self.last_run_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
    py::object debug = py::none();
    if (debug_layers) debug = array_from_image(std::move(r.debug), 4);
    py::array variance = array_from_image(std::move(r.variance), 4);
    py::array kappa = channel_view(variance, 3);
    return py::make_tuple(array_from_image(std::move(r.color), 3), array_from_image(std::move(r.mean), 3),
                          variance[py::make_tuple(py::ellipsis(), py::slice(0, 3, 1))], kappa, debug);
}

}  // namespace

void bind_reconstruction(py::module_& m) {
    py::class_<PyContext>(m, "Context", R"doc(
The Vulkan device bnr runs on (its own instance and device).

    bnr.Context()                  # BNR_DEVICE if set, else the first GPU, else lavapipe
    bnr.Context("llvmpipe")        # a case-insensitive substring of the device's name
    bnr.Context(validation=True)   # the Khronos validation layer on; messages in .validation_messages

Create one and reuse it for every Reconstructor: creating a device is the slow part.
)doc")
        .def(py::init(&make_context), py::arg("device") = py::none(), py::arg("validation") = false)
        .def_property_readonly("device_name", [](const PyContext& c) { return c.ctx->device_name(); })
        .def_property_readonly("validation_messages", [](const PyContext& c) {
            std::lock_guard<std::mutex> lock(*c.mutex);
            return *c.messages;
        });

    py::class_<PyReconstructor>(m, "_Reconstructor")
        .def(py::init([](const PyContext& ctx, int width, int height, const py::object& mask) {
                 if (width < 1 || height < 1 || width > 65536 || height > 65536)
                     throw Error(ErrorCode::InvalidArgument, "Reconstructor: width and height must be in [1, 65536], got " +
                                                                 std::to_string(width) + " x " + std::to_string(height));
                 PyReconstructor r;
                 r.context = ctx;
                 const Mask mk = mask_from(mask);
                 r.rec = std::make_unique<Reconstructor>(ctx.ctx, static_cast<std::uint32_t>(width),
                                                          static_cast<std::uint32_t>(height), mk);
                 return r;
             }),
             py::arg("context"), py::arg("width"), py::arg("height"), py::arg("mask") = py::none())
        .def_property_readonly("width", [](const PyReconstructor& r) { return r.rec->width(); })
        .def_property_readonly("height", [](const PyReconstructor& r) { return r.rec->height(); })
        .def_property_readonly("_last_run_ms", [](const PyReconstructor& r) { return r.last_run_ms; })
        .def_property(
            "wait_timeout",
            [](const PyReconstructor& r) { return std::chrono::duration<double>(r.rec->wait_timeout()).count(); },
            [](PyReconstructor& r, double seconds) {
                if (!(seconds >= 1e-6 && seconds <= 1e9))
                    throw Error(ErrorCode::InvalidArgument, "Reconstructor.wait_timeout: seconds in [1e-6, 1e9], got " +
                                                                std::to_string(seconds));
                r.rec->set_wait_timeout(std::chrono::nanoseconds(static_cast<std::int64_t>(seconds * 1e9)));
            })
        .def("_run", &run, py::arg("inputs"), py::arg("spp"), py::arg("settings"),
             py::arg("debug_layers"));

    m.def(
        "generate_mask",
        [](int size, int channels, std::uint64_t seed, double energy_sigma) {
            MaskSpec spec;
            spec.size = size;
            spec.channels = channels;
            spec.seed = seed;
            spec.energy_sigma = energy_sigma;
            Mask mask;
            {
                py::gil_scoped_release release;
                mask = Mask::generate(spec);
            }
            return array_from_image(mask.to_image(), channels);
        },
        py::arg("size") = 128, py::arg("channels") = 4, py::arg("seed") = 1, py::arg("energy_sigma") = 1.9,
        R"doc(
A blue-noise mask from bnr's void-and-cluster generator: a (size, size, channels) float32 array of
exact ranks (r + 1/2)/n per channel, tileable. The same arguments give the same mask everywhere;
the defaults give the built-in mask. Pass it as Reconstructor(..., mask=...).
)doc");
    m.def("builtin_mask", [] { return array_from_image(Mask::builtin().to_image(), Mask::builtin().channels()); },
          "The built-in 128 x 128 x 4 mask as an array.");
}

}  // namespace bnr::python
