// bnr mask: writes a generated blue-noise mask as EXR.
#include <memory>

#include "bnr/error.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/mask.hpp"
#include "common.hpp"

namespace bnr::cli {

namespace {

struct Options {
    std::string output;
    int size = 128, channels = 4;
    std::uint64_t seed = 1;
    double sigma = 1.9;
    bool quiet = false;
};

void run(const Options& o, bool parse_only) {
    check_range("--size", o.size, 4, 1024);
    check_range("--channels", o.channels, 1, 4);
    check_range("--sigma", o.sigma, 1e-3, 1e3);
    check_outputs({{"-o", o.output}}, {});
    if (parse_only) return;
    MaskSpec spec;
    spec.size = o.size;
    spec.channels = o.channels;
    spec.seed = o.seed;
    spec.energy_sigma = o.sigma;
    Mask mask;
    try {
        mask = Mask::generate(spec);
    } catch (const Error& e) {
        if (e.code() == ErrorCode::InvalidArgument) throw UsageError(e.what());
        throw;
    }
    static const std::vector<std::vector<std::string>> names = {
        {"Y"}, {"R", "G"}, {"R", "G", "B"}, {"R", "G", "B", "A"}};
    io::ExrImage exr;
    exr.add(mask.to_image(), names[static_cast<std::size_t>(mask.channels() - 1)]);
    io::write_exr(o.output, exr);
    info(o.quiet, "wrote " + o.output + " (" + std::to_string(o.size) + " x " + std::to_string(o.size) + ", " +
                      std::to_string(o.channels) + " channel" + (o.channels == 1 ? "" : "s") + ", seed " +
                      std::to_string(o.seed) + ")");
}

}  // namespace

void add_mask(CLI::App& app, bool parse_only) {
    auto o = std::make_shared<Options>();
    CLI::App* sub = app.add_subcommand("mask", "Generate a tileable blue-noise mask (void and cluster)");
    sub->add_option("--output,-o", o->output, "Output EXR (channels R,G,B,A; Y for one channel)")->required();
    sub->add_option("--size", o->size, "Width and height in texels (4..1024)")->capture_default_str();
    sub->add_option("--channels", o->channels, "Independent channels (1..4)")->capture_default_str();
    sub->add_option("--seed", o->seed, "Random seed (same seed, same mask on every platform)")->capture_default_str();
    sub->add_option("--sigma", o->sigma, "Std of the Gaussian energy, in texels")->capture_default_str();
    sub->add_flag("--quiet,-q", o->quiet, "Print nothing but warnings and errors");
    sub->callback([o, parse_only] { run(*o, parse_only); });
}

}  // namespace bnr::cli
