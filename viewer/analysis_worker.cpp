#include "analysis_worker.hpp"

#include <chrono>

namespace bnr::viewer {

namespace ba = bnr::analysis;

AnalysisResult analyse(const AnalysisInput& in) {
    AnalysisResult r;
    r.spp = in.spp;
    try {
        r.mc = ba::error_metrics(in.mc, in.reference);
        r.ours = ba::error_metrics(in.ours, in.reference);
        const bnr::ImageF e_mc = ba::luminance_error(in.mc, in.reference);
        const bnr::ImageF e_ours = ba::luminance_error(in.ours, in.reference);
        constexpr int kTile = 64;
        r.tile = ba::effective_tile(in.mc.width, in.mc.height, kTile);
        r.radial_mc = ba::radial_power_spectrum(e_mc, r.tile);
        r.radial_ours = ba::radial_power_spectrum(e_ours, r.tile);
        auto normalised = [&](const bnr::ImageF& e) {
            ba::TilePower tp = ba::tile_power(e, r.tile);
            // Per-bin mean |F|^2 / T^2 over tiles, over the pooled variance: white noise ~ 1 (as radial_power_spectrum).
            const double t2 = double(tp.tile) * tp.tile;
            const double var = tp.sum_sq / (double(tp.tiles) * (t2 - 1.0));
            for (double& p : tp.power) p = var > 0 ? p / (double(tp.tiles) * t2 * var) : 0.0;
            return tp.power;
        };
        r.power_mc = normalised(e_mc);
        r.power_ours = normalised(e_ours);
    } catch (const std::exception& e) {
        r.error = e.what();
    }
    return r;
}

AnalysisWorker::~AnalysisWorker() {
    if (job_.valid()) job_.wait();
}

bool AnalysisWorker::start(AnalysisInput input) {
    if (job_.valid()) return false;
    job_ = std::async(std::launch::async, [in = std::move(input)] { return analyse(in); });
    return true;
}

std::optional<AnalysisResult> AnalysisWorker::poll() {
    if (!job_.valid() || job_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return std::nullopt;
    return job_.get();
}

}  // namespace bnr::viewer
