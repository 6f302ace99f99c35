#!/usr/bin/env python3
"""The table of tests/bench/ab_bench.sh: reads its rounds' JSON (A-<r>.json, B-<r>.json from
bnr_bench_reconstruct --json) and prints, per configuration, the medians of both builds and the
median of the per-round ratios B / A, for the passes, the levels, the floor and every pass.
Standard library only.
    python3 ab_summary.py NAME_A NAME_B DIR
"""
import json
import statistics
import sys
from pathlib import Path


def load(directory, side):
    runs = []
    r = 1
    while (directory / f"{side}-{r}.json").exists():
        runs.append(json.loads((directory / f"{side}-{r}.json").read_text()))
        r += 1
    return runs


def key(config):
    return (config["width"], config["height"], config["spp"], config["inputs"])


def figures(config):
    out = {"passes": config["passes_ms"], "levels": config["levels_ms"], "floor": config["floor_ms"]}
    out.update(config.get("per_pass_ms", {}))
    return out


def main():
    if len(sys.argv) != 4:
        sys.exit("usage: ab_summary.py NAME_A NAME_B DIR")
    name_a, name_b, directory = sys.argv[1], sys.argv[2], Path(sys.argv[3])
    a, b = load(directory, "A"), load(directory, "B")
    if not a or len(a) != len(b):
        sys.exit(f"ab_summary.py: {directory} holds {len(a)} runs of A and {len(b)} of B; need the same number, at least 1")
    print(f"A = {name_a}\nB = {name_b}\ndevice: {a[0]['device']}; {len(a)} rounds, each build's medians of {a[0]['runs']} runs")
    for config in a[0]["configs"]:
        k = key(config)
        rows = {}
        for run_a, run_b in zip(a, b):
            ca = next((c for c in run_a["configs"] if key(c) == k), None)
            cb = next((c for c in run_b["configs"] if key(c) == k), None)
            if ca is None or cb is None:
                sys.exit(f"ab_summary.py: configuration {k} missing from a round")
            fa, fb = figures(ca), figures(cb)
            for name in list(fa) + [n for n in fb if n not in fa]:
                rows.setdefault(name, ([], []))
                rows[name][0].append(fa.get(name))
                rows[name][1].append(fb.get(name))
        width, height, spp, inputs = k
        print(f"\n{width}x{height}, N = {spp}, {inputs}")
        print(f"| figure (ms) | A median | B median | B / A, median of rounds |")
        print("|---|---|---|---|")
        for name, (va, vb) in rows.items():
            med_a = statistics.median([v for v in va if v is not None]) if any(v is not None for v in va) else None
            med_b = statistics.median([v for v in vb if v is not None]) if any(v is not None for v in vb) else None
            ratios = [y / x for x, y in zip(va, vb) if x is not None and y is not None and x > 0]
            cell = lambda v: "-" if v is None else f"{v:.1f}"
            ratio = f"{statistics.median(ratios):.3f}" if ratios else "-"
            print(f"| {name} | {cell(med_a)} | {cell(med_b)} | {ratio} |")


if __name__ == "__main__":
    main()
