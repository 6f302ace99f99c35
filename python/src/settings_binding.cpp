// bnr.Settings and bnr.Edges: every member of bnr::Settings / bnr::EdgeSettings as a keyword argument
// and an attribute; the enums accept their members or the names the CLI uses ("power", "risk", ...).
#include <charconv>
#include <sstream>
#include <string>
#include <vector>

#include "bindings.hpp"

namespace bnr::python {

namespace {

// An enum member from the enum itself or from its CLI name; anything else is a TypeError or a
// ValueError naming the member and the accepted names.
template <typename E>
E enum_from(const py::object& value, const char* member, const std::vector<E>& all) {
    if (py::isinstance<py::str>(value)) {
        const std::string text = value.cast<std::string>();
        E out{};
        if (parse_name(text, out)) return out;
        std::string names;
        for (E e : all) names += std::string(names.empty() ? "" : ", ") + "'" + name_of(e) + "'";
        throw py::value_error("Settings." + std::string(member) + ": unknown name '" + text + "' (one of " + names + ")");
    }
    try {
        return value.cast<E>();
    } catch (const py::cast_error&) {
        throw py::type_error("Settings." + std::string(member) + ": expected a bnr enum member or its name, got " +
                             std::string(py::str(py::type::of(value).attr("__name__"))));
    }
}

template <typename E>
void def_enum_member(py::class_<Settings>& cls, const char* name, E Settings::*member, std::vector<E> all,
                     const char* doc) {
    cls.def_property(
        name, [member](const Settings& s) { return s.*member; },
        [member, name, all](Settings& s, const py::object& v) { s.*member = enum_from<E>(v, name, all); }, doc);
}

// Applies keyword arguments to an object of a bound class, refusing names it does not have.
void apply_kwargs(py::object& obj, const py::kwargs& kwargs, const std::vector<std::string>& members, const char* cls) {
    for (const auto& item : kwargs) {
        const std::string key = py::str(item.first);
        bool known = false;
        for (const std::string& m : members) known = known || m == key;
        if (!known) {
            std::string list;
            for (const std::string& m : members) list += (list.empty() ? "" : ", ") + m;
            throw py::type_error(std::string(cls) + "() got an unexpected keyword argument '" + key + "' (members: " + list +
                                 ")");
        }
        py::setattr(obj, key.c_str(), item.second);
    }
}

const std::vector<std::string> kEdgeMembers = {"normal_power", "depth_sigma", "plane_sigma", "albedo_sigma", "color_sigma"};
const std::vector<std::string> kSettingsMembers = {
    "sigma0",          "sigma_exponent",         "edges",          "channel_mode",         "variance_estimate",
    "residual_variance_correction", "residual_bias_correction", "mask_offset_x", "mask_offset_y", "marginal",          "firefly_ratio",
    "firefly_scope", "emission_balance_levels", "noise_balance_levels", "emission_semantics", "scale_selection", "risk_tolerance",
    "fallback_window", "fallback_confidence", "energy_tolerance", "local_variance_ratio", "noise_match_blocks"};

std::string repr_of(const py::object& obj, const char* cls, const std::vector<std::string>& members) {
    std::ostringstream out;
    out << cls << "(";
    for (std::size_t i = 0; i < members.size(); ++i) {
        py::object v = obj.attr(members[i].c_str());
        out << (i ? ", " : "") << members[i] << "=";
        if (py::hasattr(v, "__members__"))  // a bound enum
            out << std::string(py::str(py::type::of(v).attr("__name__"))) << "." << std::string(py::str(v.attr("name")));
        else if (py::isinstance<py::float_>(v)) {
            char text[32];  // the shortest text that reads back as the same float32
            const auto r = std::to_chars(text, text + sizeof(text), v.cast<float>());
            out << std::string(text, r.ptr);
        } else
            out << std::string(py::repr(v));
    }
    out << ")";
    return out.str();
}

}  // namespace

void bind_settings(py::module_& m) {
    // Enums: members as in C++ (a Settings member also takes the CLI's name, e.g. "power").
    py::enum_<ChannelMode>(m, "ChannelMode", "How the colour channels draw from the mask (docs/api.md#settings).")
        .value("Shared", ChannelMode::Shared)
        .value("Decorrelated", ChannelMode::Decorrelated)
        .value("Matched", ChannelMode::Matched);
    py::enum_<VarianceEstimate>(m, "VarianceEstimate", "How the integrand's variance is estimated.")
        .value("Pooled", VarianceEstimate::Pooled)
        .value("WithinPixel", VarianceEstimate::WithinPixel);
    py::enum_<Marginal>(m, "Marginal", "The distribution the remap sends a mask value through.")
        .value("Uniform", Marginal::Uniform)
        .value("Power", Marginal::Power)
        .value("Lognormal", Marginal::Lognormal);
    py::enum_<EmissionSemantics>(m, "EmissionSemantics", "What the emission inputs mean (docs/api.md#what-the-emission-inputs-mean).")
        .value("Exact", EmissionSemantics::Exact)
        .value("SquaredOnly", EmissionSemantics::SquaredOnly)
        .value("Independent", EmissionSemantics::Independent);
    py::enum_<FireflyScope>(m, "FireflyScope", "Which pixels the firefly test applies to.")
        .value("SingleSample", FireflyScope::SingleSample)
        .value("Always", FireflyScope::Always);
    py::enum_<ScaleSelection>(m, "ScaleSelection", "How wide each pixel's kernel gets.")
        .value("Fixed", ScaleSelection::Fixed)
        .value("Risk", ScaleSelection::Risk);
    py::class_<EdgeSettings> edges(m, "Edges", R"doc(
Edge-stopping terms of the edge-avoiding weight (bnr::EdgeSettings); 0 switches a term off.

    bnr.Edges(normal_power=128, depth_sigma=1e-3, plane_sigma=2e-4, albedo_sigma=0.1, color_sigma=0)
)doc");
    edges
        .def(py::init([](const py::kwargs& kwargs) {
                 py::object obj = py::cast(EdgeSettings{});
                 apply_kwargs(obj, kwargs, kEdgeMembers, "Edges");
                 return obj.cast<EdgeSettings>();
             }),
             "Edges(**members): the defaults with the given members changed.")
        .def_readwrite("normal_power", &EdgeSettings::normal_power, "w_n = max(0, n_p . n_q)^normal_power")
        .def_readwrite("depth_sigma", &EdgeSettings::depth_sigma, "without positions: the depth term's scale")
        .def_readwrite("plane_sigma", &EdgeSettings::plane_sigma, "with positions: the plane term's scale")
        .def_readwrite("albedo_sigma", &EdgeSettings::albedo_sigma, "the albedo term's scale (when albedo is given)")
        .def_readwrite("color_sigma", &EdgeSettings::color_sigma, "the noise-normalised luminance term (0: off)")
        .def("__repr__", [](const py::object& self) { return repr_of(self, "Edges", kEdgeMembers); })
        .def("__eq__", [](const EdgeSettings& a, const EdgeSettings& b) {
            return a.normal_power == b.normal_power && a.depth_sigma == b.depth_sigma && a.plane_sigma == b.plane_sigma &&
                   a.albedo_sigma == b.albedo_sigma && a.color_sigma == b.color_sigma;
        });

    py::class_<Settings> s(m, "Settings", R"doc(
What the reconstruction does: every member of bnr::Settings (docs/api.md#settings), as keyword
arguments with the library's defaults. Enum members take the enum or its CLI name:

    bnr.Settings(sigma0=8, edges=bnr.Edges(plane_sigma=3e-4), marginal="lognormal")
    bnr.Settings.poster()       # the poster's method as stated

validate() raises bnr.Error naming the first bad member (run() validates too).
)doc");
    s.def(py::init([](const py::kwargs& kwargs) {
              py::object obj = py::cast(Settings{});
              apply_kwargs(obj, kwargs, kSettingsMembers, "Settings");
              return obj.cast<Settings>();
          }),
          "Settings(**members): the defaults with the given members changed.")
        .def_static("poster", &Settings::poster, "The poster's method as stated (Liu & Han 2020): no later changes.")
        .def("validate", &Settings::validate, "Raises bnr.Error(InvalidArgument) naming the first bad member.")
        .def_readwrite("sigma0", &Settings::sigma0, "kernel width: sigma = sigma0 / N^sigma_exponent px")
        .def_readwrite("sigma_exponent", &Settings::sigma_exponent)
        .def_readwrite("edges", &Settings::edges, "bnr.Edges: the edge-stopping terms")
        .def_readwrite("residual_variance_correction", &Settings::residual_variance_correction)
        .def_readwrite("residual_bias_correction", &Settings::residual_bias_correction,
                       "with scale selection by risk: the remap leaves out the estimated squared bias too")
        .def_readwrite("mask_offset_x", &Settings::mask_offset_x)
        .def_readwrite("mask_offset_y", &Settings::mask_offset_y)
        .def_readwrite("firefly_ratio", &Settings::firefly_ratio)
        .def_readwrite("emission_balance_levels", &Settings::emission_balance_levels)
        .def_readwrite("noise_balance_levels", &Settings::noise_balance_levels)
        .def_readwrite("risk_tolerance", &Settings::risk_tolerance)
        .def_readwrite("fallback_window", &Settings::fallback_window, "the perceptual fallback's window (0: off)")
        .def_readwrite("fallback_confidence", &Settings::fallback_confidence,
                       "the fallback keeps bnr's output where the gain exceeds the loss by this many standard errors")
        .def_readwrite("energy_tolerance", &Settings::energy_tolerance,
                       "the output's mean luminance stays within this fraction of the input's (0: off)")
        .def_readwrite("local_variance_ratio", &Settings::local_variance_ratio,
                       "where the kernel's variance and the 5x5 window's differ by more than this factor, the window's (0: off)")
        .def_readwrite("noise_match_blocks", &Settings::noise_match_blocks,
                       "the noise match's window in 4x4 blocks (odd; 0: off): the remap variance follows the input's realised noise");
    def_enum_member<ChannelMode>(s, "channel_mode", &Settings::channel_mode,
                                 {ChannelMode::Shared, ChannelMode::Decorrelated, ChannelMode::Matched}, "bnr.ChannelMode");
    def_enum_member<VarianceEstimate>(s, "variance_estimate", &Settings::variance_estimate,
                                      {VarianceEstimate::Pooled, VarianceEstimate::WithinPixel}, "bnr.VarianceEstimate");
    def_enum_member<Marginal>(s, "marginal", &Settings::marginal, {Marginal::Uniform, Marginal::Power, Marginal::Lognormal},
                              "bnr.Marginal");
    def_enum_member<EmissionSemantics>(
        s, "emission_semantics", &Settings::emission_semantics,
        {EmissionSemantics::Exact, EmissionSemantics::SquaredOnly, EmissionSemantics::Independent},
        "bnr.EmissionSemantics (read_frame() picks it from the files, as the CLI does)");
    def_enum_member<FireflyScope>(s, "firefly_scope", &Settings::firefly_scope,
                                  {FireflyScope::SingleSample, FireflyScope::Always},
                                  "bnr.FireflyScope: the firefly test where N < 2 only (SingleSample) or at every N");
    def_enum_member<ScaleSelection>(s, "scale_selection", &Settings::scale_selection,
                                    {ScaleSelection::Fixed, ScaleSelection::Risk}, "bnr.ScaleSelection");
    s.def("__repr__", [](const py::object& self) { return repr_of(self, "Settings", kSettingsMembers); });
    s.def_property_readonly_static("members", [](const py::object&) { return kSettingsMembers; },
                                   "The names of every member, in declaration order.");
}

}  // namespace bnr::python
