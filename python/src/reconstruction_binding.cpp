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

// The named inputs of run(), converted and checked here (the library checks them again).
struct FrameArrays {
    ImageF mean, second_moment, normal_depth, albedo, position, spp_image, emission, emission_m2, converged, host_mean;
};

ImageF optional_image(const py::dict& in, const char* name, std::initializer_list<int> channels, int w, int h) {
    if (!in.contains(name) || in[name].is_none()) return {};
    return image_from_array(in[name], std::string("run(") + name + "=...)", channels, w, h);
}

py::tuple run(PyReconstructor& self, const py::dict& in, const py::object& spp,
              const Settings& settings, bool debug_layers) {
    const int w = static_cast<int>(self.rec->width()), h = static_cast<int>(self.rec->height());
    FrameArrays a;
    a.mean = optional_image(in, "mean", {3, 4}, w, h);
    a.second_moment = optional_image(in, "second_moment", {3, 4}, w, h);
    if (a.mean.empty()) throw Error(ErrorCode::InvalidInput, "run(mean=...): required");
    if (a.second_moment.empty()) throw Error(ErrorCode::InvalidInput, "run(second_moment=...): required");
    const ImageF normal = optional_image(in, "normal", {3}, w, h);
    const ImageF depth = optional_image(in, "depth", {1}, w, h);
    if (normal.empty()) throw Error(ErrorCode::InvalidInput, "run(normal=...): required, (H, W, 3) shading normals");
    if (depth.empty()) throw Error(ErrorCode::InvalidInput, "run(depth=...): required, (H, W) linear depth");
    a.normal_depth = ImageF(w, h, 4);
    for (std::size_t i = 0; i < a.normal_depth.pixel_count(); ++i) {
        for (int c = 0; c < 3; ++c) a.normal_depth.data[i * 4 + c] = normal.data[i * 3 + c];
        a.normal_depth.data[i * 4 + 3] = depth.data[i];
    }
    a.albedo = optional_image(in, "albedo", {3, 4}, w, h);
    a.position = optional_image(in, "position", {3, 4}, w, h);
    a.spp_image = optional_image(in, "spp_image", {1}, w, h);
    a.emission = optional_image(in, "emission", {3, 4}, w, h);
    a.emission_m2 = optional_image(in, "emission_second_moment", {3, 4}, w, h);
    a.converged = optional_image(in, "converged_emission", {3, 4}, w, h);
    a.host_mean = optional_image(in, "host_mean", {3, 4}, w, h);

    HostFrame f;
    f.mean = &a.mean;
    f.second_moment = &a.second_moment;
    f.normal_depth = &a.normal_depth;
    auto ptr = [](const ImageF& i) { return i.empty() ? nullptr : &i; };
    f.albedo = ptr(a.albedo);
    f.position = ptr(a.position);
    f.spp_image = ptr(a.spp_image);
    f.emission = ptr(a.emission);
    f.emission_second_moment = ptr(a.emission_m2);
    f.converged_emission = ptr(a.converged);
    f.host_mean = ptr(a.host_mean);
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
    ImageF kappa(w, h, 1);
    for (std::size_t i = 0; i < kappa.pixel_count(); ++i) kappa.data[i] = r.variance.data[i * 4 + 3];
    return py::make_tuple(array_from_image(std::move(r.color), 3), array_from_image(std::move(r.mean), 3),
                          array_from_image(std::move(r.variance), 3), array_from_image(std::move(kappa), 1), debug);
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
