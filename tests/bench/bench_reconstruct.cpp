// Benchmark (not a test): one reconstruction of a synthetic frame, median of several runs.
//   bnr_bench_reconstruct [width height [spp...]]     default 1920 1080, N = 1 4 16 64
// Reports the median wall time of Reconstructor::run (upload + all passes + download) and of the
// upload/download alone (a run with sigma0 = 0: one identity level), so the passes' share shows,
// and the run without the third level image (Shared channels + Pooled variance, which read none).
// Then, at the first N, the cost of the emission balance: the same frame with emission inputs (a
// visible light), emission_balance_levels 5 (the default) against 0. Its passes do not depend on N
// or on the content.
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
                    "run, shared + pooled (ms) | passes, shared + pooled (ms) | run, fixed scale (ms) | run, no noise balance (ms) |\n"
                    "|---|---|---|---|---|---|---|---|---|---|\n");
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
            // What scale selection by risk (a trial run and a 5x5 pass per level) and the noise
            // balance cost: the same frame with each switched off.
            bnr::Settings fixed = s;
            fixed.scale_selection = bnr::ScaleSelection::Fixed;
            bnr::Settings no_noise_balance = s;
            no_noise_balance.noise_balance_levels = 0;
            const double fixed_ms = median_ms(rec, f, fixed, 5);
            const double no_noise_ms = median_ms(rec, f, no_noise_balance, 5);
            std::printf("| %d | %.2f | %d | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |\n", spp,
                        std::sqrt(plan.max_kernel_variance), plan.levels, full, base, full - base, lean, lean - base, fixed_ms,
                        no_noise_ms);
        }
        // The emission balance: a light covering a tenth of the frame, seen with coverage noise.
        bnr::synthetic::SceneSpec spec;
        spec.width = w;
        spec.height = h;
        spec.spp = spps.front();
        bnr::synthetic::Scene sc = bnr::synthetic::render(spec);
        bnr::ImageF emission(w, h, 4), emission_m2(w, h, 4), converged(w, h, 4), mean = sc.mean, m2 = sc.second_moment;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const bool light = x > w / 3 && x < 2 * w / 3 && y < h / 3;
                const float e = light ? ((x * 7 + y * 13) % 5 == 0 ? 0.0f : 10.0f) : 0.0f;
                for (int c = 0; c < 3; ++c) {
                    emission.at(x, y, c) = e;
                    emission_m2.at(x, y, c) = e * e;
                    converged.at(x, y, c) = light ? 8.0f : 0.0f;
                    mean.at(x, y, c) += e;
                    m2.at(x, y, c) += e * e;
                }
            }
        bnr::HostFrame f;
        f.mean = &mean;
        f.second_moment = &m2;
        f.normal_depth = &sc.normal_depth;
        f.emission = &emission;
        f.emission_second_moment = &emission_m2;
        f.converged_emission = &converged;
        f.spp = static_cast<float>(spps.front());
        bnr::Settings balanced, unbalanced;
        balanced.emission_balance_levels = 3;
        unbalanced.emission_balance_levels = 0;
        const double on = median_ms(rec, f, balanced, 5);
        const double off = median_ms(rec, f, unbalanced, 5);
        std::printf("\nemission inputs, N = %d: run %.1f ms with the emission balance (%d levels), %.1f ms without: "
                    "the balance costs %.1f ms (%.2fx the run)\n",
                    spps.front(), on, balanced.emission_balance_levels, off, on - off, on / off);
    } catch (const bnr::Error& e) {
        std::fprintf(stderr, "bnr: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
