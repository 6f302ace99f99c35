#!/usr/bin/env python3
"""Render Mitsuba 3 test scenes for measuring bnr on real Monte Carlo renders.

For every scene this writes, under OUT/<scene>/ (generic layout, float32 EXR):

  frame_n<N>_s<seed>.exr  R,G,B = mean of the pixel's N samples,
                          m2.R,m2.G,m2.B = mean of their squares (RGB second moment),
                          emission.R/G/B = mean of the same samples' directly visible emission e
                          (emitted by the camera ray's first surface; 0 where it scattered in the
                          fog first), m2.emission.R/G/B = mean of L^2 - (L - e)^2 = e (2L - e)
                          (exact, per sample; --emission-m2 e2: mean of e^2 instead)
  gbuffer.exr             normal.X/Y/Z (shading normal), depth (planar view-space depth, computed
                          from the position; Mitsuba's own "depth" AOV, kept in the raw file, is
                          the distance along the camera ray; 0 on a miss), albedo.R/G/B,
                          position.X/Y/Z (world space); antialiased (box filter, --spp-gbuffer);
                          emission.R/G/B: converged directly visible emission (--spp-emission,
                          one ray per sample; the fog's transmittance to the surface included)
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

With --emission (the default) the aov integrator is replaced by bnr_emission_split (a Python
integrator defined here) that yields the same channels plus the emission ones: it clones the
sampler, runs the light-transport integrator on the original (so R,G,B and m2 are bit for bit those
of moment(aov(path)): checked against the previous file whenever a frame is re-rendered), then the
same integrator with max_depth = 1 on the clone, i.e. on the same camera ray with the same random
numbers (for the fog: the same free-flight distance), which gives exactly that sample's directly
visible emission e. It also outputs e (2L - e) per sample, whose mean is the exact m2.emission.
(An aov integrator with a second nested max_depth = 1 integrator gets the same camera ray but the
sampler as the first one left it: right for surfaces, wrong for the fog, where it draws its own
free-flight distance.) --only-emission re-renders just the frames (same seeds) and the G-buffer's
emission channels of existing scene folders; reference.exr is never touched in that mode.

Scenes: cornell, fog, caustics, textures, sun (outdoors: spheres under a sky with a small bright
sun), gap (a closed room lit through a slit), wires (thin geometry), dof (textures through a thin
lens); see README.md. SUITE.md fixes the suite's split into a tuning and a held-out half.

--stock writes the stock layout instead, under OUT/<scene>/ (default OUT /work/renders_stock):
frames from Mitsuba's moment(aov(img = path/volpath, emission = the same with max_depth = 1)) and
the G-buffer from aov(nn:sh_normal, dd:depth, alb:albedo, pp:position, emission = max_depth 1) at
--spp-emission spp, both written exactly as Mitsuba's film writes them (names in README.md);
reference.exr is hard-linked from --reference-from DIR/<scene>/ (e.g. /work/renders) or rendered
as in the exact layout.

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

SCENES = ("cornell", "fog", "caustics", "textures", "sun", "gap", "wires", "dof")
FRAME_SPPS = (1, 4, 16, 64)
EXTRA_SEEDS_AT_4 = (1, 2, 3)  # seeds 0..3 at N = 4; seed 0 for every N
EXTRA_SEEDS_ALL_N = (1, 2, 3)  # --extra-seeds-all-n: seeds 1..3 also at every other N

FRAME_CHANNELS = ["R", "G", "B", "m2.R", "m2.G", "m2.B"]
EMISSION_CHANNELS = ["emission.R", "emission.G", "emission.B",
                     "m2.emission.R", "m2.emission.G", "m2.emission.B"]
GBUFFER_EMISSION_CHANNELS = ["emission.R", "emission.G", "emission.B"]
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
FOG_CUBE_HALF = 1.001  # the fog cube: Mitsuba's cube [-1, 1]^3 scaled by 1.001

# textures: the extra diffuse sphere (on the floor at y = -1, in front of the large box)
TEXTURES_SPHERE_RADIUS = 0.28
TEXTURES_SPHERE_CENTER = [-0.52, -1.0 + TEXTURES_SPHERE_RADIUS, 0.5]

# sun: Mitsuba's sunsky emitter (Hosek-Wilkie sky and sun, RGB), y up; direction towards the sun
SUN_ELEVATION_DEG = 30.0
SUN_AZIMUTH_DEG = 120.0    # from +z (towards the camera) towards +x: behind the spheres, at the right
SUN_APERTURE_DEG = 4.0     # sun disc diameter (the real sun: 0.53 deg; see the README)
SUN_SCALE = 1.0            # scale of the sun's radiance (1 = the model's)
SUN_ENVMAP_WIDTH = 2048    # the baked sky: 2048 x 1024 texels (0.18 deg)

# gap: light behind the back wall, entering through a vertical slit in it
GAP_SLIT_X = (0.25, 0.31)  # 0.06 wide: 4.4 px at 256^2
GAP_SLIT_Y = (-0.6, 0.8)
GAP_ROOM_FRONT_Z = 4.2     # the room is closed behind the camera (at z = 3.9)
GAP_BACK_Z = -2.4          # the compartment behind the back wall: z in [-2.4, -1]
GAP_LIGHT_RADIANCE = [100.0, 90.0, 75.0]

# dof: the textures scene through a thin lens focused on the small (front) box
DOF_APERTURE_RADIUS = 0.2
DOF_FOCUS_DISTANCE = 3.4   # the small box's centre is 3.52 from the camera, its front face ~3.25


def mitsuba_seed(kind, n=0, s=0, chunk=0):
    """Distinct, fixed sampler seed for every render (independent sample streams)."""
    if kind == "frame":
        return 1 + s + 16 * n          # N=1: 17..20, N=4: 65..68, N=16: 257..260, N=64: 1025..1028
    if kind == "gbuffer":
        return 999_999
    if kind == "reference":
        return 1_000_000 + chunk
    if kind == "gbuffer_emission":
        return 2_000_000 + chunk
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


def _checker(c0, c1, su, sv=None):
    """Mitsuba's checkerboard (2 x 2 checks per unit of uv), uv scaled by (su, sv): 2 su x 2 sv
    checks over a shape whose uv spans [0, 1]^2."""
    return {"type": "checkerboard",
            "color0": {"type": "rgb", "value": list(c0)},
            "color1": {"type": "rgb", "value": list(c1)},
            "to_uv": mi.ScalarTransform4f().scale([su, su if sv is None else sv, 1.0])}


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
                "to_world": T().scale([FOG_CUBE_HALF] * 3),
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
    if name in ("sun", "gap", "wires"):
        return {"sun": _scene_sun, "gap": _scene_gap, "wires": _scene_wires}[name](d, size)
    if name in ("textures", "dof"):
        # The Cornell box (its ceiling light kept, directly visible) with textured surfaces, so that
        # the G-buffer albedo carries fine detail. Checks at 256^2 (camera fov 39.3 deg at z = 3.9):
        # back wall (uv = x, y; 146 px wide) 48 x 48 checks of 3.0 px; floor (uv = x, -z) 60 checks
        # across (2.4 px at the back edge .. 4.1 px at the front) and 16 in depth (foreshortened:
        # 1.9 px at the back .. 5.3 px at the front, 2.9 px at mid depth); the boxes (every cube
        # face has uv [0, 1]^2) 6 x 6 checks per face (about 9 px on the small box); a diffuse
        # sphere (poles vertical) 16 checks around x 8 from pole to pole.
        d["floor-tex"] = {"type": "diffuse", "reflectance": _checker(
            [0.75, 0.72, 0.60], [0.12, 0.18, 0.45], 30.0, 8.0)}
        d["back-tex"] = {"type": "diffuse", "reflectance": _checker(
            [0.80, 0.80, 0.78], [0.45, 0.10, 0.08], 24.0)}
        d["box-tex"] = {"type": "diffuse", "reflectance": _checker(
            [0.80, 0.65, 0.12], [0.10, 0.45, 0.45], 3.0)}
        d["sphere-tex"] = {"type": "diffuse", "reflectance": _checker(
            [0.65, 0.15, 0.55], [0.35, 0.75, 0.30], 8.0, 4.0)}
        d["floor"]["bsdf"] = {"type": "ref", "id": "floor-tex"}
        d["back"]["bsdf"] = {"type": "ref", "id": "back-tex"}
        d["large-box"]["bsdf"] = {"type": "ref", "id": "box-tex"}
        d["small-box"]["bsdf"] = {"type": "ref", "id": "box-tex"}
        d["textured-sphere"] = {
            "type": "sphere",  # front left, resting on the floor
            "to_world": T().translate(TEXTURES_SPHERE_CENTER).rotate([1, 0, 0], -90)
                           .scale(TEXTURES_SPHERE_RADIUS),
            "bsdf": {"type": "ref", "id": "sphere-tex"},
        }
        if name == "dof":
            # the same scene through a thin lens (same pose, fov and film), focused on the small
            # box; the back wall (4.9 from the camera) has a circle of confusion of
            # 2 A (4.9 - F) / 4.9 at the focal plane, 13 px at 256^2
            cam = d["sensor"]
            d["sensor"] = {"type": "thinlens", "fov_axis": cam["fov_axis"], "fov": cam["fov"],
                           "near_clip": cam["near_clip"], "far_clip": cam["far_clip"],
                           "to_world": cam["to_world"],
                           "aperture_radius": DOF_APERTURE_RADIUS,
                           "focus_distance": DOF_FOCUS_DISTANCE,
                           "sampler": cam["sampler"], "film": cam["film"]}
        return d, {"type": "path", "max_depth": 8}
    raise ValueError(f"unknown scene {name!r}")


def _rect(center, normal_rot, half):
    """A rectangle ([-1, 1]^2 in local xy, normal local +z) scaled by half = (hx, hy), rotated by
    normal_rot = (axis, degrees) (None: none), centred at center."""
    T = mi.ScalarTransform4f
    t = T().translate(list(center))
    if normal_rot is not None:
        t = t.rotate(normal_rot[0], normal_rot[1])
    return t.scale([half[0], half[1], 1.0])


def sun_direction():
    el, az = np.radians(SUN_ELEVATION_DEG), np.radians(SUN_AZIMUTH_DEG)
    return [float(np.cos(el) * np.sin(az)), float(np.sin(el)), float(np.cos(el) * np.cos(az))]


def _sunsky_dict():
    """Mitsuba's sunsky (Hosek-Wilkie sky and sun), its z-up frame rotated to y up."""
    return {"type": "sunsky", "sun_direction": mi.ScalarVector3f(sun_direction()),
            "sun_aperture": SUN_APERTURE_DEG, "sun_scale": SUN_SCALE, "turbidity": 3.0,
            "albedo": 0.3, "to_world": mi.ScalarTransform4f().rotate([1, 0, 0], -90)}


_SUN_ENVMAP = {}


def sun_envmap_bitmap(width=SUN_ENVMAP_WIDTH, ss=8):
    """The sunsky emitter baked into a latitude-longitude RGB bitmap (width x width/2, y up, in
    the envmap plugin's convention u = atan2(x, -z) / 2pi, v = acos(y) / pi), evaluated at the
    texel centres, and the texels within 2 texels of the sun's disc averaged over ss x ss
    sub-positions (antialiased disc). Why baked: sunsky's own direction sampling sends only 10% of
    the light samples to a 2-deg sun, 2.9% to the 4-deg one (measured; its sky/sun split weighs
    the radiance integrated over the sphere), so the directly sunlit ground was speckled at every
    N; the envmap plugin samples by texel luminance x sin(theta): 65% of the light samples land on
    the disc, its share of the power (cached per process)."""
    key = (width, ss, SUN_ELEVATION_DEG, SUN_AZIMUTH_DEG, SUN_APERTURE_DEG, SUN_SCALE)
    if key in _SUN_ENVMAP:
        return _SUN_ENVMAP[key]
    import drjit as dr
    em = mi.load_dict(_sunsky_dict())
    h = width // 2

    def dirs(u, v):
        th, ph = np.pi * v, 2.0 * np.pi * u
        return np.stack([np.sin(th) * np.sin(ph), np.cos(th), -np.sin(th) * np.cos(ph)], -1)

    def ev(d):
        d = d.reshape(-1, 3)
        out = np.zeros((len(d), 3))
        step = 1 << 21
        for a in range(0, len(d), step):
            b = d[a:a + step]
            si = dr.zeros(mi.SurfaceInteraction3f, len(b))
            si.wi = mi.Vector3f(*[mi.Float(-b[:, k].astype(np.float32)) for k in range(3)])
            out[a:a + len(b)] = np.array(em.eval(si)).T
        return out

    u = (np.arange(width) + 0.5) / width
    v = (np.arange(h) + 0.5) / h
    uu, vv = np.meshgrid(u, v)
    img = ev(dirs(uu, vv)).reshape(h, width, 3)
    # texels near the sun: supersampled
    sd = np.array(sun_direction())
    near = dirs(uu, vv) @ sd > np.cos(np.radians(0.5 * SUN_APERTURE_DEG) + 2.0 * np.pi / h)
    jj, ii = np.nonzero(near)
    o = (np.arange(ss) + 0.5) / ss - 0.5
    ou, ov = np.meshgrid(o, o)
    su = (ii[:, None] + 0.5 + ou.ravel()[None, :]) / width
    sv = (jj[:, None] + 0.5 + ov.ravel()[None, :]) / h
    img[jj, ii] = ev(dirs(su, sv)).reshape(len(ii), ss * ss, 3).mean(1)
    _SUN_ENVMAP[key] = (img, int(near.sum()))
    return _SUN_ENVMAP[key]


def _scene_sun(d, size):
    """Outdoors: a rough-metal, a glass and a diffuse sphere (radius 1) on a large checkered ground
    (y = 0) under a sky with a small bright sun (Mitsuba's sunsky, baked into an envmap: see
    sun_envmap_bitmap). The camera looks slightly down, so the top ~30% of the image is sky. The
    sun (not in view) is behind the spheres at the right."""
    T = mi.ScalarTransform4f
    film = d["sensor"]["film"]
    out = {
        "type": "scene",
        "sensor": {"type": "perspective", "fov_axis": "smaller", "fov": 45.0,
                   "near_clip": 0.01, "far_clip": 10000.0,
                   "to_world": T().look_at(origin=[0.0, 2.6, 8.5], target=[0.0, 1.2, 0.0],
                                           up=[0.0, 1.0, 0.0]),
                   "sampler": d["sensor"]["sampler"], "film": film},
        "sky": {"type": "envmap", "bitmap": mi.Bitmap(
            sun_envmap_bitmap()[0].astype(np.float32), pixel_format=mi.Bitmap.PixelFormat.RGB)},
        # 2000 x 2000 units, so that its far edge is < 0.1 deg below the horizon; 1 x 1 checks
        "ground": {"type": "rectangle", "to_world": T().rotate([1, 0, 0], -90).scale(1000.0),
                   "bsdf": {"type": "diffuse", "reflectance": _checker(
                       [0.55, 0.55, 0.52], [0.18, 0.18, 0.18], 1000.0)}},
        "metal-sphere": {"type": "sphere", "center": [-2.6, 1.0, 0.0], "radius": 1.0,
                         "bsdf": {"type": "roughconductor", "material": "Al",
                                  "distribution": "ggx", "alpha": 0.1}},
        "glass-sphere": {"type": "sphere", "center": [0.0, 1.0, 0.4], "radius": 1.0,
                         "bsdf": {"type": "dielectric", "int_ior": 1.5, "ext_ior": 1.0}},
        "diffuse-sphere": {"type": "sphere", "center": [2.6, 1.0, -0.3], "radius": 1.0,
                           "bsdf": {"type": "diffuse", "reflectance": {
                               "type": "rgb", "value": [0.70, 0.28, 0.12]}}},
    }
    return out, {"type": "path", "max_depth": 8}


def _scene_gap(d, size):
    """A closed room (the Cornell box, extended to z = 4.2 behind the camera and closed there, its
    light removed) lit only through a vertical slit in the back wall: the light is in a closed
    compartment behind the back wall, on the left part of its back wall, facing the room, so no
    camera ray sees it (through the slit the camera sees the compartment's back wall right of the
    light); its beam through the slit falls on the green (right) wall and the floor near it;
    everything else is lit by interreflection."""
    d.pop("light")
    AY, AX = [0, 1, 0], [1, 0, 0]  # rotation axes
    zf, zb = GAP_ROOM_FRONT_Z, GAP_BACK_Z
    ze = 0.5 * (1.0 + zf)       # centre of the extension z in [1, zf]
    he = 0.5 * (zf - 1.0)
    w = {"type": "ref", "id": "white"}
    d["white2"] = {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": {
        "type": "rgb", "value": [0.885809, 0.698859, 0.666422]}}}
    w2 = {"type": "ref", "id": "white2"}
    # the room's extension behind the camera (out of view) and its front wall
    d["floor-ext"] = {"type": "rectangle", "to_world": _rect([0, -1, ze], (AX, -90), (1, he)), "bsdf": w}
    d["ceiling-ext"] = {"type": "rectangle", "to_world": _rect([0, 1, ze], (AX, 90), (1, he)), "bsdf": w}
    d["red-ext"] = {"type": "rectangle", "to_world": _rect([-1, 0, ze], (AY, 90), (he, 1)),
                    "bsdf": {"type": "ref", "id": "red"}}
    d["green-ext"] = {"type": "rectangle", "to_world": _rect([1, 0, ze], (AY, -90), (he, 1)),
                      "bsdf": {"type": "ref", "id": "green"}}
    d["front"] = {"type": "rectangle", "to_world": _rect([0, 0, zf], (AY, 180), (1, 1)), "bsdf": w}
    # the back wall with the slit: 4 pieces (two-sided: its back faces the compartment)
    (x0, x1), (y0, y1) = GAP_SLIT_X, GAP_SLIT_Y
    d.pop("back")
    for k, (xa, xb, ya, yb) in enumerate([(-1, x0, -1, 1), (x1, 1, -1, 1),
                                          (x0, x1, -1, y0), (x0, x1, y1, 1)]):
        d[f"back-{k}"] = {"type": "rectangle", "to_world": _rect(
            [0.5 * (xa + xb), 0.5 * (ya + yb), -1.0], None, (0.5 * (xb - xa), 0.5 * (yb - ya))),
            "bsdf": w2}
    # the compartment behind it: z in [zb, -1], its walls facing inwards
    zc, hc = 0.5 * (zb - 1.0), 0.5 * (-1.0 - zb)
    d["comp-back"] = {"type": "rectangle", "to_world": _rect([0, 0, zb], None, (1, 1)), "bsdf": w}
    d["comp-floor"] = {"type": "rectangle", "to_world": _rect([0, -1, zc], (AX, -90), (1, hc)), "bsdf": w}
    d["comp-ceiling"] = {"type": "rectangle", "to_world": _rect([0, 1, zc], (AX, 90), (1, hc)), "bsdf": w}
    d["comp-left"] = {"type": "rectangle", "to_world": _rect([-1, 0, zc], (AY, 90), (hc, 1)), "bsdf": w}
    d["comp-right"] = {"type": "rectangle", "to_world": _rect([1, 0, zc], (AY, -90), (hc, 1)), "bsdf": w}
    # the light: 0.8 (x in [-1, -0.2]) x 2 (floor to ceiling), facing +z, 1 cm in front of the
    # left part of the compartment's back wall (camera rays through the slit reach it at
    # x in [0.32, 0.40]: they never see the light)
    d["gap-light"] = {"type": "rectangle",
                      "to_world": _rect([-0.6, 0.0, zb + 0.01], None, (0.4, 1.0)),
                      "emitter": {"type": "area", "radiance": {"type": "rgb",
                                                              "value": GAP_LIGHT_RADIANCE}}}
    return d, {"type": "path", "max_depth": 12}


def _scene_wires(d, size):
    """The Cornell box (its ceiling light kept, directly visible) without its two boxes, with thin
    geometry in front of the back wall: 24 straight wires (cylinders, radius 0.003-0.007, i.e.
    0.5-1.3 px wide at 256^2) and 80 small leaf-like rectangles (0.09 x 0.02, two-sided diffuse,
    random orientations), placed by a fixed random generator."""
    for k in ("large-box", "small-box"):
        d.pop(k)
    rng = np.random.default_rng(20250101)
    d["wire-light"] = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.8, 0.8, 0.75]}}
    d["wire-dark"] = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.08, 0.08, 0.1]}}
    d["wire-copper"] = {"type": "roughconductor", "material": "Cu", "distribution": "ggx",
                        "alpha": 0.2}
    d["leaf"] = {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": {
        "type": "rgb", "value": [0.15, 0.5, 0.12]}}}
    mats = ["wire-light", "wire-dark", "wire-copper"]
    for k in range(24):
        z = rng.uniform(-0.8, 0.4)
        r = [0.003, 0.005, 0.007][k % 3]
        if k < 14:   # nearly vertical, floor to ceiling
            xa, xb = rng.uniform(-0.9, 0.9, 2)
            p0, p1 = [xa, -1.0, z], [xb, 1.0, z + rng.uniform(-0.2, 0.2)]
        else:        # nearly horizontal, wall to wall
            ya, yb = rng.uniform(-0.8, 0.8, 2)
            p0, p1 = [-1.0, ya, z], [1.0, yb, z + rng.uniform(-0.2, 0.2)]
        d[f"wire-{k}"] = {"type": "cylinder", "p0": p0, "p1": p1, "radius": r,
                          "bsdf": {"type": "ref", "id": mats[k % 3]}}
    T = mi.ScalarTransform4f
    for k in range(80):
        c = [rng.uniform(-0.75, 0.75), rng.uniform(-0.7, 0.75), rng.uniform(-0.7, 0.4)]
        axis = rng.normal(size=3)
        d[f"leaf-{k}"] = {"type": "rectangle",
                          "to_world": T().translate(c).rotate(list(axis / np.linalg.norm(axis)),
                                                              float(rng.uniform(0, 360)))
                                         .scale([0.045, 0.01, 1.0]),
                          "bsdf": {"type": "ref", "id": "leaf"}}
    return d, {"type": "path", "max_depth": 8}


def moment_integrator(inner, emission=False):
    if not emission:
        return {"type": "moment", "nested": {"type": "aov", "aovs": "", "img": inner}}
    return {"type": "moment", "nested": {"type": "bnr_emission_split", "img": inner,
                                         "emission": {**inner, "max_depth": 1}}}


def gbuffer_emission_integrator(name, inner):
    """Converged directly visible emission, one ray per sample. Surfaces only: the light-transport
    integrator with max_depth = 1. Fog: e times the exact transmittance exp(-sigma_t d) over the
    camera ray's path d inside the fog cube (bnr_visible_emission, on the scene without the cube);
    the expectation of what volpath with max_depth = 1 gives, without its free-flight noise."""
    if name == "fog":
        return {"type": "bnr_visible_emission", "sigma_t": FOG_SIGMA_T, "cube_half": FOG_CUBE_HALF}
    return {**inner, "max_depth": 1}


_PLUGINS_REGISTERED = False


def register_plugins():
    """Registers the Python integrators (after mi.set_variant)."""
    global _PLUGINS_REGISTERED
    if _PLUGINS_REGISTERED:
        return
    import drjit as dr

    class EmissionSplit(mi.SamplingIntegrator):
        """L from the nested 'img' integrator and, on a clone of the sampler (same state, hence the
        same random numbers) and the same ray, e from the nested 'emission' integrator (the same
        kind with max_depth = 1). AOVs: img.R/G/B/A (as the aov integrator names them),
        emission.R/G/B/A, emcross.R/G/B = e (2L - e) = L^2 - (L - e)^2."""

        def __init__(self, props):
            super().__init__(props)
            self.img = props["img"]
            self.emission = props["emission"]

        def sample(self, scene, sampler, ray, medium=None, active=True):
            clone = sampler.clone()
            L, valid, _ = self.img.sample(scene, sampler, ray, medium, active)
            e, e_valid, _ = self.emission.sample(scene, clone, ray, medium, active)
            L, e = mi.Color3f(L), mi.Color3f(e)
            x = e * (2.0 * L - e)
            one = mi.Float(1.0)
            a = dr.select(valid, one, 0.0)
            ae = dr.select(e_valid, one, 0.0)
            return L, valid, [L.x, L.y, L.z, a, e.x, e.y, e.z, ae, x.x, x.y, x.z]

        def aov_names(self):
            return ["img.R", "img.G", "img.B", "img.A", "emission.R", "emission.G", "emission.B",
                    "emission.A", "emcross.R", "emcross.G", "emcross.B"]

        def to_string(self):
            return "EmissionSplit[]"

    class VisibleEmission(mi.SamplingIntegrator):
        """Emission of the camera ray's first surface times exp(-sigma_t d), d the ray's length
        inside the axis-aligned cube [-cube_half, cube_half]^3 before that surface."""

        def __init__(self, props):
            super().__init__(props)
            self.sigma_t = props.get("sigma_t", 0.0)
            self.half = props.get("cube_half", 1.0)

        def sample(self, scene, sampler, ray, medium=None, active=True):
            si = scene.ray_intersect(mi.Ray3f(ray), active)
            hit = active & si.is_valid()
            em = si.emitter(scene, hit)  # scalar variants: None where no emitter
            e = mi.Color3f(0.0) if em is None else mi.Color3f(em.eval(si, hit))
            e = dr.select(hit, e, 0.0)
            if self.sigma_t > 0:
                inv = dr.rcp(ray.d)
                t1 = (-self.half - ray.o) * inv
                t2 = (self.half - ray.o) * inv
                lo, hi = dr.minimum(t1, t2), dr.maximum(t1, t2)
                tmin = dr.maximum(dr.maximum(lo.x, lo.y), lo.z)
                tmax = dr.minimum(dr.minimum(hi.x, hi.y), hi.z)
                t_in = dr.maximum(tmin, 0.0)
                t_out = dr.minimum(tmax, si.t)
                d = dr.select(tmax >= t_in, dr.maximum(t_out - t_in, 0.0), 0.0)
                e = e * dr.exp(-self.sigma_t * d)
            return e, hit, []

        def aov_names(self):
            return []

        def to_string(self):
            return "VisibleEmission[]"

    mi.register_integrator("bnr_emission_split", lambda props: EmissionSplit(props))
    mi.register_integrator("bnr_visible_emission", lambda props: VisibleEmission(props))
    _PLUGINS_REGISTERED = True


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


def render_moments(scene, spp, seed, emission=False):
    """Renders with the moment(aov(path)) or moment(bnr_emission_split) integrator; returns
    (raw bitmap, names, m1, m2) with m1, m2 HxWx3 float64 (RGB first and second moments of the
    pixel's samples), and with emission=True also a dict of HxWx3 float64 arrays: e (mean emission),
    e2 (mean of e^2), cross (mean of e (2L - e) = L^2 - (L - e)^2)."""
    mi.render(scene, spp=spp, seed=seed)
    bm, names, a = film_channels(scene)
    idx = {n: i for i, n in enumerate(names)}

    def get(prefix):
        return np.stack([a[..., idx[prefix + c]] for c in "RGB"], -1).astype(np.float64)

    m1, m2 = get("nested.img."), get("m2_nested.img.")
    if not emission:
        return bm, names, m1, m2
    em = {"e": get("nested.emission."), "e2": get("m2_nested.emission."),
          "cross": get("nested.emcross.")}
    return bm, names, m1, m2, em


def render_gbuffer_emission(scene, spp, chunk):
    """Converged emission: mean of spp samples in passes of `chunk` spp (float64 sums), pass k with
    seed mitsuba_seed('gbuffer_emission', chunk=k). Returns (HxWx3 float64, seeds description)."""
    chunk = min(chunk, spp)
    if spp % chunk:
        raise SystemExit("--spp-emission must be a multiple of --ref-chunk (or smaller than it)")
    acc = None
    for k in range(spp // chunk):
        mi.render(scene, spp=chunk, seed=mitsuba_seed("gbuffer_emission", chunk=k))
        _, names, a = film_channels(scene)
        idx = {n: i for i, n in enumerate(names)}
        img = np.stack([a[..., idx[c]] for c in "RGB"], -1).astype(np.float64)
        acc = img if acc is None else acc + img
    n = spp // chunk
    return acc / n, (f"{mitsuba_seed('gbuffer_emission', chunk=0)} + k, k = 0..{n - 1} "
                     f"({chunk} spp each)")


# ---------------------------------------------------------------------------------------------
# Checks

def lum(rgb):
    return rgb @ LUM


def emission_frame_stats(em, n):
    """From a freshly rendered frame (its film also holds mean e^2): the image mean of the G
    emission and its standard error (from the pixels' sample variances; None at N = 1), and how much
    m2.emission's cross term adds: mean Y of e (2L - e) over mean Y of e^2, minus 1."""
    e, e2 = em["e"][..., 1], em["e2"][..., 1]
    out = {"mean_G": float(e.mean()), "mean_G_std": None}
    if n > 1:
        var = np.maximum(e2 - e * e, 0.0) * n / (n - 1)
        out["mean_G_std"] = float(np.sqrt(var.sum() / n) / e.size)
    y2 = lum(em["e2"]).mean()
    out["cross_over_e2_minus_1"] = float(lum(em["cross"]).mean() / y2 - 1.0) if y2 > 0 else 0.0
    return out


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


def emission_checks(path, conv):
    """Checks of a frame's emission channels (None if it has none); conv: the G-buffer's converged
    emission (or None)."""
    ch = read_exr(path)
    if not all(c in ch for c in EMISSION_CHANNELS):
        return None
    g = lambda names: np.stack([ch[c] for c in names], -1).astype(np.float64)  # noqa: E731
    L, m2 = g(["R", "G", "B"]), g(["m2.R", "m2.G", "m2.B"])
    e, me = g(EMISSION_CHANNELS[:3]), g(EMISSION_CHANNELS[3:])
    tol = 1e-5
    out = {
        "nonfinite_pixels": int((~np.isfinite(e)).any(-1).sum() + (~np.isfinite(me)).any(-1).sum()),
        "negative_pixels": int(((e < 0) | (me < 0)).any(-1).sum()),
        "emitting_pixels": int((e > 0).any(-1).sum()),
        # per pixel, the emission is part of the radiance: e <= L, and e (2L - e) <= L^2
        "emission_gt_rgb_pixels": int((e > L * (1 + tol) + 1e-7).any(-1).sum()),
        "m2emission_gt_m2_pixels": int((me > m2 * (1 + tol) + 1e-7).any(-1).sum()),
        # mean[e (2L - e)] >= mean[e^2] >= mean[e]^2
        "m2emission_lt_emission_sq_pixels": int((me < e * e * (1 - tol) - 1e-7).any(-1).sum()),
    }
    if conv is not None:
        out["emitting_where_converged_is_0_pixels"] = int(((e > 0) & (conv <= 0)).any(-1).sum())
        out["mean_luminance_rel_diff_vs_gbuffer"] = float(lum(e).mean() / lum(conv).mean() - 1.0)
    return out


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
    conv = None
    if all(c in g for c in GBUFFER_EMISSION_CHANNELS):
        conv = np.stack([g[c] for c in GBUFFER_EMISSION_CHANNELS], -1).astype(np.float64)
        out["files"]["gbuffer.exr"]["emission"] = {
            "negative_pixels": int((conv < 0).any(-1).sum()),
            "emitting_pixels": int((conv > 0).any(-1).sum()),
            "mean_luminance": float(lum(conv).mean())}
    em = {}
    for f in frames:
        p = os.path.join(sdir, f)
        if os.path.exists(p):
            c = emission_checks(p, conv)
            if c is not None:
                em[f] = c
    if em:
        out["emission"] = em
    if not os.path.exists(os.path.join(sdir, "reference.exr")):
        return out
    ref1, _ = load_moments(os.path.join(sdir, "reference.exr"))
    yref = lum(ref1).mean()
    out["reference_mean_luminance"] = float(yref)
    out["frame_mean_luminance_rel_diff"] = {}
    for f in frames:
        m1, _ = load_moments(os.path.join(sdir, f))
        out["frame_mean_luminance_rel_diff"][f] = float(lum(m1).mean() / yref - 1.0)
    return out


# ---------------------------------------------------------------------------------------------

def frame_list(extra_all_n=False):
    fl = [(n, 0) for n in FRAME_SPPS] + [(4, s) for s in EXTRA_SEEDS_AT_4]
    if extra_all_n:
        fl += [(n, s) for n in FRAME_SPPS if n != 4 for s in EXTRA_SEEDS_ALL_N]
    return fl


def extra_frame_names():
    """The frames only --extra-seeds-all-n renders (checked whenever they exist)."""
    return [f"frame_n{n}_s{s}.exr" for n, s in frame_list(True)[len(frame_list()):]]


def render_reference(name, sdir, info, info_path, args, log, get_scene):
    """The converged reference: moment(aov(path)) (the frames' R,G,B and m2 integrator), the
    same in both layouts."""
    # reference (chunked, each chunk its own seed; moments averaged in float64). The running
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


def render_scene(name, args, log):
    sdir = os.path.join(args.out, name)
    os.makedirs(sdir, exist_ok=True)
    info_path = os.path.join(sdir, "info.json")
    info = {}
    if os.path.exists(info_path):
        with open(info_path) as fh:
            info = json.load(fh)
    info.update({"scene": name, "size": args.size, "variant": mi.variant(),
                 "mitsuba_version": mi.__version__,
                 "layout": "exact: generic channels, frames from moment(bnr_emission_split)"
                           if args.emission else "exact: generic channels, no emission"})
    info.setdefault("times_s", {})
    info.setdefault("seeds", {})

    def need(fname):
        return args.force or not os.path.exists(os.path.join(sdir, fname))

    def has_channels(fname, names):
        p = os.path.join(sdir, fname)
        return os.path.exists(p) and all(c in read_exr(p) for c in names)

    sd, inner = scene_dict(name, args.size)
    info["integrator"] = moment_integrator(inner)  # the reference's (and the frames' R,G,B, m2)
    if args.emission:
        info["frame_integrator"] = moment_integrator(inner, emission=True)
    if name == "fog":
        info["fog"] = {"sigma_t": FOG_SIGMA_T, "albedo": FOG_ALBEDO, "phase": "isotropic",
                       "cube_half_size": FOG_CUBE_HALF}
    scenes = {}

    def get_scene(emission=False):
        if emission not in scenes:
            t = time.time()
            scenes[emission] = mi.load_dict({**sd, "integrator": moment_integrator(inner, emission)})
            log(f"  [{name}] scene loaded in {time.time() - t:.1f} s")
        return scenes[emission]

    # --- frames (--only-emission: all of them again, with the same seeds)
    frames = []
    info.setdefault("frames_rerendered", {})
    wrote_emission = False
    for n, s in frame_list(args.extra_seeds_all_n):
        fname = f"frame_n{n}_s{s}.exr"
        frames.append(fname)
        fpath = os.path.join(sdir, fname)
        raw_needed = (n == 4 and s == 0 and need("mitsuba_raw_frame_n4.exr"))
        em_needed = args.emission and not has_channels(fname, EMISSION_CHANNELS)
        if not (args.only_emission or need(fname) or raw_needed or em_needed):
            continue
        seed = mitsuba_seed("frame", n, s)
        t = time.time()
        res = render_moments(get_scene(args.emission), n, seed, emission=args.emission)
        bm, names, m1, m2 = res[:4]
        dt = time.time() - t
        arr, chans = [m1, m2], list(FRAME_CHANNELS)
        if args.emission:
            em = res[4]
            arr += [em["e"], em["cross"] if args.emission_m2 == "exact" else em["e2"]]
            chans += EMISSION_CHANNELS
            info.setdefault("emission_frame_stats", {})[fname] = {
                **emission_frame_stats(em, n), "m2_emission_mode": args.emission_m2}
            wrote_emission = True
        else:
            info.get("emission_frame_stats", {}).pop(fname, None)
        if os.path.exists(fpath):
            # the re-rendered frame must be the old one (same seed, same random stream)
            # (bit for bit at 256^2; at some other sizes the film's float32 sums of a pixel's
            # samples come out in another order with the extra channels: last-bit differences)
            old1, old2 = load_moments(fpath)
            same = bool(np.array_equal(old1, m1.astype(np.float32))
                        and np.array_equal(old2, m2.astype(np.float32)))
            rel = float(max(np.max(np.abs(old1 - m1) / np.maximum(np.abs(m1), 1e-30)),
                            np.max(np.abs(old2 - m2) / np.maximum(np.abs(m2), 1e-30))))
            info["frames_rerendered"][fname] = {
                "rgb_m2_identical_to_previous_file": same, "max_rel_diff": rel,
                "max_abs_diff": float(max(np.abs(old1 - m1).max(), np.abs(old2 - m2).max()))}
            verdict = ("identical to the previous file" if same else
                       f"equal to the previous file up to float32 rounding (max rel. {rel:.1e})"
                       if rel < 1e-5 else
                       f"DIFFER from the previous file (max rel. {rel:.1e}): the random stream "
                       f"changed, the old frame is replaced")
            log(f"  [{name}] {fname}: R,G,B,m2 {verdict}")
        write_exr(fpath, np.concatenate(arr, -1), chans)
        if n == 4 and s == 0:
            tmp = os.path.join(sdir, "mitsuba_raw_frame_n4.tmp.exr")
            bm.write(tmp)
            os.replace(tmp, os.path.join(sdir, "mitsuba_raw_frame_n4.exr"))
            info["raw_frame_channels"] = names
        info["times_s"][fname] = round(dt, 2)
        info["seeds"][fname] = seed
        log(f"  [{name}] {fname}: {n} spp, seed {seed}, {dt:.1f} s")
    if wrote_emission:  # (per frame: emission_frame_stats[frame].m2_emission_mode)
        info["emission"] = {
            "frame": "emission = mean of the samples' directly visible emission e (same samples as "
                     "R,G,B; bnr_emission_split: max_depth = 1 on a clone of the sampler)",
            "m2_emission": ("exact: mean of e (2L - e) = L^2 - (L - e)^2 per sample"
                            if args.emission_m2 == "exact" else
                            "mean of e^2 (drops the cross term 2 e (L - e): a lower bound of the "
                            "exact value where the emitter also reflects light)"),
            "m2_emission_mode": args.emission_m2}

    if not args.only_emission:
        render_reference(name, sdir, info, info_path, args, log, get_scene)

    # --- G-buffer (surfaces only: the fog scene's G-buffer is the box without the fog cube)
    gd, _ = scene_dict(name, args.size, for_gbuffer=True)
    if not args.only_emission and (need("gbuffer.exr") or need("mitsuba_raw_gbuffer.exr")):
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

    # --- the G-buffer's converged emission: a separate render (its own seeds), added to gbuffer.exr
    # (the other channels are copied unchanged)
    gpath = os.path.join(sdir, "gbuffer.exr")
    if args.emission and (args.only_emission or args.force
                          or not has_channels("gbuffer.exr", GBUFFER_EMISSION_CHANNELS)):
        if not os.path.exists(gpath):
            raise SystemExit(f"{gpath} missing: run without --only-emission first")
        gi = gbuffer_emission_integrator(name, inner)
        escene = mi.load_dict({**gd, "integrator": gi})
        t = time.time()
        conv, seeds = render_gbuffer_emission(escene, args.spp_emission, args.ref_chunk)
        dt = time.time() - t
        g = read_exr(gpath)
        keep = [c for c in g if c not in GBUFFER_EMISSION_CHANNELS]
        write_exr(gpath, np.concatenate([np.stack([g[c] for c in keep], -1), conv], -1),
                  keep + GBUFFER_EMISSION_CHANNELS)
        info["times_s"]["gbuffer.exr:emission"] = round(dt, 2)
        info["seeds"]["gbuffer.exr:emission"] = seeds
        info["spp_gbuffer_emission"] = args.spp_emission
        info["gbuffer_emission_integrator"] = gi
        info["gbuffer_emission"] = (
            "e of the first surface times exp(-sigma_t d), d the camera ray's length in the fog "
            "(exact transmittance, not sampled)" if name == "fog" else
            "the light-transport integrator with max_depth = 1 (emission of the first surface)")
        log(f"  [{name}] gbuffer emission: {args.spp_emission} spp, {dt:.1f} s")

    # --- checks (always, also on outputs from an earlier run)
    if "raw_frame_channels" not in info and os.path.exists(
            os.path.join(sdir, "mitsuba_raw_frame_n4.exr")):
        info["raw_frame_channels"] = sorted(read_exr(
            os.path.join(sdir, "mitsuba_raw_frame_n4.exr")).keys())
    if "raw_gbuffer_channels" not in info and os.path.exists(
            os.path.join(sdir, "mitsuba_raw_gbuffer.exr")):
        info["raw_gbuffer_channels"] = sorted(read_exr(
            os.path.join(sdir, "mitsuba_raw_gbuffer.exr")).keys())
    # extra-seed frames from an earlier --extra-seeds-all-n run are checked too
    frames += [f for f in extra_frame_names()
               if f not in frames and os.path.exists(os.path.join(sdir, f))]
    info["checks"] = scene_checks(sdir, frames)
    # frame emission vs the converged one: z = (frame mean - converged mean) / standard error
    g = info["checks"]["files"]["gbuffer.exr"]
    for f, c in info["checks"].get("emission", {}).items():
        st = info.get("emission_frame_stats", {}).get(f)
        if st and st["mean_G_std"] and "emission" in g:
            conv_g = read_exr(os.path.join(sdir, "gbuffer.exr"))["emission.G"].astype(np.float64)
            c["z_mean_G_vs_gbuffer"] = float((st["mean_G"] - conv_g.mean()) / st["mean_G_std"])
    with open(info_path, "w") as fh:
        json.dump(info, fh, indent=1)
    return info


# ---------------------------------------------------------------------------------------------
# --stock: Mitsuba's stock integrators only, files as Mitsuba's film writes them

STOCK_GBUFFER_AOVS = "nn:sh_normal,dd:depth,alb:albedo,pp:position"


def stock_frame_integrator(inner):
    """moment(aov(img = the scene's integrator, emission = the same with max_depth = 1)): the
    emission integrator gets the same camera ray, and the sampler as img left it."""
    return {"type": "moment", "nested": {"type": "aov", "aovs": "", "img": inner,
                                         "emission": {**inner, "max_depth": 1}}}


def stock_gbuffer_integrator(inner, aovs=STOCK_GBUFFER_AOVS):
    return {"type": "aov", "aovs": aovs, "emission": {**inner, "max_depth": 1}}


def write_film(bm, path):
    tmp = path[:-4] + ".tmp.exr"
    bm.write(tmp)
    os.replace(tmp, path)


def stock_frame_checks(path, yref, conv):
    """Checks of a stock frame: non-finite values (any channel), M2 >= M1^2 (nested.img), mean Y
    vs the reference, and (for information: in a medium the emission integrator draws its own
    free-flight distance) per-pixel e <= L and m2_e <= m2."""
    ch = read_exr(path)
    g = lambda pre: np.stack([ch[pre + c] for c in "RGB"], -1).astype(np.float64)  # noqa: E731
    L, m2 = g("nested.img."), g("m2_nested.img.")
    e, me = g("nested.emission."), g("m2_nested.emission.")
    out = check_moments(L, m2)
    out["nonfinite_values_any_channel"] = int(sum((~np.isfinite(v)).sum() for v in ch.values()))
    out["rgb_equals_nested_img"] = bool(all(np.array_equal(ch[c], ch["nested.img." + c])
                                            for c in "RGB"))
    tol = 1e-5
    out["emission"] = {
        "negative_pixels": int(((e < 0) | (me < 0)).any(-1).sum()),
        "emitting_pixels": int((e > 0).any(-1).sum()),
        "emission_gt_rgb_pixels": int((e > L * (1 + tol) + 1e-7).any(-1).sum()),
        "m2emission_gt_m2_pixels": int((me > m2 * (1 + tol) + 1e-7).any(-1).sum()),
        "mean_luminance_rel_diff_vs_gbuffer": (float(lum(e).mean() / lum(conv).mean() - 1.0)
                                               if conv is not None and lum(conv).mean() > 0
                                               else None),
        "emitting_where_converged_is_0_pixels": (int(((e > 0) & (conv <= 0)).any(-1).sum())
                                                 if conv is not None else None)}
    if yref is not None:
        out["mean_luminance_rel_diff"] = float(lum(L).mean() / yref - 1.0)
    return out


def render_scene_stock(name, args, log):
    """--stock: frames and G-buffer from Mitsuba's stock integrators, written as its film writes
    them; the reference is the exact layout's (linked from --reference-from, or rendered)."""
    import shutil
    sdir = os.path.join(args.out, name)
    os.makedirs(sdir, exist_ok=True)
    info_path = os.path.join(sdir, "info.json")
    info = {}
    if os.path.exists(info_path):
        with open(info_path) as fh:
            info = json.load(fh)
    sd, inner = scene_dict(name, args.size)
    fi = stock_frame_integrator(inner)
    info.update({"scene": name, "size": args.size, "variant": mi.variant(),
                 "mitsuba_version": mi.__version__,
                 "layout": "stock: Mitsuba's stock integrators, files as its film writes them",
                 "integrator": moment_integrator(inner), "frame_integrator": fi})
    info.setdefault("times_s", {})
    info.setdefault("seeds", {})

    def need(fname):
        return args.force or not os.path.exists(os.path.join(sdir, fname))

    scenes = {}

    def get_scene(kind="frame"):
        if kind not in scenes:
            t = time.time()
            integ = fi if kind == "frame" else moment_integrator(inner)
            scenes[kind] = mi.load_dict({**sd, "integrator": integ})
            log(f"  [{name}] scene loaded in {time.time() - t:.1f} s")
        return scenes[kind]

    # --- frames
    frames = []
    for n, s in frame_list(args.extra_seeds_all_n):
        fname = f"frame_n{n}_s{s}.exr"
        frames.append(fname)
        if not need(fname):
            continue
        seed = mitsuba_seed("frame", n, s)
        t = time.time()
        sc = get_scene()
        mi.render(sc, spp=n, seed=seed)
        bm = sc.sensors()[0].film().bitmap()
        dt = time.time() - t
        write_film(bm, os.path.join(sdir, fname))
        info["frame_channels"] = [f.name for f in bm.struct_()]
        info["times_s"][fname] = round(dt, 2)
        info["seeds"][fname] = seed
        log(f"  [{name}] {fname}: {n} spp, seed {seed}, {dt:.1f} s (stock)")

    # --- reference: the exact layout's (hard link, else copy), or rendered as there
    ref_path = os.path.join(sdir, "reference.exr")
    src = os.path.join(args.reference_from, name, "reference.exr") if args.reference_from else None
    if src and os.path.exists(src):
        same = os.path.exists(ref_path) and os.path.samefile(src, ref_path)
        if not same:
            if os.path.exists(ref_path):
                os.remove(ref_path)
            try:
                os.link(src, ref_path)
                how = "hard link"
            except OSError:
                shutil.copy2(src, ref_path)
                how = "copy"
        else:
            how = "hard link"
        src_info = os.path.join(args.reference_from, name, "info.json")
        if os.path.exists(src_info):
            with open(src_info) as fh:
                si = json.load(fh)
            for k in ("spp_ref", "reference_chunk_spp"):
                if k in si:
                    info[k] = si[k]
            if "reference.exr" in si.get("seeds", {}):
                info["seeds"]["reference.exr"] = si["seeds"]["reference.exr"]
        info["reference_from"] = {"path": os.path.abspath(src), "how": how}
        log(f"  [{name}] reference.exr: {how} of {src}")
    else:
        if src:
            log(f"  [{name}] {src} missing: rendering the reference")
        info.pop("reference_from", None)
        render_reference(name, sdir, info, info_path, args,
                         log, lambda: get_scene("reference"))

    # --- G-buffer: aov(AOVs + emission = the scene's integrator at max_depth 1), one render at
    # --spp-emission spp. Where the G-buffer's scene differs (fog: without the fog cube), the
    # emission channels (and R,G,B, which the aov integrator copies from its first nested
    # integrator) come from a second render of aov(emission) on the scene itself.
    gpath = os.path.join(sdir, "gbuffer.exr")
    if need("gbuffer.exr"):
        gd, _ = scene_dict(name, args.size, for_gbuffer=True)
        gi = stock_gbuffer_integrator(inner)
        gscene = mi.load_dict({**gd, "integrator": gi})
        t = time.time()
        seed = mitsuba_seed("gbuffer")
        mi.render(gscene, spp=args.spp_emission, seed=seed)
        bm, names, a = film_channels(gscene)
        info["seeds"]["gbuffer.exr"] = seed
        info["gbuffer_integrator"] = gi
        if name == "fog":
            # the same integrator on the fog scene (aov with aovs = "" and a single nested
            # integrator fails in Mitsuba 3.9.1: "jit_var_div(...): operands have incompatible
            # sizes"); only its R,G,B and emission.* channels are kept
            ei = gi
            escene = mi.load_dict({**sd, "integrator": ei})
            seed2 = mitsuba_seed("gbuffer_emission")
            mi.render(escene, spp=args.spp_emission, seed=seed2)
            _, names_f, a_f = film_channels(escene)
            names2 = [c for c in names_f if c in ("R", "G", "B") or c.startswith("emission.")]
            a = a.copy()
            for c in names2:
                a[..., names.index(c)] = a_f[..., names_f.index(c)]
            bm = mi.Bitmap(np.ascontiguousarray(a, dtype=np.float32),
                           pixel_format=mi.Bitmap.PixelFormat.MultiChannel,
                           channel_names=list(names))
            info["seeds"]["gbuffer.exr:emission"] = seed2
            info["gbuffer_emission_integrator"] = ei
            info["gbuffer_merge"] = (f"AOVs from the scene without the fog cube, {names2} from "
                                     "a second render on the fog scene")
        dt = time.time() - t
        write_film(bm, gpath)
        info["gbuffer_channels"] = names
        info["spp_gbuffer"] = args.spp_emission
        info["times_s"]["gbuffer.exr"] = round(dt, 2)
        log(f"  [{name}] gbuffer: {args.spp_emission} spp, {dt:.1f} s (stock)")

    # --- checks
    frames += [f for f in extra_frame_names()
               if f not in frames and os.path.exists(os.path.join(sdir, f))]
    checks = {"files": {}}
    g = read_exr(gpath)
    conv = (np.stack([g["emission." + c] for c in "RGB"], -1).astype(np.float64)
            if all("emission." + c in g for c in "RGB") else None)
    checks["files"]["gbuffer.exr"] = {
        "nonfinite_pixels": int(sum((~np.isfinite(v)).sum() for v in g.values())),
        "channels": sorted(g.keys())}
    if conv is not None:
        checks["files"]["gbuffer.exr"]["emission"] = {
            "negative_pixels": int((conv < 0).any(-1).sum()),
            "emitting_pixels": int((conv > 0).any(-1).sum()),
            "mean_luminance": float(lum(conv).mean())}
    yref = None
    if os.path.exists(ref_path):
        checks["files"]["reference.exr"] = check_moments(*load_moments(ref_path))
        yref = float(lum(load_moments(ref_path)[0]).mean())
        checks["reference_mean_luminance"] = yref
    checks["frame_mean_luminance_rel_diff"] = {}
    checks["emission_stock"] = {}
    for f in frames:
        c = stock_frame_checks(os.path.join(sdir, f), yref, conv)
        checks["emission_stock"][f] = c.pop("emission")
        if "mean_luminance_rel_diff" in c:
            checks["frame_mean_luminance_rel_diff"][f] = c.pop("mean_luminance_rel_diff")
        checks["files"][f] = c
    info["checks"] = checks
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
    ap.add_argument("--out", default=None,
                    help="output folder (default /work/renders; with --stock /work/renders_stock)")
    ap.add_argument("--variant", default="llvm_ad_rgb",
                    help="Mitsuba variant (default llvm_ad_rgb; scalar_rgb is ~10x slower)")
    ap.add_argument("--force", action="store_true", help="re-render existing outputs")
    ap.add_argument("--emission", action=argparse.BooleanOptionalAction, default=True,
                    help="write the emission channels: emission.R/G/B and m2.emission.R/G/B in the "
                         "frames, emission.R/G/B in the G-buffer (default on; --no-emission: the "
                         "frames and G-buffer as before)")
    ap.add_argument("--only-emission", action="store_true",
                    help="for existing scene folders: re-render only the frames (same seeds: R,G,B "
                         "and m2 are checked against the old files) and the G-buffer's emission; "
                         "never touches reference.exr or the G-buffer's other channels")
    ap.add_argument("--emission-m2", choices=("exact", "e2"), default="exact",
                    help="m2.emission: 'exact' = mean of L^2 - (L - e)^2 (default), 'e2' = mean "
                         "of e^2 (no cross term)")
    ap.add_argument("--spp-emission", type=int, default=1024,
                    help="spp of the G-buffer's converged emission (default 1024)")
    ap.add_argument("--extra-seeds-all-n", action="store_true",
                    help="also render seeds 1..3 at N = 1, 16 and 64 (default: seeds 1..3 at N = 4 "
                         "only)")
    ap.add_argument("--stock", action="store_true",
                    help="Mitsuba's stock integrators only: frames from moment(aov(img, emission)), "
                         "the G-buffer from aov(AOVs, emission) at --spp-emission spp, written as "
                         "the film writes them (see README.md)")
    ap.add_argument("--reference-from", default=None, metavar="DIR",
                    help="with --stock: hard-link (else copy) DIR/<scene>/reference.exr (e.g. "
                         "/work/renders) instead of rendering it; rendered where it is missing")
    args = ap.parse_args()
    if args.only_emission and not args.emission:
        raise SystemExit("--only-emission and --no-emission exclude each other")
    if args.stock and (args.only_emission or not args.emission):
        raise SystemExit("--stock excludes --only-emission and --no-emission")
    if args.reference_from and not args.stock:
        raise SystemExit("--reference-from needs --stock")
    if args.out is None:
        args.out = "/work/renders_stock" if args.stock else "/work/renders"

    try:
        mi.set_variant(args.variant)
    except Exception as e:  # e.g. no usable libLLVM
        print(f"variant {args.variant} unavailable ({e}); falling back to scalar_rgb",
              file=sys.stderr)
        mi.set_variant("scalar_rgb")
    register_plugins()

    def log(msg):
        print(msg, flush=True)

    log(f"mitsuba {mi.__version__}, variant {mi.variant()}, "
        f"DRJIT_LIBLLVM_PATH={os.environ.get('DRJIT_LIBLLVM_PATH')}")
    t_all = time.time()
    summary = {}
    for name in [s.strip() for s in args.scenes.split(",") if s.strip()]:
        t = time.time()
        info = (render_scene_stock if args.stock else render_scene)(name, args, log)
        summary[name] = info
        log(f"[{name}] done in {time.time() - t:.1f} s")

    log(f"\ntotal {time.time() - t_all:.1f} s\n")
    log("| scene | ref spp | ref mean Y | N=64 mean-Y rel. diff | non-finite px | "
        "M2<M1^2 px (strict / beyond 1e-4) | worst rel. |")
    log("|---|---|---|---|---|---|---|")
    for name, info in summary.items():
        c = info["checks"]
        if "reference_mean_luminance" not in c:
            continue
        nonfin = sum(v["nonfinite_pixels"] for v in c["files"].values())
        strict = sum(v.get("m2_lt_m1sq_pixels_strict", 0) for v in c["files"].values())
        tol = sum(v.get("m2_lt_m1sq_pixels_beyond_1e-4", 0) for v in c["files"].values())
        worst = max(v.get("m2_lt_m1sq_worst_rel", 0) for v in c["files"].values())
        log(f"| {name} | {info.get('spp_ref')} | {c['reference_mean_luminance']:.5f} | "
            f"{c['frame_mean_luminance_rel_diff']['frame_n64_s0.exr']:+.4%} | {nonfin} | "
            f"{strict} / {tol} | {worst:.2e} |")
    for name, info in summary.items():
        em = info["checks"].get("emission")
        if not em:
            continue
        bad = {k: sum(v[k] for v in em.values()) for k in (
            "nonfinite_pixels", "negative_pixels", "emission_gt_rgb_pixels",
            "m2emission_gt_m2_pixels", "m2emission_lt_emission_sq_pixels")}
        bad["emitting_where_converged_is_0_pixels"] = sum(
            v.get("emitting_where_converged_is_0_pixels", 0) for v in em.values())
        zs = [v["z_mean_G_vs_gbuffer"] for v in em.values() if "z_mean_G_vs_gbuffer" in v]
        log(f"{name}: emission checks over {len(em)} frames: "
            + ", ".join(f"{k} {v}" for k, v in bad.items())
            + (f"; z of the frames' mean G emission vs the G-buffer's: "
               f"{min(zs):+.2f} .. {max(zs):+.2f}" if zs else ""))
    for name, info in summary.items():
        em = info["checks"].get("emission_stock")
        if not em:
            continue
        bad = {k: sum(v[k] for v in em.values()) for k in (
            "negative_pixels", "emission_gt_rgb_pixels", "m2emission_gt_m2_pixels")}
        nonfin = sum(info["checks"]["files"][f]["nonfinite_values_any_channel"] for f in em)
        log(f"{name} (stock): over {len(em)} frames: non-finite values {nonfin}, "
            + ", ".join(f"{k} {v}" for k, v in bad.items())
            + " (e > L is expected in a medium: an independent free-flight estimate)")
    for name, info in summary.items():
        d = info["checks"].get("frame_mean_luminance_rel_diff")
        if d is None:
            continue
        log(f"{name}: mean-Y rel. diff vs reference: "
            + ", ".join(f"{k[:-4]} {v:+.3%}" for k, v in d.items()))


if __name__ == "__main__":
    main()
