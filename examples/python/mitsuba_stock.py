"""bnr on a Mitsuba 3 render made with Mitsuba's stock integrators only, in memory.

    python3 examples/python/mitsuba_stock.py [--size 128] [--spp 4] [--out mitsuba-stock] [--cli build/examples/cli/bnr]

Renders Mitsuba's Cornell box three times with stock plugins:
  the frame     moment(aov(img = path, emission = path with max_depth 1)): the mean and second moment
                of the path tracer's samples, and of the directly visible emission (m2 = mean of e^2)
  the G-buffer  aov(nn:sh_normal, dd:depth, alb:albedo, pp:position, emission = path max_depth 1)
  a reference   path at --ref-spp samples per pixel
then gives the films' channels to bnr.read_frame (the CLI's channel rules: it finds the Mitsuba
moment layout and assumes 'squared' emission semantics, and says so), reconstructs with
bnr.Reconstructor.run, prints bnr.analyze's metrics for MC and bnr against the reference, and
writes into --out: frame.exr and gbuffer.exr (the films as Mitsuba writes them, float32),
reference.exr, bnr.exr, and compare.png (MC | bnr | reference). With --cli (or BNR_CLI) it also runs
`bnr reconstruct` on the two EXRs and checks that its output is the in-memory one, bit for bit.
Without Mitsuba installed (pip install mitsuba) it says so and exits with status 0.
"""
import argparse
import os
import subprocess
import sys

import numpy as np

try:
    import mitsuba as mi
except ImportError:
    print("mitsuba_stock.py: Mitsuba 3 is not installed (pip install mitsuba): skipped")
    sys.exit(0)

import bnr

GBUFFER_AOVS = "nn:sh_normal,dd:depth,alb:albedo,pp:position"


def set_variant():
    for v in ("llvm_ad_rgb", "scalar_rgb"):
        if v in mi.variants():
            mi.set_variant(v)
            return v
    raise SystemExit("mitsuba_stock.py: neither llvm_ad_rgb nor scalar_rgb is available in this Mitsuba")


def render(scene_dict, integrator, spp, seed):
    """Renders and returns the film: the Mitsuba bitmap and {channel name: (H, W) float32 array}."""
    scene = mi.load_dict({**scene_dict, "integrator": integrator})
    mi.render(scene, spp=spp, seed=seed)
    bitmap = scene.sensors()[0].film().bitmap()
    names = [f.name for f in bitmap.struct_()]
    pixels = np.array(bitmap, copy=False)
    pixels = pixels[..., None] if pixels.ndim == 2 else pixels
    return bitmap, {n: pixels[..., i] for i, n in enumerate(names)}


def srgb8(rgb, exposure=1.0):
    x = np.clip(rgb * exposure, 0.0, 1.0)
    x = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return (x * 255 + 0.5).astype(np.uint8)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--spp", type=int, default=4)
    ap.add_argument("--ref-spp", type=int, default=1024)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="mitsuba-stock")
    ap.add_argument("--cli", default=os.environ.get("BNR_CLI"), help="the bnr CLI, to check the output against it")
    args = ap.parse_args()
    variant = set_variant()
    os.makedirs(args.out, exist_ok=True)

    scene = mi.cornell_box()
    scene["sensor"]["film"].update({"width": args.size, "height": args.size, "pixel_format": "rgb",
                                    "component_format": "float32", "rfilter": {"type": "box"}})
    path = {"type": "path", "max_depth": 8}
    frame_integrator = {"type": "moment", "nested": {"type": "aov", "aovs": "", "img": path,
                                                     "emission": {**path, "max_depth": 1}}}
    gbuffer_integrator = {"type": "aov", "aovs": GBUFFER_AOVS, "emission": {**path, "max_depth": 1}}
    print(f"Mitsuba {mi.__version__} ({variant}): Cornell box {args.size}^2, N = {args.spp}, "
          f"reference {args.ref_spp} spp")
    frame_bitmap, frame_channels = render(scene, frame_integrator, args.spp, 1 + args.seed)
    gbuffer_bitmap, gbuffer_channels = render(scene, gbuffer_integrator, 16, 7)
    _, ref_channels = render(scene, path, args.ref_spp, 11)
    reference = np.stack([ref_channels[c] for c in "RGB"], -1)
    frame_path, gbuffer_path = os.path.join(args.out, "frame.exr"), os.path.join(args.out, "gbuffer.exr")
    frame_bitmap.write(frame_path)  # the films as Mitsuba writes them: what the CLI would be given
    gbuffer_bitmap.write(gbuffer_path)
    bnr.write_exr(os.path.join(args.out, "reference.exr"), {c: reference[..., i] for i, c in enumerate("RGB")})

    frame = bnr.read_frame(frame_channels, gbuffer=gbuffer_channels, spp=args.spp)
    for kind, text in frame.messages:
        print(("warning: " if kind == "warning" else "") + text)
    ctx = bnr.Context()
    rec = bnr.Reconstructor(ctx, frame.width, frame.height)
    out = rec.run(**frame)
    bnr.write_exr(os.path.join(args.out, "bnr.exr"), {c: out.color[..., i] for i, c in enumerate("RGB")})

    m = bnr.analyze(out.color, reference, input=frame["mean"], normal=frame["normal"], depth=frame["depth"],
                    emission=frame.get("converged_emission"))
    print(f"device: {ctx.device_name}; reconstruction {rec.last_library_ms:.0f} ms")
    print(f"{'region':<18} {'MSE MC':>10} {'MSE bnr':>10} {'ratio':>6} {'pMSE MC':>10} {'pMSE bnr':>10} {'ratio':>6}")
    for region, r in m.items():
        if not isinstance(r, dict) or "ratio" not in r:
            continue
        print(f"{region:<18} {r['input']['mse']:10.4g} {r['image']['mse']:10.4g} {r['ratio']['mse']:6.3f} "
              f"{r['input']['pmse_s1']:10.4g} {r['image']['pmse_s1']:10.4g} {r['ratio']['pmse_s1']:6.3f}")

    strip = np.concatenate([frame["mean"], out.color, reference], axis=1)
    mi.util.write_bitmap(os.path.join(args.out, "compare.png"), srgb8(strip))
    print(f"wrote {args.out}/: frame.exr gbuffer.exr reference.exr bnr.exr compare.png (MC | bnr | reference)")

    if args.cli:
        cli_out = os.path.join(args.out, "cli.exr")
        subprocess.run([args.cli, "reconstruct", "-i", frame_path, "-g", gbuffer_path, "--spp", str(args.spp),
                        "-o", cli_out, "-q"], check=True)
        cli = bnr.read_exr(cli_out)
        same = all(np.array_equal(cli[c], out.color[..., i]) for i, c in enumerate("RGB"))
        print("bnr reconstruct on frame.exr + gbuffer.exr: " + ("the same image, bit for bit" if same else "DIFFERENT"))
        if not same:
            sys.exit(1)


if __name__ == "__main__":
    main()
