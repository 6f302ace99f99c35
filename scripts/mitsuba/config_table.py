#!/usr/bin/env python3
"""Side-by-side markdown table of several evaluate.py --json results (one per configuration).

    python3 scripts/mitsuba/config_table.py [--bars] NAME=eval.json [NAME=eval.json ...]
    python3 scripts/mitsuba/config_table.py --bars11 [--scenes a,b] [--held-out c,d] NAME=eval.json [...]

Per scene and N: the pMSE ratio (sigma = 1 px) and the MSE ratio against plain MC of each
configuration, then the per-N means over the scenes, with the whitened low-frequency fraction, the
mean-luminance change against the MC input and the share of negative pixels of each.
--bars adds, for the first configuration, every scene and N against the bars of issue 4
(docs/results.md): pMSE ratio, MSE ratio, MSE ratio outside the emitters, whitened LF, energy and
negative pixels, and a line per bar saying whether it is met.

--bars11 prints instead, for every configuration, the bars of issue 11, each with its measured value
and met / NOT met, evaluated over a group of scenes. A case is one scene, seed and N (one frame of
evaluate.py's per_frame); "every case" bars take the worst frame, and the means are means over the
FRAMES of the group (every seed of every scene counts once). --scenes a,b,... sets the group (default:
every scene in the JSON); --held-out c,d,... evaluates the held-out scenes and the other scenes
as two separate groups (e.g. scenes never used for tuning against the ones that were); --held-out
suite is the split of scripts/mitsuba/SUITE.md (held out: fog, textures, gap, dof; those of them in
the JSON). The bars:
  - pMSE ratio <= 1.0 in every case, N = 1 included;
  - N = 4: mean pMSE ratio <= 0.40, every case <= 0.85; N = 16: mean <= 0.55, every case <= 0.95;
    N = 64: mean <= 0.85;
  - MSE ratio <= 1.05 in every case; outside the emitters within [0.85, 1.10] in every case; in the
    flat region and near radiance-only edges <= 1.5 in every case, near G-buffer edges <= 1.25;
  - energy: in no frame is the output more than 0.3 % of the reference's mean luminance farther from
    it than MC (evaluate.py's energy_vs_ref_excess <= 0.003);
  - whitened LF <= 0.7 at N = 4 (mean over the frames); negative pixels <= 0.1 % in every case.
A bar with no case in the group (e.g. no N = 64 frames, or an evaluation without the region keys of
a newer evaluate.py) is reported as "not evaluated"; a case whose ratio is undefined (an empty
region) is left out of that bar."""
import argparse
import json
import math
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


# ---- issue 11 ------------------------------------------------------------------------------------

SUITE_HELD_OUT = ["fog", "textures", "gap", "dof"]  # scripts/mitsuba/SUITE.md, "The split, by scene"

def _finite(v):
    return v is not None and isinstance(v, (int, float)) and not math.isnan(v)


def _frame_ratio(f, key):
    """A frame's ratio ours / MC: evaluate.py's per-frame <key>_ratio, else from its metrics."""
    v = f.get(key + "_ratio")
    if v is None and key in f.get("ours", {}) and key in f.get("mc", {}):
        mc = f["mc"][key]
        v = f["ours"][key] / mc if _finite(mc) and mc != 0 else None
    return v if _finite(v) else None


def _excess(f):
    v = f.get("energy_vs_ref_excess")
    if v is None and "energy_ref" in f.get("ours", {}) and "energy_ref" in f.get("mc", {}):
        v = abs(f["ours"]["energy_ref"]) - abs(f["mc"]["energy_ref"])  # the same quantity
    return v if _finite(v) else None


def cases(d, scenes):
    """[(scene, frame name, frame dict)] of the scenes, in order."""
    out = []
    for s in scenes:
        sd = d["scenes"].get(s)
        if sd is None:
            sys.exit(f"config_table.py: scene '{s}' is not in the evaluation (has {', '.join(d['scenes'])})")
        for name, f in sorted(sd.get("per_frame", {}).items(), key=lambda kv: (kv[1]["n"], kv[1]["seed"])):
            out.append((s, name, f))
    return out


def _case_name(s, f):
    return f"{s} N={f['n']} s{f['seed']}"


def bars11_rows(d, scenes):
    """[(bar, measured, met: True / False / None = not evaluated, failing cases)]."""
    cs = cases(d, scenes)
    rows = []

    def every(label, value, ok, ns=None, fmt="{:.3f}"):
        vals = [(value(f), s, f) for s, _, f in cs if ns is None or f["n"] in ns]
        vals = [(v, s, f) for v, s, f in vals if v is not None]
        if not vals:
            rows.append((label, "no case", None, []))
            return
        bad = [(v, s, f) for v, s, f in vals if not ok(v)]
        lo = min(vals, key=lambda t: t[0])
        hi = max(vals, key=lambda t: t[0])
        measured = (f"worst {fmt.format(hi[0])} ({_case_name(hi[1], hi[2])}), best {fmt.format(lo[0])}; "
                    f"{len(vals)} case{'s' if len(vals) != 1 else ''}")
        rows.append((label, measured, not bad, [f"{_case_name(s, f)}: {fmt.format(v)}" for v, s, f in bad]))

    def mean(label, value, ok, n, fmt="{:.3f}"):
        vals = [value(f) for _, _, f in cs if f["n"] == n]
        vals = [v for v in vals if v is not None]
        if not vals:
            rows.append((label, "no case", None, []))
            return
        m = sum(vals) / len(vals)
        rows.append((label, f"{fmt.format(m)} over {len(vals)} frame{'s' if len(vals) != 1 else ''}", ok(m), []))

    pm = lambda f: _frame_ratio(f, "pmse")  # noqa: E731
    every("pMSE ratio <= 1.0 in every case (every N, N = 1 included)", pm, lambda v: v <= 1.0)
    mean("N = 4: mean pMSE ratio <= 0.40", pm, lambda v: v <= 0.40, 4)
    every("N = 4: pMSE ratio <= 0.85 in every case", pm, lambda v: v <= 0.85, ns={4})
    mean("N = 16: mean pMSE ratio <= 0.55", pm, lambda v: v <= 0.55, 16)
    every("N = 16: pMSE ratio <= 0.95 in every case", pm, lambda v: v <= 0.95, ns={16})
    mean("N = 64: mean pMSE ratio <= 0.85", pm, lambda v: v <= 0.85, 64)
    every("MSE ratio <= 1.05 in every case", lambda f: _frame_ratio(f, "mse"), lambda v: v <= 1.05)
    every("MSE ratio outside the emitters in [0.85, 1.10] in every case", lambda f: _frame_ratio(f, "mse_out"),
          lambda v: 0.85 <= v <= 1.10)
    every("MSE ratio in the flat region <= 1.5 in every case", lambda f: _frame_ratio(f, "mse_flat"),
          lambda v: v <= 1.5)
    every("MSE ratio near radiance-only edges <= 1.5 in every case",
          lambda f: _frame_ratio(f, "mse_radiance_edges"), lambda v: v <= 1.5)
    every("MSE ratio near G-buffer edges <= 1.25 in every case", lambda f: _frame_ratio(f, "mse_gbuffer_edges"),
          lambda v: v <= 1.25)
    every("energy: no frame more than 0.3% of mean Y(ref) farther from the reference than MC", _excess,
          lambda v: v <= 0.003, fmt="{:+.3%}")
    mean("N = 4: mean whitened LF <= 0.7", lambda f: f.get("ours", {}).get("wlf") if _finite(
        f.get("ours", {}).get("wlf")) else None, lambda v: v <= 0.7, 4)
    every("negative pixels <= 0.1% in every case", lambda f: f.get("ours", {}).get("neg"),
          lambda v: v <= 0.001, fmt="{:.3%}")
    return rows


def print_bars11(name, d, group, scenes):
    rows = bars11_rows(d, scenes)
    frames = len(cases(d, scenes))
    print()
    print(f"Bars of issue 11, {name}, {group}: {', '.join(scenes)} ({frames} frames)")
    print()
    print("| bar | measured | met |")
    print("|---|---|---|")
    for label, measured, ok, _ in rows:
        print(f"| {label} | {measured} | {'not evaluated' if ok is None else 'met' if ok else 'NOT met'} |")
    met = sum(1 for r in rows if r[2] is True)
    evaluated = sum(1 for r in rows if r[2] is not None)
    print()
    print(f"{met} of {evaluated} evaluated bars met ({len(rows) - evaluated} not evaluated).")
    for label, _, ok, bad in rows:
        if ok is False and bad:
            more = f" and {len(bad) - 8} more" if len(bad) > 8 else ""
            print(f"- NOT met, {label}: {'; '.join(bad[:8])}{more}")
    return met == evaluated


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("configs", nargs="*", metavar="NAME=eval.json")
    ap.add_argument("--bars", action="store_true", help="the bars of issue 4 for the first configuration")
    ap.add_argument("--bars11", action="store_true", help="the bars of issue 11 for every configuration")
    ap.add_argument("--scenes", default="", help="--bars11: the scenes to evaluate (default: all)")
    ap.add_argument("--held-out", default="",
                    help="--bars11: these scenes form the held-out group, the others (of --scenes) a second one; "
                         "'suite': SUITE.md's held-out half")
    args = ap.parse_args()
    configs = []
    for arg in args.configs:
        if "=" not in arg:
            sys.exit(f"config_table.py: expected NAME=eval.json, got '{arg}'\n\n{__doc__}")
        name, path = arg.split("=", 1)
        with open(path) as f:
            configs.append((name, json.load(f)))
    if not configs:
        sys.exit(__doc__)
    if args.bars11:
        for name, d in configs:
            scenes = [s for s in args.scenes.split(",") if s] or list(d["scenes"])
            if args.held_out == "suite":
                held = [s for s in SUITE_HELD_OUT if s in scenes]
            else:
                held = [s for s in args.held_out.split(",") if s]
            unknown = [s for s in held if s not in d["scenes"]]
            if unknown:
                sys.exit(f"config_table.py: held-out scene(s) {', '.join(unknown)} not in {name} "
                         f"(has {', '.join(d['scenes'])})")
            if held:
                groups = [("held-out scenes", held), ("other scenes", [s for s in scenes if s not in held])]
            else:
                groups = [("scenes", scenes)]
            for group, ss in groups:
                if ss:
                    print_bars11(name, d, group, ss)
        return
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
    if args.bars:
        bars(*configs[0])


if __name__ == "__main__":
    main()
