#include "engine.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include "gpu_commands.hpp"

namespace bnr::viewer {

using bnr::pt::check;

namespace {

enum Slot : std::uint32_t { kMc, kOurs, kMean, kVar, kRef, kSlots };

// A toroidal mask offset per frame N from the R2 sequence: consecutive N land far apart.
void offset_for_frame(int n, int mask_size, bnr::Settings& s) {
    const double a1 = 0.7548776662466927, a2 = 0.5698402909980532;
    s.mask_offset_x = static_cast<std::int32_t>(std::fmod(0.5 + a1 * n, 1.0) * mask_size);
    s.mask_offset_y = static_cast<std::int32_t>(std::fmod(0.5 + a2 * n, 1.0) * mask_size);
}

}  // namespace

Engine::Engine(VkInstance instance, VkPhysicalDevice physical, std::uint32_t queue_family, float timestamp_period_ns,
               const SourceFactory& make_source, const EngineSettings& initial)
    : queue_family_(queue_family), current_(initial), pending_(initial) {
    device_ = bnr::pt::create_single_queue_device(physical, queue_family);
    try {
        vkGetDeviceQueue(device_, queue_family, 0, &queue_);
        VkCommandPoolCreateInfo cpci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
        cpci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
        cpci.queueFamilyIndex = queue_family;
        check(vkCreateCommandPool(device_, &cpci, nullptr, &pool_), "vkCreateCommandPool");
        VkCommandBufferAllocateInfo cbai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
        cbai.commandPool = pool_;
        cbai.commandBufferCount = 1;
        check(vkAllocateCommandBuffers(device_, &cbai, &cmd_), "vkAllocateCommandBuffers");
        VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
        check(vkCreateFence(device_, &fci, nullptr, &fence_), "vkCreateFence");
        upload_ = {{physical, device_, queue_family}, queue_, pool_};
        bnr::ExternalDevice ext{instance, physical, device_, queue_family, queue_, vkGetInstanceProcAddr, vkGetDeviceProcAddr};
        context_ = bnr::Context::borrow(ext);
        source_ = make_source(upload_);
        width_ = source_->width();
        height_ = source_->height();
        recon_ = std::make_unique<Reconstruction>(context_, upload_, width_, height_, initial.mask);
        readback_ = std::make_unique<Readback>(upload_.device, width_, height_, 16, kSlots);
        timer_ = std::make_unique<GpuTimer>(device_, timestamp_period_ns, 3);
    } catch (...) {
        timer_.reset();
        readback_.reset();
        recon_.reset();
        source_.reset();
        context_.reset();
        if (fence_) vkDestroyFence(device_, fence_, nullptr);
        if (pool_) vkDestroyCommandPool(device_, pool_, nullptr);
        vkDestroyDevice(device_, nullptr);
        throw;
    }
    thread_ = std::thread([this] { loop(); });
}

Engine::~Engine() {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        stop_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
    wait_queue_idle_noexcept(device_, queue_, "the last frame");
    timer_.reset();
    readback_.reset();
    recon_.reset();
    source_.reset();
    context_.reset();
    vkDestroyFence(device_, fence_, nullptr);
    vkDestroyCommandPool(device_, pool_, nullptr);
    vkDestroyDevice(device_, nullptr);
}

void Engine::set_settings(const EngineSettings& settings) {
    {
        std::lock_guard<std::mutex> lock(shared_mutex_);
        const bool changed = settings.settings != pending_.settings || !(settings.mask == pending_.mask) ||
                             settings.mask_offset_per_frame != pending_.mask_offset_per_frame ||
                             settings.frames_per_batch != pending_.frames_per_batch ||
                             settings.emission_inputs != pending_.emission_inputs;
        if (!changed) return;
        pending_ = settings;
        settled_ = false;
    }
    cv_.notify_all();
}

std::shared_ptr<const EngineOutput> Engine::latest() const {
    std::lock_guard<std::mutex> lock(shared_mutex_);
    return latest_;
}

EngineStats Engine::stats() const {
    std::lock_guard<std::mutex> lock(shared_mutex_);
    return stats_;
}

bnr::Settings Engine::settings_for(const EngineSettings& es, float spp) {
    bnr::Settings s = es.settings;
    if (es.mask_offset_per_frame) offset_for_frame(static_cast<int>(spp), es.mask.size, s);
    return s;
}

void Engine::loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!stop_) {
        try {
            run_batch(lock);
        } catch (const std::exception& e) {
            // A failure of one batch (a file that went missing, a Vulkan error): report and wait for a change.
            {
                std::lock_guard<std::mutex> shared(shared_mutex_);
                stats_.error = e.what();
            }
            wait_queue_idle_noexcept(device_, queue_, "the frame that failed");
            settled_ = true;
            cv_.wait_for(lock, std::chrono::milliseconds(200));
        }
    }
}

void Engine::run_batch(std::unique_lock<std::mutex>& lock) {
    {
        std::lock_guard<std::mutex> shared(shared_mutex_);
        current_ = pending_;
    }
    std::string error;  // this batch's failure, if any
    // Host-side changes, with this device idle.
    if (source_->update()) recon_->forget_image_views();
    if (!(current_.mask == recon_->mask())) {
        // Generating a mask takes a while: the source stays free for the UI meanwhile.
        const MaskChoice wanted = current_.mask;
        lock.unlock();
        std::optional<bnr::Mask> mask;
        try {
            if (!wanted.builtin()) mask = bnr::Mask::generate({wanted.size, 4, wanted.seed});
        } catch (const std::exception& e) {
            error = std::string("mask: ") + e.what();
        }
        lock.lock();
        if (error.empty()) recon_->configure(width_, height_, wanted, mask ? &*mask : nullptr);
    }
    automation_done_ = source_->automation_done();
    // A settings change with unchanged inputs is reconstructed before anything is traced, so that a
    // slider moves the picture after one reconstruction, not after a batch of tracing.
    const bool settings_dirty = source_->ready() && recon_->valid() &&
                                recon_->needed(source_->version(), settings_for(current_, source_->spp()), current_.emission_inputs);
    const bool trace = source_->busy() && !settings_dirty;
    const bool reference_changed = source_->reference_version() != published_reference_;
    if (!trace && !settings_dirty && source_->ready() && recon_->valid() && !reference_changed &&
        published_source_ == source_->version() && published_recon_ == recon_->version()) {
        if (!error.empty()) {
            std::lock_guard<std::mutex> shared(shared_mutex_);
            stats_.error = error;
        }
        settled_ = true;
        cv_.wait_for(lock, std::chrono::milliseconds(100));
        return;
    }
    settled_ = false;
    const auto t0 = std::chrono::steady_clock::now();

    check(vkResetCommandBuffer(cmd_, 0), "vkResetCommandBuffer");
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    check(vkBeginCommandBuffer(cmd_, &begin), "vkBeginCommandBuffer");
    full_barrier(cmd_);
    timer_->record_reset(cmd_);
    timer_->record_mark(cmd_, 0);

    EngineStats stats;
    {
        std::lock_guard<std::mutex> shared(shared_mutex_);
        stats = stats_;
    }
    int wanted = current_.frames_per_batch;
    if (wanted <= 0) {
        const double per_frame = stats.traced_frames > 0 ? stats.trace_ms / stats.traced_frames : 0.0;
        wanted = per_frame > 0 ? std::clamp(static_cast<int>(100.0 / per_frame), 1, 64) : 1;
    }
    const float spp_before = source_->spp();
    const std::uint64_t version_before = source_->version();
    if (trace || !source_->ready()) source_->record(cmd_, wanted);
    const int traced = source_->version() != version_before ? std::max(0, static_cast<int>(source_->spp() - spp_before)) : 0;
    timer_->record_mark(cmd_, 1);

    bool reconstructed = false;
    bnr::Settings used = settings_for(current_, source_->spp());
    if (source_->ready()) {
        source_->record_visibility(cmd_);
        if (recon_->needed(source_->version(), used, current_.emission_inputs)) {
            try {
                used.validate();
                recon_->record(cmd_, source_->inputs(), used, source_->version(), current_.emission_inputs);
                reconstructed = true;
            } catch (const bnr::Error& e) {
                error = std::string("settings: ") + e.what();
            }
        }
    }
    timer_->record_mark(cmd_, 2);

    // Read back what the UI shows, when it changed.
    const bool publish = source_->ready() && recon_->valid() &&
                         (reconstructed || source_->version() != published_source_ || reference_changed);
    const bnr::pt::GpuImage* ref = source_->reference();
    if (publish) {
        memory_barrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT,
                       VK_ACCESS_TRANSFER_READ_BIT);
        readback_->record_copy(cmd_, source_->inputs().mean.image, VK_IMAGE_LAYOUT_GENERAL, kMc);
        readback_->record_copy(cmd_, recon_->color().image, VK_IMAGE_LAYOUT_GENERAL, kOurs);
        readback_->record_copy(cmd_, recon_->mean().image, VK_IMAGE_LAYOUT_GENERAL, kMean);
        readback_->record_copy(cmd_, recon_->variance().image, VK_IMAGE_LAYOUT_GENERAL, kVar);
        if (ref) readback_->record_copy(cmd_, ref->image, VK_IMAGE_LAYOUT_GENERAL, kRef);
        Readback::record_finish(cmd_);
    }
    check(vkEndCommandBuffer(cmd_), "vkEndCommandBuffer");
    VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    si.commandBufferCount = 1;
    si.pCommandBuffers = &cmd_;
    check(vkResetFences(device_, 1, &fence_), "vkResetFences");
    check(vkQueueSubmit(queue_, 1, &si, fence_), "vkQueueSubmit");

    // The UI may use the source (controls) while the GPU works.
    const std::uint64_t source_version = source_->version(), recon_version = recon_->version();
    const std::uint64_t reference_version = source_->reference_version();
    lock.unlock();
    const VkResult wait = vkWaitForFences(device_, 1, &fence_, VK_TRUE,
                                          static_cast<std::uint64_t>(device_timeout_seconds() * 1e9));
    if (wait == VK_TIMEOUT) exit_on_hung_device("a frame");
    std::shared_ptr<EngineOutput> out;
    if (wait == VK_SUCCESS && publish) {
        out = std::make_shared<EngineOutput>();
        out->mc = readback_->image(kMc);
        out->ours = readback_->image(kOurs);
        out->mean = readback_->image(kMean);
        out->variance = readback_->image(kVar);
        out->has_reference = ref != nullptr;
        if (ref) out->reference = readback_->image(kRef);
    }
    lock.lock();
    check(wait, "vkWaitForFences");
    timer_->collect();
    source_->frame_done();
    automation_done_ = source_->automation_done();
    stats.trace_ms = timer_->duration_ms(0);
    stats.bnr_ms = reconstructed ? timer_->duration_ms(1) : 0.0;
    stats.traced_frames = traced;
    stats.batch_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ++stats.batches;
    if (reconstructed) {
        ++stats.reconstructions;
        stats.passes = recon_->passes();
        const bnr::PassTimings passes = recon_->pass_timings();
        stats.pass_times = passes.available ? passes.passes : std::vector<bnr::PassTime>{};
        if (passes.available) {
            stats.passes = 0;
            for (const bnr::PassTime& p : passes.passes) stats.passes += p.dispatches;
        }
    }
    stats.error = error;
    if (out) {
        out->spp = source_->spp();
        out->reference_version = reference_version;
        out->settings = used;
        out->description = source_->describe();
        out->file_stem = source_->file_stem();
        published_source_ = source_version;
        published_recon_ = recon_version;
        published_reference_ = reference_version;
    }
    std::function<void()> notify;
    {
        std::lock_guard<std::mutex> shared(shared_mutex_);
        stats_ = stats;
        if (out) {
            out->id = (latest_ ? latest_->id : 0) + 1;
            latest_ = std::move(out);
            notify = on_publish_;
        }
    }
    if (notify) notify();
}

void Engine::set_on_publish(std::function<void()> fn) {
    std::lock_guard<std::mutex> shared(shared_mutex_);
    on_publish_ = std::move(fn);
}

}  // namespace bnr::viewer
