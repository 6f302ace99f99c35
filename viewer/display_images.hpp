// The UI device's copies of the engine's latest output (MC, ours, E, Var, reference): RGBA32F
// storage images the compositor reads, refreshed from host memory when a new output arrives.
#pragma once

#include <cstdint>

#include <vulkan/vulkan.h>

#include "engine.hpp"
#include "vk_util.hpp"

namespace bnr::viewer {

class DisplayImages {
public:
    enum Id : std::uint32_t { kMc, kOurs, kMean, kVar, kRef, kCount };

    DisplayImages(const bnr::pt::DeviceRef& device, std::uint32_t width, std::uint32_t height);
    ~DisplayImages();
    DisplayImages(const DisplayImages&) = delete;
    DisplayImages& operator=(const DisplayImages&) = delete;

    // Clears the images into GENERAL (once, before the first frame).
    void initialise(VkQueue queue, VkCommandPool pool);
    // Fills the staging buffer now (the GPU must not be reading it: call after the frame fence) and
    // records the copies into `cmd`; the images end in GENERAL, visible to fragment-shader reads.
    void record_upload(VkCommandBuffer cmd, const EngineOutput& output);

    const bnr::pt::GpuImage& image(Id id) const { return images_[id]; }
    bool ready() const { return uploaded_; }
    bool has_reference() const { return has_reference_; }

private:
    bnr::pt::DeviceRef device_;
    std::uint32_t width_, height_;
    bnr::pt::GpuImage images_[kCount]{};
    bnr::pt::GpuBuffer staging_{};
    bool uploaded_ = false, has_reference_ = false;
};

}  // namespace bnr::viewer
