#!/usr/bin/env python3
"""Evaluate bnr (or a stand-in) on the Mitsuba renders made by render_scenes.py.

For every scene in RENDERS/<scene>/ and every frame_n<N>_s<seed>.exr this runs the reconstruction
command, then scores it with `bnr analyze` (--analyze; numpy's implementation below must agree with
its pixel metrics to float precision), against reference.exr, the
error of the luminance
Y = 0.2126 R + 0.7152 G + 0.0722 B of the plain MC input ("mc") and of the output ("ours"):

  mse       mean[e^2],                e = Y(image) - Y(reference)
  pmse      mean[(g * e)^2],          g a Gaussian of std 1 px (also 1.48 and 2 px in the JSON):
                                      taps out to ceil(4 sigma), normalised, clamp-to-edge border
  lf25      LF(0.25): the share of the error's power at 0 < |f| < 0.25 cycles/px, from the
            periodograms of 64x64 non-overlapping tiles (each tile's mean removed), pooled over the
            tiles (sum of the tiles' power spectra). White noise: 0.196.
  wlf       whitened LF (METHOD.md): e / sigma_MC(x), sigma_MC = sum_c L_c sqrt((m2_c - mean_c^2)/N)
            from the reference's moments; Welch periodogram on 64x64 tiles, 50% overlap, periodic
            Hann window, image mean removed; share of the power at |f| < 0.125 cycles/px divided by
            the same share for white noise. Plain MC ~ 1, blue << 1, blotchy > 1.
  energy    mean Y(output) / mean Y(MC input) - 1 (0 for MC by definition)
  neg       fraction of pixels with a negative channel

Ratios are ours / mc. Where several seeds exist at one N (N = 4: seeds 0..3), the mse and pmse
of each method are averaged over the seeds before the ratio is taken, and the other metrics are
averaged. The row "mean" averages the per-scene values (ratios included) over the scenes.

The reconstruction command is a template with {input}, {gbuffer}, {spp}, {output} (and {scene},
{seed}); --extra is appended to it (split like a shell would). --identity replaces it with a copy of
the MC input, which must give ratios of exactly 1 (a self-test of this script).

Emission inputs: render_scenes.py writes emission.R/G/B and m2.emission.R/G/B into the frames and
emission.R/G/B into the G-buffer; bnr finds them by name. By default the files are passed as they
are (with emission); --no-emission passes copies without those channels (written once per run under
<work>/<scene>/no_emission/, every other channel bit for bit), so the two runs differ only in the
emission inputs. The lines of the command's output that mention "emission" are kept in the JSON.
"""

import argparse
import glob
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import time

import numpy as np

REPO = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
DEFAULT_CMD = ("build/examples/cli/bnr reconstruct --input {input} --gbuffer {gbuffer} "
               "--spp {spp} -o {output}")
LUM = np.array([0.2126, 0.7152, 0.0722])
FRAME_RE = re.compile(r"frame_n(\d+)_s(\d+)\.exr$")
EMISSION_RE = re.compile(r"^(m2\.)?emission\.")  # emission.R/G/B, m2.emission.R/G/B
# "emission" in the command's output, but not inside a path (.../no_emission/..., bnr_noemission)
EMISSION_WORD_RE = re.compile(r"(?<![A-Za-z_/-])emission", re.IGNORECASE)


# ---------------------------------------------------------------------------------------------
# EXR I/O through Mitsuba's Bitmap (no OpenEXR Python module needed)

_mi = None


def _mitsuba():
    global _mi
    if _mi is None:
        import mitsuba as mi
        mi.set_variant("scalar_rgb")
        _mi = mi
    return _mi


def read_exr(path):
    mi = _mitsuba()
    bm = mi.Bitmap(path)
    names = [f.name for f in bm.struct_()]
    a = np.array(bm)
    if a.ndim == 2:
        a = a[..., None]
    return {n: a[..., i].astype(np.float64) for i, n in enumerate(names)}


def write_exr(path, ch):
    """Writes {name: HxW array} as float32 (temp file, then rename)."""
    mi = _mitsuba()
    names = list(ch)
    a = np.ascontiguousarray(np.stack([ch[n] for n in names], -1), dtype=np.float32)
    tmp = path + ".tmp.exr"
    mi.Bitmap(a, pixel_format=mi.Bitmap.PixelFormat.MultiChannel, channel_names=names).write(tmp)
    os.replace(tmp, path)


def strip_emission(src, dst):
    """Copies src to dst without its emission channels; returns the names removed."""
    ch = read_exr(src)
    gone = [n for n in ch if EMISSION_RE.match(n)]
    write_exr(dst, {n: v for n, v in ch.items() if n not in gone})
    return gone


def rgb(ch, path=""):
    try:
        return np.stack([ch[c] for c in "RGB"], -1)
    except KeyError:
        raise SystemExit(f"{path}: no R,G,B channels (has {sorted(ch)})")


# ---------------------------------------------------------------------------------------------
# Metrics

def luminance(img):
    return img @ LUM


def gaussian_blur(x, sigma):
    """Separable Gaussian, taps to ceil(4 sigma), normalised, clamp-to-edge."""
    r = int(np.ceil(4.0 * sigma))
    t = np.arange(-r, r + 1, dtype=np.float64)
    w = np.exp(-0.5 * (t / sigma) ** 2)
    w /= w.sum()
    p = np.pad(x, r, mode="edge")
    h, wd = x.shape
    y = np.zeros((h + 2 * r, wd))
    for i, wi in enumerate(w):
        y += wi * p[:, i:i + wd]
    z = np.zeros((h, wd))
    for i, wi in enumerate(w):
        z += wi * y[i:i + h, :]
    return z


def lf_fraction(e, r=0.25, tile=64):
    """LF(r): pooled over non-overlapping tiles, each tile's mean removed."""
    h, w = e.shape
    f = np.fft.fftfreq(tile)
    rad = np.hypot(f[:, None], f[None, :])
    band = (rad > 0) & (rad < r)
    power = np.zeros((tile, tile))
    for y in range(0, h - tile + 1, tile):
        for x in range(0, w - tile + 1, tile):
            t = e[y:y + tile, x:x + tile]
            power += np.abs(np.fft.fft2(t - t.mean())) ** 2
    tot = power.sum()
    return float(power[band].sum() / tot) if tot > 0 else float("nan")


def whitened_lf(e, sigma_mc, r=0.125, tile=64):
    w = np.where(sigma_mc > 0, e / np.where(sigma_mc > 0, sigma_mc, 1.0), 0.0)
    w = w - w.mean()
    n = np.arange(tile)
    hann1 = 0.5 - 0.5 * np.cos(2 * np.pi * n / tile)  # periodic Hann
    win = hann1[:, None] * hann1[None, :]
    f = np.fft.fftfreq(tile)
    band = np.hypot(f[:, None], f[None, :]) < r
    h, wd = w.shape
    power = np.zeros((tile, tile))
    step = tile // 2
    for y in range(0, h - tile + 1, step):
        for x in range(0, wd - tile + 1, step):
            power += np.abs(np.fft.fft2(w[y:y + tile, x:x + tile] * win)) ** 2
    tot = power.sum()
    if tot <= 0:
        return float("nan")
    return float((power[band].sum() / tot) / (band.sum() / band.size))


def away_from_emitters(gbuffer_path, radius=2):
    """True where no pixel within `radius` (Chebyshev) shows emission in the G-buffer's converged
    `emission.R/G/B` (all True without that channel): the region "outside the emitters"."""
    g = read_exr(gbuffer_path)
    if "emission.R" not in g:
        return None
    lit = luminance(np.stack([g["emission." + c] for c in "RGB"], -1)) > 0
    near = lit.copy()
    p = np.pad(lit, radius, mode="constant")
    h, w = lit.shape
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            near |= p[radius + dy:radius + dy + h, radius + dx:radius + dx + w]
    return ~near


def metrics(img, ref_y, mc_in, sigma_mc, outside=None):
    y = luminance(img)
    e = y - ref_y
    m = {"mse": float(np.mean(e * e))}
    # MSE outside the emitters (2 px around them excluded): error moved there, not added or removed
    m["mse_out"] = float(np.mean((e * e)[outside])) if outside is not None else m["mse"]
    for s, key in ((1.0, "pmse"), (1.48, "pmse_1.48"), (2.0, "pmse_2")):
        g = gaussian_blur(e, s)
        m[key] = float(np.mean(g * g))
    m["lf25"] = lf_fraction(e)
    m["wlf"] = whitened_lf(e, sigma_mc)
    m["energy"] = float(y.mean() / luminance(mc_in).mean() - 1.0)
    m["energy_ref"] = float(y.mean() / ref_y.mean() - 1.0)  # against the converged reference
    m["neg"] = float(np.mean((img < 0).any(-1)))
    m["nonfinite"] = int((~np.isfinite(img)).any(-1).sum())
    return m


# ---------------------------------------------------------------------------------------------

def reconstruct(args, scene, frame, gbuffer, n, seed, out):
    args.emission_messages = []
    if args.identity:
        shutil.copyfile(frame, out)
        return 0.0
    cmd = args.cmd.format(input=shlex.quote(frame), gbuffer=shlex.quote(gbuffer), spp=n,
                          output=shlex.quote(out), scene=scene, seed=seed)
    argv = shlex.split(cmd) + shlex.split(args.extra)
    if not os.path.isabs(argv[0]) and os.path.exists(os.path.join(REPO, argv[0])):
        argv[0] = os.path.join(REPO, argv[0])
    t = time.time()
    p = subprocess.run(argv, capture_output=True, text=True)
    dt = time.time() - t
    if p.returncode != 0 or not os.path.exists(out):
        sys.stderr.write(f"command failed ({p.returncode}): {shlex.join(argv)}\n{p.stdout}{p.stderr}\n")
        raise SystemExit(1)
    if p.stderr.strip() and args.verbose:
        sys.stderr.write(p.stderr)
    args.emission_messages = sorted({ln.strip() for ln in (p.stdout + p.stderr).splitlines()
                                     if EMISSION_WORD_RE.search(ln)})
    return dt


ANALYZE_KEYS = {"mse": "mse", "pmse": "pmse_s1", "pmse_1.48": "pmse_s1_48", "pmse_2": "pmse_s2",
                "lf25": "lf_025", "wlf": "wlf", "neg": "negative_fraction"}


def analyze(args, image, reference, mc_input, gbuffer, n, out_json):
    """Scores `image` and the MC input with `bnr analyze`; returns (ours, mc) dicts with the keys
    of metrics()."""
    argv = [args.analyze, "analyze", "--image", image, "--reference", reference, "--input", mc_input,
            "--gbuffer", gbuffer, "--spp", str(n), "--json", out_json, "--quiet"]
    p = subprocess.run(argv, capture_output=True, text=True)
    if p.returncode != 0:
        sys.stderr.write(f"bnr analyze failed ({p.returncode}): {shlex.join(argv)}\n{p.stdout}{p.stderr}\n")
        raise SystemExit(1)
    with open(out_json) as fh:
        a = json.load(fh)
    out = []
    for side in ("image", "input"):
        m = {k: float(a["all"][side][v]) for k, v in ANALYZE_KEYS.items()}
        region = a.get("outside_emitters", a["all"])
        m["mse_out"] = float(region[side]["mse"])
        m["energy"] = float(a["all"]["ratio"]["energy"]) if side == "image" else 0.0
        out.append(m)
    return out[0], out[1]


def check_agreement(what, analyzed, numpy_metrics):
    """bnr analyze and the numpy metrics above are two implementations of one definition: the
    pixel metrics must agree to float precision. The spectral ones differ by construction (numpy's
    wLF removes the mean over every pixel and counts the DC bin in the band; bnr analyze removes it
    over the pixels with a noise level and leaves DC out): a few % on noise-like errors, more on a
    blotchy one whose mean is large (the poster's: 1.47 against 1.68). They are not compared; the
    recorded values are bnr analyze's, numpy's wLF is kept as wlf_numpy."""
    for k, v in analyzed.items():
        w = numpy_metrics[k]
        if k in ("lf25", "wlf"):
            continue
        if k in ("energy", "neg"):
            tol = 1e-6
        else:
            tol = 2e-4 * max(abs(v), abs(w)) + 1e-15
        if not abs(v - w) <= tol:
            raise SystemExit(f"{what}: bnr analyze and numpy disagree on {k}: {v!r} vs {w!r}")


def evaluate_scene(args, scene):
    sdir = os.path.join(args.renders, scene)
    ref = read_exr(os.path.join(sdir, "reference.exr"))
    ref_rgb = rgb(ref, "reference.exr")
    ref_y = luminance(ref_rgb)
    ref_var = np.maximum(0.0, np.stack([ref["m2." + c] for c in "RGB"], -1) - ref_rgb ** 2)
    gbuffer = os.path.join(sdir, "gbuffer.exr")
    gbuffer_scored = gbuffer  # the emitters' region comes from the full G-buffer in every case
    outside = away_from_emitters(gbuffer)
    odir = os.path.join(args.work, scene)
    os.makedirs(odir, exist_ok=True)
    stripped = {}
    if not args.emission:
        sdir_ne = os.path.join(odir, "no_emission")
        os.makedirs(sdir_ne, exist_ok=True)
        g_ne = os.path.join(sdir_ne, "gbuffer.exr")
        stripped["gbuffer.exr"] = strip_emission(gbuffer, g_ne)
        gbuffer = g_ne
    frames = []
    for p in sorted(glob.glob(os.path.join(sdir, "frame_n*_s*.exr"))):
        mt = FRAME_RE.search(os.path.basename(p))
        if mt:
            frames.append((int(mt.group(1)), int(mt.group(2)), p))
    if args.spp:
        frames = [f for f in frames if f[0] in args.spp]
    per_frame, by_n = {}, {}
    for n, seed, p in sorted(frames):
        out = os.path.join(odir, f"out_n{n}_s{seed}.exr")
        src = p
        if not args.emission:
            src = os.path.join(odir, "no_emission", os.path.basename(p))
            stripped[os.path.basename(p)] = strip_emission(p, src)
        dt = reconstruct(args, scene, src, gbuffer, n, seed, out)
        mc = rgb(read_exr(p), p)
        ours = rgb(read_exr(out), out)
        if ours.shape != mc.shape:
            raise SystemExit(f"{out}: size {ours.shape} differs from the input's {mc.shape}")
        sigma_mc = np.sqrt(ref_var / n) @ LUM
        m_mc, m_ours = metrics(mc, ref_y, mc, sigma_mc, outside), metrics(ours, ref_y, mc, sigma_mc, outside)
        if args.analyze:  # the numbers recorded are bnr analyze's; numpy's must agree with them
            a_ours, a_mc = analyze(args, out, os.path.join(sdir, "reference.exr"), p, gbuffer_scored, n,
                                   os.path.join(odir, f"analyze_n{n}_s{seed}.json"))
            check_agreement(f"{scene} N={n} s{seed} (ours)", a_ours, m_ours)
            check_agreement(f"{scene} N={n} s{seed} (MC)", a_mc, m_mc)
            m_ours["wlf_numpy"], m_mc["wlf_numpy"] = m_ours["wlf"], m_mc["wlf"]
            m_ours.update(a_ours)
            m_mc.update(a_mc)
        r = {"n": n, "seed": seed, "time_s": round(dt, 3), "mc": m_mc, "ours": m_ours,
             "scored_by": "bnr analyze (numpy agrees)" if args.analyze else "numpy",
             "emission_inputs": args.emission and has_emission(p),
             "cli_emission_messages": args.emission_messages}
        per_frame[os.path.basename(p)] = r
        by_n.setdefault(n, []).append(r)
        if args.verbose:
            print(f"  {scene} N={n} s{seed}: pMSE ratio {r['ours']['pmse'] / r['mc']['pmse']:.4f}, "
                  f"MSE ratio {r['ours']['mse'] / r['mc']['mse']:.4f} ({dt:.2f} s)", flush=True)
    summary = {}
    for n, rs in sorted(by_n.items()):
        def avg(method, key):
            return float(np.mean([r[method][key] for r in rs]))
        s = {"frames": len(rs)}
        for key in ("mse", "mse_out", "pmse", "pmse_1.48", "pmse_2"):
            s[key + "_mc"] = avg("mc", key)
            s[key + "_ours"] = avg("ours", key)
            s[key + "_ratio"] = s[key + "_ours"] / s[key + "_mc"]
        for key in ("lf25", "wlf", "energy", "energy_ref", "neg"):
            s[key + "_mc"] = avg("mc", key)
            s[key + "_ours"] = avg("ours", key)
        # The energy bar holds per frame, not only on the mean over the seeds.
        s["energy_worst_frame_ours"] = max((r["ours"]["energy"] for r in rs), key=abs)
        s["nonfinite_ours"] = int(sum(r["ours"]["nonfinite"] for r in rs))
        s["time_s"] = float(np.mean([r["time_s"] for r in rs]))
        summary[n] = s
    return {"per_frame": per_frame, "per_n": summary, "stripped_channels": stripped}


def has_emission(path):
    return any(EMISSION_RE.match(n) for n in read_exr(path))


COLUMNS = [("MSE ratio", "mse_ratio", "{:.4f}"), ("MSE ratio outside emitters", "mse_out_ratio", "{:.4f}"),
           ("pMSE ratio σ=1", "pmse_ratio", "{:.4f}"),
           ("LF(0.25) MC", "lf25_mc", "{:.3f}"), ("LF(0.25) ours", "lf25_ours", "{:.3f}"),
           ("wLF MC", "wlf_mc", "{:.3f}"), ("wLF ours", "wlf_ours", "{:.3f}"),
           ("energy ours", "energy_ours", "{:+.2%}"),
           ("neg px MC", "neg_mc", "{:.2%}"), ("neg px ours", "neg_ours", "{:.2%}")]


def table(results):
    scenes = list(results)
    ns = sorted({n for s in scenes for n in results[s]["per_n"]})
    lines = ["| scene | N | frames | " + " | ".join(c[0] for c in COLUMNS) + " |",
             "|---|---|---|" + "---|" * len(COLUMNS)]
    mean = {}
    for n in ns:
        for s in scenes:
            row = results[s]["per_n"].get(n)
            if row is None:
                continue
            lines.append(f"| {s} | {n} | {row['frames']} | "
                         + " | ".join(fmt.format(row[k]) for _, k, fmt in COLUMNS) + " |")
        rows = [results[s]["per_n"][n] for s in scenes if n in results[s]["per_n"]]
        mean[n] = {k: float(np.mean([r[k] for r in rows])) for _, k, _ in COLUMNS}
        mean[n]["worst_pmse_ratio"] = float(np.max([r["pmse_ratio"] for r in rows]))
        mean[n]["worst_mse_ratio"] = float(np.max([r["mse_ratio"] for r in rows]))
        lines.append(f"| **mean** | {n} | {len(rows)} | "
                     + " | ".join(fmt.format(mean[n][k]) for _, k, fmt in COLUMNS) + " |")
    return "\n".join(lines), mean


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--renders", default="/work/renders", help="render_scenes.py's --out")
    ap.add_argument("--scenes", default="",
                    help="comma-separated scene folders (default: every folder of RENDERS with a "
                         "reference.exr, in the order cornell, fog, caustics, textures, then the rest)")
    ap.add_argument("--spp", default="", help="only these N, comma-separated (default: all)")
    ap.add_argument("--cmd", default=DEFAULT_CMD,
                    help="reconstruction command template; a relative program path is taken from "
                         "the repository root if it exists there (default: %(default)s)")
    ap.add_argument("--extra", default="", help="extra arguments appended to the command")
    ap.add_argument("--identity", action="store_true",
                    help="stand-in reconstruction: copy the MC input (ratios must be exactly 1)")
    ap.add_argument("--emission", action=argparse.BooleanOptionalAction, default=True,
                    help="pass the frames' and G-buffer's emission channels to the command "
                         "(default); --no-emission: copies without them")
    ap.add_argument("--work", default="",
                    help="where the reconstructions go (default /tmp/bnr-eval/<identity|bnr>, "
                         "with --no-emission <identity|bnr>_noemission)")
    ap.add_argument("--json", default="", help="write all results to this JSON file")
    ap.add_argument("--analyze", default="build/examples/cli/bnr",
                    help="the bnr CLI whose `analyze` scores every frame (numpy's metrics here must "
                         "agree with it); '' scores with numpy alone (default: %(default)s)")
    ap.add_argument("--verbose", "-v", action="store_true")
    args = ap.parse_args()
    args.spp = [int(s) for s in args.spp.split(",") if s.strip()]
    if not args.work:
        args.work = os.path.join("/tmp/bnr-eval", ("identity" if args.identity else "bnr")
                                 + ("" if args.emission else "_noemission"))
    if args.analyze:
        if not os.path.isabs(args.analyze) and os.path.exists(os.path.join(REPO, args.analyze)):
            args.analyze = os.path.join(REPO, args.analyze)
        if not (shutil.which(args.analyze) or os.path.exists(args.analyze)):
            raise SystemExit(f"{args.analyze} not found (build bnr first, or --analyze '')")
    if not args.identity:
        prog = shlex.split(args.cmd)[0]
        if not (shutil.which(prog) or os.path.exists(os.path.join(REPO, prog))):
            raise SystemExit(f"{prog} not found (build bnr first, or use --identity / --cmd)")

    scenes = [s.strip() for s in args.scenes.split(",") if s.strip()]
    if not scenes:
        known = ["cornell", "fog", "caustics", "textures"]
        found = sorted((d for d in os.listdir(args.renders)
                        if os.path.exists(os.path.join(args.renders, d, "reference.exr"))),
                       key=lambda d: (known.index(d) if d in known else len(known), d))
        if not found:
            raise SystemExit(f"{args.renders}: no scene folder with a reference.exr")
        scenes = found
    t = time.time()
    results = {}
    for scene in scenes:
        results[scene] = evaluate_scene(args, scene)
    md, mean = table(results)
    print(md)
    what = "identity stand-in" if args.identity else (args.cmd + " " + args.extra).strip()
    print(f"\n({what}; emission inputs {'passed' if args.emission else 'stripped'}; "
          f"{time.time() - t:.1f} s)")
    msgs = sorted({m for r in results.values() for f in r["per_frame"].values()
                   for m in f["cli_emission_messages"]})
    for m in msgs[:5]:
        print(f"  command output: {m}")
    if args.json:
        doc = {"command": "identity" if args.identity else args.cmd, "extra": args.extra,
               "renders": args.renders, "emission_inputs": args.emission,
               "scenes": {s: {"per_n": {str(n): v for n, v in r["per_n"].items()},
                              "per_frame": r["per_frame"],
                              "stripped_channels": r["stripped_channels"]}
                          for s, r in results.items()},
               "mean_over_scenes": {str(n): v for n, v in mean.items()},
               "markdown": md}
        with open(args.json, "w") as fh:
            json.dump(doc, fh, indent=1)


if __name__ == "__main__":
    main()
