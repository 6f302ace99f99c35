// bnr_pathtracer: a small progressive GPU path tracer, the integration example for renderer authors.
//
// The renderer owns its Vulkan instance, device and command buffers. Every frame it records, into
// ONE command buffer: its trace pass (1 sample per pixel, accumulated on the GPU into M1, M2 and the
// first-hit G-buffer as running means) and then bnr's reconstruction of the frame so far
// (Reconstructor::record). Frames are submitted back to back with no CPU read-back in between; the
// images are read back once, at the end, and written as the generic-layout EXRs bnr's CLI reads.
//
//   bnr_pathtracer --scene cornell|fog|caustics --size 256 --spp 64 --out DIR
//                  [--sampler white|bnds] [--seed S] [--max-depth 6] [--bnr-every K] [--frames-per-submit F]
//                  [--nee on|off] [--emission on|off] [--emission-spp K] [--emission-only]
//                  [--validation] [--quiet]
//   bnr_pathtracer compare [--scene cornell] [--size 128] [--spp 4,16] [--ref-spp 1024] [--out bnr-compare]
//                  [--cache DIR]   (MC | BNDS | MC + bnr against a cached reference; see README.md)
//
// Output in DIR: frame.exr (R,G,B, m2.R,m2.G,m2.B), gbuffer.exr (normal.X/Y/Z, depth, albedo.R/G/B,
// position.X/Y/Z, emission.R/G/B, object_id), bnr.exr (R,G,B), mc.png and bnr.png (previews).
// It prints one line "stats: ..." with the frame time and summary values that the tests parse.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <vulkan/vulkan.h>

#include "bnr/analysis/metrics.hpp"
#include "bnr/bnr.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/io/png.hpp"
#include "headless_device.hpp"
#include "scene.hpp"
#include "tracer.hpp"

namespace {

// Longest wait for a frame: past it the device looks hung and the wait fails (VkResult 2,
// VK_TIMEOUT) instead of never returning.
constexpr std::uint64_t kDeviceWaitNs = 600ull * 1000 * 1000 * 1000;

// What both modes pass to bnr: the emission inputs and the settings changed on the command line.
struct BnrOptions {
    // Emission separation: bnr gets the frame's visible emission and a converged emission image
    // rendered first by an emission-only pass of `emission_spp` samples.
    bool emission_inputs = true;
    // 1024: at 64 the "converged" image was no better than an N = 64 frame's own emission (the
    // Cornell box's pMSE ratio at N = 64: 1.04 with 64, 0.34 with 1024; docs/results.md).
    int emission_spp = 1024;
    bool poster = false;       // bnr::Settings::poster() (the poster's method as stated) instead of the defaults
    float sigma0 = 0;          // Settings::sigma0; 0 keeps the preset's
    float color_sigma = -1;    // EdgeSettings::color_sigma; < 0 keeps the preset's
    float firefly_ratio = -1;  // Settings::firefly_ratio; < 0 keeps the preset's
    float sigma_exponent = -1; // Settings::sigma_exponent; < 0 keeps the preset's
    int emission_balance_levels = -1;  // Settings::emission_balance_levels; < 0 keeps the preset's
    std::optional<bnr::ChannelMode> channel_mode;           // unset keeps the preset's
    std::optional<bnr::VarianceEstimate> variance_estimate;  // unset keeps the preset's
    std::optional<bnr::ScaleSelection> scale_selection;     // unset keeps the preset's

    bnr::Settings settings() const {
        bnr::Settings s = poster ? bnr::Settings::poster() : bnr::Settings{};
        if (sigma0 > 0) s.sigma0 = sigma0;
        if (color_sigma >= 0) s.edges.color_sigma = color_sigma;
        if (firefly_ratio >= 0) s.firefly_ratio = firefly_ratio;
        if (sigma_exponent >= 0) s.sigma_exponent = sigma_exponent;
        if (emission_balance_levels >= 0) s.emission_balance_levels = emission_balance_levels;
        if (channel_mode) s.channel_mode = *channel_mode;
        if (variance_estimate) s.variance_estimate = *variance_estimate;
        if (scale_selection) s.scale_selection = *scale_selection;
        s.validate();
        return s;
    }
};

struct Options {
    std::string scene = "cornell";
    std::string sampler = "white";
    std::string out = "pathtracer-out";
    std::uint32_t size = 256;
    int spp = 64;
    std::uint32_t seed = 1;
    int max_depth = 6;
    int bnr_every = 1;  // record bnr every K frames (and always on the last)
    bool validation = false;
    bool quiet = false;
    bool nee = true;  // next-event estimation at diffuse vertices
    bool emission_only = false;  // only the directly visible emission (a G-buffer emission pass)
    BnrOptions bnr;
    int frames_per_submit = 1;
    // Used by `compare` (not command-line options of the plain mode):
    std::vector<int> snapshots;     // frame counts N at which M1, M2 and bnr's output are read back
    std::string progress = "frame"; // progress line prefix
    bool inner = false;             // a run inside `compare`: no files, no stats line
};

// What a run hands back to `compare`: per snapshot N, the mean (M1), M2 and bnr's output at N.
struct Snapshot {
    int n = 0;
    bnr::ImageF m1, m2, recon;
};
struct RunResult {
    std::vector<Snapshot> snapshots;
    bnr::ImageF m1;  // the final mean
};

// The integer value of option `flag`, which must lie in [lo, hi].
int parse_int(const std::string& flag, const std::string& v, long lo, long hi) {
    char* end = nullptr;
    long x = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || x < lo || x > hi)
        throw std::runtime_error(flag + ": expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                                 "], got '" + v + "'");
    return static_cast<int>(x);
}

// The number in option `flag`'s value, which must lie in [lo, hi].
float parse_float(const std::string& flag, const std::string& v, double lo, double hi) {
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || !(x >= lo && x <= hi))
        throw std::runtime_error(flag + ": expected a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" +
                                 v + "'");
    return static_cast<float>(x);
}

// "on" -> true, "off" -> false for option `flag`.
bool parse_on_off(const std::string& flag, const std::string& v) {
    if (v != "on" && v != "off") throw std::runtime_error(flag + ": on or off, got '" + v + "'");
    return v == "on";
}

// Parses option `a` if it is one of BnrOptions' (taking its value from `value`); false otherwise.
template <class Value>
bool parse_bnr_option(const std::string& a, Value&& value, BnrOptions& o) {
    if (a == "--emission") o.emission_inputs = parse_on_off(a, value());
    else if (a == "--emission-spp") o.emission_spp = parse_int(a, value(), 1, 1 << 16);
    else if (a == "--sigma0") o.sigma0 = parse_float(a, value(), 0.01, 1000);
    else if (a == "--color-sigma") o.color_sigma = parse_float(a, value(), 0, 1000);
    else if (a == "--firefly-ratio") o.firefly_ratio = parse_float(a, value(), 0, 1e6);
    else if (a == "--sigma-exponent") o.sigma_exponent = parse_float(a, value(), 0, 4);
    else if (a == "--emission-balance-levels") o.emission_balance_levels = parse_int(a, value(), 0, 12);
    else if (a == "--channel-mode") {
        const std::string v = value();
        bnr::ChannelMode mode{};
        if (!bnr::parse_name(v, mode))
            throw std::runtime_error("--channel-mode: shared, decorrelated or matched, got '" + v + "'");
        o.channel_mode = mode;
    } else if (a == "--variance-estimate") {
        const std::string v = value();
        bnr::VarianceEstimate estimate{};
        if (!bnr::parse_name(v, estimate)) throw std::runtime_error("--variance-estimate: pooled or within, got '" + v + "'");
        o.variance_estimate = estimate;
    } else if (a == "--scale-selection") {
        const std::string v = value();
        bnr::ScaleSelection selection{};
        if (!bnr::parse_name(v, selection)) throw std::runtime_error("--scale-selection: risk or fixed, got '" + v + "'");
        o.scale_selection = selection;
    }
    else if (a == "--settings") {
        const std::string v = value();
        if (v != "default" && v != "poster") throw std::runtime_error("--settings: default or poster, got '" + v + "'");
        o.poster = v == "poster";
    } else
        return false;
    return true;
}

Options parse(int argc, char** argv) {
    Options o;
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) throw std::runtime_error("missing value after " + a);
            return argv[++i];
        };
        auto integer = [&](int lo, int hi) { return parse_int(a, value(), lo, hi); };
        if (a == "--scene") o.scene = value();
        else if (a == "--sampler") o.sampler = value();
        else if (a == "--out") o.out = value();
        else if (a == "--size") o.size = static_cast<std::uint32_t>(integer(8, 4096));
        else if (a == "--spp") o.spp = integer(1, 1 << 20);
        else if (a == "--seed") o.seed = static_cast<std::uint32_t>(integer(0, 1 << 30));
        else if (a == "--max-depth") o.max_depth = integer(1, 64);
        else if (a == "--bnr-every") o.bnr_every = integer(0, 1 << 20);
        else if (a == "--frames-per-submit") o.frames_per_submit = integer(1, 1024);
        else if (a == "--validation") o.validation = true;
        else if (a == "--quiet") o.quiet = true;
        else if (a == "--emission-only") o.emission_only = true;
        else if (a == "--nee") o.nee = parse_on_off(a, value());
        else if (parse_bnr_option(a, value, o.bnr)) continue;
        else if (a == "--help" || a == "-h") {
            std::printf(
                "usage: bnr_pathtracer [--scene cornell|fog|caustics|textures] [--size N] [--spp K] [--out DIR]\n"
                "                      [--sampler white|bnds] [--seed S] [--max-depth D] [--bnr-every K]\n"
                "                      [--frames-per-submit F]\n"
                "                      [--nee on|off] [--emission on|off] [--emission-spp K] [--emission-only]\n"
                "                      [--settings default|poster] [--sigma0 S] [--color-sigma C]\n"
                "                      [--firefly-ratio R] [--sigma-exponent E] [--emission-balance-levels L]\n"
                "                      [--scale-selection risk|fixed]\n"
                "                      [--channel-mode shared|decorrelated|matched] [--variance-estimate pooled|within]\n"
                "                      [--validation] [--quiet]\n"
                "       bnr_pathtracer compare --help\n");
            std::exit(0);
        } else
            throw std::runtime_error("unknown option '" + a + "' (see --help)");
    }
    if (o.sampler != "white" && o.sampler != "bnds") throw std::runtime_error("--sampler: white or bnds, got '" + o.sampler + "'");
    return o;
}

bnr::ImageF read_image(const bnr::pt::GpuBuffer& b, std::size_t index, std::uint32_t w, std::uint32_t h) {
    bnr::ImageF img(static_cast<int>(w), static_cast<int>(h), 4);
    const std::size_t n = static_cast<std::size_t>(w) * h * 4;
    std::memcpy(img.data.data(), static_cast<const float*>(b.mapped) + index * n, n * sizeof(float));
    return img;
}

std::vector<float> plane(const bnr::ImageF& img, int c) {
    std::vector<float> p(img.pixel_count());
    for (std::size_t i = 0; i < p.size(); ++i) p[i] = img.data[i * static_cast<std::size_t>(img.channels) + c];
    return p;
}

// Records copies of `images` into `readback` at image slots first_slot, first_slot + 1, ... The
// images go GENERAL -> TRANSFER_SRC -> GENERAL; the copies are visible to the host afterwards.
void record_copies(VkCommandBuffer cmd, const std::vector<VkImage>& images, const bnr::pt::GpuBuffer& readback,
                   std::size_t first_slot, std::uint32_t w, std::uint32_t h) {
    const VkDeviceSize image_bytes = VkDeviceSize(w) * h * 4 * sizeof(float);
    const VkImageSubresourceRange color_range{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    std::vector<VkImageMemoryBarrier> to_copy(images.size()), back(images.size());
    for (std::size_t k = 0; k < images.size(); ++k) {
        to_copy[k] = {VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
        to_copy[k].srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
        to_copy[k].dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
        to_copy[k].oldLayout = VK_IMAGE_LAYOUT_GENERAL;
        to_copy[k].newLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
        to_copy[k].srcQueueFamilyIndex = to_copy[k].dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
        to_copy[k].image = images[k];
        to_copy[k].subresourceRange = color_range;
        back[k] = to_copy[k];
        back[k].srcAccessMask = 0;  // the copies only read: an execution dependency suffices
        back[k].dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
        back[k].oldLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
        back[k].newLayout = VK_IMAGE_LAYOUT_GENERAL;
    }
    const auto count = static_cast<std::uint32_t>(images.size());
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, nullptr, 0, nullptr, count,
                         to_copy.data());
    for (std::size_t k = 0; k < images.size(); ++k) {
        VkBufferImageCopy region{};
        region.bufferOffset = image_bytes * static_cast<VkDeviceSize>(first_slot + k);
        region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        region.imageExtent = {w, h, 1};
        vkCmdCopyImageToBuffer(cmd, images[k], VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback.buffer, 1, &region);
    }
    VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_HOST_BIT, 0,
                         1, &to_host, 0, nullptr, count, back.data());
}

int run(const Options& opt, RunResult* result = nullptr) {
    using bnr::pt::Tracer;
    const std::uint32_t w = opt.size, h = opt.size;
    bnr::pt::HeadlessDevice host(opt.validation);
    const VkDevice dev = host.device;

    bnr::pt::TracerConfig tc;
    tc.scene = opt.scene;
    tc.sampler = bnr::pt::parse_sampler(opt.sampler);
    tc.width = w;
    tc.height = h;
    tc.seed = opt.seed;
    tc.max_depth = opt.max_depth;
    tc.nee = opt.nee;
    tc.emission_only = opt.emission_only;

    // Read-back slots: the tracer's images and bnr's output, then per snapshot M1, M2 and bnr's output.
    // (with emission inputs, the converged emission after bnr's output)
    constexpr std::size_t kRecon = Tracer::kImageCount, kConvergedEmission = kRecon + 1, kFinalSlots = Tracer::kImageCount + 2;
    const std::size_t snapshot_count = opt.snapshots.size();
    const VkDeviceSize image_bytes = VkDeviceSize(w) * h * 4 * sizeof(float);
    bnr::pt::GpuBuffer readback =
        bnr::pt::make_host_buffer(host.ref(), image_bytes * (kFinalSlots + 3 * snapshot_count), VK_BUFFER_USAGE_TRANSFER_DST_BIT);
    bnr::pt::GpuImage recon_image = bnr::pt::make_storage_image(host.ref(), w, h);
    std::size_t next_snapshot = 0;

    // Command buffers: a ring of two, so the CPU records frame n+1 while the GPU runs frame n.
    VkCommandPoolCreateInfo cpoolci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    cpoolci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    cpoolci.queueFamilyIndex = host.queue_family;
    VkCommandPool pool;
    bnr::pt::check(vkCreateCommandPool(dev, &cpoolci, nullptr, &pool), "vkCreateCommandPool");
    constexpr std::uint32_t kRing = 2;
    std::array<VkCommandBuffer, kRing> cmds{};
    VkCommandBufferAllocateInfo cbai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    cbai.commandPool = pool;
    cbai.commandBufferCount = kRing;
    bnr::pt::check(vkAllocateCommandBuffers(dev, &cbai, cmds.data()), "vkAllocateCommandBuffers");
    std::array<VkFence, kRing> fences{};
    for (auto& f : fences) {
        VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
        fci.flags = VK_FENCE_CREATE_SIGNALED_BIT;
        bnr::pt::check(vkCreateFence(dev, &fci, nullptr, &f), "vkCreateFence");
    }

    double record_ms = 0;
    std::chrono::steady_clock::duration frames_time{};
    const bool use_emission = opt.bnr.emission_inputs && !opt.emission_only;
    bnr::ImageF converged_emission;
    {
        Tracer tracer(host.ref(), tc);
        // The converged emission (what a renderer's G-buffer pass gives): an emission-only pass of
        // its own, traced once before the frames, in the first command buffer.
        std::unique_ptr<Tracer> emission_tracer;
        if (use_emission) {
            bnr::pt::TracerConfig ec = tc;
            ec.emission_only = true;
            ec.sampler = bnr::pt::Sampler::White;
            ec.seed = tc.seed + 104729;
            emission_tracer = std::make_unique<Tracer>(host.ref(), ec);
        }
        bnr::ExternalDevice ext{host.instance, host.physical, dev, host.queue_family, host.queue, vkGetInstanceProcAddr,
                                vkGetDeviceProcAddr};
        bnr::Reconstructor reconstructor(bnr::Context::borrow(ext), w, h);
        const bnr::Settings settings = opt.bnr.settings();
        bool bnr_recorded = false;

        const auto t_start = std::chrono::steady_clock::now();
        // Frames are recorded `frames_per_submit` at a time into one command buffer (default 1:
        // one command buffer, trace + bnr, per frame).
        std::uint32_t submits = 0;
        bool bnr_due = false;
        VkCommandBuffer cmd = VK_NULL_HANDLE;
        std::uint32_t slot = 0;
        auto t_rec = std::chrono::steady_clock::now();
        for (int frame = 0; frame < opt.spp; ++frame) {
            if (cmd == VK_NULL_HANDLE) {
                slot = submits % kRing;
                bnr::pt::check(vkWaitForFences(dev, 1, &fences[slot], VK_TRUE, kDeviceWaitNs), "vkWaitForFences (a frame, 600 s)");
                bnr::pt::check(vkResetFences(dev, 1, &fences[slot]), "vkResetFences");
                t_rec = std::chrono::steady_clock::now();
                cmd = cmds[slot];
                bnr::pt::check(vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer");
                VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
                begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
                bnr::pt::check(vkBeginCommandBuffer(cmd, &begin), "vkBeginCommandBuffer");
            }

            if (frame == 0 && emission_tracer) {
                for (int k = 0; k < opt.bnr.emission_spp; ++k) emission_tracer->record_frame(cmd);
                emission_tracer->record_visibility(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                                                   VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_TRANSFER_READ_BIT);
            }
            // 1 sample per pixel into the running means.
            tracer.record_frame(cmd);

            // bnr reconstructs the frame so far, in the same command buffer, once per batch.
            const bool last = frame + 1 == opt.spp;
            const bool batch_end = last || (frame + 1) % opt.frames_per_submit == 0;
            if (opt.bnr_every > 0 && (frame + 1) % opt.bnr_every == 0) bnr_due = true;
            const bool snapshot = next_snapshot < snapshot_count && opt.snapshots[next_snapshot] == frame + 1;
            if (snapshot && !batch_end) throw std::runtime_error("snapshots need one frame per submit");
            if (batch_end && (last || bnr_due || snapshot)) {
                bnr_due = false;
                tracer.record_visibility(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
                bnr::Outputs out;
                // UNDEFINED only the first time: a later record must chain from the previous
                // reconstruction's writes (GENERAL).
                out.color = {recon_image.image, recon_image.view, VK_FORMAT_R32G32B32A32_SFLOAT,
                             bnr_recorded ? VK_IMAGE_LAYOUT_GENERAL : VK_IMAGE_LAYOUT_UNDEFINED};
                out.final_layout = VK_IMAGE_LAYOUT_GENERAL;
                bnr::Inputs in = tracer.bnr_inputs();
                if (emission_tracer) {
                    const VkFormat f32 = VK_FORMAT_R32G32B32A32_SFLOAT;
                    auto ref = [&](const bnr::pt::GpuImage& g) { return bnr::ImageRef{g.image, g.view, f32, VK_IMAGE_LAYOUT_GENERAL}; };
                    in.emission = ref(tracer.image(Tracer::kEmissionId));
                    in.emission_second_moment = ref(tracer.image(Tracer::kEmissionSecondMoment));
                    in.converged_emission = ref(emission_tracer->image(Tracer::kMean));
                }
                reconstructor.record(cmd, in, out, settings);
                bnr_recorded = true;
            }

            if (snapshot) {
                // The accumulators at exactly N samples and bnr's reconstruction of them; the render
                // goes on in the same images.
                record_copies(cmd,
                              {tracer.image(Tracer::kMean).image, tracer.image(Tracer::kSecondMoment).image, recon_image.image},
                              readback, kFinalSlots + 3 * next_snapshot, w, h);
                ++next_snapshot;
            }
            if (last) {
                // The one final read-back: every image into the host-visible buffer.
                std::vector<VkImage> all;
                for (int i = 0; i < Tracer::kImageCount; ++i) all.push_back(tracer.image(static_cast<Tracer::ImageId>(i)).image);
                all.push_back(recon_image.image);
                if (emission_tracer) all.push_back(emission_tracer->image(Tracer::kMean).image);
                record_copies(cmd, all, readback, 0, w, h);
            }
            if (batch_end) {
                bnr::pt::check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
                record_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_rec).count();
                VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
                si.commandBufferCount = 1;
                si.pCommandBuffers = &cmd;
                bnr::pt::check(vkQueueSubmit(host.queue, 1, &si, fences[slot]), "vkQueueSubmit");
                cmd = VK_NULL_HANDLE;
                ++submits;
            }
            const int progress_every = opt.inner ? std::max(16, opt.spp / 16) : 16;
            if (!opt.quiet && ((frame + 1) % progress_every == 0 || (opt.inner && last))) {
                std::printf("%s: %d/%d\n", opt.progress.c_str(), frame + 1, opt.spp);
                std::fflush(stdout);
            }
        }
        bnr::pt::check(vkWaitForFences(dev, kRing, fences.data(), VK_TRUE, kDeviceWaitNs), "vkWaitForFences (the last frames, 600 s)");
        frames_time = std::chrono::steady_clock::now() - t_start;
    }  // the tracer and the reconstructor go before the device

    // ---- outputs
    const bnr::ImageF m1 = read_image(readback, Tracer::kMean, w, h), m2 = read_image(readback, Tracer::kSecondMoment, w, h),
                      nd = read_image(readback, Tracer::kNormalDepth, w, h), albedo = read_image(readback, Tracer::kAlbedo, w, h),
                      position = read_image(readback, Tracer::kPosition, w, h),
                      emission = read_image(readback, Tracer::kEmissionId, w, h),
                      emission_m2 = read_image(readback, Tracer::kEmissionSecondMoment, w, h),
                      recon = read_image(readback, kRecon, w, h);
    if (use_emission) converged_emission = read_image(readback, kConvergedEmission, w, h);
    if (result) {
        result->m1 = m1;
        for (std::size_t k = 0; k < snapshot_count; ++k)
            result->snapshots.push_back(Snapshot{opt.snapshots[k], read_image(readback, kFinalSlots + 3 * k, w, h),
                                                 read_image(readback, kFinalSlots + 3 * k + 1, w, h),
                                                 read_image(readback, kFinalSlots + 3 * k + 2, w, h)});
    }
    if (!opt.inner) {
        std::filesystem::create_directories(opt.out);
        bnr::io::ExrImage frame_exr;
        frame_exr.add(m1, {"R", "G", "B"});
        for (int c = 0; c < 3; ++c) {
            frame_exr.set(std::string("m2.") + "RGB"[c], plane(m2, c));
            // With emission separation, the frame's own directly visible emission (mean over its
            // samples, and its share of M2). bnr finds them by name, so without it they stay out.
            if (use_emission) {
                frame_exr.set(std::string("emission.") + "RGB"[c], plane(emission, c));
                frame_exr.set(std::string("m2.emission.") + "RGB"[c], plane(emission_m2, c));
            }
        }
        bnr::io::write_exr(opt.out + "/frame.exr", frame_exr);
        bnr::io::ExrImage gb;
        gb.add(nd, {"normal.X", "normal.Y", "normal.Z", "depth"});
        for (int c = 0; c < 3; ++c) {
            gb.set(std::string("albedo.") + "RGB"[c], plane(albedo, c));
            gb.set(std::string("position.") + "XYZ"[c], plane(position, c));
        }
        if (use_emission)  // the converged emission bnr added back: `bnr reconstruct` finds it by name
            for (int c = 0; c < 3; ++c) gb.set(std::string("emission.") + "RGB"[c], plane(converged_emission, c));
        gb.set("object_id", plane(emission, 3));
        bnr::io::write_exr(opt.out + "/gbuffer.exr", gb);
        bnr::io::ExrImage out_exr;
        out_exr.add(recon, {"R", "G", "B"});
        bnr::io::write_exr(opt.out + "/bnr.exr", out_exr);
        bnr::io::write_png_preview(opt.out + "/mc.png", m1);
        bnr::io::write_png_preview(opt.out + "/bnr.png", recon);
    }

    // Summary values for the tests: mean luminance of M1 and of bnr's output, non-finite counts,
    // the smallest M2 - M1^2 (relative), frame time.
    double lum = 0, lum_bnr = 0, min_var = 1e30;
    std::size_t nonfinite = 0;
    for (std::size_t i = 0; i < m1.pixel_count(); ++i) {
        for (int c = 0; c < 3; ++c) {
            const float a = m1.data[i * 4 + c], b = m2.data[i * 4 + c], r = recon.data[i * 4 + c];
            if (!std::isfinite(a) || !std::isfinite(b) || !std::isfinite(r)) ++nonfinite;
            const double v = double(b) - double(a) * a;
            min_var = std::min(min_var, v / std::max(1e-6, double(b)));
        }
        for (int c = 0; c < 4; ++c)
            if (!std::isfinite(nd.data[i * 4 + c]) || !std::isfinite(position.data[i * 4 + c]) ||
                !std::isfinite(albedo.data[i * 4 + c]))
                ++nonfinite;
        lum += 0.2126 * m1.data[i * 4] + 0.7152 * m1.data[i * 4 + 1] + 0.0722 * m1.data[i * 4 + 2];
        lum_bnr += 0.2126 * recon.data[i * 4] + 0.7152 * recon.data[i * 4 + 1] + 0.0722 * recon.data[i * 4 + 2];
    }
    lum /= double(m1.pixel_count());
    lum_bnr /= double(m1.pixel_count());
    const double total_ms = std::chrono::duration<double, std::milli>(frames_time).count();

    // ---- teardown
    for (auto& fe : fences) vkDestroyFence(dev, fe, nullptr);
    vkDestroyCommandPool(dev, pool, nullptr);
    bnr::pt::destroy(host.ref(), readback);
    bnr::pt::destroy(host.ref(), recon_image);

    if (!opt.inner)
        std::printf("stats: scene=%s sampler=%s size=%u spp=%d frame_ms=%.3f record_ms=%.3f mean_lum=%.6f bnr_mean_lum=%.6f "
                    "nonfinite=%zu min_rel_var=%.3g validation_messages=%d\n",
                    opt.scene.c_str(), opt.sampler.c_str(), w, opt.spp, total_ms / opt.spp, record_ms / opt.spp, lum, lum_bnr,
                    nonfinite, min_var, bnr::pt::HeadlessDevice::validation_messages());
    return nonfinite == 0 ? 0 : 3;
}

// ---------------------------------------------------------------- compare: the main job
// MC (white sampler) and BNDS rendered progressively, MC + bnr ("ours") reconstructed at each N from
// the accumulators at exactly N samples, against a converged reference rendered by the same tracer
// (white, another seed) and cached.
struct CompareOptions {
    std::string scene = "cornell";
    std::uint32_t size = 128;
    std::vector<int> spp = {4, 16};
    int ref_spp = 1024;
    std::string out = "bnr-compare";
    std::string cache;  // default <out>/cache
    std::uint32_t seed = 1;
    int max_depth = 6;
    BnrOptions bnr;  // for "ours"
    bool validation = false;
    bool quiet = false;
};
constexpr const char* kReferenceVersion = "pt1";  // bump when the tracer's output changes

CompareOptions parse_compare(int argc, char** argv) {
    CompareOptions o;
    for (int i = 2; i < argc; ++i) {
        std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) throw std::runtime_error("missing value after " + a);
            return argv[++i];
        };
        auto to_int = [&](const std::string& v, long lo, long hi) { return parse_int(a, v, lo, hi); };
        if (a == "--scene") o.scene = value();
        else if (a == "--size") o.size = static_cast<std::uint32_t>(to_int(value(), 8, 4096));
        else if (a == "--ref-spp") o.ref_spp = to_int(value(), 1, 1 << 20);
        else if (a == "--out") o.out = value();
        else if (a == "--cache") o.cache = value();
        else if (a == "--seed") o.seed = static_cast<std::uint32_t>(to_int(value(), 0, 1 << 29));
        else if (a == "--max-depth") o.max_depth = to_int(value(), 1, 64);
        else if (parse_bnr_option(a, value, o.bnr)) continue;
        else if (a == "--validation") o.validation = true;
        else if (a == "--quiet") o.quiet = true;
        else if (a == "--spp") {
            o.spp.clear();
            const std::string v = value();
            std::size_t start = 0;
            while (start <= v.size()) {
                const std::size_t comma = std::min(v.find(',', start), v.size());
                o.spp.push_back(to_int(v.substr(start, comma - start), 1, 1 << 20));
                start = comma + 1;
            }
            std::sort(o.spp.begin(), o.spp.end());
            o.spp.erase(std::unique(o.spp.begin(), o.spp.end()), o.spp.end());
        } else if (a == "--help" || a == "-h") {
            std::printf(
                "usage: bnr_pathtracer compare [--scene cornell|fog|caustics|textures] [--size 128] [--spp 4,16]\n"
                "                              [--ref-spp 1024] [--out bnr-compare] [--cache DIR] [--seed S] [--max-depth D]\n"
                "                              [--emission on|off] [--emission-spp 1024] [--settings default|poster]\n"
                "                              [--sigma0 S] [--color-sigma C] [--firefly-ratio R] [--sigma-exponent E]\n"
                "                              [--emission-balance-levels L] [--scale-selection risk|fixed]\n"
                "                              [--channel-mode shared|decorrelated|matched] [--variance-estimate pooled|within]\n"
                "                              [--validation] [--quiet]\n");
            std::exit(0);
        } else
            throw std::runtime_error("compare: unknown option '" + a + "' (see compare --help)");
    }
    bnr::pt::make_scene(o.scene);  // validates the name
    if (o.cache.empty()) o.cache = o.out + "/cache";
    return o;
}

bnr::ImageF rgb_of(const bnr::ImageF& img) {
    bnr::ImageF out(img.width, img.height, 3);
    for (std::size_t i = 0; i < img.pixel_count(); ++i)
        for (int c = 0; c < 3; ++c) out.data[i * 3 + c] = img.data[i * static_cast<std::size_t>(img.channels) + c];
    return out;
}

void write_rgb_exr(const std::string& path, const bnr::ImageF& img) {
    bnr::io::ExrImage e;
    e.add(img, {"R", "G", "B"});
    bnr::io::write_exr(path, e);
}

// MC | BNDS | ours | reference at the same exposure, and below each a 3x nearest-neighbour inset of
// the region around the light and the ceiling.
void write_side_by_side(const std::string& path, const std::vector<const bnr::ImageF*>& panels) {
    const int s = panels[0]->width, gap = 4, zoom = 3;
    const int crop = std::max(4, s / zoom);
    const int cx0 = std::clamp(s / 2 - crop / 2, 0, s - crop), cy0 = std::clamp(s / 5 - crop / 2, 0, s - crop);
    const int n = static_cast<int>(panels.size());
    const int W = n * s + (n - 1) * gap, H = s + gap + crop * zoom;
    std::vector<std::uint8_t> px(static_cast<std::size_t>(W) * H * 3, 48);
    for (int p = 0; p < n; ++p) {
        const std::vector<std::uint8_t> t = bnr::io::tonemap_srgb8(*panels[p], 0.0f);
        const int ch = panels[p]->channels >= 3 ? 3 : 1;
        auto put = [&](int x, int y, int sx, int sy) {
            for (int c = 0; c < 3; ++c)
                px[(static_cast<std::size_t>(y) * W + x) * 3 + c] = t[(static_cast<std::size_t>(sy) * s + sx) * ch + (ch == 3 ? c : 0)];
        };
        const int x0 = p * (s + gap);
        for (int y = 0; y < s; ++y)
            for (int x = 0; x < s; ++x) put(x0 + x, y, x, y);
        for (int y = 0; y < crop * zoom; ++y)
            for (int x = 0; x < crop * zoom; ++x) put(x0 + x, s + gap + y, cx0 + x / zoom, cy0 + y / zoom);
        // the inset's region outlined in the full view (not on the reference's pixels under it: a 1 px frame)
        for (int k = 0; k < crop; ++k)
            for (auto [x, y] : {std::pair{cx0 + k, cy0}, std::pair{cx0 + k, cy0 + crop - 1}, std::pair{cx0, cy0 + k},
                                std::pair{cx0 + crop - 1, cy0 + k}})
                for (int c = 0; c < 3; ++c) px[(static_cast<std::size_t>(y) * W + x0 + x) * 3 + c] = c == 0 ? 255 : 200;
    }
    bnr::io::write_png(path, W, H, 3, px);
}

// The fraction of pixels with a negative channel and the mean luminance (RGB, 3 or 4 channels).
struct PixelStats {
    double negative_fraction = 0, mean_luminance = 0;
};
PixelStats pixel_stats(const bnr::ImageF& img) {
    PixelStats s;
    const auto ch = static_cast<std::size_t>(img.channels);
    std::size_t negative = 0;
    for (std::size_t i = 0; i < img.pixel_count(); ++i) {
        const float* p = &img.data[i * ch];
        if (p[0] < 0 || p[1] < 0 || p[2] < 0) ++negative;
        s.mean_luminance += 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
    }
    s.negative_fraction = double(negative) / double(img.pixel_count());
    s.mean_luminance /= double(img.pixel_count());
    return s;
}

int run_compare(const CompareOptions& co) {
    const auto t0 = std::chrono::steady_clock::now();
    std::filesystem::create_directories(co.out);
    std::filesystem::create_directories(co.cache);
    Options base;
    base.scene = co.scene;
    base.size = co.size;
    base.seed = co.seed;
    base.max_depth = co.max_depth;
    base.bnr = co.bnr;
    base.validation = co.validation;
    base.quiet = co.quiet;
    base.inner = true;
    base.bnr_every = 0;
    base.out = co.out;

    // The reference: cached by scene, size, sample count, depth and tracer version.
    char key[256];
    std::snprintf(key, sizeof key, "reference_%s_s%u_spp%d_d%d_%s.exr", co.scene.c_str(), co.size, co.ref_spp, co.max_depth,
                  kReferenceVersion);
    const std::string cached = co.cache + "/" + key;
    bnr::ImageF reference;
    if (std::filesystem::exists(cached)) {
        const bnr::io::ExrImage e = bnr::io::read_exr(cached);
        if (e.width != static_cast<int>(co.size) || e.height != static_cast<int>(co.size))
            throw std::runtime_error(cached + ": unexpected size");
        reference = bnr::ImageF(e.width, e.height, 3);
        for (int c = 0; c < 3; ++c) {
            const auto& pl = e.channel(std::string(1, "RGB"[c]));
            for (std::size_t i = 0; i < pl.size(); ++i) reference.data[i * 3 + c] = pl[i];
        }
        std::printf("reference: cached (%s)\n", cached.c_str());
    } else {
        Options ro = base;
        ro.sampler = "white";
        ro.spp = co.ref_spp;
        ro.seed = co.seed + 7919;  // independent of the compared renders
        ro.progress = "reference";
        RunResult rr;
        const int rc = run(ro, &rr);
        if (rc != 0) return rc;
        reference = rgb_of(rr.m1);
        write_rgb_exr(cached, reference);
        std::printf("reference: rendered %d spp, cached as %s\n", co.ref_spp, cached.c_str());
    }
    std::fflush(stdout);
    write_rgb_exr(co.out + "/reference.exr", reference);

    // MC and BNDS, progressively, snapshot at each N.
    RunResult renders[2];
    const char* samplers[2] = {"white", "bnds"};
    for (int k = 0; k < 2; ++k) {
        Options o = base;
        o.sampler = samplers[k];
        o.spp = co.spp.back();
        o.snapshots = co.spp;
        o.progress = k == 0 ? "mc" : "bnds";
        const int rc = run(o, &renders[k]);
        if (rc != 0) return rc;
    }

    const int tile = bnr::analysis::effective_tile(static_cast<int>(co.size), static_cast<int>(co.size), 64);
    std::printf("\n%-6s %-6s %12s %12s %8s %8s %10s %9s %8s %8s\n", "N", "method", "mse", "pmse_s1", "lf_025", "mse/mc", "pmse_s1/mc",
                "lf_025/mc", "neg_px", "energy");
    std::string json = "{\n  \"scene\": \"" + co.scene + "\",\n  \"size\": " + std::to_string(co.size) +
                       ",\n  \"ref_spp\": " + std::to_string(co.ref_spp) + ",\n  \"rows\": [";
    bool first_row = true;
    for (std::size_t k = 0; k < co.spp.size(); ++k) {
        const int n = co.spp[k];
        const bnr::ImageF mc = rgb_of(renders[0].snapshots[k].m1);
        const bnr::ImageF bnds = rgb_of(renders[1].snapshots[k].m1);
        const bnr::ImageF ours = rgb_of(renders[0].snapshots[k].recon);
        const std::string suffix = "_n" + std::to_string(n);
        write_rgb_exr(co.out + "/mc" + suffix + ".exr", mc);
        write_rgb_exr(co.out + "/bnds" + suffix + ".exr", bnds);
        write_rgb_exr(co.out + "/ours" + suffix + ".exr", ours);
        write_side_by_side(co.out + "/compare" + suffix + ".png", {&mc, &bnds, &ours, &reference});

        const bnr::ImageF* methods[3] = {&mc, &bnds, &ours};
        const char* names[3] = {"mc", "bnds", "ours"};
        const std::uint8_t colours[3][3] = {{200, 40, 40}, {40, 110, 220}, {20, 150, 60}};
        std::vector<bnr::analysis::PlotCurve> curves;
        bnr::analysis::ErrorMetrics m[3];
        const PixelStats ps_mc = pixel_stats(mc);
        const double ref_y = pixel_stats(reference).mean_luminance;
        for (int j = 0; j < 3; ++j) {
            m[j] = bnr::analysis::error_metrics(*methods[j], reference);
            bnr::analysis::PlotCurve curve;
            curve.values = bnr::analysis::radial_power_spectrum(bnr::analysis::luminance_error(*methods[j], reference), tile);
            curve.r = colours[j][0];
            curve.g = colours[j][1];
            curve.b = colours[j][2];
            curve.label = names[j];
            curves.push_back(std::move(curve));
            const PixelStats ps = pixel_stats(*methods[j]);
            const double energy = ps.mean_luminance / ps_mc.mean_luminance - 1.0;  // against the MC input
            // Against the converged reference: how much farther from it than MC (the quality bar).
            const double energy_excess = (std::abs(ps.mean_luminance - ref_y) - std::abs(ps_mc.mean_luminance - ref_y)) / ref_y;
            std::printf("%-6d %-6s %12.5g %12.5g %8.4f %8.3f %10.3f %9.3f %7.2f%% %+7.2f%%\n", n, names[j], m[j].mse, m[j].pmse_s1,
                        m[j].lf_025, m[j].mse / m[0].mse, m[j].pmse_s1 / m[0].pmse_s1, m[j].lf_025 / m[0].lf_025,
                        100.0 * ps.negative_fraction, 100.0 * energy);
            char row[512];
            std::snprintf(row, sizeof row,
                          "%s\n    {\"n\": %d, \"method\": \"%s\", \"mse\": %.6g, \"pmse_s1\": %.6g, \"pmse_s1_48\": %.6g, "
                          "\"pmse_s2\": %.6g, \"lf_010\": %.6g, \"lf_025\": %.6g, \"hf_lf_db\": %.6g, \"negative_fraction\": %.6g, "
                          "\"energy\": %.6g, \"energy_vs_ref_excess\": %.6g}",
                          first_row ? "" : ",", n, names[j], m[j].mse, m[j].pmse_s1, m[j].pmse_s1_48, m[j].pmse_s2, m[j].lf_010,
                          m[j].lf_025, m[j].hf_lf_db, ps.negative_fraction, energy, energy_excess);
            json += row;
            first_row = false;
        }
        const int pw = 640, ph = 400;
        bnr::io::write_png(co.out + "/spectra" + suffix + ".png", pw, ph, 3, bnr::analysis::plot_radial_spectra(curves, tile, pw, ph));
    }
    json += "\n  ]\n}\n";
    bnr::io::write_file_atomic(co.out + "/metrics.json", json);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("\ncompare: scene=%s size=%u ref_spp=%d time_s=%.1f validation_messages=%d out=%s\n", co.scene.c_str(), co.size,
                co.ref_spp, seconds, bnr::pt::HeadlessDevice::validation_messages(), co.out.c_str());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    int status = 0;
    try {
        const bool compare = argc > 1 && std::string(argv[1]) == "compare";
        bool validation = false;
        if (compare) {
            const CompareOptions co = parse_compare(argc, argv);
            validation = co.validation;
            status = run_compare(co);
        } else {
            const Options opt = parse(argc, argv);
            validation = opt.validation;
            status = run(opt);
        }
        if (validation && bnr::pt::HeadlessDevice::validation_messages() > 0) {
            std::fprintf(stderr, "bnr_pathtracer: %d validation message(s)\n", bnr::pt::HeadlessDevice::validation_messages());
            status = 2;
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bnr_pathtracer: error: %s\n", e.what());
        return 1;
    }
    return status;
}
