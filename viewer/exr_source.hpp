// EXR inputs in the CLI's layouts (bnr/io/layout.hpp): one frame, or a numbered sequence when the
// file name has a run of '#' (frame_####.exr: every existing frame_0000.exr, frame_0001.exr, ...,
// in numeric order). The G-buffer may be a second file (or sequence); the reference a fixed file.
#pragma once

#include <string>
#include <vector>

#include "bnr/io/layout.hpp"
#include "frame_source.hpp"
#include "image_upload.hpp"

namespace bnr::viewer {

struct ExrConfig {
    std::string input;    // file or pattern
    std::string gbuffer;  // optional file or pattern
    std::string reference;
    float spp = 0.0f;     // 0: from the spp channel (which must then be constant)
    std::vector<bnr::io::ChannelOverride> overrides;
};

class ExrSource final : public FrameSource {
public:
    // Loads the first frame; throws bnr::Error / std::runtime_error naming the file on bad input.
    ExrSource(const UploadContext& upload, const ExrConfig& config);
    ~ExrSource() override;

    std::uint32_t width() const override { return width_; }
    std::uint32_t height() const override { return height_; }
    bool update() override;
    void record(VkCommandBuffer, int) override {}
    void record_visibility(VkCommandBuffer cmd) const override;
    bnr::Inputs inputs() const override;
    bool ready() const override { return true; }
    std::uint64_t version() const override { return version_; }
    const bnr::pt::GpuImage* reference() const override { return has_reference_ ? &reference_ : nullptr; }
    std::uint64_t reference_version() const override { return 1; }
    float spp() const override { return spp_; }
    bool automation_done() const override { return shown_ >= play_limit_; }
    void start_automation(int frames) override;
    bool busy() const override { return playing_; }
    void draw_controls() override;
    void toggle_pause() override { playing_ = !playing_ && inputs_.size() > 1; }
    void reset() override { wanted_ = 0; }
    std::string describe() const override;
    std::string file_stem() const override;
    std::vector<std::string> input_paths() const override;

private:
    void load(std::size_t index);  // reads and uploads frame `index`; throws on bad input

    UploadContext upload_;
    ExrConfig config_;
    std::vector<std::string> inputs_, gbuffers_;  // one entry per frame (gbuffers_ may be empty or size 1)
    std::size_t current_ = 0, wanted_ = 0;
    std::uint32_t width_ = 0, height_ = 0;
    float spp_ = 0;
    bool has_albedo_ = false, has_position_ = false;
    // Emission separation (as the CLI): the frame's emission and its second moment (input file) as a
    // pair, and optionally the converged emission (G-buffer file) that is added back instead.
    bool has_emission_ = false, has_converged_emission_ = false;
    std::string emission_note_;
    bnr::pt::GpuImage mean_{}, m2_{}, normal_depth_{}, albedo_{}, position_{}, reference_{};
    bnr::pt::GpuImage emission_{}, emission_m2_{}, converged_emission_{};
    bool has_reference_ = false;
    std::uint64_t version_ = 1;
    bool playing_ = false;
    int play_limit_ = 0;  // automation: stop after this many frames shown
    int shown_ = 0;       // frames shown since the start (automation count)
    std::string error_;   // the last frame that failed to load
};

// The files of a sequence pattern (a run of '#'), or {pattern} if it has none. Throws if a pattern
// matches no file or a single file does not exist.
std::vector<std::string> expand_sequence(const std::string& pattern);

}  // namespace bnr::viewer
