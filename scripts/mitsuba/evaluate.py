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
  energy_ref  mean Y / mean Y(reference) - 1, per method: the signed relative distance from the
            reference. Per frame, energy_vs_ref_excess = |energy_ref(ours)| - |energy_ref(MC)|
            (METHOD.md's energy bar: <= 0.003 in every frame)
  neg       fraction of pixels with a negative channel
  regions   mse / pmse over the G-buffer edges, the radiance-only edges and the flat rest
            (docs/analysis.md "Regions"; the blur on the whole image, the mean over the region) and
            mse_out over the pixels farther than 2 px (Chebyshev) from the G-buffer's emitters

Ratios are ours / mc. Where several seeds exist at one N (N = 4: seeds 0..3), the mse and pmse
of each method are averaged over the seeds before the ratio is taken, and the other metrics are
averaged. The row "mean" averages the per-scene values (ratios included) over the scenes. Every
frame (a case: one scene, seed and N) also keeps its own ratios, so that bars on every case can be
checked (config_table.py --bars11).

The reconstruction command is a template with {input}, {gbuffer}, {spp}, {output} (and {scene},
{seed}); --extra is appended to it (split like a shell would). --identity replaces it with a copy of
the MC input, which must give ratios of exactly 1 (a self-test of this script).

Emission inputs: render_scenes.py writes emission.R/G/B and m2.emission.R/G/B into the frames and
emission.R/G/B into the G-buffer; bnr finds them by name. By default the files are passed as they
are (with emission); --no-emission passes copies without those channels (written once per run under
<work>/<scene>/no_emission/, every other channel bit for bit), so the two runs differ only in the
emission inputs. The lines of the command's output that mention "emission" are kept in the JSON.

Layouts: a folder holds frame_n<N>_s<seed>.exr, gbuffer.exr and reference.exr either in the generic
layout above or in the STOCK layout, with Mitsuba 3's raw channel names: frames from
moment(aov(img=..., emission=... max_depth=1)) (nested.img.R/G/B, m2_nested.img.R/G/B,
nested.emission.R/G/B/A, m2_nested.emission.R/G/B/A), a G-buffer from aov (nn.X/Y/Z, dd.T,
alb.R/G/B, pp.X/Y/Z and an aov-nested integrator named emission: emission.R/G/B/A). Both layouts
have R,G,B at the top level, but in the raw one they are the FIRST nested integrator's radiance
(the emission if it comes first; in a raw G-buffer they are the emission): the mean scored is read
from <K>.R/G/B beside m2_<K>.R/G/B (K not an emission; nested.img) when a file has such channels,
else from R,G,B. Raw files are given to `bnr analyze` as copies with R,G,B and m2.R/G/B (bit for bit,
under <work>/<scene>/scored/). --no-emission also strips the raw emission channels (any
[m2. | m2_][<prefix>.]emission.*) and top-level R,G,B that are a bit-for-bit copy of such an emission.
The emitters' region comes from the G-buffer's emission.R/G/B in both layouts.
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
# emission.R/G/B, m2.emission.R/G/B (generic); nested.emission.R/G/B/A, m2_nested.emission.R/G/B/A
# (Mitsuba's moment(aov(..., emission=...))), emission.R/G/B/A (an aov G-buffer's nested emission)
EMISSION_RE = re.compile(r"^(m2[._])?([A-Za-z0-9_]+\.)*(emission|emit|emitted)\.[^.]+$", re.IGNORECASE)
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
    """Copies src to dst without its emission channels (EMISSION_RE), nor top-level R,G,B (and A)
    that are a bit-for-bit copy of one of them (a raw file whose first nested integrator is the
    emission); returns the names removed."""
    ch = read_exr(src)
    gone = [n for n in ch if EMISSION_RE.match(n)]
    if all(c in ch for c in "RGB"):
        for n in gone:
            if n.endswith(".R") and not n.lower().startswith("m2"):
                p = n[:-1]
                if all(p + c in ch and np.array_equal(ch[c], ch[p + c]) for c in "RGB"):
                    gone += [c for c in "RGB"]
                    if "A" in ch and p + "A" in ch and np.array_equal(ch["A"], ch[p + "A"]):
                        gone.append("A")
                    break
    write_exr(dst, {n: v for n, v in ch.items() if n not in gone})
    return gone


def rgb(ch, path=""):
    try:
        return np.stack([ch[c] for c in "RGB"], -1)
    except KeyError:
        raise SystemExit(f"{path}: no R,G,B channels (has {sorted(ch)})")


def colour_layout(ch, path=""):
    """Where a file's mean colour and second moments are: {"mean": prefix, "m2": prefix or None,
    "raw": bool}. Raw (Mitsuba's moment(aov(...))): the one prefix K. (not an emission) with K.R/G/B
    beside m2_K.R/G/B, e.g. nested.img.; generic: R,G,B and m2.R/G/B."""
    raw = sorted({n[:-1] for n in ch if n.endswith(".R") and not n.lower().startswith("m2")
                  and all(n[:-1] + c in ch and "m2_" + n[:-1] + c in ch for c in "RGB")
                  and not EMISSION_RE.match(n)})
    if len(raw) > 1:
        raise SystemExit(f"{path}: several raw colours ({', '.join(p + 'R/G/B' for p in raw)}): which is the mean?")
    if raw:
        return {"mean": raw[0], "m2": "m2_" + raw[0], "raw": True}
    if not all(c in ch for c in "RGB"):
        raise SystemExit(f"{path}: no R,G,B channels, nor raw <K>.R/G/B beside m2_<K>.R/G/B (has {sorted(ch)})")
    return {"mean": "", "m2": "m2." if all("m2." + c in ch for c in "RGB") else None, "raw": False}


def mean_rgb(ch, path=""):
    """The mean colour (HxWx3) in either layout (colour_layout)."""
    p = colour_layout(ch, path)["mean"]
    return np.stack([ch[p + c] for c in "RGB"], -1)


def m2_rgb(ch, path=""):
    p = colour_layout(ch, path)["m2"]
    if p is None:
        raise SystemExit(f"{path}: no second moments (m2.R/G/B or m2_<K>.R/G/B) (has {sorted(ch)})")
    return np.stack([ch[p + c] for c in "RGB"], -1)


def colour_view(path, dst):
    """`path` itself if its R,G,B are the mean (generic layout), else a copy at dst with R,G,B and
    m2.R/G/B taken bit for bit from the raw channels: what `bnr analyze` reads."""
    ch = read_exr(path)
    lay = colour_layout(ch, path)
    if not lay["raw"]:
        return path
    out = {c: ch[lay["mean"] + c] for c in "RGB"}
    out.update({"m2." + c: ch[lay["m2"] + c] for c in "RGB"})
    os.makedirs(os.path.dirname(dst), exist_ok=True)
    write_exr(dst, out)
    return dst


def describe_colour(ch, path=""):
    """Which channels hold the mean, and whether top-level R,G,B are that mean (a check: in the raw
    layout they are the first nested integrator's radiance)."""
    lay = colour_layout(ch, path)
    top = all(c in ch for c in "RGB")
    same = top and all(np.array_equal(ch[c], ch[lay["mean"] + c]) for c in "RGB")
    return {"layout": "stock" if lay["raw"] else "generic", "mean_channels": lay["mean"] + "R,G,B",
            "top_level_rgb_is_mean": bool(same)}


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


def away_from_emitters(gbuffer, radius=2):
    """True where no pixel within `radius` (Chebyshev) shows emission in the G-buffer's converged
    emission.R/G/B (the generic name, and what an aov G-buffer's nested integrator named emission
    writes, with an emission.A beside): the region "outside the emitters". None without emission.
    `gbuffer`: a path or read_exr()'s dict."""
    g = read_exr(gbuffer) if isinstance(gbuffer, str) else gbuffer
    have = [c for c in "RGB" if "emission." + c in g]
    if not have:
        return None
    if len(have) < 3:
        raise SystemExit(f"{gbuffer if isinstance(gbuffer, str) else 'G-buffer'}: incomplete emission "
                         f"channels (has emission.{', emission.'.join(have)}; needs emission.R/G/B)")
    e = [g["emission." + c] for c in "RGB"]
    lit = (0.2126 * e[0] + 0.7152 * e[1] + 0.0722 * e[2]) > 0
    near = lit.copy()
    p = np.pad(lit, radius, mode="constant")
    h, w = lit.shape
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            near |= p[radius + dy:radius + dy + h, radius + dx:radius + dx + w]
    return ~near


# The G-buffer's normal and depth as bnr finds them (lib/io layout): the generic names, else the
# usual raw ones (Mitsuba's aov integrator: nn:sh_normal -> nn.X/Y/Z, dd:depth -> dd.T).
NORMAL_NAMES = [("normal.X", "normal.Y", "normal.Z"), ("nn.X", "nn.Y", "nn.Z"), ("sh_normal.X", "sh_normal.Y", "sh_normal.Z")]
DEPTH_NAMES = ["depth", "dd.T", "depth.T"]


def normal_depth(g):
    """(HxWx3 normal, HxW depth, names) from a G-buffer dict, or None without both."""
    n = next((t for t in NORMAL_NAMES if all(c in g for c in t)), None)
    d = next((c for c in DEPTH_NAMES if c in g), None)
    if n is None or d is None:
        return None
    return np.stack([g[c] for c in n], -1), g[d], list(n) + [d]


def dilate_disc(marks, radius):
    """True within Euclidean distance `radius` (dx^2 + dy^2 <= radius^2) of a True pixel."""
    h, w = marks.shape
    out = np.zeros_like(marks)
    p = np.pad(marks, radius, mode="constant")
    for dy in range(-radius, radius + 1):
        hw = 0
        while (hw + 1) ** 2 + dy * dy <= radius * radius:
            hw += 1
        for dx in range(-hw, hw + 1):
            out |= p[radius + dy:radius + dy + h, radius + dx:radius + dx + w]
    return out


def mark_pairs(disc_h, disc_v, shape):
    """Both pixels of every discontinuous horizontal (disc_h: H x W-1) and vertical (V-1 x W) pair."""
    m = np.zeros(shape, dtype=bool)
    m[:, :-1] |= disc_h
    m[:, 1:] |= disc_h
    m[:-1, :] |= disc_v
    m[1:, :] |= disc_v
    return m


def gbuffer_edge_pixels(n, d):
    """bnr::analysis::edge_mask's discontinuities (radius 0): one side background (depth <= 0 or
    +inf), or a relative depth jump > 2 %, or normals at dot < 0.9."""
    ln = np.sqrt(n[..., 0] * n[..., 0] + n[..., 1] * n[..., 1] + n[..., 2] * n[..., 2])
    bg = ~(d > 0) | np.isinf(d)

    def disc(sa, sb):
        a_bg, b_bg = bg[sa], bg[sb]
        da, db = d[sa], d[sb]
        geo = ~a_bg & ~b_bg
        with np.errstate(invalid="ignore", divide="ignore"):
            jump = np.abs(da - db) > 0.02 * np.minimum(da, db)
            na, nb = n[sa], n[sb]
            dot = (na[..., 0] * nb[..., 0] + na[..., 1] * nb[..., 1] + na[..., 2] * nb[..., 2]) / (ln[sa] * ln[sb])
            fold = (ln[sa] > 0) & (ln[sb] > 0) & (dot < 0.9)
        return (a_bg != b_bg) | (geo & (jump | fold))

    h_pairs = disc((slice(None), slice(0, -1)), (slice(None), slice(1, None)))
    v_pairs = disc((slice(0, -1), slice(None)), (slice(1, None), slice(None)))
    return mark_pairs(h_pairs, v_pairs, d.shape)


def radiance_step_pixels(ref_rgb, threshold=0.2, mean_fraction=0.05):
    """bnr::analysis::radiance_edge_mask's steps (radius 0): |Y_a - Y_b| / (Y_a + Y_b + 0.05 mean Y)
    > 0.2 for 4-neighbours a, b (a denominator <= 0 is no step)."""
    y = 0.2126 * ref_rgb[..., 0] + 0.7152 * ref_rgb[..., 1] + 0.0722 * ref_rgb[..., 2]
    off = mean_fraction * y.mean()

    def step(a, b):
        den = a + b + off
        with np.errstate(invalid="ignore", divide="ignore"):
            return (den > 0) & (np.abs(a - b) / np.where(den > 0, den, 1.0) > threshold)

    return mark_pairs(step(y[:, :-1], y[:, 1:]), step(y[:-1, :], y[1:, :]), y.shape)


REGIONS = ("gbuffer_edges", "radiance_edges", "flat")


def edge_regions(gbuffer, ref_rgb, radius=3):
    """The three regions of docs/analysis.md (a partition): within `radius` px of a G-buffer
    discontinuity; within `radius` px of a step of the reference's luminance and not a G-buffer edge;
    neither. None without normal and depth in the G-buffer."""
    nd = normal_depth(gbuffer)
    if nd is None:
        return None
    ge = dilate_disc(gbuffer_edge_pixels(nd[0], nd[1]), radius)
    re_ = dilate_disc(radiance_step_pixels(ref_rgb), radius)
    return {"gbuffer_edges": ge, "radiance_edges": re_ & ~ge, "flat": ~ge & ~re_}


def metrics(img, ref_y, mc_in, sigma_mc, outside=None, regions=None):
    y = luminance(img)
    e = y - ref_y
    m = {"mse": float(np.mean(e * e))}
    # MSE outside the emitters (2 px around them excluded): error moved there, not added or removed
    m["mse_out"] = float(np.mean((e * e)[outside])) if outside is not None else m["mse"]
    for s, key in ((1.0, "pmse"), (1.48, "pmse_1.48"), (2.0, "pmse_2")):
        g = gaussian_blur(e, s)
        m[key] = float(np.mean(g * g))
        if key == "pmse" and regions:
            for name, mask in regions.items():  # blurred on the whole image, averaged over the region
                m["mse_" + name] = float(np.mean((e * e)[mask])) if mask.any() else float("nan")
                m["pmse_" + name] = float(np.mean((g * g)[mask])) if mask.any() else float("nan")
    m["lf25"] = lf_fraction(e)
    m["wlf"] = whitened_lf(e, sigma_mc)
    m["energy"] = float(y.mean() / luminance(mc_in).mean() - 1.0)
    m["energy_ref"] = float(y.mean() / ref_y.mean() - 1.0)  # against the converged reference
    m["mean_y"] = float(y.mean())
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


def _num(v):
    return float("nan") if v is None else float(v)


def analyze(args, image, reference, mc_input, gbuffer, n, out_json):
    """Scores `image` and the MC input with `bnr analyze`; returns (ours, mc, pixels) with the keys
    of metrics() (the region keys mse_<region> / pmse_<region> when analyze reports the regions) and
    the regions' pixel counts."""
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
        m = {k: _num(a["all"][side].get(v)) for k, v in ANALYZE_KEYS.items()}
        region = a.get("outside_emitters", a["all"])
        m["mse_out"] = _num(region[side]["mse"])
        m["energy"] = _num(a["all"]["ratio"]["energy"]) if side == "image" else 0.0
        for name in REGIONS:
            if name in a:
                m["mse_" + name] = _num(a[name][side]["mse"])
                m["pmse_" + name] = _num(a[name][side]["pmse_s1"])
        out.append(m)
    pixels = {name: int(a[name]["image"]["pixels"]) for name in REGIONS + ("outside_emitters",) if name in a}
    return out[0], out[1], pixels


def check_agreement(what, analyzed, numpy_metrics):
    """bnr analyze and the numpy metrics above are two implementations of one definition: the
    pixel metrics must agree to float precision. The spectral ones differ by construction (numpy's
    wLF removes the mean over every pixel and counts the DC bin in the band; bnr analyze removes it
    over the pixels with a noise level and leaves DC out): a few % on noise-like errors, more on a
    blotchy one whose mean is large (the poster's: 1.47 against 1.68). They are not compared; the
    recorded values are bnr analyze's, numpy's wLF is kept as wlf_numpy. A region numpy could not
    compute (no normal/depth it recognises) is not compared either."""
    for k, v in analyzed.items():
        if k in ("lf25", "wlf") or k not in numpy_metrics:
            continue
        w = numpy_metrics[k]
        if np.isnan(v) and np.isnan(w):
            continue
        if k in ("energy", "neg"):
            tol = 1e-6
        else:
            tol = 2e-4 * max(abs(v), abs(w)) + 1e-15
        if not abs(v - w) <= tol:
            raise SystemExit(f"{what}: bnr analyze and numpy disagree on {k}: {v!r} vs {w!r}")


def ratio(a, b):
    """a / b; NaN when undefined (b = 0 or either NaN), so that JSON readers see a missing value."""
    a, b = float(a), float(b)
    if np.isnan(a) or np.isnan(b) or b == 0.0:
        return float("nan")
    return a / b


# Per-frame ratios ours / MC (key -> the metric): every "case" bar needs them per frame.
FRAME_RATIOS = ["mse", "mse_out", "pmse", "pmse_1.48", "pmse_2"] + [
    f"{k}_{r}" for r in REGIONS for k in ("mse", "pmse")]


def evaluate_scene(args, scene):
    sdir = os.path.join(args.renders, scene)
    ref_path = os.path.join(sdir, "reference.exr")
    ref = read_exr(ref_path)
    ref_rgb = mean_rgb(ref, ref_path)
    ref_y = luminance(ref_rgb)
    ref_var = np.maximum(0.0, m2_rgb(ref, ref_path) - ref_rgb ** 2)
    gbuffer = os.path.join(sdir, "gbuffer.exr")
    gbuffer_scored = gbuffer  # the emitters' region comes from the full G-buffer in every case
    g_full = read_exr(gbuffer)
    outside = away_from_emitters(g_full)
    regions = edge_regions(g_full, ref_rgb)
    odir = os.path.join(args.work, scene)
    os.makedirs(odir, exist_ok=True)
    scored_dir = os.path.join(odir, "scored")  # raw files as R,G,B + m2.R/G/B copies for bnr analyze
    ref_scored = colour_view(ref_path, os.path.join(scored_dir, "reference.exr")) if args.analyze else ref_path
    layouts = {"reference.exr": describe_colour(ref, ref_path),
               "gbuffer.exr": {"normal_depth": normal_depth(g_full)[2] if normal_depth(g_full) else None,
                               "emission": outside is not None}}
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
        frame_ch = read_exr(p)
        mc = mean_rgb(frame_ch, p)
        out_ch = read_exr(out)
        ours = mean_rgb(out_ch, out)
        if ours.shape != mc.shape:
            raise SystemExit(f"{out}: size {ours.shape} differs from the input's {mc.shape}")
        sigma_mc = np.sqrt(ref_var / n) @ LUM
        m_mc = metrics(mc, ref_y, mc, sigma_mc, outside, regions)
        m_ours = metrics(ours, ref_y, mc, sigma_mc, outside, regions)
        pixels = {k: int(v.sum()) for k, v in (regions or {}).items()}
        if outside is not None:
            pixels["outside_emitters"] = int(outside.sum())
        if args.analyze:  # the numbers recorded are bnr analyze's; numpy's must agree with them
            a_ours, a_mc, a_px = analyze(
                args, colour_view(out, os.path.join(scored_dir, f"out_n{n}_s{seed}.exr")), ref_scored,
                colour_view(p, os.path.join(scored_dir, os.path.basename(p))), gbuffer_scored, n,
                os.path.join(odir, f"analyze_n{n}_s{seed}.json"))
            check_agreement(f"{scene} N={n} s{seed} (ours)", a_ours, m_ours)
            check_agreement(f"{scene} N={n} s{seed} (MC)", a_mc, m_mc)
            for k, v in a_px.items():
                if k in pixels and pixels[k] != v:
                    raise SystemExit(f"{scene} N={n} s{seed}: bnr analyze and numpy disagree on the pixels of "
                                     f"{k}: {v} vs {pixels[k]}")
            pixels.update(a_px)
            m_ours["wlf_numpy"], m_mc["wlf_numpy"] = m_ours["wlf"], m_mc["wlf"]
            m_ours.update(a_ours)
            m_mc.update(a_mc)
        r = {"n": n, "seed": seed, "time_s": round(dt, 3), "mc": m_mc, "ours": m_ours,
             "scored_by": "bnr analyze (numpy agrees)" if args.analyze else "numpy",
             "emission_inputs": args.emission and has_emission(p),
             "cli_emission_messages": args.emission_messages,
             "mc_colour": describe_colour(frame_ch, p)}
        for k in FRAME_RATIOS:
            if k in m_ours and k in m_mc:
                r[k + "_ratio"] = ratio(m_ours[k], m_mc[k])
        r["region_pixels"] = pixels
        # METHOD.md's energy bar, against the reference: the output's distance from it minus MC's
        r["energy_ref_mc"] = m_mc["energy_ref"]
        r["energy_ref_ours"] = m_ours["energy_ref"]
        yr = float(ref_y.mean())
        r["energy_vs_ref_excess"] = (abs(m_ours["mean_y"] - yr) - abs(m_mc["mean_y"] - yr)) / yr
        per_frame[os.path.basename(p)] = r
        by_n.setdefault(n, []).append((os.path.basename(p), r))
        if args.verbose:
            print(f"  {scene} N={n} s{seed}: pMSE ratio {r['pmse_ratio']:.4f}, "
                  f"MSE ratio {r['mse_ratio']:.4f}, energy vs ref excess {100 * r['energy_vs_ref_excess']:+.3f}% "
                  f"({dt:.2f} s)", flush=True)
    summary = {}
    for n, named in sorted(by_n.items()):
        rs = [r for _, r in named]

        def avg(method, key):
            return float(np.mean([r[method][key] for r in rs]))
        s = {"frames": len(rs)}
        for key in FRAME_RATIOS:
            if all(key in r["ours"] and key in r["mc"] for r in rs):
                s[key + "_mc"] = avg("mc", key)
                s[key + "_ours"] = avg("ours", key)
                s[key + "_ratio"] = ratio(s[key + "_ours"], s[key + "_mc"])
        for key in ("lf25", "wlf", "energy", "energy_ref", "neg"):
            s[key + "_mc"] = avg("mc", key)
            s[key + "_ours"] = avg("ours", key)
        # The energy bar holds per frame, not only on the mean over the seeds.
        s["energy_worst_frame_ours"] = max((r["ours"]["energy"] for r in rs), key=abs)
        worst = max(named, key=lambda fr: fr[1]["energy_vs_ref_excess"])
        s["energy_vs_ref_excess_worst"] = worst[1]["energy_vs_ref_excess"]
        s["energy_vs_ref_excess_worst_frame"] = worst[0]
        for key in ("pmse_ratio", "mse_ratio"):
            s[key + "_worst_frame"] = float(np.nanmax([r[key] for r in rs]))
        s["nonfinite_ours"] = int(sum(r["ours"]["nonfinite"] for r in rs))
        s["time_s"] = float(np.mean([r["time_s"] for r in rs]))
        summary[n] = s
    return {"per_frame": per_frame, "per_n": summary, "stripped_channels": stripped, "layouts": layouts}


def has_emission(path):
    return any(EMISSION_RE.match(n) for n in read_exr(path))


COLUMNS = [("MSE ratio", "mse_ratio", "{:.4f}"), ("MSE ratio outside emitters", "mse_out_ratio", "{:.4f}"),
           ("MSE ratio G-buffer edges", "mse_gbuffer_edges_ratio", "{:.4f}"),
           ("MSE ratio radiance edges", "mse_radiance_edges_ratio", "{:.4f}"),
           ("MSE ratio flat", "mse_flat_ratio", "{:.4f}"),
           ("pMSE ratio σ=1", "pmse_ratio", "{:.4f}"),
           ("LF(0.25) MC", "lf25_mc", "{:.3f}"), ("LF(0.25) ours", "lf25_ours", "{:.3f}"),
           ("wLF MC", "wlf_mc", "{:.3f}"), ("wLF ours", "wlf_ours", "{:.3f}"),
           ("energy ours", "energy_ours", "{:+.2%}"),
           ("energy vs ref. excess, worst frame", "energy_vs_ref_excess_worst", "{:+.3%}"),
           ("neg px MC", "neg_mc", "{:.2%}"), ("neg px ours", "neg_ours", "{:.2%}")]


def _cell(row, key, fmt):
    v = row.get(key)
    return "–" if v is None or (isinstance(v, float) and np.isnan(v)) else fmt.format(v)


def _mean(values, worst=False):
    v = [x for x in values if x is not None and not (isinstance(x, float) and np.isnan(x))]
    if not v:
        return None
    return float(np.max(v) if worst else np.mean(v))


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
                         + " | ".join(_cell(row, k, fmt) for _, k, fmt in COLUMNS) + " |")
        rows = [results[s]["per_n"][n] for s in scenes if n in results[s]["per_n"]]
        mean[n] = {k: _mean([r.get(k) for r in rows]) for _, k, _ in COLUMNS}
        mean[n]["worst_pmse_ratio"] = _mean([r["pmse_ratio"] for r in rows], worst=True)
        mean[n]["worst_mse_ratio"] = _mean([r["mse_ratio"] for r in rows], worst=True)
        mean[n]["energy_vs_ref_excess_worst"] = _mean([r["energy_vs_ref_excess_worst"] for r in rows], worst=True)
        lines.append(f"| **mean** | {n} | {len(rows)} | "
                     + " | ".join(_cell(mean[n], k, fmt) for _, k, fmt in COLUMNS) + " |")
    return "\n".join(lines), mean


def identity_check(results):
    """--identity's self-test: every per-frame and per-N ratio exactly 1 (NaN only where MC's own value
    is 0, e.g. an empty region) and every energy excess against the reference exactly 0."""
    bad, ratios, frames = [], 0, 0
    for scene, r in results.items():
        for name, f in r["per_frame"].items():
            frames += 1
            for k, v in f.items():
                if k.endswith("_ratio") and not np.isnan(v):
                    ratios += 1
                    if v != 1.0:
                        bad.append(f"{scene}/{name} {k} = {v!r}")
            if f["energy_vs_ref_excess"] != 0.0:
                bad.append(f"{scene}/{name} energy_vs_ref_excess = {f['energy_vs_ref_excess']!r}")
        for n, s in r["per_n"].items():
            for k, v in s.items():
                if k.endswith("_ratio") and not np.isnan(v):
                    ratios += 1
                    if v != 1.0:
                        bad.append(f"{scene} N={n} {k} = {v!r}")
            if s["energy_vs_ref_excess_worst"] != 0.0:
                bad.append(f"{scene} N={n} energy_vs_ref_excess_worst = {s['energy_vs_ref_excess_worst']!r}")
    if bad:
        raise SystemExit("identity self-test FAILED:\n  " + "\n  ".join(bad[:20]))
    print(f"identity self-test passed: {ratios} ratios exactly 1, {frames} frames with an energy excess of exactly 0")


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
    odd = sorted(f"{s}/{name}" for s, r in results.items() for name, f in r["per_frame"].items()
                 if not f["mc_colour"]["top_level_rgb_is_mean"])
    if odd:
        print(f"  note: in {len(odd)} frame(s) (e.g. {odd[0]}) the top-level R,G,B are not the mean "
              f"(scored from {results[odd[0].split('/')[0]]['per_frame'][odd[0].split('/', 1)[1]]['mc_colour']['mean_channels']}); "
              "a command that reads R,G,B gets another image")
    if args.identity:
        identity_check(results)
    if args.json:
        doc = {"command": "identity" if args.identity else args.cmd, "extra": args.extra,
               "renders": args.renders, "emission_inputs": args.emission,
               "scenes": {s: {"per_n": {str(n): v for n, v in r["per_n"].items()},
                              "per_frame": r["per_frame"],
                              "stripped_channels": r["stripped_channels"],
                              "layouts": r["layouts"]}
                          for s, r in results.items()},
               "mean_over_scenes": {str(n): v for n, v in mean.items()},
               "markdown": md}
        with open(args.json, "w") as fh:
            json.dump(doc, fh, indent=1)


if __name__ == "__main__":
    main()
