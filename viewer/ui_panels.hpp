// The viewer's Dear ImGui panels: controls (source, reconstruction settings, mask, view, export),
// the overlay (N, time per pass, METHOD.md metrics), the error spectrum (2D image and radial plot)
// and the pixel inspector. They edit UiState; the app applies the changes.
#pragma once

#include <string>

#include "analysis_worker.hpp"
#include "engine.hpp"
#include "bnr/settings.hpp"
#include "frame_source.hpp"
#include "reconstruction.hpp"
#include "view_state.hpp"

namespace bnr::viewer {

struct UiState {
    bnr::Settings settings;
    MaskChoice mask;                  // applied
    MaskChoice mask_edit;             // being edited (applied with a button: generation takes a moment)
    bool mask_offset_per_frame = false;
    bool emission_inputs = true;      // pass the source's emission images to bnr (emission separation)
    ViewState view;
    int frames_per_display = 0;       // samples traced per displayed frame, 0: automatic
    bool show_ui = true;
    bool show_spectrum = true;
    bool spectrum_of_mc = false;      // the 2D spectrum shows MC's error instead of ours'
    bool request_png = false, request_exr = false, request_fit = false;
    std::string message;              // last export / error message
};

// The UI thread's own times (the engine's are in EngineStats).
struct UiTimings {
    double upload_ms = 0, composite_ms = 0, present_ms = 0;  // GPU, per displayed frame: upload, canvas + UI, read-back
    double frame_ms = 0;                                     // wall clock between presents, averaged
};

struct PixelProbe {
    bool valid = false;
    int x = 0, y = 0;
    float mc[4]{}, ours[4]{}, reference[4]{}, mean[4]{}, variance[4]{};
    bool has_reference = false;
    bool stale = false;  // the snapshot is older than the current inputs
};

// `source` is null while the engine is busy with it (its section then says so).
void draw_control_panel(UiState& ui, FrameSource* source, const std::string& device_name);
void draw_overlay(const UiState& ui, const std::string& description, const UiTimings& t, const EngineStats& engine,
                  const AnalysisResult* analysis, bool has_reference, int validation_messages, bool validation);
void draw_spectrum_panel(UiState& ui, const AnalysisResult* analysis, bool has_reference);
void draw_pixel_probe(const PixelProbe& probe);

}  // namespace bnr::viewer
