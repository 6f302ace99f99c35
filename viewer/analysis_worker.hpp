// The error analysis against the reference, off the UI thread: METHOD.md metrics (bnr_analysis
// error_metrics) for MC and ours, the radially averaged power spectrum of each luminance error and
// ours' 2D power spectrum (64 px tiles), recomputed at a throttled rate from a read-back snapshot.
#pragma once

#include <future>
#include <optional>
#include <string>
#include <vector>

#include "bnr/analysis/metrics.hpp"
#include "bnr/image.hpp"

namespace bnr::viewer {

struct AnalysisInput {
    bnr::ImageF mc, ours, reference;  // same size, >= 3 channels
    float spp = 0;
};

struct AnalysisResult {
    float spp = 0;
    bnr::analysis::ErrorMetrics mc, ours;
    std::vector<double> radial_mc, radial_ours;
    int tile = 0;
    std::vector<double> power_mc, power_ours;  // tile x tile, DC at (0,0), normalised so white noise is ~1
    std::string error;                         // non-empty if the analysis failed
};

class AnalysisWorker {
public:
    ~AnalysisWorker();
    bool busy() const { return job_.valid(); }
    // Starts an analysis unless one is running; returns false if busy.
    bool start(AnalysisInput input);
    // The finished result, once (then empty until the next one finishes).
    std::optional<AnalysisResult> poll();

private:
    std::future<AnalysisResult> job_;
};

AnalysisResult analyse(const AnalysisInput& input);

}  // namespace bnr::viewer
