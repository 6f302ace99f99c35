#include "exporter.hpp"

#include <filesystem>

#include "bnr/error.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/io/png.hpp"

namespace bnr::viewer {

void refuse_input(const std::string& path, const std::vector<std::string>& inputs) {
    for (const std::string& in : inputs)
        if (bnr::io::same_file(path, in))
            throw bnr::Error(bnr::ErrorCode::InvalidArgument, path + ": is an input of the viewer; refusing to overwrite it");
}

std::string unique_output_path(const std::string& dir, const std::string& stem, const std::string& ext,
                               const std::vector<std::string>& inputs) {
    for (int k = 0;; ++k) {
        const std::string name = stem + (k == 0 ? "" : "_" + std::to_string(k)) + "." + ext;
        const std::string path = (std::filesystem::path(dir) / name).string();
        bool taken = std::filesystem::exists(path);
        for (const std::string& in : inputs) taken = taken || bnr::io::same_file(path, in);
        if (!taken) return path;
    }
}

void write_rgba8_png(const std::string& path, std::uint32_t width, std::uint32_t height, const void* pixels, bool bgra) {
    const auto* src = static_cast<const std::uint8_t*>(pixels);
    std::vector<std::uint8_t> rgb(std::size_t(width) * height * 3);
    for (std::size_t i = 0; i < std::size_t(width) * height; ++i) {
        rgb[i * 3 + 0] = src[i * 4 + (bgra ? 2 : 0)];
        rgb[i * 3 + 1] = src[i * 4 + 1];
        rgb[i * 3 + 2] = src[i * 4 + (bgra ? 0 : 2)];
    }
    bnr::io::write_png(path, static_cast<int>(width), static_cast<int>(height), 3, rgb);
}

void write_reconstruction_exr(const std::string& path, const bnr::ImageF& ours, const bnr::ImageF* mean, const bnr::ImageF* variance) {
    bnr::io::ExrImage exr;
    exr.add(ours, {"R", "G", "B"});
    if (mean) exr.add(*mean, {"E.R", "E.G", "E.B"});
    if (variance) exr.add(*variance, {"Var.R", "Var.G", "Var.B"});
    bnr::io::write_exr(path, exr);
}

}  // namespace bnr::viewer
