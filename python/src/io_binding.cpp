// bnr.read_exr / bnr.write_exr: EXR files as dicts of channel name -> 2-D float32 array, through
// the same reader and writer as the CLI (any pixel type read as float; written as FLOAT, ZIP,
// atomically: a temporary file renamed over the destination).
#include <map>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/io/frame.hpp"
#include "bnr/io/layout.hpp"

namespace bnr::python {

namespace {

// The files of a frame read as `bnr reconstruct` reads them: {input name: array} plus what was
// assumed. bnr.read_frame (python/bnr/__init__.py) wraps it.
// A dict of channels as a loaded EXR file: every value a 2-D float32 array of one size.
io::ExrImage exr_from_dict(const py::dict& channels, const std::string& label) {
    if (channels.empty()) throw Error(ErrorCode::InvalidInput, label + ": no channels");
    io::ExrImage exr;
    for (const auto& item : channels) {
        const std::string name = py::str(item.first);
        ImageF im = image_from_array(item.second, label + "['" + name + "']", {1}, exr.width, exr.height);
        if (exr.width == 0) {
            exr.width = im.width;
            exr.height = im.height;
        }
        exr.set(name, std::move(im.data));
    }
    return exr;
}

// inputs, gbuffers: paths (str) or dicts of channels, in that order of roles' precedence.
py::tuple read_frame(const py::list& inputs, const py::list& gbuffers,
                     const std::vector<std::string>& channels, const py::object& spp,
                     const py::object& emission_semantics, bool repair_nonfinite) {
    io::FrameReadOptions options;
    for (const std::string& c : channels) options.overrides.push_back(io::parse_channel_override(c));
    if (!spp.is_none()) options.spp = spp.cast<float>();
    if (!emission_semantics.is_none()) {
        const std::string name = emission_semantics.cast<std::string>();
        EmissionSemantics e{};
        if (name != "auto") {
            if (!parse_name(name, e))
                throw Error(ErrorCode::InvalidArgument, "read_frame(emission_semantics=...): '" + name +
                                                            "' is not one of 'auto', 'exact', 'squared', 'independent'");
            options.emission_semantics = e;
        }
    }
    options.repair_nonfinite = repair_nonfinite;
    // Dicts are converted first (with the GIL), files read after (without it).
    std::vector<io::ExrImage> images(inputs.size() + gbuffers.size());
    std::vector<std::string> labels(images.size()), paths(images.size());
    for (std::size_t i = 0; i < images.size(); ++i) {
        const bool input = i < inputs.size();
        const py::handle item = input ? inputs[i] : gbuffers[i - inputs.size()];
        labels[i] = std::string(input ? "input" : "gbuffer") + "[" + std::to_string(input ? i : i - inputs.size()) + "]";
        if (py::isinstance<py::dict>(item))
            images[i] = exr_from_dict(py::reinterpret_borrow<py::dict>(item), labels[i]);
        else
            paths[i] = item.cast<std::string>();
    }
    io::FrameImages f;
    {
        py::gil_scoped_release release;
        std::vector<io::LayoutFile> files;
        for (std::size_t i = 0; i < images.size(); ++i) {
            if (!paths[i].empty()) images[i] = io::read_exr(paths[i]);
            files.push_back({paths[i].empty() ? labels[i] : paths[i],
                             i < inputs.size() ? io::FileKind::Input : io::FileKind::GBuffer, &images[i]});
        }
        f = io::read_frame(files, options, 0);
    }
    py::dict arrays;
    ImageF depth(f.width, f.height, 1);
    for (std::size_t i = 0; i < depth.pixel_count(); ++i) depth.data[i] = f.normal_depth.data[i * 4 + 3];
    arrays["normal"] = array_from_image(std::move(f.normal_depth), 3);
    arrays["depth"] = array_from_image(std::move(depth), 1);
    const std::pair<const char*, ImageF*> rgb[] = {{"mean", &f.mean},
                                                   {"second_moment", &f.second_moment},
                                                   {"albedo", &f.albedo},
                                                   {"position", &f.position},
                                                   {"emission", &f.emission},
                                                   {"emission_second_moment", &f.emission_second_moment},
                                                   {"converged_emission", &f.converged_emission}};
    for (const auto& [name, image] : rgb)
        if (!image->empty()) arrays[name] = array_from_image(std::move(*image), 3);
    if (!f.spp_image.empty())
        arrays["spp_image"] = array_from_image(std::move(f.spp_image), 1);
    else
        arrays["spp"] = f.spp;
    py::list messages;
    for (const io::FrameMessage& msg : f.messages)
        messages.append(py::make_tuple(msg.kind == io::FrameMessage::Kind::Warning ? "warning" : "info", msg.text));
    py::dict info;
    info["width"] = f.width;
    info["height"] = f.height;
    info["channels"] = f.channels_description;
    info["emission"] = f.emission_summary;
    info["emission_semantics"] = f.emission_separate ? py::cast(f.emission_semantics) : py::none();
    info["emission_semantics_reason"] = f.semantics_summary;
    info["messages"] = messages;
    return py::make_tuple(arrays, info);
}

}  // namespace

void bind_io(py::module_& m) {
    m.def("_read_frame", &read_frame, py::arg("inputs"), py::arg("gbuffers"), py::arg("channels"), py::arg("spp"),
          py::arg("emission_semantics"), py::arg("repair_nonfinite"));
    m.def(
        "read_exr",
        [](const std::string& path) {
            io::ExrImage exr;
            {
                py::gil_scoped_release release;
                exr = io::read_exr(path);
            }
            py::dict out;
            for (auto& [name, plane] : exr.channels) {
                ImageF im(exr.width, exr.height, 1);
                im.data = std::move(plane);
                out[py::str(name)] = array_from_image(std::move(im), 1);
            }
            return out;
        },
        py::arg("path"),
        "Reads the first part of an EXR file: {channel name: (H, W) float32 array}. Raises bnr.Error "
        "(IoError) for a missing, truncated or corrupt file.");
    m.def(
        "write_exr",
        [](const std::string& path, const py::dict& channels) {
            if (channels.empty()) throw Error(ErrorCode::InvalidArgument, "write_exr(" + path + "): no channels given");
            io::ExrImage exr;
            for (const auto& item : channels) {
                const std::string name = py::str(item.first);
                const std::string arg = "write_exr(channels['" + name + "'])";
                ImageF im = image_from_array(item.second, arg, {1}, exr.width, exr.height);
                if (exr.width == 0) {
                    exr.width = im.width;
                    exr.height = im.height;
                }
                exr.set(name, std::move(im.data));
            }
            py::gil_scoped_release release;
            io::write_exr(path, exr);
        },
        py::arg("path"), py::arg("channels"),
        "Writes {channel name: (H, W) float32 array} as a FLOAT, ZIP-compressed EXR, atomically (a "
        "temporary file in the same folder renamed over the destination).");
}

}  // namespace bnr::python
