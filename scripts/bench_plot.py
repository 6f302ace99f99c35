#!/usr/bin/env python3
"""Plots of tests/bench/bnr_bench_reconstruct's JSON files (docs/benchmarks.md).

  python3 scripts/bench_plot.py --out docs/img docs/bench/lavapipe_256.json docs/bench/lavapipe_1080p.json ...

Writes bench_time_vs_n.png (the passes' GPU time against N at each size, with the floor and the
trivial pass), bench_time_vs_pixels.png (at N = 4, against the pixel count) and
bench_passes_1080p_n4.png (where the time goes at 1920x1080, N = 4). Needs matplotlib.
"""
import argparse
import json
import os
import sys


def finish_log_axes(ax, xlabel, ylabel, title):
    """A log-scale y axis with labels, a small title, a grid and the legend."""
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)

def load(paths):
    configs, devices = [], set()
    for p in paths:
        with open(p) as f:
            d = json.load(f)
        devices.add(d["device"])
        for c in d["configs"]:
            c = dict(c)
            c["device"] = d["device"]
            configs.append(c)
    return configs, devices


def colour(name):
    """One colour per kind of pass."""
    for i, key in enumerate(["trial", "risk", "level", "prepare", "remap", "balance", "load"]):
        if key in name:
            return "C%d" % i
    return "C7"


def save(fig, out, name):
    path = os.path.join(out, name)
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    os.replace(tmp, path)
    print("wrote", path)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("json", nargs="+")
    ap.add_argument("--out", default="docs/img")
    a = ap.parse_args()
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        sys.exit("bench_plot.py: matplotlib is needed (pip install matplotlib)")
    configs, devices = load(a.json)
    if not configs:
        sys.exit("bench_plot.py: no configurations in " + ", ".join(a.json))
    device = "; ".join(sorted(devices))
    os.makedirs(a.out, exist_ok=True)

    # Time against N, one line per size and input set.
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    groups = {}
    for c in configs:
        groups.setdefault((c["width"], c["height"], c["inputs"]), []).append(c)
    for (w, h, inputs), cs in sorted(groups.items()):
        cs = sorted(cs, key=lambda c: c["spp"])
        if len(cs) < 2:
            continue
        ax.plot([c["spp"] for c in cs], [c["passes_ms"] for c in cs], "o-", label=f"{w}x{h} {inputs}: passes")
        ax.plot([c["spp"] for c in cs], [c["floor_ms"] for c in cs], "k:", lw=1)
        ax.plot([c["spp"] for c in cs], [c["trivial_pass_ms"] for c in cs], "k--", lw=1)
    ax.set_xscale("log", base=2)
    finish_log_axes(ax, "N (samples per pixel)", "GPU time of the passes (ms)",
                    "bnr passes against N (dotted: floor, dashed: trivial pass)\n" + device)
    save(fig, a.out, "bench_time_vs_n.png")

    # Time against pixels at N = 4.
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for inputs in sorted({c["inputs"] for c in configs}):
        cs = sorted((c for c in configs if c["spp"] == 4 and c["inputs"] == inputs), key=lambda c: c["width"] * c["height"])
        if not cs:
            continue
        px = [c["width"] * c["height"] / 1e6 for c in cs]
        ax.plot(px, [c["passes_ms"] for c in cs], "o-", label=f"passes, {inputs}")
        ax.plot(px, [c["run_wall_ms"] for c in cs], "s--", label=f"run (wall), {inputs}")
    cs = sorted((c for c in configs if c["spp"] == 4), key=lambda c: c["width"] * c["height"])
    ax.plot([c["width"] * c["height"] / 1e6 for c in cs], [c["floor_ms"] for c in cs], "k:", label="floor (host copy)")
    ax.plot([c["width"] * c["height"] / 1e6 for c in cs], [c["trivial_pass_ms"] for c in cs], "k--", label="trivial pass")
    ax.set_xscale("log")
    finish_log_axes(ax, "megapixels", "ms", "N = 4 against the image size\n" + device)
    save(fig, a.out, "bench_time_vs_pixels.png")

    # Where the time goes at 1080p, N = 4.
    pick = [c for c in configs if c["width"] == 1920 and c["height"] == 1080 and c["spp"] == 4]
    if pick:
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        for i, c in enumerate(pick):
            left = 0.0
            for name, ms in c["per_pass_ms"].items():
                ax.barh(i, ms, left=left, color=colour(name), edgecolor="white")
                if ms > 0.04 * c["gpu_total_ms"]:
                    ax.text(left + ms / 2, i, name.replace("level ", "L"), ha="center", va="center", fontsize=7)
                left += ms
        ax.set_yticks(range(len(pick)), [c["inputs"] for c in pick])
        ax.set_xlabel("GPU ms (upload, passes, download)")
        ax.set_title("1920x1080, N = 4, per pass\n" + device, fontsize=9)
        save(fig, a.out, "bench_passes_1080p_n4.png")


if __name__ == "__main__":
    main()
