// Benchmark (not a test): one reconstruction of a synthetic frame, median of several runs.
//   bnr_bench_reconstruct [width height [spp...]]     default 1920 1080, N = 1 4 16 64
// Reports the median wall time of Reconstructor::run (upload + all passes + download) and of the
// upload/download alone (a run with sigma0 = 0: one identity level), so the passes' share shows,
// and the run without the third level image (Shared channels + Pooled variance, which read none).
#include <algorithm>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "bnr/bnr.hpp"
#include "bnr/synthetic/scene.hpp"

namespace {

double median_ms(bnr::Reconstructor& rec, const bnr::HostFrame& f, const bnr::Settings& s, int runs) {
    std::vector<double> t;
    rec.run(f, s);  // warm-up: pipelines are compiled at their first dispatch
    for (int i = 0; i < runs; ++i) {
        auto t0 = std::chrono::steady_clock::now();
        rec.run(f, s);
        t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
    int w = argc > 2 ? std::atoi(argv[1]) : 1920;
    int h = argc > 2 ? std::atoi(argv[2]) : 1080;
    std::vector<int> spps;
    for (int i = 3; i < argc; ++i) spps.push_back(std::atoi(argv[i]));
    if (spps.empty()) spps = {1, 4, 16, 64};
    try {
        auto ctx = bnr::Context::create();
        bnr::Reconstructor rec(ctx, static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h));
        std::printf("device: %s, %dx%d, median of 5 runs\n", ctx->device_name().c_str(), w, h);
        std::printf("| N | sigma (px) | levels | run (ms) | upload+download, identity (ms) | passes (ms) | "
                    "run, shared + pooled (ms) | passes, shared + pooled (ms) |\n|---|---|---|---|---|---|---|---|\n");
        for (int spp : spps) {
            bnr::synthetic::SceneSpec spec;
            spec.width = w;
            spec.height = h;
            spec.spp = spp;
            bnr::synthetic::Scene sc = bnr::synthetic::render(spec);
            bnr::HostFrame f;
            f.mean = &sc.mean;
            f.second_moment = &sc.second_moment;
            f.normal_depth = &sc.normal_depth;
            f.spp = static_cast<float>(spp);
            bnr::Settings s;
            bnr::Settings identity;
            identity.sigma0 = 0.0f;
            const bnr::PassPlan plan = bnr::plan_passes(s, spp);
            const double full = median_ms(rec, f, s, 5);
            const double base = median_ms(rec, f, identity, 5);
            bnr::Settings two_images = s;
            two_images.channel_mode = bnr::ChannelMode::Shared;
            two_images.variance_estimate = bnr::VarianceEstimate::Pooled;
            const double lean = median_ms(rec, f, two_images, 5);
            std::printf("| %d | %.2f | %d | %.1f | %.1f | %.1f | %.1f | %.1f |\n", spp, std::sqrt(plan.max_kernel_variance),
                        plan.levels, full, base, full - base, lean, lean - base);
        }
    } catch (const bnr::Error& e) {
        std::fprintf(stderr, "bnr: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
