"""The Python layer's own cost over the C++ Reconstructor::run (issue 13's bar: <= 15 ms at 1080p).

Run from a build: PYTHONPATH=build/python python3 tests/bench/python_overhead.py [W H N RUNS]
Each call's total time (bnr.Reconstructor.run: argument checks, the inputs viewed in place (copied
only where not C-contiguous float32), the library's run, the result arrays wrapped without a copy)
against the library's own run in the same call (Reconstructor.last_library_ms), medians over RUNS
calls after one warm-up, in one process. Freeing each result is left out of the timing.
"""
import statistics
import sys
import time

import numpy as np

import bnr


def main():
    w, h, n, runs = (int(a) for a in (sys.argv[1:] + ["1920", "1080", "4", "10"][len(sys.argv) - 1:]))
    rng = np.random.default_rng(1)
    mean = rng.random((h, w, 3), dtype=np.float32)
    frame = {
        "mean": mean, "second_moment": (mean * mean * 1.5).astype(np.float32),
        "normal": np.broadcast_to(np.array([0, 0, 1], np.float32), (h, w, 3)).copy(),
        "depth": np.ones((h, w), np.float32),
        "position": rng.random((h, w, 3), dtype=np.float32),
    }
    ctx = bnr.Context()
    rec = bnr.Reconstructor(ctx, w, h)
    rec.run(**frame, spp=n)  # warm-up: pipelines, staging
    total, library = [], []
    for _ in range(runs):
        t0 = time.perf_counter()
        result = rec.run(**frame, spp=n)
        total.append((time.perf_counter() - t0) * 1e3)
        library.append(rec.last_library_ms)
        del result  # freeing the result arrays is not timed (a C++ host frees its HostResult too)
    over = [t - l for t, l in zip(total, library)]
    print(f"device: {ctx.device_name}")
    print(f"{w} x {h}, N = {n}, positions given, {runs} runs after a warm-up (medians)")
    print(f"  bnr.Reconstructor.run (Python):   {statistics.median(total):9.1f} ms")
    print(f"  bnr::Reconstructor::run (C++):    {statistics.median(library):9.1f} ms")
    print(f"  the Python layer's own cost:      {statistics.median(over):9.1f} ms "
          f"(min {min(over):.1f}, max {max(over):.1f})")


if __name__ == "__main__":
    main()
