// bnr's reconstruction of the current source: the Reconstructor (rebuilt when the mask or the size
// changes: the mask is fixed per Reconstructor), its output images (ours, E, Var) and the rule that
// it is recorded only when the source's inputs or the settings changed since the last time.
#pragma once

#include <cstdint>
#include <memory>

#include "bnr/bnr.hpp"
#include "image_upload.hpp"
#include "vk_util.hpp"

namespace bnr::viewer {

struct MaskChoice {
    int size = 128;
    std::uint64_t seed = 1;
    bool operator==(const MaskChoice&) const = default;
    bool builtin() const { return size == 128 && seed == 1; }  // Mask::builtin() is this spec
};

class Reconstruction {
public:
    Reconstruction(std::shared_ptr<bnr::Context> context, const UploadContext& upload, std::uint32_t width, std::uint32_t height,
                   const MaskChoice& mask);
    ~Reconstruction();

    // Rebuilds for a new size or mask (the GPU must be idle). `generated`: the mask of `mask`, if the
    // caller generated it already (else it is generated here, on the CPU; the built-in one needs none).
    void configure(std::uint32_t width, std::uint32_t height, const MaskChoice& mask, const bnr::Mask* generated = nullptr);
    const MaskChoice& mask() const { return mask_; }
    // The source's images were recreated: bnr's cached descriptor sets must go (GPU idle).
    void forget_image_views() { reconstructor_->forget_image_views(); }

    // True if `source_version`, `settings` or `emission` differ from the last record().
    bool needed(std::uint64_t source_version, const bnr::Settings& settings, bool emission) const;
    // `emission` false: the inputs' emission images (if any) are not passed to bnr (no separation).
    void record(VkCommandBuffer cmd, const bnr::Inputs& inputs, const bnr::Settings& settings, std::uint64_t source_version,
                bool emission);
    std::uint64_t version() const { return version_; }  // number of reconstructions recorded
    bool valid() const { return version_ > 0; }
    int passes() const { return passes_; }  // dispatches in the last reconstruction
    // The GPU time of each pass of the last reconstruction, once it has executed (empty where the
    // device has no timestamps).
    bnr::PassTimings pass_timings() const { return reconstructor_ ? reconstructor_->pass_timings() : bnr::PassTimings{}; }

    const bnr::pt::GpuImage& color() const { return color_; }
    const bnr::pt::GpuImage& mean() const { return mean_; }
    const bnr::pt::GpuImage& variance() const { return variance_; }

private:
    void release_images();

    std::shared_ptr<bnr::Context> context_;
    UploadContext upload_;
    std::uint32_t width_ = 0, height_ = 0;
    MaskChoice mask_;
    std::unique_ptr<bnr::Reconstructor> reconstructor_;
    bnr::pt::GpuImage color_{}, mean_{}, variance_{};
    std::uint64_t version_ = 0;
    std::uint64_t last_source_ = 0;
    bnr::Settings last_settings_;
    bool last_emission_ = true;
    int passes_ = 0;
};

}  // namespace bnr::viewer
