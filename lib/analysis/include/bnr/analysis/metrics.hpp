#pragma once
// bnr::analysis: the quality metrics of docs/METHOD.md ("How quality is measured"), on host images.
//
// Conventions shared by every function here:
// - Images are bnr::ImageF (row-major, interleaved). Functions named "...1ch" in their parameters take
//   exactly one channel. Every input is validated: an empty image, data of the wrong length, a wrong
//   channel count, mismatched sizes or a non-finite value throw bnr::Error(ErrorCode::InvalidInput);
//   a bad scalar parameter (sigma <= 0, a tile that is not a power of two, ...) throws
//   bnr::Error(ErrorCode::InvalidArgument). Messages name the input, and the pixel where relevant.
// - Frequencies are in cycles per pixel. A T x T tile's DFT bin (kx, ky) has frequency
//   (fx, fy) = (kx', ky') / T, with k' = k for k <= T/2 and k' = k - T above (so the Nyquist row and
//   column sit at |f| = 0.5), and |f| = sqrt(fx^2 + fy^2).
// - Tiling for spectra: tiles start at pixel (0, 0); pixels right of / below the last whole tile are
//   not used. When the image is smaller than the requested tile in either dimension, the tile becomes
//   the largest power of two <= min(width, height); below 8 px the image is rejected (InvalidInput).
//   effective_tile() tells which tile a call will use.
// - Undefined ratios (e.g. a fraction of power when the total power is exactly zero, or a mean over
//   an empty region) are returned as quiet NaN, never as an exception.
#include <complex>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "bnr/image.hpp"

namespace bnr::analysis {

// ---- FFT (fft.cpp) --------------------------------------------------------------------------------

// In-place radix-2 complex DFT, X[k] = sum_n x[n] exp(-+2 pi i k n / N) (minus sign forward). The
// inverse is scaled by 1/N, so inverse(forward(x)) == x. data.size() must be a power of two (1 is
// allowed); otherwise throws InvalidArgument.
void fft(std::vector<std::complex<double>>& data, bool inverse = false);

// In-place 2D DFT of a row-major width x height array (rows, then columns); both sizes powers of two.
void fft2d(std::vector<std::complex<double>>& data, int width, int height, bool inverse = false);

bool is_power_of_two(long long n) noexcept;

// ---- Gaussian blur (blur.cpp) -----------------------------------------------------------------------

// The normalised 1D taps g[-R..R] (returned as 2R+1 values), g[i] proportional to exp(-i^2 / (2 sigma^2)),
// R = ceil(4 sigma), sum g = 1. sigma must be finite and > 0 (else InvalidArgument).
std::vector<double> gaussian_kernel(double sigma);

// Sum of the squared taps of the separable 2D kernel g(x) g(y): (sum_i g[i]^2)^2. For white noise of
// variance v (away from borders), the blurred image's variance is v times this.
double gaussian_kernel_square_sum_2d(double sigma);

// Separable Gaussian blur of every channel with gaussian_kernel(sigma) (truncated at R = ceil(4 sigma),
// normalised taps). Border: clamp to edge, i.e. a tap falling outside the image reads the nearest edge
// pixel (so a constant image stays exactly constant). Accumulates in double.
ImageF gaussian_blur(const ImageF& img, double sigma);

// ---- Per-pixel images and plain means (metrics.cpp) ---------------------------------------------------

constexpr double kLumaR = 0.2126, kLumaG = 0.7152, kLumaB = 0.0722;  // Rec. 709

// Y = 0.2126 R + 0.7152 G + 0.0722 B of channels 0..2 (further channels, e.g. alpha, are ignored);
// needs >= 3 channels. 1-channel result.
ImageF luminance(const ImageF& rgb);

// a - b per value; same width, height and channel count.
ImageF difference(const ImageF& a, const ImageF& b);

// mean over all pixels of v^2, 1-channel input.
double mean_square(const ImageF& img1ch);

// Perceptual MSE: mean over all pixels of (g_sigma * e)^2, g as in gaussian_blur (clamped borders).
double pmse(const ImageF& err1ch, double sigma);

// Luminance standard deviation of an N-sample MC estimate from a converged reference's per-channel
// moments: sum_c L_c sqrt(max(0, m2_c - mean_c^2) / N), c = 0..2 (channels treated as fully
// correlated). ref_mean and ref_m2: same size, >= 3 channels each (channels 0..2 used); n > 0 and
// finite (else InvalidArgument). 1-channel result.
ImageF mc_sigma_luminance(const ImageF& ref_mean, const ImageF& ref_m2, double n);

// ---- G-buffer edges (edge.cpp) ------------------------------------------------------------------------

// Edge mask from a G-buffer with >= 4 channels: 0..2 shading normal (any length; normalised here),
// 3 linear depth (distance along the view axis, > 0). A pixel with depth <= 0 or depth = +inf is
// "background" (no geometry); NaN anywhere, -inf depth, or an infinite normal component throws.
// A 4-neighbour pair (p, q) (horizontal or vertical) is a discontinuity when
//   - exactly one of p, q is background, or
//   - both are geometry and |d_p - d_q| > 0.02 * min(d_p, d_q)  (relative depth jump > 2 %), or
//   - both are geometry with non-zero normals and dot(n_p, n_q) / (|n_p| |n_q|) < 0.9
//     (a zero-length normal skips the normal test for that pair).
// Both pixels of a discontinuous pair are edge pixels. The result (1 channel) is 1 at every pixel
// within Euclidean distance `radius` of an edge pixel (dx^2 + dy^2 <= radius^2), else 0. radius >= 0
// (0: only the edge pixels themselves); negative throws InvalidArgument.
ImageF edge_mask(const ImageF& normal_depth, int radius = 3);

// ---- Radiance-only edges and the three edge regions (edge.cpp) -----------------------------------------

// Steps of a reference's luminance, dilated like edge_mask. Y per pixel: 0.2126 R + 0.7152 G + 0.0722 B
// (computed in double) of channels 0..2 of an image with >= 3 channels, or the value of a 1-channel
// image; m = the mean of Y over the whole image. A 4-neighbour pair (a, b) (horizontal or vertical) is
// a step when D = Y_a + Y_b + mean_fraction * m is > 0 and |Y_a - Y_b| / D > threshold (strictly); a
// pair with D <= 0 (only possible with negative luminance, or an all-black image) is never a step.
// Both pixels of a step are step pixels. The result (1 channel) is 1 at every pixel within Euclidean
// distance `radius` of a step pixel (dx^2 + dy^2 <= radius^2, the disc of edge_mask), else 0.
// radius >= 0; threshold and mean_fraction finite and >= 0 (else InvalidArgument); a 2-channel or
// non-finite reference throws InvalidInput.
ImageF radiance_edge_mask(const ImageF& reference, int radius = 3, double threshold = 0.2,
                          double mean_fraction = 0.05);

// The partition of the image into three regions (each 1 channel, 1 inside, else 0), from
// edge_mask() and radiance_edge_mask() of the same size (1 channel each; a pixel is marked when its
// value > 0.5):
//   gbuffer_edges   marked in gbuffer_edges (within the radius of a G-buffer discontinuity);
//   radiance_edges  marked in radiance_edges and not in gbuffer_edges (radiance-only edges);
//   flat            marked in neither.
// Every pixel is in exactly one of them. Mismatched sizes, wrong channel counts or non-finite values
// throw InvalidInput.
struct EdgeRegions {
    ImageF gbuffer_edges;
    ImageF radiance_edges;
    ImageF flat;
};
EdgeRegions edge_regions(const ImageF& gbuffer_edges, const ImageF& radiance_edges);

// ---- Spectra (spectrum.cpp) ---------------------------------------------------------------------------

// The tile a spectral function will use for this image size (see the conventions above). tile must be
// a power of two >= 8 (else InvalidArgument); images below 8 x 8 throw InvalidInput.
int effective_tile(int width, int height, int tile);

// |f| of DFT index k (0..tile-1) along one axis, signed: k / tile for k <= tile / 2, else (k - tile) / tile.
double dft_frequency(int k, int tile) noexcept;

// Power summed over tiles: power[ky * tile + kx] = sum over tiles |DFT(tile)(kx, ky)|^2 (unnormalised
// DFT), tiles = number of tiles used, sum_sq = the sum over the tiles' pixels of the transformed values
// squared (after mean removal and windowing, so by Parseval sum(power) = tile^2 * sum_sq).
struct TilePower {
    int tile = 0;
    int tiles = 0;
    double sum_sq = 0.0;
    std::vector<double> power;
};

// Non-overlapping tile x tile tiles, each tile's own mean subtracted, no window (periodic tiles).
TilePower tile_power(const ImageF& img1ch, int tile = 64);

// Welch: tiles at 50 % overlap (steps of tile/2 from (0, 0)), each multiplied by the periodic Hann
// window h(x) h(y), h(n) = 0.5 - 0.5 cos(2 pi n / tile); no per-tile mean removal (remove the image mean
// before, as whitened_low_frequency_fraction does).
TilePower welch_power(const ImageF& img1ch, int tile = 64);

// Power at 0 < |f| < r, and at |f| >= r (DC excluded from both), summed over a TilePower's bins.
struct BandPower {
    double below = 0.0;
    double above = 0.0;
};
BandPower band_power(const TilePower& tp, double radius);

// Share of the tile's bins (DC excluded) with 0 < |f| < radius: the expected share of power below
// `radius` for white noise under any window (the windowed periodogram of white noise is flat).
double white_band_fraction(int tile, double radius);

// Share of power at 0 < |f| < radius among all f != 0, on tile_power(img1ch, tile) (non-overlapping
// tiles, per-tile mean removed, no window). White noise: LF(0.10) ~ 0.031, LF(0.25) ~ 0.196 at tile 64
// (exactly white_band_fraction(tile, radius) in expectation). NaN if the image is constant.
double low_frequency_fraction(const ImageF& img1ch, double radius, int tile = 64);

// Radially averaged power spectrum on tile_power(img1ch, tile). Bin b covers b/T <= |f| < (b+1)/T,
// T = effective_tile(...), b = 0 .. floor(T sqrt(2) / 2), so floor(T sqrt(2) / 2) + 1 bins spanning
// 0 .. 0.5 sqrt(2). Value = mean over the bin's DFT bins (all tiles) of |F|^2 / T^2, divided by the
// error variance var = sum_sq / (tiles (T^2 - 1)) (the pooled per-tile variance, unbiased for the
// per-tile mean removal), so the average over all non-DC bins is exactly 1 and white noise is ~1 in
// every bin. Bin 0 holds only DC, which is ~0 after mean removal (round-off only). All NaN if the image is constant.
std::vector<double> radial_power_spectrum(const ImageF& img1ch, int tile = 64);

// Whitened low-frequency fraction (METHOD.md): w = e / sigma_mc per pixel; pixels with sigma_mc <= 0
// are skipped: they are excluded from the mean and set to 0 in w. The mean of w over the remaining
// pixels is subtracted, then welch_power(w, tile) (50 % overlap, periodic Hann). Result =
// [share of power at 0 < |f| < radius among f != 0] / white_band_fraction(tile, radius), the white
// reference computed analytically for the same tile. Plain white noise ~ 1; blue error << 1; blotchy
// error > 1. err1ch and sigma_mc1ch: same size, 1 channel, finite. NaN if w has no power.
double whitened_low_frequency_fraction(const ImageF& err1ch, const ImageF& sigma_mc1ch,
                                       double radius = 0.125, int tile = 64);

// ---- Summary for one image against a reference (metrics.cpp) ------------------------------------------

struct ErrorMetrics {
    double mse = 0.0;        // mean e^2 over the region
    double pmse_s1 = 0.0;    // mean (g_1.0 * e)^2 over the region
    double pmse_s1_48 = 0.0; // sigma 1.48
    double pmse_s2 = 0.0;    // sigma 2.0
    double lf_010 = 0.0;     // low_frequency_fraction(e, 0.10), whole image
    double lf_025 = 0.0;     // low_frequency_fraction(e, 0.25), whole image
    double hf_lf_db = 0.0;   // 10 log10(power at |f| >= 0.25 / power at 0 < |f| < 0.25), whole image
    std::size_t pixels = 0;  // pixels inside the region (all pixels without one)
};

// e = Y(image) - Y(reference): luminance() of both when they have >= 3 channels; 1-channel inputs are
// taken as luminance already (2 channels throws). Both must have the same size and channel count.
// region (optional): 1 channel, same size; a pixel is inside when its value > 0.5. It restricts only
// the means of mse and pmse: the blur is computed on the whole error image first, then the blurred
// values are averaged over the region. lf_010, lf_025 and hf_lf_db always use the whole image
// (tile_power, 64 px tiles). An empty region gives pixels = 0 and NaN mse / pmse.
// hf_lf_db for white noise ~ 10 log10(0.804 / 0.196) ~ 6.1 dB; larger is bluer.
ErrorMetrics error_metrics(const ImageF& image, const ImageF& reference, const ImageF* region = nullptr);

// ---- Image statistics and the emitter region (regions.cpp) ---------------------------------------------

// Statistics of an image itself (not of its error), over a region (1 channel, same size, a pixel is
// inside when its value > 0.5; all pixels without one):
//   mean_luminance     mean over the region of Y = 0.2126 R + 0.7152 G + 0.0722 B (channels 0..2 of
//                      an image with >= 3 channels, further channels ignored; a 1-channel image is
//                      taken as Y itself), accumulated in double from the float values;
//   negative_fraction  share of the region's pixels with R < 0, G < 0 or B < 0 (any of channels
//                      0..2; a 1-channel image: Y < 0).
// 2-channel images, non-finite values and a region of another size throw InvalidInput. An empty
// region gives pixels = 0 and NaN for both.
struct ImageStats {
    double mean_luminance = 0.0;
    double negative_fraction = 0.0;
    std::size_t pixels = 0;
};
ImageStats image_stats(const ImageF& image, const ImageF* region = nullptr);

// The field-wise mean of several ImageStats (pixels: the first one's). Throws InvalidArgument for an
// empty list.
ImageStats average_stats(const std::vector<ImageStats>& stats);

// The region "outside the emitters": 1 (inside the region) at every pixel farther than `radius`
// pixels in Chebyshev distance (max(|dx|, |dy|) > radius) from every emitting pixel, else 0. A pixel
// emits when the luminance of its emission is > 0: Y = 0.2126 R + 0.7152 G + 0.0722 B (computed in
// double) of channels 0..2 of an image with >= 3 channels, or the value of a 1-channel image; a
// negative or zero emission does not count. Pixels beyond the image border never emit. radius >= 0
// (0: only the emitting pixels themselves are left out); negative throws InvalidArgument. 2-channel
// or non-finite emission throws InvalidInput. 1-channel result.
ImageF outside_emitters_mask(const ImageF& emission, int radius = 2);

// ---- Several images, bias, plots (report.cpp) ---------------------------------------------------------

// The signed luminance error e = Y(image) - Y(reference), exactly as error_metrics computes it
// (luminance() of both when they have >= 3 channels, 1-channel inputs taken as luminance). 1 channel.
ImageF luminance_error(const ImageF& image, const ImageF& reference);

// Per-pixel mean of one or more images of the same size and channel count (accumulated in double).
ImageF mean_image(const std::vector<ImageF>& images);

// Bias (METHOD.md "Bias"): b = mean over k of errors[k] (1-channel, same size, >= 1 of them), then the
// mean over the region (value > 0.5; all pixels without one) of (g_sigma * b)^2, the blur computed on
// the whole image first (clamped borders, as pmse). With K images the result still contains the
// residual noise of the mean, about pmse(e) / K for independent seeds. NaN for an empty region.
double bias_pmse(const std::vector<ImageF>& errors1ch, double sigma = 1.0, const ImageF* region = nullptr);

// The averages of every field of several ErrorMetrics (pixels: the first one's). Throws
// InvalidArgument for an empty list.
ErrorMetrics average(const std::vector<ErrorMetrics>& metrics);

// A line plot of radially averaged power spectra (radial_power_spectrum() values of one tile size),
// drawn into a width x height 8-bit RGB buffer (row-major, 3 bytes a pixel, top row first):
// white background; x axis |f| = 0 .. 0.5 sqrt(2) cycles/px with ticks every 0.05 (long ticks every
// 0.1 and a vertical grey line at 0.5, the axis-aligned Nyquist limit); y axis linear 0 .. y_max,
// y_max = the smallest integer >= max(2, the largest plotted value), capped at 8, with ticks every 1
// (values above y_max are drawn at the top); a dashed grey line at 1 (white noise). Bin b is drawn at
// its centre (b + 0.5) / tile, bin 0 (DC) is left out, consecutive bins are joined by 2 px lines, NaN
// values are skipped. Tick labels (0, 0.1, ... and 0, 1, ...) and the axis names f and P are drawn in a
// built-in 3 x 5 pixel font at twice its size, with a legend of the labelled curves at the top right. width >= 64 and height >= 48 (else InvalidArgument); tile a power of two >= 8.
struct PlotCurve {
    std::vector<double> values;
    std::uint8_t r = 0, g = 0, b = 0;
    std::string label;  // legend entry (letters a b c d e g h i m n o p r s t u w, digits, '.'), empty: none
};
std::vector<std::uint8_t> plot_radial_spectra(const std::vector<PlotCurve>& curves, int tile, int width = 640,
                                              int height = 400);

// ---- Validation helpers shared by the implementation files ---------------------------------------------
namespace detail {
// Throws InvalidInput unless img is non-empty, its data length matches, and (channels > 0) it has
// exactly `channels` channels (channels == 0: any; channels < 0: at least -channels).
void check_image(const ImageF& img, const char* name, int channels);
void check_finite(const ImageF& img, const char* name);
void check_same_size(const ImageF& a, const char* name_a, const ImageF& b, const char* name_b);
}  // namespace detail

}  // namespace bnr::analysis
