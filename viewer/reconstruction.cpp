#include "reconstruction.hpp"

#include "bnr/pass_plan.hpp"
#include "gpu_commands.hpp"

namespace bnr::viewer {

Reconstruction::Reconstruction(std::shared_ptr<bnr::Context> context, const UploadContext& upload, std::uint32_t width,
                               std::uint32_t height, const MaskChoice& mask)
    : context_(std::move(context)), upload_(upload) {
    configure(width, height, mask);
}

Reconstruction::~Reconstruction() {
    reconstructor_.reset();
    release_images();
}

void Reconstruction::release_images() {
    for (bnr::pt::GpuImage* g : {&color_, &mean_, &variance_})
        if (g->image) bnr::pt::destroy(upload_.device, *g);
}

void Reconstruction::configure(std::uint32_t width, std::uint32_t height, const MaskChoice& mask, const bnr::Mask* generated) {
    if (reconstructor_ && width == width_ && height == height_ && mask == mask_) return;
    bnr::Mask own;
    if (!mask.builtin() && !generated) {
        own = bnr::Mask::generate({mask.size, 4, mask.seed});
        generated = &own;
    }
    reconstructor_.reset();
    reconstructor_ = std::make_unique<bnr::Reconstructor>(context_, width, height, mask.builtin() ? bnr::Mask::builtin() : *generated);
    try {
        reconstructor_->set_pass_timing(true);  // the overlay shows each pass's GPU time
    } catch (const bnr::Error&) {
        // no timestamps on this queue: only the total (the engine's own timer) is shown
    }
    try {
        // A sigma0 change on the same inputs runs only the levels the new kernel does not share.
        reconstructor_->set_level_reuse(true);
    } catch (const bnr::Error&) {
        // not enough device memory for the checkpoint: every reconstruction runs every level
    }
    mask_ = mask;
    if (width != width_ || height != height_ || !color_.image) {
        release_images();
        width_ = width;
        height_ = height;
        const VkImageUsageFlags clear = VK_IMAGE_USAGE_TRANSFER_DST_BIT;
        color_ = bnr::pt::make_storage_image(upload_.device, width, height, clear);
        mean_ = bnr::pt::make_storage_image(upload_.device, width, height, clear);
        variance_ = bnr::pt::make_storage_image(upload_.device, width, height, clear);
        // Cleared to black in GENERAL, so every later use (bnr, the compositor) starts from one layout.
        submit_and_wait(upload_.device.device, upload_.queue, upload_.pool, [&](VkCommandBuffer cmd) {
            const VkClearColorValue black{};
            const VkImageSubresourceRange range{VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
            for (VkImage img : {color_.image, mean_.image, variance_.image}) {
                image_barrier(cmd, img, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, 0,
                              VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
                vkCmdClearColorImage(cmd, img, VK_IMAGE_LAYOUT_GENERAL, &black, 1, &range);
            }
        });
    }
    version_ = 0;  // nothing reconstructed with this reconstructor yet
}

bool Reconstruction::needed(std::uint64_t source_version, const bnr::Settings& settings, bool emission) const {
    return version_ == 0 || source_version != last_source_ || settings != last_settings_ || emission != last_emission_;
}

void Reconstruction::record(VkCommandBuffer cmd, const bnr::Inputs& source_inputs, const bnr::Settings& settings,
                            std::uint64_t source_version, bool emission) {
    bnr::Inputs inputs = source_inputs;
    // The same frame as last time (only the settings changed): bnr may start from its levels.
    inputs.same_as_previous = version_ > 0 && source_version == last_source_ && emission == last_emission_;
    if (!emission) inputs.emission = inputs.emission_second_moment = inputs.converged_emission = bnr::ImageRef{};
    bnr::Outputs out;
    const VkFormat f = VK_FORMAT_R32G32B32A32_SFLOAT;
    out.color = {color_.image, color_.view, f, VK_IMAGE_LAYOUT_GENERAL};
    out.mean = {mean_.image, mean_.view, f, VK_IMAGE_LAYOUT_GENERAL};
    out.variance = {variance_.image, variance_.view, f, VK_IMAGE_LAYOUT_GENERAL};
    out.final_layout = VK_IMAGE_LAYOUT_GENERAL;
    reconstructor_->record(cmd, inputs, out, settings);
    passes_ = 2 + bnr::plan_passes(settings, inputs.spp).dispatched_levels;
    last_source_ = source_version;
    last_settings_ = settings;
    last_emission_ = emission;
    ++version_;
}

}  // namespace bnr::viewer
