#include "bnr/reference.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "bnr/error.hpp"
#include "bnr/pass_plan.hpp"
#include "bnr_math.h"
#include "emission_inputs.hpp"

namespace bnr::reference {

using namespace bnr::math;

namespace {

// The frame as images the reference owns (it reads pixels through ImageF): HostFrame's views
// copied once, normal and depth joined where they come apart. The pointers are null for absent
// images, as HostFrame's views are.
struct RefFrame {
    RefFrame() = default;
    RefFrame(const RefFrame&) = delete;  // the pointers point into images
    RefFrame& operator=(const RefFrame&) = delete;
    ImageF images[10];
    const ImageF* mean = nullptr;
    const ImageF* second_moment = nullptr;
    const ImageF* normal_depth = nullptr;
    const ImageF* albedo = nullptr;
    const ImageF* spp_image = nullptr;
    const ImageF* position = nullptr;
    const ImageF* emission = nullptr;
    const ImageF* emission_second_moment = nullptr;
    const ImageF* converged_emission = nullptr;
    const ImageF* host_mean = nullptr;
    float spp = 0.0f;
};

ImageF copy_of(const ImageView& v) {
    ImageF im(v.width, v.height, v.channels);
    const std::size_t row = static_cast<std::size_t>(v.width) * v.channels;
    for (int y = 0; y < v.height; ++y)
        std::copy(v.row(y), v.row(y) + row, im.data.begin() + static_cast<std::ptrdiff_t>(row * y));
    return im;
}

void own(const HostFrame& f, RefFrame& r) {
    r.spp = f.spp;
    int next = 0;
    auto take = [&](const ImageView& v) -> const ImageF* {
        if (!v) return nullptr;
        r.images[next] = copy_of(v);
        return &r.images[next++];
    };
    r.mean = take(f.mean);
    r.second_moment = take(f.second_moment);
    if (f.normal_depth || !(f.normal || f.depth)) {
        if (f.normal || f.depth) throw Error(ErrorCode::InvalidInput, "HostFrame: give normal_depth, or normal and depth, not both");
        r.normal_depth = take(f.normal_depth);
    } else {
        if (!f.normal || !f.depth || f.depth.channels != 1 || f.normal.channels < 3 || f.normal.width != f.depth.width ||
            f.normal.height != f.depth.height)
            throw Error(ErrorCode::InvalidInput, "HostFrame: normal (3 or 4 channels) and depth (1) must both be given, of one size");
        ImageF& nd = r.images[next] = ImageF(f.normal.width, f.normal.height, 4);
        for (int y = 0; y < nd.height; ++y)
            for (int x = 0; x < nd.width; ++x) {
                for (int c = 0; c < 3; ++c) nd.at(x, y, c) = f.normal.at(x, y, c);
                nd.at(x, y, 3) = f.depth.at(x, y, 0);
            }
        r.normal_depth = &r.images[next++];
    }
    r.albedo = take(f.albedo);
    r.spp_image = take(f.spp_image);
    r.position = take(f.position);
    r.emission = take(f.emission);
    r.emission_second_moment = take(f.emission_second_moment);
    r.converged_emission = take(f.converged_emission);
    r.host_mean = take(f.host_mean);
}

constexpr double kStateValid = 1.0;
constexpr double kStateFilled = 0.25;
constexpr double kStateHole = 0.0;
constexpr double kStateIsolated = 0.75;

// One image plane of 4 doubles per pixel.
struct Plane {
    int w = 0, h = 0;
    std::vector<real4> v;
    Plane(int w_, int h_) : w(w_), h(h_), v(static_cast<std::size_t>(w_) * h_, real4(0.0)) {}
    real4& at(int x, int y) { return v[static_cast<std::size_t>(y) * w + x]; }
    const real4& at(int x, int y) const { return v[static_cast<std::size_t>(y) * w + x]; }
};

struct Params {
    int width, height;
    double spp, spp_lower_bound;
    bool use_spp_image, use_albedo, use_position;
    Settings s;
    int emission_inputs = 0;
};

bool finite3(real3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
bool inside(const Params& p, int x, int y) { return x >= 0 && y >= 0 && x < p.width && y < p.height; }

real4 load(const ImageF& img, int x, int y) {
    real4 r(0.0, 0.0, 0.0, 1.0);
    for (int c = 0; c < std::min(img.channels, 4); ++c) r[c] = img.at(x, y, c);
    return r;
}

struct Level {
    Plane a, b, c;  // a = (mean, kappa), b = (m2, state), c = squared_means_entry
};

// Scale selection by risk: origin = (Y of the pixel's own rest mean, its own variance or -1),
// risk = per pixel after a level (squared bias estimate, variance, self weight, counted),
// allowance = (gate for the next level, levels taken, last ratio, the bias ratio beta); and the perceptual
// fallback's base (prepare.comp, remap.comp).
struct RiskPlanes {
    Plane origin, risk, allowance, fallback_base;
};

int semantics_code(EmissionSemantics s) {
    return s == EmissionSemantics::Exact ? BNR_EMISSION_EXACT : s == EmissionSemantics::SquaredOnly ? BNR_EMISSION_SQUARED
                                                                                                    : BNR_EMISSION_INDEPENDENT;
}

double inverse_depth(const ImageF& nd, int x, int y) {
    real4 v = load(nd, x, y);
    real3 n(v.x, v.y, v.z);
    if (!usable3(n) || !usable_value(v.w) || v.w <= 0.0 || dot(n, n) < 1e-12) return 0.0;
    return 1.0 / v.w;
}

double gradient_1d(const Params& p, const ImageF& nd, double u, int x, int y, int ax, int ay) {
    bool has_m = inside(p, x - ax, y - ay);
    bool has_p = inside(p, x + ax, y + ay);
    double um = has_m ? inverse_depth(nd, x - ax, y - ay) : 0.0;
    double up = has_p ? inverse_depth(nd, x + ax, y + ay) : 0.0;
    has_m = has_m && um > 0.0;
    has_p = has_p && up > 0.0;
    double back = u - um, fwd = up - u;
    if (has_m && has_p) return std::abs(back) < std::abs(fwd) ? back : fwd;
    if (has_m) return back;
    if (has_p) return fwd;
    return 0.0;
}

// What is taken out of M1 at (x, y) before filtering (prepare.comp, subtracted_at).
real3 subtracted_at(const Params& p, const RefFrame& f, int x, int y) {
    const bool converged = (p.emission_inputs & kEmissionConverged) != 0;
    return subtracted_emission(real3(load(*f.emission, x, y)), converged ? real3(load(*f.converged_emission, x, y)) : real3(0.0),
                               semantics_code(p.s.emission_semantics), converged);
}

// Luminance of the non-emitted mean at (x, y), 0 where it is not finite (prepare.comp).
double filtered_luminance(const Params& p, const RefFrame& f, int x, int y) {
    real3 m1(load(*f.mean, x, y));
    if (p.emission_inputs & kEmissionOfFrame) m1 = non_emitted_mean(m1, subtracted_at(p, f, x, y));
    return usable3(m1) ? luminance(m1) : 0.0;
}

bool is_firefly(const Params& p, const RefFrame& f, int x, int y, double yq) {
    if (!(yq > 0.0)) return false;
    int darker = 0;
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
            if (dx == 0 && dy == 0) continue;
            const int px = std::clamp(x + dx, 0, p.width - 1), py = std::clamp(y + dy, 0, p.height - 1);
            if (firefly_darker_neighbour(yq, filtered_luminance(p, f, px, py), static_cast<double>(p.s.firefly_ratio))) ++darker;
        }
    return darker >= BNR_FIREFLY_DARKER_NEIGHBOURS;
}

// Mirrors shaders/prepare.comp.
void prepare(const Params& p, const RefFrame& f, Level& out, Plane& guide, Plane& aux, Plane& position_guide, RiskPlanes& risk) {
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x) {
            real4 m1v = load(*f.mean, x, y), m2v = load(*f.second_moment, x, y);
            real3 m1(m1v), m2(m2v);
            double n = p.use_spp_image ? static_cast<double>(f.spp_image->at(x, y, 0)) : p.spp;
            bool valid = usable3(m1) && usable3(m2) && usable_value(n) && n > 0.0;
            if (p.emission_inputs & kEmissionOfFrame) {
                real3 e(load(*f.emission, x, y)), e2(load(*f.emission_second_moment, x, y));
                const real3 sub = subtracted_at(p, f, x, y);
                const bool converged_subtracted = p.s.emission_semantics == EmissionSemantics::Independent &&
                                                  (p.emission_inputs & kEmissionConverged) != 0;
                valid = valid && usable3(e) && usable3(e2) && usable3(sub);
                m2 = rest_second_moment(m1, m2, e, e2, sub, semantics_code(p.s.emission_semantics), converged_subtracted);
                m1 = non_emitted_mean(m1, sub);
            }
            risk.fallback_base.at(x, y) = valid ? real4(m1, own_estimate_variance(m1, m2, n)) : real4(0.0, 0.0, 0.0, -2.0);
            if (!valid) {
                m1 = real3(0.0);
                m2 = real3(0.0);
                n = std::max(p.spp_lower_bound, p.use_spp_image ? 1.0 : p.spp);
            }
            double n_kernel = p.use_spp_image ? std::max(n, p.spp_lower_bound) : n;
            real4 nd = load(*f.normal_depth, x, y);
            double u = inverse_depth(*f.normal_depth, x, y);
            real3 normal = u > 0.0 ? glm::normalize(real3(nd)) : real3(0.0);
            real2 grad(0.0);
            if (u > 0.0) grad = real2(gradient_1d(p, *f.normal_depth, u, x, y, 1, 0), gradient_1d(p, *f.normal_depth, u, x, y, 0, 1));
            out.a.at(x, y) = real4(m1, 1.0);
            double state = valid ? kStateValid : kStateHole;
            const bool firefly_test = p.s.firefly_ratio > 0.0f && (p.s.firefly_scope == FireflyScope::Always || n < 2.0);
            if (valid && firefly_test && is_firefly(p, f, x, y, luminance(m1))) state = kStateIsolated;
            out.b.at(x, y) = real4(m2, state);
            out.c.at(x, y) = squared_means_entry(m1);
            guide.at(x, y) = real4(normal, u);
            aux.at(x, y) = real4(grad.x, grad.y, kernel_variance(n_kernel, p.s.sigma0, p.s.sigma_exponent), n);
            risk.origin.at(x, y) = real4(luminance(m1), valid ? own_estimate_variance(m1, m2, n) : 0.0, 0.0, 0.0);
            risk.allowance.at(x, y) = real4(1.0, 0.0, 0.0, 0.0);
            if (p.use_position) {
                real3 xw(load(*f.position, x, y));
                if (!usable3(xw)) {
                    xw = real3(0.0);
                    guide.at(x, y) = real4(0.0);
                }
                position_guide.at(x, y) = real4(xw, 0.0);
            }
        }
}

double luminance_variance(const real4& a, const real4& b, double n) {
    return luminance(glm::max(real3(b) - real3(a) * real3(a), real3(0.0))) / std::max(n, 1.0);
}

// The level's result for (x, y), and with scale selection by risk its risk entry (atrous.comp, store);
// var_f: the variance of the filtered value from its taps' own (< 0: not known).
void store(const Params& p, int level, bool trial, int x, int y, Level& dst, real4 a, real4 b, real4 c, double fc, double n,
           RiskPlanes& risk, double var_f = -1.0) {
    dst.a.at(x, y) = a;
    dst.b.at(x, y) = b;
    dst.c.at(x, y) = c;
    if (p.s.scale_selection != ScaleSelection::Risk) return;
    const real4 origin = risk.origin.at(x, y);
    const double w_before = level == 0 ? 1.0 : risk.risk.at(x, y).w;  // the levels before this one
    const double w_self = fc * w_before;
    double v = origin.y >= 0.0 ? origin.y
                               : luminance_variance_correlated(glm::max(real3(b) - real3(a) * real3(a), real3(0.0))) / std::max(n, 1.0);
    v = risk_pixel_variance(v, origin.x);
    const bool counted = b.w == kStateValid;
    const double d = luminance(real3(a)) - origin.x;
    if (!(origin.y >= 0.0)) var_f = -1.0;  // N < 2: v is the pooled variance, already the kernel's
    risk.risk.at(x, y) = real4(risk_squared_deviation(d, var_f, a.w, v), counted ? v : -1.0, risk_variance_factor(a.w, w_self),
                               trial ? w_before : w_self);
}

// Mirrors shaders/atrous.comp; `trial`: the trial run of the level (FLAG_TRIAL).
void atrous_level(const Params& p, const RefFrame& f, int level, bool trial, const Level& src, Level& dst, const Plane& guide,
                  const Plane& aux, const Plane& position_guide, RiskPlanes& risk) {
    const int step = level_step(level);
    const EdgeSettings& e = p.s.edges;
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x) {
            real4 aq = src.a.at(x, y), bq = src.b.at(x, y), auxq = aux.at(x, y);
            bool hole = bq.w < 0.5;
            const bool gated = p.s.scale_selection == ScaleSelection::Risk;
            const double allow_q = gated && !hole ? risk.allowance.at(x, y).x : 1.0;
            if (bq.w == kStateIsolated || allow_q <= 0.0) {  // a firefly, or a pixel that stopped: keeps its value
                store(p, level, trial, x, y, dst, aq, bq, src.c.at(x, y), 1.0, auxq.w, risk);
                continue;
            }
            real4 taps = level_taps(auxq.z, level);
            if (taps.w == 0.0) {
                if (!hole || bq.w > 0.0) {
                    store(p, level, trial, x, y, dst, aq, bq, src.c.at(x, y), 1.0, auxq.w, risk);
                    continue;
                }
                taps = real4(0.375, 0.25, 0.0625, 1.0);
            }
            const double h[3] = {taps.x, taps.y, taps.z};
            real4 gq = guide.at(x, y);
            real3 xq = p.use_position ? real3(position_guide.at(x, y)) : real3(0.0);
            real3 albq = p.use_albedo ? real3(load(*f.albedo, x, y)) : real3(0.0);
            double yq = luminance(real3(aq));
            double vq = e.color_sigma > 0.0f ? luminance_variance(aq, bq, auxq.w) : 0.0;
            real3 sum_mean(0.0), sum_m2(0.0);
            real4 sum_c(0.0);
            double sum_w = 0.0, sum_kappa = 0.0;
            // The trial run's Var(f) from its taps' own variances, where the GPU has them: it filters
            // the squared means only where something reads them (reconstructor.cpp).
            const bool squared_means =
                p.s.variance_estimate == VarianceEstimate::WithinPixel || p.s.channel_mode == ChannelMode::Matched;
            const bool tap_variances = trial && gated && squared_means && auxq.w >= 2.0;
            double sum_var = 0.0;
            for (int dy = -2; dy <= 2; ++dy)
                for (int dx = -2; dx <= 2; ++dx) {
                    if (dx == 0 && dy == 0) continue;
                    int px = x + dx * step, py = y + dy * step;
                    if (!inside(p, px, py)) continue;
                    real4 bp = src.b.at(px, py);
                    if (bp.w != kStateValid) continue;  // holes, filled holes and fireflies give nothing
                    const double gate = gated && !hole ? std::min(allow_q, risk.allowance.at(px, py).x) : 1.0;
                    if (gate <= 0.0) continue;
                    real4 ap = src.a.at(px, py), gp = guide.at(px, py), auxp = aux.at(px, py);
                    real2 d(dx * step, dy * step);
                    double w = p.use_position
                                   ? geometry_weight_position(real3(gq), gq.w, xq, real3(gp), gp.w, real3(position_guide.at(px, py)),
                                                              e.normal_power, e.plane_sigma)
                                   : geometry_weight(real3(gq), gq.w, real2(auxq), real3(gp), gp.w, real2(auxp), d, e.normal_power,
                                                     e.depth_sigma);
                    if (p.use_albedo) w *= albedo_weight(albq, real3(load(*f.albedo, px, py)), e.albedo_sigma);
                    if (e.color_sigma > 0.0f)
                        w *= color_weight(yq, luminance(real3(ap)), vq, luminance_variance(ap, bp, auxp.w), e.color_sigma);
                    double fw = h[std::abs(dx)] * h[std::abs(dy)] * w * gate;
                    sum_mean += fw * real3(ap);
                    sum_m2 += fw * real3(bp);
                    sum_c += fw * src.c.at(px, py);
                    if (tap_variances) sum_var += fw * fw * tap_variance_term(ap.w, real3(bp), real3(src.c.at(px, py)));
                    sum_w += fw;
                    sum_kappa += fw * fw * ap.w;
                }
            if (!hole) {
                double fc = 1.0 - sum_w;
                const double var_f =
                    tap_variances ? (sum_var + fc * fc * tap_variance_term(aq.w, real3(bq), real3(src.c.at(x, y)))) / (auxq.w - 1.0) : -1.0;
                store(p, level, trial, x, y, dst, real4(fc * real3(aq) + sum_mean, fc * fc * aq.w + sum_kappa),
                      real4(fc * real3(bq) + sum_m2, kStateValid), fc * src.c.at(x, y) + sum_c, fc, auxq.w, risk, var_f);
            } else if (sum_w >= BNR_HOLE_FILL_MIN_WEIGHT) {
                store(p, level, trial, x, y, dst, real4(sum_mean / sum_w, sum_kappa / (sum_w * sum_w)),
                      real4(sum_m2 / sum_w, kStateFilled), sum_c / sum_w, 1.0, auxq.w, risk);
            } else {
                store(p, level, trial, x, y, dst, aq, bq, src.c.at(x, y), 1.0, auxq.w, risk);
            }
        }
}

// Mirrors shaders/risk.comp: the allowances of a level from the risk entries of its trial run.
void risk_pass(const Params& p, int level, const Plane& aux, RiskPlanes& risk) {
    const double tolerance = p.s.risk_tolerance;  // as a float, like the push constant
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x) {
            // The window's typical variance: the mean without the BNR_RISK_TRIMMED (2) largest.
            double sum_v = 0.0, top1 = 0.0, top2 = 0.0;
            int count = 0, at1 = -1, at2 = -1;  // window offsets of the two largest
            for (int dy = -BNR_RISK_RADIUS; dy <= BNR_RISK_RADIUS; ++dy)
                for (int dx = -BNR_RISK_RADIUS; dx <= BNR_RISK_RADIUS; ++dx) {
                    const int px = x + dx, py = y + dy;
                    if (!inside(p, px, py)) continue;
                    const double v = risk.risk.at(px, py).y;
                    if (v < 0.0) continue;
                    sum_v += v;
                    count += 1;
                    const int at = py * p.width + px;
                    if (v > top1) {
                        top2 = top1;
                        at2 = at1;
                        top1 = v;
                        at1 = at;
                    } else if (v > top2) {
                        top2 = v;
                        at2 = at;
                    }
                }
            const double typical = count > BNR_RISK_TRIMMED ? (sum_v - top1 - top2) / (count - BNR_RISK_TRIMMED) : 0.0;
            double sum_b = 0.0, sum_wv = 0.0, sum_e2 = 0.0;
            for (int dy = -BNR_RISK_RADIUS; dy <= BNR_RISK_RADIUS; ++dy)
                for (int dx = -BNR_RISK_RADIUS; dx <= BNR_RISK_RADIUS; ++dx) {
                    const int px = x + dx, py = y + dy;
                    if (!inside(p, px, py)) continue;
                    const real4 r = risk.risk.at(px, py);
                    const int at = py * p.width + px;
                    if (r.y < 0.0 || (count > BNR_RISK_TRIMMED && (at == at1 || at == at2))) continue;
                    const double v = risk_variance(r.y, typical);
                    const double entry = r.x - r.z * v;
                    sum_b += entry;
                    sum_e2 += entry * entry;
                    sum_wv += v;
                }
            const double gate = risk_gate(sum_b, sum_wv, tolerance);
            const double ratio = sum_wv > 0.0 ? sum_b / sum_wv : 0.0;
            const real4 a = risk.allowance.at(x, y);
            const double allow = a.x * gate;
            const double active = level_is_active(aux.at(x, y).z, level) ? 1.0 : 0.0;
            const double taken = allow * active;
            risk.allowance.at(x, y) = real4(allow, a.y + taken, ratio, applied_bias_ratio(a.w, clear_bias_ratio(sum_b, sum_e2, sum_wv), taken));
        }
}

// One symmetric B3 level without edge weights at `step` on the block grid (the centre keeps the
// weight of taps outside the grid), on rgb; alpha is kept. Mirrors shaders/emission_balance.comp.
void balance_spread(int step, const Plane& src, Plane& dst) {
    const double h[3] = {0.375, 0.25, 0.0625};
    for (int y = 0; y < src.h; ++y)
        for (int x = 0; x < src.w; ++x) {
            real3 sum(0.0);
            double sum_w = 0.0;
            for (int dy = -2; dy <= 2; ++dy)
                for (int dx = -2; dx <= 2; ++dx) {
                    if (dx == 0 && dy == 0) continue;
                    int px = x + dx * step, py = y + dy * step;
                    if (px < 0 || py < 0 || px >= src.w || py >= src.h) continue;
                    double fw = h[std::abs(dx)] * h[std::abs(dy)];
                    sum += fw * real3(src.at(px, py));
                    sum_w += fw;
                }
            dst.at(x, y) = real4((1.0 - sum_w) * real3(src.at(x, y)) + sum, src.at(x, y).w);
        }
}

// The per-block gains (K Q, in-place bits) of the balance of `base` towards `frame` over `levels`
// levels (bnr_math.h, balanced_emission): the remap reads them for the emission balance (base: the
// converged emission, frame: the frame's), the noise balance applies them to the remap's values.
// Mirrors the stages of shaders/emission_balance.comp.
template <class Base, class Frame>
Plane balance_gains(const Params& p, int levels, const Base& base, const Frame& frame_at) {
    const int block = BNR_BALANCE_BLOCK;
    const int gw = (p.width + block - 1) / block, gh = (p.height + block - 1) / block;
    Plane converged_sum(gw, gh), d_sum(gw, gh), a(gw, gh), b(gw, gh);
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x) {
            real3 conv = base(x, y), frame = frame_at(x, y);
            if (!usable3(conv)) continue;  // adds nothing; the remap makes the pixel a hole
            converged_sum.at(x / block, y / block) += real4(conv, 0.0);
            if (usable3(frame)) d_sum.at(x / block, y / block) += real4(frame - conv, 0.0);
        }
    a = converged_sum;
    for (int i = 0; i < levels; ++i) {  // D = K^T P e_conv
        balance_spread(1 << (levels - 1 - i), a, b);
        std::swap(a, b);
    }
    for (int y = 0; y < gh; ++y)
        for (int x = 0; x < gw; ++x) {
            real3 d(d_sum.at(x, y)), spread(a.at(x, y)), ratio(0.0);
            int in_place = 0;
            for (int c = 0; c < 3; ++c) {
                if (balance_keeps_in_place(d[c], spread[c]))
                    in_place |= 1 << c;
                else
                    ratio[c] = d[c] / spread[c];
            }
            b.at(x, y) = real4(ratio, in_place);
        }
    std::swap(a, b);
    for (int i = 0; i < levels; ++i) {  // K Q
        balance_spread(1 << i, a, b);
        std::swap(a, b);
    }
    return a;
}

double mask_at(const Mask& m, const Settings& s, int x, int y, int c) {
    int mx = ((x + s.mask_offset_x) % m.width() + m.width()) % m.width();
    int my = ((y + s.mask_offset_y) % m.height() + m.height()) % m.height();
    return m.at(mx, my, c);
}

// Mirrors mask_copy and mask_for_channel of shaders/remap.comp.
double mask_copy(const Mask& m, const Settings& s, int x, int y, int i) {
    if (i < m.channels()) return mask_at(m, s, x, y, i);
    const int ox[4] = {0, m.width() / 2, m.width() / 2, 0};
    const int oy[4] = {0, m.height() / 2, 0, m.height() / 2};
    return mask_at(m, s, x + ox[i], y + oy[i], 0);
}

double mask_for_channel(const Mask& m, const Settings& s, int x, int y, int c, double r) {
    if (s.channel_mode == ChannelMode::Shared) return mask_copy(m, s, x, y, 0);
    if (s.channel_mode == ChannelMode::Decorrelated) return mask_copy(m, s, x, y, c);
    return correlated_mask_value(mask_copy(m, s, x, y, 3), mask_copy(m, s, x, y, c), r,
                                 static_cast<double>(m.width()) * m.height());
}

// Mirrors shaders/local_variance.comp: per pixel the integrand variance over its 5x5 window (B3
// weights, no edge terms) from prepare's level, holes and isolated fireflies left out; -1 without
// a usable tap.
Plane local_variance(const Params& p, const Level& prepared, const Plane& aux) {
    Plane out(p.width, p.height);
    const bool within = p.s.variance_estimate == VarianceEstimate::WithinPixel;
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x) {
            real3 s1(0.0), s2(0.0), sq(0.0);
            double weight = 0.0;
            for (int dy = -2; dy <= 2; ++dy)
                for (int dx = -2; dx <= 2; ++dx) {
                    const int px = x + dx, py = y + dy;
                    if (!inside(p, px, py)) continue;
                    const real4 b = prepared.b.at(px, py);
                    if (b.w != kStateValid) continue;
                    const real3 m1(prepared.a.at(px, py));
                    // The weights as the GPU has them (float).
                    const double h = static_cast<float>(local_variance_weight(dx) * local_variance_weight(dy));
                    s1 += h * m1;
                    s2 += h * real3(b);
                    sq += h * m1 * m1;
                    weight += h;
                }
            if (!(weight > 0.0)) {
                out.at(x, y) = real4(-1.0);
                continue;
            }
            s1 /= weight;
            s2 /= weight;
            sq /= weight;
            const double n = aux.at(x, y).w;
            for (int c = 0; c < 3; ++c) out.at(x, y)[c] = integrand_variance(s2[c], sq[c], s1[c], n, within);
            out.at(x, y).w = 0.0;
        }
    return out;
}

// Mirrors remap.comp's noise match stages: per block of BNR_BALANCE_BLOCK^2 pixels the sums of the
// realised residual (y - f)^2 and of its expected value, then per block the ratio of the sums over
// the (2 R + 1)^2 blocks around it (inside the grid). `local`: as in remap().
Plane noise_match_gains(const Params& p, const Level& src, const Plane& aux, const Plane* local, const Plane& base_in, int radius) {
    const int gw = (p.width + BNR_BALANCE_BLOCK - 1) / BNR_BALANCE_BLOCK, gh = (p.height + BNR_BALANCE_BLOCK - 1) / BNR_BALANCE_BLOCK;
    const bool within = p.s.variance_estimate == VarianceEstimate::WithinPixel;
    Plane residual(gw, gh), expected(gw, gh), gains(gw, gh);
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x) {
            const real4 a = src.a.at(x, y), b = src.b.at(x, y), sq = src.c.at(x, y), base = base_in.at(x, y);
            const double deficit = flat_residual_deficit(
                aux.at((x / BNR_BALANCE_BLOCK) * BNR_BALANCE_BLOCK, (y / BNR_BALANCE_BLOCK) * BNR_BALANCE_BLOCK).z);
            if (b.w != kStateValid || base.w < -1.5 || !noise_match_counts(a.w, deficit)) continue;
            const double n = aux.at(x, y).w;
            real3 r, e;
            for (int c = 0; c < 3; ++c) {
                double v_int = integrand_variance(b[c], sq[c], a[c], n, within);
                if (local) v_int = local_integrand_variance(v_int, local->at(x, y)[c], static_cast<double>(p.s.local_variance_ratio));
                // As the GPU computes them: in float.
                const float d = static_cast<float>(base[c]) - static_cast<float>(a[c]);
                r[c] = static_cast<double>(d) * d;
                e[c] = v_int / n * noise_match_residual_factor(a.w, deficit);
            }
            if (!usable3(r) || !usable3(e)) continue;
            real4& rs = residual.at(x / BNR_BALANCE_BLOCK, y / BNR_BALANCE_BLOCK);
            real4& es = expected.at(x / BNR_BALANCE_BLOCK, y / BNR_BALANCE_BLOCK);
            rs = real4(real3(rs) + r, 0.0);
            es = real4(real3(es) + e, 0.0);
        }
    for (int by = 0; by < gh; ++by)
        for (int bx = 0; bx < gw; ++bx) {
            real3 r(0.0), e(0.0);
            for (int dy = -radius; dy <= radius; ++dy)
                for (int dx = -radius; dx <= radius; ++dx) {
                    const int ox = bx + dx, oy = by + dy;
                    if (ox < 0 || oy < 0 || ox >= gw || oy >= gh) continue;
                    r += real3(residual.at(ox, oy));
                    e += real3(expected.at(ox, oy));
                }
            gains.at(bx, by) = real4(noise_match_gain(r.x, e.x), noise_match_gain(r.y, e.y), noise_match_gain(r.z, e.z), 1.0);
        }
    return gains;
}

// The noise match's gain at pixel (x, y): bilinear between the block centres (remap.comp).
real3 noise_match_gain_at(const Plane& gains, int x, int y) {
    const double tx = (x + 0.5) / BNR_BALANCE_BLOCK - 0.5, ty = (y + 0.5) / BNR_BALANCE_BLOCK - 0.5;
    const int x0 = static_cast<int>(std::floor(tx)), y0 = static_cast<int>(std::floor(ty));
    const double fx = tx - x0, fy = ty - y0;
    const int lx = std::clamp(x0, 0, gains.w - 1), hx = std::clamp(x0 + 1, 0, gains.w - 1);
    const int ly = std::clamp(y0, 0, gains.h - 1), hy = std::clamp(y0 + 1, 0, gains.h - 1);
    const real3 top = glm::mix(real3(gains.at(lx, ly)), real3(gains.at(hx, ly)), fx);
    const real3 bottom = glm::mix(real3(gains.at(lx, hy)), real3(gains.at(hx, hy)), fx);
    return glm::mix(top, bottom, fy);
}

// Mirrors shaders/remap.comp; `local` is the local variance (null: not used).
void remap(const Params& p, const RefFrame& f, const Mask& m, const Level& src, const Plane& aux, const Plane* local,
           RiskPlanes& risk, HostResult& out) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const bool balance = p.emission_inputs == (kEmissionOfFrame | kEmissionConverged) && p.s.emission_balance_levels > 0;
    const Plane gains = balance ? balance_gains(
                                      p, p.s.emission_balance_levels,
                                      [&](int x, int y) { return real3(load(*f.converged_emission, x, y)); },
                                      [&](int x, int y) { return real3(load(*f.emission, x, y)); })
                                : Plane(1, 1);
    const bool noise_balance = p.s.marginal != Marginal::Uniform && p.s.noise_balance_levels > 0;
    Plane values(p.width, p.height), expected(p.width, p.height);  // the noise balance's inputs (remap.comp)
    const bool noise_match = p.s.noise_match_blocks > 0 && !f.host_mean;
    const Plane match_gains = noise_match ? noise_match_gains(p, src, aux, local, risk.fallback_base, p.s.noise_match_blocks / 2) : Plane(1, 1);
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x) {
            real4 a = src.a.at(x, y), b = src.b.at(x, y), sq = src.c.at(x, y);
            double n = aux.at(x, y).w;
            bool correct = p.s.residual_variance_correction;
            const bool bias_correction = correct && p.s.residual_bias_correction && p.s.scale_selection == ScaleSelection::Risk;
            bool within = p.s.variance_estimate == VarianceEstimate::WithinPixel;
            const int marginal = p.s.marginal == Marginal::Uniform ? BNR_MARGINAL_UNIFORM
                                 : p.s.marginal == Marginal::Power ? BNR_MARGINAL_POWER
                                                                   : BNR_MARGINAL_LOGNORMAL;
            real3 variance;
            for (int c = 0; c < 3; ++c) {
                double v_int = integrand_variance(b[c], sq[c], a[c], n, within);
                if (local) v_int = local_integrand_variance(v_int, local->at(x, y)[c], static_cast<double>(p.s.local_variance_ratio));
                variance[c] = remap_variance(v_int, n, bias_correction ? kappa_with_bias(a.w, risk.allowance.at(x, y).w) : a.w, correct);
            }
            if (noise_match) variance *= noise_match_gain_at(match_gains, x, y);  // the input's realised noise level
            const double ya = luminance(real3(a));
            const double r = p.s.channel_mode == ChannelMode::Matched
                                 ? channel_correlation(real3(sq) - real3(a) * real3(a), sq.w - ya * ya, real3(sq))
                                 : 1.0;
            if (b.w == kStateIsolated) variance = real3(0.0);  // a firefly is left as Monte Carlo rendered it
            real3 e(0.0);  // the emission to add back
            if (p.emission_inputs & kEmissionOfFrame)
                e = real3(load((p.emission_inputs & kEmissionConverged) ? *f.converged_emission : *f.emission, x, y));
            if (balance && usable3(e)) {  // the converged emission with the frame's energy
                const real3 frame(load(*f.emission, x, y));
                const real3 d = usable3(frame) ? frame - e : real3(0.0);
                const real4 gain = gains.at(x / BNR_BALANCE_BLOCK, y / BNR_BALANCE_BLOCK);
                const int in_place = static_cast<int>(gain.w);
                for (int c = 0; c < 3; ++c) e[c] = balanced_emission(e[c], d[c], gain[c], (in_place & (1 << c)) != 0);
            }
            real3 mean = real3(a) + e;
            if (f.host_mean) {  // of the whole radiance: the remap works on its non-emitted part
                mean = real3(load(*f.host_mean, x, y));
                a = real4(mean - e, a.w);
            }
            bool hole = b.w == kStateHole || !usable3(e) || !usable3(mean);
            // Independent emission estimates: the marginal applies to the whole radiance.
            const bool total = p.s.emission_semantics == EmissionSemantics::Independent && (p.emission_inputs & kEmissionOfFrame);
            real3 value(0.0), mean_of_value(0.0);
            for (int c = 0; c < 3; ++c) {
                double var = variance[c];
                const double shift = total ? e[c] : 0.0;
                value[c] = remap_value_marginal(a[c] + shift, var, mask_for_channel(m, p.s, x, y, c, r), marginal);
                mean_of_value[c] = std::max(a[c] + shift, 0.0);
                double col = value[c] + e[c] - shift;
                out.color.at(x, y, c) = hole ? nan : static_cast<float>(col);
                out.mean.at(x, y, c) = hole ? nan : static_cast<float>(mean[c]);
                out.variance.at(x, y, c) = hole ? nan : static_cast<float>(var);
            }
            out.color.at(x, y, 3) = 1.0f;
            out.mean.at(x, y, 3) = 1.0f;
            out.variance.at(x, y, 3) = static_cast<float>(a.w);
            {  // the fallback's base: the input as rendered with the emission added back, the gain density
                const real4 base = risk.fallback_base.at(x, y);
                real3 iv;
                for (int c = 0; c < 3; ++c) iv[c] = integrand_variance(b[c], sq[c], a[c], n, within);
                const double v = fallback_noise_variance(
                    base.w >= -1.5 && base.w < 0.0 ? luminance_variance_correlated(iv / n) : base.w, luminance(real3(base)),
                    luminance(real3(a)));
                const bool keep = base.w < -1.5 || b.w == kStateHole || f.host_mean;
                real3 col;
                for (int c = 0; c < 3; ++c) col[c] = out.color.at(x, y, c);
                // Stored as the GPU stores it (float), so that an output equal to the input differs by 0.
                const real3 b_rgb = glm::dvec3(glm::vec3(real3(base) + e));
                risk.fallback_base.at(x, y) = keep ? real4(col, -1.0) : real4(b_rgb, 2.0 * v * fallback_gain_factor(a.w));
            }
            real4 layers;
            if (p.s.scale_selection == ScaleSelection::Risk) {
                const real4 allow = risk.allowance.at(x, y);
                layers = real4(allow.x, allow.y, allow.z, 1.0);
            } else {
                layers = real4(1.0, levels_for_variance(aux.at(x, y).z), 0.0, 1.0);
            }
            if (b.w == kStateIsolated) layers.x = layers.y = 0.0;
            for (int c = 0; c < 4; ++c) out.debug.at(x, y, c) = static_cast<float>(layers[c]);
            const bool usable = b.w != kStateHole && finite3(value) && finite3(mean_of_value);
            real3 noisy(0.0);  // only values that carry noise take part (remap.comp)
            for (int c = 0; c < 3; ++c) noisy[c] = noise_balance_share(variance[c], mean_of_value[c]);
            values.at(x, y) = real4(usable ? value * noisy : real3(0.0), 0.0);
            expected.at(x, y) = real4(usable ? mean_of_value * noisy : real3(0.0), 0.0);
        }
    if (!noise_balance) return;
    // The noise balance: the remap's values carry their expected values' total (emission_balance.comp,
    // APPLY_NOISE). The GPU adds the correction to the float colour; here it is added in double.
    const Plane noise_gains = balance_gains(
        p, p.s.noise_balance_levels, [&](int x, int y) { return real3(values.at(x, y)); },
        [&](int x, int y) { return real3(expected.at(x, y)); });
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x) {
            const real4 gain = noise_gains.at(x / BNR_BALANCE_BLOCK, y / BNR_BALANCE_BLOCK);
            const int in_place = static_cast<int>(gain.w);
            for (int c = 0; c < 3; ++c) {
                const double v = values.at(x, y)[c], ev = expected.at(x, y)[c];
                const double corrected = balanced_emission(v, ev - v, gain[c], (in_place & (1 << c)) != 0);
                out.color.at(x, y, c) = static_cast<float>(out.color.at(x, y, c) + (corrected - v));
            }
        }
}

// Mirrors shaders/fallback.comp: the eye's blur of Y(O) - Y(B) (clamp-to-edge), the loss density,
// its and the gain's sums over the window (inside the image), the blend. `before` gets Y(O).
void fallback(const Params& p, const Plane& base, HostResult& out, Plane& before) {
    const int w = p.width, h = p.height, r = p.s.fallback_window / 2;
    auto clamp_x = [&](int x) { return std::clamp(x, 0, w - 1); };
    auto clamp_y = [&](int y) { return std::clamp(y, 0, h - 1); };
    auto color_at = [&](int x, int y) { return real3(out.color.at(x, y, 0), out.color.at(x, y, 1), out.color.at(x, y, 2)); };
    Plane d(w, h), s0(w, h), s1(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const real4 b = base.at(x, y);
            const double diff = fallback_difference(luminance(color_at(x, y)), luminance(real3(b)));
            d.at(x, y).x = b.w >= 0.0 && std::isfinite(diff) ? diff : 0.0;
        }
    const double eye_sum = fallback_eye_weight_sum();
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double sum = 0.0;
            for (int t = -BNR_FALLBACK_EYE_RADIUS; t <= BNR_FALLBACK_EYE_RADIUS; ++t) sum += fallback_eye_weight(t) * d.at(clamp_x(x + t), y).x;
            s0.at(x, y) = real4(sum / eye_sum, base.at(x, y).w, 0.0, 0.0);
        }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double sum = 0.0;
            for (int t = -BNR_FALLBACK_EYE_RADIUS; t <= BNR_FALLBACK_EYE_RADIUS; ++t) sum += fallback_eye_weight(t) * s0.at(x, clamp_y(y + t)).x;
            sum /= eye_sum;
            const double g = std::max(s0.at(x, y).y, 0.0);
            s1.at(x, y) = real4(sum * sum - g, g, g * g, std::abs(sum * sum - g));
        }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            real4 sums(0.0);
            for (int t = -r; t <= r; ++t)
                if (x + t >= 0 && x + t < w) sums += s1.at(x + t, y);
            s0.at(x, y) = sums;
        }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            real4 sums(0.0);
            for (int t = -r; t <= r; ++t)
                if (y + t >= 0 && y + t < h) sums += s0.at(x, y + t);
            const real4 b = base.at(x, y);
            const real3 o = color_at(x, y);
            double alpha = fallback_blend(sums.x, sums.y, sums.z, p.s.fallback_confidence);
            if (!(b.w >= 0.0) || !finite3(o) || !finite3(real3(b))) alpha = 1.0;
            for (int c = 0; c < 3; ++c) {
                const double blended = alpha >= 1.0 ? o[c] : alpha <= 0.0 ? b[c] : b[c] + alpha * (o[c] - b[c]);
                out.color.at(x, y, c) = static_cast<float>(blended);
            }
            out.debug.at(x, y, 3) = static_cast<float>(alpha);
            before.at(x, y).x = static_cast<float>(luminance(o));
        }
}

// Mirrors fallback.comp's SUM_BLOCKS, SUM and SCALE: after the fallback the image keeps its total
// luminance, the blend scaled by sum Y(O) / sum Y(blend) (not with the uniform marginal; `before`
// is Y(O), or null without the fallback), and then the energy limit keeps that total within
// Settings::energy_tolerance of the input's (`tolerance` 0: off).
void keep_energy(const Params& p, const RefFrame& f, const Plane* before, double tolerance, HostResult& out) {
    const int w = p.width, h = p.height;
    auto color_at = [&](int x, int y) { return real3(out.color.at(x, y, 0), out.color.at(x, y, 1), out.color.at(x, y, 2)); };
    double sum_o = 0.0, sum_b = 0.0, sum_input = 0.0, sum_b_input = 0.0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double yb = luminance(color_at(x, y));
            const double yo = before ? before->at(x, y).x : yb;
            const real3 input_mean(load(*f.mean, x, y));
            const double yi = luminance(input_mean);
            if (std::isfinite(yo) && std::isfinite(yb)) sum_o += yo, sum_b += yb;
            if (usable3(input_mean) && std::isfinite(yb)) sum_input += yi, sum_b_input += yb;
        }
    double scale = before && p.s.marginal != Marginal::Uniform ? fallback_energy_scale(sum_o, sum_b) : 1.0;
    scale *= energy_limit_scale(sum_b_input * scale, sum_input, tolerance);
    if (scale == 1.0) return;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) out.color.at(x, y, c) = static_cast<float>(out.color.at(x, y, c) * scale);
}

void check(const ImageF* img, const char* role, int w, int h, bool rgb) {
    if (!img) throw Error(ErrorCode::InvalidInput, std::string(role) + ": image is required but not given");
    if (img->width != w || img->height != h)
        throw Error(ErrorCode::InvalidInput, std::string(role) + ": size does not match the mean image");
    if (rgb ? (img->channels != 3 && img->channels != 4) : img->channels != 4)
        throw Error(ErrorCode::InvalidInput, std::string(role) + ": wrong channel count");
}

}  // namespace

HostResult reconstruct(const HostFrame& frame, const Settings& settings, const Mask& mask) {
    settings.validate();
    RefFrame rf;
    own(frame, rf);
    const RefFrame& f = rf;
    if (!f.mean) throw Error(ErrorCode::InvalidInput, "HostFrame::mean: image is required but not given");
    const int w = f.mean->width, h = f.mean->height;
    check(f.mean, "HostFrame::mean", w, h, true);
    check(f.second_moment, "HostFrame::second_moment", w, h, true);
    check(f.normal_depth, "HostFrame::normal_depth", w, h, false);
    if (f.albedo) check(f.albedo, "HostFrame::albedo", w, h, true);
    if (f.position) check(f.position, "HostFrame::position", w, h, true);
    const int emission = emission_inputs(f.emission != nullptr, f.emission_second_moment != nullptr,
                                         f.converged_emission != nullptr, "HostFrame");
    if (f.emission) check(f.emission, "HostFrame::emission", w, h, true);
    if (f.emission_second_moment) check(f.emission_second_moment, "HostFrame::emission_second_moment", w, h, true);
    if (f.converged_emission) check(f.converged_emission, "HostFrame::converged_emission", w, h, true);
    if (f.host_mean) check(f.host_mean, "HostFrame::host_mean", w, h, true);
    Params p{w, h, f.spp, 1.0, f.spp_image != nullptr, f.albedo != nullptr, f.position != nullptr, settings, emission};
    if (f.spp_image) {
        if (f.spp_image->width != w || f.spp_image->height != h || f.spp_image->channels != 1)
            throw Error(ErrorCode::InvalidInput, "HostFrame::spp_image: must be a 1-channel image of the mean's size");
        double lo = INFINITY;
        for (float v : f.spp_image->data)
            if (std::isfinite(v) && v > 0.0f) lo = std::min(lo, static_cast<double>(v));
        p.spp_lower_bound = std::isfinite(lo) ? std::max(lo, 1.0) : 1.0;
        p.spp = p.spp_lower_bound;
    } else {
        if (!(std::isfinite(f.spp) && f.spp >= 1.0f))
            throw Error(ErrorCode::InvalidArgument, "HostFrame::spp: the sample count N must be finite and >= 1, got " + std::to_string(f.spp));
        p.spp_lower_bound = f.spp;
    }
    // Like the GPU path: the kernel variance is computed from float parameters.
    const PassPlan plan = plan_passes(settings, p.use_spp_image ? p.spp_lower_bound : p.spp);

    Level levels[2] = {{Plane(w, h), Plane(w, h), Plane(w, h)}, {Plane(w, h), Plane(w, h), Plane(w, h)}};
    Plane guide(w, h), aux(w, h), position_guide(w, h);
    RiskPlanes risk{Plane(w, h), Plane(w, h), Plane(w, h), Plane(w, h)};
    prepare(p, f, levels[0], guide, aux, position_guide, risk);
    const bool with_local = settings.local_variance_ratio > 0.0f;
    const Plane local = with_local ? local_variance(p, levels[0], aux) : Plane(0, 0);
    for (int level = 0; level < plan.dispatched_levels; ++level) {
        if (settings.scale_selection == ScaleSelection::Risk) {  // like Reconstructor::record: trial, risk, level
            atrous_level(p, f, level, true, levels[level % 2], levels[(level + 1) % 2], guide, aux, position_guide, risk);
            risk_pass(p, level, aux, risk);
        }
        atrous_level(p, f, level, false, levels[level % 2], levels[(level + 1) % 2], guide, aux, position_guide, risk);
    }
    HostResult out{ImageF(w, h, 4), ImageF(w, h, 4), ImageF(w, h, 4), ImageF(w, h, 4)};
    remap(p, f, mask, levels[plan.dispatched_levels % 2], aux, with_local ? &local : nullptr, risk, out);
    const bool with_fallback = settings.fallback_window > 0 && !f.host_mean;
    Plane before(with_fallback ? w : 0, with_fallback ? h : 0);
    if (with_fallback) fallback(p, risk.fallback_base, out, before);
    const double tolerance = f.host_mean ? 0.0 : settings.energy_tolerance;  // like Reconstructor::State::plan_frame
    if ((with_fallback && settings.marginal != Marginal::Uniform) || tolerance > 0.0)
        keep_energy(p, f, with_fallback ? &before : nullptr, tolerance, out);
    return out;
}

}  // namespace bnr::reference
