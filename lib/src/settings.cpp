#include "bnr/settings.hpp"

#include <cmath>
#include <cstddef>
#include <string>

#include "bnr/error.hpp"
#include "bnr/pass_plan.hpp"
#include "bnr_math.h"

namespace bnr {

namespace {
void require(bool ok, const std::string& message) {
    if (!ok) throw Error(ErrorCode::InvalidArgument, "Settings: " + message);
}
bool finite_nonneg(float v) { return std::isfinite(v) && v >= 0.0f; }
}  // namespace

Settings Settings::poster() {
    Settings s;
    s.sigma0 = 64.0f;
    s.sigma_exponent = 0.5f;
    s.edges.normal_power = 128.0f;
    s.edges.depth_sigma = 0.05f;  // loose geometry terms: the poster's Dammertz-style G-buffer weights
    s.edges.plane_sigma = 0.01f;
    s.edges.albedo_sigma = 0.1f;
    s.edges.color_sigma = 0.0f;
    s.channel_mode = ChannelMode::Shared;
    s.residual_variance_correction = false;
    s.residual_bias_correction = false;
    s.variance_estimate = VarianceEstimate::Pooled;
    s.marginal = Marginal::Uniform;
    s.firefly_ratio = 0.0f;
    s.emission_balance_levels = 0;
    s.scale_selection = ScaleSelection::Fixed;
    s.noise_balance_levels = 0;
    s.fallback_window = 0;
    s.energy_tolerance = 0.0f;
    s.local_variance_ratio = 0.0f;
    s.noise_match_blocks = 0;
    return s;
}

void Settings::validate() const {
    require(finite_nonneg(sigma0) && sigma0 <= 1024.0f, "sigma0 must be finite and in [0, 1024] pixels, got " + std::to_string(sigma0));
    require(std::isfinite(sigma_exponent) && sigma_exponent >= 0.0f && sigma_exponent <= 4.0f,
            "sigma_exponent must be in [0, 4], got " + std::to_string(sigma_exponent));
    require(finite_nonneg(edges.normal_power) && edges.normal_power <= 4096.0f,
            "edges.normal_power must be in [0, 4096], got " + std::to_string(edges.normal_power));
    require(finite_nonneg(edges.depth_sigma), "edges.depth_sigma must be finite and >= 0, got " + std::to_string(edges.depth_sigma));
    require(finite_nonneg(edges.plane_sigma), "edges.plane_sigma must be finite and >= 0, got " + std::to_string(edges.plane_sigma));
    require(finite_nonneg(edges.albedo_sigma), "edges.albedo_sigma must be finite and >= 0, got " + std::to_string(edges.albedo_sigma));
    require(finite_nonneg(edges.color_sigma), "edges.color_sigma must be finite and >= 0, got " + std::to_string(edges.color_sigma));
    require(channel_mode == ChannelMode::Shared || channel_mode == ChannelMode::Decorrelated ||
                channel_mode == ChannelMode::Matched,
            "channel_mode is not a ChannelMode");
    require(variance_estimate == VarianceEstimate::Pooled || variance_estimate == VarianceEstimate::WithinPixel,
            "variance_estimate is not a VarianceEstimate");
    require(marginal == Marginal::Uniform || marginal == Marginal::Power || marginal == Marginal::Lognormal,
            "marginal is not a Marginal");
    require(std::isfinite(firefly_ratio) && (firefly_ratio == 0.0f || (firefly_ratio >= 1.0f && firefly_ratio <= 1e6f)),
            "firefly_ratio must be 0 (off) or in [1, 1e6], got " + std::to_string(firefly_ratio));
    require(firefly_scope == FireflyScope::SingleSample || firefly_scope == FireflyScope::Always,
            "firefly_scope is not a FireflyScope");
    require(emission_balance_levels >= 0 && emission_balance_levels <= 12,
            "emission_balance_levels must be in [0, 12] (0: off), got " + std::to_string(emission_balance_levels));
    require(noise_balance_levels >= 0 && noise_balance_levels <= 12,
            "noise_balance_levels must be in [0, 12] (0: off), got " + std::to_string(noise_balance_levels));
    require(emission_semantics == EmissionSemantics::Exact || emission_semantics == EmissionSemantics::SquaredOnly ||
                emission_semantics == EmissionSemantics::Independent,
            "emission_semantics is not an EmissionSemantics");
    require(scale_selection == ScaleSelection::Fixed || scale_selection == ScaleSelection::Risk,
            "scale_selection is not a ScaleSelection");
    require(std::isfinite(risk_tolerance) && risk_tolerance > 0.0f && risk_tolerance <= 100.0f,
            "risk_tolerance must be in (0, 100], got " + std::to_string(risk_tolerance));
    require(fallback_window == 0 || (fallback_window >= 3 && fallback_window <= 255 && fallback_window % 2 == 1),
            "fallback_window must be 0 (off) or odd in [3, 255] pixels, got " + std::to_string(fallback_window));
    require(std::isfinite(fallback_confidence) && fallback_confidence >= 0.0f && fallback_confidence <= 10.0f,
            "fallback_confidence must be in [0, 10] standard errors, got " + std::to_string(fallback_confidence));
    require(std::isfinite(energy_tolerance) && energy_tolerance >= 0.0f && energy_tolerance <= 1.0f,
            "energy_tolerance must be 0 (off) or in (0, 1] (a fraction of the input's mean luminance), got " +
                std::to_string(energy_tolerance));
    require(std::isfinite(local_variance_ratio) && (local_variance_ratio == 0.0f || (local_variance_ratio > 1.0f && local_variance_ratio <= 1e6f)),
            "local_variance_ratio must be 0 (off) or in (1, 1e6], got " + std::to_string(local_variance_ratio));
    require(noise_match_blocks == 0 || (noise_match_blocks >= 1 && noise_match_blocks <= 63 && noise_match_blocks % 2 == 1),
            "noise_match_blocks must be 0 (off) or odd in [1, 63] blocks of 4x4 pixels, got " + std::to_string(noise_match_blocks));
}

const char* name_of(ChannelMode mode) {
    return mode == ChannelMode::Shared ? "shared" : mode == ChannelMode::Decorrelated ? "decorrelated" : "matched";
}
const char* name_of(VarianceEstimate estimate) { return estimate == VarianceEstimate::Pooled ? "pooled" : "within"; }
const char* name_of(Marginal marginal) {
    return marginal == Marginal::Uniform ? "uniform" : marginal == Marginal::Power ? "power" : "lognormal";
}

const char* name_of(EmissionSemantics semantics) {
    return semantics == EmissionSemantics::Exact ? "exact" : semantics == EmissionSemantics::SquaredOnly ? "squared" : "independent";
}
const char* name_of(ScaleSelection selection) { return selection == ScaleSelection::Fixed ? "fixed" : "risk"; }
const char* name_of(FireflyScope scope) { return scope == FireflyScope::SingleSample ? "single-sample" : "always"; }

namespace {
template <typename Enum, std::size_t K>
bool parse_among(std::string_view name, const Enum (&values)[K], Enum& out) {
    for (Enum v : values)
        if (name == name_of(v)) {
            out = v;
            return true;
        }
    return false;
}
}  // namespace

bool parse_name(std::string_view name, ChannelMode& out) {
    const ChannelMode all[] = {ChannelMode::Shared, ChannelMode::Decorrelated, ChannelMode::Matched};
    return parse_among(name, all, out);
}
bool parse_name(std::string_view name, VarianceEstimate& out) {
    const VarianceEstimate all[] = {VarianceEstimate::Pooled, VarianceEstimate::WithinPixel};
    return parse_among(name, all, out);
}
bool parse_name(std::string_view name, EmissionSemantics& out) {
    const EmissionSemantics all[] = {EmissionSemantics::Exact, EmissionSemantics::SquaredOnly, EmissionSemantics::Independent};
    return parse_among(name, all, out);
}
bool parse_name(std::string_view name, ScaleSelection& out) {
    const ScaleSelection all[] = {ScaleSelection::Fixed, ScaleSelection::Risk};
    return parse_among(name, all, out);
}
bool parse_name(std::string_view name, FireflyScope& out) {
    const FireflyScope all[] = {FireflyScope::SingleSample, FireflyScope::Always};
    return parse_among(name, all, out);
}
bool parse_name(std::string_view name, Marginal& out) {
    const Marginal all[] = {Marginal::Uniform, Marginal::Power, Marginal::Lognormal};
    return parse_among(name, all, out);
}

PassPlan plan_passes(const Settings& settings, double smallest_spp) {
    settings.validate();
    if (!(std::isfinite(smallest_spp) && smallest_spp >= 1.0))
        throw Error(ErrorCode::InvalidArgument, "the sample count N must be finite and >= 1, got " + std::to_string(smallest_spp));
    PassPlan plan;
    plan.max_kernel_variance = math::kernel_variance(smallest_spp, settings.sigma0, settings.sigma_exponent);
    plan.levels = math::levels_for_variance(plan.max_kernel_variance);
    plan.dispatched_levels = plan.levels > 0 ? plan.levels : 1;
    return plan;
}

}  // namespace bnr
