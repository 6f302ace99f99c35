#!/usr/bin/env python3
"""Render Mitsuba 3 test scenes for measuring bnr on real Monte Carlo renders.

For every scene this writes, under OUT/<scene>/ (generic layout, float32 EXR):

  frame_n<N>_s<seed>.exr  R,G,B = mean of the pixel's N samples,
                          m2.R,m2.G,m2.B = mean of their squares (RGB second moment)
  gbuffer.exr             normal.X/Y/Z (shading normal), depth (planar view-space depth, computed
                          from the position; Mitsuba's own "depth" AOV, kept in the raw file, is
                          the distance along the camera ray; 0 on a miss), albedo.R/G/B,
                          position.X/Y/Z (world space); antialiased (box filter, --spp-gbuffer)
  reference.exr           R,G,B and m2.R,m2.G,m2.B from --spp-ref samples
  mitsuba_raw_frame_n4.exr  the N = 4, seed 0 frame exactly as Mitsuba's film writes it
                          for moment(aov(path))
  mitsuba_raw_gbuffer.exr   the G-buffer exactly as Mitsuba's aov integrator writes it
  info.json               spp, Mitsuba seeds, render times and the sanity checks

Frames are rendered with the box reconstruction filter (radius 0.5 px) so that every pixel's
moments are those of its own samples. The integrator is moment(aov(path)): Mitsuba's moment
integrator squares the XYZ colour of its nested integrator, but it also squares every AOV channel,
so an aov integrator that passes the path tracer's RGB through ("img") yields true RGB moments
(channels nested.img.R/G/B and m2_nested.img.R/G/B).

Everything is deterministic: each (N, seed) frame, each reference chunk and the G-buffer uses its
own fixed Mitsuba sampler seed (see mitsuba_seed()), so all outputs are statistically independent
of one another and identical from run to run on the same variant.
"""

import argparse
import glob
import json
import os
import sys
import time

# ---------------------------------------------------------------------------------------------
# LLVM: Mitsuba's llvm_* variants crash with Debian 12's libLLVM 15; point Dr.Jit at LLVM 19.
_LLVM_CANDIDATES = [
    "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1",
    "/usr/lib/x86_64-linux-gnu/libLLVM-19.so",
    "/usr/lib/llvm-19/lib/libLLVM.so.19.1",
    "/usr/lib/llvm-19/lib/libLLVM-19.so",
    "/usr/lib/llvm-19/lib/libLLVM.so",
]


def _setup_llvm():
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        return
    cands = _LLVM_CANDIDATES + sorted(glob.glob("/usr/lib/*/libLLVM*.so.19*"))
    for c in cands:
        if os.path.exists(c):
            os.environ["DRJIT_LIBLLVM_PATH"] = os.path.realpath(c)
            return


_setup_llvm()

import numpy as np  # noqa: E402
import mitsuba as mi  # noqa: E402

SCENES = ("cornell", "fog", "caustics")
FRAME_SPPS = (1, 4, 16, 64)
EXTRA_SEEDS_AT_4 = (1, 2, 3)  # seeds 0..3 at N = 4; seed 0 for every N

FRAME_CHANNELS = ["R", "G", "B", "m2.R", "m2.G", "m2.B"]
GBUFFER_CHANNELS = ["normal.X", "normal.Y", "normal.Z", "depth",
                    "albedo.R", "albedo.G", "albedo.B",
                    "position.X", "position.Y", "position.Z"]
GBUFFER_AOVS = "nn:sh_normal,depth:depth,aa:albedo,pp:position"
# raw Mitsuba name -> generic name
GBUFFER_MAP = {"nn.X": "normal.X", "nn.Y": "normal.Y", "nn.Z": "normal.Z", "depth.T": "depth",
               "aa.R": "albedo.R", "aa.G": "albedo.G", "aa.B": "albedo.B",
               "pp.X": "position.X", "pp.Y": "position.Y", "pp.Z": "position.Z"}
FRAME_MAP = {"nested.img.R": "R", "nested.img.G": "G", "nested.img.B": "B",
             "m2_nested.img.R": "m2.R", "m2_nested.img.G": "m2.G", "m2_nested.img.B": "m2.B"}

LUM = np.array([0.2126, 0.7152, 0.0722])

# Fog medium (homogeneous, isotropic): mean free path 1/sigma_t = 2 scene units (the box is 2 wide)
FOG_SIGMA_T = 0.5
FOG_ALBEDO = 0.85


def mitsuba_seed(kind, n=0, s=0, chunk=0):
    """Distinct, fixed sampler seed for every render (independent sample streams)."""
    if kind == "frame":
        return 1 + s + 16 * n          # N=1: 17..20, N=4: 65..68, N=16: 257.., N=64: 1025..
    if kind == "gbuffer":
        return 999_999
    if kind == "reference":
        return 1_000_000 + chunk
    raise ValueError(kind)


# ---------------------------------------------------------------------------------------------
# Scenes

def _film_box(d, size):
    d["sensor"]["film"]["width"] = size
    d["sensor"]["film"]["height"] = size
    d["sensor"]["film"]["rfilter"] = {"type": "box"}
    d["sensor"]["film"]["pixel_format"] = "rgb"
    d["sensor"]["film"]["component_format"] = "float32"
    d["sensor"]["sampler"] = {"type": "independent", "sample_count": 4}
    return d


def scene_dict(name, size, for_gbuffer=False):
    """Returns (scene dict without integrator, inner light-transport integrator dict)."""
    T = mi.ScalarTransform4f
    d = _film_box(mi.cornell_box(), size)
    d.pop("integrator", None)
    if name == "cornell":
        return d, {"type": "path", "max_depth": 8}
    if name == "fog":
        # The same box filled with fog: a null-BSDF cube slightly larger than the box carries the
        # medium as its interior, so the walls, boxes and light are all inside it. Camera rays
        # enter through the cube's front face (the box's open side). The G-buffer is that of the
        # surfaces (rendered without the fog cube, which would otherwise be the first hit).
        if not for_gbuffer:
            d["fog"] = {
                "type": "cube",
                "to_world": T().scale([1.001, 1.001, 1.001]),
                "bsdf": {"type": "null"},
                "interior": {
                    "type": "homogeneous",
                    "sigma_t": FOG_SIGMA_T,
                    "albedo": {"type": "rgb", "value": [FOG_ALBEDO] * 3},
                    "phase": {"type": "isotropic"},
                },
            }
        return d, {"type": "volpath", "max_depth": 16}
    if name == "caustics":
        # A glass sphere on a checkered floor in the Cornell box, lit only by a small spherical
        # area light at the back left, at mid height, so that the sphere focuses a caustic onto the floor in
        # front of it on the right. (A spot/point light cannot produce a caustic in a
        # unidirectional path tracer: the light path floor -> glass -> light has to hit the light.)
        for k in ("light", "large-box", "small-box"):
            d.pop(k)
        d["checker"] = {
            "type": "diffuse",
            "reflectance": {
                "type": "checkerboard",
                "color0": {"type": "rgb", "value": [0.15, 0.15, 0.15]},
                "color1": {"type": "rgb", "value": [0.8, 0.8, 0.8]},
                "to_uv": T().scale([5.0, 5.0, 1.0]),
            },
        }
        d["floor"]["bsdf"] = {"type": "ref", "id": "checker"}
        d["glass-sphere"] = {
            "type": "sphere",
            "center": [0.1, -0.62, 0.15],
            "radius": 0.38,
            "bsdf": {"type": "dielectric", "int_ior": 1.5, "ext_ior": 1.0},
        }
        d["small-light"] = {
            "type": "sphere",
            "center": [-0.6, 0.15, -0.6],
            "radius": 0.1,
            "emitter": {"type": "area", "radiance": {"type": "rgb", "value": [24.0, 21.0, 16.0]}},
        }
        return d, {"type": "path", "max_depth": 12}
    raise ValueError(f"unknown scene {name!r}")


def moment_integrator(inner):
    return {"type": "moment", "nested": {"type": "aov", "aovs": "", "img": inner}}


def gbuffer_integrator():
    return {"type": "aov", "aovs": GBUFFER_AOVS}


# ---------------------------------------------------------------------------------------------
# I/O

def write_exr(path, arr, names):
    arr = np.ascontiguousarray(arr, dtype=np.float32)
    assert arr.shape[2] == len(names)
    tmp = path + ".tmp.exr"
    mi.Bitmap(arr, pixel_format=mi.Bitmap.PixelFormat.MultiChannel,
              channel_names=list(names)).write(tmp)
    os.replace(tmp, path)


def read_exr(path):
    """Returns {channel name: HxW float32 array}."""
    bm = mi.Bitmap(path)
    names = [f.name for f in bm.struct_()]
    a = np.array(bm)
    if a.ndim == 2:
        a = a[..., None]
    return {n: a[..., i] for i, n in enumerate(names)}


def film_channels(scene):
    bm = scene.sensors()[0].film().bitmap()
    names = [f.name for f in bm.struct_()]
    return bm, names, np.array(bm)


def render_moments(scene, spp, seed):
    """Renders with the moment(aov(path)) integrator; returns (raw bitmap, names, m1, m2) with
    m1, m2 HxWx3 float64 (RGB first and second moments of the pixel's samples)."""
    mi.render(scene, spp=spp, seed=seed)
    bm, names, a = film_channels(scene)
    idx = {n: i for i, n in enumerate(names)}
    m1 = np.stack([a[..., idx["nested.img." + c]] for c in "RGB"], -1).astype(np.float64)
    m2 = np.stack([a[..., idx["m2_nested.img." + c]] for c in "RGB"], -1).astype(np.float64)
    return bm, names, m1, m2


# ---------------------------------------------------------------------------------------------
# Checks

def lum(rgb):
    return rgb @ LUM


def check_moments(m1, m2):
    bad = ~np.isfinite(m1).all(-1) | ~np.isfinite(m2).all(-1)
    m1f, m2f = np.nan_to_num(m1), np.nan_to_num(m2)
    sq = m1f * m1f
    strict = (m2f < sq).any(-1)
    tol = (m2f < sq * (1 - 1e-4) - 1e-12).any(-1)  # beyond float32 rounding
    worst = float(np.max(np.where(sq > 0, (sq - m2f) / np.maximum(sq, 1e-30), 0.0)))
    return {"nonfinite_pixels": int(bad.sum()),
            "m2_lt_m1sq_pixels_strict": int(strict.sum()),
            "m2_lt_m1sq_pixels_beyond_1e-4": int(tol.sum()),
            "m2_lt_m1sq_worst_rel": worst,
            "negative_channel_pixels": int((m1f < 0).any(-1).sum())}


def load_moments(path):
    ch = read_exr(path)
    m1 = np.stack([ch[c] for c in "RGB"], -1).astype(np.float64)
    m2 = np.stack([ch["m2." + c] for c in "RGB"], -1).astype(np.float64)
    return m1, m2


def scene_checks(sdir, frames):
    out = {"files": {}}
    for f in frames + ["reference.exr"]:
        p = os.path.join(sdir, f)
        if os.path.exists(p):
            out["files"][f] = check_moments(*load_moments(p))
    g = read_exr(os.path.join(sdir, "gbuffer.exr"))
    out["files"]["gbuffer.exr"] = {
        "nonfinite_pixels": int(sum((~np.isfinite(v)).sum() for v in g.values())),
        "channels": sorted(g.keys())}
    ref1, _ = load_moments(os.path.join(sdir, "reference.exr"))
    yref = lum(ref1).mean()
    out["reference_mean_luminance"] = float(yref)
    out["frame_mean_luminance_rel_diff"] = {}
    for f in frames:
        m1, _ = load_moments(os.path.join(sdir, f))
        out["frame_mean_luminance_rel_diff"][f] = float(lum(m1).mean() / yref - 1.0)
    return out


# ---------------------------------------------------------------------------------------------

def frame_list():
    fl = [(n, 0) for n in FRAME_SPPS] + [(4, s) for s in EXTRA_SEEDS_AT_4]
    return fl


def render_scene(name, args, log):
    sdir = os.path.join(args.out, name)
    os.makedirs(sdir, exist_ok=True)
    info_path = os.path.join(sdir, "info.json")
    info = {}
    if os.path.exists(info_path):
        with open(info_path) as fh:
            info = json.load(fh)
    info.update({"scene": name, "size": args.size, "variant": mi.variant(),
                 "mitsuba_version": mi.__version__})
    info.setdefault("times_s", {})
    info.setdefault("seeds", {})

    def need(fname):
        return args.force or not os.path.exists(os.path.join(sdir, fname))

    sd, inner = scene_dict(name, args.size)
    info["integrator"] = moment_integrator(inner)
    if name == "fog":
        info["fog"] = {"sigma_t": FOG_SIGMA_T, "albedo": FOG_ALBEDO, "phase": "isotropic"}
    scene = None

    def get_scene():
        nonlocal scene
        if scene is None:
            t = time.time()
            scene = mi.load_dict({**sd, "integrator": moment_integrator(inner)})
            log(f"  [{name}] scene loaded in {time.time() - t:.1f} s")
        return scene

    # --- frames
    frames = []
    for n, s in frame_list():
        fname = f"frame_n{n}_s{s}.exr"
        frames.append(fname)
        raw_needed = (n == 4 and s == 0 and need("mitsuba_raw_frame_n4.exr"))
        if not need(fname) and not raw_needed:
            continue
        seed = mitsuba_seed("frame", n, s)
        t = time.time()
        bm, names, m1, m2 = render_moments(get_scene(), n, seed)
        dt = time.time() - t
        write_exr(os.path.join(sdir, fname), np.concatenate([m1, m2], -1), FRAME_CHANNELS)
        if n == 4 and s == 0:
            tmp = os.path.join(sdir, "mitsuba_raw_frame_n4.tmp.exr")
            bm.write(tmp)
            os.replace(tmp, os.path.join(sdir, "mitsuba_raw_frame_n4.exr"))
            info["raw_frame_channels"] = names
        info["times_s"][fname] = round(dt, 2)
        info["seeds"][fname] = seed
        log(f"  [{name}] {fname}: {n} spp, seed {seed}, {dt:.1f} s")

    # --- reference (chunked, each chunk its own seed; moments averaged in float64). The running
    # sums are checkpointed to ref_accum.npz, so an interrupted or shorter reference is resumed
    # or extended (e.g. 4096 -> 8192 spp) with exactly the result of a direct run.
    ref_path = os.path.join(sdir, "reference.exr")
    acc_path = os.path.join(sdir, "ref_accum.npz")
    chunk = min(args.ref_chunk, args.spp_ref)
    if args.spp_ref % chunk:
        raise SystemExit("--spp-ref must be a multiple of --ref-chunk")
    nchunks = args.spp_ref // chunk
    have_ref = (os.path.exists(ref_path) and info.get("spp_ref") == args.spp_ref)
    if args.force or not have_ref:
        s1 = np.zeros((args.size, args.size, 3))
        s2 = np.zeros_like(s1)
        done, t_prev = 0, 0.0
        if os.path.exists(acc_path) and not args.force:
            acc = np.load(acc_path)
            if (int(acc["chunk_spp"]) == chunk and acc["s1"].shape == s1.shape
                    and int(acc["chunks_done"]) <= nchunks):
                s1, s2 = acc["s1"].copy(), acc["s2"].copy()
                done, t_prev = int(acc["chunks_done"]), float(acc["time_s"])
                log(f"  [{name}] reference: resuming from {done * chunk} spp")
        t0 = time.time()
        last_ckpt = t0
        for k in range(done, nchunks):
            _, _, m1, m2 = render_moments(get_scene(), chunk, mitsuba_seed("reference", chunk=k))
            s1 += m1
            s2 += m2
            now = time.time()
            if now - last_ckpt > 60 or k + 1 == nchunks:
                np.savez(acc_path, s1=s1, s2=s2, chunks_done=k + 1, chunk_spp=chunk,
                         time_s=t_prev + now - t0)
                last_ckpt = now
                el = now - t0
                log(f"  [{name}] reference {(k + 1) * chunk}/{args.spp_ref} spp, {el:.0f} s"
                    f" (eta {el / (k + 1 - done) * (nchunks - k - 1):.0f} s)")
        dt = t_prev + time.time() - t0
        write_exr(ref_path, np.concatenate([s1 / nchunks, s2 / nchunks], -1), FRAME_CHANNELS)
        info["times_s"]["reference.exr"] = round(dt, 2)
        info["spp_ref"] = args.spp_ref
        info["seeds"]["reference.exr"] = f"{mitsuba_seed('reference', chunk=0)} + k, k = 0..{nchunks - 1}"
        info["reference_chunk_spp"] = chunk
        with open(info_path, "w") as fh:
            json.dump(info, fh, indent=1)

    # --- G-buffer (surfaces only: the fog scene's G-buffer is the box without the fog cube)
    if need("gbuffer.exr") or need("mitsuba_raw_gbuffer.exr"):
        gd, _ = scene_dict(name, args.size, for_gbuffer=True)
        gscene = mi.load_dict({**gd, "integrator": gbuffer_integrator()})
        seed = mitsuba_seed("gbuffer")
        t = time.time()
        mi.render(gscene, spp=args.spp_gbuffer, seed=seed)
        bm, names, a = film_channels(gscene)
        dt = time.time() - t
        idx = {n: i for i, n in enumerate(names)}
        inv = {v: k for k, v in GBUFFER_MAP.items()}
        g = np.stack([a[..., idx[inv[c]]] for c in GBUFFER_CHANNELS], -1)
        # Mitsuba's "depth" AOV is the distance along the camera ray; the generic layout's depth is
        # planar (view-space z, "linear depth"): the distance of the (pixel-averaged) world position
        # from the camera plane. 0 where the pixel saw nothing (like Mitsuba's).
        cam = np.array(gd["sensor"]["to_world"].matrix, dtype=np.float64)
        origin, fwd = cam[:3, 3], cam[:3, 2] / np.linalg.norm(cam[:3, 2])
        pos = g[..., 7:10].astype(np.float64)
        ray_depth = g[..., 3]
        g[..., 3] = np.where(ray_depth > 0, (pos - origin) @ fwd, 0.0)
        info["gbuffer_depth"] = "planar view-space z (Mitsuba's depth AOV, in the raw file, is the ray distance)"
        write_exr(os.path.join(sdir, "gbuffer.exr"), g, GBUFFER_CHANNELS)
        tmp = os.path.join(sdir, "mitsuba_raw_gbuffer.tmp.exr")
        bm.write(tmp)
        os.replace(tmp, os.path.join(sdir, "mitsuba_raw_gbuffer.exr"))
        info["raw_gbuffer_channels"] = names
        info["times_s"]["gbuffer.exr"] = round(dt, 2)
        info["seeds"]["gbuffer.exr"] = seed
        info["spp_gbuffer"] = args.spp_gbuffer
        info["gbuffer_integrator"] = gbuffer_integrator()
        log(f"  [{name}] gbuffer: {args.spp_gbuffer} spp, {dt:.1f} s")

    # --- checks (always, also on outputs from an earlier run)
    if "raw_frame_channels" not in info:
        info["raw_frame_channels"] = sorted(read_exr(
            os.path.join(sdir, "mitsuba_raw_frame_n4.exr")).keys())
    if "raw_gbuffer_channels" not in info:
        info["raw_gbuffer_channels"] = sorted(read_exr(
            os.path.join(sdir, "mitsuba_raw_gbuffer.exr")).keys())
    info["checks"] = scene_checks(sdir, frames)
    with open(info_path, "w") as fh:
        json.dump(info, fh, indent=1)
    return info


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", default=",".join(SCENES),
                    help="comma-separated subset of " + ",".join(SCENES))
    ap.add_argument("--size", type=int, default=256, help="image width = height (default 256)")
    ap.add_argument("--spp-ref", type=int, default=8192, help="reference spp (default 8192)")
    ap.add_argument("--ref-chunk", type=int, default=32,
                    help="spp per reference render pass (default 32: the fastest of 8/16/32/64)")
    ap.add_argument("--spp-gbuffer", type=int, default=16, help="G-buffer spp (default 16)")
    ap.add_argument("--out", default="/work/renders", help="output folder (default /work/renders)")
    ap.add_argument("--variant", default="llvm_ad_rgb",
                    help="Mitsuba variant (default llvm_ad_rgb; scalar_rgb is ~10x slower)")
    ap.add_argument("--force", action="store_true", help="re-render existing outputs")
    args = ap.parse_args()

    try:
        mi.set_variant(args.variant)
    except Exception as e:  # e.g. no usable libLLVM
        print(f"variant {args.variant} unavailable ({e}); falling back to scalar_rgb",
              file=sys.stderr)
        mi.set_variant("scalar_rgb")

    def log(msg):
        print(msg, flush=True)

    log(f"mitsuba {mi.__version__}, variant {mi.variant()}, "
        f"DRJIT_LIBLLVM_PATH={os.environ.get('DRJIT_LIBLLVM_PATH')}")
    t_all = time.time()
    summary = {}
    for name in [s.strip() for s in args.scenes.split(",") if s.strip()]:
        t = time.time()
        info = render_scene(name, args, log)
        summary[name] = info
        log(f"[{name}] done in {time.time() - t:.1f} s")

    log(f"\ntotal {time.time() - t_all:.1f} s\n")
    log("| scene | ref spp | ref mean Y | N=64 mean-Y rel. diff | non-finite px | "
        "M2<M1^2 px (strict / beyond 1e-4) | worst rel. |")
    log("|---|---|---|---|---|---|---|")
    for name, info in summary.items():
        c = info["checks"]
        nonfin = sum(v["nonfinite_pixels"] for v in c["files"].values())
        strict = sum(v.get("m2_lt_m1sq_pixels_strict", 0) for v in c["files"].values())
        tol = sum(v.get("m2_lt_m1sq_pixels_beyond_1e-4", 0) for v in c["files"].values())
        worst = max(v.get("m2_lt_m1sq_worst_rel", 0) for v in c["files"].values())
        log(f"| {name} | {info.get('spp_ref')} | {c['reference_mean_luminance']:.5f} | "
            f"{c['frame_mean_luminance_rel_diff']['frame_n64_s0.exr']:+.4%} | {nonfin} | "
            f"{strict} / {tol} | {worst:.2e} |")
    for name, info in summary.items():
        d = info["checks"]["frame_mean_luminance_rel_diff"]
        log(f"{name}: mean-Y rel. diff vs reference: "
            + ", ".join(f"{k[:-4]} {v:+.3%}" for k, v in d.items()))


if __name__ == "__main__":
    main()
