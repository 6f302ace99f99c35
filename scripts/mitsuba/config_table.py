#!/usr/bin/env python3
"""Side-by-side markdown table of several evaluate.py --json results (one per configuration).

    python3 scripts/mitsuba/config_table.py [--bars] NAME=eval.json [NAME=eval.json ...]

Per scene and N: the pMSE ratio (sigma = 1 px) and the MSE ratio against plain MC of each
configuration, then the per-N means over the scenes, with the whitened low-frequency fraction, the
mean-luminance change against the MC input and the share of negative pixels of each.
--bars adds, for the first configuration, every scene and N against the bars of issue 4
(docs/results.md): pMSE ratio, MSE ratio, MSE ratio outside the emitters, whitened LF, energy and
negative pixels, and a line per bar saying whether it is met."""
import json
import sys


def ref_energy(r):
    if "energy_ref_mc" not in r:
        return "–"
    return f"{100 * r['energy_ref_mc']:+.2f}% / {100 * r['energy_ref_ours']:+.2f}%"


def worst_frame(r):
    return f"{100 * r['energy_worst_frame_ours']:+.2f}%" if "energy_worst_frame_ours" in r else "–"


def add_worst_frames(d):
    """energy_worst_frame_ours from the per-frame results, for JSONs written before evaluate.py kept it."""
    for sd in d["scenes"].values():
        for n, r in sd["per_n"].items():
            frames = [f["ours"]["energy"] for f in sd.get("per_frame", {}).values() if str(f["n"]) == n]
            if "energy_worst_frame_ours" not in r and frames:
                r["energy_worst_frame_ours"] = max(frames, key=abs)


def bars(name, d):
    add_worst_frames(d)
    scenes = list(d["scenes"].keys())
    ns = sorted(d["mean_over_scenes"].keys(), key=int)
    print()
    print(f"Bars, {name}:")
    print()
    print("| scene | N | frames | pMSE ratio | MSE ratio | MSE ratio outside emitters | wLF ours | energy ours "
          "(mean / worst frame) | mean Y vs reference: MC / ours | neg. px ours |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for n in ns:
        for s in scenes:
            r = d["scenes"][s]["per_n"].get(n)
            if r is None:
                continue
            print(f"| {s} | {n} | {r['frames']} | {r['pmse_ratio']:.3f} | {r['mse_ratio']:.3f} | {r['mse_out_ratio']:.3f} | "
                  f"{r['wlf_ours']:.3f} | {100 * r['energy_ours']:+.2f}% / {worst_frame(r)} | {ref_energy(r)} | "
                  f"{100 * r['neg_ours']:.2f}% |")
    rows = [(s, n, d["scenes"][s]["per_n"][n]) for n in ns for s in scenes if n in d["scenes"][s]["per_n"]]
    mean = d["mean_over_scenes"]

    def check(label, ok, detail):
        print(f"- {'met' if ok else 'NOT met'}: {label} ({detail})")

    print()
    if "4" in mean:
        at4 = [r for s, n, r in rows if n == "4"]
        check("N = 4: mean pMSE ratio <= 0.35", mean["4"]["pmse_ratio"] <= 0.35, f"{mean['4']['pmse_ratio']:.3f}")
        check("N = 4: every scene's pMSE ratio <= 0.6", max(r["pmse_ratio"] for r in at4) <= 0.6,
              f"worst {max(r['pmse_ratio'] for r in at4):.3f}")
        check("N = 4: mean whitened LF <= 0.7", mean["4"]["wlf_ours"] <= 0.7, f"{mean['4']['wlf_ours']:.3f}")
    if "16" in mean:
        check("N = 16: mean pMSE ratio <= 0.5", mean["16"]["pmse_ratio"] <= 0.5, f"{mean['16']['pmse_ratio']:.3f}")
    if "64" in mean:
        w = max(r["pmse_ratio"] for s, n, r in rows if n == "64")
        check("N = 64: every scene's pMSE ratio <= 1.0", w <= 1.0, f"worst {w:.3f}")
    w = max(r["mse_ratio"] for _, _, r in rows)
    check("MSE ratio <= 1.05 in every scene at every N", w <= 1.05, f"worst {w:.3f}")
    lo = min(r["mse_out_ratio"] for _, _, r in rows)
    hi = max(r["mse_out_ratio"] for _, _, r in rows)
    check("MSE ratio outside the emitters in [0.85, 1.10] everywhere", lo >= 0.85 and hi <= 1.10, f"{lo:.3f} to {hi:.3f}")
    e = max(abs(r["energy_ours"]) for _, _, r in rows)
    if all("energy_worst_frame_ours" in r for _, _, r in rows):  # per frame, the stricter reading
        f = max(abs(r["energy_worst_frame_ours"]) for _, _, r in rows)
        check("mean luminance within 0.5% of the MC input", max(e, f) <= 0.005,
              f"worst mean over the seeds {100 * e:.2f}%, worst single frame {100 * f:.2f}%")
    else:
        check("mean luminance within 0.5% of the MC input", e <= 0.005, f"worst {100 * e:.2f}%")
    ng = max(r["neg_ours"] for _, _, r in rows)
    check("at most 0.1% negative pixels", ng <= 0.001, f"worst {100 * ng:.3f}%")


def main():
    configs = []
    show_bars = "--bars" in sys.argv[1:]
    for arg in [a for a in sys.argv[1:] if a != "--bars"]:
        if arg in ("-h", "--help"):
            print(__doc__)
            return
        if "=" not in arg:
            sys.exit(f"config_table.py: expected NAME=eval.json, got '{arg}'\n\n{__doc__}")
        name, path = arg.split("=", 1)
        with open(path) as f:
            configs.append((name, json.load(f)))
    if not configs:
        sys.exit(__doc__)
    scenes = list(configs[0][1]["scenes"].keys())
    ns = sorted(configs[0][1]["mean_over_scenes"].keys(), key=int)
    head = " | ".join(f"{n} pMSE / MSE" for n, _ in configs)
    print(f"| scene | N | {head} |")
    print("|---|---|" + "---|" * len(configs))
    for n in ns:
        for s in scenes:
            cells = []
            for _, d in configs:
                r = d["scenes"][s]["per_n"].get(n)
                cells.append("–" if r is None else f"{r['pmse_ratio']:.3f} / {r['mse_ratio']:.3f}")
            print(f"| {s} | {n} | " + " | ".join(cells) + " |")
    print()
    print("| N | configuration | mean pMSE ratio | worst pMSE ratio | mean MSE ratio | worst MSE ratio | wLF ours (MC ≈ 1) | "
          "energy ours | neg. px ours |")
    print("|---|---|---|---|---|---|---|---|---|")
    for n in ns:
        for name, d in configs:
            m = d["mean_over_scenes"][n]
            print(f"| {n} | {name} | {m['pmse_ratio']:.3f} | {m['worst_pmse_ratio']:.3f} | {m['mse_ratio']:.3f} | "
                  f"{m['worst_mse_ratio']:.3f} | {m['wlf_ours']:.3f} | {100 * m['energy_ours']:+.2f}% | "
                  f"{100 * m['neg_ours']:.2f}% |")
    if show_bars:
        bars(*configs[0])


if __name__ == "__main__":
    main()
