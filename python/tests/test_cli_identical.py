"""The module reconstructs exactly as `bnr reconstruct` does: the same float32 EXRs give the same
output, bit for bit (the generic layout, and a Mitsuba 3 stock frame whose emission semantics are
picked from the files). The CLI is the BNR_CLI environment variable (the test command sets it)."""
import os
import pathlib
import subprocess

import numpy as np
import pytest

import bnr
from conftest import make_frame

CLI = os.environ.get("BNR_CLI")
STOCK = pathlib.Path(__file__).resolve().parents[2] / "tests" / "data" / "stock"
needs_cli = pytest.mark.skipif(not CLI or not os.path.exists(CLI),
                               reason="set BNR_CLI to the bnr command-line tool to compare with it")


def cli_reconstruct(tmp_path, args):
    out = tmp_path / "cli_out.exr"
    subprocess.run([CLI, "reconstruct", *args, "-o", str(out), "-q"], check=True)
    o = bnr.read_exr(str(out))
    return np.stack([o["R"], o["G"], o["B"]], -1)


@needs_cli
def test_generic_layout_files_give_the_cli_output_bit_for_bit(ctx, tmp_path):
    w, h = 40, 28
    f = make_frame(w, h, spp=4, seed=5)
    channels = {}
    for i, c in enumerate("RGB"):
        channels[c] = f["mean"][..., i]
        channels["m2." + c] = f["second_moment"][..., i]
    bnr.write_exr(str(tmp_path / "frame.exr"), channels)
    g = {"normal." + a: f["normal"][..., i] for i, a in enumerate("XYZ")}
    g["depth"] = f["depth"]
    bnr.write_exr(str(tmp_path / "gbuffer.exr"), g)
    want = cli_reconstruct(tmp_path, ["-i", str(tmp_path / "frame.exr"), "-g", str(tmp_path / "gbuffer.exr"),
                                      "--spp", "4", "--sigma0", "6"])
    frame = bnr.read_frame(tmp_path / "frame.exr", gbuffer=tmp_path / "gbuffer.exr", spp=4)
    assert set(frame) == {"mean", "second_moment", "normal", "depth", "spp"}
    assert "generic layout" in frame.channels
    rec = bnr.Reconstructor(ctx, w, h)
    got = rec.run(**frame, settings=bnr.Settings(sigma0=6)).color
    assert np.array_equal(got, want)
    # The arrays written are the arrays read: in memory, without the files, the same image.
    assert np.array_equal(rec.run(**f, settings=bnr.Settings(sigma0=6)).color, want)


@needs_cli
@pytest.mark.parametrize("scene", ["cornell", "caustics"])
def test_a_mitsuba_stock_frame_gives_the_cli_output_bit_for_bit(ctx, tmp_path, scene):
    frame_path, gbuffer_path = STOCK / f"stock_{scene}_frame_n4.exr", STOCK / f"stock_{scene}_gbuffer.exr"
    want = cli_reconstruct(tmp_path, ["-i", str(frame_path), "-g", str(gbuffer_path), "--spp", "4"])
    frame = bnr.read_frame(frame_path, gbuffer=gbuffer_path, spp=4)
    assert frame.emission_semantics == bnr.EmissionSemantics.SquaredOnly, frame.emission_semantics_reason
    assert "Mitsuba 3" in frame.channels
    assert any("emission semantics" in t or "emission:" in t for _, t in frame.messages)
    rec = bnr.Reconstructor(ctx, frame.width, frame.height)
    assert np.array_equal(rec.run(**frame).color, want)


def test_read_frame_errors_name_the_problem(tmp_path):
    with pytest.raises(bnr.Error, match="nowhere.exr") as e:
        bnr.read_frame(tmp_path / "nowhere.exr", spp=4)
    assert e.value.code == "IoError"
    bnr.write_exr(str(tmp_path / "only_rgb.exr"), {c: np.ones((4, 4), np.float32) for c in "RGB"})
    with pytest.raises(bnr.Error, match="second moment") as e:
        bnr.read_frame(tmp_path / "only_rgb.exr", spp=4)
    assert e.value.code == "InvalidInput"
    with pytest.raises(bnr.Error, match="nonfinite"):
        bnr.read_frame(tmp_path / "only_rgb.exr", nonfinite="ignore")
    with pytest.raises(bnr.Error, match="emission_semantics"):
        bnr.read_frame(tmp_path / "only_rgb.exr", spp=4, emission_semantics="guess")
    with pytest.raises(bnr.Error, match="channel|override|role"):
        bnr.read_frame(tmp_path / "only_rgb.exr", spp=4, channels=["colour=R"])


def test_nonfinite_pixels_are_an_error_or_repaired_with_a_warning(ctx, tmp_path):
    w, h = 16, 12
    f = make_frame(w, h)
    channels = {c: f["mean"][..., i].copy() for i, c in enumerate("RGB")}
    channels.update({"m2." + c: f["second_moment"][..., i] for i, c in enumerate("RGB")})
    channels["R"][3, 5] = np.nan
    channels.update({"normal." + a: f["normal"][..., i] for i, a in enumerate("XYZ")})
    channels["depth"] = f["depth"]
    bnr.write_exr(str(tmp_path / "nan.exr"), channels)
    with pytest.raises(bnr.Error, match=r"x=5, y=3"):
        bnr.read_frame(tmp_path / "nan.exr", spp=4)
    frame = bnr.read_frame(tmp_path / "nan.exr", spp=4, nonfinite="repair")
    assert any("NaN, Inf or huge" in t for t in frame.warnings)
    r = bnr.Reconstructor(ctx, w, h).run(**frame)
    assert np.isfinite(r.color).all(), "a hole is filled from its neighbours"


def test_channels_in_memory_read_as_the_files_do(ctx):
    frame_path, gbuffer_path = STOCK / "stock_cornell_frame_n4.exr", STOCK / "stock_cornell_gbuffer.exr"
    from_files = bnr.read_frame(frame_path, gbuffer=gbuffer_path, spp=4)
    in_memory = bnr.read_frame(bnr.read_exr(str(frame_path)), gbuffer=bnr.read_exr(str(gbuffer_path)), spp=4)
    assert set(in_memory) == set(from_files)
    for k, v in from_files.items():
        if isinstance(v, np.ndarray):
            assert np.array_equal(in_memory[k], v), k
    assert in_memory.emission_semantics == from_files.emission_semantics
    assert "input[0]" in in_memory.channels and "gbuffer[0]" in in_memory.channels
    with pytest.raises(bnr.Error, match=r"input\[0\]\['R'\]: dtype float64"):
        bnr.read_frame({"R": np.zeros((4, 4))}, spp=4)
