# Type stubs of the bnr package (docs/python.md).
import os
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

ArrayLike = Any  # a float32 numpy array, or anything numpy.asarray accepts

class Error(RuntimeError):
    code: str
    def __init__(self, message: str, code: str = ...) -> None: ...

class ChannelMode:
    Shared: "ChannelMode"
    Decorrelated: "ChannelMode"
    Matched: "ChannelMode"
    name: str
    value: int

class VarianceEstimate:
    Pooled: "VarianceEstimate"
    WithinPixel: "VarianceEstimate"
    name: str
    value: int

class Marginal:
    Uniform: "Marginal"
    Power: "Marginal"
    Lognormal: "Marginal"
    name: str
    value: int

class EmissionSemantics:
    Exact: "EmissionSemantics"
    SquaredOnly: "EmissionSemantics"
    Independent: "EmissionSemantics"
    name: str
    value: int

class FireflyScope:
    SingleSample: "FireflyScope"
    Always: "FireflyScope"
    name: str
    value: int

class ScaleSelection:
    Fixed: "ScaleSelection"
    Risk: "ScaleSelection"
    name: str
    value: int

class Edges:
    normal_power: float
    depth_sigma: float
    plane_sigma: float
    albedo_sigma: float
    color_sigma: float
    def __init__(self, *, normal_power: float = ..., depth_sigma: float = ..., plane_sigma: float = ...,
                 albedo_sigma: float = ..., color_sigma: float = ...) -> None: ...

class Settings:
    sigma0: float
    sigma_exponent: float
    edges: Edges
    channel_mode: ChannelMode
    variance_estimate: VarianceEstimate
    residual_variance_correction: bool
    residual_bias_correction: bool
    mask_offset_x: int
    mask_offset_y: int
    marginal: Marginal
    firefly_ratio: float
    firefly_scope: FireflyScope
    emission_balance_levels: int
    noise_balance_levels: int
    emission_semantics: EmissionSemantics
    scale_selection: ScaleSelection
    risk_tolerance: float
    fallback_window: int
    fallback_confidence: float
    energy_tolerance: float
    local_variance_ratio: float
    noise_match_blocks: int
    members: Sequence[str]
    def __init__(self, *, sigma0: float = ..., sigma_exponent: float = ..., edges: Edges = ...,
                 channel_mode: Union[ChannelMode, str] = ..., variance_estimate: Union[VarianceEstimate, str] = ...,
                 residual_variance_correction: bool = ..., residual_bias_correction: bool = ...,
                 mask_offset_x: int = ..., mask_offset_y: int = ...,
                 marginal: Union[Marginal, str] = ..., firefly_ratio: float = ...,
                 firefly_scope: Union[FireflyScope, str] = ...,
                 emission_balance_levels: int = ..., noise_balance_levels: int = ...,
                 emission_semantics: Union[EmissionSemantics, str] = ...,
                 scale_selection: Union[ScaleSelection, str] = ..., risk_tolerance: float = ...,
                 fallback_window: int = ..., fallback_confidence: float = ...,
                 energy_tolerance: float = ..., local_variance_ratio: float = ...,
                 noise_match_blocks: int = ...) -> None: ...
    @staticmethod
    def poster() -> "Settings": ...
    def validate(self) -> None: ...

class Context:
    device_name: str
    validation_messages: list[str]
    def __init__(self, device: Optional[str] = None, validation: bool = False) -> None: ...

class Result:
    color: npt.NDArray[np.float32]
    mean: npt.NDArray[np.float32]
    variance: npt.NDArray[np.float32]
    kappa: npt.NDArray[np.float32]
    debug: Optional[dict[str, npt.NDArray[np.float32]]]

class Reconstructor:
    context: Context
    width: int
    height: int
    last_library_ms: float
    wait_timeout: float
    def __init__(self, ctx: Context, width: int, height: int, mask: Optional[ArrayLike] = None) -> None: ...
    def run(self, mean: ArrayLike = None, second_moment: ArrayLike = None, normal: ArrayLike = None,
            depth: ArrayLike = None, position: Optional[ArrayLike] = None, albedo: Optional[ArrayLike] = None,
            emission: Optional[ArrayLike] = None, emission_second_moment: Optional[ArrayLike] = None,
            converged_emission: Optional[ArrayLike] = None, host_mean: Optional[ArrayLike] = None,
            spp: Optional[float] = None, spp_image: Optional[ArrayLike] = None,
            spp_lower_bound: Optional[float] = None, settings: Optional[Settings] = None,
            emission_semantics: Union[EmissionSemantics, str, None] = None,
            debug_layers: bool = False) -> Result: ...

class Frame(dict[str, Any]):
    width: int
    height: int
    channels: str
    emission: str
    emission_semantics: Optional[EmissionSemantics]
    emission_semantics_reason: str
    messages: list[tuple[str, str]]
    warnings: list[str]

Source = Union[str, "os.PathLike[str]", Mapping[str, ArrayLike]]

def read_frame(input: Union[Source, Sequence[Source]], gbuffer: Union[Source, Sequence[Source], None] = None,
               channels: Union[str, Sequence[str], None] = None, spp: Optional[float] = None,
               emission_semantics: Union[EmissionSemantics, str, None] = None,
               nonfinite: str = "error") -> Frame: ...
def analyze(image: Union[ArrayLike, Sequence[ArrayLike]], reference: ArrayLike, input: Optional[ArrayLike] = None,
            normal: Optional[ArrayLike] = None, depth: Optional[ArrayLike] = None,
            emission: Optional[ArrayLike] = None, reference_second_moment: Optional[ArrayLike] = None,
            spp: Optional[float] = None, edge_radius: int = 3, emitter_radius: int = 2) -> dict[str, Any]: ...

def generate_mask(size: int = 128, channels: int = 4, seed: int = 1, energy_sigma: float = 1.9) -> npt.NDArray[np.float32]: ...
def builtin_mask() -> npt.NDArray[np.float32]: ...
def read_exr(path: str) -> dict[str, npt.NDArray[np.float32]]: ...
def write_exr(path: str, channels: Mapping[str, ArrayLike]) -> None: ...
