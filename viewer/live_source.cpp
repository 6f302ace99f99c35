#include "live_source.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include <imgui.h>

#include "bnr/io/exr.hpp"
#include "gpu_commands.hpp"
#include "reference_file.hpp"
#include "scene.hpp"

namespace bnr::viewer {
namespace {

constexpr const char* kReferenceVersion = "pt1";  // the tracer version key of bnr_pathtracer compare's cache
constexpr std::uint32_t kReferenceSeedOffset = 7919;  // compare's: independent of the compared renders
constexpr std::uint32_t kEmissionSeedOffset = 104729;  // bnr_pathtracer's emission-only pass
constexpr int kEmissionSpp = 64;  // bnr_pathtracer's --emission-spp is 1024; the viewer traces this in its first batch, kept short

}  // namespace

LiveSource::LiveSource(const UploadContext& upload, const LiveConfig& config) : upload_(upload), config_(config) {
    scenes_ = bnr::pt::scene_names();
    const auto it = std::find(scenes_.begin(), scenes_.end(), config_.tracer.scene);
    if (it == scenes_.end()) {
        std::string names;
        for (const std::string& s : scenes_) names += (names.empty() ? "" : ", ") + s;
        throw std::runtime_error("unknown scene '" + config_.tracer.scene + "' (scenes: " + names + ")");
    }
    scene_index_ = static_cast<int>(it - scenes_.begin());
    create_tracer();
    find_reference();
    want_reference_ = config_.render_reference && !reference();
}

LiveSource::~LiveSource() {
    tracer_.reset();
    emission_tracer_.reset();
    ref_tracer_.reset();
    if (has_loaded_reference_) bnr::pt::destroy(upload_.device, loaded_reference_);
}

void LiveSource::create_tracer() {
    tracer_.reset();
    emission_tracer_.reset();
    tracer_ = std::make_unique<bnr::pt::Tracer>(upload_.device, config_.tracer);
    // Traced in the first record(): it does not depend on N, so a reset keeps it.
    bnr::pt::TracerConfig ec = config_.tracer;
    ec.emission_only = true;
    ec.sampler = bnr::pt::Sampler::White;
    ec.seed = config_.tracer.seed + kEmissionSeedOffset;
    emission_tracer_ = std::make_unique<bnr::pt::Tracer>(upload_.device, ec);
    ++version_;
}

bnr::Inputs LiveSource::inputs() const {
    bnr::Inputs in = tracer_->bnr_inputs();
    if (emission_tracer_->frames() >= kEmissionSpp) {
        const VkFormat f = VK_FORMAT_R32G32B32A32_SFLOAT;
        auto ref = [&](const bnr::pt::GpuImage& g) { return bnr::ImageRef{g.image, g.view, f, VK_IMAGE_LAYOUT_GENERAL}; };
        in.emission = ref(tracer_->image(bnr::pt::Tracer::kEmissionId));  // RGB; A (the object id) is not read
        in.emission_second_moment = ref(tracer_->image(bnr::pt::Tracer::kEmissionSecondMoment));
        in.converged_emission = ref(emission_tracer_->image(bnr::pt::Tracer::kMean));
    }
    return in;
}

std::string LiveSource::cache_path() const {
    char key[256];
    std::snprintf(key, sizeof key, "reference_%s_s%u_spp%d_d%d_%s.exr", config_.tracer.scene.c_str(), config_.tracer.width,
                  config_.reference_spp, config_.tracer.max_depth, kReferenceVersion);
    return (std::filesystem::path(config_.reference_cache) / key).string();
}

void LiveSource::find_reference() {
    if (has_loaded_reference_) bnr::pt::destroy(upload_.device, loaded_reference_);
    has_loaded_reference_ = false;
    ref_tracer_.reset();
    rendering_reference_ = false;
    ++reference_version_;
    std::string path = config_.reference_file;
    if (path.empty() && config_.tracer.width == config_.tracer.height && std::filesystem::exists(cache_path())) path = cache_path();
    if (path.empty()) {
        reference_note_ = "none (render one below, or pass --reference)";
        return;
    }
    const bnr::ImageF ref = read_reference_exr(path);  // throws naming the file
    if (ref.width != static_cast<int>(width()) || ref.height != static_cast<int>(height()))
        throw std::runtime_error(path + ": the reference is " + std::to_string(ref.width) + "x" + std::to_string(ref.height) +
                                 ", the render " + std::to_string(width()) + "x" + std::to_string(height()));
    loaded_reference_ = bnr::pt::make_storage_image(upload_.device, width(), height(), VK_IMAGE_USAGE_TRANSFER_DST_BIT);
    has_loaded_reference_ = true;
    upload_image(upload_, loaded_reference_, ref);
    reference_note_ = path;
}

const bnr::pt::GpuImage* LiveSource::reference() const {
    if (has_loaded_reference_) return &loaded_reference_;
    if (ref_tracer_ && !rendering_reference_) return &ref_tracer_->image(bnr::pt::Tracer::kMean);
    return nullptr;
}

bool LiveSource::update() {
    bool recreated = false;
    if (want_recreate_) {
        want_recreate_ = false;
        config_.tracer.scene = scenes_[static_cast<std::size_t>(scene_index_)];
        create_tracer();
        // A --reference file belongs to the scene it was given with.
        config_.reference_file.clear();
        try {
            find_reference();
        } catch (const std::exception& e) {
            reference_note_ = std::string("unusable: ") + e.what();
        }
        recreated = true;
    }
    if (want_reference_) {
        want_reference_ = false;
        bnr::pt::TracerConfig rc = config_.tracer;
        rc.sampler = bnr::pt::Sampler::White;
        rc.seed = config_.tracer.seed + kReferenceSeedOffset;
        ref_tracer_ = std::make_unique<bnr::pt::Tracer>(upload_.device, rc);
        rendering_reference_ = true;
        reference_note_ = "rendering";
        recreated = true;
    }
    return recreated;
}

void LiveSource::record(VkCommandBuffer cmd, int frames_wanted) {
    frames_recorded_ = 0;
    if (emission_tracer_->frames() < kEmissionSpp) {
        while (emission_tracer_->frames() < kEmissionSpp) emission_tracer_->record_frame(cmd);
        ++version_;
    }
    if (!config_.paused || tracer_->frames() == 0) {
        int n = std::max(1, frames_wanted);
        if (config_.target_frames > 0) n = std::min(n, config_.target_frames - tracer_->frames());
        for (int i = 0; i < n; ++i) tracer_->record_frame(cmd);
        frames_recorded_ = std::max(0, n);
        if (frames_recorded_ > 0) ++version_;
    }
    if (rendering_reference_) {
        const int n = std::min(std::max(1, frames_wanted), config_.reference_spp - ref_tracer_->frames());
        for (int i = 0; i < n; ++i) ref_tracer_->record_frame(cmd);
    }
}

void LiveSource::frame_done() {
    if (rendering_reference_ && ref_tracer_->frames() >= config_.reference_spp) {
        rendering_reference_ = false;
        ++reference_version_;
        reference_note_ = "rendered here, " + std::to_string(config_.reference_spp) + " spp";
        save_rendered_reference();
    }
}

void LiveSource::save_rendered_reference() {
    // Read the mean back and cache it where bnr_pathtracer compare looks (same key and format).
    const std::uint32_t w = width(), h = height();
    bnr::pt::GpuBuffer buf = bnr::pt::make_host_buffer(upload_.device, VkDeviceSize(w) * h * 16, VK_BUFFER_USAGE_TRANSFER_DST_BIT);
    try {
        submit_and_wait(upload_.device.device, upload_.queue, upload_.pool, [&](VkCommandBuffer cmd) {
            const VkImage img = ref_tracer_->image(bnr::pt::Tracer::kMean).image;
            image_barrier(cmd, img, VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT,
                          VK_ACCESS_MEMORY_WRITE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
            copy_image_to_buffer(cmd, img, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, buf.buffer, 0, w, h);
            image_barrier(cmd, img, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_TRANSFER_BIT, 0,
                          VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_ACCESS_MEMORY_READ_BIT | VK_ACCESS_MEMORY_WRITE_BIT);
        });
        bnr::ImageF img(static_cast<int>(w), static_cast<int>(h), 4);
        std::memcpy(img.data.data(), buf.mapped, img.data.size() * sizeof(float));
        bnr::io::ExrImage exr;
        exr.add(img, {"R", "G", "B"});
        if (w == h) {
            std::filesystem::create_directories(config_.reference_cache);
            bnr::io::write_exr(cache_path(), exr);
            reference_note_ += ", cached as " + cache_path();
        }
    } catch (const std::exception& e) {
        reference_note_ += std::string(" (not cached: ") + e.what() + ")";
    }
    bnr::pt::destroy(upload_.device, buf);
}

void LiveSource::record_visibility(VkCommandBuffer cmd) const {
    tracer_->record_visibility(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                               VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_TRANSFER_READ_BIT);
    if (emission_tracer_->frames() > 0)
        emission_tracer_->record_visibility(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
    if (ref_tracer_ && ref_tracer_->frames() > 0)
        ref_tracer_->record_visibility(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                                       VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_TRANSFER_READ_BIT);
}

void LiveSource::start_automation(int frames) {
    config_.target_frames = frames;
    config_.paused = false;
}

bool LiveSource::busy() const {
    const bool tracing = !config_.paused && (config_.target_frames == 0 || tracer_->frames() < config_.target_frames);
    return tracing || rendering_reference_;
}

void LiveSource::reset() {
    tracer_->reset();
    ++version_;
}

void LiveSource::draw_controls() {
    std::vector<const char*> names;
    for (const std::string& s : scenes_) names.push_back(s.c_str());
    if (ImGui::Combo("scene", &scene_index_, names.data(), static_cast<int>(names.size()))) want_recreate_ = true;
    int sampler = config_.tracer.sampler == bnr::pt::Sampler::Bnds ? 1 : 0;
    const char* samplers[] = {"white (plain MC)", "bnds (blue-noise dithered)"};
    if (ImGui::Combo("sampler", &sampler, samplers, 2)) {
        config_.tracer.sampler = sampler == 1 ? bnr::pt::Sampler::Bnds : bnr::pt::Sampler::White;
        want_recreate_ = true;
    }
    if (ImGui::SliderInt("max depth", &config_.tracer.max_depth, 1, 16)) want_recreate_ = true;
    if (ImGui::Button(config_.paused ? "resume (space)" : "pause (space)")) toggle_pause();
    ImGui::SameLine();
    if (ImGui::Button("reset (R)")) reset();
    ImGui::SetNextItemWidth(120);
    ImGui::InputInt("stop at N (0: never)", &config_.target_frames, 16, 256);
    config_.target_frames = std::max(0, config_.target_frames);
    ImGui::Text("N = %d spp, %ux%u", tracer_->frames(), width(), height());
    ImGui::TextDisabled("converged emission: %d spp emission-only pass", emission_tracer_->frames());
    ImGui::TextWrapped("reference: %s", reference_note_.c_str());
    if (rendering_reference_) {
        ImGui::ProgressBar(static_cast<float>(ref_tracer_->frames()) / static_cast<float>(config_.reference_spp));
    } else if (!reference()) {
        ImGui::SetNextItemWidth(120);
        ImGui::InputInt("reference spp", &config_.reference_spp, 256, 1024);
        config_.reference_spp = std::max(16, config_.reference_spp);
        if (ImGui::Button("render reference")) want_reference_ = true;
    }
}

std::string LiveSource::describe() const {
    return config_.tracer.scene + ", " + bnr::pt::sampler_name(config_.tracer.sampler) + ", N = " + std::to_string(tracer_->frames());
}

std::string LiveSource::file_stem() const { return config_.tracer.scene + "_" + bnr::pt::sampler_name(config_.tracer.sampler) + "_N" + std::to_string(tracer_->frames()); }

std::vector<std::string> LiveSource::input_paths() const {
    std::vector<std::string> p;
    if (!config_.reference_file.empty()) p.push_back(config_.reference_file);
    return p;
}

}  // namespace bnr::viewer
