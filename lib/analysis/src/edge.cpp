// G-buffer edge mask: discontinuities between 4-neighbours (normal angle, relative depth jump,
// geometry/background), dilated by a Euclidean disc; the radiance-only edges (steps of the
// reference's luminance, same disc) and the three regions G-buffer edges / radiance edges / flat.
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "bnr/analysis/metrics.hpp"
#include "bnr/error.hpp"

namespace bnr::analysis {
namespace {

constexpr double kNormalDot = 0.9;
constexpr double kRelDepth = 0.02;

struct Texel {
    double n[3];
    double len;
    double depth;
    bool background;
};

bool discontinuous(const Texel& p, const Texel& q) {
    if (p.background || q.background) return p.background != q.background;
    const double dmin = p.depth < q.depth ? p.depth : q.depth;
    if (std::fabs(p.depth - q.depth) > kRelDepth * dmin) return true;
    if (p.len > 0.0 && q.len > 0.0) {
        const double dot = (p.n[0] * q.n[0] + p.n[1] * q.n[1] + p.n[2] * q.n[2]) / (p.len * q.len);
        if (dot < kNormalDot) return true;
    }
    return false;
}

// 1 at every pixel within Euclidean distance `radius` (dx^2 + dy^2 <= radius^2) of a marked pixel of
// `marks` (w x h, row-major), else 0: the dilation shared by the G-buffer and the radiance edges.
ImageF dilate_disc(const std::vector<char>& marks, int w, int h, int radius) {
    // Disc offsets: half-width per row offset dy, so dx^2 + dy^2 <= radius^2.
    std::vector<int> half(static_cast<std::size_t>(radius) + 1);
    for (int dy = 0; dy <= radius; ++dy) {
        int hw = 0;
        while ((hw + 1) * (hw + 1) + dy * dy <= radius * radius) ++hw;
        half[static_cast<std::size_t>(dy)] = hw;
    }
    ImageF out(w, h, 1, 0.0f);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            if (!marks[static_cast<std::size_t>(y) * w + x]) continue;
            for (int dy = -radius; dy <= radius; ++dy) {
                const int yy = y + dy;
                if (yy < 0 || yy >= h) continue;
                const int hw = half[static_cast<std::size_t>(dy < 0 ? -dy : dy)];
                const int x0 = x - hw < 0 ? 0 : x - hw;
                const int x1 = x + hw >= w ? w - 1 : x + hw;
                float* row = out.data.data() + static_cast<std::size_t>(yy) * w;
                for (int xx = x0; xx <= x1; ++xx) row[xx] = 1.0f;
            }
        }
    }
    return out;
}

}  // namespace

ImageF edge_mask(const ImageF& normal_depth, int radius) {
    detail::check_image(normal_depth, "edge_mask G-buffer", -4);
    if (radius < 0) {
        throw Error(ErrorCode::InvalidArgument, "edge_mask: radius must be >= 0, got " + std::to_string(radius));
    }
    const int w = normal_depth.width, h = normal_depth.height;
    const std::size_t c = static_cast<std::size_t>(normal_depth.channels);
    std::vector<Texel> tex(normal_depth.pixel_count());
    for (std::size_t p = 0; p < tex.size(); ++p) {
        const float* v = normal_depth.data.data() + p * c;
        const auto where = [&] {
            return " at pixel (" + std::to_string(p % static_cast<std::size_t>(w)) + ", " +
                   std::to_string(p / static_cast<std::size_t>(w)) + ")";
        };
        for (int k = 0; k < 3; ++k) {
            if (!std::isfinite(v[k])) {
                throw Error(ErrorCode::InvalidInput, "edge_mask: non-finite normal component " +
                                                         std::to_string(k) + where());
            }
        }
        const double d = v[3];
        if (std::isnan(d) || (std::isinf(d) && d < 0.0)) {
            throw Error(ErrorCode::InvalidInput, "edge_mask: depth " + std::to_string(d) + where());
        }
        Texel& t = tex[p];
        t.n[0] = v[0];
        t.n[1] = v[1];
        t.n[2] = v[2];
        t.len = std::sqrt(t.n[0] * t.n[0] + t.n[1] * t.n[1] + t.n[2] * t.n[2]);
        t.depth = d;
        t.background = !(d > 0.0) || std::isinf(d);
    }

    std::vector<char> edge(tex.size(), 0);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const std::size_t i = static_cast<std::size_t>(y) * w + x;
            if (x + 1 < w && discontinuous(tex[i], tex[i + 1])) edge[i] = edge[i + 1] = 1;
            if (y + 1 < h && discontinuous(tex[i], tex[i + static_cast<std::size_t>(w)])) {
                edge[i] = edge[i + static_cast<std::size_t>(w)] = 1;
            }
        }
    }

    return dilate_disc(edge, w, h, radius);
}

ImageF radiance_edge_mask(const ImageF& reference, int radius, double threshold, double mean_fraction) {
    detail::check_image(reference, "radiance_edge_mask reference", 0);
    if (reference.channels == 2) {
        throw Error(ErrorCode::InvalidInput,
                    "radiance_edge_mask reference: needs 1 (luminance) or >= 3 (RGB...) channels, got 2");
    }
    detail::check_finite(reference, "radiance_edge_mask reference");
    if (radius < 0) {
        throw Error(ErrorCode::InvalidArgument,
                    "radiance_edge_mask: radius must be >= 0, got " + std::to_string(radius));
    }
    if (!std::isfinite(threshold) || threshold < 0.0) {
        throw Error(ErrorCode::InvalidArgument,
                    "radiance_edge_mask: threshold must be finite and >= 0, got " + std::to_string(threshold));
    }
    if (!std::isfinite(mean_fraction) || mean_fraction < 0.0) {
        throw Error(ErrorCode::InvalidArgument, "radiance_edge_mask: mean_fraction must be finite and >= 0, got " +
                                                    std::to_string(mean_fraction));
    }
    const int w = reference.width, h = reference.height;
    const std::size_t c = static_cast<std::size_t>(reference.channels);
    std::vector<double> lum(reference.pixel_count());
    double sum = 0.0;
    for (std::size_t p = 0; p < lum.size(); ++p) {
        const float* v = reference.data.data() + p * c;
        lum[p] = c == 1 ? static_cast<double>(v[0])
                        : kLumaR * static_cast<double>(v[0]) + kLumaG * static_cast<double>(v[1]) +
                              kLumaB * static_cast<double>(v[2]);
        sum += lum[p];
    }
    const double offset = mean_fraction * (sum / static_cast<double>(lum.size()));
    const auto step = [&](std::size_t a, std::size_t b) {
        const double den = lum[a] + lum[b] + offset;
        return den > 0.0 && std::fabs(lum[a] - lum[b]) / den > threshold;
    };
    std::vector<char> marks(lum.size(), 0);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const std::size_t i = static_cast<std::size_t>(y) * w + x;
            if (x + 1 < w && step(i, i + 1)) marks[i] = marks[i + 1] = 1;
            if (y + 1 < h && step(i, i + static_cast<std::size_t>(w))) marks[i] = marks[i + static_cast<std::size_t>(w)] = 1;
        }
    }
    return dilate_disc(marks, w, h, radius);
}

EdgeRegions edge_regions(const ImageF& gbuffer_edges, const ImageF& radiance_edges) {
    detail::check_image(gbuffer_edges, "edge_regions G-buffer edges", 1);
    detail::check_image(radiance_edges, "edge_regions radiance edges", 1);
    detail::check_same_size(gbuffer_edges, "G-buffer edges", radiance_edges, "radiance edges");
    detail::check_finite(gbuffer_edges, "edge_regions G-buffer edges");
    detail::check_finite(radiance_edges, "edge_regions radiance edges");
    const int w = gbuffer_edges.width, h = gbuffer_edges.height;
    EdgeRegions r{ImageF(w, h, 1, 0.0f), ImageF(w, h, 1, 0.0f), ImageF(w, h, 1, 0.0f)};
    for (std::size_t p = 0; p < gbuffer_edges.pixel_count(); ++p) {
        if (gbuffer_edges.data[p] > 0.5f)
            r.gbuffer_edges.data[p] = 1.0f;
        else if (radiance_edges.data[p] > 0.5f)
            r.radiance_edges.data[p] = 1.0f;
        else
            r.flat.data[p] = 1.0f;
    }
    return r;
}

}  // namespace bnr::analysis
