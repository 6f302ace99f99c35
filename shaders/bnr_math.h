// The math of every pass, written once and compiled twice: as GLSL (float) into the shaders and as
// C++ (double, with GLM) into the CPU reference. Keep it to the common subset of both languages:
// plain functions of values, no references, no swizzles, no overloads on GLSL built-in names.
#ifndef BNR_MATH_H
#define BNR_MATH_H

#ifdef __cplusplus
#include <cmath>
#include <glm/glm.hpp>
namespace bnr::math {
using real = double;
using real2 = glm::dvec2;
using real3 = glm::dvec3;
using real4 = glm::dvec4;
using std::abs;
using std::exp;
using std::log;
using std::pow;
using std::sin;
using std::sqrt;
using glm::dot;
inline real maxr(real a, real b) { return a > b ? a : b; }
inline real minr(real a, real b) { return a < b ? a : b; }
inline real3 max3(real3 a, real3 b) { return glm::max(a, b); }
#define BNR_FN inline
#else
#define real float
#define real2 vec2
#define real3 vec3
#define real4 vec4
#define maxr max
#define minr min
#define max3 max
#define BNR_FN
#endif

// An input value bnr can use: finite, and small enough that its square (second moments, variances,
// sums of squares over a kernel) stays finite in float (up to 3.4e38). Larger values are treated
// like NaN and Inf: the pixel is a hole (docs/api.md, "Bad pixels").
#define BNR_LARGEST_INPUT 1e19
#ifdef __cplusplus
inline bool usable_value(real v) { return std::isfinite(v) && std::abs(v) <= real(BNR_LARGEST_INPUT); }
inline bool usable3(real3 v) { return usable_value(v.x) && usable_value(v.y) && usable_value(v.z); }
#else
bool usable_value(float v) { return !isnan(v) && abs(v) <= BNR_LARGEST_INPUT; }
bool usable3(vec3 v) { return !any(isnan(v)) && all(lessThanEqual(abs(v), vec3(BNR_LARGEST_INPUT))); }
#endif

// A hole is filled from its neighbours only where their weights sum to at least this: below it, every
// neighbour differs so much from the hole's G-buffer that the weights are mere float underflow
// (exp(-87) is float's smallest normal number), and float and double would disagree on whether
// anything is there.
#define BNR_HOLE_FILL_MIN_WEIGHT 1e-6

// Rec. 709 luminance of linear RGB.
BNR_FN real luminance(real3 c) {
    return real(0.2126) * c.x + real(0.7152) * c.y + real(0.0722) * c.z;
}

// Variance (per axis) of the cascade's first `levels` full B3-spline levels: level i adds 4^i.
BNR_FN real cascade_variance(int levels) {
    real v = real(0.0);
    real s2 = real(1.0);
    for (int i = 0; i < 32; ++i) {  // bounded: levels never exceeds 16
        if (i >= levels) break;
        v += s2;
        s2 *= real(4.0);
    }
    return v;
}

// Kernel variance sigma^2 (px^2) for a pixel with N samples: sigma = sigma0 / N^exponent.
BNR_FN real kernel_variance(real spp, real sigma0, real exponent) {
    real s = sigma0 * pow(spp, -exponent);
    return s * s;
}

// Below half a pixel the filter is the identity.
BNR_FN bool kernel_is_identity(real sigma2) {
    return sigma2 < real(0.25);
}

// Number of a-trous levels whose combined variance reaches sigma^2 (0 for the identity).
BNR_FN int levels_for_variance(real sigma2) {
    if (kernel_is_identity(sigma2)) return 0;
    int levels = 0;
    while (cascade_variance(levels) < sigma2 && levels < 16) levels += 1;
    return levels;
}

// Whether level `level` does anything for a kernel of variance sigma2 (the w of level_taps).
BNR_FN bool level_is_active(real sigma2, int level) {
    return !kernel_is_identity(sigma2) && sigma2 > cascade_variance(level);
}

// Normalised 1D taps (offset 0, 1, 2 steps) of level `level` for a kernel of variance sigma2, and
// in w whether the level does anything (0: identity). Full levels are the B3 spline [1 4 6 4 1]/16
// (variance 1 step^2); the last level is fractional: Gaussian-shaped taps [g^4 g 1 g g^4] whose
// variance t = (2g + 8g^4) / (1 + 2g + 2g^4) step^2 makes the cascade's total exactly sigma^2.
BNR_FN real4 level_taps(real sigma2, int level) {
    if (!level_is_active(sigma2, level)) return real4(real(1.0), real(0.0), real(0.0), real(0.0));
    real done = cascade_variance(level);
    real step2 = cascade_variance(level + 1) - done;  // 4^level
    real t = (sigma2 - done) / step2;
    if (t >= real(1.0)) return real4(real(0.375), real(0.25), real(0.0625), real(1.0));
    // t(g) = t is the quartic (8 - 2t) g^4 + (2 - 2t) g - t = 0. It is convex for g >= 0 and not
    // negative at the start (t / (2 - 2t), where its linear part alone reaches t, or 0.65, where it
    // is positive for t < 1), so Newton's steps fall monotonically onto its root: six reach double
    // precision. (A 40-step bisection cost llvmpipe 50 ms per level pass at 1080p.)
    real a = real(8.0) - real(2.0) * t;
    real b = real(2.0) - real(2.0) * t;
    real g = minr(t / b, real(0.65));
    for (int it = 0; it < 6; ++it) {
        real g3 = g * g * g;
        g -= (a * g3 * g + b * g - t) / (real(4.0) * a * g3 + b);
    }
    real g4 = g * g * g * g;
    real norm = real(1.0) + real(2.0) * g + real(2.0) * g4;
    return real4(real(1.0) / norm, g / norm, g4 / norm, real(1.0));
}

// Step (in pixels) of level `level`: 2^level.
BNR_FN int level_step(int level) {
    return 1 << level;
}

// ---- Edge-avoiding weights. Each is symmetric in p and q. ----
// The guide of a pixel is its unit normal n and its inverse depth u (both 0 where there is no
// geometry: background), plus the screen-space gradient of u.

// x^power for x >= 0: powers of two up to 4096 by repeated squaring, others by pow. The loop has a
// fixed trip count: with the power a specialization constant (the shaders) it folds to the
// squarings alone (seven for the default 128), far cheaper than pow's exp2(power log2 x) on CPU
// devices. (With the power only known at run time it is slower than pow there.)
BNR_FN real power_of(real x, real power) {
    int k = int(power);
    if (power >= real(1.0) && power <= real(4096.0) && real(k) == power && (k & (k - 1)) == 0) {
        real r = x;
        for (int i = 0; i < 12; ++i) {  // an additive counter: compilers unroll it (i *= 2 was not)
            if ((2 << i) <= k) r *= r;
        }
        return r;
    }
    return pow(x, power);
}

BNR_FN real normal_weight(real3 nq, real3 np, real power) {
    if (power <= real(0.0)) return real(1.0);
    return power_of(maxr(real(0.0), dot(nq, np)), power);
}

// Relative distance of p from q's tangent plane, fitted on inverse depth (which is affine in
// screen space on a plane), taken both ways so that the term is symmetric.
BNR_FN real plane_error(real uq, real2 gq, real up, real2 gp, real2 d) {
    real eq = abs(up - uq - dot(gq, d)) / uq;
    real ep = abs(uq - up + dot(gp, d)) / up;
    return maxr(eq, ep);
}

BNR_FN real depth_weight(real uq, real2 gq, real up, real2 gp, real2 d, real sigma) {
    if (sigma <= real(0.0)) return real(1.0);
    real e = plane_error(uq, gq, up, gp, d) / sigma;
    return exp(-e * e);
}

// An unusable albedo (NaN, Inf, huge) on either side tells nothing: the term is left out (1).
BNR_FN real albedo_weight(real3 aq, real3 ap, real sigma) {
    if (sigma <= real(0.0) || !usable3(aq) || !usable3(ap)) return real(1.0);
    real3 da = aq - ap;
    return exp(-dot(da, da) / (sigma * sigma));
}

// Noise-normalised luminance term: vq, vp are the variances of the two pixels' luminance estimates.
BNR_FN real color_weight(real yq, real yp, real vq, real vp, real sigma) {
    if (sigma <= real(0.0)) return real(1.0);
    real dy = yq - yp;
    return exp(-dy * dy / (sigma * sigma * (vq + vp) + real(1e-20)));
}

// Distance between p and q across the surface, measured along the mean of the two normals and
// relative to the mean distance from the camera. For two points of one plane it is 0; for a smooth
// curved surface the chord is perpendicular to the mean normal, so it stays ~0 too; for parallel
// surfaces a little apart (an area light mounted under a ceiling) it is their gap over the depth.
BNR_FN real plane_distance(real3 nq, real3 xq, real tq, real3 np, real3 xp, real tp) {
    real3 n = nq + np;
    real len = sqrt(dot(n, n));
    if (len < real(1e-6)) return real(1e30);  // opposite normals: never the same surface
    return abs(dot(n, xp - xq)) / (len * real(0.5) * (tq + tp));
}

BNR_FN real plane_weight(real3 nq, real3 xq, real tq, real3 np, real3 xp, real tp, real sigma) {
    if (sigma <= real(0.0)) return real(1.0);
    real e = plane_distance(nq, xq, tq, np, xp, tp) / sigma;
    return exp(-e * e);
}

// Geometry part of w(p,q): background pixels match only background pixels.
BNR_FN real geometry_weight(real3 nq, real uq, real2 gq, real3 np, real up, real2 gp, real2 d,
                     real normal_power, real depth_sigma) {
    bool bq = uq <= real(0.0);
    bool bp = up <= real(0.0);
    if (bq && bp) return real(1.0);
    if (bq || bp) return real(0.0);
    return normal_weight(nq, np, normal_power) * depth_weight(uq, gq, up, gp, d, depth_sigma);
}

// The same with world-space positions (x, with t the distance from the camera): the plane term
// replaces the inverse-depth fit.
BNR_FN real geometry_weight_position(real3 nq, real uq, real3 xq, real3 np, real up, real3 xp,
                                     real normal_power, real plane_sigma) {
    bool bq = uq <= real(0.0);
    bool bp = up <= real(0.0);
    if (bq && bp) return real(1.0);
    if (bq || bp) return real(0.0);
    return normal_weight(nq, np, normal_power) *
           plane_weight(nq, xq, real(1.0) / uq, np, xp, real(1.0) / up, plane_sigma);
}

// ---- Directly visible emission (optional inputs). ----
// The renderer separates what its samples saw of an emitter directly (e, per sample) from the rest
// (L - e). bnr filters only the rest: its moments are M1 - mean(e) and M2 - mean(L^2 - (L - e)^2).
// No G-buffer term sees an emitter, so the emission would otherwise leak into its surroundings.
BNR_FN real3 non_emitted_mean(real3 m1, real3 emission) {
    return m1 - emission;
}

// emission_m2 is the mean over the samples of L^2 - (L - e)^2 (= mean of e^2 where the emitter does
// not also reflect light), so this is exactly the second moment of the non-emitted radiance.
BNR_FN real3 non_emitted_second_moment(real3 m2, real3 emission_m2) {
    return m2 - emission_m2;
}

// What the emission inputs mean (Settings::emission_semantics).
#define BNR_EMISSION_EXACT 0        // e of the samples themselves, m2_e = mean of L^2 - (L - e)^2
#define BNR_EMISSION_SQUARED 1      // e of the samples themselves, m2_e = mean of e^2 (no cross term)
#define BNR_EMISSION_INDEPENDENT 2  // e an independent estimate on the same rays, m2_e = mean of e^2

// What is taken out of M1 before filtering: the frame's emission, except for independent estimates
// with a converged emission given, where the converged one is (a control variate: L - e_conv keeps
// exactly the frame's own noise, where L - e would add e's).
BNR_FN real3 subtracted_emission(real3 frame_e, real3 converged_e, int semantics, bool has_converged) {
    if (semantics == BNR_EMISSION_INDEPENDENT && has_converged) return converged_e;
    return frame_e;
}

// The second moment of the rest, per sample L - s (s what subtracted_emission took out), from the
// frame's moments m1, m2 and its emission inputs e, e2:
//   exact        m2 - e2                                  (e2 = mean of e^2 + 2 e (L - e))
//   squared      m2 - e2 - 2 e (m1 - e)                   (the cross term for independent e and L - e)
//   independent  m2 - 2 m1 s + (s = e ? e2 : s^2)         (mean of (L - s)^2 for independent L and s)
BNR_FN real3 rest_second_moment(real3 m1, real3 m2, real3 e, real3 e2, real3 s, int semantics, bool converged_subtracted) {
    if (semantics == BNR_EMISSION_SQUARED) return m2 - e2 - real(2.0) * e * (m1 - e);
    if (semantics == BNR_EMISSION_INDEPENDENT) return m2 - real(2.0) * m1 * s + (converged_subtracted ? s * s : e2);
    return non_emitted_second_moment(m2, e2);
}

// ---- Scale selection by risk (Settings::scale_selection == Risk). ----
// The variance of a pixel's luminance estimate from its channels' variances, the channels taken as
// fully correlated (as the quality metric's whitening does): (sum_c w_c sqrt(v_c))^2.
BNR_FN real luminance_variance_correlated(real3 v) {
    real s = real(0.2126) * sqrt(maxr(v.x, real(0.0))) + real(0.7152) * sqrt(maxr(v.y, real(0.0))) +
             real(0.0722) * sqrt(maxr(v.z, real(0.0)));
    return s * s;
}

// The variance of the pixel's own N-sample estimate, (M2 - M1^2) / (N - 1) per channel (the unbiased
// sample variance over N), as luminance; -1 where N < 2 (a pixel then has no variance of its own).
BNR_FN real own_estimate_variance(real3 m1, real3 m2, real spp) {
    if (spp < real(2.0)) return real(-1.0);
    return luminance_variance_correlated((m2 - m1 * m1) / (spp - real(1.0)));
}

// Stein's unbiased estimate of the squared bias of a linear filter's output at a pixel: with y the
// pixel's own estimate (variance v), f its filtered value, kappa the sum of the squared weights and
// w_self the weight the filter gives y itself, E[(f - y)^2] = bias^2 + Var(f) + v - 2 w_self v,
// Var(f) ~ kappa v: bias^2 ~ (f - y)^2 - c v with c = 1 + kappa - 2 w_self. A relative floor on v
// (0.1% of |y| as a deviation) keeps float rounding in flat, noiseless regions from counting as bias.
BNR_FN real risk_pixel_variance(real v, real y) {
    real floor_v = real(1e-6) * y * y;
    return maxr(v, floor_v);
}
BNR_FN real risk_variance_factor(real kappa, real w_self) {
    return real(1.0) + kappa - real(2.0) * w_self;
}
// Var(f) ~ kappa v holds where every tap has the pixel's own variance v. Where the taps' variances
// differ (a firefly or a glint among quiet pixels) f carries its taps' own noise: with the levels'
// results taken as independent, Var(f) = sum_j f_j^2 kappa_j vbar_j, vbar_j the tap's mean variance
// of the pixel estimates (its filtered within-pixel variance, (sum f M2 - sum f M1^2) / (N - 1)),
// which the trial run sums over its taps (var_f; < 0: not known). A deviation that this noise
// explains is not a bias, so the entry's squared deviation is d^2 less the part of Var(f) beyond the
// kappa v that risk_variance_factor counts. Without it a moderate firefly's spread showed as bias
// in each of its neighbours, and its whole neighbourhood stayed as rendered.
BNR_FN real risk_squared_deviation(real d, real var_f, real kappa, real v) {
    if (!(var_f >= real(0.0))) return d * d;
    return d * d - maxr(real(0.0), var_f - kappa * v);
}
// A tap's term of var_f without 1/(N - 1): kappa_j times the luminance of its filtered
// within-pixel spread (channels taken as fully correlated, as for v).
BNR_FN real tap_variance_term(real kappa, real3 filtered_m2, real3 filtered_m1_squared) {
    return kappa * luminance_variance_correlated(max3(filtered_m2 - filtered_m1_squared, real3(real(0.0))));
}

// The window the squared bias is summed over: (2 BNR_RISK_RADIUS + 1)^2 pixels; the window's
// typical variance is their mean without the BNR_RISK_TRIMMED largest.
#define BNR_RISK_RADIUS 2
#define BNR_RISK_TRIMMED 2

// The variance a window pixel's bias is measured against: its own, but at least the window's
// typical one. A pixel's own sample variance mostly underestimates a heavy-tailed variance (most
// pixels draw no firefly; their mean is below the expectation that the filtered mean finds); the
// typical variance counts the fireflies of the window, except the two largest, so that one firefly
// alone (which spread makes a blotch) still shows as a bias around it.
BNR_FN real risk_variance(real own, real typical) {
    return maxr(own, typical);
}

// How much a pixel takes part in a level, from its window's weighted sums of squared bias and of
// variance: 1 while the bias^2 stays below `tolerance` times the variance, 0 from twice that.
BNR_FN real risk_gate(real bias2_sum, real variance_sum, real tolerance) {
    if (!(bias2_sum > real(0.0))) return real(1.0);
    if (!(variance_sum > real(0.0))) return real(0.0);
    real rho = bias2_sum / (variance_sum * tolerance);
    return minr(real(1.0), maxr(real(0.0), real(2.0) - rho));
}

// ---- Emission balance: the converged emission added back carries the frame's own emission
// energy (shaders/emission_balance.comp, Settings::emission_balance_levels). ----
// With d = e_frame - e_conv per channel, P the sum over blocks of BNR_BALANCE_BLOCK^2 pixels and K a
// cascade of symmetric B3 levels (no edge weights) on that block grid, the emission added back is
//   e(p) = e_conv(p) (1 + (K Q)(b(p))),   Q = P d / D,   D = K^T P e_conv,
// b(p) being p's block: each block's difference is shared among the converged emission within K's
// footprint in proportion to K(b,b') (P e_conv)(b'), and sum_p e(p) = sum_p e_frame(p) exactly
// (sum_b (P e_conv)(b) (K Q)(b) = D . Q = sum_b (P d)(b)). With e_frame = e_conv it is e_conv. Where
// no converged emission is near a block (D = 0), its pixels keep their own d. The block grid makes
// the cascade 1/16 of the work of a full-resolution one; the gain (K Q) is constant per block.
#define BNR_BALANCE_BLOCK 4
// The stages of shaders/emission_balance.comp, in the order they run (all on the block grid).
#define BNR_BALANCE_DOWNSAMPLE 0        // P e_conv
#define BNR_BALANCE_SPREAD_CONVERGED 1  // D = K^T P e_conv
#define BNR_BALANCE_RATIO 2             // Q = P d / D
#define BNR_BALANCE_SPREAD_RATIO 3      // K Q, read by the remap
// The noise balance (Settings::noise_balance_levels) runs the same stages on (remapped value,
// expected value) in place of (converged emission, frame emission), after the remap, then applies:
#define BNR_BALANCE_APPLY_NOISE 4       // full resolution: colour += remapped (K Q) (or expected - remapped in place)
// How much a remapped value takes part in the noise balance: fully from a relative deviation of 1%
// on, in proportion to its variance below, not at all without noise (a pixel left as rendered).
BNR_FN real noise_balance_share(real variance, real expected) {
    real full = real(1e-4) * expected * expected;
    if (!(variance > real(0.0))) return real(0.0);
    if (variance >= full) return real(1.0);
    return variance / full;
}

BNR_FN bool balance_keeps_in_place(real block_d, real spread_converged) {
    // Also where Q would not stay far from overflow in the sums of the second cascade.
    return !(spread_converged > real(0.0)) || !(abs(block_d) <= real(1e20) * spread_converged);
}

// The emission added back at a pixel, from its converged emission, its own difference d, its
// block's gain (K Q) and whether the block keeps its d in place. Never negative: it is clamped at 0,
// which only happens where the frame saw far less of an emitter's neighbourhood than converged.
BNR_FN real balanced_emission(real converged, real d, real gain, bool in_place) {
    real e = in_place ? converged + d : converged + converged * gain;
    return maxr(e, real(0.0));
}

// ---- The remap. ----

// ---- Fireflies: a pixel counts as one when its luminance exceeds `ratio` times that of at least
// BNR_FIREFLY_DARKER_NEIGHBOURS of its 8 neighbours (clamped at the image border), i.e. when it
// stands above the neighbourhood's lower median by that ratio. One bright pixel among darker ones,
// not a bright region: a region's pixels have bright neighbours. ----
#define BNR_FIREFLY_DARKER_NEIGHBOURS 4
BNR_FN bool firefly_darker_neighbour(real y_centre, real y_neighbour, real ratio) {
    return ratio * y_neighbour < y_centre;
}

// Standard normal quantile Phi^-1(p), Acklam's rational approximation (relative error 1.2e-9).
BNR_FN real normal_quantile(real p) {
    p = minr(maxr(p, real(1e-7)), real(1.0) - real(1e-7));
    real q;
    real r;
    if (p < real(0.02425) || p > real(0.97575)) {
        q = sqrt(real(-2.0) * log(p < real(0.5) ? p : real(1.0) - p));
        real t = (((((real(-7.784894002430293e-03) * q + real(-3.223964580411365e-01)) * q + real(-2.400758277161838e+00)) * q +
                    real(-2.549732539343734e+00)) * q + real(4.374664141464968e+00)) * q + real(2.938163982698783e+00)) /
                 ((((real(7.784695709041462e-03) * q + real(3.224671290700398e-01)) * q + real(2.445134137142996e+00)) * q +
                   real(3.754408661907416e+00)) * q + real(1.0));
        return p < real(0.5) ? t : -t;
    }
    q = p - real(0.5);
    r = q * q;
    return (((((real(-3.969683028665376e+01) * r + real(2.209460984245205e+02)) * r + real(-2.759285104469687e+02)) * r +
              real(1.383577518672690e+02)) * r + real(-3.066479806614716e+01)) * r + real(2.506628277459239e+00)) * q /
           (((((real(-5.447609879822406e+01) * r + real(1.615858368580409e+02)) * r + real(-1.556989798598866e+02)) * r +
              real(6.680131188771972e+01)) * r + real(-1.328068155288572e+01)) * r + real(1.0));
}

// ---- The variance of the integrand, V_int, from the filtered sums. Two estimators: ----
// Pooled (the poster's): sum f M2 - E^2. The spread of the pixel means around E counts as variance,
// which is what makes it work at N = 1, but it also counts the signal wherever the image varies
// inside the kernel (a shadow or caustic boundary that no G-buffer term sees).
BNR_FN real integrand_variance_pooled(real filtered_m2, real mean) {
    return maxr(real(0.0), filtered_m2 - mean * mean);
}

// Within-pixel: N/(N-1) (sum f M2 - sum f M1^2), the filtered unbiased sample variance of each
// pixel's own samples: a boundary inside the kernel adds nothing. Needs N >= 2 (the caller falls
// back to pooled).
BNR_FN real integrand_variance_within(real filtered_m2, real filtered_m1_squared, real spp) {
    return maxr(real(0.0), filtered_m2 - filtered_m1_squared) * spp / (spp - real(1.0));
}

// The integrand variance of one channel: within-pixel where asked for and N >= 2, else pooled.
BNR_FN real integrand_variance(real filtered_m2, real filtered_m1_squared, real mean, real spp, bool within) {
    if (within && spp >= real(2.0)) return integrand_variance_within(filtered_m2, filtered_m1_squared, spp);
    return integrand_variance_pooled(filtered_m2, mean);
}

// What the third level image carries per pixel and the levels filter like M1 and M2:
// (M1^2 per channel, Y(M1)^2). sum f M2 - sum f M1^2 is the within-pixel variance, sum f M1^2 - E^2
// the spread of the means (for the channel correlation).
BNR_FN real4 squared_means_entry(real3 m1) {
    real y = luminance(m1);
    return real4(m1 * m1, y * y);
}

// ---- The local variance (Settings::local_variance_ratio, shaders/local_variance.comp). ----
// The kernel's variance estimate averages over every pixel the kernel reaches, so one outlier (a
// firefly's huge M2, or at N = 1 a glint's squared deviation) raises it wherever the kernel
// reaches, and the remap then draws noise of that variance over the whole footprint: the outlier's
// error moved in space, onto flat neighbours that had little of it. The same estimate over the
// pixel's own 5x5 window (B3 weights, as the first level; no edge terms) sees the outlier only
// within 2 px of it, and there in full. Both sum to the same total over the image (each pixel's
// M2 is shared out with weights that sum to one), so taking the window's where the two disagree
// moves no error variance away, only keeps it where it was. Where they agree within a factor
// `ratio` the kernel's is kept (the window's, with about 13 effective samples, is noisier: for
// Gaussian noise at N = 1 it is below a quarter of the true variance in 0.2% of the pixels, at
// N = 4 practically never, which is why `ratio` is 4 by default); from a factor ratio^2 on the
// window's is taken, geometrically blended between.
// ratio <= 0 or a local variance < 0 (no usable tap): the kernel's.
BNR_FN real local_variance_weight(int d) {  // the 1D B3 weights 1/16 (1, 4, 6, 4, 1), d in [-2, 2]
    return d == 0 ? real(0.375) : (d == 1 || d == -1) ? real(0.25) : real(0.0625);
}
BNR_FN real local_integrand_variance(real v_kernel, real v_local, real ratio) {
    if (!(ratio > real(1.0)) || !(v_local >= real(0.0))) return v_kernel;
    if (!(v_kernel > real(0.0)) || !(v_local > real(0.0))) return v_kernel > v_local * ratio * ratio ? v_local : v_kernel;
    real t = abs(log(v_kernel / v_local)) / log(ratio);  // the disagreement, in factors of `ratio`
    real w = minr(real(1.0), maxr(real(0.0), real(2.0) - t));  // the kernel's share
    return exp(w * log(v_kernel) + (real(1.0) - w) * log(v_local));
}

// Variance of the pixel's MC estimate, Var(P) = V_int / N, less (optionally) the residual noise
// that the filtered mean already carries, kappa * Var(P) (kappa = sum of squared filter weights).
BNR_FN real remap_variance(real v_int, real spp, real kappa, bool correct) {
    real v = v_int / spp;
    if (correct) v *= maxr(real(0.0), real(1.0) - kappa);
    return v;
}
// The bias correction (Settings::residual_bias_correction, scale selection by risk): the filtered
// mean's expected squared error is its squared bias plus its residual noise, b^2 + kappa v, so the
// remap leaves room for both: its variance is v (1 - kappa - beta), beta the estimated b^2 / v, and
// the output's expected squared error is the input's, v, wherever beta + kappa <= 1 (less where the
// bias alone exceeds it). beta is Stein's estimate over the risk window (risk.comp's ratio) of each
// level the pixel took part in, weighted by how much it did: beta' = beta + t (clear - beta),
// t = the level's allowance (0 where the pixel stopped or the level does nothing there).
// Only the bias the window shows clearly counts: its sum of entries less BNR_BIAS_STANDARD_ERRORS
// times their spread (sqrt of the sum of the squared entries, each entry being about as uncertain as
// it is large), over the variances. The ratio's positive part alone would take noise out wherever
// the estimate scatters above 0 without any bias (flat regions at N = 1: a tenth of the noise).
#define BNR_BIAS_STANDARD_ERRORS 1.0
BNR_FN real clear_bias_ratio(real bias2_sum, real entry_square_sum, real variance_sum) {
    if (!(variance_sum > real(0.0))) return real(0.0);
    real clear = bias2_sum - real(BNR_BIAS_STANDARD_ERRORS) * sqrt(maxr(entry_square_sum, real(0.0)));
    return maxr(clear, real(0.0)) / variance_sum;
}
BNR_FN real applied_bias_ratio(real previous, real clear_ratio, real taken) {
    return previous + taken * (clear_ratio - previous);
}
// The kappa that remap_variance subtracts with the bias counted.
BNR_FN real kappa_with_bias(real kappa, real bias_ratio) {
    return minr(real(1.0), kappa + maxr(bias_ratio, real(0.0)));
}

// ---- How correlated the three channels' noise is (ChannelMode::Matched). ----
// From the spread of the pixel means inside the kernel, per channel B_c = sum f M1_c^2 - E_c^2 and
// for the luminance B_Y = sum f Y(M1)^2 - Y(E)^2 (Y is linear, so Y(E) is the filtered luminance).
// With one correlation r for every pair of channels, B_Y = S2 + r (S1^2 - S2), S1 = sum w_c sqrt(B_c),
// S2 = sum w_c^2 B_c. Returns r in [0, 1] (1 where it is undetermined: the Shared behaviour).
// B is a difference of large sums: a B below 1e-4 of its channel's sum f M1^2 (`scale`)
// is float rounding, not spread, and counts as 0, so that the GPU and the double-precision reference
// agree on what is undetermined.
BNR_FN real channel_correlation(real3 between, real between_y, real3 scale) {
    real3 b = max3(between, real3(real(0.0)));
    real3 s = max3(scale, real3(real(0.0)));
    if (b.x <= real(1e-4) * s.x) b.x = real(0.0);
    if (b.y <= real(1e-4) * s.y) b.y = real(0.0);
    if (b.z <= real(1e-4) * s.z) b.z = real(0.0);
    real3 w = real3(real(0.2126), real(0.7152), real(0.0722));
    real s1 = w.x * sqrt(b.x) + w.y * sqrt(b.y) + w.z * sqrt(b.z);
    real s2 = w.x * w.x * b.x + w.y * w.y * b.y + w.z * w.z * b.z;
    real cross = s1 * s1 - s2;
    if (!(cross > real(1e-3) * s1 * s1)) return real(1.0);
    return minr(real(1.0), maxr(real(0.0), (maxr(between_y, real(0.0)) - s2) / cross));
}

// Standard normal CDF, Phi(x) = erfc(-x / sqrt 2) / 2 with Abramowitz & Stegun 7.1.26 for erfc
// (absolute error below 1.5e-7).
BNR_FN real normal_cdf(real x) {
    real z = abs(x) * real(0.7071067811865476);
    real t = real(1.0) / (real(1.0) + real(0.3275911) * z);
    real poly = t * (real(0.254829592) + t * (real(-0.284496736) + t * (real(1.421413741) +
                t * (real(-1.453152027) + t * real(1.061405429)))));
    real half_erfc = real(0.5) * poly * exp(-z * z);
    return x >= real(0.0) ? real(1.0) - half_erfc : half_erfc;
}

// A channel's mask value whose rank correlation with the other channels' is r: the Gaussian copula
// Phi(sqrt(g) z_shared + sqrt(1 - g) z_own), z = Phi^-1 of two independent blue-noise values, with
// g = 2 sin(pi r / 6) so that the uniform values correlate by r (Pearson). It stays uniform on
// [0, 1] and a mix of two blue-noise fields, so the remap's variance and spectrum are kept.
// The result is clamped to the mask's own range [1/(2n), 1 - 1/(2n)] (n texels): the sum can reach
// further into the tails than any texel, and the power marginal's largest values grow without bound
// there (a remap of a mean 1000x below its deviation would otherwise make a new firefly).
BNR_FN real correlated_mask_value(real x_shared, real x_own, real r, real n_values) {
    if (r >= real(1.0)) return x_shared;
    if (r <= real(0.0)) return x_own;
    real g = real(2.0) * sin(real(0.5235987755982988) * r);
    real z = sqrt(g) * normal_quantile(x_shared) + sqrt(real(1.0) - g) * normal_quantile(x_own);
    real lo = real(0.5) / n_values;
    return minr(maxr(normal_cdf(z), lo), real(1.0) - lo);
}

// P~ = E + (X - 1/2) sqrt(12) sqrt(Var): X uniform on [0,1] has mean 1/2 and variance 1/12.
BNR_FN real remap_value(real mean, real variance, real x) {
    return mean + (x - real(0.5)) * sqrt(real(12.0) * variance);
}

// ---- The marginal of the remap: the distribution the mask value X (uniform on [0,1]) is sent
// through, monotone in X so that the mask's rank order (its blue spectrum) is kept. ----
#define BNR_MARGINAL_UNIFORM 0    // E + (X - 1/2) sqrt(12 V): the poster's; negative where E < sqrt(3 V)
#define BNR_MARGINAL_POWER 1      // the uniform where it stays >= 0, else (k+1) E X^k (see below)
#define BNR_MARGINAL_LOGNORMAL 2  // exp(mu + s Phi^-1(X)) with mean E and variance V

// Beyond this relative variance c = V / E^2 (a mean 1000x below its standard deviation) no mask of
// up to 1024^2 texels could deliver the variance anyway; it is capped so that nothing overflows.
#define BNR_MAX_RELATIVE_VARIANCE 1e6

// Power law on [0, (k+1) E]: g(X) = (k+1) X^k has mean 1 and variance k^2 / (2k+1); solving for the
// relative variance c gives k = c + sqrt(c^2 + c). At c = 1/3, k = 1: the uniform on [0, 2E], i.e.
// exactly the uniform marginal where it first touches 0, so the two join continuously. Bounded, so
// a mask of n values delivers the mean and variance up to c ~ n (the top texels carry the tail).
BNR_FN real remap_value_power(real mean, real variance, real x) {
    real c = minr(variance / (mean * mean), real(BNR_MAX_RELATIVE_VARIANCE));
    if (c <= real(1.0) / real(3.0)) return remap_value(mean, variance, x);
    real k = c + sqrt(c * c + c);
    return mean * (k + real(1.0)) * pow(maxr(x, real(1e-7)), k);
}

// Lognormal with mean E and variance V: s^2 = ln(1 + V/E^2), mu = ln E - s^2/2.
BNR_FN real remap_value_lognormal(real mean, real variance, real x) {
    real c = minr(variance / (mean * mean), real(BNR_MAX_RELATIVE_VARIANCE));
    real s2 = log(real(1.0) + c);
    real s = sqrt(s2);
    return mean * exp(s * normal_quantile(x) - real(0.5) * s2);
}

// The remapped value for a marginal. The non-negative marginals send a mean <= 0 (only negative
// inputs, or the rounding of M1 minus the emission, give one) to 0 and a zero variance to E.
BNR_FN real remap_value_marginal(real mean, real variance, real x, int marginal) {
    if (marginal == BNR_MARGINAL_UNIFORM) return remap_value(mean, variance, x);
    if (mean <= real(0.0)) return real(0.0);
    if (variance <= real(0.0)) return mean;
    if (marginal == BNR_MARGINAL_POWER) return remap_value_power(mean, variance, x);
    return remap_value_lognormal(mean, variance, x);
}

// ---- The perceptual fallback (Settings::fallback_window, shaders/fallback.comp). ----
// bnr's output O is compared with B, the Monte Carlo input with the same emission added back, by
// Stein's unbiased estimate of the difference of their perceptual errors (the error blurred by a
// Gaussian of BNR_FALLBACK_EYE_SIGMA px, the eye model of the quality metric's pMSE): with A that
// blur, y the input (per-pixel noise variance v) and O ~ F y a linear filter of it,
//   E ||A (O - x)||^2 - E ||A (y - x)||^2 = E ||A (O - y)||^2 - 2 sum_i v_i ((A^T A)_ii - (A^T A F)_ii).
// The first term is measured; the second is the noise the filter takes away where the eye sees it,
// per pixel 2 v_i c(kappa_i), with c from the pixel's kappa (the sum of its squared weights) taken
// as that of a Gaussian kernel (fallback_gain_factor). Both are summed over a window of
// Settings::fallback_window px around each pixel, and the pixel blends from O (the window gains)
// towards B (it loses; fallback_blend).
#define BNR_FALLBACK_EYE_SIGMA 1.0
#define BNR_FALLBACK_EYE_RADIUS 4  // taps of the eye's blur: ceil(4 sigma)
// c(kappa) = (A^T A)_ii - (A^T A K)_ii for an isotropic Gaussian kernel K of variance s^2 per axis
// and the eye's Gaussian of variance e^2: 1/(4 pi e^2) - 1/(2 pi (2 e^2 + s^2)), with
// kappa = 1/(4 pi s^2), down from kappa = 0.45; above it (kernels under half a pixel) c falls
// linearly to 0 at kappa = 1, the identity. Against the discrete sums for Gaussian kernels of
// sigma 0.2-20 px it is within 6.5e-4, 1% of its largest value 1/(4 pi) (tests/test_fallback.cpp).
BNR_FN real fallback_gain_factor(real kappa) {
    const real pi = real(3.14159265358979);
    const real e2 = real(BNR_FALLBACK_EYE_SIGMA) * real(BNR_FALLBACK_EYE_SIGMA);
    const real k0 = real(0.45);
    real k = minr(maxr(kappa, real(1e-6)), real(1.0));
    real kc = minr(k, k0);
    real s2 = real(1.0) / (real(4.0) * pi * kc);
    real c = real(1.0) / (real(4.0) * pi * e2) - real(1.0) / (real(2.0) * pi * (real(2.0) * e2 + s2));
    if (k > k0) c *= (real(1.0) - k) / (real(1.0) - k0);
    return maxr(c, real(0.0));
}
// The eye blur's tap weight at offset t (normalised by fallback_eye_weight_sum).
BNR_FN real fallback_eye_weight(int t) {
    real x = real(t) / real(BNR_FALLBACK_EYE_SIGMA);
    return exp(real(-0.5) * x * x);
}
BNR_FN real fallback_eye_weight_sum() {
    real s = real(0.0);
    for (int t = -BNR_FALLBACK_EYE_RADIUS; t <= BNR_FALLBACK_EYE_RADIUS; ++t) s += fallback_eye_weight(t);
    return s;
}
// The noise a pixel's filtering takes away, as the gain counts it: its estimate's variance v (its
// own sample variance, pooled at N < 2), but at least the squared change the filter made to it,
// (y - f)^2 in luminance. A firefly's realised error is far above what its own samples show (at
// N = 4 one sample of 16x the rest gives a sample variance a seventh of its squared error), and
// where spreading fireflies is what the filter gains, v alone would see mostly the cost of the
// change. Where the change is structure (a bias) rather than noise, the loss term sees it whole
// when it is coherent over the eye's blur, and that outweighs the at most 2/(4 pi) it adds here.
BNR_FN real fallback_noise_variance(real v, real y, real f) {
    real d = y - f;
    return maxr(v, d * d);
}
// Y(O) - Y(B), 0 where it is float rounding (within 1e-6 of their size): an output equal to the
// input up to rounding has no loss, whatever the precision it was computed in.
BNR_FN real fallback_difference(real yo, real yb) {
    real d = yo - yb;
    return abs(d) <= real(1e-6) * (abs(yo) + abs(yb)) ? real(0.0) : d;
}
// How much of bnr's output a pixel keeps, from its window's sums of the estimated loss
// D = ||A (O - B)||^2 - G, of the gain G and of the squared per-pixel gains S = sum g_i^2: 1 where
// the window gains by more than `confidence` standard errors of G (D + confidence sqrt(S) < 0), 0
// where it does not, with a ramp of 5% of G either side so that the choice is continuous (a blend
// of two independent errors would have less variance than either: the output's noise level would
// change in patches). sqrt(S) is G's standard error if each g_i is uncertain by about itself (a
// pixel's own variance from N samples of heavy-tailed radiance, or the squared change the filter
// made to it): small where the gain is spread over the window, the size of G where one glint holds
// it (Settings::fallback_confidence). Without a gain (nothing filtered) any measured difference
// counts as a loss.
#define BNR_FALLBACK_RAMP 0.1
BNR_FN real fallback_blend(real loss_sum, real gain_sum, real gain_square_sum, real confidence) {
    if (!(gain_sum > real(0.0))) return loss_sum > real(0.0) ? real(0.0) : real(1.0);
    real margin = confidence * sqrt(maxr(gain_square_sum, real(0.0)));
    return minr(real(1.0), maxr(real(0.0), real(0.5) - (loss_sum + margin) / (real(BNR_FALLBACK_RAMP) * gain_sum)));
}
// The stages of shaders/fallback.comp, in the order they run.
#define BNR_FALLBACK_BLUR_X 0    // scratch 0 = (A_x (Y(O) - Y(B)), gain density)
#define BNR_FALLBACK_BLUR_Y 1    // scratch 1 = ((A_y .)^2 - gain, gain): the loss density
#define BNR_FALLBACK_WINDOW_X 2  // scratch 0 = window sums along x (one invocation per row)
#define BNR_FALLBACK_WINDOW_Y 7  // scratch 1 = window sums along y (one invocation per column)
#define BNR_FALLBACK_BLEND 3     // colour = B + alpha (O - B); scratch 1 = Y(O)
#define BNR_FALLBACK_SUM_BLOCKS 4  // per BNR_FALLBACK_SUM_BLOCK^2 pixels: (sum Y(O), sum Y(blend)), and
                                   // over the pixels with a finite input (sum Y(input), sum Y(blend))
#define BNR_FALLBACK_SUM 5       // the same sums over 4x4 texels of the previous stage, to one texel
#define BNR_FALLBACK_SCALE 6     // colour *= sum Y(O) / sum Y(blend) (the image keeps its total), then
                                 // by the energy limit (energy_limit_scale)
#define BNR_FALLBACK_RESTART 64  // the window sums' running sum starts afresh every this many pixels
#define BNR_FALLBACK_CANCELLATION 1024.0
#define BNR_FALLBACK_SUM_BLOCK 4
// The blend's scale that gives the image its total luminance back (1 where it is undefined).
BNR_FN real fallback_energy_scale(real sum_output, real sum_blend) {
    if (!(sum_blend > real(0.0)) || !(sum_output > real(0.0))) return real(1.0);
    real s = sum_output / sum_blend;
    return s <= real(1e3) ? s : real(1.0);
}

// ---- The energy limit (Settings::energy_tolerance). ----
// The factor that brings the output's total luminance `total` to within `tolerance` of the Monte
// Carlo input's, `input_total` (both over the pixels whose input is usable): 1 where it is within
// already, where the limit is off (tolerance <= 0) or where either total is not positive (a total
// of signed values, or an empty image, says nothing about a scale).
BNR_FN real energy_limit_scale(real total, real input_total, real tolerance) {
    if (!(tolerance > real(0.0)) || !(total > real(0.0)) || !(input_total > real(0.0))) return real(1.0);
    real lo = input_total * (real(1.0) - tolerance);
    real hi = input_total * (real(1.0) + tolerance);
    real s = total < lo ? lo / total : total > hi ? hi / total : real(1.0);
    return s <= real(1e3) ? s : real(1.0);
}

// The noise match (Settings::noise_match_blocks): the remap's variance follows the noise the input
// really has, not only what its samples' variances say. Over a window of blocks around each pixel,
// the realised residual of the input from the filtered mean, sum (y - f)^2, is compared with what
// the remap's variance expects it to be, sum v c: E (y - f)^2 = v c, c = 1 - (2 w - K), for noise of
// variance v and a filter of self weight w and squared weights K. c is the flat kernel's for the
// pixel's sigma (flat_residual_deficit gives 2 w - K), or 1 - 3 kappa (w ~ 2 kappa) where the
// pixel's tracked kappa says an edge or a stop narrowed its filter and that is less. (The tracked
// kappa itself is not K: the levels count each one's inputs as independent, so on a flat region it
// is 3-25x below K for sigma of 1.2-4 px.) Their ratio scales the remap's variance, so that where a
// few samples' variances under- or overstate the noise (heavy tails at low N, one frame's luck on a
// bright region) the output's noise has the input's realised level. Only pixels with
// c >= BNR_NOISE_MATCH_MIN_FACTOR count (the filter widened them enough for their residual to say
// something), and the ratio is kept within [1/BNR_NOISE_MATCH_MAX_GAIN, BNR_NOISE_MATCH_MAX_GAIN].
#define BNR_NOISE_MATCH_MIN_FACTOR 0.25
#define BNR_NOISE_MATCH_MAX_GAIN 4.0
#define BNR_NOISE_MATCH_REMAP 0    // the remap itself (remap.comp's stages)
#define BNR_NOISE_MATCH_BLOCKS 1   // per BNR_BALANCE_BLOCK^2 block: sum (y - f)^2 and sum v c
#define BNR_NOISE_MATCH_WINDOW 2   // per block: the window's sums, their ratio (the gain)
// 2 w - K of the flat kernel of variance sigma2: exact from the 1D composite of its levels up to
// three (29 taps; 2D w and K are the squares of the 1D ones); with more levels (sigma > 4.58 px) the
// Gaussian's 3 / (4 pi sigma^2), within 10% of it there (c within 0.1%). The identity: 1 (y - f = 0).
BNR_FN real flat_residual_deficit(real sigma2) {
    if (kernel_is_identity(sigma2)) return real(1.0);
    if (levels_for_variance(sigma2) > 3) return real(3.0) / (real(4.0) * real(3.14159265358979) * sigma2);
    real k[29];
    real next[29];
    for (int i = 0; i < 29; ++i) k[i] = real(0.0);
    k[14] = real(1.0);
    for (int level = 0; level < 3; ++level) {
        real4 h = level_taps(sigma2, level);
        if (h.w == real(0.0)) break;
        int s = level_step(level);
        for (int i = 0; i < 29; ++i) {
            real acc = h.x * k[i];
            if (i - s >= 0) acc += h.y * k[i - s];
            if (i + s < 29) acc += h.y * k[i + s];
            if (i - 2 * s >= 0) acc += h.z * k[i - 2 * s];
            if (i + 2 * s < 29) acc += h.z * k[i + 2 * s];
            next[i] = acc;
        }
        for (int i = 0; i < 29; ++i) k[i] = next[i];
    }
    real kappa1 = real(0.0);
    for (int i = 0; i < 29; ++i) kappa1 += k[i] * k[i];
    return real(2.0) * k[14] * k[14] - kappa1 * kappa1;
}
// E (y - f)^2 / v for a pixel of tracked kappa, deficit = flat_residual_deficit(its sigma^2).
BNR_FN real noise_match_residual_factor(real kappa, real deficit) {
    return minr(real(1.0) - deficit, real(1.0) - real(3.0) * kappa);
}
// Whether a pixel's residual counts: its factor is at least BNR_NOISE_MATCH_MIN_FACTOR.
BNR_FN bool noise_match_counts(real kappa, real deficit) {
    return kappa >= real(0.0) && noise_match_residual_factor(kappa, deficit) >= real(BNR_NOISE_MATCH_MIN_FACTOR);
}
BNR_FN real noise_match_gain(real residual_sum, real expected_sum) {
    if (!(expected_sum > real(0.0)) || !(residual_sum >= real(0.0))) return real(1.0);
    real g = residual_sum / expected_sum;
    return minr(real(BNR_NOISE_MATCH_MAX_GAIN), maxr(real(1.0) / real(BNR_NOISE_MATCH_MAX_GAIN), g));
}

#ifdef __cplusplus
}  // namespace bnr::math
#else
#undef real
#undef real2
#undef real3
#undef real4
#endif

#endif
