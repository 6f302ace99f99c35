#!/usr/bin/env python3
"""Flat and edge regions (METHOD.md: a G-buffer discontinuity within 3 px makes a pixel an edge
pixel), from the `bnr analyze` JSONs that evaluate.py keeps in its --work folder.

    python3 scripts/mitsuba/regions_table.py WORK [--scenes cornell,fog,...]

Per scene, N and region: the region's share of the pixels, its share of plain MC's squared error,
and ours / MC for the MSE and the pMSE (sigma = 1 px; blurred over the whole image, averaged over
the region's pixels). The MSE and pMSE of each method are averaged over the seeds before the ratio,
as in evaluate.py."""
import argparse
import glob
import json
import os
import re
import sys

NAME_RE = re.compile(r"analyze_n(\d+)_s(\d+)\.json$")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("work", help="evaluate.py's --work folder")
    ap.add_argument("--scenes", default="", help="comma-separated (default: every folder in WORK)")
    args = ap.parse_args()
    if not os.path.isdir(args.work):
        sys.exit(f"{args.work}: not a folder (evaluate.py's --work)")
    scenes = [s for s in args.scenes.split(",") if s] or sorted(
        d for d in os.listdir(args.work) if os.path.isdir(os.path.join(args.work, d)))
    if not scenes:
        sys.exit(f"{args.work}: no scene folders")
    print("| scene | N | region | pixels | share of MC's squared error | MSE ratio | pMSE ratio |")
    print("|---|---|---|---|---|---|---|")
    for scene in scenes:
        by_n = {}
        for path in glob.glob(os.path.join(args.work, scene, "analyze_n*_s*.json")):
            m = NAME_RE.search(os.path.basename(path))
            if m:
                with open(path) as fh:
                    by_n.setdefault(int(m.group(1)), []).append(json.load(fh))
        if not by_n:
            sys.exit(f"{os.path.join(args.work, scene)}: no analyze_n*_s*.json (run evaluate.py with --work)")
        for n in sorted(by_n):
            runs = by_n[n]
            if any("edge" not in r or "flat" not in r for r in runs):
                sys.exit(f"{scene} N={n}: the analyze JSONs have no edge/flat regions (bnr analyze --gbuffer)")
            total_px = runs[0]["all"]["image"]["pixels"]
            mc_all = sum(r["all"]["input"]["mse"] for r in runs)
            for region in ("flat", "edge"):
                px = runs[0][region]["image"]["pixels"]

                def mean(side, key):
                    return sum(r[region][side][key] for r in runs) / len(runs)

                share_err = sum(r[region]["input"]["mse"] * r[region]["input"]["pixels"] for r in runs) / (
                    mc_all * total_px)
                print(f"| {scene} | {n} | {region} | {100 * px / total_px:.1f}% | {100 * share_err:.1f}% | "
                      f"{mean('image', 'mse') / mean('input', 'mse'):.3f} | "
                      f"{mean('image', 'pmse_s1') / mean('input', 'pmse_s1'):.3f} |")


if __name__ == "__main__":
    main()
