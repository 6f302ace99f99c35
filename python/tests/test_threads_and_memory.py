"""run() releases the GIL (two threads reconstruct at once on two Reconstructors sharing a Context,
and Python keeps running meanwhile), refuses a second thread on one Reconstructor, and does not
leak: 200 calls at 128^2 grow the resident memory by less than 16 MB after the first 10."""
import threading
import time

import numpy as np
import pytest

import bnr
from conftest import make_frame


def test_two_threads_two_reconstructors_one_context(ctx):
    fa, fb = make_frame(96, 64, seed=1), make_frame(96, 64, seed=2)
    ra, rb = bnr.Reconstructor(ctx, 96, 64), bnr.Reconstructor(ctx, 96, 64)
    want_a, want_b = ra.run(**fa).color, rb.run(**fb).color
    results, errors = {}, []

    def work(name, rec, f):
        try:
            results[name] = [rec.run(**f).color for _ in range(4)]
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(e)

    ta = threading.Thread(target=work, args=("a", ra, fa))
    tb = threading.Thread(target=work, args=("b", rb, fb))
    ta.start(), tb.start()
    ta.join(), tb.join()
    assert not errors, errors
    assert all(np.array_equal(c, want_a) for c in results["a"])
    assert all(np.array_equal(c, want_b) for c in results["b"])


def test_python_runs_while_the_device_works(ctx):
    f = make_frame(256, 256, spp=1)
    rec = bnr.Reconstructor(ctx, 256, 256)
    rec.run(**f)  # pipelines built
    done = threading.Event()
    ticks = 0

    def run():
        rec.run(**f)
        done.set()

    t = threading.Thread(target=run)
    start = time.perf_counter()
    t.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    t.join()
    elapsed = time.perf_counter() - start
    # With the GIL held for the whole call the loop could not run until it returned.
    assert ticks >= 10, f"{ticks} ticks in {elapsed:.3f} s: the GIL was not released"


def test_one_reconstructor_refuses_a_second_thread(ctx):
    f = make_frame(128, 128, spp=1)
    rec = bnr.Reconstructor(ctx, 128, 128)
    want = rec.run(**f).color
    outcomes = []

    def work():
        for _ in range(6):
            try:
                outcomes.append("ok" if np.array_equal(rec.run(**f).color, want) else "wrong")
            except bnr.Error as e:
                outcomes.append("refused" if "two threads at once" in str(e) else f"error: {e}")

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert set(outcomes) <= {"ok", "refused"}, outcomes
    assert outcomes.count("ok") >= 1


def resident_mb():
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    import resource
    return pages * resource.getpagesize() / 2**20


@pytest.mark.skipif(not __import__("os").path.exists("/proc/self/statm"), reason="needs /proc (Linux)")
@pytest.mark.skipif("libasan" in __import__("os").environ.get("LD_PRELOAD", ""),
                    reason="under AddressSanitizer (scripts/test-sanitizers.sh) resident memory is no measure of "
                           "leaks: its allocator keeps freed blocks; LeakSanitizer checks the C++ tests instead")
def test_no_leak_over_200_calls(ctx):
    f = make_frame(128, 128)
    rec = bnr.Reconstructor(ctx, 128, 128)
    for _ in range(10):
        rec.run(**f, debug_layers=True)
    before = resident_mb()
    for _ in range(190):
        r = rec.run(**f, debug_layers=True)
        del r
    grown = resident_mb() - before
    print(f"resident memory after 10 calls {before:.1f} MB, grown by {grown:.2f} MB over 190 more")
    assert grown < 16.0
