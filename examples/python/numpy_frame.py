"""bnr on plain numpy arrays, as any renderer can give them: no files, no Mitsuba.

    python3 examples/python/numpy_frame.py [--size 256] [--spp 4] [--out numpy-frame]

A toy "renderer" makes a frame whose ground truth is known: a floor and a wall (two planes, a depth
and normal edge between them) under a soft light gradient, with a checker albedo on the floor.
Each pixel's N samples are the truth times exponential noise (heavy-tailed like path-traced
samples), so the mean M1 and the mean of squares M2 are exact statistics of those samples. bnr
reconstructs the frame; the script prints bnr.analyze's metrics for MC and bnr against the truth and
writes the three images side by side into --out/compare.exr (MC | bnr | truth).
"""
import argparse
import os

import numpy as np

import bnr


def toy_frame(size, spp, seed):
    h = w = size
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    floor = y > 0.55 * h
    normal = np.zeros((h, w, 3), np.float32)
    normal[floor] = (0.0, 1.0, 0.0)
    normal[~floor] = (0.0, 0.0, 1.0)
    depth = np.where(floor, 2.0 + 3.0 * (h - y) / h, 5.0).astype(np.float32)
    checker = ((x // 16 + y // 16) % 2).astype(np.float32)
    albedo = np.where(floor, 0.3 + 0.5 * checker, 0.7)[..., None] * np.array([1.0, 0.9, 0.8], np.float32)
    light = (0.4 + 0.6 * np.exp(-((x - 0.3 * w) ** 2 + (y - 0.3 * h) ** 2) / (0.2 * w * w)))[..., None]
    truth = (albedo * light).astype(np.float32)
    rng = np.random.default_rng(seed)
    samples = truth[None] * rng.exponential(1.0, (spp, h, w, 1)).astype(np.float32)
    frame = {"mean": samples.mean(0), "second_moment": (samples * samples).mean(0), "normal": normal,
             "depth": depth, "albedo": albedo.astype(np.float32)}
    return frame, truth


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--spp", type=int, default=4)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default="numpy-frame")
    args = ap.parse_args()
    frame, truth = toy_frame(args.size, args.spp, args.seed)
    ctx = bnr.Context()
    rec = bnr.Reconstructor(ctx, args.size, args.size)
    out = rec.run(**frame, spp=args.spp)
    m = bnr.analyze(out.color, truth, input=frame["mean"], normal=frame["normal"], depth=frame["depth"])
    print(f"device: {ctx.device_name}; {args.size}^2, N = {args.spp}; reconstruction {rec.last_library_ms:.0f} ms")
    for region in ("all", "gbuffer_edges", "flat"):
        r = m[region]
        print(f"{region:<14} MSE ratio {r['ratio']['mse']:.3f}   pMSE ratio {r['ratio']['pmse_s1']:.3f}")
    lum = np.array([0.2126, 0.7152, 0.0722], np.float32)
    print(f"mean luminance: truth {float((truth @ lum).mean()):.4f}, MC {m['all']['input']['mean_luminance']:.4f}, "
          f"bnr {m['all']['image']['mean_luminance']:.4f}")
    os.makedirs(args.out, exist_ok=True)
    strip = np.concatenate([frame["mean"], out.color, truth], axis=1)
    bnr.write_exr(os.path.join(args.out, "compare.exr"), {c: strip[..., i] for i, c in enumerate("RGB")})
    print(f"wrote {args.out}/compare.exr (MC | bnr | truth)")


if __name__ == "__main__":
    main()
