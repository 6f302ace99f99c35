"""Shared by the Python tests: one Context on lavapipe with the validation layer (a validation
message fails the test that caused it) and small synthetic frames."""
import numpy as np
import pytest

import bnr


@pytest.fixture(scope="session")
def ctx():
    return bnr.Context(validation=True)


@pytest.fixture(autouse=True)
def no_validation_messages(request):
    if "ctx" not in request.fixturenames:
        yield
        return
    c = request.getfixturevalue("ctx")
    before = len(c.validation_messages)
    yield
    new = c.validation_messages[before:]
    assert not new, "validation messages: " + "\n".join(new)


def make_frame(width, height, spp=4, seed=1):
    """A lit wall with a step in depth and a noisy mean: every required input, float32."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:height, 0:width].astype(np.float32)
    truth = (0.4 + 0.3 * (x / max(width - 1, 1)))[..., None] * np.array([1.0, 0.8, 0.6], np.float32)
    samples = truth[None] * rng.exponential(1.0, (spp, height, width, 1)).astype(np.float32)
    mean = samples.mean(0).astype(np.float32)
    second = (samples * samples).mean(0).astype(np.float32)
    normal = np.zeros((height, width, 3), np.float32)
    normal[..., 2] = 1.0
    depth = np.where(x < width // 2, 1.0, 2.0).astype(np.float32)
    return {"mean": mean, "second_moment": second, "normal": normal, "depth": depth, "spp": spp}
