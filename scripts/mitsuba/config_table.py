#!/usr/bin/env python3
"""Side-by-side markdown table of several evaluate.py --json results (one per configuration).

    python3 scripts/mitsuba/config_table.py NAME=eval.json [NAME=eval.json ...]

Per scene and N: the pMSE ratio (sigma = 1 px) and the MSE ratio against plain MC of each
configuration, then the per-N means over the scenes, with the whitened low-frequency fraction, the
mean-luminance change against the MC input and the share of negative pixels of each."""
import json
import sys


def main():
    configs = []
    for arg in sys.argv[1:]:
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


if __name__ == "__main__":
    main()
