// bnr.analyze: the metrics of `bnr analyze` (bnr::analysis::analyze) on arrays, as the JSON text
// that python/bnr/__init__.py turns into a dict.
#include <string>
#include <vector>

#include "bindings.hpp"
#include "bnr/analysis/analyze.hpp"

namespace bnr::python {

namespace {

ImageF colour(const py::handle& a, const std::string& name, int w = 0, int h = 0) {
    return image_from_array(a, "analyze(" + name + "=...)", {1, 3, 4}, w, h);
}

std::string analyze(const py::list& images, const py::handle& reference, const py::object& input, const py::object& normal,
                    const py::object& depth, const py::object& emission, const py::object& reference_m2, double spp,
                    int edge_radius, int emitter_radius) {
    analysis::AnalyzeInputs in;
    in.reference = colour(reference, "reference");
    const int w = in.reference.width, h = in.reference.height;
    for (std::size_t i = 0; i < images.size(); ++i) {
        in.images.push_back(colour(images[i], images.size() == 1 ? "image" : "image[" + std::to_string(i) + "]", w, h));
        in.image_names.push_back(images.size() == 1 ? "image" : "image[" + std::to_string(i) + "]");
    }
    in.reference_name = "reference";
    if (!input.is_none()) {
        in.input = colour(input, "input", w, h);
        in.input_name = "input";
    }
    if (normal.is_none() != depth.is_none())
        throw Error(ErrorCode::InvalidArgument, "analyze(): give normal= and depth= together (the G-buffer regions)");
    if (!normal.is_none()) {
        const ImageF n = image_from_array(normal, "analyze(normal=...)", {3}, w, h);
        const ImageF d = image_from_array(depth, "analyze(depth=...)", {1}, w, h);
        ImageF nd(w, h, 4);
        for (std::size_t i = 0; i < nd.pixel_count(); ++i) {
            for (int c = 0; c < 3; ++c) nd.data[i * 4 + c] = n.data[i * 3 + c];
            nd.data[i * 4 + 3] = d.data[i];
        }
        in.normal_depth = std::move(nd);
        in.gbuffer_name = "G-buffer";
    }
    if (!emission.is_none()) in.emission = colour(emission, "emission", w, h);
    if (!reference_m2.is_none()) in.reference_m2 = image_from_array(reference_m2, "analyze(reference_second_moment=...)", {3}, w, h);
    analysis::AnalyzeOptions options;
    options.edge_radius = edge_radius;
    options.emitter_radius = emitter_radius;
    options.spp = spp;
    py::gil_scoped_release release;
    return analysis::analyze(in, options).json;
}

}  // namespace

void bind_analysis(py::module_& m) {
    m.def("_analyze", &analyze, py::arg("images"), py::arg("reference"), py::arg("input"), py::arg("normal"),
          py::arg("depth"), py::arg("emission"), py::arg("reference_second_moment"), py::arg("spp"),
          py::arg("edge_radius"), py::arg("emitter_radius"));
}

}  // namespace bnr::python
