"""bnr: Monte Carlo noise reconstructed as screen-space blue noise (Liu & Han 2020), on Vulkan.

    import bnr
    ctx = bnr.Context()                                  # reuse it: creating a device is slow
    rec = bnr.Reconstructor(ctx, width, height)
    out = rec.run(mean=m1, second_moment=m2, normal=n, depth=z, spp=4)
    out.color                                            # (H, W, 3) float32

    frame = bnr.read_frame("frame.exr", gbuffer="gbuffer.exr")   # the CLI's channel rules
    out = rec.run(**frame, settings=bnr.Settings(sigma0=8))

Inputs are float32 arrays of shape (H, W, 3|4) (RGB; a fourth channel is ignored) or (H, W) for
depth and spp_image; anything numpy.asarray accepts (Mitsuba's TensorXf, torch CPU tensors) works.
Every failure is a bnr.Error with .code and a message naming the problem. docs/python.md has the
whole API.
"""

from __future__ import annotations

import json as _json
import math

import numpy as _np

from ._bnr import (  # noqa: F401  (re-exported)
    ChannelMode,
    Context,
    Edges,
    EmissionSemantics,
    Error,
    FireflyScope,
    Marginal,
    ScaleSelection,
    Settings,
    VarianceEstimate,
    builtin_mask,
    generate_mask,
    read_exr,
    write_exr,
)
from . import _bnr

__all__ = [
    "ChannelMode", "Context", "Edges", "EmissionSemantics", "Error", "FireflyScope", "Marginal", "Reconstructor", "Result",
    "ScaleSelection", "Settings", "VarianceEstimate", "builtin_mask", "generate_mask", "read_exr", "write_exr",
    "Frame", "read_frame", "analyze",
]

_IMAGE_INPUTS = ("mean", "second_moment", "normal", "depth", "position", "albedo", "emission",
                 "emission_second_moment", "converged_emission", "host_mean", "spp_image")

_DEBUG_LAYERS = ("allowance", "levels", "risk", "fallback")


class Result:
    """What Reconstructor.run returns (arrays of shape (H, W, 3) unless said otherwise).

    color     the reconstruction
    mean      the filtered mean, plus the emission added back (color - mean is the remapped noise)
    variance  the remap variance per channel (of the non-emitted radiance)
    kappa     (H, W): the sum of the squared filter weights per pixel (1: left as rendered)
    debug     with run(debug_layers=True): {"allowance", "levels", "risk", "fallback"} -> (H, W)
              arrays (docs/api.md#debug-layers); else None
    """

    __slots__ = ("color", "mean", "variance", "kappa", "debug")

    def __init__(self, color, mean, variance, kappa, debug):
        self.color, self.mean, self.variance, self.kappa, self.debug = color, mean, variance, kappa, debug

    def __repr__(self):
        h, w = self.color.shape[:2]
        return f"bnr.Result({w} x {h}: color, mean, variance, kappa{', debug' if self.debug else ''})"


def _as_array(name, value):
    """numpy.asarray for anything array-like (buffer protocol, __array__), naming the argument."""
    if isinstance(value, _np.ndarray):
        return value
    try:
        return _np.asarray(value)
    except Exception as e:  # noqa: BLE001 - any conversion failure is the caller's argument
        raise Error(f"run({name}=...): cannot be read as an array ({type(value).__name__}: {e})", "InvalidInput") from e


class Reconstructor:
    """One resolution's reconstructor on a Context (bnr::Reconstructor).

    Reconstructor(ctx, width, height, mask=None): mask is a (h, w[, c]) float32 array of values in
    [0, 1] (bnr.generate_mask(...)); None uses the built-in 128 x 128 x 4 mask. Reuse it for every
    frame of that size. One thread at a time may call run() on one Reconstructor (a second thread
    gets bnr.Error); Reconstructors sharing a Context may run() from different threads at once.
    """

    def __init__(self, ctx: Context, width: int, height: int, mask=None):
        if not isinstance(ctx, Context):
            raise Error(f"Reconstructor(ctx=...): expected a bnr.Context, got {type(ctx).__name__}", "InvalidArgument")
        for name, v in (("width", width), ("height", height)):
            if isinstance(v, bool) or not isinstance(v, (int, _np.integer)):
                raise Error(f"Reconstructor({name}=...): expected an int, got {type(v).__name__}", "InvalidArgument")
        self._rec = _bnr._Reconstructor(ctx, int(width), int(height), mask)
        self.context = ctx

    @property
    def width(self) -> int:
        return self._rec.width

    @property
    def height(self) -> int:
        return self._rec.height

    @property
    def wait_timeout(self) -> float:
        """Seconds run() waits for the device before raising bnr.Error ("did not finish within");
        default 600. The next run() waits for an unfinished one first."""
        return self._rec.wait_timeout

    @wait_timeout.setter
    def wait_timeout(self, seconds: float):
        self._rec.wait_timeout = float(seconds)

    @property
    def last_library_ms(self) -> float:
        """Wall time of the library's own Reconstructor::run (upload, passes, download) in the last
        run(): the rest of run()'s time is the Python layer's (checks, copies, conversion)."""
        return self._rec._last_run_ms

    def run(self, mean=None, second_moment=None, normal=None, depth=None, position=None, albedo=None,
            emission=None, emission_second_moment=None, converged_emission=None, host_mean=None,
            spp=None, spp_image=None, spp_lower_bound=None, settings=None, emission_semantics=None,
            debug_layers=False) -> Result:
        """Reconstructs one frame; returns a bnr.Result (.color, .mean, .variance, .kappa, .debug).

        Required:
          mean, second_moment  (H, W, 3|4): the mean of the samples M1 and of their squares M2
          normal               (H, W, 3): shading normals;  depth (H, W) or (H, W, 1): linear depth
          spp                  the frame's sample count N >= 1, or spp_image (H, W): N per pixel
        Optional:
          position             (H, W, 3|4) world-space positions: the plane term (recommended)
          albedo               (H, W, 3|4)
          emission, emission_second_moment, converged_emission   the directly visible emission
                               (docs/api.md#directly-visible-emission; what they mean:
                               settings.emission_semantics, which read_frame() picks from the files)
          host_mean            (H, W, 3|4): your own estimate of the mean (e.g. a denoiser's)
          spp_lower_bound      with spp_image: checked to be >= 1 and <= its smallest positive
                               value (run() plans the levels from that smallest value itself)
          settings             bnr.Settings (default: bnr.Settings())
          emission_semantics   what the emission inputs mean (bnr.EmissionSemantics or "exact",
                               "squared", "independent"): replaces settings.emission_semantics
                               for this call; read_frame() gives the one it assumed
          debug_layers         also return what the method chose per pixel (Result.debug)

        Arrays are float32 (others are refused, naming the argument), C-contiguous or not (copied
        when not), of the reconstructor's size. The GIL is released while the device works.
        """
        given = {"mean": mean, "second_moment": second_moment, "normal": normal, "depth": depth,
                 "position": position, "albedo": albedo, "emission": emission,
                 "emission_second_moment": emission_second_moment, "converged_emission": converged_emission,
                 "host_mean": host_mean, "spp_image": spp_image}
        inputs = {k: _as_array(k, v) for k, v in given.items() if v is not None}
        if settings is None:
            settings = Settings()
        elif not isinstance(settings, Settings):
            raise Error(f"run(settings=...): expected a bnr.Settings, got {type(settings).__name__}", "InvalidArgument")
        if spp is not None:
            if isinstance(spp, bool) or not isinstance(spp, (int, float, _np.integer, _np.floating)):
                raise Error(f"run(spp=...): expected a number, got {type(spp).__name__}", "InvalidArgument")
            if not (math.isfinite(float(spp)) and float(spp) >= 1.0):
                raise Error(f"run(spp=...): the sample count N must be finite and >= 1, got {spp}", "InvalidArgument")
            spp = float(spp)
        if spp_lower_bound is not None:
            if spp_image is None:
                raise Error("run(spp_lower_bound=...): only with spp_image=", "InvalidArgument")
            bound = float(spp_lower_bound)
            n = inputs["spp_image"]
            positive = n[_np.isfinite(n) & (n > 0)] if isinstance(n, _np.ndarray) and n.dtype == _np.float32 else None
            smallest = float(positive.min()) if positive is not None and positive.size else math.inf
            if not (math.isfinite(bound) and bound >= 1.0) or bound > smallest:
                raise Error(f"run(spp_lower_bound=...): must be finite, >= 1 and <= the smallest sample count in "
                            f"spp_image ({smallest:g}), got {spp_lower_bound}", "InvalidArgument")
        if emission_semantics is not None:
            settings = Settings(**{k: getattr(settings, k) for k in Settings.members})
            settings.emission_semantics = emission_semantics
        color, mean_out, variance, kappa, debug = self._rec._run(inputs, spp, settings, bool(debug_layers))
        layers = None
        if debug is not None:
            layers = {name: debug[:, :, i] for i, name in enumerate(_DEBUG_LAYERS)}
        return Result(color, mean_out, variance, kappa, layers)


class Frame(dict):
    """What read_frame returns: a dict of run()'s named inputs (so rec.run(**frame) works), with
    what was assumed reading the files as attributes:

    width, height
    channels            which channel of which file each input came from (one line per input)
    emission            how the emission channels are used ("none separated (...)", ...)
    emission_semantics  the bnr.EmissionSemantics assumed (also frame["emission_semantics"]),
                        None without emission inputs
    emission_semantics_reason   why ("squared (Mitsuba 3 moment layout: ...)")
    messages            [(kind, text)]: every "warning" and "info" line the CLI would print
    warnings            the warnings' texts
    """

    def __init__(self, arrays, info):
        super().__init__(arrays)
        self.width = info["width"]
        self.height = info["height"]
        self.channels = info["channels"]
        self.emission = info["emission"]
        self.emission_semantics = info["emission_semantics"]
        self.emission_semantics_reason = info["emission_semantics_reason"]
        self.messages = list(info["messages"])
        self.warnings = [text for kind, text in self.messages if kind == "warning"]
        if self.emission_semantics is not None:
            self["emission_semantics"] = self.emission_semantics

    def __repr__(self):
        return f"bnr.Frame({self.width} x {self.height}: {', '.join(self)})"


def _sources(name, value):
    """Paths (str, os.PathLike) or dicts of channels, as a list."""
    def one(v):
        if isinstance(v, dict):
            return {str(k): _as_array(f"{name}['{k}']", a) for k, a in v.items()}
        if isinstance(v, bytes):
            return v.decode()
        if isinstance(v, str) or hasattr(v, "__fspath__"):
            return str(v)
        raise Error(f"read_frame({name}=...): expected a path, a dict of channels or a list of them, got "
                    f"{type(v).__name__}", "InvalidArgument")
    if value is None:
        return []
    if isinstance(value, (str, bytes, dict)) or hasattr(value, "__fspath__"):
        return [one(value)]
    try:
        items = list(value)
    except TypeError:
        return [one(value)]
    return [one(v) for v in items]


def read_frame(input, gbuffer=None, channels=None, spp=None, emission_semantics=None, nonfinite="error") -> Frame:
    """Reads a frame from EXR files with the rules of `bnr reconstruct` (docs/cli.md).

    input      the EXR file(s) with the moments (and anything else: channels are found by name), or
               dicts {channel name: (H, W) float32 array} in their place (a renderer's film in
               memory: the same rules, no file)
    gbuffer    the G-buffer file(s) or dicts: normal, depth, albedo, position, converged emission
    channels   overrides, as --channels: ["m2=m2_img.R,m2_img.G,m2_img.B", "albedo=none", ...]
    spp        the frame's sample count; None: an spp channel is required (then spp_image)
    emission_semantics  None or "auto" (decide from the layout and the pixels, as the CLI does),
               or "exact", "squared", "independent"
    nonfinite  "error" (NaN/Inf in a used channel raises bnr.Error naming the first pixel) or
               "repair" (those pixels are treated as holes; a warning says how many)

    Returns a bnr.Frame: rec.run(**frame, settings=...) reconstructs it as the CLI would, and
    frame.messages says what was assumed.
    """
    if nonfinite not in ("error", "repair"):
        raise Error(f"read_frame(nonfinite=...): 'error' or 'repair', got {nonfinite!r}", "InvalidArgument")
    inputs = _sources("input", input)
    if not inputs:
        raise Error("read_frame(input=...): at least one input file is required", "InvalidArgument")
    if isinstance(emission_semantics, EmissionSemantics):
        emission_semantics = {EmissionSemantics.Exact: "exact", EmissionSemantics.SquaredOnly: "squared",
                              EmissionSemantics.Independent: "independent"}[emission_semantics]
    if spp is not None:
        if isinstance(spp, bool) or not isinstance(spp, (int, float, _np.integer, _np.floating)):
            raise Error(f"read_frame(spp=...): expected a number, got {type(spp).__name__}", "InvalidArgument")
        spp = float(spp)
    overrides = [channels] if isinstance(channels, str) else list(channels or [])
    arrays, info = _bnr._read_frame(inputs, _sources("gbuffer", gbuffer), overrides, spp, emission_semantics,
                                    nonfinite == "repair")
    return Frame(arrays, info)


def analyze(image, reference, input=None, normal=None, depth=None, emission=None, reference_second_moment=None,
            spp=None, edge_radius=3, emitter_radius=2) -> dict:
    """The metrics of `bnr analyze` (docs/cli.md, docs/analysis.md) as a dict.

    image      (H, W, 3|4) or (H, W) (luminance), or a list of them (seeds of one N: the metrics
               averaged, and the bias added)
    reference  the converged reference, the same size
    input      the plain Monte Carlo input: its metrics and the ratios image / input
    normal, depth   the G-buffer (together): the regions gbuffer_edges, radiance_edges, flat
    emission   the converged emission: the region outside_emitters
    reference_second_moment, spp   (together) the whitened low-frequency fraction (wlf)

    Returns the CLI's JSON document as a dict, the file names replaced by "image", "reference",
    "input": one entry per region ("all"; with the G-buffer "edge", "gbuffer_edges",
    "radiance_edges", "flat"; with the emission "outside_emitters"), each with "image" (mse,
    pmse_s1, pmse_s1_48, pmse_s2, lf_010, lf_025, hf_lf_db, pixels, mean_luminance,
    negative_fraction, wlf), and with an input "input" and "ratio" (image / input).
    """
    images = list(image) if isinstance(image, (list, tuple)) else [image]
    if not images:
        raise Error("analyze(image=...): no image given", "InvalidArgument")
    arr = lambda name, v: None if v is None else _as_array(name, v)  # noqa: E731
    images = [_as_array("image", a) for a in images]
    if (reference_second_moment is None) != (spp is None):
        raise Error("analyze(): give reference_second_moment= and spp= together (the whitened LF)", "InvalidArgument")
    if spp is not None and not (isinstance(spp, (int, float, _np.integer, _np.floating)) and math.isfinite(float(spp))
                                and float(spp) > 0):
        raise Error(f"analyze(spp=...): a finite sample count > 0, got {spp!r}", "InvalidArgument")
    for name, v in (("edge_radius", edge_radius), ("emitter_radius", emitter_radius)):
        if isinstance(v, bool) or not isinstance(v, (int, _np.integer)) or not 0 <= v <= 64:
            raise Error(f"analyze({name}=...): an int in [0, 64], got {v!r}", "InvalidArgument")
    text = _bnr._analyze(images, _as_array("reference", reference), arr("input", input), arr("normal", normal),
                         arr("depth", depth), arr("emission", emission),
                         arr("reference_second_moment", reference_second_moment), float(spp or 0.0),
                         int(edge_radius), int(emitter_radius))
    return _json.loads(text)
