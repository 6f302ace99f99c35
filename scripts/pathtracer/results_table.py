#!/usr/bin/env python3
"""Markdown tables from the metrics.json files that scripts/pathtracer/run_all.sh leaves in OUT.

For every scene and N: MC, BNDS, ours (bnr with the emission inputs) and ours without them, with
MSE, pMSE (sigma = 1 px) and LF(0.25) as ratios to MC, MC's absolute values, the share of pixels
with a negative channel and the mean luminance against MC's."""
import json
import os
import sys

SCENES = ("cornell", "fog", "caustics", "textures")


def load(path):
    with open(path) as f:
        data = json.load(f)
    return {(r["n"], r["method"]): r for r in data["rows"]}, data


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "pt-results"
    print("| scene | N | MC MSE | MC pMSE | MC LF(0.25) | BNDS MSE / pMSE / LF | ours MSE / pMSE / LF | "
          "ours, no emission inputs, MSE / pMSE / LF | neg. px ours | energy ours |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for scene in SCENES:
        on_path = os.path.join(out, f"{scene}_emission_on", "metrics.json")
        off_path = os.path.join(out, f"{scene}_emission_off", "metrics.json")
        if not os.path.exists(on_path):
            continue
        on, info = load(on_path)
        off = load(off_path)[0] if os.path.exists(off_path) else {}
        for n in sorted({k[0] for k in on}):
            mc = on[(n, "mc")]

            def ratios(r):
                return "{:.3f} / {:.3f} / {:.3f}".format(r["mse"] / mc["mse"], r["pmse_s1"] / mc["pmse_s1"],
                                                         r["lf_025"] / mc["lf_025"])
            ours = on[(n, "ours")]
            no_em = ratios(off[(n, "ours")]) if (n, "ours") in off else "–"
            print(f"| {scene} | {n} | {mc['mse']:.4g} | {mc['pmse_s1']:.4g} | {mc['lf_025']:.3f} | "
                  f"{ratios(on[(n, 'bnds')])} | {ratios(ours)} | {no_em} | {100 * ours['negative_fraction']:.2f}% | "
                  f"{100 * ours['energy']:+.2f}% |")


if __name__ == "__main__":
    main()
