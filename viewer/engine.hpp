// The render engine: the source (tracing, EXR loading) and bnr's reconstruction run on a logical
// device and queue of their own, in a worker thread. A trace of a 512x512 frame takes seconds on
// lavapipe and a queue executes in order, so sharing the UI's queue would stall every UI frame
// behind it; here the UI only ever waits for its own short frames. Each batch that changed
// something is read back and published as an EngineOutput (host images), which the UI uploads to
// its device for display, inspects (pixel values) and analyses (metrics, spectra).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <vulkan/vulkan.h>

#include "bnr/bnr.hpp"
#include "frame_source.hpp"
#include "gpu_timer.hpp"
#include "image_upload.hpp"
#include "readback.hpp"
#include "reconstruction.hpp"

namespace bnr::viewer {

struct EngineSettings {
    bnr::Settings settings;
    MaskChoice mask;
    bool mask_offset_per_frame = false;
    int frames_per_batch = 0;  // samples traced per batch, 0: automatic (about 100 ms of GPU time)
    bool emission_inputs = true;  // pass the source's emission images (if it has them) to bnr
};

// One published state: the images at sample count `spp`, as the UI shows them.
struct EngineOutput {
    std::uint64_t id = 0;
    bnr::ImageF mc, ours, mean, variance, reference;  // RGBA
    bool has_reference = false;
    float spp = 0;
    std::uint64_t reference_version = 0;
    bnr::Settings settings;  // the settings `ours` was reconstructed with
    std::string description, file_stem;
};

struct EngineStats {
    double trace_ms = 0, bnr_ms = 0;  // GPU time of the last batch's trace and reconstruction
    double batch_ms = 0;              // wall clock of the last batch
    int traced_frames = 0;            // samples per pixel traced in the last batch
    int passes = 0;                   // bnr dispatches in the last reconstruction
    std::vector<bnr::PassTime> pass_times;  // GPU time of each of its passes (empty without timestamps)
    unsigned long long reconstructions = 0, batches = 0;
    std::string error;                // the last failure (settings, mask, file), empty if none
};

class Engine {
public:
    using SourceFactory = std::function<std::unique_ptr<FrameSource>(const UploadContext&)>;

    // Creates the engine's device on the UI's instance and physical device and the source (errors
    // in the source's input throw here, before the worker starts).
    Engine(VkInstance instance, VkPhysicalDevice physical, std::uint32_t queue_family, float timestamp_period_ns,
           const SourceFactory& make_source, const EngineSettings& initial);
    ~Engine();
    Engine(const Engine&) = delete;
    Engine& operator=(const Engine&) = delete;

    std::uint32_t width() const { return width_; }
    std::uint32_t height() const { return height_; }

    // Runs `fn(source)` with the engine paused between batches (keys, start-up).
    template <class F>
    auto with_source(F&& fn) {
        std::lock_guard<std::mutex> lock(mutex_);
        return fn(*source_);
    }
    // The same if the source is free now; false (and `fn` not run) while the worker holds it for a
    // long host-side step (loading a file, building a tracer), so the UI never waits for that.
    template <class F>
    bool try_with_source(F&& fn) {
        std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
        if (!lock.owns_lock()) return false;
        fn(*source_);
        return true;
    }
    // New settings (applied from the next batch) and a wake-up for the worker.
    void set_settings(const EngineSettings& settings);
    void wake() { cv_.notify_all(); }
    // Called on the worker's thread each time it publishes an output (the UI wakes its event loop
    // with it, so that it can wait for events instead of redrawing while the engine works).
    void set_on_publish(std::function<void()> fn);

    std::shared_ptr<const EngineOutput> latest() const;
    EngineStats stats() const;
    // Nothing left to do: the source is idle and the latest output reflects its inputs and the settings.
    bool settled() const { return settled_.load(); }
    // The source reached the automation target (see FrameSource::start_automation).
    bool automation_done() const { return automation_done_.load(); }

private:
    void loop();
    void run_batch(std::unique_lock<std::mutex>& lock);
    static bnr::Settings settings_for(const EngineSettings& es, float spp);

    // The engine's own device (same physical device as the UI).
    VkDevice device_ = VK_NULL_HANDLE;
    VkQueue queue_ = VK_NULL_HANDLE;
    std::uint32_t queue_family_ = 0;
    VkCommandPool pool_ = VK_NULL_HANDLE;
    VkCommandBuffer cmd_ = VK_NULL_HANDLE;
    VkFence fence_ = VK_NULL_HANDLE;
    UploadContext upload_;

    std::shared_ptr<bnr::Context> context_;
    std::unique_ptr<FrameSource> source_;
    std::unique_ptr<Reconstruction> recon_;
    std::unique_ptr<Readback> readback_;
    std::unique_ptr<GpuTimer> timer_;
    std::uint32_t width_ = 0, height_ = 0;

    std::mutex mutex_;  // the source and the worker's state; held by the worker except while the GPU works
    std::condition_variable cv_;
    bool stop_ = false;
    EngineSettings current_;  // the settings of the batch being run (worker only)
    std::uint64_t published_source_ = 0, published_recon_ = 0, published_reference_ = 0;

    // What the UI reads and writes every frame, under a lock of its own that is only ever held briefly.
    mutable std::mutex shared_mutex_;
    EngineSettings pending_;
    std::shared_ptr<const EngineOutput> latest_;
    std::function<void()> on_publish_;
    EngineStats stats_;
    std::atomic<bool> settled_{false}, automation_done_{false};
    std::thread thread_;
};

}  // namespace bnr::viewer
