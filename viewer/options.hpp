// The viewer's command line: the source (a live scene or EXR files), the initial settings, and the
// automation flags used by the tests and the docs (run K frames, write a screenshot, exit).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bnr/io/layout.hpp"
#include "bnr/settings.hpp"
#include "view_state.hpp"

namespace bnr::viewer {

struct Options {
    // Live source (the default): the path tracer's example scenes.
    std::string scene = "cornell";
    std::string sampler = "white";
    std::uint32_t size = 512;
    std::uint32_t seed = 1;
    double device_timeout_s = 600;  // --device-timeout: a wait longer than this is a hung device
    int max_depth = 6;
    int target_frames = 0;  // stop tracing at N = this (0: never stop)
    bool start_paused = false;
    std::string reference;                           // --reference FILE.exr (R,G,B)
    std::string reference_cache = "bnr-compare/cache";  // bnr_pathtracer compare's cache folder
    int reference_spp = 1024;                        // for a reference rendered in the viewer
    bool render_reference = false;                   // render it at start if there is none

    // EXR source: --input (a file, or a sequence with a run of '#' for the frame number).
    std::string input;
    std::string gbuffer;
    float spp = 0.0f;  // 0: from the file's spp channel
    std::vector<bnr::io::ChannelOverride> channel_overrides;

    // Settings applied at start.
    bnr::Settings settings;
    int mask_size = 128;
    std::uint64_t mask_seed = 1;
    bool mask_offset_per_frame = false;
    bool emission_inputs = true;  // --no-emission: do not pass the source's emission images to bnr
    ViewState view;
    float center_x = -1, center_y = -1;  // image pixel at the canvas centre with --zoom (-1: the image centre)

    // Window and device.
    int window_width = 1280, window_height = 720;
    std::string device;  // substring of the device name (or BNR_DEVICE)
    bool validation = false;
    bool vsync = true;

    // Automation.
    int frames = 0;           // --frames K: run until the source has K frames (live) / K displayed frames (EXR), then act
    std::string screenshot;   // write the window (or the canvas with --hide-ui) as PNG
    std::string export_exr;   // write the reconstruction as EXR
    bool exit_after = false;  // --exit: quit after the automation step
    float sigma0_change = 0;  // --sigma0-change S: then set sigma0 to S and print when that is on screen
    bool hide_ui = false;
    bool show_spectrum = true;  // the spectrum panel at start
    std::string export_dir = ".";  // where the P and E keys write
    bool print_fps = false;   // print the measured frame rate every second (for docs/viewer.md)
};

// Parses argv; throws std::runtime_error with a message naming the option on bad input. Prints the
// usage and exits 0 for --help.
Options parse_options(int argc, char** argv);

}  // namespace bnr::viewer
