#include "bnr/reconstructor.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "bnr/error.hpp"
#include "bnr/pass_plan.hpp"
#include "device_functions.hpp"
#include "emission_inputs.hpp"
#include "gpu_resources.hpp"
#include "level_reuse.hpp"
#include "pass_timer.hpp"
#include "bnr_math.h"
#include "pipelines.hpp"

namespace bnr {

namespace {

constexpr VkFormat kRgba32f = VK_FORMAT_R32G32B32A32_SFLOAT;
constexpr VkFormat kR32f = VK_FORMAT_R32_SFLOAT;
constexpr std::uint32_t kGroupX = 32;  // local_size_x of every pass
constexpr std::uint32_t kGroupY = 8;  // local_size_y
constexpr std::uint32_t kSetsPerPool = 32;

// The host views a pair of descriptor sets is written for.
using ViewKey = std::array<VkImageView, 14>;
// The host's input views (level reuse: the same images as the previous record()).
using InputViews = std::array<VkImageView, 10>;

struct DescriptorPair {
    VkDescriptorSet sets[2] = {VK_NULL_HANDLE, VK_NULL_HANDLE};  // [0]: level ping 0 -> 1, [1]: 1 -> 0
};

void check_image(const ImageRef& ref, VkFormat format, const char* role, bool required) {
    if (!ref.present()) {
        if (required) throw Error(ErrorCode::InvalidArgument, std::string(role) + ": image is required but not given");
        return;
    }
    if (!ref.view) throw Error(ErrorCode::InvalidArgument, std::string(role) + ": image given without a view");
    if (ref.format != format)
        throw Error(ErrorCode::Unsupported, std::string(role) + ": format " + std::to_string(static_cast<int>(ref.format)) +
                                                " is not supported; use " +
                                                (format == kR32f ? "VK_FORMAT_R32_SFLOAT" : "VK_FORMAT_R32G32B32A32_SFLOAT"));
}

// One thread at a time inside a Reconstructor's record() or run(): they share its images, staging
// and descriptor caches. A second thread gets an Error instead of a data race; the same thread may
// nest (run() records).
class ExclusiveUse {
public:
    explicit ExclusiveUse(std::atomic<std::thread::id>& user) : user_(user) {
        std::thread::id none{};
        const std::thread::id me = std::this_thread::get_id();
        if (user_.load() == me) return;  // nested
        if (!user_.compare_exchange_strong(none, me))
            throw Error(ErrorCode::InvalidArgument,
                        "Reconstructor used from two threads at once: record() and run() of one Reconstructor must not "
                        "overlap (give each thread its own Reconstructor; they may share a Context)");
        owner_ = true;
    }
    ~ExclusiveUse() {
        if (owner_) user_.store(std::thread::id{});
    }
    ExclusiveUse(const ExclusiveUse&) = delete;
    ExclusiveUse& operator=(const ExclusiveUse&) = delete;

private:
    std::atomic<std::thread::id>& user_;
    bool owner_ = false;
};

}  // namespace

// Waits for run()'s fence, at most `timeout`: a timeout or a lost device is an Error saying so.
void wait_for_device(const DeviceFunctions& fn, VkDevice dev, VkFence fence, std::chrono::nanoseconds timeout,
                     const char* what) {
    const VkResult r = fn.vkWaitForFences(dev, 1, &fence, VK_TRUE, static_cast<std::uint64_t>(timeout.count()));
    if (r == VK_TIMEOUT)
        throw Error(ErrorCode::VulkanError,
                    std::string("Reconstructor::run: the device did not finish ") + what + " within " +
                        std::to_string(std::chrono::duration<double>(timeout).count()) +
                        " s (Reconstructor::set_wait_timeout); it may still be running: the next run() waits for it first");
    if (r == VK_ERROR_DEVICE_LOST)
        throw Error(ErrorCode::VulkanError, std::string("Reconstructor::run: the device was lost waiting for ") + what +
                                                " (VK_ERROR_DEVICE_LOST): nothing more can run on this Context; create a new one");
    check_vk(r, "vkWaitForFences");
}

struct FramePlan;

namespace {

// The gate tiles' buffer (shaders/gate_tiles.glsl): a header of 4 words, a mark and a list entry
// per 8 x 8 tile, then each level's count of listed tiles.
constexpr std::uint32_t kGateTile = 8;
constexpr std::uint32_t kGateTilesPerGroup = 4;
constexpr std::uint32_t kGateCountLevels = 16;  // levels whose tile counts are kept (deeper ones share the last)
constexpr std::uint32_t kGateCountUnknown = 0xffffffffu;
constexpr float kTileGatingFirstSpp = 4.0f;  // TileGating::Auto on a level not run yet: on from this N
VkDeviceSize gate_tiles_bytes(std::uint32_t w, std::uint32_t h) {
    const VkDeviceSize tiles = static_cast<VkDeviceSize>((w + kGateTile - 1) / kGateTile) * ((h + kGateTile - 1) / kGateTile);
    return (4 + 2 * tiles + kGateCountLevels) * sizeof(std::uint32_t);
}
VkDeviceSize gate_level_counts_offset(std::uint32_t w, std::uint32_t h) {
    return gate_tiles_bytes(w, h) - kGateCountLevels * sizeof(std::uint32_t);
}
// Device memory of the images a Reconstructor allocates (Reconstructor::Reconstructor and
// State::prepare_convenience allocate exactly these).
constexpr VkDeviceSize kRecordImages = 15;       // guide, aux, positions, 3 ping-pong pairs, risk (3), remap (2), fallback
constexpr VkDeviceSize kConvenienceImages = 13;  // run()'s nine inputs, colour and three debug outputs (+ spp, R32F)
VkDeviceSize record_path_bytes(std::uint32_t w, std::uint32_t h) {
    const VkDeviceSize px = static_cast<VkDeviceSize>(w) * h;
    const VkDeviceSize blocks = static_cast<VkDeviceSize>((w + BNR_BALANCE_BLOCK - 1) / BNR_BALANCE_BLOCK) *
                                ((h + BNR_BALANCE_BLOCK - 1) / BNR_BALANCE_BLOCK);
    return (kRecordImages * px + 5 * blocks) * 16 + gate_tiles_bytes(w, h);  // blocks: balance (2), noise match (3)
}
VkDeviceSize convenience_bytes(std::uint32_t w, std::uint32_t h) {
    const VkDeviceSize px = static_cast<VkDeviceSize>(w) * h;
    return kConvenienceImages * px * 16 + px * 4;
}

}  // namespace

struct Reconstructor::State {
    std::shared_ptr<Context> ctx;
    std::uint32_t width = 0;
    std::uint32_t height = 0;
    Pipelines pipes;
    GpuImage guide, aux, position_guide, level_a[2], level_b[2], level_c[2];
    GpuImage balance[2];  // the emission balance's block grid (ping-pong), read by the remap
    GpuImage origin, risk_pixel, allowance;  // scale selection by risk (risk.comp)
    GpuImage remap_value, remap_expected;    // the noise balance's inputs (remap.comp), then the fallback's scratch
    GpuImage fallback_base;                  // the input as rendered for the perceptual fallback (fallback.comp)
    GpuImage noise_match[3];                 // the noise match's block grids: residual, expected, gain (remap.comp)
    GpuImage dummy_rgba, dummy_r32;  // bound where the host gives no optional image
    // Level reuse (set_level_reuse): the cascade's state after its first `levels` levels in the
    // previous record(), for the next one to start from when only sigma changed.
    struct LevelCheckpoint {
        bool enabled = false;
        GpuImage a, b, c, risk, allowance;  // copies of level_a/b/c[levels % 2], risk_pixel, allowance
        bool valid = false;                 // once the previous record()'s commands have executed
        int levels = 0;
        InputViews views{};
        PushParams key{};
        int reused = 0;  // levels the last record() took from it
    } checkpoint;
    GpuBuffer mask;
    int mask_w = 0, mask_h = 0, mask_c = 0;
    GpuBuffer gate_tiles;  // the tiles each gated run recomputes (shaders/gate_tiles.glsl)
    // How many tiles each level listed in the last frame that ran it (kGateCountUnknown before),
    // copied from gate_tiles by the device; it chooses each level's tile gating (dispatch_passes).
    GpuBuffer gate_counts;
    TileGating tile_gating_mode = TileGating::Auto;
    int tile_gated_levels = 0;  // in the last record()
    std::vector<VkDescriptorPool> pools;
    std::uint32_t sets_left_in_pool = 0;
    std::map<ViewKey, DescriptorPair> descriptors;
    PassTimer timer;
    bool timing = false;
    bool run_is_recording = false;  // run() has begun the timed frame (its upload is timed too)
    std::atomic<std::thread::id> user{};  // the thread inside record() or run() (ExclusiveUse)
    std::chrono::nanoseconds wait_timeout = std::chrono::minutes(10);  // run()'s fence waits
    bool unfinished = false;  // run()'s last wait failed (timed out): the destructor does not wait again

    // Convenience path (run): device images for host data, staging, one command buffer.
    struct Convenience {
        GpuImage mean, m2, normal_depth, albedo, position, emission, emission_m2, converged_emission, host_mean, spp, color,
            out_mean, out_variance, out_debug;
        GpuBuffer upload, readback;  // the staging path only
        // The host's pixels go straight into mapped images and the results come straight out of
        // them (devices with unified memory, has_unified_memory): no staging copies.
        bool direct = false;
        HostTransfer transfer = HostTransfer::Automatic;  // what the next prepare_convenience() makes
        VkCommandPool pool = VK_NULL_HANDLE;
        VkCommandBuffer cmd = VK_NULL_HANDLE;
        VkFence fence = VK_NULL_HANDLE;
        bool ready = false;
    } conv;

    const DeviceFunctions& fn() const { return ctx->functions(); }
    std::size_t pixels() const { return static_cast<std::size_t>(width) * height; }
    void destroy(const Context& c);
    DescriptorPair& descriptor_pair(const Inputs& in, const Outputs& out);
    FramePlan plan_frame(const Inputs& in, const Outputs& out, const Settings& settings, int emission) const;
    void plan_level_reuse(const Inputs& in, FramePlan& frame);
    void copy_checkpoint(VkCommandBuffer cmd, const FramePlan& frame, bool save) const;
    void begin_frame(VkCommandBuffer cmd, const Inputs& in, const Outputs& out) const;
    void dispatch_passes(VkCommandBuffer cmd, const DescriptorPair& sets, FramePlan& frame);
    void end_frame(VkCommandBuffer cmd, const Inputs& in, const Outputs& out) const;
    void prepare_convenience();
    void make_convenience(const Context& c);
    void destroy_convenience(const Context& c);
};

// Takes the Context: a Reconstructor's objects left to the Context (Context::release_after) are
// destroyed after their State has let go of it.
void Reconstructor::State::destroy(const Context& c) {
    const DeviceFunctions& f = c.functions();
    VkDevice dev = c.device();
    destroy_convenience(c);
    for (VkDescriptorPool p : pools) f.vkDestroyDescriptorPool(dev, p, nullptr);
    pools.clear();
    for (GpuImage* img : {&guide, &aux, &position_guide, &level_a[0], &level_a[1], &level_b[0], &level_b[1], &level_c[0], &level_c[1],
                          &balance[0], &balance[1], &origin, &risk_pixel, &allowance, &remap_value, &remap_expected,
                          &fallback_base, &noise_match[0], &noise_match[1], &noise_match[2], &dummy_rgba, &dummy_r32,
                          &checkpoint.a, &checkpoint.b, &checkpoint.c, &checkpoint.risk, &checkpoint.allowance})
        destroy_image(c, *img);
    destroy_buffer(c, mask);
    destroy_buffer(c, gate_tiles);
    destroy_buffer(c, gate_counts);
    timer.destroy(c);
    destroy_pipelines(c, pipes);
}

Reconstructor::Reconstructor(std::shared_ptr<Context> context, std::uint32_t width, std::uint32_t height, const Mask& mask)
    : state_(std::make_unique<State>()) {
    if (!context) throw Error(ErrorCode::InvalidArgument, "Reconstructor: context is null");
    if (width == 0 || height == 0 || width > 16384 || height > 16384)
        throw Error(ErrorCode::InvalidArgument, "Reconstructor: size " + std::to_string(width) + "x" + std::to_string(height) +
                                                    " is out of range (1..16384 per side)");
    if (mask.width() <= 0 || mask.height() <= 0 || mask.channels() < 1 || mask.channels() > 4)
        throw Error(ErrorCode::InvalidArgument, "Reconstructor: the mask is empty or has an invalid channel count");
    State& s = *state_;
    s.ctx = std::move(context);
    s.ctx->release_finished();  // what earlier Reconstructors left running, if it has finished
    s.width = width;
    s.height = height;
    // Before any allocation: the record path's images (kRecordImages RGBA32F of the frame size, the
    // balance's block grids) must fit the device (lavapipe, for one, allocates lazily and would fail
    // later, in the middle of a frame).
    check_fits_device_memory(*s.ctx, record_path_bytes(width, height),
                             "Reconstructor " + std::to_string(width) + " x " + std::to_string(height));
    try {
        s.pipes = create_pipelines(*s.ctx);
        s.guide = create_storage_image(*s.ctx, width, height, kRgba32f);
        s.aux = create_storage_image(*s.ctx, width, height, kRgba32f);
        s.position_guide = create_storage_image(*s.ctx, width, height, kRgba32f);
        for (int i = 0; i < 2; ++i) {
            s.level_a[i] = create_storage_image(*s.ctx, width, height, kRgba32f);
            s.level_b[i] = create_storage_image(*s.ctx, width, height, kRgba32f);
            s.level_c[i] = create_storage_image(*s.ctx, width, height, kRgba32f);
        }
        for (GpuImage& img : s.balance)
            img = create_storage_image(*s.ctx, (width + BNR_BALANCE_BLOCK - 1) / BNR_BALANCE_BLOCK,
                                       (height + BNR_BALANCE_BLOCK - 1) / BNR_BALANCE_BLOCK, kRgba32f);
        for (GpuImage& img : s.noise_match)
            img = create_storage_image(*s.ctx, (width + BNR_BALANCE_BLOCK - 1) / BNR_BALANCE_BLOCK,
                                       (height + BNR_BALANCE_BLOCK - 1) / BNR_BALANCE_BLOCK, kRgba32f);
        s.origin = create_storage_image(*s.ctx, width, height, kRgba32f);
        s.risk_pixel = create_storage_image(*s.ctx, width, height, kRgba32f);
        s.allowance = create_storage_image(*s.ctx, width, height, kRgba32f);
        s.remap_value = create_storage_image(*s.ctx, width, height, kRgba32f);
        s.remap_expected = create_storage_image(*s.ctx, width, height, kRgba32f);
        s.fallback_base = create_storage_image(*s.ctx, width, height, kRgba32f);
        s.dummy_rgba = create_storage_image(*s.ctx, 1, 1, kRgba32f);
        s.dummy_r32 = create_storage_image(*s.ctx, 1, 1, kR32f);
        const auto& values = mask.values();
        s.mask = create_host_buffer(*s.ctx, values.size() * sizeof(float), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
        std::memcpy(s.mask.mapped, values.data(), values.size() * sizeof(float));
        s.gate_tiles = create_device_buffer(*s.ctx, gate_tiles_bytes(width, height),
                                            VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT |
                                                VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
        s.gate_counts = create_host_buffer(*s.ctx, kGateCountLevels * sizeof(std::uint32_t), VK_BUFFER_USAGE_TRANSFER_DST_BIT);
        std::fill_n(static_cast<std::uint32_t*>(s.gate_counts.mapped), kGateCountLevels, kGateCountUnknown);
        s.mask_w = mask.width();
        s.mask_h = mask.height();
        s.mask_c = mask.channels();
    } catch (...) {
        s.destroy(*s.ctx);
        throw;
    }
}

Reconstructor::~Reconstructor() {
    if (!state_) return;
    State& s = *state_;
    if (s.conv.ready) {
        // The last run()'s submission, waited for at most the wait timeout (not at all after a
        // run() whose wait timed out). Still running: its objects go to the Context, which
        // destroys them once it has finished; destroying them now would be undefined.
        const std::chrono::nanoseconds wait = s.unfinished ? std::chrono::nanoseconds{0} : s.wait_timeout;
        const VkResult r = s.fn().vkWaitForFences(s.ctx->device(), 1, &s.conv.fence, VK_TRUE,
                                                  static_cast<std::uint64_t>(wait.count()));
        if (r == VK_TIMEOUT) {
            std::shared_ptr<State> left(std::move(state_));
            const std::shared_ptr<Context> ctx = std::move(left->ctx);  // no cycle: the Context keeps `left`
            ctx->release_after(left->conv.fence, left->wait_timeout, [left](const Context& c) { left->destroy(c); });
            return;
        }
    }
    s.destroy(*s.ctx);
}

std::uint32_t Reconstructor::width() const { return state_->width; }
std::uint32_t Reconstructor::height() const { return state_->height; }

DescriptorPair& Reconstructor::State::descriptor_pair(const Inputs& in, const Outputs& out) {
    ViewKey key = {in.mean.view, in.second_moment.view, in.normal_depth.view, in.albedo.view, in.position.view,
                   in.spp_image.view, out.color.view, out.mean.view, out.variance.view, in.emission.view,
                   in.emission_second_moment.view, in.converged_emission.view, in.host_mean.view, out.debug.view};
    auto it = descriptors.find(key);
    if (it != descriptors.end()) return it->second;

    VkDevice dev = ctx->device();
    if (sets_left_in_pool < 2) {
        VkDescriptorPoolSize sizes[2] = {{VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, kSetsPerPool * (kBindingCount - kBufferBindings)},
                                         {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kSetsPerPool * kBufferBindings}};
        VkDescriptorPoolCreateInfo dpci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
        dpci.maxSets = kSetsPerPool;
        dpci.poolSizeCount = 2;
        dpci.pPoolSizes = sizes;
        VkDescriptorPool pool = VK_NULL_HANDLE;
        check_vk(fn().vkCreateDescriptorPool(dev, &dpci, nullptr, &pool), "vkCreateDescriptorPool");
        pools.push_back(pool);
        sets_left_in_pool = kSetsPerPool;
    }
    DescriptorPair pair;
    VkDescriptorSetLayout layouts[2] = {pipes.set_layout, pipes.set_layout};
    VkDescriptorSetAllocateInfo dsai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    dsai.descriptorPool = pools.back();
    dsai.descriptorSetCount = 2;
    dsai.pSetLayouts = layouts;
    check_vk(fn().vkAllocateDescriptorSets(dev, &dsai, pair.sets), "vkAllocateDescriptorSets");
    sets_left_in_pool -= 2;

    auto view_or = [](const ImageRef& r, const GpuImage& fallback) { return r.present() ? r.view : fallback.view; };
    for (int variant = 0; variant < 2; ++variant) {
        VkImageView views[kBindingCount] = {};
        views[kMeanIn] = in.mean.view;
        views[kSecondMomentIn] = in.second_moment.view;
        views[kNormalDepthIn] = in.normal_depth.view;
        views[kAlbedoIn] = view_or(in.albedo, dummy_rgba);
        views[kPositionIn] = view_or(in.position, dummy_rgba);
        views[kPositionGuide] = position_guide.view;
        views[kSppIn] = view_or(in.spp_image, dummy_r32);
        views[kGuide] = guide.view;
        views[kAux] = aux.view;
        int src = variant;
        int dst = 1 - variant;
        views[kLevelAIn] = level_a[src].view;
        views[kLevelBIn] = level_b[src].view;
        views[kLevelAOut] = level_a[dst].view;
        views[kLevelBOut] = level_b[dst].view;
        views[kLevelCIn] = level_c[src].view;
        views[kLevelCOut] = level_c[dst].view;
        views[kColorOut] = out.color.view;
        views[kMeanOut] = view_or(out.mean, dummy_rgba);
        views[kVarianceOut] = view_or(out.variance, dummy_rgba);
        views[kEmissionIn] = view_or(in.emission, dummy_rgba);
        views[kEmissionSecondMomentIn] = view_or(in.emission_second_moment, dummy_rgba);
        views[kConvergedEmissionIn] = view_or(in.converged_emission, dummy_rgba);
        views[kHostMeanIn] = view_or(in.host_mean, dummy_rgba);
        views[kBalanceIn] = balance[src].view;
        views[kBalanceOut] = balance[dst].view;
        views[kOrigin] = origin.view;
        views[kRiskPixel] = risk_pixel.view;
        views[kAllowance] = allowance.view;
        views[kDebugOut] = view_or(out.debug, dummy_rgba);
        views[kRemapValue] = remap_value.view;
        views[kRemapExpected] = remap_expected.view;
        views[kFallbackBase] = fallback_base.view;
        views[kNoiseMatchResidual] = noise_match[0].view;
        views[kNoiseMatchExpected] = noise_match[1].view;
        views[kNoiseMatchGain] = noise_match[2].view;

        VkDescriptorImageInfo image_infos[kBindingCount] = {};
        VkWriteDescriptorSet writes[kBindingCount] = {};
        const VkDescriptorBufferInfo mask_info{mask.buffer, 0, VK_WHOLE_SIZE};
        const VkDescriptorBufferInfo gate_tiles_info{gate_tiles.buffer, 0, VK_WHOLE_SIZE};
        for (std::uint32_t b = 0; b < kBindingCount; ++b) {
            writes[b].sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
            writes[b].dstSet = pair.sets[variant];
            writes[b].dstBinding = b;
            writes[b].descriptorCount = 1;
            writes[b].descriptorType = binding_type(b);
            if (b == kMask || b == kGateTiles) {
                writes[b].pBufferInfo = b == kMask ? &mask_info : &gate_tiles_info;
            } else {
                image_infos[b] = {VK_NULL_HANDLE, views[b], VK_IMAGE_LAYOUT_GENERAL};
                writes[b].pImageInfo = &image_infos[b];
            }
        }
        fn().vkUpdateDescriptorSets(dev, kBindingCount, writes, 0, nullptr);
    }
    return descriptors.emplace(key, pair).first->second;
}

void Reconstructor::forget_image_views() {
    State& s = *state_;
    for (VkDescriptorPool p : s.pools) s.fn().vkDestroyDescriptorPool(s.ctx->device(), p, nullptr);
    s.pools.clear();
    s.sets_left_in_pool = 0;
    s.descriptors.clear();
    s.checkpoint.valid = false;  // new views may reuse the old handles: nothing is taken from before
}

namespace {

// The host's images, in the order their barriers are recorded.
std::array<const ImageRef*, 10> input_images(const Inputs& in) {
    return {&in.mean, &in.second_moment, &in.normal_depth, &in.albedo, &in.position, &in.spp_image,
            &in.emission, &in.emission_second_moment, &in.converged_emission, &in.host_mean};
}
std::array<const ImageRef*, 4> output_images(const Outputs& out) { return {&out.color, &out.mean, &out.variance, &out.debug}; }

VkImageMemoryBarrier layout_barrier(VkImage image, VkImageLayout from, VkImageLayout to, VkAccessFlags src_access,
                                    VkAccessFlags dst_access) {
    VkImageMemoryBarrier b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
    b.srcAccessMask = src_access;
    b.dstAccessMask = dst_access;
    b.oldLayout = from;
    b.newLayout = to;
    b.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.image = image;
    b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    return b;
}

// Checks the host's images and sample count (throws bnr::Error); returns the emission inputs' bits.
int validate_frame(const Inputs& in, const Outputs& out) {
    check_image(in.mean, kRgba32f, "Inputs::mean", true);
    check_image(in.second_moment, kRgba32f, "Inputs::second_moment", true);
    check_image(in.normal_depth, kRgba32f, "Inputs::normal_depth", true);
    check_image(in.albedo, kRgba32f, "Inputs::albedo", false);
    check_image(in.position, kRgba32f, "Inputs::position", false);
    check_image(in.spp_image, kR32f, "Inputs::spp_image", false);
    check_image(in.emission, kRgba32f, "Inputs::emission", false);
    check_image(in.emission_second_moment, kRgba32f, "Inputs::emission_second_moment", false);
    check_image(in.converged_emission, kRgba32f, "Inputs::converged_emission", false);
    check_image(in.host_mean, kRgba32f, "Inputs::host_mean", false);
    const int emission = emission_inputs(in.emission.present(), in.emission_second_moment.present(),
                                         in.converged_emission.present(), "Inputs");
    check_image(out.color, kRgba32f, "Outputs::color", true);
    check_image(out.mean, kRgba32f, "Outputs::mean", false);
    check_image(out.variance, kRgba32f, "Outputs::variance", false);
    check_image(out.debug, kRgba32f, "Outputs::debug", false);
    const bool per_pixel_spp = in.spp_image.present();
    if (!per_pixel_spp && !(std::isfinite(in.spp) && in.spp >= 1.0f))
        throw Error(ErrorCode::InvalidArgument, "Inputs::spp: the sample count N must be finite and >= 1, got " + std::to_string(in.spp));
    if (per_pixel_spp && !(std::isfinite(in.spp_lower_bound) && in.spp_lower_bound >= 1.0f))
        throw Error(ErrorCode::InvalidArgument,
                    "Inputs::spp_lower_bound must be finite and >= 1, got " + std::to_string(in.spp_lower_bound));
    return emission;
}

}  // namespace

// What one frame's passes are: the push constants they share (each pass then sets its level, step
// and stage), the number of levels, and which optional passes run.
struct FramePlan {
    PushParams p{};
    PassPlan plan;
    bool risk = false;
    int balance_levels = 0;  // the emission balance's cascade levels (0: no emission balance)
    int noise_levels = 0;    // the noise balance's (0: none)
    bool fallback = false;   // the perceptual fallback runs (fallback.comp)
    bool fallback_scale = false;  // and gives the image its total back (not with the uniform marginal)
    bool energy_limit = false;    // the output's total stays near the input's (Settings::energy_tolerance)
    bool local_variance = false;  // local_variance.comp runs; the remap takes its variance where the kernel's disagrees
    int noise_match_radius = -1;  // the noise match's window radius in blocks (-1: off)
    int reused_levels = 0;  // level reuse: the first levels, taken from the checkpoint
    int saved_levels = 0;   // the checkpoint is taken after this many levels (0: not)
};

FramePlan Reconstructor::State::plan_frame(const Inputs& in, const Outputs& out, const Settings& settings, int emission) const {
    FramePlan f;
    const bool per_pixel_spp = in.spp_image.present();
    f.plan = plan_passes(settings, per_pixel_spp ? in.spp_lower_bound : in.spp);
    PushParams& p = f.p;
    p.width = static_cast<std::int32_t>(width);
    p.height = static_cast<std::int32_t>(height);
    p.spp = per_pixel_spp ? in.spp_lower_bound : in.spp;
    p.sigma0 = settings.sigma0;
    p.sigma_exponent = settings.sigma_exponent;
    p.spp_lower_bound = per_pixel_spp ? in.spp_lower_bound : in.spp;
    p.normal_power = settings.edges.normal_power;
    p.depth_sigma = settings.edges.depth_sigma;
    p.albedo_sigma = settings.edges.albedo_sigma;
    p.color_sigma = settings.edges.color_sigma;
    const bool within = settings.variance_estimate == VarianceEstimate::WithinPixel;
    f.risk = settings.scale_selection == ScaleSelection::Risk;
    f.balance_levels = emission == (kEmissionOfFrame | kEmissionConverged) ? settings.emission_balance_levels : 0;
    p.flags = (per_pixel_spp ? kFlagSppImage : 0) | (in.albedo.present() ? kFlagAlbedo : 0) |
              (settings.residual_variance_correction ? kFlagVarianceCorrection : 0) |
              (in.position.present() ? kFlagPosition : 0) | (in.host_mean.present() ? kFlagHostMean : 0) |
              (within ? kFlagVarianceWithin : 0) |
              // The third level image costs a load per tap: filter it only where something reads it.
              ((within || settings.channel_mode == ChannelMode::Matched) ? kFlagSquaredMeans : 0) |
              (f.balance_levels > 0 ? kFlagEmissionBalance : 0) | (f.risk ? kFlagRisk : 0) |
              (f.risk && settings.residual_variance_correction && settings.residual_bias_correction ? kFlagBiasCorrection : 0);
    // The noise balance needs non-negative values to scale: not with the uniform marginal.
    f.noise_levels = settings.marginal == Marginal::Uniform ? 0 : settings.noise_balance_levels;
    p.mask_width = mask_w;
    p.mask_height = mask_h;
    p.mask_channels = mask_c;
    // Wrapped here: the remap wraps texel coordinates through a float quotient, exact below 2^24.
    const auto wrap = [](std::int32_t offset, int size) {
        const std::int64_t m = static_cast<std::int64_t>(size);
        return static_cast<std::int32_t>(((static_cast<std::int64_t>(offset) % m) + m) % m);
    };
    p.mask_offset_x = wrap(settings.mask_offset_x, mask_w);
    p.mask_offset_y = wrap(settings.mask_offset_y, mask_h);
    p.plane_sigma = settings.edges.plane_sigma;
    p.firefly_ratio = settings.firefly_ratio;
    // Terms that are off are compiled out (specialization constants): llvmpipe would run them masked.
    // The firefly test: at every N, or (FireflyScope::SingleSample) only where a pixel's N < 2, so
    // not at all for a uniform N >= 2.
    const bool firefly_always = settings.firefly_scope == FireflyScope::Always;
    if (settings.firefly_ratio > 0.0f && (firefly_always || per_pixel_spp || p.spp < 2.0f)) p.flags |= kFlagFirefly;
    if (settings.firefly_ratio > 0.0f && firefly_always) p.flags |= kFlagFireflyAlways;
    if (settings.edges.color_sigma > 0.0f) p.flags |= kFlagColorWeight;
    p.marginal = settings.marginal == Marginal::Uniform ? BNR_MARGINAL_UNIFORM
                 : settings.marginal == Marginal::Power ? BNR_MARGINAL_POWER
                                                        : BNR_MARGINAL_LOGNORMAL;
    p.emission_semantics = settings.emission_semantics == EmissionSemantics::Exact         ? BNR_EMISSION_EXACT
                           : settings.emission_semantics == EmissionSemantics::SquaredOnly ? BNR_EMISSION_SQUARED
                                                                                           : BNR_EMISSION_INDEPENDENT;
    p.risk_tolerance = settings.risk_tolerance;
    // The fallback compares bnr's output with the input as rendered; a host's own mean is not bnr's
    // filter, so there it does not run.
    f.fallback = settings.fallback_window > 0 && !in.host_mean.present();
    p.fallback_radius = f.fallback ? settings.fallback_window / 2 : 0;
    p.fallback_confidence = settings.fallback_confidence;
    if (f.fallback) p.flags |= kFlagFallback;
    f.fallback_scale = f.fallback && settings.marginal != Marginal::Uniform;
    // The energy limit compares the output with the input as rendered; a host's own mean is the
    // host's, and its energy too.
    f.energy_limit = settings.energy_tolerance > 0.0f && !in.host_mean.present();
    p.energy_tolerance = f.energy_limit ? settings.energy_tolerance : 0.0f;
    f.local_variance = settings.local_variance_ratio > 0.0f;
    p.local_variance_ratio = f.local_variance ? settings.local_variance_ratio : 0.0f;
    if (f.local_variance) p.flags |= kFlagLocalVariance;
    // The noise match compares the input with bnr's filtered mean; a host's own mean is not it.
    f.noise_match_radius = settings.noise_match_blocks > 0 && !in.host_mean.present() ? settings.noise_match_blocks / 2 : -1;
    if (f.noise_match_radius >= 0) p.flags |= kFlagNoiseMatch;
    // The channel mode, the emission inputs and the outputs as flags: what is off is compiled out.
    p.flags |= (settings.channel_mode == ChannelMode::Shared ? kFlagChannelsShared : 0) |
               (settings.channel_mode == ChannelMode::Decorrelated ? kFlagChannelsDecorrelated : 0) |
               ((emission & kEmissionOfFrame) ? kFlagFrameEmission : 0) |
               ((emission & kEmissionConverged) ? kFlagConvergedEmission : 0) | (out.mean.present() ? kFlagWriteMean : 0) |
               (out.variance.present() ? kFlagWriteVariance : 0) | (out.debug.present() ? kFlagWriteDebug : 0);

    return f;
}

// Level reuse: which of the frame's first levels come from the checkpoint, and after which it is
// taken anew (the deepest level that is full for this frame's sigma, when deeper than what was
// taken). Without a per-pixel N only: sigma is then one value for the whole frame.
void Reconstructor::State::plan_level_reuse(const Inputs& in, FramePlan& frame) {
    LevelCheckpoint& k = checkpoint;
    k.reused = 0;
    if (!k.enabled) return;
    const InputViews views = {in.mean.view,     in.second_moment.view,          in.normal_depth.view,      in.albedo.view,
                              in.position.view, in.spp_image.view,              in.emission.view,          in.emission_second_moment.view,
                              in.converged_emission.view, in.host_mean.view};
    const PushParams key = cascade_key(frame.p);
    const int full = in.spp_image.present() ? 0 : std::min(surely_full_levels(frame.plan.max_kernel_variance), frame.plan.dispatched_levels);
    if (in.same_as_previous && k.valid && k.levels > 0 && k.levels <= full && views == k.views && same_cascade(key, k.key))
        frame.reused_levels = k.levels;
    if (full > frame.reused_levels) frame.saved_levels = full;
    if (frame.saved_levels > 0) {
        k.levels = frame.saved_levels;
    } else if (frame.reused_levels == 0) {
        k.levels = 0;
    }
    k.valid = k.levels > 0;
    k.views = views;
    k.key = key;
    k.reused = frame.reused_levels;
}

// The checkpoint's images from the cascade's (save) or back into it, after `levels` levels: the
// result is then in ping levels % 2. Only what the frame's levels read is copied.
void Reconstructor::State::copy_checkpoint(VkCommandBuffer cmd, const FramePlan& frame, bool save) const {
    const int levels = save ? frame.saved_levels : frame.reused_levels;
    const int ping = levels % 2;
    std::vector<std::pair<const GpuImage*, const GpuImage*>> pairs = {{&level_a[ping], &checkpoint.a}, {&level_b[ping], &checkpoint.b}};
    if (frame.p.flags & kFlagSquaredMeans) pairs.push_back({&level_c[ping], &checkpoint.c});
    if (frame.risk) {
        pairs.push_back({&risk_pixel, &checkpoint.risk});
        pairs.push_back({&allowance, &checkpoint.allowance});
    }
    // The checkpoint rests in TRANSFER_SRC_OPTIMAL; the cascade's images are in GENERAL and go back
    // to it. A save discards the checkpoint's old contents, a reuse the cascade's (every texel is
    // written), so both start from UNDEFINED. Before: the levels' (or prepare's) writes and the
    // previous frame's copies are done.
    const VkImageLayout src_optimal = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, dst_optimal = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
    std::vector<VkImageMemoryBarrier> before, after;
    for (const auto& pr : pairs) {
        const GpuImage& cascade = *pr.first;
        const GpuImage& kept = *pr.second;
        if (save) {
            before.push_back(layout_barrier(cascade.image, VK_IMAGE_LAYOUT_GENERAL, src_optimal, VK_ACCESS_SHADER_WRITE_BIT,
                                            VK_ACCESS_TRANSFER_READ_BIT));
            before.push_back(layout_barrier(kept.image, VK_IMAGE_LAYOUT_UNDEFINED, dst_optimal, 0, VK_ACCESS_TRANSFER_WRITE_BIT));
            after.push_back(layout_barrier(cascade.image, src_optimal, VK_IMAGE_LAYOUT_GENERAL, 0,
                                           VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT));
            after.push_back(layout_barrier(kept.image, dst_optimal, src_optimal, VK_ACCESS_TRANSFER_WRITE_BIT, VK_ACCESS_TRANSFER_READ_BIT));
        } else {
            before.push_back(layout_barrier(cascade.image, VK_IMAGE_LAYOUT_UNDEFINED, dst_optimal, VK_ACCESS_SHADER_WRITE_BIT,
                                            VK_ACCESS_TRANSFER_WRITE_BIT));
            after.push_back(layout_barrier(cascade.image, dst_optimal, VK_IMAGE_LAYOUT_GENERAL, VK_ACCESS_TRANSFER_WRITE_BIT,
                                           VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT));
        }
    }
    fn().vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                              VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, nullptr, 0, nullptr, static_cast<std::uint32_t>(before.size()),
                              before.data());
    VkImageCopy region{};
    region.srcSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.dstSubresource = region.srcSubresource;
    region.extent = {width, height, 1};
    for (const auto& pr : pairs) {
        const GpuImage& from = save ? *pr.first : *pr.second;
        const GpuImage& to = save ? *pr.second : *pr.first;
        fn().vkCmdCopyImage(cmd, from.image, src_optimal, to.image, dst_optimal, 1, &region);
    }
    fn().vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                              0, 0, nullptr, 0, nullptr, static_cast<std::uint32_t>(after.size()), after.data());
}

// Host images -> GENERAL after whatever the host did with them; bnr's own from UNDEFINED (their
// contents are rewritten every frame), after a previous record()'s writes.
void Reconstructor::State::begin_frame(VkCommandBuffer cmd, const Inputs& in, const Outputs& out) const {
    std::vector<VkImageMemoryBarrier> barriers;
    for (const ImageRef* r : input_images(in))
        if (r->present())
            barriers.push_back(layout_barrier(r->image, r->layout, VK_IMAGE_LAYOUT_GENERAL, VK_ACCESS_MEMORY_WRITE_BIT,
                                              VK_ACCESS_SHADER_READ_BIT));
    for (const ImageRef* r : output_images(out))
        if (r->present())
            barriers.push_back(layout_barrier(r->image, r->layout, VK_IMAGE_LAYOUT_GENERAL, VK_ACCESS_MEMORY_WRITE_BIT,
                                              VK_ACCESS_SHADER_WRITE_BIT));
    fn().vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr, 0,
                              nullptr, static_cast<std::uint32_t>(barriers.size()), barriers.data());
    barriers.clear();
    for (const GpuImage* img : {&guide, &aux, &position_guide, &level_a[0], &level_a[1], &level_b[0], &level_b[1], &level_c[0],
                                &level_c[1], &balance[0], &balance[1], &origin, &risk_pixel, &allowance, &remap_value,
                                &remap_expected, &fallback_base, &noise_match[0], &noise_match[1], &noise_match[2], &dummy_rgba,
                                &dummy_r32})
        barriers.push_back(layout_barrier(img->image, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_GENERAL, VK_ACCESS_SHADER_WRITE_BIT,
                                          VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT));
    // (The previous frame's checkpoint copies, level reuse, read some of them on the transfer stage.)
    fn().vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                              VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr, 0, nullptr,
                              static_cast<std::uint32_t>(barriers.size()), barriers.data());
}

// Every pass of the frame, each dispatch followed by a barrier (and a timestamp with pass timing).
void Reconstructor::State::dispatch_passes(VkCommandBuffer cmd, const DescriptorPair& sets, FramePlan& frame) {
    State& s = *this;
    const DeviceFunctions& fn = s.fn();
    PushParams& p = frame.p;
    const PassPlan& plan = frame.plan;
    const bool risk = frame.risk;
    const int balance_levels = frame.balance_levels;
    const int noise_levels = frame.noise_levels;
    const std::uint32_t gx = (s.width + kGroupX - 1) / kGroupX;
    const std::uint32_t gy = (s.height + kGroupY - 1) / kGroupY;
    VkMemoryBarrier between{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    between.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
    between.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
    const char* pass_name = "";  // what the next dispatches are timed as
    auto bind = [&](Pass pass, VkDescriptorSet set) {
        const std::int32_t stage = pass == Pass::Fallback ? p.fallback_stage
                                   : pass == Pass::EmissionBalance || pass == Pass::Remap ? p.balance_stage
                                                                                         : -1;
        fn.vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_for(*s.ctx, s.pipes, pass, p.flags, p.normal_power, stage));
        fn.vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, s.pipes.layout, 0, 1, &set, 0, nullptr);
        fn.vkCmdPushConstants(cmd, s.pipes.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(PushParams), &p);
    };
    auto barrier_after = [&](VkPipelineStageFlags src, VkPipelineStageFlags dst, const VkMemoryBarrier& b) {
        fn.vkCmdPipelineBarrier(cmd, src, dst, 0, 1, &b, 0, nullptr, 0, nullptr);
        if (s.timing) s.timer.mark(*s.ctx, cmd, pass_name);
    };
    auto dispatch_grid = [&](Pass pass, VkDescriptorSet set, std::uint32_t x, std::uint32_t y) {
        bind(pass, set);
        fn.vkCmdDispatch(cmd, x, y, 1);
        barrier_after(VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, between);
    };
    auto dispatch = [&](Pass pass, VkDescriptorSet set) { dispatch_grid(pass, set, gx, gy); };

    // A balance's cascade on the block grid (shaders/emission_balance.comp): P base, K^T at steps
    // 2^(L-1) ... 1, the ratio, K at steps 1 ... 2^(L-1): 2L + 2 dispatches from descriptor variant
    // `variant`, which is left at the variant that reads the result.
    auto balance_cascade = [&](int levels, int& variant) {
        const std::uint32_t bx = (s.balance[0].width + kGroupX - 1) / kGroupX;
        const std::uint32_t by = (s.balance[0].height + kGroupY - 1) / kGroupY;
        auto stage = [&](int which, int step) {
            p.balance_stage = which;
            p.step_px = step;
            dispatch_grid(Pass::EmissionBalance, sets.sets[variant], bx, by);
            variant = 1 - variant;
        };
        stage(BNR_BALANCE_DOWNSAMPLE, 0);
        for (int i = 0; i < levels; ++i) stage(BNR_BALANCE_SPREAD_CONVERGED, 1 << (levels - 1 - i));
        stage(BNR_BALANCE_RATIO, 0);
        for (int i = 0; i < levels; ++i) stage(BNR_BALANCE_SPREAD_RATIO, 1 << i);
        p.balance_stage = 0;
    };
    // The emission balance, starting on the variant that leaves its gains where the remap reads.
    if (balance_levels > 0) {
        pass_name = "emission balance";
        int variant = plan.dispatched_levels % 2;
        balance_cascade(balance_levels, variant);
    }
    p.level = 0;
    p.step_px = 0;
    pass_name = "prepare";
    dispatch(Pass::Prepare, sets.sets[1]);  // variant 1 writes ping 0
    if (frame.local_variance) {
        pass_name = "local variance";
        dispatch(Pass::LocalVariance, sets.sets[0]);  // variant 0 reads ping 0
    }
    static const char* const kLevelNames[16][4] = {
#define BNR_LEVEL_NAMES(i) {"level " #i, "level " #i " trial", "level " #i " risk", "level " #i " tiles"}
        BNR_LEVEL_NAMES(0),  BNR_LEVEL_NAMES(1),  BNR_LEVEL_NAMES(2),  BNR_LEVEL_NAMES(3),
        BNR_LEVEL_NAMES(4),  BNR_LEVEL_NAMES(5),  BNR_LEVEL_NAMES(6),  BNR_LEVEL_NAMES(7),
        BNR_LEVEL_NAMES(8),  BNR_LEVEL_NAMES(9),  BNR_LEVEL_NAMES(10), BNR_LEVEL_NAMES(11),
        BNR_LEVEL_NAMES(12), BNR_LEVEL_NAMES(13), BNR_LEVEL_NAMES(14), BNR_LEVEL_NAMES(15)};
#undef BNR_LEVEL_NAMES
    auto level_pass = [&](int level, bool trial, bool tile_gating) {
        pass_name = kLevelNames[std::min(level, 15)][trial ? 1 : 0];
        p.level = level;
        p.step_px = 1 << level;
        p.flags = trial ? (p.flags | kFlagTrial) : (p.flags & ~kFlagTrial);
        p.flags = tile_gating ? (p.flags | kFlagTileGating) : (p.flags & ~kFlagTileGating);
        dispatch(Pass::Atrous, sets.sets[level % 2]);
    };
    // With scale selection by risk, gate_tiles.comp lists the tiles where an allowance that the
    // level's taps read changed (shaders/gate_tiles.glsl) and writes an indirect dispatch's size;
    // their count goes to gate_counts for the next frame. With tile gating the trial run wrote the
    // level's result and the gated run recomputes only those tiles, else every pixel. Tile gating
    // pays where at most half the tiles are listed; each level takes it when the last frame's run
    // of that level listed no more (and, before any, from N = 4).
    const std::uint32_t tiles_x = (s.width + kGateTile - 1) / kGateTile;
    const std::uint32_t tiles_y = (s.height + kGateTile - 1) / kGateTile;
    const std::uint64_t tiles = static_cast<std::uint64_t>(tiles_x) * tiles_y;
    auto tile_gating_for = [&](int level) {
        if (s.tile_gating_mode != TileGating::Auto) return s.tile_gating_mode == TileGating::On;
        // A hint only (the output is the same either way): a frame still in flight may be writing it.
        const volatile std::uint32_t* counts = static_cast<const volatile std::uint32_t*>(s.gate_counts.mapped);
        const std::uint32_t listed = counts[std::min<std::uint32_t>(static_cast<std::uint32_t>(level), kGateCountLevels - 1)];
        // Not run yet: on from N = 4 (below, noise changes some allowance nearly everywhere).
        if (listed == kGateCountUnknown) return p.spp >= kTileGatingFirstSpp;
        return 2 * static_cast<std::uint64_t>(listed) <= tiles;
    };
    VkMemoryBarrier to_indirect = between;
    to_indirect.dstAccessMask |= VK_ACCESS_INDIRECT_COMMAND_READ_BIT;
    auto gated_level_pass = [&](int level, bool tile_gating) {
        pass_name = kLevelNames[std::min(level, 15)][3];
        bind(Pass::GateTiles, sets.sets[0]);
        fn.vkCmdDispatch(cmd, (tiles_x + kGroupX - 1) / kGroupX, (tiles_y + kGroupY - 1) / kGroupY, 1);
        barrier_after(VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT,
                      to_indirect);
        pass_name = kLevelNames[std::min(level, 15)][0];
        p.flags &= ~kFlagTrial;
        if (tile_gating) {
            p.flags |= kFlagTileGating;
            bind(Pass::Atrous, sets.sets[level % 2]);
            static_assert(kGroupX == kGateTile * kGateTilesPerGroup && kGroupY == kGateTile, "four gate tiles per workgroup");
            fn.vkCmdDispatchIndirect(cmd, s.gate_tiles.buffer, 0);
        } else {
            p.flags &= ~kFlagTileGating;
            bind(Pass::Atrous, sets.sets[level % 2]);
            fn.vkCmdDispatch(cmd, gx, gy, 1);
        }
        // (The next trial run rewrites the dispatch's size: the barrier waits for its read too.)
        barrier_after(VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                      between);
        p.flags &= ~kFlagTileGating;
    };
    // After the levels: each level's count of listed tiles to gate_counts, for the next frame.
    auto copy_gate_counts = [&]() {
        VkMemoryBarrier to_copy{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        to_copy.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
        to_copy.dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
        fn.vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &to_copy, 0, nullptr, 0,
                                nullptr);
        // Only the levels this frame ran: the others' slots keep the last frame's that ran them.
        const VkDeviceSize first = std::min<std::uint32_t>(static_cast<std::uint32_t>(frame.reused_levels), kGateCountLevels - 1);
        const VkDeviceSize last = std::min<std::uint32_t>(static_cast<std::uint32_t>(plan.dispatched_levels - 1), kGateCountLevels - 1);
        const VkDeviceSize word = sizeof(std::uint32_t);
        const VkBufferCopy counts{gate_level_counts_offset(s.width, s.height) + first * word, first * word, (last - first + 1) * word};
        fn.vkCmdCopyBuffer(cmd, s.gate_tiles.buffer, s.gate_counts.buffer, 1, &counts);
        // The host reads them at a later record(); the next frame's passes write gate_tiles again.
        VkMemoryBarrier after_copy{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        after_copy.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        after_copy.dstAccessMask = VK_ACCESS_HOST_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
        fn.vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT,
                                VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_HOST_BIT, 0, 1,
                                &after_copy, 0, nullptr, 0, nullptr);
    };
    s.tile_gated_levels = 0;
    if (frame.reused_levels > 0) {
        pass_name = "level reuse";
        copy_checkpoint(cmd, frame, false);
        if (s.timing) s.timer.mark(*s.ctx, cmd, pass_name);
    }
    for (int level = frame.reused_levels; level < plan.dispatched_levels; ++level) {
        if (risk) {
            // Every level checks itself: a trial run for its risk, the allowances that risk gives
            // (risk.comp), then the level again with them.
            const bool tile_gating = tile_gating_for(level);
            s.tile_gated_levels += tile_gating ? 1 : 0;
            level_pass(level, true, tile_gating);
            pass_name = kLevelNames[std::min(level, 15)][2];
            p.flags &= ~kFlagTileGating;
            dispatch(Pass::Risk, sets.sets[0]);
            gated_level_pass(level, tile_gating);
        } else {
            level_pass(level, false, false);
        }
        if (level + 1 == frame.saved_levels) {
            pass_name = "level checkpoint";
            copy_checkpoint(cmd, frame, true);
            if (s.timing) s.timer.mark(*s.ctx, cmd, pass_name);
        }
    }
    if (risk && plan.dispatched_levels > frame.reused_levels) copy_gate_counts();
    p.level = plan.dispatched_levels;
    p.step_px = 0;
    if (noise_levels > 0) p.flags |= kFlagNoiseBalance;
    // The noise match (remap.comp's first stages, on the block grid): each block's residual and
    // expected residual, then the window's ratio, which the remap reads.
    if (frame.noise_match_radius >= 0) {
        pass_name = "noise match";
        const std::uint32_t bx = (s.noise_match[0].width + kGroupX - 1) / kGroupX;
        const std::uint32_t by = (s.noise_match[0].height + kGroupY - 1) / kGroupY;
        p.balance_stage = BNR_NOISE_MATCH_BLOCKS;
        dispatch_grid(Pass::Remap, sets.sets[plan.dispatched_levels % 2], bx, by);
        p.balance_stage = BNR_NOISE_MATCH_WINDOW;
        p.step_px = frame.noise_match_radius;
        dispatch_grid(Pass::Remap, sets.sets[plan.dispatched_levels % 2], bx, by);
        p.step_px = 0;
    }
    p.balance_stage = BNR_NOISE_MATCH_REMAP;
    pass_name = "remap";
    dispatch(Pass::Remap, sets.sets[plan.dispatched_levels % 2]);
    // The noise balance (emission_balance.comp on the remap's values): the same block stages as the
    // emission balance, then the colour corrected at full resolution.
    if (noise_levels > 0) {
        pass_name = "noise balance";
        int variant = 0;
        balance_cascade(noise_levels, variant);
        p.balance_stage = BNR_BALANCE_APPLY_NOISE;
        p.step_px = 0;
        dispatch(Pass::EmissionBalance, sets.sets[variant]);
        p.balance_stage = 0;
    }
    // The perceptual fallback: the eye's blur of the difference from the input, the window's sums,
    // the blend (fallback.comp; its images are not ping-ponged, any variant will do).
    // Then the image's sums of Y(O) and Y(blend) on the block grid, by 4x4 until one texel, and
    // the blend scaled by their ratio (the image keeps its total): with a non-negative marginal
    // only, as the scale of values that may be negative is ill-conditioned. The same sums give
    // the energy limit its totals (with or without the fallback).
    if (frame.fallback) {
        pass_name = "fallback";
        // The window sums run one invocation per line (rows, then columns), 8 lines per column of
        // the 32 x 8 workgroup grid.
        const auto lines = [](std::uint32_t n) { return (n + kGroupX * kGroupY - 1) / (kGroupX * kGroupY); };
        for (int stage : {BNR_FALLBACK_BLUR_X, BNR_FALLBACK_BLUR_Y, BNR_FALLBACK_WINDOW_X, BNR_FALLBACK_WINDOW_Y,
                          BNR_FALLBACK_BLEND}) {
            p.fallback_stage = stage;
            if (stage == BNR_FALLBACK_WINDOW_X || stage == BNR_FALLBACK_WINDOW_Y)
                dispatch_grid(Pass::Fallback, sets.sets[0], lines(stage == BNR_FALLBACK_WINDOW_X ? s.height : s.width), 1);
            else
                dispatch(Pass::Fallback, sets.sets[0]);
        }
    }
    if (frame.fallback_scale || frame.energy_limit) {
        pass_name = "energy";
        int variant = 0;  // writes balance[1 - variant], reads balance[variant]
        std::uint32_t w = s.width, h = s.height;
        p.fallback_stage = BNR_FALLBACK_SUM_BLOCKS;
        do {
            w = (w + BNR_FALLBACK_SUM_BLOCK - 1) / BNR_FALLBACK_SUM_BLOCK;
            h = (h + BNR_FALLBACK_SUM_BLOCK - 1) / BNR_FALLBACK_SUM_BLOCK;
            dispatch_grid(Pass::Fallback, sets.sets[variant], (w + kGroupX - 1) / kGroupX, (h + kGroupY - 1) / kGroupY);
            variant = 1 - variant;
            p.fallback_stage = BNR_FALLBACK_SUM;
            p.step_px = static_cast<std::int32_t>(w);  // the next stage's source grid
            p.level = static_cast<std::int32_t>(h);
        } while (w > 1 || h > 1);
        p.fallback_stage = BNR_FALLBACK_SCALE;
        dispatch(Pass::Fallback, sets.sets[variant]);
        p.fallback_stage = 0;
    }
}

// Makes bnr's writes visible to (and its reads finish before) any later command of the host, and
// leaves the host's images in the layouts it asked for.
void Reconstructor::State::end_frame(VkCommandBuffer cmd, const Inputs& in, const Outputs& out) const {
    std::vector<VkImageMemoryBarrier> barriers;
    for (const ImageRef* r : input_images(in))
        if (r->present()) barriers.push_back(layout_barrier(r->image, VK_IMAGE_LAYOUT_GENERAL, in.final_layout, 0,
                                                            VK_ACCESS_MEMORY_READ_BIT | VK_ACCESS_MEMORY_WRITE_BIT));
    for (const ImageRef* r : output_images(out))
        if (r->present())
            barriers.push_back(layout_barrier(r->image, VK_IMAGE_LAYOUT_GENERAL, out.final_layout, VK_ACCESS_SHADER_WRITE_BIT,
                                              VK_ACCESS_MEMORY_READ_BIT | VK_ACCESS_MEMORY_WRITE_BIT));
    VkMemoryBarrier done{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    done.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
    done.dstAccessMask = VK_ACCESS_MEMORY_READ_BIT | VK_ACCESS_MEMORY_WRITE_BIT;
    fn().vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, 0, 1, &done, 0,
                              nullptr, static_cast<std::uint32_t>(barriers.size()), barriers.data());
}

void Reconstructor::record(VkCommandBuffer cmd, const Inputs& in, const Outputs& out, const Settings& settings) {
    State& s = *state_;
    const ExclusiveUse exclusive(s.user);
    if (!cmd) throw Error(ErrorCode::InvalidArgument, "record: command buffer is null");
    settings.validate();
    const int emission = validate_frame(in, out);
    FramePlan frame = s.plan_frame(in, out, settings, emission);
    const DescriptorPair& sets = s.descriptor_pair(in, out);
    s.plan_level_reuse(in, frame);
    const bool own_timing = s.timing && !s.run_is_recording;
    if (own_timing) s.timer.begin(*s.ctx, cmd);
    try {
        s.begin_frame(cmd, in, out);
        s.dispatch_passes(cmd, sets, frame);
        s.end_frame(cmd, in, out);
    } catch (...) {
        s.checkpoint.valid = false;  // this frame's commands are incomplete: nothing to take from
        throw;
    }
    if (own_timing) s.timer.close();
}

void Reconstructor::set_wait_timeout(std::chrono::nanoseconds timeout) {
    if (timeout.count() < 1000)
        throw Error(ErrorCode::InvalidArgument, "Reconstructor::set_wait_timeout: at least 1 microsecond, got " +
                                                    std::to_string(timeout.count()) + " ns");
    state_->wait_timeout = timeout;
}

std::chrono::nanoseconds Reconstructor::wait_timeout() const { return state_->wait_timeout; }

void Reconstructor::set_level_reuse(bool enabled) {
    State& s = *state_;
    const ExclusiveUse exclusive(s.user);
    State::LevelCheckpoint& k = s.checkpoint;
    if (enabled == k.enabled) return;
    if (!enabled) {
        for (GpuImage* img : {&k.a, &k.b, &k.c, &k.risk, &k.allowance}) destroy_image(*s.ctx, *img);
        k = State::LevelCheckpoint{};
        return;
    }
    check_fits_device_memory(*s.ctx, record_path_bytes(s.width, s.height) + 5 * static_cast<VkDeviceSize>(s.pixels()) * 16,
                             "Reconstructor " + std::to_string(s.width) + " x " + std::to_string(s.height) + " with level reuse");
    State::LevelCheckpoint made;
    try {
        for (GpuImage* img : {&made.a, &made.b, &made.c, &made.risk, &made.allowance})
            *img = create_storage_image(*s.ctx, s.width, s.height, kRgba32f);
    } catch (...) {
        for (GpuImage* img : {&made.a, &made.b, &made.c, &made.risk, &made.allowance}) destroy_image(*s.ctx, *img);
        throw;
    }
    made.enabled = true;
    k = made;
}

bool Reconstructor::level_reuse() const { return state_->checkpoint.enabled; }
int Reconstructor::reused_levels() const { return state_->checkpoint.reused; }

void Reconstructor::set_tile_gating(TileGating mode) {
    State& s = *state_;
    const ExclusiveUse exclusive(s.user);
    if (mode != TileGating::Auto && mode != TileGating::On && mode != TileGating::Off)
        throw Error(ErrorCode::InvalidArgument, "set_tile_gating: not a TileGating value: " + std::to_string(static_cast<int>(mode)));
    s.tile_gating_mode = mode;
}

TileGating Reconstructor::tile_gating() const { return state_->tile_gating_mode; }
int Reconstructor::tile_gated_levels() const { return state_->tile_gated_levels; }

void Reconstructor::set_pass_timing(bool enabled) {
    State& s = *state_;
    if (enabled) s.timer.create(*s.ctx);
    s.timing = enabled;
}

bool Reconstructor::pass_timing() const { return state_->timing; }

PassTimings Reconstructor::pass_timings() const {
    const State& s = *state_;
    return s.timing ? s.timer.read(*s.ctx) : PassTimings{};
}

// run()'s own objects (none of them may be in use by the device).
void Reconstructor::State::destroy_convenience(const Context& c) {
    const DeviceFunctions& f = c.functions();
    VkDevice dev = c.device();
    if (conv.fence) f.vkDestroyFence(dev, conv.fence, nullptr);
    if (conv.pool) f.vkDestroyCommandPool(dev, conv.pool, nullptr);
    for (GpuImage* img : {&conv.mean, &conv.m2, &conv.normal_depth, &conv.albedo, &conv.position, &conv.emission,
                          &conv.emission_m2, &conv.converged_emission, &conv.host_mean, &conv.spp, &conv.color,
                          &conv.out_mean, &conv.out_variance, &conv.out_debug})
        destroy_image(c, *img);
    destroy_buffer(c, conv.upload);
    destroy_buffer(c, conv.readback);
    const HostTransfer transfer = conv.transfer;
    conv = Convenience{};
    conv.transfer = transfer;
}

void Reconstructor::State::prepare_convenience() {
    if (conv.ready) return;
    if (!ctx->queue())
        throw Error(ErrorCode::InvalidArgument, "Reconstructor::run needs a context with a queue (ExternalDevice::queue)");
    const Context& c = *ctx;
    try {
        make_convenience(c);
    } catch (...) {
        // Nothing half made stays behind for the next try; but where the first layout transition
        // did not finish in time, everything is made and the next run() waits for it.
        if (unfinished)
            conv.ready = true;
        else
            destroy_convenience(c);
        throw;
    }
    conv.ready = true;
}

void Reconstructor::State::make_convenience(const Context& c) {
    VkDevice dev = c.device();
    GpuImage* const images[] = {&conv.mean,     &conv.m2,       &conv.normal_depth, &conv.albedo,       &conv.position,
                                &conv.emission, &conv.emission_m2, &conv.converged_emission, &conv.host_mean, &conv.color,
                                &conv.out_mean, &conv.out_variance, &conv.out_debug,  &conv.spp};
    auto format_of = [&](const GpuImage* img) { return img == &conv.spp ? kR32f : kRgba32f; };
    conv.direct = conv.transfer == HostTransfer::Automatic && has_unified_memory(c);
    if (conv.direct) {
        for (GpuImage* img : images) {
            *img = create_mapped_storage_image(c, width, height, format_of(img));
            if (!img->image) {
                conv.direct = false;
                break;
            }
        }
        if (!conv.direct)
            for (GpuImage* img : images) destroy_image(c, *img);
    }
    if (!conv.direct) {
        for (GpuImage* img : images) *img = create_storage_image(c, width, height, format_of(img));
        const VkDeviceSize plane = static_cast<VkDeviceSize>(width) * height * sizeof(float);
        // Nine RGBA images, then the R32F sample counts (RGBA offsets stay multiples of 16 bytes).
        conv.upload = create_host_buffer(c, plane * (9 * 4 + 1), VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
        conv.readback = create_host_buffer(c, plane * 4 * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT);
    }
    VkCommandPoolCreateInfo cpci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    cpci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    cpci.queueFamilyIndex = c.queue_family();
    check_vk(fn().vkCreateCommandPool(dev, &cpci, nullptr, &conv.pool), "vkCreateCommandPool");
    VkCommandBufferAllocateInfo cbai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    cbai.commandPool = conv.pool;
    cbai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    cbai.commandBufferCount = 1;
    check_vk(fn().vkAllocateCommandBuffers(dev, &cbai, &conv.cmd), "vkAllocateCommandBuffers");
    VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    fci.flags = VK_FENCE_CREATE_SIGNALED_BIT;
    check_vk(fn().vkCreateFence(dev, &fci, nullptr, &conv.fence), "vkCreateFence");
    if (conv.direct) {
        // The mapped images go to GENERAL once, where every run() then writes and reads them.
        check_vk(fn().vkResetFences(dev, 1, &conv.fence), "vkResetFences");
        VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
        begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
        check_vk(fn().vkBeginCommandBuffer(conv.cmd, &begin), "vkBeginCommandBuffer");
        std::vector<VkImageMemoryBarrier> barriers;
        for (const GpuImage* img : images)
            barriers.push_back(layout_barrier(img->image, VK_IMAGE_LAYOUT_PREINITIALIZED, VK_IMAGE_LAYOUT_GENERAL, 0,
                                              VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT));
        fn().vkCmdPipelineBarrier(conv.cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr,
                                  0, nullptr, static_cast<std::uint32_t>(barriers.size()), barriers.data());
        check_vk(fn().vkEndCommandBuffer(conv.cmd), "vkEndCommandBuffer");
        VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
        si.commandBufferCount = 1;
        si.pCommandBuffers = &conv.cmd;
        check_vk(ctx->submit(si, conv.fence), "vkQueueSubmit");
        unfinished = true;  // until the wait succeeds
        wait_for_device(fn(), dev, conv.fence, wait_timeout, "the run() images' first layout transition");
        unfinished = false;
    }
}

namespace {

// `channels`: the counts allowed (3 or 4 for colours, 4 for normal_depth, 1 for depth).
void check_host_image(const ImageView& img, const char* role, std::uint32_t w, std::uint32_t h,
                      std::initializer_list<int> channels) {
    if (!img) throw Error(ErrorCode::InvalidInput, std::string(role) + ": image is required but not given");
    if (img.width != static_cast<int>(w) || img.height != static_cast<int>(h))
        throw Error(ErrorCode::InvalidInput, std::string(role) + ": size " + std::to_string(img.width) + "x" +
                                                 std::to_string(img.height) + " does not match the reconstructor's " +
                                                 std::to_string(w) + "x" + std::to_string(h));
    bool ok = false;
    std::string allowed;
    for (int c : channels) {
        ok = ok || img.channels == c;
        allowed += (allowed.empty() ? "" : " or ") + std::to_string(c);
    }
    if (!ok)
        throw Error(ErrorCode::InvalidInput, std::string(role) + ": " + std::to_string(img.channels) + " channels, expected " +
                                                 allowed);
    if (img.row_stride != 0 && img.row_stride < static_cast<std::size_t>(img.width) * img.channels)
        throw Error(ErrorCode::InvalidInput, std::string(role) + ": row stride " + std::to_string(img.row_stride) +
                                                 " floats is less than width x channels");
}

// Where run() writes one input: its mapped image (State::Convenience::direct) or its part of the
// staging buffer, rows `row_floats` floats apart.
struct HostTarget {
    float* data;
    std::size_t row_floats;
};

// Writes `img` as RGBA32F into `dst` (alpha 1 when the image has 3 channels), row by row.
void pack_rgba(const ImageView& img, HostTarget dst) {
    const std::size_t w = static_cast<std::size_t>(img.width);
    for (int y = 0; y < img.height; ++y) {
        const float* src = img.row(y);
        float* out = dst.data + static_cast<std::size_t>(y) * dst.row_floats;
        if (img.channels == 4) {
            std::memcpy(out, src, w * 4 * sizeof(float));
            continue;
        }
        for (std::size_t x = 0; x < w; ++x) {
            out[x * 4 + 0] = src[x * 3 + 0];
            out[x * 4 + 1] = src[x * 3 + 1];
            out[x * 4 + 2] = src[x * 3 + 2];
            out[x * 4 + 3] = 1.0f;
        }
    }
}

// Normal XYZ and depth from two images into RGBA32F.
void pack_normal_depth(const ImageView& normal, const ImageView& depth, HostTarget dst) {
    const std::size_t w = static_cast<std::size_t>(normal.width), nc = static_cast<std::size_t>(normal.channels);
    for (int y = 0; y < normal.height; ++y) {
        const float* n = normal.row(y);
        const float* d = depth.row(y);
        float* out = dst.data + static_cast<std::size_t>(y) * dst.row_floats;
        for (std::size_t x = 0; x < w; ++x) {
            out[x * 4 + 0] = n[x * nc + 0];
            out[x * 4 + 1] = n[x * nc + 1];
            out[x * 4 + 2] = n[x * nc + 2];
            out[x * 4 + 3] = d[x];
        }
    }
}

}  // namespace

HostResult Reconstructor::run(const HostFrame& frame, const Settings& settings, const HostOutputs& wanted) {
    HostResult result;
    run(frame, settings, wanted, result);
    return result;
}

void Reconstructor::set_host_transfer(HostTransfer transfer) {
    State& s = *state_;
    const ExclusiveUse exclusive(s.user);
    s.conv.transfer = transfer;
}

HostTransfer Reconstructor::host_transfer() const { return state_->conv.transfer; }

bool Reconstructor::run_used_mapped_images() const { return state_->conv.ready && state_->conv.direct; }

void Reconstructor::run(const HostFrame& frame, const Settings& settings, const HostOutputs& wanted, HostResult& result) {
    State& s = *state_;
    const ExclusiveUse exclusive(s.user);
    settings.validate();
    if (!s.conv.ready)  // before the first run() allocates its own images
        check_fits_device_memory(*s.ctx, record_path_bytes(s.width, s.height) + convenience_bytes(s.width, s.height),
                                 "Reconstructor::run at " + std::to_string(s.width) + " x " + std::to_string(s.height) +
                                     " (the record path's images and run()'s own)");
    const std::initializer_list<int> rgb = {3, 4};
    check_host_image(frame.mean, "HostFrame::mean", s.width, s.height, rgb);
    check_host_image(frame.second_moment, "HostFrame::second_moment", s.width, s.height, rgb);
    if (frame.normal_depth || !(frame.normal || frame.depth)) {
        if (frame.normal || frame.depth)
            throw Error(ErrorCode::InvalidInput, "HostFrame: give normal_depth, or normal and depth, not both");
        check_host_image(frame.normal_depth, "HostFrame::normal_depth", s.width, s.height, {4});
    } else {
        check_host_image(frame.normal, "HostFrame::normal", s.width, s.height, rgb);
        check_host_image(frame.depth, "HostFrame::depth", s.width, s.height, {1});
    }
    if (frame.albedo) check_host_image(frame.albedo, "HostFrame::albedo", s.width, s.height, rgb);
    if (frame.position) check_host_image(frame.position, "HostFrame::position", s.width, s.height, rgb);
    emission_inputs(frame.emission != nullptr, frame.emission_second_moment != nullptr, frame.converged_emission != nullptr,
                    "HostFrame");
    if (frame.emission) check_host_image(frame.emission, "HostFrame::emission", s.width, s.height, rgb);
    if (frame.emission_second_moment)
        check_host_image(frame.emission_second_moment, "HostFrame::emission_second_moment", s.width, s.height, rgb);
    if (frame.converged_emission)
        check_host_image(frame.converged_emission, "HostFrame::converged_emission", s.width, s.height, rgb);
    if (frame.host_mean) check_host_image(frame.host_mean, "HostFrame::host_mean", s.width, s.height, rgb);
    float spp_bound = frame.spp;
    if (frame.spp_image) {
        const ImageView& n = frame.spp_image;
        if (n.width != static_cast<int>(s.width) || n.height != static_cast<int>(s.height) || n.channels != 1)
            throw Error(ErrorCode::InvalidInput, "HostFrame::spp_image: must be a 1-channel image of the reconstructor's size");
        float lo = INFINITY;
        for (int y = 0; y < n.height; ++y)
            for (int x = 0; x < n.width; ++x) {
                const float v = n.row(y)[x];
                if (std::isfinite(v) && v > 0.0f) lo = std::min(lo, v);
            }
        spp_bound = std::isfinite(lo) ? std::max(lo, 1.0f) : 1.0f;
    } else if (!(std::isfinite(frame.spp) && frame.spp >= 1.0f)) {
        throw Error(ErrorCode::InvalidArgument, "HostFrame::spp: the sample count N must be finite and >= 1, got " +
                                                    std::to_string(frame.spp));
    }
    const DeviceFunctions& fn = s.fn();
    VkDevice dev = s.ctx->device();
    if (s.conv.ready) {
        // A run() that timed out may still be reading the staging buffer: wait for it before writing.
        s.unfinished = true;  // until a wait succeeds
        wait_for_device(fn, dev, s.conv.fence, s.wait_timeout, "the previous run()");
        s.unfinished = false;
        const bool direct_wanted = s.conv.transfer == HostTransfer::Automatic && has_unified_memory(*s.ctx);
        if (s.conv.direct != direct_wanted) {  // set_host_transfer changed the way: new images
            // Descriptor sets written for run()'s images (each names its colour output) go with
            // them; they stay allocated in their pool until the pools go.
            for (auto it = s.descriptors.begin(); it != s.descriptors.end();)
                it = std::find(it->first.begin(), it->first.end(), s.conv.color.view) != it->first.end() ? s.descriptors.erase(it)
                                                                                                          : std::next(it);
            s.destroy_convenience(*s.ctx);
        }
    }
    s.prepare_convenience();

    const std::size_t plane = s.pixels();
    const bool direct = s.conv.direct;
    // Input `img`, at `slot` planes into the staging buffer (4 per RGBA image) where not direct.
    auto target = [&](GpuImage& img, std::size_t slot, std::size_t channels) {
        if (direct) return HostTarget{static_cast<float*>(img.mapped), static_cast<std::size_t>(img.row_pitch / sizeof(float))};
        return HostTarget{static_cast<float*>(s.conv.upload.mapped) + plane * slot, s.width * channels};
    };
    pack_rgba(frame.mean, target(s.conv.mean, 0, 4));
    pack_rgba(frame.second_moment, target(s.conv.m2, 4, 4));
    if (frame.normal_depth)
        pack_rgba(frame.normal_depth, target(s.conv.normal_depth, 8, 4));
    else
        pack_normal_depth(frame.normal, frame.depth, target(s.conv.normal_depth, 8, 4));
    if (frame.albedo) pack_rgba(frame.albedo, target(s.conv.albedo, 12, 4));
    if (frame.position) pack_rgba(frame.position, target(s.conv.position, 16, 4));
    if (frame.emission) pack_rgba(frame.emission, target(s.conv.emission, 20, 4));
    if (frame.emission_second_moment) pack_rgba(frame.emission_second_moment, target(s.conv.emission_m2, 24, 4));
    if (frame.converged_emission) pack_rgba(frame.converged_emission, target(s.conv.converged_emission, 28, 4));
    if (frame.host_mean) pack_rgba(frame.host_mean, target(s.conv.host_mean, 32, 4));
    if (frame.spp_image) {
        const HostTarget spp = target(s.conv.spp, 36, 1);
        for (int y = 0; y < frame.spp_image.height; ++y)
            std::memcpy(spp.data + static_cast<std::size_t>(y) * spp.row_floats, frame.spp_image.row(y), s.width * sizeof(float));
    }

    check_vk(fn.vkResetFences(dev, 1, &s.conv.fence), "vkResetFences");
    check_vk(fn.vkResetCommandBuffer(s.conv.cmd, 0), "vkResetCommandBuffer");
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    check_vk(fn.vkBeginCommandBuffer(s.conv.cmd, &begin), "vkBeginCommandBuffer");
    VkCommandBuffer cmd = s.conv.cmd;
    if (s.timing) s.timer.begin(*s.ctx, cmd);

    struct Upload {
        GpuImage* image;
        VkDeviceSize offset;
        bool used;
    };
    const VkDeviceSize pb = plane * sizeof(float);
    Upload uploads[] = {{&s.conv.mean, 0, true},
                        {&s.conv.m2, pb * 4, true},
                        {&s.conv.normal_depth, pb * 8, true},
                        {&s.conv.albedo, pb * 12, frame.albedo != nullptr},
                        {&s.conv.position, pb * 16, frame.position != nullptr},
                        {&s.conv.emission, pb * 20, frame.emission != nullptr},
                        {&s.conv.emission_m2, pb * 24, frame.emission_second_moment != nullptr},
                        {&s.conv.converged_emission, pb * 28, frame.converged_emission != nullptr},
                        {&s.conv.host_mean, pb * 32, frame.host_mean != nullptr},
                        {&s.conv.spp, pb * 36, frame.spp_image != nullptr}};
    std::vector<VkImageMemoryBarrier> to_dst;
    for (const Upload& u : uploads) {
        if (!u.used || direct) continue;
        VkImageMemoryBarrier b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
        b.srcAccessMask = 0;
        b.dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        b.oldLayout = VK_IMAGE_LAYOUT_UNDEFINED;
        b.newLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
        b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
        b.image = u.image->image;
        b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        to_dst.push_back(b);
    }
    // ALL_COMMANDS as the source: the previous run() read these images (WAR across submissions).
    if (!to_dst.empty())
        fn.vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, nullptr, 0,
                                nullptr, static_cast<std::uint32_t>(to_dst.size()), to_dst.data());
    for (const Upload& u : uploads) {
        if (!u.used || direct) continue;
        VkBufferImageCopy region{};
        region.bufferOffset = u.offset;
        region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        region.imageExtent = {s.width, s.height, 1};
        fn.vkCmdCopyBufferToImage(cmd, s.conv.upload.buffer, u.image->image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    }
    if (s.timing) s.timer.mark(*s.ctx, cmd, "upload");

    auto ref = [](const GpuImage& img, VkImageLayout layout) { return ImageRef{img.image, img.view, img.format, layout}; };
    // Direct: the images stay in GENERAL, where the host wrote them.
    const VkImageLayout in_layout = direct ? VK_IMAGE_LAYOUT_GENERAL : VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
    Inputs in;
    in.mean = ref(s.conv.mean, in_layout);
    in.second_moment = ref(s.conv.m2, in_layout);
    in.normal_depth = ref(s.conv.normal_depth, in_layout);
    if (frame.albedo) in.albedo = ref(s.conv.albedo, in_layout);
    if (frame.position) in.position = ref(s.conv.position, in_layout);
    if (frame.emission) in.emission = ref(s.conv.emission, in_layout);
    if (frame.emission_second_moment) in.emission_second_moment = ref(s.conv.emission_m2, in_layout);
    if (frame.converged_emission) in.converged_emission = ref(s.conv.converged_emission, in_layout);
    if (frame.host_mean) in.host_mean = ref(s.conv.host_mean, in_layout);
    if (frame.spp_image) {
        in.spp_image = ref(s.conv.spp, in_layout);
        in.spp_lower_bound = spp_bound;
    } else {
        in.spp = frame.spp;
    }
    in.same_as_previous = frame.same_as_previous;
    Outputs out;
    out.color = ref(s.conv.color, VK_IMAGE_LAYOUT_UNDEFINED);
    if (wanted.mean) out.mean = ref(s.conv.out_mean, VK_IMAGE_LAYOUT_UNDEFINED);
    if (wanted.variance) out.variance = ref(s.conv.out_variance, VK_IMAGE_LAYOUT_UNDEFINED);
    if (wanted.debug) out.debug = ref(s.conv.out_debug, VK_IMAGE_LAYOUT_UNDEFINED);
    out.final_layout = direct ? VK_IMAGE_LAYOUT_GENERAL : VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
    struct RunRecording {  // record() times its passes into the frame run() began
        State& s;
        explicit RunRecording(State& st) : s(st) { s.run_is_recording = true; }
        ~RunRecording() { s.run_is_recording = false; }
    };
    {
        RunRecording recording(s);
        record(cmd, in, out, settings);
    }

    const GpuImage* results[4] = {&s.conv.color, &s.conv.out_mean, &s.conv.out_variance, &s.conv.out_debug};
    const bool download[4] = {true, wanted.mean, wanted.variance, wanted.debug};
    for (int i = 0; i < 4; ++i) {
        if (!download[i] || direct) continue;
        VkBufferImageCopy region{};
        region.bufferOffset = pb * 4 * static_cast<VkDeviceSize>(i);
        region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        region.imageExtent = {s.width, s.height, 1};
        fn.vkCmdCopyImageToBuffer(cmd, results[i]->image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, s.conv.readback.buffer, 1, &region);
    }
    VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    to_host.srcAccessMask = direct ? VK_ACCESS_SHADER_WRITE_BIT : VK_ACCESS_TRANSFER_WRITE_BIT;
    to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    fn.vkCmdPipelineBarrier(cmd, direct ? VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT : VK_PIPELINE_STAGE_TRANSFER_BIT,
                            VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0, nullptr, 0, nullptr);
    if (s.timing) {
        s.timer.mark(*s.ctx, cmd, "download");
        s.timer.close();
    }
    check_vk(fn.vkEndCommandBuffer(cmd), "vkEndCommandBuffer");

    VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    si.commandBufferCount = 1;
    si.pCommandBuffers = &cmd;
    check_vk(s.ctx->submit(si, s.conv.fence), "vkQueueSubmit");
    s.unfinished = true;  // until the wait succeeds
    wait_for_device(fn, dev, s.conv.fence, s.wait_timeout, "the reconstruction");
    s.unfinished = false;

    const float* down = static_cast<const float*>(s.conv.readback.mapped);
    ImageF* dst[4] = {&result.color, &result.mean, &result.variance, &result.debug};
    for (int i = 0; i < 4; ++i) {
        if (!download[i]) {
            *dst[i] = ImageF();
            continue;
        }
        // Every pixel is overwritten below: an image of the right shape is reused as it is.
        if (dst[i]->width != static_cast<int>(s.width) || dst[i]->height != static_cast<int>(s.height) || dst[i]->channels != 4 ||
            dst[i]->data.size() != plane * 4)
            *dst[i] = ImageF(static_cast<int>(s.width), static_cast<int>(s.height), 4);
        if (!direct) {
            std::memcpy(dst[i]->data.data(), down + plane * 4 * static_cast<std::size_t>(i), pb * 4);
            continue;
        }
        const char* rows = static_cast<const char*>(results[i]->mapped);
        for (std::uint32_t y = 0; y < s.height; ++y)
            std::memcpy(dst[i]->data.data() + static_cast<std::size_t>(y) * s.width * 4, rows + y * results[i]->row_pitch,
                        s.width * 4 * sizeof(float));
    }
}

}  // namespace bnr
