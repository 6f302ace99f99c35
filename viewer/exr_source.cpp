#include "exr_source.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <regex>
#include <stdexcept>

#include <imgui.h>

#include "bnr/error.hpp"
#include "bnr/io/exr.hpp"
#include "reference_file.hpp"

namespace bnr::viewer {

namespace fs = std::filesystem;
using bnr::io::Role;

std::vector<std::string> expand_sequence(const std::string& pattern) {
    const fs::path p(pattern);
    const std::string name = p.filename().string();
    const auto first = name.find('#');
    if (first == std::string::npos) {
        if (!fs::exists(pattern)) throw bnr::Error(bnr::ErrorCode::IoError, pattern + ": no such file");
        return {pattern};
    }
    const auto last = name.find_last_of('#');
    if (name.substr(first, last - first + 1).find_first_not_of('#') != std::string::npos)
        throw std::runtime_error(pattern + ": a sequence pattern has one run of '#'");
    auto quote = [](const std::string& s) { return std::regex_replace(s, std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)"); };
    const std::regex re(quote(name.substr(0, first)) + "([0-9]{" + std::to_string(last - first + 1) + ",})" +
                        quote(name.substr(last + 1)));
    const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
    std::vector<std::pair<long long, std::string>> found;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
        std::smatch m;
        const std::string f = entry.path().filename().string();
        if (std::regex_match(f, m, re)) found.emplace_back(std::stoll(m[1].str()), (dir / f).string());
    }
    if (found.empty()) throw bnr::Error(bnr::ErrorCode::IoError, pattern + ": no file matches the sequence pattern");
    std::sort(found.begin(), found.end());
    std::vector<std::string> files;
    for (auto& f : found) files.push_back(f.second);
    return files;
}

ExrSource::ExrSource(const UploadContext& upload, const ExrConfig& config) : upload_(upload), config_(config) {
    inputs_ = expand_sequence(config.input);
    if (!config.gbuffer.empty()) {
        gbuffers_ = expand_sequence(config.gbuffer);
        if (gbuffers_.size() != 1 && gbuffers_.size() != inputs_.size())
            throw std::runtime_error(config.gbuffer + ": " + std::to_string(gbuffers_.size()) + " G-buffer frames for " +
                                     std::to_string(inputs_.size()) + " input frames");
    }
    try {
        load(0);
        if (!config.reference.empty()) {
            const bnr::ImageF ref = read_reference_exr(config.reference);
            if (ref.width != static_cast<int>(width_) || ref.height != static_cast<int>(height_))
                throw std::runtime_error(config.reference + ": the reference is " + std::to_string(ref.width) + "x" +
                                         std::to_string(ref.height) + ", the input " + std::to_string(width_) + "x" +
                                         std::to_string(height_));
            reference_ = bnr::pt::make_storage_image(upload_.device, width_, height_, VK_IMAGE_USAGE_TRANSFER_DST_BIT);
            has_reference_ = true;
            upload_image(upload_, reference_, ref);
        }
    } catch (...) {
        for (bnr::pt::GpuImage* g :
             {&mean_, &m2_, &normal_depth_, &albedo_, &position_, &reference_, &emission_, &emission_m2_, &converged_emission_})
            if (g->image) bnr::pt::destroy(upload_.device, *g);
        throw;
    }
    shown_ = 1;
}

ExrSource::~ExrSource() {
    for (bnr::pt::GpuImage* g :
         {&mean_, &m2_, &normal_depth_, &albedo_, &position_, &reference_, &emission_, &emission_m2_, &converged_emission_})
        if (g->image) bnr::pt::destroy(upload_.device, *g);
}

void ExrSource::load(std::size_t index) {
    const std::string& in_path = inputs_[index];
    const bnr::io::ExrImage in = bnr::io::read_exr(in_path);
    bnr::io::ExrImage gb;
    std::vector<bnr::io::LayoutFile> files = {{in_path, bnr::io::FileKind::Input, &in}};
    if (!gbuffers_.empty()) {
        const std::string& gb_path = gbuffers_[gbuffers_.size() == 1 ? 0 : index];
        gb = bnr::io::read_exr(gb_path);
        files.push_back({gb_path, bnr::io::FileKind::GBuffer, &gb});
    }
    bnr::io::LayoutOptions lo;
    lo.overrides = config_.overrides;
    if (config_.spp <= 0) lo.required.push_back(Role::Spp);
    const bnr::io::Layout layout = bnr::io::resolve_layout(files, lo);
    const bnr::io::NonFiniteReport bad = bnr::io::scan_nonfinite(files, layout);
    if (bad.pixels > 0)
        throw bnr::Error(bnr::ErrorCode::InvalidInput,
                         bnr::io::describe(bad) + "; fix the render (the viewer does not repair them; bnr reconstruct "
                                                  "--nonfinite repair treats them as holes)");
    float spp = config_.spp;
    if (spp <= 0) {
        const bnr::ImageF s = bnr::io::gather(files, layout, Role::Spp, 1);
        const auto [lo_it, hi_it] = std::minmax_element(s.data.begin(), s.data.end());
        if (*lo_it != *hi_it)
            throw bnr::Error(bnr::ErrorCode::Unsupported, in_path + ": the spp channel varies per pixel (" + std::to_string(*lo_it) + " to " +
                                                              std::to_string(*hi_it) + "); the viewer needs one N: pass --spp");
        spp = *lo_it;
        if (!(spp >= 1)) throw bnr::Error(bnr::ErrorCode::InvalidInput, in_path + ": spp must be >= 1, got " + std::to_string(spp));
    }
    const bnr::ImageF mean = bnr::io::gather(files, layout, Role::Mean, 4);
    const bnr::ImageF m2 = bnr::io::gather(files, layout, Role::SecondMoment, 4);
    const bnr::ImageF normal = bnr::io::gather(files, layout, Role::Normal, 3);
    const bnr::ImageF depth = bnr::io::gather(files, layout, Role::Depth, 1);
    bnr::ImageF nd(mean.width, mean.height, 4);
    for (std::size_t i = 0; i < nd.pixel_count(); ++i) {
        for (int c = 0; c < 3; ++c) nd.data[i * 4 + c] = normal.data[i * 3 + c];
        nd.data[i * 4 + 3] = depth.data[i];
    }
    const auto w = static_cast<std::uint32_t>(mean.width), h = static_cast<std::uint32_t>(mean.height);
    if (mean_.image && (w != width_ || h != height_))
        throw bnr::Error(bnr::ErrorCode::InvalidInput, in_path + ": " + std::to_string(w) + "x" + std::to_string(h) +
                                                           ", the sequence's first frame is " + std::to_string(width_) + "x" +
                                                           std::to_string(height_));
    width_ = w;
    height_ = h;
    auto ensure = [&](bnr::pt::GpuImage& g) {
        if (!g.image) g = bnr::pt::make_storage_image(upload_.device, w, h, VK_IMAGE_USAGE_TRANSFER_DST_BIT);
    };
    ensure(mean_);
    ensure(m2_);
    ensure(normal_depth_);
    upload_image(upload_, mean_, mean);
    upload_image(upload_, m2_, m2);
    upload_image(upload_, normal_depth_, nd);
    has_albedo_ = layout.has(Role::Albedo);
    if (has_albedo_) {
        ensure(albedo_);
        upload_image(upload_, albedo_, bnr::io::gather(files, layout, Role::Albedo, 4));
    }
    has_position_ = layout.has(Role::Position);
    if (has_position_) {
        ensure(position_);
        upload_image(upload_, position_, bnr::io::gather(files, layout, Role::Position, 4));
    }
    // As `bnr reconstruct`: emission.R/G/B and m2.emission.R/G/B of the input separate the emission;
    // the G-buffer's emission.R/G/B (converged) is then added back in place of the frame's.
    const bool e = layout.has(Role::Emission), e2 = layout.has(Role::EmissionSecondMoment);
    has_emission_ = e && e2;
    has_converged_emission_ = has_emission_ && layout.has(Role::ConvergedEmission);
    if (has_emission_) {
        ensure(emission_);
        ensure(emission_m2_);
        upload_image(upload_, emission_, bnr::io::gather(files, layout, Role::Emission, 4));
        upload_image(upload_, emission_m2_, bnr::io::gather(files, layout, Role::EmissionSecondMoment, 4));
        if (has_converged_emission_) {
            ensure(converged_emission_);
            upload_image(upload_, converged_emission_, bnr::io::gather(files, layout, Role::ConvergedEmission, 4));
        }
        emission_note_ = has_converged_emission_ ? "the frame's, converged one added back (G-buffer)"
                                                 : "the frame's (no converged emission in the G-buffer)";
    } else if (std::any_of(config_.overrides.begin(), config_.overrides.end(),
                           [](const bnr::io::ChannelOverride& c) { return c.role == Role::Emission && c.names.empty(); })) {
        emission_note_ = "not separated (--channels emission=none)";
    } else if (e || e2) {
        emission_note_ = e ? "not separated: emission.R/G/B without m2.emission.R/G/B"
                           : "not separated: m2.emission.R/G/B without emission.R/G/B";
    } else {
        emission_note_ = layout.has(Role::ConvergedEmission) ? "not separated: the frame has no emission channels" : "none";
    }
    spp_ = spp;
    current_ = index;
    ++version_;
}

bool ExrSource::update() {
    if (playing_) {
        if (play_limit_ > 0 && shown_ >= play_limit_) playing_ = false;
        else wanted_ = (current_ + 1) % inputs_.size();
    }
    if (wanted_ != current_) {
        try {
            const bool had_albedo = has_albedo_, had_position = has_position_, had_emission = has_emission_,
                       had_converged = has_converged_emission_;
            load(wanted_);
            error_.clear();
            ++shown_;
            return had_albedo != has_albedo_ || had_position != has_position_ || had_emission != has_emission_ ||
                   had_converged != has_converged_emission_;
        } catch (const std::exception& e) {
            error_ = e.what();
            wanted_ = current_;
            playing_ = false;
        }
    }
    return false;
}

void ExrSource::record_visibility(VkCommandBuffer) const {}  // uploads end with a barrier to all later commands

bnr::Inputs ExrSource::inputs() const {
    bnr::Inputs in;
    const VkFormat f = VK_FORMAT_R32G32B32A32_SFLOAT;
    const VkImageLayout g = VK_IMAGE_LAYOUT_GENERAL;
    in.mean = {mean_.image, mean_.view, f, g};
    in.second_moment = {m2_.image, m2_.view, f, g};
    in.normal_depth = {normal_depth_.image, normal_depth_.view, f, g};
    if (has_albedo_) in.albedo = {albedo_.image, albedo_.view, f, g};
    if (has_position_) in.position = {position_.image, position_.view, f, g};
    if (has_emission_) {
        in.emission = {emission_.image, emission_.view, f, g};
        in.emission_second_moment = {emission_m2_.image, emission_m2_.view, f, g};
        if (has_converged_emission_) in.converged_emission = {converged_emission_.image, converged_emission_.view, f, g};
    }
    in.spp = spp_;
    in.final_layout = g;
    return in;
}

void ExrSource::start_automation(int frames) {
    play_limit_ = std::min(frames, static_cast<int>(inputs_.size()));
    playing_ = shown_ < play_limit_;
}

void ExrSource::draw_controls() {
    ImGui::TextWrapped("input: %s", inputs_[current_].c_str());
    if (!gbuffers_.empty()) ImGui::TextWrapped("G-buffer: %s", gbuffers_[gbuffers_.size() == 1 ? 0 : current_].c_str());
    ImGui::Text("%ux%u, N = %g spp%s%s", width_, height_, spp_, has_albedo_ ? ", albedo" : "", has_position_ ? ", position" : "");
    if (inputs_.size() > 1) {
        int frame = static_cast<int>(wanted_);
        if (ImGui::SliderInt("frame", &frame, 0, static_cast<int>(inputs_.size()) - 1)) wanted_ = static_cast<std::size_t>(frame);
        if (ImGui::Button(playing_ ? "stop (space)" : "play (space)")) toggle_pause();
        ImGui::SameLine();
        if (ImGui::Button("<")) wanted_ = (current_ + inputs_.size() - 1) % inputs_.size();
        ImGui::SameLine();
        if (ImGui::Button(">")) wanted_ = (current_ + 1) % inputs_.size();
    }
    ImGui::TextWrapped("emission: %s", emission_note_.c_str());
    ImGui::TextWrapped("reference: %s", has_reference_ ? config_.reference.c_str() : "none (--reference FILE.exr)");
    if (!error_.empty()) ImGui::TextColored(ImVec4(1, 0.4f, 0.4f, 1), "%s", error_.c_str());
}

std::string ExrSource::describe() const {
    return fs::path(inputs_[current_]).filename().string() + ", N = " + std::to_string(static_cast<int>(spp_));
}

std::string ExrSource::file_stem() const { return fs::path(inputs_[current_]).stem().string(); }

std::vector<std::string> ExrSource::input_paths() const {
    std::vector<std::string> p = inputs_;
    p.insert(p.end(), gbuffers_.begin(), gbuffers_.end());
    if (!config_.reference.empty()) p.push_back(config_.reference);
    return p;
}

}  // namespace bnr::viewer
