#!/usr/bin/env python3
"""Figures for docs/results.md from the Mitsuba renders and the evaluate.py results.

Writes into --out (default docs/img):

  compare_<scene>.png   N = 4, seed 0: MC | bnr default | poster | reference, tone-mapped (per-scene
                        exposure, clamp, sRGB), with a 3x nearest-neighbour zoom of one region below
                        each panel (the region is outlined in the full images)
  spectrum_n4.png       radially averaged power spectrum of the luminance error, MC vs bnr default,
                        per scene, N = 4 (seeds 0..3), 64x64 tiles, normalised by the error variance
                        (white noise = 1)
  ceiling_<scene>_n4.png  the same zoom for cornell: MC | default | nopos | poster | reference
  pmse_vs_n.png         pMSE ratio (sigma = 1 px) vs N, mean over the scenes: default, nopos and
                        poster on a log scale; default, nopos, nocorr, decorrelated on a linear one
                        (from <eval-dir>/<config>.json)

With --tables FILE it also writes the markdown tables of docs/results.md: the defaults per scene and
mean, the five configurations, the defaults by region (flat / edge / emitter) and the RGB / chroma
error of the channel modes. Configurations read: default, poster, nopos, decorrelated, nocorr.

Inputs:
  --renders    render_scenes.py's output: <scene>/frame_n<N>_s<seed>.exr, reference.exr
  --eval-dir   evaluate.py's --json files: <config>.json (default, poster, nopos, ...)
  --work-root  evaluate.py's --work folders: <config>/<scene>/out_n<N>_s<seed>.exr

The images are re-measured here with evaluate.py's own functions; the pMSE of every output used is
checked against the per-frame value in <config>.json (a stale output folder is reported, not used).
Needs numpy, mitsuba (EXR reading, scalar_rgb) and matplotlib.
"""

import argparse
import io
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
import evaluate as ev  # noqa: E402  (read_exr, rgb, luminance, gaussian_blur: the same definitions)

import matplotlib  # noqa: E402
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from PIL import Image  # noqa: E402  (installed with matplotlib)

SCENES = ("cornell", "fog", "caustics")
# Zoom region per scene: (row, col) of the top-left corner, size ZOOM_SIZE; chosen from the
# reference: the area light and the ceiling around it (cornell, fog), the caustic (caustics).
ZOOM = {"cornell": (8, 96), "fog": (8, 96), "caustics": (186, 140)}
ZOOM_SIZE = 64
ZOOM_FACTOR = 3
# Exposure per scene, in EV (the linear image is scaled by 2^EV, then clamped to [0, 1] and
# encoded as sRGB), chosen by eye so that the walls are not clipped in the reference.
EXPOSURE_EV = {"cornell": 1.3, "fog": 0.75, "caustics": 0.3}
PANELS = (("MC, N = 4", "mc"), ("bnr default", "default"), ("poster settings", "poster"),
          ("reference (8192 spp)", "ref"))


# ---------------------------------------------------------------------------------------------

def srgb(x):
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def to_u8(img, scale):
    return np.round(srgb(img * scale) * 255.0).astype(np.uint8)


def outline(img, r0, c0, size, color=(255, 255, 0)):
    out = img.copy()
    r1, c1 = min(r0 + size, img.shape[0]) - 1, min(c0 + size, img.shape[1]) - 1
    out[r0, c0:c1 + 1] = color
    out[r1, c0:c1 + 1] = color
    out[r0:r1 + 1, c0] = color
    out[r0:r1 + 1, c1] = color
    return out


def zoom(img, r0, c0, size, k):
    crop = img[r0:r0 + size, c0:c0 + size]
    return np.repeat(np.repeat(crop, k, 0), k, 1)


def load_json(eval_dir, config):
    p = os.path.join(eval_dir, config + ".json")
    if not os.path.exists(p):
        raise SystemExit(f"{p} not found (run evaluate.py --json {p} ...)")
    with open(p) as fh:
        return json.load(fh)


def output_path(args, config, scene, n, seed):
    p = os.path.join(args.work_root, config, scene, f"out_n{n}_s{seed}.exr")
    if not os.path.exists(p):
        raise SystemExit(f"{p} not found: rerun evaluate.py --work {os.path.join(args.work_root, config)} "
                         f"with that configuration's arguments")
    return p


def check_against_json(doc, config, scene, n, seed, img, ref_y):
    """The output on disk must be the one evaluate.py measured (pMSE to 1e-6 relative)."""
    pf = doc["scenes"][scene]["per_frame"].get(f"frame_n{n}_s{seed}.exr")
    if pf is None:
        return
    e = ev.luminance(img) - ref_y
    g = ev.gaussian_blur(e, 1.0)
    pmse = float(np.mean(g * g))
    want = pf["ours"]["pmse"]
    if abs(pmse - want) > 1e-6 * max(abs(want), 1e-30):
        raise SystemExit(f"{config}/{scene}/out_n{n}_s{seed}.exr: pMSE {pmse:.6g} but {config}.json "
                         f"says {want:.6g}: the output folder and the JSON are from different runs")


# ---------------------------------------------------------------------------------------------
# 1. Side-by-side comparisons

def compare_figure(args, scene, docs):
    sdir = os.path.join(args.renders, scene)
    ref = ev.rgb(ev.read_exr(os.path.join(sdir, "reference.exr")))
    ref_y = ev.luminance(ref)
    images = {"ref": ref, "mc": ev.rgb(ev.read_exr(os.path.join(sdir, "frame_n4_s0.exr")))}
    for cfg in ("default", "poster"):
        img = ev.rgb(ev.read_exr(output_path(args, cfg, scene, 4, 0)))
        check_against_json(docs[cfg], cfg, scene, 4, 0, img, ref_y)
        images[cfg] = img
    scale = 2.0 ** EXPOSURE_EV[scene]
    r0, c0 = ZOOM[scene]
    h, w = ref_y.shape
    zs = ZOOM_SIZE * ZOOM_FACTOR
    gap, top, mid = 6, 22, 6
    width = len(PANELS) * w + (len(PANELS) + 1) * gap
    height = top + h + mid + zs + gap
    canvas = np.full((height, width, 3), 255, np.uint8)
    fig = plt.figure(figsize=(width / 100.0, height / 100.0), dpi=100)
    for i, (title, key) in enumerate(PANELS):
        u8 = to_u8(images[key], scale)
        x = gap + i * (w + gap)
        canvas[top:top + h, x:x + w] = outline(u8, r0, c0, ZOOM_SIZE)
        xz = x + (w - zs) // 2
        canvas[top + h + mid:top + h + mid + zs, xz:xz + zs] = zoom(u8, r0, c0, ZOOM_SIZE, ZOOM_FACTOR)
        fig.text((x + w / 2) / width, 1.0 - (top / 2) / height, title, ha="center", va="center",
                 fontsize=10)
    fig.figimage(canvas, 0, 0, origin="upper", zorder=0)
    return save_palette(fig, os.path.join(args.out, f"compare_{scene}.png")), scale


# ---------------------------------------------------------------------------------------------
# 2. Radially averaged power spectrum of the luminance error

def tile_power(e, tile=64):
    """Mean periodogram of the non-overlapping tiles (each tile's mean removed), per pixel of
    the tile, so that its mean over the frequencies equals the tiles' error variance."""
    h, w = e.shape
    acc, var, k = np.zeros((tile, tile)), 0.0, 0
    for y in range(0, h - tile + 1, tile):
        for x in range(0, w - tile + 1, tile):
            t = e[y:y + tile, x:x + tile]
            t = t - t.mean()
            acc += np.abs(np.fft.fft2(t)) ** 2 / t.size
            var += float(np.mean(t * t))
            k += 1
    return acc / k, var / k


def radial_average(p, tile=64):
    f = np.fft.fftfreq(tile)
    rad = np.hypot(f[:, None], f[None, :])
    edges = np.arange(0.5, tile // 2 + 1) / tile  # bins centred on k/tile, k = 1..tile/2
    centres, values = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (rad >= lo) & (rad < hi)
        if m.any():
            centres.append(0.5 * (lo + hi))
            values.append(p[m].mean())
    return np.array(centres), np.array(values)


def spectrum_figure(args, docs, seeds=(0, 1, 2, 3)):
    fig, axes = plt.subplots(1, len(SCENES), figsize=(11, 3.4), sharey=True)
    top = 1.0
    for ax, scene in zip(axes, SCENES):
        sdir = os.path.join(args.renders, scene)
        ref_y = ev.luminance(ev.rgb(ev.read_exr(os.path.join(sdir, "reference.exr"))))
        for label, cfg, style in (("MC", None, dict(color="0.4", ls="--")),
                                  ("bnr default", "default", dict(color="C0", ls="-"))):
            acc, var = 0.0, 0.0
            for s in seeds:
                if cfg is None:
                    img = ev.rgb(ev.read_exr(os.path.join(sdir, f"frame_n4_s{s}.exr")))
                else:
                    img = ev.rgb(ev.read_exr(output_path(args, cfg, scene, 4, s)))
                    check_against_json(docs[cfg], cfg, scene, 4, s, img, ref_y)
                p, v = tile_power(ev.luminance(img) - ref_y)
                acc, var = acc + p, var + v
            fr, pr = radial_average(acc / var)
            top = max(top, float(pr[fr <= 0.5].max()))
            ax.plot(fr, pr, label=label, lw=1.6, **style)
        ax.axhline(1.0, color="k", lw=0.7, ls=":", label="white noise")
        ax.axvline(0.25, color="0.7", lw=0.7)
        ax.set_xlim(0, 0.5)
        ax.set_title(scene, fontsize=10)
        ax.set_xlabel("radial frequency |f| (cycles/px)")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylim(0, 1.05 * top)
    axes[0].set_ylabel("power / error variance")
    axes[0].legend(fontsize=8, loc="upper left")
    fig.suptitle("Luminance error spectrum, N = 4 (seeds 0-3, 64x64 tiles, radially averaged)",
                 fontsize=10)
    fig.tight_layout()
    path = os.path.join(args.out, "spectrum_n4.png")
    fig.savefig(path, dpi=100, pil_kwargs={"optimize": True})
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------------
# 3. pMSE ratio vs N

def pmse_figure(args, docs):
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.8))
    curves = (("default", "bnr default", dict(color="C0", marker="o")),
              ("nopos", "default without positions (nopos)", dict(color="C1", marker="s")),
              ("poster", "poster settings", dict(color="C3", marker="^")),
              ("nocorr", "default without variance correction", dict(color="C4", marker="v", ls="--")),
              ("decorrelated", "default, decorrelated channels", dict(color="C5", marker="d", ls="--")))
    for cfg, label, style in curves:
        m = docs[cfg]["mean_over_scenes"]
        ns = sorted(int(n) for n in m)
        y = [m[str(n)]["pmse_ratio"] for n in ns]
        if cfg in ("default", "nopos", "poster"):
            ax.plot(ns, y, label=label, lw=1.6, **style)
        if cfg != "poster":
            bx.plot(ns, y, label=label, lw=1.6 if style.get("ls") is None else 1.0, **style)
    for a in (ax, bx):
        a.axhline(1.0, color="k", lw=0.8, ls=":", label="plain MC")
        a.plot([4, 16], [0.6, 1.0], ls="none", marker="_", ms=22, mew=2.5, color="C2",
               label="acceptance bound (N = 4, 16)")
        a.set_xscale("log", base=2)
        a.set_xticks([1, 4, 16, 64])
        a.set_xticklabels(["1", "4", "16", "64"])
        a.set_xlabel("samples per pixel N")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7.5)
    ax.set_yscale("log")
    ax.set_ylabel("pMSE ratio (σ = 1 px), ours / MC")
    ax.set_title("mean over cornell, fog, caustics (log scale)", fontsize=10)
    bx.set_ylim(0, 2.0)
    bx.set_title("the same without the poster, linear scale (nopos at N = 64: %.1f)"
                 % docs["nopos"]["mean_over_scenes"]["64"]["pmse_ratio"], fontsize=9)
    fig.tight_layout()
    path = os.path.join(args.out, "pmse_vs_n.png")
    fig.savefig(path, dpi=100, pil_kwargs={"optimize": True})
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------------
# 4. The ceiling around the cornell light at N = 4, with and without positions

def ceiling_figure(args, docs, scene="cornell"):
    sdir = os.path.join(args.renders, scene)
    ref = ev.rgb(ev.read_exr(os.path.join(sdir, "reference.exr")))
    ref_y = ev.luminance(ref)
    panels = [("MC, N = 4", ev.rgb(ev.read_exr(os.path.join(sdir, "frame_n4_s0.exr"))))]
    for cfg, title in (("default", "bnr default"), ("nopos", "without positions"),
                       ("poster", "poster settings")):
        img = ev.rgb(ev.read_exr(output_path(args, cfg, scene, 4, 0)))
        check_against_json(docs[cfg], cfg, scene, 4, 0, img, ref_y)
        panels.append((title, img))
    panels.append(("reference", ref))
    r0, c0 = ZOOM[scene]
    zs, gap, top = ZOOM_SIZE * ZOOM_FACTOR, 6, 22
    width = len(panels) * zs + (len(panels) + 1) * gap
    height = top + zs + gap
    canvas = np.full((height, width, 3), 255, np.uint8)
    fig = plt.figure(figsize=(width / 100.0, height / 100.0), dpi=100)
    scale = 2.0 ** EXPOSURE_EV[scene]
    for i, (title, img) in enumerate(panels):
        x = gap + i * (zs + gap)
        canvas[top:top + zs, x:x + zs] = zoom(to_u8(img, scale), r0, c0, ZOOM_SIZE, ZOOM_FACTOR)
        fig.text((x + zs / 2) / width, 1.0 - (top / 2) / height, title, ha="center", va="center",
                 fontsize=10)
    fig.figimage(canvas, 0, 0, origin="upper", zorder=0)
    return save_palette(fig, os.path.join(args.out, f"ceiling_{scene}_n4.png"))


def save_palette(fig, path):
    """A 256-colour palette (median cut) with Floyd-Steinberg dithering keeps a noisy image's PNG
    at ~1/3 of its RGB size; the dither hides the palette's banding."""
    buf = io.BytesIO()
    fig.savefig(buf, dpi=100, format="png")
    plt.close(fig)
    im = Image.open(buf).convert("RGB")
    pal = im.quantize(256, method=Image.Quantize.MEDIANCUT)
    im.quantize(palette=pal, dither=Image.Dither.FLOYDSTEINBERG).save(path, optimize=True)
    return path


# ---------------------------------------------------------------------------------------------
# 5. Tables for docs/results.md (markdown, from the JSON; the region split from the EXRs)

def _dilate(m, r):
    p = np.pad(m, r)
    out = np.zeros_like(m)
    h, w = m.shape
    for dy in range(2 * r + 1):
        for dx in range(2 * r + 1):
            out |= p[dy:dy + h, dx:dx + w]
    return out


def regions(sdir, ref_y):
    """emitter: within 3 px of a pixel whose reference luminance exceeds 3 (the visible lights);
    edge: within 3 px of a G-buffer discontinuity between 4-neighbours (1 - n.n' > 0.1 or a
    relative depth jump > 2%), not emitter; flat: the rest."""
    g = ev.read_exr(os.path.join(sdir, "gbuffer.exr"))
    n = np.stack([g["normal." + c] for c in "XYZ"], -1)
    d = g["depth"]
    disc = np.zeros(d.shape, bool)
    for ax in (0, 1):
        a = [slice(None)] * 2
        b = [slice(None)] * 2
        a[ax], b[ax] = slice(1, None), slice(None, -1)
        a, b = tuple(a), tuple(b)
        jump = (1.0 - np.sum(n[a] * n[b], -1) > 0.1) | \
               (np.abs(d[a] - d[b]) > 0.02 * np.maximum(np.maximum(d[a], d[b]), 1e-6))
        disc[a] |= jump
        disc[b] |= jump
    emitter = _dilate(ref_y > 3.0, 3)
    edge = _dilate(disc, 3) & ~emitter
    return {"flat": ~edge & ~emitter, "edge": edge, "emitter": emitter}


def region_table(args, cfg="default", ns=(4, 64)):
    lines = ["| scene | N | region | pixels | share of MC's MSE | MSE ratio | pMSE ratio |",
             "|---|---|---|---|---|---|---|"]
    for scene in SCENES:
        sdir = os.path.join(args.renders, scene)
        ref_y = ev.luminance(ev.rgb(ev.read_exr(os.path.join(sdir, "reference.exr"))))
        reg = regions(sdir, ref_y)
        for n in ns:
            seeds = sorted(int(f.split("_s")[1].split(".")[0])
                           for f in os.listdir(sdir) if f.startswith(f"frame_n{n}_s"))
            acc = {k: np.zeros(4) for k in reg}  # mse mc, mse ours, pmse mc, pmse ours (sums)
            for s in seeds:
                e_mc = ev.luminance(ev.rgb(ev.read_exr(os.path.join(sdir, f"frame_n{n}_s{s}.exr")))) - ref_y
                e_o = ev.luminance(ev.rgb(ev.read_exr(output_path(args, cfg, scene, n, s)))) - ref_y
                g_mc, g_o = ev.gaussian_blur(e_mc, 1.0), ev.gaussian_blur(e_o, 1.0)
                for k, m in reg.items():
                    acc[k] += [np.sum(e_mc[m] ** 2), np.sum(e_o[m] ** 2),
                               np.sum(g_mc[m] ** 2), np.sum(g_o[m] ** 2)]
            total = sum(a[0] for a in acc.values())
            for k in ("flat", "edge", "emitter"):
                a = acc[k]
                lines.append(f"| {scene} | {n} | {k} | {reg[k].mean():.1%} | {a[0] / total:.1%} | "
                             f"{a[1] / a[0]:.3f} | {a[3] / a[2]:.3f} |")
    return "\n".join(lines)


def chroma_table(args, cfgs=("default", "decorrelated"), ns=(4, 16)):
    """RGB MSE (mean over the three channels) and chroma MSE (of e_c - e_Y, the channels' error
    minus the luminance error) of each configuration over plain MC's, seeds pooled."""
    lines = ["| scene | N | " + " | ".join(f"{c}: RGB MSE ratio | {c}: chroma MSE ratio" for c in cfgs)
             + " |", "|---|---|" + "---|---|" * len(cfgs)]
    for n in ns:
        for scene in SCENES:
            sdir = os.path.join(args.renders, scene)
            ref = ev.rgb(ev.read_exr(os.path.join(sdir, "reference.exr")))
            ref_y = ev.luminance(ref)
            seeds = sorted(int(f.split("_s")[1].split(".")[0])
                           for f in os.listdir(sdir) if f.startswith(f"frame_n{n}_s"))
            acc = {}
            for c in ("mc",) + tuple(cfgs):
                a = np.zeros(2)
                for sd in seeds:
                    p = (os.path.join(sdir, f"frame_n{n}_s{sd}.exr") if c == "mc"
                         else output_path(args, c, scene, n, sd))
                    img = ev.rgb(ev.read_exr(p))
                    e = img - ref
                    ey = ev.luminance(img) - ref_y
                    a += [np.mean(e ** 2), np.mean((e - ey[..., None]) ** 2)]
                acc[c] = a
            lines.append(f"| {scene} | {n} | " + " | ".join(
                f"{acc[c][0] / acc['mc'][0]:.3f} | {acc[c][1] / acc['mc'][1]:.3f}" for c in cfgs) + " |")
    return "\n".join(lines)


def _num(x):
    return f"{x:.0f}" if abs(x) >= 100 else (f"{x:.1f}" if abs(x) >= 10 else f"{x:.3f}")


def tables(args):
    cfgs = ("default", "poster", "nopos", "decorrelated", "nocorr")
    docs = {c: load_json(args.eval_dir, c) for c in cfgs}
    d = docs["default"]
    ns = sorted(int(n) for n in d["mean_over_scenes"])
    out = ["### Defaults, per scene", "",
           "| scene | N | frames | MSE MC | MSE ours | MSE ratio | pMSE MC | pMSE ours | pMSE ratio | "
           "LF(0.25) MC | LF(0.25) ours | wLF MC | wLF ours | energy ours | neg px ours |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for n in ns:
        for scene in SCENES:
            r = d["scenes"][scene]["per_n"][str(n)]
            out.append(f"| {scene} | {n} | {r['frames']} | {r['mse_mc']:.3e} | {r['mse_ours']:.3e} | "
                       f"{r['mse_ratio']:.3f} | {r['pmse_mc']:.3e} | {r['pmse_ours']:.3e} | "
                       f"{r['pmse_ratio']:.3f} | {r['lf25_mc']:.3f} | {r['lf25_ours']:.3f} | "
                       f"{r['wlf_mc']:.3f} | {r['wlf_ours']:.3f} | {r['energy_ours']:+.2%} | "
                       f"{r['neg_ours']:.1%} |")
    out += ["", "### Defaults, mean over the three scenes", "",
            "| N | MSE ratio | worst MSE ratio | pMSE ratio σ=1 | σ=1.48 | σ=2 | worst pMSE ratio | "
            "LF(0.25) MC | LF(0.25) ours | wLF MC | wLF ours | energy ours | neg px ours |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for n in ns:
        m = d["mean_over_scenes"][str(n)]
        rs = [d["scenes"][s]["per_n"][str(n)] for s in SCENES]
        p148 = np.mean([r["pmse_1.48_ratio"] for r in rs])
        p2 = np.mean([r["pmse_2_ratio"] for r in rs])
        out.append(f"| {n} | {m['mse_ratio']:.3f} | {m['worst_mse_ratio']:.3f} | {m['pmse_ratio']:.3f} | "
                   f"{p148:.3f} | {p2:.3f} | {m['worst_pmse_ratio']:.3f} | {m['lf25_mc']:.3f} | "
                   f"{m['lf25_ours']:.3f} | {m['wlf_mc']:.3f} | {m['wlf_ours']:.3f} | "
                   f"{m['energy_ours']:+.2%} | {m['neg_ours']:.1%} |")
    fmt = {"pmse_ratio": "{}", "mse_ratio": "{}", "wlf_ours": "{:.3f}", "neg_ours": "{:.1%}",
           "energy_ours": "{:+.2%}"}
    names = {"pmse_ratio": "pMSE ratio", "mse_ratio": "MSE ratio", "wlf_ours": "wLF",
             "neg_ours": "neg px", "energy_ours": "energy"}
    out += ["", "### Configurations, mean over the three scenes", "",
            "| N | metric | " + " | ".join(cfgs) + " |", "|---|---|" + "---|" * len(cfgs)]
    for n in ns:
        for k in fmt:
            out.append(f"| {n} | {names[k]} | " + " | ".join(
                (_num(docs[c]["mean_over_scenes"][str(n)][k]) if fmt[k] == "{}"
                 else fmt[k].format(docs[c]["mean_over_scenes"][str(n)][k])) for c in cfgs) + " |")
    out += ["", "### Configurations per scene (pMSE ratio / MSE ratio)", "",
            "| scene | N | " + " | ".join(cfgs) + " |", "|---|---|" + "---|" * len(cfgs)]
    for n in (4, 16):
        for scene in SCENES:
            out.append(f"| {scene} | {n} | " + " | ".join(
                _num(docs[c]["scenes"][scene]["per_n"][str(n)]["pmse_ratio"]) + " / "
                + _num(docs[c]["scenes"][scene]["per_n"][str(n)]["mse_ratio"]) for c in cfgs) + " |")
    out += ["", "### Defaults by region", "", region_table(args)]
    out += ["", "### Channel modes: colour error", "", chroma_table(args)]
    # Acceptance (core issue)
    m = d["mean_over_scenes"]
    worst_mse = max(d["scenes"][s]["per_n"][str(n)]["mse_ratio"] for s in SCENES for n in ns)
    worst_energy = max(abs(d["scenes"][s]["per_n"][str(n)]["energy_ours"]) for s in SCENES for n in ns)
    out += ["", "### Acceptance", "",
            "| criterion | measured | met |", "|---|---|---|",
            f"| mean pMSE ratio at N = 4 ≤ 0.6 | {m['4']['pmse_ratio']:.3f} | {m['4']['pmse_ratio'] <= 0.6} |",
            f"| mean pMSE ratio at N = 16 ≤ 1.0 | {m['16']['pmse_ratio']:.3f} | {m['16']['pmse_ratio'] <= 1.0} |",
            f"| MSE ratio ≤ 1.6 in every scene (worst over scenes and N) | {worst_mse:.3f} | {worst_mse <= 1.6} |",
            f"| energy within 2% (worst abs over scenes and N) | {worst_energy:.2%} | {worst_energy <= 0.02} |"]
    return "\n".join(out) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--renders", default="/work/renders", help="render_scenes.py's --out")
    ap.add_argument("--eval-dir", default="/work/eval", help="folder with <config>.json from evaluate.py")
    ap.add_argument("--work-root", default="/tmp/bnr-eval",
                    help="folder with evaluate.py's --work folders, one per configuration")
    ap.add_argument("--out", default=os.path.join(REPO, "docs", "img"))
    ap.add_argument("--tables", default="",
                    help="also write docs/results.md's tables (markdown) to this file ('-': stdout)")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    docs = {c: load_json(args.eval_dir, c) for c in ("default", "poster", "nopos", "nocorr", "decorrelated")}
    for scene in SCENES:
        path, scale = compare_figure(args, scene, docs)
        print(f"{path}: {os.path.getsize(path) / 1024:.0f} KB (exposure {EXPOSURE_EV[scene]:+.2f} EV)")
    for path in (ceiling_figure(args, docs), spectrum_figure(args, docs), pmse_figure(args, docs)):
        print(f"{path}: {os.path.getsize(path) / 1024:.0f} KB")
    if args.tables:
        md = tables(args)
        if args.tables == "-":
            sys.stdout.write(md)
        else:
            with open(args.tables, "w") as fh:
                fh.write(md)


if __name__ == "__main__":
    main()
