"""Reconstructor.run: named numpy inputs, (H, W, 3) float32 outputs, every bad argument named."""
import numpy as np
import pytest

import bnr
from conftest import make_frame

W, H = 48, 32


@pytest.fixture(scope="module")
def rec(ctx):
    return bnr.Reconstructor(ctx, W, H)


def test_outputs_are_float32_images_of_the_frame(rec):
    f = make_frame(W, H)
    r = rec.run(**f)
    for a in (r.color, r.mean, r.variance):
        assert a.shape == (H, W, 3) and a.dtype == np.float32
    assert r.kappa.shape == (H, W) and r.debug is None
    assert np.isfinite(r.color).all()
    assert not np.array_equal(r.color, f["mean"]), "the reconstruction changes the frame"
    # Energy: the filter and the remap keep the frame's mean luminance within a few percent.
    assert abs(r.color.mean() / f["mean"].mean() - 1) < 0.03
    d = rec.run(**f, debug_layers=True)
    assert sorted(d.debug) == ["allowance", "fallback", "levels", "risk"]
    assert np.array_equal(d.color, r.color), "asking for the debug layers does not change the colour"


def test_the_same_call_gives_the_same_image_and_settings_matter(rec):
    f = make_frame(W, H)
    a, b = rec.run(**f).color, rec.run(**f).color
    assert np.array_equal(a, b)
    c = rec.run(**f, settings=bnr.Settings(sigma0=3)).color
    assert not np.array_equal(a, c)


def test_non_contiguous_and_array_like_inputs_give_the_same_result(rec):
    f = make_frame(W, H)
    want = rec.run(**f).color
    g = dict(f)
    wide = np.zeros((H, W, 4), np.float32)
    wide[..., :3] = f["mean"]
    g["mean"] = wide[..., :3]  # a strided view: copied
    assert not g["mean"].flags["C_CONTIGUOUS"]
    g["second_moment"] = np.asfortranarray(f["second_moment"])

    class Tensor:  # like Mitsuba's TensorXf or a torch CPU tensor: only __array__
        def __init__(self, a):
            self.a = a

        def __array__(self, dtype=None, copy=None):
            return self.a

    g["normal"] = Tensor(f["normal"])
    g["depth"] = memoryview(f["depth"])  # the buffer protocol
    assert np.array_equal(rec.run(**g).color, want)
    h = dict(f)
    h["mean"] = wide.copy()  # a fourth channel is ignored
    h["mean"][..., 3] = 7.0
    assert np.array_equal(rec.run(**h).color, want)


@pytest.mark.parametrize("change, message", [
    (lambda f: f.update(mean=f["mean"].astype(np.float64)), r"run\(mean=...\): dtype float64, expected float32"),
    (lambda f: f.update(second_moment=f["second_moment"][:, :, :2]), r"run\(second_moment=...\): 2 channels, expected 3 or 4"),
    (lambda f: f.update(normal=f["normal"][:-1]), r"run\(normal=...\): size 48 x 31 .* 48 x 32"),
    (lambda f: f.update(depth=f["depth"][None]), r"run\(depth=...\): 48 channels, expected 1"),
    (lambda f: f.update(depth=np.zeros((2, 2, 2, 2), np.float32)), r"run\(depth=...\): shape with 4 dimensions"),
    (lambda f: f.pop("normal"), r"run\(normal=...\): required"),
    (lambda f: f.pop("mean"), r"run\(mean=...\): required"),
    (lambda f: f.pop("spp"), r"give spp="),
    (lambda f: f.update(spp=0.5), r"run\(spp=...\): .* >= 1, got 0.5"),
    (lambda f: f.update(spp=float("nan")), r"run\(spp=...\)"),
    (lambda f: f.update(spp="4"), r"run\(spp=...\): expected a number, got str"),
    (lambda f: f.update(spp_image=np.full((H, W), 4, np.float32)), r"spp= or spp_image=, not both"),
    (lambda f: f.update(albedo="red"), r"run\(albedo=...\)"),
    (lambda f: f.update(emission=np.zeros((H, W, 3), np.float32)), r"emission"),
    (lambda f: f.update(settings=bnr.Settings(sigma0=-2)), r"sigma0"),
    (lambda f: f.update(settings={"sigma0": 2}), r"run\(settings=...\): expected a bnr.Settings, got dict"),
])
def test_bad_arguments_are_a_bnr_error_naming_them(rec, change, message):
    f = make_frame(W, H)
    change(f)
    with pytest.raises(bnr.Error, match=message):
        rec.run(**f)


def test_spp_image_and_its_lower_bound(rec):
    f = make_frame(W, H)
    n = np.full((H, W), 4, np.float32)
    f.pop("spp")
    by_image = rec.run(**f, spp_image=n).color
    assert np.array_equal(by_image, rec.run(**f, spp=4).color)
    assert np.array_equal(rec.run(**f, spp_image=n, spp_lower_bound=4).color, by_image)
    with pytest.raises(bnr.Error, match="spp_lower_bound.*smallest sample count in spp_image \\(4\\)"):
        rec.run(**f, spp_image=n, spp_lower_bound=8)
    with pytest.raises(bnr.Error, match="spp_lower_bound=...\\): only with spp_image"):
        rec.run(**f, spp=4, spp_lower_bound=2)


def test_reconstructor_arguments(ctx):
    with pytest.raises(bnr.Error, match="expected a bnr.Context"):
        bnr.Reconstructor("ctx", 4, 4)
    with pytest.raises(bnr.Error, match="width and height must be in \\[1, 65536\\]"):
        bnr.Reconstructor(ctx, 0, 4)
    with pytest.raises(bnr.Error, match="height=...\\): expected an int, got float"):
        bnr.Reconstructor(ctx, 4, 4.5)
    with pytest.raises(bnr.Error, match="mask"):
        bnr.Reconstructor(ctx, 4, 4, mask=np.full((8, 8), 2.0, np.float32))
    with pytest.raises(bnr.Error, match="DeviceNotFound|no Vulkan device|matched") as e:
        bnr.Context("no such device anywhere")
    assert e.value.code == "DeviceNotFound"


def test_a_one_pixel_frame(ctx):
    rec = bnr.Reconstructor(ctx, 1, 1)
    f = make_frame(1, 1)
    r = rec.run(**f)
    assert r.color.shape == (1, 1, 3) and np.isfinite(r.color).all()


def test_mitsuba_tensors_go_in_as_they_are(ctx):
    mi = pytest.importorskip("mitsuba", reason="Mitsuba 3 is not installed: its TensorXf is not tested")
    variant = next((v for v in ("llvm_ad_rgb", "scalar_rgb") if v in mi.variants()), None)
    if variant is None:
        pytest.skip("no llvm_ad_rgb or scalar_rgb variant")
    mi.set_variant(variant)
    scene = mi.cornell_box()
    scene["sensor"]["film"].update({"width": W, "height": H})
    image = mi.render(mi.load_dict(scene), spp=2)  # a TensorXf (H, W, 3), float32
    f = make_frame(W, H)
    rec = bnr.Reconstructor(ctx, W, H)
    want = rec.run(**{**f, "mean": np.array(image)}).color
    assert np.array_equal(rec.run(**{**f, "mean": image}).color, want)
    assert bnr.analyze(image, np.array(image))["all"]["image"]["mse"] == 0


def test_a_run_that_does_not_finish_in_time_is_an_error_and_the_next_waits(ctx):
    f = make_frame(128, 128)
    rec = bnr.Reconstructor(ctx, 128, 128)
    want = rec.run(**f).color
    assert rec.wait_timeout == 600
    rec.wait_timeout = 1e-6
    with pytest.raises(bnr.Error, match="did not finish the reconstruction within"):
        rec.run(**f)
    rec.wait_timeout = 600
    assert np.array_equal(rec.run(**f).color, want)
    with pytest.raises(bnr.Error, match="wait_timeout"):
        rec.wait_timeout = 0
