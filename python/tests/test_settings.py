"""bnr.Settings and bnr.Edges: every C++ member as a keyword argument with the library's defaults."""
import pytest

import bnr

CPP_MEMBERS = ["sigma0", "sigma_exponent", "edges", "channel_mode", "variance_estimate",
               "residual_variance_correction", "residual_bias_correction", "mask_offset_x", "mask_offset_y", "marginal", "firefly_ratio",
               "firefly_scope", "emission_balance_levels", "noise_balance_levels", "emission_semantics", "scale_selection",
               "risk_tolerance", "fallback_window", "fallback_confidence", "energy_tolerance", "local_variance_ratio",
               "noise_match_blocks"]


def test_every_member_is_there_with_the_library_default():
    s = bnr.Settings()
    assert list(bnr.Settings.members) == CPP_MEMBERS
    assert s.sigma0 == 10 and s.fallback_window == 33 and s.noise_balance_levels == 3
    assert s.marginal == bnr.Marginal.Power and s.scale_selection == bnr.ScaleSelection.Risk
    assert s.variance_estimate == bnr.VarianceEstimate.WithinPixel and s.channel_mode == bnr.ChannelMode.Matched
    assert s.emission_semantics == bnr.EmissionSemantics.Exact
    assert s.energy_tolerance == pytest.approx(0.0025) and s.local_variance_ratio == 0
    assert s.noise_match_blocks == 5
    assert s.fallback_confidence == 0.25
    assert s.firefly_ratio == 32 and s.firefly_scope == bnr.FireflyScope.SingleSample
    assert s.edges == bnr.Edges()
    assert s.edges.plane_sigma == pytest.approx(2e-4)


def test_keywords_set_members_and_enums_take_their_cli_names():
    s = bnr.Settings(sigma0=8, edges=bnr.Edges(plane_sigma=3e-4), marginal="lognormal",
                     scale_selection=bnr.ScaleSelection.Fixed, emission_semantics="squared", fallback_window=0)
    assert s.sigma0 == 8 and s.edges.plane_sigma == pytest.approx(3e-4)
    assert s.marginal == bnr.Marginal.Lognormal and s.scale_selection == bnr.ScaleSelection.Fixed
    assert s.emission_semantics == bnr.EmissionSemantics.SquaredOnly and s.fallback_window == 0
    s.channel_mode = "shared"
    assert s.channel_mode == bnr.ChannelMode.Shared
    assert "sigma0=8" in repr(s) and "Marginal.Lognormal" in repr(s)


def test_unknown_names_are_refused_by_name():
    with pytest.raises(TypeError, match="'sigma'"):
        bnr.Settings(sigma=3)
    with pytest.raises(TypeError, match="'plane'"):
        bnr.Edges(plane=3)
    with pytest.raises(ValueError, match="marginal.*'gauss'.*'power'"):
        bnr.Settings(marginal="gauss")
    with pytest.raises(TypeError, match="marginal"):
        bnr.Settings(marginal=3.5)


def test_validate_names_the_member_and_poster_is_the_poster():
    with pytest.raises(bnr.Error, match="sigma0") as e:
        bnr.Settings(sigma0=-1).validate()
    assert e.value.code == "InvalidArgument"
    with pytest.raises(bnr.Error, match="fallback_window"):
        bnr.Settings(fallback_window=32).validate()
    p = bnr.Settings.poster()
    assert p.sigma0 == 64 and p.sigma_exponent == 0.5 and p.fallback_window == 0 and p.energy_tolerance == 0
    assert p.local_variance_ratio == 0
    with pytest.raises(bnr.Error, match="local_variance_ratio"):
        bnr.Settings(local_variance_ratio=1).validate()
    assert p.noise_match_blocks == 0
    with pytest.raises(bnr.Error, match="noise_match_blocks"):
        bnr.Settings(noise_match_blocks=4).validate()
    with pytest.raises(bnr.Error, match="fallback_confidence"):
        bnr.Settings(fallback_confidence=-1).validate()
    with pytest.raises(bnr.Error, match="energy_tolerance"):
        bnr.Settings(energy_tolerance=-0.1).validate()
    assert p.marginal == bnr.Marginal.Uniform and p.scale_selection == bnr.ScaleSelection.Fixed
    bnr.Settings().validate()
