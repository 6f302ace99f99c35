"""EXR files through the library's reader and writer, and the blue-noise masks."""
import numpy as np
import pytest

import bnr


def test_exr_round_trip_and_errors(tmp_path):
    rng = np.random.default_rng(3)
    planes = {"R": rng.random((5, 7), dtype=np.float32), "m2.R": rng.random((5, 7), dtype=np.float32)}
    path = tmp_path / "x.exr"
    bnr.write_exr(str(path), planes)
    back = bnr.read_exr(str(path))
    assert sorted(back) == ["R", "m2.R"]
    for k in planes:
        assert back[k].dtype == np.float32 and np.array_equal(back[k], planes[k])
    with pytest.raises(bnr.Error, match="does not match|size"):
        bnr.write_exr(str(tmp_path / "y.exr"), {"R": planes["R"], "G": np.zeros((5, 8), np.float32)})
    with pytest.raises(bnr.Error, match="float64"):
        bnr.write_exr(str(tmp_path / "y.exr"), {"R": np.zeros((5, 7))})
    with pytest.raises(bnr.Error, match="no channels"):
        bnr.write_exr(str(tmp_path / "y.exr"), {})
    assert not (tmp_path / "y.exr").exists(), "a failed write leaves nothing behind"
    (tmp_path / "broken.exr").write_bytes(path.read_bytes()[:100])
    with pytest.raises(bnr.Error) as e:
        bnr.read_exr(str(tmp_path / "broken.exr"))
    assert e.value.code == "IoError" and "broken.exr" in str(e.value)


def test_masks_are_deterministic_ranks_and_usable(ctx):
    m = bnr.generate_mask(size=16, channels=2, seed=7)
    assert m.shape == (16, 16, 2) and m.dtype == np.float32
    assert np.array_equal(m, bnr.generate_mask(size=16, channels=2, seed=7))
    ranks = np.sort(m[..., 0].ravel())
    assert np.allclose(ranks, (np.arange(256) + 0.5) / 256), "exact ranks (r + 1/2)/n"
    assert not np.array_equal(m, bnr.generate_mask(size=16, channels=2, seed=8))
    b = bnr.builtin_mask()
    assert b.shape == (128, 128, 4)
    assert np.array_equal(bnr.generate_mask(), b), "the defaults give the built-in mask"
    with pytest.raises(bnr.Error, match="size"):
        bnr.generate_mask(size=2)
    from conftest import make_frame
    f = make_frame(32, 32)
    default = bnr.Reconstructor(ctx, 32, 32).run(**f).color
    same = bnr.Reconstructor(ctx, 32, 32, mask=b).run(**f).color
    other = bnr.Reconstructor(ctx, 32, 32, mask=bnr.generate_mask(size=32, seed=3)).run(**f).color
    assert np.array_equal(default, same) and not np.array_equal(default, other)
