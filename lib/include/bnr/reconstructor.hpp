#pragma once
// The reconstructor: sized for one resolution, it records every pass of one frame's reconstruction
// into a command buffer (embedded mode), or runs it on host images (convenience mode).
#include <chrono>
#include <cstdint>
#include <memory>

#include <vulkan/vulkan.h>

#include "bnr/context.hpp"
#include "bnr/error.hpp"
#include "bnr/image.hpp"
#include "bnr/mask.hpp"
#include "bnr/pass_timings.hpp"
#include "bnr/settings.hpp"

namespace bnr {

// One of the host's images. It must be a 2D image of the reconstructor's size, created with
// VK_IMAGE_USAGE_STORAGE_BIT, in the format named for its role below; `layout` is its layout when
// the recorded commands start executing.
struct ImageRef {
    VkImage image = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;
    VkFormat format = VK_FORMAT_UNDEFINED;
    VkImageLayout layout = VK_IMAGE_LAYOUT_UNDEFINED;
    bool present() const { return image != VK_NULL_HANDLE; }
};

struct Inputs {
    ImageRef mean;           // M1: mean of the samples, RGB(A), R32G32B32A32_SFLOAT
    ImageRef second_moment;  // M2: mean of the squared samples, RGB(A), R32G32B32A32_SFLOAT
    ImageRef normal_depth;   // shading normal XYZ + linear depth in A, R32G32B32A32_SFLOAT
    ImageRef albedo;         // optional, RGB(A), R32G32B32A32_SFLOAT
    ImageRef position;       // optional world-space position XYZ(A), R32G32B32A32_SFLOAT: enables the
                             // plane term (recommended: robust to antialiased G-buffers)
    ImageRef spp_image;      // optional per-pixel sample count, R32_SFLOAT
    float spp = 0.0f;        // the frame's sample count N (used when spp_image is absent), >= 1
    // With spp_image: a lower bound of its values, used to plan the number of a-trous levels.
    // Pixels with fewer samples are filtered with the kernel of this bound.
    float spp_lower_bound = 1.0f;
    // The layout every input image is left in when the recorded commands finish.
    VkImageLayout final_layout = VK_IMAGE_LAYOUT_GENERAL;
    // The host's promise that these are the images of this reconstructor's previous record(), with
    // the same pixels (only the settings changed): with Reconstructor::set_level_reuse on, the
    // a-trous levels that the previous kernel and this one share are then taken from that
    // record() instead of being run again. Ignored without level reuse.
    bool same_as_previous = false;

    // Optional: directly visible emission, separated from the rest
    // (docs/api.md#directly-visible-emission). With `emission` and `emission_second_moment` bnr
    // filters only the non-emitted radiance (M1 - emission, M2 - emission_second_moment) and adds
    // emission back after the remap: `converged_emission` if given, else `emission`.
    // All R32G32B32A32_SFLOAT.
    ImageRef emission;                // mean over the frame's samples of the directly visible emission e
    ImageRef emission_second_moment;  // mean over the samples of L^2 - (L - e)^2 (= mean of e^2 where
                                      // the emitter does not also reflect light)
    ImageRef converged_emission;      // from the G-buffer: a converged, antialiased image of e

    // Optional: the host's own estimate of the expected value (e.g. a denoiser's output), RGB(A),
    // R32G32B32A32_SFLOAT. It replaces the filtered mean in the remap and is the output's mean
    // (emission included: nothing is added back); the remap variance still comes from bnr's filter
    // (docs/api.md#bring-your-own-mean).
    ImageRef host_mean;
};

struct Outputs {
    ImageRef color;     // the reconstruction, R32G32B32A32_SFLOAT (A = 1)
    ImageRef mean;      // optional debug output: the filtered mean E (plus the emission added back,
                        // so color - mean is the remapped noise), RGB + A = 1
    ImageRef variance;  // optional debug output: the remap variance per channel, RGB + A = kappa
    ImageRef debug;     // optional debug layers: what the method chose per pixel (docs/api.md#debug-layers):
                        // R = the allowance of the last level (1: full kernel, 0: stopped widening),
                        // G = the levels the pixel took part in (0: left as Monte Carlo rendered it),
                        // B = its last risk ratio (squared bias over variance in its 5x5 window),
                        // A = the variance estimate the remap used (1 within-pixel, 0 pooled)
    // The layout every output image is left in, e.g. TRANSFER_SRC_OPTIMAL or
    // SHADER_READ_ONLY_OPTIMAL for the host's next use.
    VkImageLayout final_layout = VK_IMAGE_LAYOUT_GENERAL;
};

// Host images for the convenience path: views of the host's pixels, read once into the staging
// buffer (an ImageF converts implicitly: f.mean = &image). Sizes must match the reconstructor;
// channels as above (mean / second moment / albedo / position / emission / host mean: 3 or 4
// channels, normal_depth: 4, spp_image: 1). The normal and the depth may come apart instead of
// normal_depth: `normal` (3 or 4 channels, XYZ used) and `depth` (1 channel).
struct HostFrame {
    ImageView mean;
    ImageView second_moment;
    ImageView normal_depth;
    ImageView albedo;
    ImageView spp_image;
    float spp = 0.0f;
    ImageView position;
    // Optional directly visible emission, as Inputs::emission etc.
    ImageView emission;
    ImageView emission_second_moment;
    ImageView converged_emission;
    ImageView host_mean;  // as Inputs::host_mean
    ImageView normal;     // with depth, in place of normal_depth
    ImageView depth;
    // As Inputs::same_as_previous: the pixels of the previous run() (they are uploaded all the same).
    bool same_as_previous = false;
};

// What run() brings back besides the colour (the passes skip what is not wanted).
struct HostOutputs {
    bool mean = true;
    bool variance = true;
    bool debug = true;
    static HostOutputs color_only() { return {false, false, false}; }
};

// How run() moves the host's pixels to the device and the results back.
enum class HostTransfer {
    // Straight into and out of mapped images where the device shares its memory with the host (a
    // CPU device such as lavapipe, an integrated GPU), else through staging buffers and copies.
    Automatic,
    Staging,  // always through staging buffers and copies on the queue
};

// Images not asked for (HostOutputs) are empty (width 0).
struct HostResult {
    ImageF color;     // 4 channels
    ImageF mean;      // 4 channels: the filtered mean, plus the emission added back
    ImageF variance;  // 4 channels: the remap variance (of the non-emitted radiance), A = kappa
    ImageF debug;     // 4 channels: the debug layers, as Outputs::debug
};

// With scale selection by risk every a-trous level runs twice, a trial run for the risk estimate
// and the gated run with the allowances it gives, which differs from the trial only near the
// allowances that changed. With tile gating the trial also writes the level's result and the
// gated run recomputes only the 8 x 8 tiles within reach of a changed allowance (dispatched
// indirectly): that pays where few change (smooth or well-sampled frames) and costs where most do
// (the trial's full result is dearer; low N on real renders). The output is the same either way.
enum class TileGating {
    Auto,  // each level takes it where that level's run in the last record() that ran it listed at
           // most half the tiles; a level not run before, from N = 4 (the default)
    On,    // every level
    Off,   // none: the trial writes only the risk entries and the gated run computes every pixel
};

// Threads: one thread at a time may be inside a Reconstructor's record() or run() (a second one
// gets Error(InvalidArgument) rather than a data race). Reconstructors are independent of each
// other: several may share one Context and run() from different threads at once (Context::submit
// serialises their submissions).
class Reconstructor {
public:
    Reconstructor(std::shared_ptr<Context> context, std::uint32_t width, std::uint32_t height,
                  const Mask& mask = Mask::builtin());
    ~Reconstructor();
    Reconstructor(const Reconstructor&) = delete;
    Reconstructor& operator=(const Reconstructor&) = delete;

    std::uint32_t width() const;
    std::uint32_t height() const;

    // Records the whole reconstruction into `cmd` (which must be recording, outside a render pass,
    // on a queue of the context's queue family). Host images are left in Inputs::final_layout and
    // Outputs::final_layout (GENERAL by default) behind a final barrier that makes bnr's writes
    // visible to, and its reads finish before, any later command: the host needs no barrier of its
    // own. (A host that changes a layout itself later must chain from COMPUTE_SHADER/SHADER_WRITE.)
    // The images and this reconstructor must stay alive until the command buffer has executed.
    void record(VkCommandBuffer cmd, const Inputs& inputs, const Outputs& outputs,
                const Settings& settings);

    // record() keeps descriptor sets for every combination of image views it has seen, keyed by the
    // views' handles. Before destroying image views that were passed to record(), or when reusing
    // handles, call this (no command buffer recorded by this reconstructor may still be pending).
    // It also drops level reuse's checkpoint: the next record() runs every level.
    void forget_image_views();

    // Uploads, runs on the context's queue, waits, downloads the colour and what `outputs` asks
    // for. Needs a context with a queue. A device that does not finish within wait_timeout() is
    // Error(VulkanError) "did not finish within ..." (the work may still be running: the next run()
    // waits for it first, under the same timeout); a lost device is Error(VulkanError) naming
    // VK_ERROR_DEVICE_LOST. run() never waits forever.
    HostResult run(const HostFrame& frame, const Settings& settings, const HostOutputs& outputs = {});
    // The same into `result`, whose images are reused where they already have the size and the
    // channels (a host that calls run() every frame then allocates nothing: a fresh image of
    // tens of MB costs its page faults, about 100 ms at 2560 x 1440 on a virtual machine). Images
    // not asked for are left empty, as above. On an error `result` may hold partial contents.
    void run(const HostFrame& frame, const Settings& settings, const HostOutputs& outputs, HostResult& result);

    // How run() moves the data (HostTransfer::Automatic by default). A change takes effect at the
    // next run(), which then makes its images anew.
    void set_host_transfer(HostTransfer transfer);
    HostTransfer host_transfer() const;
    // Whether the last run() wrote and read mapped images directly (false before the first run()).
    bool run_used_mapped_images() const;

    // How long run() waits for the device (default 10 minutes: a 4K frame on a slow CPU device
    // takes well under one). At least 1 microsecond.
    void set_wait_timeout(std::chrono::nanoseconds timeout);
    std::chrono::nanoseconds wait_timeout() const;

    // Level reuse (off by default), for live tuning of sigma0 or the sigma exponent: every later
    // record() (and run()) also keeps a copy of the cascade's state after the deepest of its a-trous
    // levels that is a full B3 level (each level's result depends on sigma only through its taps,
    // and all levels but the last are full ones). A record() whose Inputs::same_as_previous is set
    // then starts from that state where it can: the same input views, a uniform N (no spp_image),
    // every setting the cascade reads unchanged except sigma0 and the sigma exponent, and at least
    // as many full levels for the new kernel. Its output is then the same, bit for bit, as without
    // reuse; where the conditions do not hold the record() runs every level (and keeps a new copy).
    // The previous record()'s commands must have executed before this one's (in submission order,
    // as for any two frames of one reconstructor). Costs five more RGBA32F images of the frame size
    // (Error(OutOfMemory) if the device does not have them) and, per record(), one or two copies
    // (taking the state, keeping it) of up to five images. Call it while no command buffer recorded
    // by this reconstructor is pending (as forget_image_views); run() returns only after its own.
    void set_level_reuse(bool enabled);
    bool level_reuse() const;
    // The a-trous levels the last record() took from the previous one (0: it ran all of them).
    int reused_levels() const;

    // Tile gating, with scale selection by risk (TileGating; the output is the same, bit for bit,
    // in every mode). Call it while no command buffer recorded by this reconstructor is pending.
    void set_tile_gating(TileGating mode);
    TileGating tile_gating() const;
    // How many of the last record()'s a-trous levels ran with tile gating.
    int tile_gated_levels() const;

    // Pass timing (off by default): every later record() (and run(), with its upload and download)
    // also writes GPU timestamps between its passes into a query pool of this reconstructor. Throws
    // Error(Unsupported) if the queue family has no timestamps.
    void set_pass_timing(bool enabled);
    bool pass_timing() const;
    // The passes' GPU times of the last frame recorded with timing, once its command buffer has
    // executed (`available` false before that, and with timing off). Never waits.
    PassTimings pass_timings() const;

    struct State;

private:
    std::unique_ptr<State> state_;
};

}  // namespace bnr
