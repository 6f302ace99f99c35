#include "reference_file.hpp"

#include <cmath>

#include "bnr/error.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/io/layout.hpp"

namespace bnr::viewer {

bnr::ImageF read_reference_exr(const std::string& path) {
    const bnr::io::ExrImage exr = bnr::io::read_exr(path);
    const std::vector<bnr::io::LayoutFile> files = {{path, bnr::io::FileKind::Input, &exr}};
    bnr::io::LayoutOptions lo;
    lo.required = {bnr::io::Role::Mean};
    const bnr::io::Layout layout = bnr::io::resolve_layout(files, lo);
    bnr::ImageF img = bnr::io::gather(files, layout, bnr::io::Role::Mean, 3);
    for (float v : img.data)
        if (!std::isfinite(v)) throw bnr::Error(bnr::ErrorCode::InvalidInput, path + ": the reference has non-finite values");
    return img;
}

}  // namespace bnr::viewer
