// The progressive path tracer as a component a host embeds: it owns its accumulator images and its
// compute pipeline on the host's device, and records one sample per pixel per call into the host's
// command buffer. Its images are exactly what bnr consumes (bnr_inputs()).
#pragma once

#include <cstdint>
#include <string>

#include <vulkan/vulkan.h>

#include "bnr/reconstructor.hpp"
#include "scene.hpp"
#include "vk_util.hpp"

namespace bnr::pt {

enum class Sampler {
    White,  // independent random numbers per sample (plain Monte Carlo)
    Bnds,   // blue-noise dithered sampling: the pixel's Kronecker sequence shifted by the blue-noise mask
};
Sampler parse_sampler(const std::string& name);  // "white" | "bnds"; throws otherwise
const char* sampler_name(Sampler sampler);

struct TracerConfig {
    std::string scene = "cornell";
    Sampler sampler = Sampler::White;
    std::uint32_t width = 256, height = 256;
    std::uint32_t seed = 1;
    int max_depth = 6;  // path vertices after the camera
    bool nee = true;    // next-event estimation at diffuse vertices
    // Trace only the directly visible emission of the camera rays (times the medium's
    // transmittance), no bounces: the converged emission image a renderer's G-buffer pass gives.
    bool emission_only = false;
};

class Tracer {
public:
    // The accumulators, all RGBA32F, running means over the frames traced since the last reset:
    enum ImageId : int {
        kMean,                  // M1 (RGB)
        kSecondMoment,          // M2 (RGB)
        kNormalDepth,           // first-hit normal XYZ + linear depth
        kAlbedo,                // first-hit albedo
        kPosition,              // first-hit world position
        kEmissionId,            // directly visible emission of the same camera rays (RGB) + object id (A)
        kEmissionSecondMoment,  // its second moment (RGB)
        kImageCount
    };

    // Throws std::runtime_error on an unknown scene or a Vulkan failure. `extra_usage` is added to
    // every accumulator's usage (e.g. SAMPLED for a viewer).
    Tracer(const DeviceRef& device, const TracerConfig& config, VkImageUsageFlags extra_usage = 0);
    ~Tracer();
    Tracer(const Tracer&) = delete;
    Tracer& operator=(const Tracer&) = delete;

    // Records one sample per pixel (frame index frames()) into `cmd`, outside a render pass, on a
    // queue of the device's queue family. From the first record_frame on the accumulators live in
    // GENERAL: a host that changes their layout must return them to GENERAL before the next
    // record_frame executes. Its first barrier waits for
    // every earlier command that touched them (ALL_COMMANDS), so the host needs no barrier of its
    // own before it; after it, call record_visibility before reading the images.
    void record_frame(VkCommandBuffer cmd);

    // A barrier that makes the last record_frame's writes visible to `access` at `stage`
    // (e.g. COMPUTE_SHADER/SHADER_READ for bnr, TRANSFER/TRANSFER_READ for a copy). Layouts stay GENERAL.
    void record_visibility(VkCommandBuffer cmd, VkPipelineStageFlags stage, VkAccessFlags access) const;

    // The next record_frame starts again at frame 0 (the old contents are discarded).
    void reset();
    // Frames recorded since construction or the last reset.
    int frames() const { return frames_; }

    const GpuImage& image(ImageId id) const { return images_[id]; }
    const TracerConfig& config() const { return config_; }
    const Scene& scene() const { return scene_; }

    // bnr's inputs: M1, M2, normal+depth, albedo and position in GENERAL, N = frames().
    bnr::Inputs bnr_inputs() const;

private:
    void release();

    DeviceRef device_;
    TracerConfig config_;
    Scene scene_;
    GpuImage images_[kImageCount];
    GpuBuffer objects_, mask_;
    VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
    VkPipelineLayout pipeline_layout_ = VK_NULL_HANDLE;
    VkPipeline pipeline_ = VK_NULL_HANDLE;
    VkDescriptorPool pool_ = VK_NULL_HANDLE;
    VkDescriptorSet set_ = VK_NULL_HANDLE;
    int frames_ = 0;
    bool initialised_ = false;  // the images have left UNDEFINED at least once
};

}  // namespace bnr::pt
