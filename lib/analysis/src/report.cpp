// Several images (mean, averaged metrics, bias) and the radial-spectrum line plot.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "bnr/analysis/metrics.hpp"
#include "bnr/error.hpp"

namespace bnr::analysis {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Canvas {
    int w, h;
    std::vector<std::uint8_t> px;
    Canvas(int width, int height)
        : w(width), h(height), px(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3, 255) {}
    void set(int x, int y, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
        if (x < 0 || y < 0 || x >= w || y >= h) return;
        const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)) * 3;
        px[i] = r;
        px[i + 1] = g;
        px[i + 2] = b;
    }
    // Bresenham line; thick > 1 also draws the pixel below and right of each step.
    void line(int x0, int y0, int x1, int y1, std::uint8_t r, std::uint8_t g, std::uint8_t b, int thick = 1,
              int dash = 0) {
        const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0);
        const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
        int err = dx + dy, step = 0;
        for (;;) {
            if (dash <= 0 || (step / dash) % 2 == 0) {
                for (int ty = 0; ty < thick; ++ty)
                    for (int tx = 0; tx < thick; ++tx) set(x0 + tx, y0 + ty, r, g, b);
            }
            ++step;
            if (x0 == x1 && y0 == y1) break;
            const int e2 = 2 * err;
            if (e2 >= dy) {
                err += dy;
                x0 += sx;
            }
            if (e2 <= dx) {
                err += dx;
                y0 += sy;
            }
        }
    }
    // Text in a 3 x 5 pixel font (digits, '.', the letters of the axis names and the legend), scaled by
    // `scale`, top-left at (x, y).
    void text(int x, int y, const std::string& str, int scale = 2) {
        for (char ch : str) {
            const char* rows = glyph(ch);
            for (int r = 0; r < 5; ++r)
                for (int c = 0; c < 3; ++c)
                    if (rows[r * 3 + c] == '#')
                        for (int sy = 0; sy < scale; ++sy)
                            for (int sx = 0; sx < scale; ++sx) set(x + c * scale + sx, y + r * scale + sy, 0, 0, 0);
            x += 4 * scale;
        }
    }
    static const char* glyph(char ch) {
        switch (ch) {
            case '0': return "####.##.##.####";
            case '1': return ".#.##..#..#.###";
            case '2': return "###..#####..###";
            case '3': return "###..####..####";
            case '4': return "#.##.####..#..#";
            case '5': return "####..###..####";
            case '6': return "####..####.####";
            case '7': return "###..#..#..#..#";
            case '8': return "####.#####.####";
            case '9': return "####.####..####";
            case '.': return "............#..";
            case 'f': return ".###..##.#..#..";
            case 'P': return "####.#####..#..";
            case 'a': return "....###.##.#.##";
            case 'b': return "#..#..##.#.###.";
            case 'c': return "....###..#...##";
            case 'd': return "..#..#.###.#.##";
            case 'e': return "....#.####...##";
            case 'g': return ".###.#.##..###.";
            case 'h': return "#..#..##.#.##.#";
            case 'i': return ".#.....#..#..#.";
            case 'm': return "...##.####.##.#";
            case 'n': return "...##.#.##.##.#";
            case 'o': return "....#.#.##.#.#.";
            case 'p': return "...##.#.###.#..";
            case 'r': return "...#.###.#..#..";
            case 's': return "....###....###.";
            case 't': return ".#.###.#..#...#";
            case 'u': return "...#.##.##.#.##";
            case 'w': return "...#.##.####.#.";
            default: return "...............";
        }
    }
};

}  // namespace

ImageF luminance_error(const ImageF& image, const ImageF& reference) {
    detail::check_image(image, "luminance_error image", 0);
    detail::check_image(reference, "luminance_error reference", 0);
    detail::check_same_size(image, "image", reference, "reference");
    if (image.channels != reference.channels) {
        throw Error(ErrorCode::InvalidInput, "luminance_error: channel count mismatch (image " +
                                                 std::to_string(image.channels) + ", reference " +
                                                 std::to_string(reference.channels) + ")");
    }
    if (image.channels == 2) {
        throw Error(ErrorCode::InvalidInput,
                    "luminance_error: images need 1 (luminance) or >= 3 (RGB...) channels, got 2");
    }
    return image.channels == 1 ? difference(image, reference) : difference(luminance(image), luminance(reference));
}

ImageF mean_image(const std::vector<ImageF>& images) {
    if (images.empty()) throw Error(ErrorCode::InvalidArgument, "mean_image: no images");
    const ImageF& first = images.front();
    detail::check_image(first, "mean_image image 0", 0);
    std::vector<double> acc(first.data.size(), 0.0);
    for (std::size_t k = 0; k < images.size(); ++k) {
        const std::string name = "mean_image image " + std::to_string(k);
        detail::check_image(images[k], name.c_str(), first.channels);
        detail::check_same_size(first, "image 0", images[k], name.c_str());
        detail::check_finite(images[k], name.c_str());
        for (std::size_t i = 0; i < acc.size(); ++i) acc[i] += images[k].data[i];
    }
    ImageF out(first.width, first.height, first.channels);
    const double inv = 1.0 / static_cast<double>(images.size());
    for (std::size_t i = 0; i < acc.size(); ++i) out.data[i] = static_cast<float>(acc[i] * inv);
    return out;
}

double bias_pmse(const std::vector<ImageF>& errors1ch, double sigma, const ImageF* region) {
    if (errors1ch.empty()) throw Error(ErrorCode::InvalidArgument, "bias_pmse: no error images");
    detail::check_image(errors1ch.front(), "bias_pmse error 0", 1);
    const ImageF b = gaussian_blur(mean_image(errors1ch), sigma);
    if (region) {
        detail::check_image(*region, "bias_pmse region", 1);
        detail::check_same_size(b, "errors", *region, "region");
        detail::check_finite(*region, "bias_pmse region");
    }
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < b.data.size(); ++i) {
        if (region && !(region->data[i] > 0.5f)) continue;
        const double v = b.data[i];
        sum += v * v;
        ++n;
    }
    return n > 0 ? sum / static_cast<double>(n) : kNaN;
}

ErrorMetrics average(const std::vector<ErrorMetrics>& metrics) {
    if (metrics.empty()) throw Error(ErrorCode::InvalidArgument, "average: no metrics");
    ErrorMetrics a;
    for (const ErrorMetrics& m : metrics) {
        a.mse += m.mse;
        a.pmse_s1 += m.pmse_s1;
        a.pmse_s1_48 += m.pmse_s1_48;
        a.pmse_s2 += m.pmse_s2;
        a.lf_010 += m.lf_010;
        a.lf_025 += m.lf_025;
        a.hf_lf_db += m.hf_lf_db;
    }
    const double k = static_cast<double>(metrics.size());
    a.mse /= k;
    a.pmse_s1 /= k;
    a.pmse_s1_48 /= k;
    a.pmse_s2 /= k;
    a.lf_010 /= k;
    a.lf_025 /= k;
    a.hf_lf_db /= k;
    a.pixels = metrics.front().pixels;
    return a;
}

std::vector<std::uint8_t> plot_radial_spectra(const std::vector<PlotCurve>& curves, int tile, int width, int height) {
    if (width < 64 || height < 48 || width > 8192 || height > 8192) {
        throw Error(ErrorCode::InvalidArgument, "plot_radial_spectra: the plot must be 64x48 .. 8192x8192, got " +
                                                    std::to_string(width) + "x" + std::to_string(height));
    }
    if (tile < 8 || !is_power_of_two(tile)) {
        throw Error(ErrorCode::InvalidArgument,
                    "plot_radial_spectra: tile must be a power of two >= 8, got " + std::to_string(tile));
    }
    double vmax = 2.0;
    for (const PlotCurve& c : curves) {
        for (std::size_t b = 1; b < c.values.size(); ++b)
            if (std::isfinite(c.values[b])) vmax = std::max(vmax, c.values[b]);
    }
    const double y_max = std::min(8.0, std::ceil(vmax));
    const double x_max = 0.5 * std::sqrt(2.0);

    Canvas cv(width, height);
    const int left = 40, right = width - 12, top = 12, bottom = height - 30;
    auto px_x = [&](double f) { return left + static_cast<int>(std::lround(f / x_max * (right - left))); };
    auto px_y = [&](double v) {
        const double c = std::clamp(v, 0.0, y_max);
        return bottom - static_cast<int>(std::lround(c / y_max * (bottom - top)));
    };
    // Nyquist line, white-noise line.
    cv.line(px_x(0.5), top, px_x(0.5), bottom, 200, 200, 200);
    cv.line(left, px_y(1.0), right, px_y(1.0), 128, 128, 128, 1, 4);
    // Axes and ticks.
    cv.line(left, bottom, right, bottom, 0, 0, 0);
    cv.line(left, top, left, bottom, 0, 0, 0);
    for (int i = 0; 0.05 * i <= x_max + 1e-9; ++i) {
        const int x = px_x(0.05 * i);
        cv.line(x, bottom, x, bottom + (i % 2 == 0 ? 8 : 4), 0, 0, 0);
        if (i % 2 == 0) {
            const std::string label = i == 0 ? "0" : "0." + std::to_string(i / 2);
            const int lw = static_cast<int>(label.size()) * 8;
            cv.text(std::min(x - lw / 2 + 1, width - lw), bottom + 11, label);
        }
    }
    cv.text(right - 8, bottom - 14, "f");
    for (int i = 0; i <= static_cast<int>(y_max); ++i) {
        const int y = px_y(static_cast<double>(i));
        cv.line(left - 6, y, left, y, 0, 0, 0);
        cv.text(left - 16, y - 5, std::to_string(i));
    }
    cv.text(left + 6, top, "P");
    // Legend, top right: a short line in the curve's colour and its label.
    int legend_y = top + 4;
    for (const PlotCurve& c : curves) {
        if (c.label.empty()) continue;
        const int lx = right - 16 - 8 * static_cast<int>(c.label.size()) - 24;
        cv.line(lx, legend_y + 5, lx + 18, legend_y + 5, c.r, c.g, c.b, 2);
        cv.text(lx + 24, legend_y, c.label);
        legend_y += 16;
    }
    // Curves.
    for (const PlotCurve& c : curves) {
        bool have = false;
        int lx = 0, ly = 0;
        for (std::size_t b = 1; b < c.values.size(); ++b) {
            if (!std::isfinite(c.values[b])) {
                have = false;
                continue;
            }
            const int x = px_x((static_cast<double>(b) + 0.5) / static_cast<double>(tile));
            const int y = px_y(c.values[b]);
            if (have) cv.line(lx, ly, x, y, c.r, c.g, c.b, 2);
            lx = x;
            ly = y;
            have = true;
        }
    }
    return std::move(cv.px);
}

}  // namespace bnr::analysis
