#include "ui_panels.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <imgui.h>

namespace bnr::viewer {
namespace {

// A log-scale slider for an edge term where 0 means "off".
void edge_slider(const char* label, float& value, float lo, float hi, const char* format) {
    bool on = value > 0;
    ImGui::PushID(label);
    if (ImGui::Checkbox("##on", &on)) value = on ? std::sqrt(lo * hi) : 0.0f;
    ImGui::SameLine();
    if (on) ImGui::SliderFloat(label, &value, lo, hi, format, ImGuiSliderFlags_Logarithmic);
    else ImGui::TextDisabled("%s: off", label);
    ImGui::PopID();
}

bool view_combo(const char* label, View& v) {
    int i = static_cast<int>(v);
    const char* labels[kViewCount];
    for (int k = 0; k < kViewCount; ++k) labels[k] = view_label(static_cast<View>(k));
    const bool changed = ImGui::Combo(label, &i, labels, kViewCount);
    v = static_cast<View>(i);
    return changed;
}

void metrics_row(const char* name, const bnr::analysis::ErrorMetrics& m) {
    ImGui::TableNextRow();
    ImGui::TableNextColumn();
    ImGui::TextUnformatted(name);
    ImGui::TableNextColumn();
    ImGui::Text("%.3e", m.mse);
    ImGui::TableNextColumn();
    ImGui::Text("%.3e", m.pmse_s1);
    ImGui::TableNextColumn();
    ImGui::Text("%.3f", m.lf_010);
    ImGui::TableNextColumn();
    ImGui::Text("%.3f", m.lf_025);
    ImGui::TableNextColumn();
    ImGui::Text("%.1f", m.hf_lf_db);
}

// Radially averaged power spectra, both curves on one axis, white noise (1) dashed.
void radial_plot(const AnalysisResult& a, ImVec2 size) {
    ImDrawList* dl = ImGui::GetWindowDrawList();
    const ImVec2 p0 = ImGui::GetCursorScreenPos();
    const ImVec2 p1(p0.x + size.x, p0.y + size.y);
    dl->AddRectFilled(p0, p1, IM_COL32(20, 20, 24, 255));
    double ymax = 2.0;
    for (const auto* c : {&a.radial_mc, &a.radial_ours})
        for (std::size_t b = 1; b < c->size(); ++b)
            if (std::isfinite((*c)[b])) ymax = std::max(ymax, (*c)[b]);
    ymax = std::min(8.0, std::ceil(ymax));
    const double fmax = 0.5 * std::sqrt(2.0);
    auto to_screen = [&](double f, double y) {
        return ImVec2(p0.x + static_cast<float>(f / fmax) * size.x,
                      p1.y - static_cast<float>(std::min(y, ymax) / ymax) * size.y);
    };
    for (double f = 0.1; f < fmax; f += 0.1) dl->AddLine(to_screen(f, 0), to_screen(f, ymax), IM_COL32(50, 50, 56, 255));
    dl->AddLine(to_screen(0.5, 0), to_screen(0.5, ymax), IM_COL32(90, 90, 96, 255));
    for (double f = 0; f < fmax; f += 0.02) dl->AddLine(to_screen(f, 1), to_screen(f + 0.01, 1), IM_COL32(140, 140, 140, 255));
    auto curve = [&](const std::vector<double>& v, ImU32 col) {
        for (std::size_t b = 2; b < v.size(); ++b)
            if (std::isfinite(v[b - 1]) && std::isfinite(v[b]))
                dl->AddLine(to_screen((double(b) - 0.5) / a.tile, v[b - 1]), to_screen((double(b) + 0.5) / a.tile, v[b]), col, 2.0f);
    };
    curve(a.radial_mc, IM_COL32(230, 120, 60, 255));
    curve(a.radial_ours, IM_COL32(80, 170, 255, 255));
    ImGui::Dummy(size);
    ImGui::TextColored(ImVec4(0.9f, 0.47f, 0.24f, 1), "MC");
    ImGui::SameLine();
    ImGui::TextColored(ImVec4(0.31f, 0.67f, 1, 1), "ours");
    ImGui::SameLine();
    ImGui::TextDisabled("|f| 0..0.71 cycles/px (line at 0.5), P 0..%g (dashed: white = 1)", ymax);
}

// The 2D power spectrum, DC in the centre, log scale (white noise is mid grey).
void spectrum_image(const std::vector<double>& power, int tile, float cell) {
    ImDrawList* dl = ImGui::GetWindowDrawList();
    const ImVec2 p0 = ImGui::GetCursorScreenPos();
    auto fl = [](int v) { return static_cast<float>(v); };
    for (int y = 0; y < tile; ++y)
        for (int x = 0; x < tile; ++x) {
            const int kx = (x + tile / 2) % tile, ky = (y + tile / 2) % tile;  // fftshift
            const double p = power[static_cast<std::size_t>(ky) * tile + kx];
            // log2 P in [-4, 4] -> 0..1; white noise (P = 1) at 0.5.
            const float t = static_cast<float>(std::clamp((std::log2(std::max(p, 1e-6)) + 4.0) / 8.0, 0.0, 1.0));
            const auto g = static_cast<int>(255 * t);
            dl->AddRectFilled(ImVec2(p0.x + fl(x) * cell, p0.y + fl(y) * cell), ImVec2(p0.x + fl(x + 1) * cell, p0.y + fl(y + 1) * cell),
                              IM_COL32(g, g, g, 255));
        }
    ImGui::Dummy(ImVec2(fl(tile) * cell, fl(tile) * cell));
}

}  // namespace

void draw_control_panel(UiState& ui, FrameSource* source, const std::string& device_name) {
    ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowSize(ImVec2(370, 0), ImGuiCond_FirstUseEver);
    ImGui::Begin("bnr viewer");
    ImGui::TextDisabled("%s", device_name.c_str());
    if (ImGui::CollapsingHeader("Source", ImGuiTreeNodeFlags_DefaultOpen)) {
        if (source) source->draw_controls();
        else ImGui::TextDisabled("busy (building the tracer / loading a file)...");
        ImGui::SetNextItemWidth(120);
        ImGui::SliderInt("spp per batch (0: auto)", &ui.frames_per_display, 0, 64);
    }
    if (ImGui::CollapsingHeader("Reconstruction", ImGuiTreeNodeFlags_DefaultOpen)) {
        bnr::Settings& s = ui.settings;
        ImGui::SliderFloat("sigma0", &s.sigma0, 0.25f, 256.0f, "%.2f px", ImGuiSliderFlags_Logarithmic);
        ImGui::SliderFloat("sigma exponent", &s.sigma_exponent, 0.0f, 1.0f, "%.2f");
        static float last_spp = 1.0f;  // the N of the last frame the source was free
        if (source) last_spp = std::max(1.0f, source->spp());
        ImGui::Text("sigma at this N: %.2f px", s.sigma0 / std::pow(last_spp, s.sigma_exponent));
        edge_slider("normal power", s.edges.normal_power, 1.0f, 1024.0f, "%.0f");
        edge_slider("plane sigma", s.edges.plane_sigma, 1e-5f, 0.1f, "%.5f");
        edge_slider("depth sigma", s.edges.depth_sigma, 1e-5f, 0.1f, "%.5f");
        edge_slider("albedo sigma", s.edges.albedo_sigma, 1e-3f, 1.0f, "%.3f");
        edge_slider("color sigma", s.edges.color_sigma, 0.05f, 10.0f, "%.2f");
        int mode = static_cast<int>(s.channel_mode);
        const char* modes[] = {"shared", "decorrelated", "matched"};
        if (ImGui::Combo("channel mode", &mode, modes, 3)) s.channel_mode = static_cast<bnr::ChannelMode>(mode);
        int estimate = static_cast<int>(s.variance_estimate);
        const char* estimates[] = {"pooled (poster)", "within-pixel"};
        if (ImGui::Combo("variance estimate", &estimate, estimates, 2))
            s.variance_estimate = static_cast<bnr::VarianceEstimate>(estimate);
        ImGui::Checkbox("residual variance correction", &s.residual_variance_correction);
        ImGui::Checkbox("bias correction (with risk)", &s.residual_bias_correction);
        int marginal = static_cast<int>(s.marginal);
        const char* marginals[] = {"uniform (poster)", "power (never negative)", "lognormal (never negative)"};
        if (ImGui::Combo("marginal", &marginal, marginals, 3)) s.marginal = static_cast<bnr::Marginal>(marginal);
        bool risk = s.scale_selection == bnr::ScaleSelection::Risk;
        if (ImGui::Checkbox("scale selection by risk", &risk))
            s.scale_selection = risk ? bnr::ScaleSelection::Risk : bnr::ScaleSelection::Fixed;
        if (ImGui::IsItemHovered())
            ImGui::SetTooltip("every level checks itself: a pixel stops widening where its filtered mean would be\n"
                              "biased (off: the full kernel everywhere, the poster's)");
        if (risk) ImGui::SliderFloat("risk tolerance", &s.risk_tolerance, 0.05f, 20.0f, "%.2f", ImGuiSliderFlags_Logarithmic);
        bool fallback = s.fallback_window > 0;
        if (ImGui::Checkbox("##fallback", &fallback)) s.fallback_window = fallback ? 33 : 0;
        ImGui::SameLine();
        if (fallback) {
            // An odd window: the slider moves in steps of 2 (its half-width).
            int half = s.fallback_window / 2;
            if (ImGui::SliderInt("fallback window", &half, 1, 127, "")) s.fallback_window = 2 * half + 1;
            ImGui::SameLine();
            ImGui::Text("%d px", s.fallback_window);
        } else {
            ImGui::TextDisabled("perceptual fallback: off");
        }
        if (ImGui::IsItemHovered())
            ImGui::SetTooltip("where an unbiased estimate says that over this window bnr's output looks worse than the\n"
                              "Monte Carlo input (the eye's 1-px blur), blend back towards the input");
        if (fallback) {
            ImGui::SliderFloat("fallback confidence", &s.fallback_confidence, 0.0f, 10.0f, "%.2f");
            if (ImGui::IsItemHovered())
                ImGui::SetTooltip("keep bnr's output only where the estimated gain exceeds the loss by this many standard\n"
                                  "errors of the gain (0: the estimate as it is)");
        }
        bool energy = s.energy_tolerance > 0;
        if (ImGui::Checkbox("##energy", &energy)) s.energy_tolerance = energy ? 0.0025f : 0.0f;
        ImGui::SameLine();
        if (energy) {
            float percent = 100.0f * s.energy_tolerance;
            if (ImGui::SliderFloat("energy tolerance", &percent, 0.01f, 10.0f, "%.2f %%", ImGuiSliderFlags_Logarithmic))
                s.energy_tolerance = percent / 100.0f;
        } else {
            ImGui::TextDisabled("energy limit: off");
        }
        if (ImGui::IsItemHovered())
            ImGui::SetTooltip("the output's mean luminance stays within this much of the input's; beyond it the image is\n"
                              "scaled to the bound");
        bool local_variance = s.local_variance_ratio > 0;
        if (ImGui::Checkbox("##local_variance", &local_variance)) s.local_variance_ratio = local_variance ? 4.0f : 0.0f;
        ImGui::SameLine();
        if (local_variance)
            ImGui::SliderFloat("local variance ratio", &s.local_variance_ratio, 1.5f, 100.0f, "%.1f", ImGuiSliderFlags_Logarithmic);
        else
            ImGui::TextDisabled("local variance: off");
        if (ImGui::IsItemHovered())
            ImGui::SetTooltip("where the kernel's variance and the pixel's 5x5 window's differ by more than this factor,\n"
                              "the remap takes the window's: a firefly raises the noise only within 2 px of itself");
        bool noise_match = s.noise_match_blocks > 0;
        if (ImGui::Checkbox("##noise_match", &noise_match)) s.noise_match_blocks = noise_match ? 5 : 0;
        ImGui::SameLine();
        if (noise_match) {
            int radius = s.noise_match_blocks / 2;
            if (ImGui::SliderInt("noise match radius (blocks)", &radius, 0, 31)) s.noise_match_blocks = 2 * radius + 1;
        } else {
            ImGui::TextDisabled("noise match: off");
        }
        if (ImGui::IsItemHovered())
            ImGui::SetTooltip("the remap variance follows the input's realised noise: over (2 r + 1)^2 blocks of 4x4 px,\n"
                              "the input's residual from the filtered mean against what the variance expects of it");
        bool firefly = s.firefly_ratio > 0;
        if (ImGui::Checkbox("##firefly", &firefly)) s.firefly_ratio = firefly ? 32.0f : 0.0f;
        ImGui::SameLine();
        if (firefly) ImGui::SliderFloat("firefly ratio", &s.firefly_ratio, 2.0f, 1000.0f, "%.0f", ImGuiSliderFlags_Logarithmic);
        else ImGui::TextDisabled("firefly ratio: off");
        if (firefly) {
            bool always = s.firefly_scope == bnr::FireflyScope::Always;
            if (ImGui::Checkbox("fireflies at every N", &always))
                s.firefly_scope = always ? bnr::FireflyScope::Always : bnr::FireflyScope::SingleSample;
            if (ImGui::IsItemHovered())
                ImGui::SetTooltip("off (the default): the firefly test only where a pixel has one sample (N < 2);\n"
                                  "from N = 2 on the risk estimate decides");
        }
        ImGui::Checkbox("emission inputs", &ui.emission_inputs);
        if (ImGui::IsItemHovered())
            ImGui::SetTooltip("separate the directly visible emission (if the source has it): bnr filters the rest and adds\n"
                              "the converged emission back");
        ImGui::SetNextItemWidth(120);
        ImGui::SliderInt("noise balance levels", &s.noise_balance_levels, 0, 12);
        if (ImGui::IsItemHovered())
            ImGui::SetTooltip("with a non-negative marginal: the remap noise sums to zero over each neighbourhood of\n"
                              "8 (2^L - 1) px, so the output keeps the filtered energy (0: off)");
        ImGui::SetNextItemWidth(120);
        ImGui::SliderInt("emission balance levels", &s.emission_balance_levels, 0, 12);
        if (ImGui::IsItemHovered())
            ImGui::SetTooltip("with a converged emission: it keeps the frame's own emission energy, each pixel's\n"
                              "4x4 block's difference shared among the converged emission within 8 (2^L - 1) px\n"
                              "(0: added back as it is)");
        if (ImGui::Button("defaults")) s = bnr::Settings{};
        ImGui::SameLine();
        if (ImGui::Button("poster (sigma0 64)")) s = bnr::Settings::poster();
    }
    if (ImGui::CollapsingHeader("Mask")) {
        int size = ui.mask_edit.size, seed = static_cast<int>(ui.mask_edit.seed);
        ImGui::SetNextItemWidth(120);
        if (ImGui::InputInt("size", &size, 16, 64)) ui.mask_edit.size = std::clamp(size, 4, 1024);
        ImGui::SetNextItemWidth(120);
        if (ImGui::InputInt("seed", &seed)) ui.mask_edit.seed = static_cast<std::uint64_t>(std::max(0, seed));
        if (!(ui.mask_edit == ui.mask)) {
            if (ImGui::Button("generate and apply")) ui.mask = ui.mask_edit;
            ImGui::SameLine();
            ImGui::TextDisabled("(void-and-cluster on the CPU)");
        } else {
            ImGui::TextDisabled(ui.mask.builtin() ? "built-in mask (128, seed 1)" : "generated mask in use");
        }
        ImGui::Checkbox("change the offset every frame", &ui.mask_offset_per_frame);
        if (!ui.mask_offset_per_frame) {
            int off[2] = {ui.settings.mask_offset_x, ui.settings.mask_offset_y};
            if (ImGui::SliderInt2("offset", off, 0, ui.mask.size - 1)) {
                ui.settings.mask_offset_x = off[0];
                ui.settings.mask_offset_y = off[1];
            }
        } else {
            ImGui::Text("offset %d, %d (from N)", ui.settings.mask_offset_x, ui.settings.mask_offset_y);
        }
    }
    if (ImGui::CollapsingHeader("View", ImGuiTreeNodeFlags_DefaultOpen)) {
        ViewState& v = ui.view;
        ImGui::Checkbox("split (S)", &v.split);
        view_combo(v.split ? "left (1-7)" : "view (1-7)", v.left);
        if (v.split) {
            view_combo("right (shift 1-7)", v.right);
            ImGui::SliderFloat("divider", &v.divider, 0.0f, 1.0f, "%.2f");
        }
        ImGui::SliderFloat("exposure", &v.exposure_ev, -10.0f, 10.0f, "%+.1f EV");
        int tm = static_cast<int>(v.tone_map);
        const char* tms[] = {"linear (clamp)", "Reinhard", "ACES fit"};
        if (ImGui::Combo("tone map", &tm, tms, 3)) v.tone_map = static_cast<ToneMap>(tm);
        ImGui::SliderFloat("error gain", &v.error_scale_ev, -6.0f, 10.0f, "%+.1f EV");
        float zoom = v.zoom;
        if (ImGui::SliderFloat("zoom", &zoom, 0.125f, 64.0f, "%.3fx", ImGuiSliderFlags_Logarithmic) && zoom > 0) v.zoom = zoom;
        ImGui::SameLine();
        if (ImGui::Button("fit (F)")) ui.request_fit = true;
        ImGui::Checkbox("pixel grid at >= 8x", &v.pixel_grid);
        ImGui::Checkbox("spectrum panel", &ui.show_spectrum);
    }
    if (ImGui::CollapsingHeader("Export", ImGuiTreeNodeFlags_DefaultOpen)) {
        if (ImGui::Button("view as PNG (P)")) ui.request_png = true;
        ImGui::SameLine();
        if (ImGui::Button("reconstruction as EXR (E)")) ui.request_exr = true;
        if (!ui.message.empty()) ImGui::TextWrapped("%s", ui.message.c_str());
    }
    ImGui::TextDisabled("drag: pan, wheel: zoom, drag the divider, H: hide UI, space: pause");
    ImGui::End();
}

void draw_overlay(const UiState& ui, const std::string& description, const UiTimings& t, const EngineStats& engine,
                  const AnalysisResult* analysis, bool has_reference, int validation_messages, bool validation) {
    const ImGuiViewport* vp = ImGui::GetMainViewport();
    ImGui::SetNextWindowPos(ImVec2(vp->WorkPos.x + vp->WorkSize.x - 8, vp->WorkPos.y + 8), ImGuiCond_Always, ImVec2(1, 0));
    ImGui::SetNextWindowBgAlpha(0.7f);
    ImGui::Begin("overlay", nullptr,
                 ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoSavedSettings |
                     ImGuiWindowFlags_NoFocusOnAppearing | ImGuiWindowFlags_NoNav | ImGuiWindowFlags_NoMove);
    ImGui::Text("%s", description.c_str());
    if (ui.view.split) ImGui::Text("%s | %s", view_name(ui.view.left), view_name(ui.view.right));
    ImGui::Text("UI %.1f fps (%.1f ms/frame); GPU: upload %.2f ms, view + UI %.2f ms", t.frame_ms > 0 ? 1000.0 / t.frame_ms : 0.0,
                t.frame_ms, t.upload_ms, t.composite_ms);
    ImGui::Text("engine: %d spp in %.0f ms: trace %.1f ms, bnr %.1f ms (%d passes)", engine.traced_frames, engine.batch_ms,
                engine.trace_ms, engine.bnr_ms, engine.passes);
    if (!engine.pass_times.empty() && ImGui::TreeNode("bnr passes", "bnr passes (GPU ms)")) {
        if (ImGui::BeginTable("passes", 2, ImGuiTableFlags_SizingFixedFit)) {
            for (const bnr::PassTime& p : engine.pass_times) {
                ImGui::TableNextRow();
                ImGui::TableNextColumn();
                ImGui::Text("%s", p.name.c_str());
                ImGui::TableNextColumn();
                ImGui::Text("%7.2f", p.ms);
            }
            ImGui::EndTable();
        }
        ImGui::TreePop();
    }
    ImGui::Text("reconstructions: %llu", engine.reconstructions);
    if (!engine.error.empty()) ImGui::TextColored(ImVec4(1, 0.4f, 0.4f, 1), "%s", engine.error.c_str());
    if (validation) ImGui::Text("validation messages: %d", validation_messages);
    if (has_reference && analysis && analysis->error.empty()) {
        ImGui::Separator();
        ImGui::Text("vs reference, at N = %g", analysis->spp);
        if (ImGui::BeginTable("metrics", 6, ImGuiTableFlags_SizingFixedFit | ImGuiTableFlags_BordersInnerV)) {
            for (const char* h : {"", "MSE", "pMSE s1", "LF .10", "LF .25", "HF/LF dB"}) ImGui::TableSetupColumn(h);
            ImGui::TableHeadersRow();
            metrics_row("MC", analysis->mc);
            metrics_row("ours", analysis->ours);
            ImGui::EndTable();
        }
    } else if (has_reference && analysis) {
        ImGui::TextColored(ImVec4(1, 0.4f, 0.4f, 1), "analysis: %s", analysis->error.c_str());
    } else if (!has_reference) {
        ImGui::TextDisabled("no reference: no error views or metrics");
    }
    ImGui::End();
}

void draw_spectrum_panel(UiState& ui, const AnalysisResult* analysis, bool has_reference) {
    if (!ui.show_spectrum) return;
    const ImGuiViewport* vp = ImGui::GetMainViewport();
    // Anchored to the bottom-right corner (its size changes with the content).
    ImGui::SetNextWindowPos(ImVec2(vp->WorkPos.x + vp->WorkSize.x - 8, vp->WorkPos.y + vp->WorkSize.y - 8), ImGuiCond_Always,
                            ImVec2(1, 1));
    ImGui::SetNextWindowBgAlpha(0.85f);
    ImGui::Begin("error power spectrum", &ui.show_spectrum, ImGuiWindowFlags_AlwaysAutoResize);
    if (!has_reference) {
        ImGui::TextDisabled("needs a reference");
    } else if (!analysis || !analysis->error.empty() || analysis->tile == 0) {
        ImGui::TextDisabled("computing...");
    } else {
        ImGui::Checkbox("2D: MC instead of ours", &ui.spectrum_of_mc);
        const float cell = analysis->tile <= 32 ? 6.0f : 3.0f;
        spectrum_image(ui.spectrum_of_mc ? analysis->power_mc : analysis->power_ours, analysis->tile, cell);
        ImGui::SameLine();
        ImGui::BeginGroup();
        ImGui::TextDisabled("%s error, %d px tiles", ui.spectrum_of_mc ? "MC" : "ours", analysis->tile);
        ImGui::TextDisabled("DC in the centre, log scale");
        ImGui::TextDisabled("grey = white noise level");
        ImGui::EndGroup();
        radial_plot(*analysis, ImVec2(static_cast<float>(analysis->tile) * cell + 160, 140));
    }
    ImGui::End();
}

void draw_pixel_probe(const PixelProbe& p) {
    if (!p.valid) return;
    ImGui::BeginTooltip();
    ImGui::Text("pixel %d, %d%s", p.x, p.y, p.stale ? " (updating)" : "");
    auto row = [](const char* name, const float* v) { ImGui::Text("%-5s %10.5f %10.5f %10.5f", name, v[0], v[1], v[2]); };
    row("MC", p.mc);
    row("ours", p.ours);
    if (p.has_reference) row("ref", p.reference);
    row("E", p.mean);
    row("Var", p.variance);
    ImGui::EndTooltip();
}

}  // namespace bnr::viewer
