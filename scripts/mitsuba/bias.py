#!/usr/bin/env python3
"""Bias of bnr over many seeds (METHOD.md "Bias"): the mean error over K independent frames at one
N, blurred by g (sigma = 1 px), against plain MC's per-frame pMSE.

    python3 scripts/mitsuba/bias.py [--renders /work/renders] [--scenes cornell,fog,...] [--n 4]
                                    [--seeds 16] [--json bias.json]

Seeds 0..3 are the suite's frames (<scene>/frame_n<N>_s<k>.exr, render_scenes.py); seeds 4..K-1
are rendered the first time into <scene>/bias/frame_n<N>_s<k>.exr with the same integrator and seed
scheme (Mitsuba 3). Every frame is reconstructed by `bnr reconstruct` with its defaults and both
emission inputs, into <scene>/bias/out_n<N>_s<k>.exr (an existing output is reused only with
--reuse).

Per scene, with e_k the luminance error of frame k against the reference and g the blur:
  bias_raw    = mean_px (g * mean_k e_k)^2
  bias        = (K bias_raw - mean_k mean_px (g * e_k)^2) / (K - 1)   (the seeds' noise removed:
                E[mean_k e_k]^2 = b^2 + s^2 / K, E[e_k^2] = b^2 + s^2)
both for bnr and for plain MC, over MC's per-frame pMSE. Plain MC is unbiased: its `bias` is the
reference's own error (and the estimate's noise), the floor to read bnr's against."""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
import render_scenes as rs  # noqa: E402  (sets up Mitsuba's LLVM)

from evaluate import LUM, gaussian_blur  # noqa: E402  (the suite's g; evaluate.py loads Mitsuba lazily)


def blur(x):
    return gaussian_blur(x, 1.0)


def luminance_of(path):
    ch = rs.read_exr(path)
    missing = [c for c in "RGB" if c not in ch]
    if missing:
        raise SystemExit(f"{path}: no channel {', '.join(missing)}")
    y = np.stack([ch[c].astype(np.float64) for c in "RGB"], -1) @ LUM
    if not np.isfinite(y).all():
        raise SystemExit(f"{path}: {int((~np.isfinite(y)).sum())} non-finite pixels")
    return y


def render_frame(name, n, seed_index, path, cache):
    """One frame as render_scenes.py renders the suite's: moments and both emission channels."""
    if "scene" not in cache:
        info = json.load(open(os.path.join(os.path.dirname(os.path.dirname(path)), "info.json")))
        sd, inner = rs.scene_dict(name, info["size"])
        cache["scene"] = rs.mi.load_dict({**sd, "integrator": rs.moment_integrator(inner, True)})
    seed = rs.mitsuba_seed("frame", n, seed_index)
    _, _, m1, m2, em = rs.render_moments(cache["scene"], n, seed, emission=True)
    rs.write_exr(path, np.concatenate([m1, m2, em["e"], em["cross"]], -1),
                 rs.FRAME_CHANNELS + rs.EMISSION_CHANNELS)
    return seed


def reconstruct(frame, gbuffer, n, out, exe):
    tmp = out + ".tmp.exr"
    p = subprocess.run([exe, "reconstruct", "--input", frame, "--gbuffer", gbuffer, "--spp", str(n), "-o", tmp],
                       capture_output=True, text=True)
    if p.returncode != 0 or not os.path.exists(tmp):
        raise SystemExit(f"bnr reconstruct failed ({p.returncode}) on {frame}:\n{p.stdout}{p.stderr}")
    os.replace(tmp, out)


def scene_bias(args, name):
    sdir = os.path.join(args.renders, name)
    bdir = os.path.join(sdir, "bias")
    os.makedirs(bdir, exist_ok=True)
    gbuffer = os.path.join(sdir, "gbuffer.exr")
    ref = luminance_of(os.path.join(sdir, "reference.exr"))
    cache, seeds = {}, {}
    e_mc, e_ours = [], []
    t = time.time()
    for k in range(args.seeds):
        frame = os.path.join(sdir, f"frame_n{args.n}_s{k}.exr")
        if not os.path.exists(frame):
            frame = os.path.join(bdir, f"frame_n{args.n}_s{k}.exr")
            if not os.path.exists(frame):
                seeds[k] = render_frame(name, args.n, k, frame, cache)
        out = os.path.join(bdir, f"out_n{args.n}_s{k}.exr")
        if not (args.reuse and os.path.exists(out)):
            reconstruct(frame, gbuffer, args.n, out, args.bnr)
        e_mc.append(luminance_of(frame) - ref)
        e_ours.append(luminance_of(out) - ref)
    k = args.seeds
    pmse_mc = float(np.mean([np.mean(blur(e) ** 2) for e in e_mc]))
    r = {"frames": k, "n": args.n, "rendered_seeds": seeds, "pmse_mc_per_frame": pmse_mc,
         "time_s": round(time.time() - t, 1)}
    for label, es in (("mc", e_mc), ("ours", e_ours)):
        raw = float(np.mean(blur(np.mean(es, 0)) ** 2))
        per_frame = float(np.mean([np.mean(blur(e) ** 2) for e in es]))
        bias = (k * raw - per_frame) / (k - 1)
        r[label] = {"bias_raw": raw, "bias": bias, "pmse_per_frame": per_frame,
                    "bias_raw_over_mc_pmse": raw / pmse_mc, "bias_over_mc_pmse": bias / pmse_mc}
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--renders", default="/work/renders", help="render_scenes.py's --out")
    ap.add_argument("--scenes", default=",".join(rs.SCENES))
    ap.add_argument("--n", type=int, default=4, help="the sample count N (default 4)")
    ap.add_argument("--seeds", type=int, default=16, help="frames K, seeds 0..K-1 (default 16, >= 2)")
    ap.add_argument("--bnr", default=os.path.join(REPO, "build/examples/cli/bnr"))
    ap.add_argument("--reuse", action="store_true", help="reuse existing reconstructions")
    ap.add_argument("--json", default="", help="write the results here")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    args = ap.parse_args()
    if args.seeds < 2:
        ap.error("--seeds must be >= 2")
    if args.n not in rs.FRAME_SPPS:
        ap.error(f"--n must be one of {rs.FRAME_SPPS}")
    if not os.path.exists(args.bnr):
        ap.error(f"{args.bnr}: no bnr CLI (build it first)")
    try:
        rs.mi.set_variant(args.variant)
    except Exception as e:  # no usable libLLVM
        print(f"variant {args.variant} unavailable ({e}); using scalar_rgb", file=sys.stderr)
        rs.mi.set_variant("scalar_rgb")
    rs.register_plugins()
    results = {}
    print(f"| scene | N | frames | MC pMSE per frame | bias, MC (reference noise) | bias, ours | "
          f"bias raw, MC / ours |\n|---|---|---|---|---|---|---|")
    for name in [s.strip() for s in args.scenes.split(",") if s.strip()]:
        r = scene_bias(args, name)
        results[name] = r
        print(f"| {name} | {r['n']} | {r['frames']} | {r['pmse_mc_per_frame']:.3e} | "
              f"{r['mc']['bias_over_mc_pmse']:+.4f} | {r['ours']['bias_over_mc_pmse']:+.4f} | "
              f"{r['mc']['bias_raw_over_mc_pmse']:.4f} / {r['ours']['bias_raw_over_mc_pmse']:.4f} |", flush=True)
    if args.json:
        tmp = args.json + ".tmp"
        with open(tmp, "w") as fh:
            json.dump(results, fh, indent=1)
        os.replace(tmp, args.json)


if __name__ == "__main__":
    main()
