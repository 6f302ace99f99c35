#!/usr/bin/env python3
"""Figures for docs/results.md from the Mitsuba renders and the evaluate.py results.

Writes into --out (default docs/img):

  compare_<scene>.png   N = 4, seed 0: MC | bnr default | poster | reference, tone-mapped (per-scene
                        exposure, clamp, sRGB), with a 3x nearest-neighbour zoom of one region below
                        each panel (the region is outlined in the full images)
  spectrum_n4.png       radially averaged power spectrum of the luminance error, MC vs bnr default,
                        per scene, N = 4 (seeds 0..3), 64x64 tiles, normalised by the error variance
                        (white noise = 1)
  pmse_vs_n.png         pMSE ratio (sigma = 1 px) vs N, mean over the scenes, for the default, nopos
                        and poster configurations (log scale), from <eval-dir>/<config>.json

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
    buf = io.BytesIO()
    fig.savefig(buf, dpi=100, format="png")
    plt.close(fig)
    # A 256-colour palette (median cut) with Floyd-Steinberg dithering keeps the PNG under ~300 KB;
    # full RGB noise does not compress (~700 KB). The dither hides the palette's banding.
    im = Image.open(buf).convert("RGB")
    pal = im.quantize(256, method=Image.Quantize.MEDIANCUT)
    path = os.path.join(args.out, f"compare_{scene}.png")
    im.quantize(palette=pal, dither=Image.Dither.FLOYDSTEINBERG).save(path, optimize=True)
    return path, scale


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
            ax.plot(fr, pr, label=label, lw=1.6, **style)
        ax.axhline(1.0, color="k", lw=0.7, ls=":", label="white noise")
        ax.axvline(0.25, color="0.7", lw=0.7)
        ax.set_yscale("log")
        ax.set_xlim(0, 0.5)
        ax.set_title(scene, fontsize=10)
        ax.set_xlabel("radial frequency |f| (cycles/px)")
        ax.grid(True, which="major", alpha=0.3)
    axes[0].set_ylabel("power / error variance")
    axes[0].legend(fontsize=8, loc="lower right")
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
    fig, ax = plt.subplots(figsize=(5.6, 3.8))
    for cfg, label, style in (("default", "bnr default", dict(color="C0", marker="o")),
                              ("nopos", "default without positions (nopos)", dict(color="C1", marker="s")),
                              ("poster", "poster settings", dict(color="C3", marker="^"))):
        m = docs[cfg]["mean_over_scenes"]
        ns = sorted(int(n) for n in m)
        ax.plot(ns, [m[str(n)]["pmse_ratio"] for n in ns], label=label, lw=1.6, **style)
    ax.axhline(1.0, color="k", lw=0.8, ls=":", label="plain MC")
    ax.plot([4, 16], [0.6, 1.0], ls="none", marker="_", ms=18, mew=2, color="C2",
            label="acceptance bound (N = 4, 16)")
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xticks([1, 4, 16, 64])
    ax.set_xticklabels(["1", "4", "16", "64"])
    ax.set_xlabel("samples per pixel N")
    ax.set_ylabel("pMSE ratio (σ = 1 px), ours / MC")
    ax.set_title("pMSE ratio, mean over cornell, fog, caustics", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = os.path.join(args.out, "pmse_vs_n.png")
    fig.savefig(path, dpi=100, pil_kwargs={"optimize": True})
    plt.close(fig)
    return path


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--renders", default="/work/renders", help="render_scenes.py's --out")
    ap.add_argument("--eval-dir", default="/work/eval", help="folder with <config>.json from evaluate.py")
    ap.add_argument("--work-root", default="/tmp/bnr-eval",
                    help="folder with evaluate.py's --work folders, one per configuration")
    ap.add_argument("--out", default=os.path.join(REPO, "docs", "img"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    docs = {c: load_json(args.eval_dir, c) for c in ("default", "poster", "nopos")}
    for scene in SCENES:
        path, scale = compare_figure(args, scene, docs)
        print(f"{path}: {os.path.getsize(path) / 1024:.0f} KB (exposure {EXPOSURE_EV[scene]:+.2f} EV)")
    for path in (spectrum_figure(args, docs), pmse_figure(args, docs)):
        print(f"{path}: {os.path.getsize(path) / 1024:.0f} KB")


if __name__ == "__main__":
    main()
