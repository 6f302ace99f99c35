"""bnr.analyze gives the numbers of `bnr analyze` on the same images (the CLI reads them from EXRs)."""
import json
import os
import subprocess

import numpy as np
import pytest

import bnr

CLI = os.environ.get("BNR_CLI")


def images(w=40, h=32):
    rng = np.random.default_rng(4)
    y, x = np.mgrid[0:h, 0:w]
    ref = np.repeat((0.3 + 0.4 * (x > w // 2))[..., None], 3, -1).astype(np.float32)
    img = (ref + 0.02 * rng.standard_normal(ref.shape)).astype(np.float32)
    mc = (ref + 0.06 * rng.standard_normal(ref.shape)).astype(np.float32)
    normal = np.zeros((h, w, 3), np.float32)
    normal[..., 2] = 1
    depth = np.where(y < h // 2, 1.0, 3.0).astype(np.float32)
    return ref, img, mc, normal, depth


def test_metrics_and_ratios():
    ref, img, mc, normal, depth = images()
    d = bnr.analyze(img, ref, input=mc, normal=normal, depth=depth)
    assert set(d) >= {"all", "gbuffer_edges", "radiance_edges", "flat"}
    lum = lambda a: a @ np.array([0.2126, 0.7152, 0.0722], np.float32)  # noqa: E731
    assert d["all"]["image"]["mse"] == pytest.approx(float(np.mean((lum(img) - lum(ref)) ** 2)), rel=1e-4)
    assert d["all"]["ratio"]["mse"] == pytest.approx(d["all"]["image"]["mse"] / d["all"]["input"]["mse"], rel=1e-6)
    assert d["all"]["ratio"]["mse"] < 0.2
    with pytest.raises(bnr.Error, match="normal= and depth= together"):
        bnr.analyze(img, ref, normal=normal)
    with pytest.raises(bnr.Error, match=r"analyze\(image=...\): dtype float64"):
        bnr.analyze(img.astype(np.float64), ref)
    with pytest.raises(bnr.Error, match=r"analyze\(input=...\): size"):
        bnr.analyze(img, ref, input=mc[:-1])


@pytest.mark.skipif(not CLI or not os.path.exists(CLI), reason="set BNR_CLI to compare with the CLI")
def test_the_same_numbers_as_the_cli(tmp_path):
    ref, img, mc, normal, depth = images()
    for name, a in (("ref", ref), ("img", img), ("mc", mc)):
        bnr.write_exr(str(tmp_path / f"{name}.exr"), {c: a[..., i] for i, c in enumerate("RGB")})
    g = {"normal." + c: normal[..., i] for i, c in enumerate("XYZ")}
    g["depth"] = depth
    bnr.write_exr(str(tmp_path / "g.exr"), g)
    out = subprocess.run([CLI, "analyze", "--image", str(tmp_path / "img.exr"), "--reference", str(tmp_path / "ref.exr"),
                          "--input", str(tmp_path / "mc.exr"), "--gbuffer", str(tmp_path / "g.exr")],
                         check=True, capture_output=True, text=True).stdout
    cli = json.loads(out)
    ours = bnr.analyze(img, ref, input=mc, normal=normal, depth=depth)
    for region in ("all", "gbuffer_edges", "radiance_edges", "flat"):
        assert ours[region] == cli[region], region
