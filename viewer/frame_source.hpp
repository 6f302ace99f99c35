// Where the viewer's inputs come from: a live path-traced scene (LiveSource) or EXR files
// (ExrSource). A source owns the GPU images bnr reads (M1, M2, G-buffer) and, when it has one, the
// reference; `version()` changes exactly when the inputs change, which is what triggers a
// reconstruction.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "bnr/reconstructor.hpp"
#include "vk_util.hpp"

namespace bnr::viewer {

class FrameSource {
public:
    virtual ~FrameSource() = default;

    virtual std::uint32_t width() const = 0;
    virtual std::uint32_t height() const = 0;

    // Host-side work between frames, with the GPU idle (loading files, recreating a tracer).
    // Returns true if the source's images were recreated (their views changed).
    virtual bool update() = 0;
    // Records this frame's GPU work (e.g. `frames_wanted` more samples per pixel) into `cmd`.
    virtual void record(VkCommandBuffer cmd, int frames_wanted) = 0;
    // Called after the frame that record() was part of has executed.
    virtual void frame_done() {}
    // Makes the last record()'s writes visible to compute-shader reads (bnr, the compositor).
    virtual void record_visibility(VkCommandBuffer cmd) const = 0;

    // bnr's inputs: images in GENERAL, spp = N.
    virtual bnr::Inputs inputs() const = 0;
    virtual bool ready() const = 0;  // the inputs hold at least one sample
    virtual std::uint64_t version() const = 0;
    // The reference image (RGBA32F, GENERAL) or nullptr; reference_version() changes with it.
    virtual const bnr::pt::GpuImage* reference() const = 0;
    virtual std::uint64_t reference_version() const = 0;

    // Samples per pixel of the current inputs (N).
    virtual float spp() const = 0;
    // Prepares the source for `--frames K`: live rendering stops at N = K, a sequence plays K frames
    // (at most its length); automation_done() says when that is reached.
    virtual void start_automation(int frames) = 0;
    virtual bool automation_done() const = 0;
    // True while the source produces new inputs by itself (tracing, playing a sequence).
    virtual bool busy() const = 0;

    // The source's own controls (scene, sampler, pause, ...), drawn inside the viewer's panel.
    virtual void draw_controls() = 0;
    // Keyboard: pause/resume and reset (live), play/step (sequence).
    virtual void toggle_pause() = 0;
    virtual void reset() = 0;

    virtual std::string describe() const = 0;     // "cornell, white, N = 16"
    virtual std::string file_stem() const = 0;    // for export names: "cornell_N16"
    virtual std::vector<std::string> input_paths() const = 0;  // never overwritten by exports
};

}  // namespace bnr::viewer
