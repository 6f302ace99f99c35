#pragma once
// What the reconstruction does, as named members with their defaults beside them.
// Settings::validate() throws bnr::Error(InvalidArgument) naming the first bad member.
#include <cstdint>
#include <string_view>

namespace bnr {

// How the three colour channels draw from the blue-noise mask.
enum class ChannelMode {
    Shared,        // one mask value for R, G and B: perfectly correlated, luminance-like noise
    Decorrelated,  // mask channels 0,1,2 (or toroidal offset copies of a 1-channel mask)
    Matched,       // correlated as much as the frame's own noise is, per pixel: r estimated from the
                   // spread of the means in the kernel, the channels' mask values mixed by a Gaussian
                   // copula (bnr_math.h, correlated_mask_value). Keeps the luminance error variance.
};

// How the integrand's variance V_int is estimated from the filtered moments.
enum class VarianceEstimate {
    Pooled,       // sum f M2 - E^2 (the poster's): also counts the signal varying inside the kernel
    WithinPixel,  // N/(N-1) sum f (M2 - M1^2): the pixels' own sample variances, blind to edges that
                  // no G-buffer term sees; pooled at N < 2, where a pixel has no sample variance
};

// The distribution a mask value X (uniform on [0,1]) is sent through by the remap, with the
// target mean E and variance V. Every one is monotone in X, so the mask's rank order (its blue
// spectrum) is kept. docs/method.md "The marginal of the remap" has the measurements.
enum class Marginal {
    Uniform,    // E + (X - 1/2) sqrt(12 V): the poster's; negative wherever E < sqrt(3 V)
    Power,      // never negative: the uniform where it stays >= 0 (V <= E^2/3), else the power law
                // (k+1) E X^k, k = c + sqrt(c^2 + c), c = V/E^2, which continues it (k = 1 at c = 1/3)
    Lognormal,  // never negative: exp(mu + s Phi^-1(X)), s^2 = ln(1 + V/E^2), mu = ln E - s^2/2
};

// What the emission inputs mean (docs/api.md#what-the-emission-inputs-mean). Renderers write
// different things, and a wrong assumption costs quality: bnr takes the emission out before
// filtering as these say, and reports which it assumed.
enum class EmissionSemantics {
    Exact,        // emission = mean of each sample's own directly visible emission e;
                  // emission_second_moment = mean of L^2 - (L - e)^2 (= e^2 + 2 e (L - e)), exactly
    SquaredOnly,  // emission as Exact, emission_second_moment = mean of e^2 only (Mitsuba 3's stock
                  // moment(aov(...)): no cross term). The cross term 2 E[e (L - e)] is approximated by
                  // 2 e (M1 - e), taking e and the rest of the sample independent
    Independent,  // emission = an independent estimate of the visible emission on the same camera
                  // rays (e.g. Mitsuba's volpath at max_depth 1 nested beside the path tracer: it draws
                  // its own free-flight distances), second moment = mean of its squares. bnr subtracts
                  // the converged emission when given (a control variate: the rest keeps the frame's
                  // own noise and nothing of e's), else e with the second moment of L - e for
                  // independent L and e; the non-negative marginal then applies to the whole radiance
};

// Which pixels the firefly test (Settings::firefly_ratio) applies to.
enum class FireflyScope {
    SingleSample,  // pixels with N < 2: with one sample a pixel has no variance of its own, and
                   // nothing else tells a rare path (whose energy belongs to its neighbourhood)
                   // from a sample of a small bright feature no G-buffer term sees (a glint, a
                   // highlight); from N = 2 on the risk estimate decides (docs/method.md "Fireflies")
    Always,        // every pixel (what firefly_ratio > 0 did before 2026-12-24)
};

// How wide each pixel's kernel gets (docs/method.md "Scale selection by risk").
enum class ScaleSelection {
    Fixed,  // every pixel takes the full cascade for its sigma (the poster's and bnr 0.x's behaviour)
    Risk,   // the cascade checks itself: after each level an unbiased (SURE) estimate of the filtered
            // mean's squared bias at every pixel, summed over 5x5 pixels against the pixels' own
            // variance (without the two largest: one outlier cannot hide a bias), decides how much the
            // pixel takes part in the next level; a pixel whose first level would already be biased
            // stays exactly as Monte Carlo rendered it. The gate is symmetric (min of both pixels'),
            // so every level stays doubly stochastic and the image's energy is kept
};

// Edge-stopping terms of the edge-avoiding weight w(p,q). A value of 0 switches a term off.
// Every term is symmetric in p and q, which is what makes the filter conserve energy.
struct EdgeSettings {
    float normal_power = 128.0f;  // w_n = max(0, n_p . n_q)^normal_power
    float depth_sigma = 0.001f;   // without positions: w_z = exp(-(e/depth_sigma)^2), e = relative
                                  // distance from the other pixel's tangent plane fitted on inverse depth
    float plane_sigma = 0.0002f;  // with positions: w_x = exp(-(e/plane_sigma)^2), e = distance along
                                  // the mean normal over the distance from the camera
    float albedo_sigma = 0.1f;    // w_a = exp(-|a_p - a_q|^2 / albedo_sigma^2), when albedo is given
    float color_sigma = 0.0f;     // w_c = exp(-dY^2 / (color_sigma^2 (Var_p + Var_q))): noise-
                                  // normalised luminance term, off by default

    bool operator==(const EdgeSettings&) const = default;
};

struct Settings {
    // Kernel width: sigma = sigma0 / N^sigma_exponent pixels, at the centre pixel's N.
    // Below half a pixel the filter is the identity. Defaults chosen by measurement on Mitsuba
    // renders (docs/results.md, "How sigma shrinks with N"): sigma = 10, 3.8, 1.4, 0.54 px at
    // N = 1, 4, 16, 64; the identity from N = 73 on. The poster's exponent is 1/2.
    float sigma0 = 10.0f;
    float sigma_exponent = 0.7f;
    EdgeSettings edges;
    ChannelMode channel_mode = ChannelMode::Matched;
    VarianceEstimate variance_estimate = VarianceEstimate::WithinPixel;
    // Subtract from the remap variance the residual noise that the filtered mean already carries
    // (METHOD.md "honest variance"), so the output's error variance matches the MC error's.
    bool residual_variance_correction = true;
    // With it and scale selection by risk: leave out of the remap variance the filtered mean's
    // estimated squared bias too (Stein's estimate over the risk window, the ratio that gated the
    // levels), so the output's expected squared error is the input's rather than the input's plus
    // the bias (docs/method.md "The bias correction"). Off by default: on the suite it lowers the MSE
    // a little and raises the whitened LF about as much (docs/results.md "The bias correction").
    bool residual_bias_correction = false;
    // Toroidal offset of the mask in texels (change it per frame for animation; keep it fixed for
    // progressive rendering of a still frame).
    std::int32_t mask_offset_x = 0;
    std::int32_t mask_offset_y = 0;
    // The remap's marginal. With Power or Lognormal a mean E <= 0 gives 0 and V = 0 gives E.
    Marginal marginal = Marginal::Power;
    // > 0: fireflies stay where they are. A pixel whose (non-emitted) luminance exceeds
    // firefly_ratio times that of at least 4 of its 8 neighbours (i.e. of their lower median) keeps
    // its own value, gives nothing to its neighbours and takes nothing from them (which keeps the
    // filter doubly stochastic), and gets no remap noise: it is left exactly as Monte Carlo rendered
    // it instead of being spread into a blotch of loud remap noise. 0: off (the poster). Applied to
    // the pixels firefly_scope says: by default only those with a single sample, where spreading a
    // glint's sample measured worse than leaving it (docs/method.md "Fireflies").
    float firefly_ratio = 32.0f;
    FireflyScope firefly_scope = FireflyScope::SingleSample;
    // With both emission inputs (the frame's emission and a converged one), > 0: the converged
    // emission added back keeps the frame's own emission energy. The difference e_frame - e_conv,
    // summed per block of 4x4 pixels, is shared among the converged emission within
    // 8 (2^levels - 1) px (a cascade of that many B3 levels on the block grid: 56 px at 3), in
    // proportion to it (bnr_math.h, balanced_emission), so the image's total is the Monte Carlo
    // input's. 0 (the default): the converged emission is added back as it is. Energy is judged
    // against the converged image, and matching the noisy input's total re-adds the input's emission
    // noise as a shift of whole lights (docs/results.md, "Energy against the reference"); in [0, 12].
    std::int32_t emission_balance_levels = 0;
    // With a non-negative marginal (Power, Lognormal), > 0: the remap noise sums to zero over every
    // neighbourhood, so the image keeps its filtered energy. A heavy-tailed marginal puts a pixel's
    // variance into a few large values, and over a frame the realised noise then sums to up to 1%
    // of the image (measured at N = 1, docs/results.md "Energy against the reference"). Each 4x4
    // block's noise sum is taken off the remapped values within 8 (2^levels - 1) px in proportion to
    // them (the emission balance's cascade, bnr_math.h balanced_emission), so nothing turns
    // negative. 0: off. In [0, 12].
    std::int32_t noise_balance_levels = 3;
    // What the emission inputs mean; the CLI picks it from the EXR layout (Mitsuba 3's moment(aov)
    // layout: SquaredOnly) unless told otherwise.
    EmissionSemantics emission_semantics = EmissionSemantics::Exact;
    // Per-pixel scale selection, and the squared bias (in units of the pixel's own MC variance, over
    // 5x5 pixels) at which a pixel stops widening: from risk_tolerance on it takes part less, at
    // twice it not at all. In (0, 100].
    ScaleSelection scale_selection = ScaleSelection::Risk;
    float risk_tolerance = 1.0f;
    // The perceptual fallback: over a window of this many pixels (odd) around each pixel, Stein's
    // unbiased estimate compares the perceptual error (the error blurred as the eye does, 1 px) of
    // bnr's output with that of the Monte Carlo input as rendered (with the same emission added
    // back), and the pixel goes from bnr's output (the window gains) to the input (it loses), with
    // a narrow ramp between; the image's total luminance is then scaled back to the output's (with
    // a non-negative marginal). So bnr does not make a region look worse than plain Monte Carlo by
    // its own estimate (docs/method.md "The perceptual fallback"). Not with Inputs::host_mean.
    // 0: off (the poster); else odd, in [3, 255].
    std::int32_t fallback_window = 33;
    // How sure the fallback must be that a window gains before it keeps bnr's output there: the
    // estimated gain must exceed the estimated loss by this many standard errors of the gain,
    // taken as sqrt(sum g_i^2) over the window's per-pixel gains g_i (each pixel's own variance is
    // a noisy estimate, about as uncertain as itself). Where a few glints or fireflies hold the
    // window's gain its estimate rests on those few and is often far too optimistic; where the
    // gain is spread over the window the margin is small (docs/method.md "The perceptual fallback").
    // 1 makes a sun's glints no worse than MC but also sends lone fireflies that bnr spread well
    // back to the input; 0.25 keeps those (docs/results.md "The fallback's margin").
    // 0: the estimate as it is (the behaviour before); else in (0, 10].
    float fallback_confidence = 0.25f;
    // The energy limit: the output's mean luminance stays within this fraction of the Monte Carlo
    // input's (the mean as given, its own emission included, over the pixels where bnr can use it);
    // where it would differ by more, the whole image is scaled to that bound. Energy is judged
    // against the converged image, which bnr does not have: what it can promise is relative to
    // the input, |mean Y(output) - mean Y(truth)| <= |mean Y(input) - mean Y(truth)| + tolerance
    // mean Y(input), whatever the truth. Needed where the converged emission replaces the
    // frame's: the rest of each sample is then kept with its own error, which at N = 1 can be
    // percents of a frame's energy when it is anti-correlated with the emission (a light seen
    // through fog). The default keeps the project's bar of 0.3% of the reference's mean
    // (docs/results.md, "Energy against the reference"). Not with Inputs::host_mean.
    // 0: off (the poster); else in (0, 1].
    float energy_tolerance = 0.0025f;
    // The local variance: where the kernel's variance estimate and the same estimate over the
    // pixel's own 5x5 window (B3 weights, no edge terms) differ by more than this factor, either
    // way, the remap takes the window's (fully from the factor's square on, blended geometrically
    // between). The kernel's estimate averages over everything the kernel reaches, so one outlier
    // (a firefly, a glint) would otherwise raise the remap's noise over the whole footprint: its
    // error moved onto flat neighbours that had little of it. The window's sees it only within
    // 2 px of itself, and there in full; both have the same total over the image. Where the noise
    // is stationary they agree: the window's (about 13 effective samples) is below a quarter of
    // the true variance in 0.2% of the pixels for Gaussian noise at N = 1 and practically never at
    // N = 4, so 4 is the suggested value (docs/method.md "The local variance"). Off by default:
    // it gains at N = 1 but lost on the suite's held-out half at N >= 4 (docs/results.md).
    // 0: off (the default and the poster); else in (1, 1e6].
    float local_variance_ratio = 0.0f;
    // The noise match: the remap's variance follows the noise the input really has. Over a window
    // of this many 4x4-pixel blocks (odd; 5: 20 px) around each pixel, the input's realised
    // residual from the filtered mean, sum (y - f)^2, is compared per channel with what the
    // remap's variance expects of it, sum v c, c = min(1 - 2 w + K, 1 - 3 kappa) (w, K: the flat
    // kernel's self weight and squared weights at the pixel's sigma; kappa the pixel's own, where an
    // edge or a stop narrowed its filter; bnr_math.h), over the pixels with c >= 1/4, and their ratio (within [1/4, 4], blended bilinearly between blocks) scales
    // the remap's variance. A few samples' variances say little of the noise where its
    // distribution is heavy-tailed (at N = 1 the pooled estimate counts a firefly's neighbourhood
    // far below the firefly) or where one frame's luck is large against a small region (a bright
    // light's interior): the residual measures what the frame has. Not with Inputs::host_mean
    // (its mean is not the filter's). docs/method.md "The noise match". Chosen on the suite's tuning
    // half: 3, 5 and 9 blocks give the same pMSE means within 0.002 (docs/results.md).
    // 0: off (the poster); else odd, in [1, 63].
    std::int32_t noise_match_blocks = 5;

    // The poster's method as stated: sigma0 = 64, G-buffer terms only, pooled variance without the
    // residual correction, one shared mask value, the uniform marginal, no firefly isolation, and
    // (it has no emission inputs) the converged emission added back as it is; the fixed scale, no
    // fallback, no energy limit, no local variance, no noise match.
    static Settings poster();

    void validate() const;

    // Every field compared (a host that reconstructs only when something changed uses this, so a
    // field added later is never left out).
    bool operator==(const Settings&) const = default;
};

// The lower-case names the command-line tools and the viewer use for these enums ("shared",
// "decorrelated", "matched"; "pooled", "within"; "uniform", "power", "lognormal"), and their
// inverse: parse_name returns false, leaving `out` alone, for any other name.
const char* name_of(ChannelMode mode);
const char* name_of(VarianceEstimate estimate);
const char* name_of(Marginal marginal);
const char* name_of(EmissionSemantics semantics);  // "exact", "squared", "independent"
const char* name_of(ScaleSelection selection);     // "fixed", "risk"
const char* name_of(FireflyScope scope);           // "single-sample", "always"
bool parse_name(std::string_view name, FireflyScope& out);
bool parse_name(std::string_view name, EmissionSemantics& out);
bool parse_name(std::string_view name, ScaleSelection& out);
bool parse_name(std::string_view name, ChannelMode& out);
bool parse_name(std::string_view name, VarianceEstimate& out);
bool parse_name(std::string_view name, Marginal& out);

}  // namespace bnr
