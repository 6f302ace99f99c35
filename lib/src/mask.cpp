// Void-and-cluster blue-noise masks (Ulichney 1993) on a size x size torus.
//
// Determinism: the only floating-point work is building the energy kernel, and it uses nothing but
// correctly rounded IEEE operations (+, -, *, /, nearbyint, ldexp; a local exp instead of libm's,
// written so that contracting a multiply-add into an FMA cannot change a bit). The kernel is then
// quantised to 64-bit fixed point, so every energy update, comparison and tie is exact integer
// arithmetic: the same spec gives the same mask on every platform and compiler.
//
// Speed: energies are updated incrementally from a precomputed kernel table; the tightest cluster and
// the largest void are the roots of two tournament trees over the pixels, and a toggle only refreshes
// the tree nodes above the rows its kernel touched. CPU time per channel at -O2: ~0.1 s at 128x128,
// ~5 s at 512x512, ~26 s at 1024x1024 (sigma 1.9; a wider sigma costs ~sigma^2 more per toggle).
#include "bnr/mask.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "bnr/error.hpp"

#ifndef BNR_MASK_NO_BUILTIN
// Defined in the source that bnr_generate_builtin_mask writes at build time (cmake/BuiltinMask.cmake).
extern "C" const float bnr_builtin_mask_values[];
extern "C" const int bnr_builtin_mask_size;
extern "C" const int bnr_builtin_mask_channels;
#endif

namespace bnr {
namespace {

constexpr int kMinSize = 4;
constexpr int kMaxSize = 1024;
constexpr int kMaxChannels = 4;
// Kernel entries below this fraction of the peak are dropped (the kernel's support is then a disc).
constexpr double kKernelCutoff = 1e-7;
// Fixed-point scale of the kernel: peak = 2^40. A pixel's energy is at most n * 2^40 <= 2^60.
constexpr int kFixedPointBits = 40;
// Periodic images summed on each side for the wrapped Gaussian (exact for sigma up to ~10x size;
// beyond that the wrapped Gaussian is flat to double precision anyway).
constexpr int kImages = 64;
constexpr std::int64_t kNoKey = std::numeric_limits<std::int64_t>::max();

// splitmix64 (Steele, Lea, Flood 2014): a fixed, platform-independent PRNG.
struct SplitMix64 {
    std::uint64_t state;
    std::uint64_t next() {
        std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
};

std::uint64_t channel_seed(std::uint64_t seed, int channel) {
    SplitMix64 sm{seed};
    std::uint64_t s = sm.next();
    for (int c = 0; c < channel; ++c) s = sm.next();
    return s;
}

// exp(x) for x <= 0 using only correctly rounded IEEE operations, so it gives the same bits
// everywhere (libm's exp may differ in the last bit between platforms). Measured against libm:
// relative error <= 2.3e-16, far more than the kernel needs.
double det_exp_nonpositive(double x) {
    if (!(x > -745.0)) return 0.0;  // underflow, -inf and NaN
    if (x == 0.0) return 1.0;
    // ln2 = ln2_hi + ln2_lo (+ 9e-18): both parts have few enough significant bits (32 and 24) that
    // k * ln2_hi and k * ln2_lo are exact for |k| <= 1075, so contracting x - k * ln2 into an FMA
    // cannot change a bit.
    const double ln2_hi = 0x1.62e42feep-1;
    const double ln2_lo = 0x1.a39ef2p-33;
    const double inv_ln2 = 1.44269504088896338700e+00;
    const double prod = x * inv_ln2;
    const double k = std::nearbyint(prod);  // |k| <= 1075
    const double khi = k * ln2_hi;
    const double rhi = x - khi;
    const double klo = k * ln2_lo;
    const double r = rhi - klo;  // |r| <= ~0.35
    double s = 1.0;
    for (int i = 22; i >= 1; --i) {
        const double t = s * r;      // the sum below adds a quotient, never a product
        s = 1.0 + t / static_cast<double>(i);
    }
    return std::ldexp(s, static_cast<int>(k));
}

// The energy kernel: a toroidal Gaussian, quantised.
struct Kernel {
    std::vector<int> offsets;        // per-axis offsets, the same for x and y
    std::vector<std::int64_t> lut;   // lut[iy * offsets.size() + ix]
    int radius = 0;                  // offsets span [-radius, radius] (unused when full)
    bool full = false;               // true: offsets are 0..size-1 and every toggle touches the torus
};

Kernel make_kernel(int size, double sigma) {
    const double two_s2 = (2.0 * sigma) * sigma;
    auto g = [&](double d) -> double {
        if (d == 0.0) return 1.0;
        const double d2 = d * d;
        return det_exp_nonpositive(-(d2 / two_s2));
    };
    // Wrapped 1D Gaussian G(d) = sum_k g(d + k * size), d in [0, size).
    std::vector<double> G(static_cast<std::size_t>(size), 0.0);
    for (int d = 0; d < size; ++d) {
        double sum = 0.0;
        for (int k = -kImages; k <= kImages; ++k) {
            const double dd = static_cast<double>(d) + static_cast<double>(k) * static_cast<double>(size);
            sum += g(dd < 0.0 ? -dd : dd);
        }
        G[static_cast<std::size_t>(d)] = sum;
    }
    const double g0 = G[0];
    // Largest radius whose on-axis weight is still above the cutoff.
    int radius = 0;
    for (int d = 1; d <= size / 2; ++d) {
        if (G[static_cast<std::size_t>(d)] / g0 >= kKernelCutoff) radius = d;
        else break;
    }
    Kernel kernel;
    kernel.full = (2 * radius + 1 > size);
    if (kernel.full) {
        kernel.radius = size;
        for (int o = 0; o < size; ++o) kernel.offsets.push_back(o);
    } else {
        kernel.radius = radius;
        for (int o = -radius; o <= radius; ++o) kernel.offsets.push_back(o);
    }
    const std::size_t kw = kernel.offsets.size();
    kernel.lut.assign(kw * kw, 0);
    const double scale = std::ldexp(1.0, kFixedPointBits);
    for (std::size_t iy = 0; iy < kw; ++iy) {
        const int oy = kernel.offsets[iy];
        const double gy = G[static_cast<std::size_t>(oy < 0 ? -oy : oy)] / g0;
        for (std::size_t ix = 0; ix < kw; ++ix) {
            const int ox = kernel.offsets[ix];
            const double gx = G[static_cast<std::size_t>(ox < 0 ? -ox : ox)] / g0;
            const double w = gx * gy;
            kernel.lut[iy * kw + ix] = (w < kKernelCutoff) ? 0 : std::llround(w * scale);
        }
    }
    return kernel;
}

// A closed range of leaves (pixel indices) whose keys changed.
struct LeafRange {
    int lo;
    int hi;
};

// A tournament tree over the pixels that keeps the pixel of smallest key, ties going to the lowest
// index. Nodes hold their winner's key, so a refresh reads two adjacent nodes and nothing else.
class MinTree {
public:
    explicit MinTree(int n) {
        while (leaves_ < n) leaves_ *= 2;
        keys_.assign(static_cast<std::size_t>(2 * leaves_), kNoKey);
        index_.assign(static_cast<std::size_t>(2 * leaves_), -1);
        for (int i = 0; i < n; ++i) index_[static_cast<std::size_t>(leaves_ + i)] = i;
    }

    void set_leaf(int i, std::int64_t key) { keys_[static_cast<std::size_t>(leaves_ + i)] = key; }
    std::int64_t* leaf_keys() { return keys_.data() + leaves_; }  // leaf_keys()[i]: pixel i's key

    void rebuild() {
        for (int lo = leaves_ / 2; lo >= 1; lo /= 2) refresh(lo, 2 * lo - 1);
    }

    // The leaves in `ranges` (sorted by lo, disjoint) changed: refresh their ancestors, level by level,
    // merging ranges as they meet so that no node is refreshed twice on one level.
    void update(std::vector<LeafRange>& ranges) {
        for (LeafRange& r : ranges) {
            r.lo = (leaves_ + r.lo) >> 1;
            r.hi = (leaves_ + r.hi) >> 1;
        }
        std::size_t count = ranges.size();
        while (count > 0) {
            std::size_t merged = 0;
            for (std::size_t k = 0; k < count; ++k) {
                if (merged > 0 && ranges[k].lo <= ranges[merged - 1].hi + 1) {
                    if (ranges[k].hi > ranges[merged - 1].hi) ranges[merged - 1].hi = ranges[k].hi;
                } else {
                    ranges[merged++] = ranges[k];
                }
            }
            count = merged;
            for (std::size_t k = 0; k < count; ++k) refresh(ranges[k].lo, ranges[k].hi);
            if (ranges[0].lo == 1) break;  // the root was refreshed
            for (std::size_t k = 0; k < count; ++k) {
                ranges[k].lo >>= 1;
                ranges[k].hi >>= 1;
            }
        }
    }

    int best() const { return index_[1]; }

private:
    // Recomputes nodes lo..hi from their children (raw pointers: this is the hot loop, also at -O0).
    void refresh(int lo, int hi) {
        std::int64_t* keys = keys_.data();
        int* index = index_.data();
        for (int v = lo; v <= hi; ++v) {
            // Every index under the left child is lower than every index under the right one, so the
            // left child wins ties. Written as selects (no branch): the outcome is as good as random.
            const std::int64_t ka = keys[2 * v];
            const std::int64_t kb = keys[2 * v + 1];
            const bool right = kb < ka;
            keys[v] = right ? kb : ka;
            index[v] = right ? index[2 * v + 1] : index[2 * v];
        }
    }

    int leaves_ = 1;
    std::vector<std::int64_t> keys_;  // the winner's key, per node (leaves: the pixel's own key)
    std::vector<int> index_;          // the winner's pixel, per node (-1: padding)
};

class VoidAndCluster {
public:
    VoidAndCluster(int size, const Kernel& kernel)
        : size_(size), n_(size * size), kernel_(kernel),
          energy_(static_cast<std::size_t>(n_), 0), bits_(static_cast<std::size_t>(n_), 0),
          voids_(n_), clusters_(n_) {
        cols_.resize(kernel.offsets.size());
        wrap_.resize(static_cast<std::size_t>(3 * size));
        for (int v = -size; v < 2 * size; ++v) wrap_[static_cast<std::size_t>(v + size)] = ((v % size) + size) % size;
    }

    // Returns the rank of every pixel, 0..n-1.
    std::vector<int> run(std::uint64_t seed) {
        // Initial binary pattern: ~10% minority pixels at PRNG positions.
        SplitMix64 rng{seed};
        const int initial = std::max(1, (n_ + 5) / 10);
        track(false, false);
        while (ones_ < initial) {
            const int i = static_cast<int>(rng.next() % static_cast<std::uint64_t>(n_));
            if (!bits_[static_cast<std::size_t>(i)]) toggle(i);
        }
        // Relax: move the tightest cluster to the largest void until that puts it back.
        track(true, true);
        const int max_moves = 16 * n_;  // a safety net against cycles; never reached in practice
        for (int move = 0; move < max_moves; ++move) {
            const int c = clusters_.best();
            toggle(c);
            const int v = voids_.best();
            toggle(v);
            if (v == c) break;
        }
        const std::vector<std::int64_t> proto_energy = energy_;
        const std::vector<std::uint8_t> proto_bits = bits_;
        const int proto_ones = ones_;

        std::vector<int> rank(static_cast<std::size_t>(n_), -1);
        // Phase 1: rank the initial points, removing the tightest cluster each time.
        track(false, true);
        while (ones_ > 0) {
            const int c = clusters_.best();
            toggle(c);
            rank[static_cast<std::size_t>(c)] = ones_;
        }
        // Phases 2 and 3: from the initial pattern, fill the largest void each time. Phase 3's
        // "tightest cluster of the inverted pattern" is the same pixel: with an exact (integer) energy,
        // energy_of_zeros(i) = kernel_sum - energy_of_ones(i) for every pixel, so the zero with the
        // largest zero-energy is the zero with the smallest one-energy, ties included.
        energy_ = proto_energy;
        bits_ = proto_bits;
        ones_ = proto_ones;
        track(true, false);
        while (ones_ < n_) {
            const int v = voids_.best();
            rank[static_cast<std::size_t>(v)] = ones_;
            toggle(v);
        }
        return rank;
    }

private:
    std::int64_t void_key(int i) const {
        return bits_[static_cast<std::size_t>(i)] ? kNoKey : energy_[static_cast<std::size_t>(i)];
    }
    std::int64_t cluster_key(int i) const {
        return bits_[static_cast<std::size_t>(i)] ? -energy_[static_cast<std::size_t>(i)] : kNoKey;
    }

    // Chooses which trees are kept up to date; a tree switched on is rebuilt from scratch.
    void track(bool voids, bool clusters) {
        if (voids && !track_voids_) {
            for (int i = 0; i < n_; ++i) voids_.set_leaf(i, void_key(i));
            voids_.rebuild();
        }
        if (clusters && !track_clusters_) {
            for (int i = 0; i < n_; ++i) clusters_.set_leaf(i, cluster_key(i));
            clusters_.rebuild();
        }
        track_voids_ = voids;
        track_clusters_ = clusters;
    }

    void toggle(int i) {
        const int px = i % size_;
        const int py = i / size_;
        const bool on = !bits_[static_cast<std::size_t>(i)];
        bits_[static_cast<std::size_t>(i)] = on ? 1 : 0;
        ones_ += on ? 1 : -1;
        const std::size_t kw = kernel_.offsets.size();
        const std::int64_t* lut = kernel_.lut.data();
        const int* offsets = kernel_.offsets.data();
        const int* wrap = wrap_.data() + size_;
        int* cols = cols_.data();
        for (std::size_t ix = 0; ix < kw; ++ix) cols[ix] = wrap[px + offsets[ix]];
        std::int64_t* energy = energy_.data();
        for (std::size_t iy = 0; iy < kw; ++iy) {
            std::int64_t* row = energy + static_cast<std::size_t>(wrap[py + offsets[iy]]) * size_;
            const std::int64_t* lrow = lut + iy * kw;
            if (on) {
                for (std::size_t ix = 0; ix < kw; ++ix) row[cols[ix]] += lrow[ix];
            } else {
                for (std::size_t ix = 0; ix < kw; ++ix) row[cols[ix]] -= lrow[ix];
            }
        }
        if (!track_voids_ && !track_clusters_) return;
        if (kernel_.full) {
            const bool v = track_voids_;
            const bool c = track_clusters_;
            track_voids_ = track_clusters_ = false;
            track(v, c);
            return;
        }
        // The leaf ranges the kernel touched, one or two per row, in increasing order.
        ranges_.clear();
        const int r = kernel_.radius;
        const int x0 = px - r;
        const int x1 = px + r;
        auto add_row = [&](int ty) {
            const int base = ty * size_;
            if (x0 >= 0 && x1 < size_) {
                ranges_.push_back({base + x0, base + x1});
            } else if (x0 < 0) {
                ranges_.push_back({base, base + x1});
                ranges_.push_back({base + x0 + size_, base + size_ - 1});
            } else {
                ranges_.push_back({base, base + x1 - size_});
                ranges_.push_back({base + x0, base + size_ - 1});
            }
        };
        const int y0 = py - r;
        const int y1 = py + r;
        if (y0 >= 0 && y1 < size_) {
            for (int ty = y0; ty <= y1; ++ty) add_row(ty);
        } else if (y0 < 0) {
            for (int ty = 0; ty <= y1; ++ty) add_row(ty);
            for (int ty = y0 + size_; ty < size_; ++ty) add_row(ty);
        } else {
            for (int ty = 0; ty <= y1 - size_; ++ty) add_row(ty);
            for (int ty = y0; ty < size_; ++ty) add_row(ty);
        }
        const std::uint8_t* bits = bits_.data();
        if (track_voids_) {
            std::int64_t* keys = voids_.leaf_keys();
            for (const LeafRange& lr : ranges_)
                for (int j = lr.lo; j <= lr.hi; ++j) keys[j] = bits[j] ? kNoKey : energy[j];
            scratch_ = ranges_;
            voids_.update(scratch_);
        }
        if (track_clusters_) {
            std::int64_t* keys = clusters_.leaf_keys();
            for (const LeafRange& lr : ranges_)
                for (int j = lr.lo; j <= lr.hi; ++j) keys[j] = bits[j] ? -energy[j] : kNoKey;
            scratch_ = ranges_;
            clusters_.update(scratch_);
        }
    }

    int size_;
    int n_;
    const Kernel& kernel_;
    std::vector<std::int64_t> energy_;
    std::vector<std::uint8_t> bits_;
    std::vector<int> wrap_;  // wrap_[v + size] = v mod size, v in [-size, 2 size)
    std::vector<int> cols_;  // per toggle: the wrapped column of each kernel offset
    std::vector<LeafRange> ranges_;
    std::vector<LeafRange> scratch_;
    int ones_ = 0;
    bool track_voids_ = false;
    bool track_clusters_ = false;
    MinTree voids_;
    MinTree clusters_;
};

void validate(const MaskSpec& spec) {
    if (spec.size < kMinSize || spec.size > kMaxSize)
        throw Error(ErrorCode::InvalidArgument, "bnr::Mask::generate: MaskSpec::size must be in [" +
                                                    std::to_string(kMinSize) + ", " + std::to_string(kMaxSize) +
                                                    "], got " + std::to_string(spec.size));
    if (spec.channels < 1 || spec.channels > kMaxChannels)
        throw Error(ErrorCode::InvalidArgument,
                    "bnr::Mask::generate: MaskSpec::channels must be in [1, 4], got " + std::to_string(spec.channels));
    if (!std::isfinite(spec.energy_sigma) || !(spec.energy_sigma > 0.0))
        throw Error(ErrorCode::InvalidArgument,
                    "bnr::Mask::generate: MaskSpec::energy_sigma must be finite and > 0, got " +
                        std::to_string(spec.energy_sigma));
    // Wider energies make every update touch most of the torus (generation then takes hours) and
    // give no better blue noise.
    const double max_sigma = std::max(2.0, spec.size / 16.0);
    if (spec.energy_sigma > max_sigma)
        throw Error(ErrorCode::InvalidArgument,
                    "bnr::Mask::generate: MaskSpec::energy_sigma must be at most max(2, size/16) = " + std::to_string(max_sigma) +
                        " texels for size " + std::to_string(spec.size) + ", got " + std::to_string(spec.energy_sigma));
}

}  // namespace

Mask Mask::generate(const MaskSpec& spec) {
    validate(spec);
    const int size = spec.size;
    const int n = size * size;
    const int channels = spec.channels;
    const Kernel kernel = make_kernel(size, spec.energy_sigma);
    std::vector<float> values(static_cast<std::size_t>(n) * channels);
    for (int c = 0; c < channels; ++c) {
        VoidAndCluster vc(size, kernel);
        const std::vector<int> rank = vc.run(channel_seed(spec.seed, c));
        for (int i = 0; i < n; ++i) {
            const double r = static_cast<double>(rank[static_cast<std::size_t>(i)]);
            values[static_cast<std::size_t>(i) * channels + c] = static_cast<float>((r + 0.5) / static_cast<double>(n));
        }
    }
    return Mask(size, size, channels, std::move(values));
}

Mask Mask::from_image(const ImageF& image) {
    if (image.width < 1 || image.height < 1)
        throw Error(ErrorCode::InvalidInput, "bnr::Mask::from_image: the image is empty (" +
                                                 std::to_string(image.width) + "x" + std::to_string(image.height) + ")");
    if (image.channels < 1 || image.channels > kMaxChannels)
        throw Error(ErrorCode::InvalidInput, "bnr::Mask::from_image: a mask needs 1 to 4 channels, the image has " +
                                                 std::to_string(image.channels));
    const std::size_t expected = image.pixel_count() * static_cast<std::size_t>(image.channels);
    if (image.data.size() != expected)
        throw Error(ErrorCode::InvalidInput, "bnr::Mask::from_image: the image holds " +
                                                 std::to_string(image.data.size()) + " values, " +
                                                 std::to_string(image.width) + "x" + std::to_string(image.height) + "x" +
                                                 std::to_string(image.channels) + " needs " + std::to_string(expected));
    for (int y = 0; y < image.height; ++y) {
        for (int x = 0; x < image.width; ++x) {
            for (int c = 0; c < image.channels; ++c) {
                const float v = image.at(x, y, c);
                if (!std::isfinite(v) || v < 0.0f || v > 1.0f) {
                    const std::string what = std::isnan(v) ? std::string("NaN") : std::to_string(v);
                    throw Error(ErrorCode::InvalidInput, "bnr::Mask::from_image: the value at (" + std::to_string(x) +
                                                             ", " + std::to_string(y) + ") channel " +
                                                             std::to_string(c) + " is " + what +
                                                             "; mask values must be finite and in [0, 1]");
                }
            }
        }
    }
    return Mask(image.width, image.height, image.channels, image.data);
}

ImageF Mask::to_image() const {
    ImageF image;
    image.width = width_;
    image.height = height_;
    image.channels = channels_;
    image.data = values_;
    return image;
}

#ifndef BNR_MASK_NO_BUILTIN
const Mask& Mask::builtin() {
    static const Mask mask = [] {
        const int size = bnr_builtin_mask_size;
        const int channels = bnr_builtin_mask_channels;
        if (size < kMinSize || size > kMaxSize || channels < 1 || channels > kMaxChannels)
            throw Error(ErrorCode::InvalidInput, "bnr::Mask::builtin: the embedded mask is malformed (" +
                                                     std::to_string(size) + "x" + std::to_string(size) + "x" +
                                                     std::to_string(channels) + ")");
        const std::size_t count = static_cast<std::size_t>(size) * size * channels;
        return Mask(size, size, channels, std::vector<float>(bnr_builtin_mask_values, bnr_builtin_mask_values + count));
    }();
    return mask;
}
#endif

}  // namespace bnr
