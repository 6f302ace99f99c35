// Live progressive rendering of the path tracer's example scenes. Scene and sampler can be changed,
// rendering paused, reset, and stopped at a target N. The reference is, in this order: the file
// given with --reference, the `bnr_pathtracer compare` cache (same key), or one rendered here on
// demand by a second tracer (white sampler, another seed, as compare does) and then written to the cache.
// Emission separation: a third, emission-only tracer (white sampler, seed + 104729, as the path
// tracer example does) traces kEmissionSpp samples once per scene / size / tracer change, in the
// first batch: the converged emission. The frame's own emission and its share of M2 come from the
// main tracer (kEmissionId, kEmissionSecondMoment).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "frame_source.hpp"
#include "image_upload.hpp"
#include "tracer.hpp"

namespace bnr::viewer {

struct LiveConfig {
    bnr::pt::TracerConfig tracer;
    int target_frames = 0;
    bool paused = false;
    std::string reference_file;
    std::string reference_cache;
    int reference_spp = 1024;
    bool render_reference = false;  // render one at start when neither the file nor the cache has it
};

class LiveSource final : public FrameSource {
public:
    // Throws std::runtime_error for an unknown scene (listing the valid names) or an unusable reference file.
    LiveSource(const UploadContext& upload, const LiveConfig& config);
    ~LiveSource() override;

    std::uint32_t width() const override { return config_.tracer.width; }
    std::uint32_t height() const override { return config_.tracer.height; }
    bool update() override;
    void record(VkCommandBuffer cmd, int frames_wanted) override;
    void frame_done() override;
    void record_visibility(VkCommandBuffer cmd) const override;
    bnr::Inputs inputs() const override;
    bool ready() const override { return tracer_->frames() > 0; }
    std::uint64_t version() const override { return version_; }
    const bnr::pt::GpuImage* reference() const override;
    std::uint64_t reference_version() const override { return reference_version_; }
    float spp() const override { return static_cast<float>(tracer_->frames()); }
    bool automation_done() const override {
        return config_.target_frames > 0 && tracer_->frames() >= config_.target_frames && !rendering_reference_ && !want_reference_;
    }
    void start_automation(int frames) override;
    bool busy() const override;
    void draw_controls() override;
    void toggle_pause() override { config_.paused = !config_.paused; }
    void reset() override;
    std::string describe() const override;
    std::string file_stem() const override;
    std::vector<std::string> input_paths() const override;

private:
    void create_tracer();
    void find_reference();  // file or cache, for the current scene
    std::string cache_path() const;
    void save_rendered_reference();

    UploadContext upload_;
    LiveConfig config_;
    std::vector<std::string> scenes_;
    int scene_index_ = 0;
    std::unique_ptr<bnr::pt::Tracer> tracer_;
    std::unique_ptr<bnr::pt::Tracer> emission_tracer_;  // the converged emission (emission_only)
    std::uint64_t version_ = 1;
    int frames_recorded_ = 0;  // in the frame being executed

    // Reference: loaded (file or cache) or rendered by ref_tracer_.
    bnr::pt::GpuImage loaded_reference_{};
    bool has_loaded_reference_ = false;
    std::unique_ptr<bnr::pt::Tracer> ref_tracer_;
    bool rendering_reference_ = false;
    std::uint64_t reference_version_ = 1;
    std::string reference_note_;

    bool want_recreate_ = false;  // scene / sampler / depth changed in the UI
    bool want_reference_ = false; // "render reference" pressed
};

}  // namespace bnr::viewer
