#!/usr/bin/env python3
"""Edge and flat regions (docs/analysis.md "Regions"), from the `bnr analyze` JSONs that evaluate.py
keeps in its --work folder: gbuffer_edges (a G-buffer discontinuity within 3 px, METHOD.md's edge
region), radiance_edges (a step of the reference's luminance within 3 px, not a G-buffer edge) and
flat (neither); the three partition the image. JSONs of a bnr analyze without the radiance edges
have only "edge" and "flat", where flat was every pixel that is not a G-buffer edge: they are shown
as gbuffer_edges and "not gbuffer_edges".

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
            if all(all(k in r for k in ("gbuffer_edges", "radiance_edges", "flat")) for r in runs):
                regions = [("flat", "flat"), ("radiance_edges", "radiance_edges"), ("gbuffer_edges", "gbuffer_edges")]
            elif all("edge" in r and "flat" in r for r in runs):  # before the radiance edges
                regions = [("flat", "not gbuffer_edges (old JSON)"), ("edge", "gbuffer_edges")]
            else:
                sys.exit(f"{scene} N={n}: the analyze JSONs have no edge/flat regions (bnr analyze --gbuffer)")
            total_px = runs[0]["all"]["image"]["pixels"]
            mc_all = sum(r["all"]["input"]["mse"] for r in runs)
            for region, label in regions:
                px = runs[0][region]["image"]["pixels"]

                def mean(side, key):
                    v = [r[region][side][key] for r in runs]
                    return None if any(x is None for x in v) else sum(v) / len(v)

                def ratio(key):
                    a, b = mean("image", key), mean("input", key)
                    return "–" if a is None or b is None or b == 0 else f"{a / b:.3f}"

                share_err = sum((r[region]["input"]["mse"] or 0.0) * r[region]["input"]["pixels"] for r in runs) / (
                    mc_all * total_px)
                print(f"| {scene} | {n} | {label} | {100 * px / total_px:.1f}% | {100 * share_err:.1f}% | "
                      f"{ratio('mse')} | {ratio('pmse_s1')} |")


if __name__ == "__main__":
    main()
