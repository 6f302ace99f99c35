// Tests of bnr::Mask: the void-and-cluster generator, the embedded default mask, from_image/to_image.
// CPU only.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "bnr/error.hpp"
#include "bnr/image.hpp"
#include "bnr/mask.hpp"

namespace {

bnr::MaskSpec spec_of(int size, int channels, std::uint64_t seed, double sigma = 1.9) {
    bnr::MaskSpec s;
    s.size = size;
    s.channels = channels;
    s.seed = seed;
    s.energy_sigma = sigma;
    return s;
}

std::vector<double> channel_of(const bnr::Mask& m, int c) {
    std::vector<double> out;
    out.reserve(static_cast<std::size_t>(m.width()) * m.height());
    for (int y = 0; y < m.height(); ++y)
        for (int x = 0; x < m.width(); ++x) out.push_back(m.at(x, y, c));
    return out;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
}

// Each channel must hold exactly the values (r + 0.5) / n, r = 0..n-1, as float.
void expect_exact_ranks(const bnr::Mask& m) {
    const int n = m.width() * m.height();
    std::vector<float> expected(static_cast<std::size_t>(n));
    for (int r = 0; r < n; ++r)
        expected[static_cast<std::size_t>(r)] =
            static_cast<float>((static_cast<double>(r) + 0.5) / static_cast<double>(n));
    for (int c = 0; c < m.channels(); ++c) {
        std::vector<float> got;
        for (int y = 0; y < m.height(); ++y)
            for (int x = 0; x < m.width(); ++x) got.push_back(m.at(x, y, c));
        std::sort(got.begin(), got.end());
        ASSERT_EQ(got.size(), expected.size());
        for (std::size_t i = 0; i < got.size(); ++i)
            ASSERT_EQ(got[i], expected[i]) << "size " << m.width() << " channel " << c << " sorted position " << i;
    }
}

// Power spectrum |F(kx, ky)|^2 of a mean-subtracted size x size image (naive separable DFT; any size).
std::vector<double> power_spectrum(const std::vector<double>& img, int size) {
    const std::size_t n = static_cast<std::size_t>(size);
    double mean = 0.0;
    for (double v : img) mean += v;
    mean /= static_cast<double>(img.size());
    std::vector<double> cs(n), sn(n);
    for (std::size_t k = 0; k < n; ++k) {
        const double a = 2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(size);
        cs[k] = std::cos(a);
        sn[k] = std::sin(a);
    }
    // Rows: R(y, kx) = sum_x img(x, y) e^{-2 pi i kx x / N}
    std::vector<double> rr(n * n), ri(n * n);
    for (std::size_t y = 0; y < n; ++y)
        for (std::size_t kx = 0; kx < n; ++kx) {
            double re = 0.0, im = 0.0;
            for (std::size_t x = 0; x < n; ++x) {
                const double v = img[y * n + x] - mean;
                const std::size_t t = (kx * x) % n;
                re += v * cs[t];
                im -= v * sn[t];
            }
            rr[y * n + kx] = re;
            ri[y * n + kx] = im;
        }
    // Columns: F(kx, ky) = sum_y R(y, kx) e^{-2 pi i ky y / N}
    std::vector<double> power(n * n);
    for (std::size_t kx = 0; kx < n; ++kx)
        for (std::size_t ky = 0; ky < n; ++ky) {
            double re = 0.0, im = 0.0;
            for (std::size_t y = 0; y < n; ++y) {
                const std::size_t t = (ky * y) % n;
                const double a = rr[y * n + kx], b = ri[y * n + kx];
                re += a * cs[t] + b * sn[t];
                im += b * cs[t] - a * sn[t];
            }
            power[ky * n + kx] = re * re + im * im;
        }
    return power;
}

double signed_freq(std::size_t k, int size) {
    const int ki = static_cast<int>(k);
    return static_cast<double>(ki <= size / 2 ? ki : ki - size) / static_cast<double>(size);
}

// Share of the power at 0 < |f| < cutoff cycles/px, of all the power at f != 0.
double low_frequency_fraction(const std::vector<double>& img, int size, double cutoff) {
    const std::vector<double> p = power_spectrum(img, size);
    const std::size_t n = static_cast<std::size_t>(size);
    double low = 0.0, total = 0.0;
    for (std::size_t ky = 0; ky < n; ++ky)
        for (std::size_t kx = 0; kx < n; ++kx) {
            if (kx == 0 && ky == 0) continue;
            const double f = std::hypot(signed_freq(kx, size), signed_freq(ky, size));
            total += p[ky * n + kx];
            if (f < cutoff) low += p[ky * n + kx];
        }
    return low / total;
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
    const double n = static_cast<double>(a.size());
    double ma = 0.0, mb = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        ma += a[i];
        mb += b[i];
    }
    ma /= n;
    mb /= n;
    double sab = 0.0, saa = 0.0, sbb = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        sab += (a[i] - ma) * (b[i] - mb);
        saa += (a[i] - ma) * (a[i] - ma);
        sbb += (b[i] - mb) * (b[i] - mb);
    }
    return sab / std::sqrt(saa * sbb);
}

// A white-noise control: the ranks (r + 0.5)/n in a shuffled order (splitmix64 Fisher-Yates).
std::vector<double> white_noise_ranks(int size, std::uint64_t seed) {
    const std::size_t n = static_cast<std::size_t>(size) * size;
    std::vector<double> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = (static_cast<double>(i) + 0.5) / static_cast<double>(n);
    std::uint64_t state = seed;
    for (std::size_t i = n - 1; i > 0; --i) {
        std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        z ^= z >> 31;
        std::swap(v[i], v[z % (i + 1)]);
    }
    return v;
}

constexpr double kLfCutoff = 0.125;
// White noise: pi * 0.125^2 ~= 0.049 (the shuffled control below measures 0.044). Measured for this
// void-and-cluster at sigma 1.9: 1.0e-5 .. 1.2e-5 on the builtin's four channels, 0.9e-5 .. 1.0e-5 at
// 96x96 seed 7 (sigma 1.2 .. 2.5 all stay below 2.5e-5). The bound is ~8x the measurements and ~500x
// below white noise.
constexpr double kLfBound = 1e-4;
// Measured on the builtin: |rho| <= 0.0086 over the six channel pairs (1/sqrt(n) = 0.0078).
constexpr double kCorrelationBound = 0.05;

template <typename F>
void expect_error(F&& f, bnr::ErrorCode code, const std::string& must_mention) {
    try {
        f();
        ADD_FAILURE() << "no bnr::Error thrown (expected one mentioning '" << must_mention << "')";
    } catch (const bnr::Error& e) {
        EXPECT_EQ(e.code(), code) << e.what();
        EXPECT_NE(std::string(e.what()).find(must_mention), std::string::npos)
            << "message '" << e.what() << "' does not mention '" << must_mention << "'";
    }
}

}  // namespace

TEST(Mask, ValuesAreExactRanksPerChannel) {
    for (int size : {4, 5, 7, 16, 33, 64}) {
        const bnr::Mask m = bnr::Mask::generate(spec_of(size, 4, 3));
        EXPECT_EQ(m.width(), size);
        EXPECT_EQ(m.height(), size);
        EXPECT_EQ(m.channels(), 4);
        ASSERT_EQ(m.values().size(), static_cast<std::size_t>(size) * size * 4);
        expect_exact_ranks(m);
    }
    // Very narrow and the widest allowed energies still give ranks.
    expect_exact_ranks(bnr::Mask::generate(spec_of(16, 2, 1, 0.05)));
    expect_exact_ranks(bnr::Mask::generate(spec_of(16, 2, 1, 2.0)));
    expect_exact_ranks(bnr::Mask::generate(spec_of(96, 1, 9, 6.0)));
}

TEST(Mask, BuiltinHasExactRanks) { expect_exact_ranks(bnr::Mask::builtin()); }

TEST(Mask, DeterministicPerSeed) {
    const bnr::Mask a = bnr::Mask::generate(spec_of(64, 4, 11));
    const bnr::Mask b = bnr::Mask::generate(spec_of(64, 4, 11));
    EXPECT_TRUE(same_bits(a.values(), b.values())) << "the same spec gave two different masks";

    const bnr::Mask other = bnr::Mask::generate(spec_of(64, 4, 12));
    std::size_t differ = 0;
    for (std::size_t i = 0; i < a.values().size(); ++i) differ += (a.values()[i] != other.values()[i]) ? 1 : 0;
    EXPECT_GT(differ, a.values().size() * 9 / 10) << "seeds 11 and 12 gave nearly the same mask";

    // Channels are independent runs: no channel repeats another.
    for (int c = 1; c < 4; ++c) EXPECT_NE(channel_of(a, 0), channel_of(a, c)) << "channel " << c;
    // A channel depends only on (seed, channel index, size, sigma), not on how many channels there are.
    const bnr::Mask one = bnr::Mask::generate(spec_of(64, 1, 11));
    EXPECT_EQ(channel_of(one, 0), channel_of(a, 0));
}

TEST(Mask, BuiltinEqualsGenerateDefault) {
    const bnr::Mask& builtin = bnr::Mask::builtin();
    EXPECT_EQ(&builtin, &bnr::Mask::builtin());
    const bnr::Mask fresh = bnr::Mask::generate(spec_of(128, 4, 1, 1.9));
    EXPECT_EQ(builtin.width(), 128);
    EXPECT_EQ(builtin.height(), 128);
    EXPECT_EQ(builtin.channels(), 4);
    EXPECT_TRUE(same_bits(builtin.values(), fresh.values()))
        << "the embedded mask differs from Mask::generate({128, 4, 1, 1.9})";
    // The default-constructed spec names the same mask.
    const bnr::MaskSpec defaults;
    EXPECT_EQ(defaults.size, 128);
    EXPECT_EQ(defaults.channels, 4);
    EXPECT_EQ(defaults.seed, 1u);
    EXPECT_EQ(defaults.energy_sigma, 1.9);
}

TEST(Mask, LowFrequencyFractionFarBelowWhiteNoise) {
    // The metric itself: a shuffled (white) rank mask lands near pi * 0.125^2.
    const double white = low_frequency_fraction(white_noise_ranks(128, 5), 128, kLfCutoff);
    std::printf("LF(0.125) white-noise control: %.5f (theory %.5f)\n", white,
                std::numbers::pi * kLfCutoff * kLfCutoff);
    EXPECT_GT(white, 0.035);
    EXPECT_LT(white, 0.065);

    const bnr::Mask& m = bnr::Mask::builtin();
    for (int c = 0; c < m.channels(); ++c) {
        const double lf = low_frequency_fraction(channel_of(m, c), 128, kLfCutoff);
        std::printf("LF(0.125) builtin channel %d: %.6f\n", c, lf);
        EXPECT_LT(lf, kLfBound) << "channel " << c;
    }
    // Another seed and a size that is not a power of two.
    const bnr::Mask other = bnr::Mask::generate(spec_of(96, 2, 7));
    for (int c = 0; c < other.channels(); ++c) {
        const double lf = low_frequency_fraction(channel_of(other, c), 96, kLfCutoff);
        std::printf("LF(0.125) 96x96 seed 7 channel %d: %.6f\n", c, lf);
        EXPECT_LT(lf, kLfBound) << "96x96 channel " << c;
    }
}

TEST(Mask, ChannelsAreUncorrelated) {
    const bnr::Mask& m = bnr::Mask::builtin();
    for (int a = 0; a < m.channels(); ++a)
        for (int b = a + 1; b < m.channels(); ++b) {
            const double rho = pearson(channel_of(m, a), channel_of(m, b));
            std::printf("Pearson rho builtin channels %d,%d: %+.5f\n", a, b, rho);
            EXPECT_LT(std::abs(rho), kCorrelationBound) << "channels " << a << " and " << b;
        }
}

TEST(Mask, FromImageKeepsValuesAndShape) {
    bnr::ImageF img(3, 2, 2);
    for (std::size_t i = 0; i < img.data.size(); ++i) img.data[i] = static_cast<float>(i) / 11.0f;
    img.data[0] = 0.0f;
    img.data[11] = 1.0f;  // both ends of [0, 1] are allowed
    const bnr::Mask m = bnr::Mask::from_image(img);
    EXPECT_EQ(m.width(), 3);
    EXPECT_EQ(m.height(), 2);
    EXPECT_EQ(m.channels(), 2);
    EXPECT_TRUE(same_bits(m.values(), img.data));
    EXPECT_EQ(m.at(2, 1, 1), img.at(2, 1, 1));
    const bnr::ImageF back = m.to_image();
    EXPECT_EQ(back.width, 3);
    EXPECT_EQ(back.height, 2);
    EXPECT_EQ(back.channels, 2);
    EXPECT_TRUE(same_bits(back.data, img.data));

    const bnr::Mask& builtin = bnr::Mask::builtin();
    const bnr::Mask round = bnr::Mask::from_image(builtin.to_image());
    EXPECT_TRUE(same_bits(round.values(), builtin.values()));
}

TEST(Mask, FromImageRejectsBadImages) {
    using bnr::ErrorCode;
    auto with_value = [](float v) {
        bnr::ImageF img(4, 4, 1, 0.5f);
        img.at(2, 3, 0) = v;
        return img;
    };
    expect_error([&] { bnr::Mask::from_image(with_value(std::numeric_limits<float>::quiet_NaN())); },
                 ErrorCode::InvalidInput, "NaN");
    expect_error([&] { bnr::Mask::from_image(with_value(std::numeric_limits<float>::infinity())); },
                 ErrorCode::InvalidInput, "(2, 3)");
    expect_error([&] { bnr::Mask::from_image(with_value(-0.01f)); }, ErrorCode::InvalidInput, "(2, 3)");
    expect_error([&] { bnr::Mask::from_image(with_value(1.01f)); }, ErrorCode::InvalidInput, "[0, 1]");
    expect_error([&] { bnr::Mask::from_image(bnr::ImageF(4, 4, 0)); }, ErrorCode::InvalidInput, "channels");
    expect_error([&] { bnr::Mask::from_image(bnr::ImageF(4, 4, 5, 0.5f)); }, ErrorCode::InvalidInput, "channels");
    expect_error([&] { bnr::Mask::from_image(bnr::ImageF()); }, ErrorCode::InvalidInput, "empty");
    bnr::ImageF short_data(4, 4, 2, 0.5f);
    short_data.data.pop_back();
    expect_error([&] { bnr::Mask::from_image(short_data); }, ErrorCode::InvalidInput, "values");
}

TEST(Mask, GenerateRejectsBadSpecs) {
    using bnr::ErrorCode;
    for (int size : {-1, 0, 3, 1025})
        expect_error([&] { bnr::Mask::generate(spec_of(size, 1, 1)); }, ErrorCode::InvalidArgument, "size");
    for (int channels : {0, 5, -2})
        expect_error([&] { bnr::Mask::generate(spec_of(8, channels, 1)); }, ErrorCode::InvalidArgument, "channels");
    for (double sigma : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                         -std::numeric_limits<double>::infinity()})
        expect_error([&] { bnr::Mask::generate(spec_of(8, 1, 1, sigma)); }, ErrorCode::InvalidArgument,
                     "energy_sigma");
    expect_error([&] { bnr::Mask::generate(spec_of(128, 1, 1, 40.0)); }, ErrorCode::InvalidArgument, "size/16");
    // The smallest size and every channel count are accepted.
    EXPECT_NO_THROW(bnr::Mask::generate(spec_of(4, 1, 1, 1.0)));
    for (int channels = 1; channels <= 4; ++channels)
        EXPECT_EQ(bnr::Mask::generate(spec_of(8, channels, 1)).channels(), channels);
}
