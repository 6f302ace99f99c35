#!/usr/bin/env python3
"""The tuning and held-out halves of the suite side by side (docs/results.md, "The wider suite").

    python3 scripts/mitsuba/halves_table.py NEW=eval.json OLD=eval.json [--held-out suite|a,b]

For each half (SUITE.md's split; the held-out half printed second, never averaged with the tuning
half) and each scene and N: the pMSE ratio of the first configuration and of the second, then the
first one's MSE ratio, MSE ratio in the flat region, whitened LF and its worst frame's energy excess
against the reference (how much farther from the reference than MC, % of the reference's mean).
The mean rows are over frames (every seed of every scene counts once), like config_table.py --bars11.
"""
import argparse
import json
import re
from pathlib import Path

HERE = Path(__file__).resolve().parent


def held_out_suite():
    text = (HERE / "SUITE.md").read_text()
    m = re.search(r"\*\*held-out\*\* \| ([^|]+) \|", text)
    if not m:
        raise SystemExit("SUITE.md: no held-out row")
    return [s.strip() for s in m.group(1).split(",")]


def frames(d, scene, n):
    return [r for r in d["scenes"][scene]["per_frame"].values() if int(r["n"]) == n]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("configs", nargs=2, metavar="NAME=eval.json")
    ap.add_argument("--held-out", default="suite", help="'suite' (SUITE.md) or comma-separated scenes")
    a = ap.parse_args()
    (name_a, path_a), (name_b, path_b) = (c.split("=", 1) for c in a.configs)
    da, db = json.loads(Path(path_a).read_text()), json.loads(Path(path_b).read_text())
    held = held_out_suite() if a.held_out == "suite" else a.held_out.split(",")
    scenes = [s for s in da["scenes"] if s in db["scenes"]]
    for title, group in (("tuning half", [s for s in scenes if s not in held]),
                         ("held-out half", [s for s in scenes if s in held])):
        if not group:
            continue
        print(f"\n**{title}** ({', '.join(group)})\n")
        print(f"| scene | N | pMSE ratio {name_a} | pMSE ratio {name_b} | MSE ratio | MSE flat | wLF | "
              "energy excess, worst frame |")
        print("|---|---|---|---|---|---|---|---|")
        ns = sorted({int(r["n"]) for s in group for r in da["scenes"][s]["per_frame"].values()})
        for n in ns:
            all_a, all_b = [], []
            for s in group:
                fa, fb = frames(da, s, n), frames(db, s, n)
                all_a += fa
                all_b += fb
                pa = sum(r["pmse_ratio"] for r in fa) / len(fa)
                pb = sum(r["pmse_ratio"] for r in fb) / len(fb)
                mse = sum(r["mse_ratio"] for r in fa) / len(fa)
                flat = sum(r.get("mse_flat_ratio", float("nan")) for r in fa) / len(fa)
                wlf = sum(r["ours"]["wlf"] for r in fa) / len(fa)
                ex = max(r["energy_vs_ref_excess"] for r in fa)
                print(f"| {s} | {n} | {pa:.3f} | {pb:.3f} | {mse:.3f} | {flat:.2f} | {wlf:.2f} | {100 * ex:+.2f}% |")
            pa = sum(r["pmse_ratio"] for r in all_a) / len(all_a)
            pb = sum(r["pmse_ratio"] for r in all_b) / len(all_b)
            worst = max(r["pmse_ratio"] for r in all_a)
            print(f"| **mean** ({len(all_a)} frames; worst {worst:.3f}) | {n} | **{pa:.3f}** | {pb:.3f} | | | | |")


if __name__ == "__main__":
    main()
