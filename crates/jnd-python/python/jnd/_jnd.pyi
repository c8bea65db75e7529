"""Type stubs of jnd's extension module (luminance in cd/m², illuminance in lx)."""

from os import PathLike
from typing import Any, Literal, Mapping, Optional, Tuple, TypedDict, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str
#: The detection probability of one just noticeable difference (0.75).
THRESHOLD_1JND: float

_Path = Union[str, "PathLike[str]"]
_Csf = Literal["daly", "barten", "mannos-sakrison"]
_Encoding = Literal["luminance", "srgb"]
_Tonemap = Optional[Literal["tumblin-rushmeier", "exposure"]]
_Method = Literal["hybrid", "dept", "ddl+idept", "ddl+shr"]

class VdpResult(TypedDict):
    probability: npt.NDArray[np.float32]
    fixation: Optional[npt.NDArray[np.float32]]
    reference: npt.NDArray[np.float32]
    test: npt.NDArray[np.float32]
    width: int
    height: int
    pixels_per_degree: float
    adaptation_luminance: float
    threshold: float
    percent_above_threshold: float
    percent_above_2jnd: float
    percent_above_95: float
    max_probability: float
    fixation_probability: float
    detection_probability: float
    pooled_jnd: float

class LuxDetails(TypedDict):
    lux: npt.NDArray[np.float64]
    direct_lux: npt.NDArray[np.float64]
    indirect_lux: npt.NDArray[np.float64]
    lux_error: npt.NDArray[np.float64]
    target_reached: bool
    largest_relative_error: float
    photons: int
    seconds: float

def vdp(
    reference: npt.ArrayLike,
    test: npt.ArrayLike,
    *,
    ppd: Optional[float] = None,
    viewing_distance: float = 0.5,
    display_diagonal: Optional[float] = None,
    peak_luminance: float = 100.0,
    black_level: float = 0.5,
    csf: _Csf = "daly",
    encoding: _Encoding = "luminance",
    tonemap: _Tonemap = None,
    decomposition: Literal["cortex", "laplacian"] = "cortex",
    adaptation: Literal["local", "global", "pixel"] = "local",
    contrast: Literal["local", "global"] = "local",
    masking: Literal["mutual", "mask-only"] = "mutual",
    learning_slope: float = 1.0,
    per_band_slope: bool = False,
    phase_uncertainty: bool = False,
    fixation_map: bool = False,
) -> VdpResult:
    """The probability that a person sees the difference: Daly's Visible Differences
    Predictor. Inputs are luminance (cd/m²) or, with encoding="srgb", display codes; the
    result's "probability" is the local map (where), "detection_probability" and
    "pooled_jnd" the pooled answers (whether)."""

def aqm(
    reference: npt.ArrayLike,
    test: npt.ArrayLike,
    velocity: Union[npt.ArrayLike, Tuple[float, float]],
    *,
    ppd: Optional[float] = None,
    viewing_distance: float = 0.5,
    display_diagonal: Optional[float] = None,
    peak_luminance: float = 100.0,
    black_level: float = 0.5,
    csf: _Csf = "daly",
    encoding: _Encoding = "luminance",
    tonemap: _Tonemap = None,
    pursuit_gain: float = 0.82,
    drift: float = 0.15,
    max_pursuit: float = 80.0,
    fixation_map: bool = False,
) -> VdpResult:
    """The animation quality metric: the VDP for frames moving at the image velocity
    (°/s, an (H, W, 2) array or one (vx, vy) pair)."""

def read_exr(path: _Path) -> dict[str, npt.NDArray[np.float32]]:
    """Every layer of an EXR file: (H, W, 3) for R, G, B, (H, W) for one channel."""

def write_exr(path: _Path, layers: Mapping[str, npt.ArrayLike]) -> None:
    """Writes (H, W) or (H, W, 3) arrays as named layers of one EXR file, atomically."""

@overload
def lux(
    scene: _Path,
    points: npt.ArrayLike,
    normals: Optional[npt.ArrayLike] = None,
    *,
    target_error: float = 0.01,
    time_limit: float = 600.0,
    photons: Optional[int] = None,
    method: _Method = "hybrid",
    seed: int = 1,
    element_size: Optional[float] = None,
    gather_rays: int = 1024,
    area_light_rays: int = 64,
    max_memory: Optional[int] = None,
    details: Literal[False] = False,
) -> npt.NDArray[np.float64]: ...
@overload
def lux(
    scene: _Path,
    points: npt.ArrayLike,
    normals: Optional[npt.ArrayLike] = None,
    *,
    target_error: float = 0.01,
    time_limit: float = 600.0,
    photons: Optional[int] = None,
    method: _Method = "hybrid",
    seed: int = 1,
    element_size: Optional[float] = None,
    gather_rays: int = 1024,
    area_light_rays: int = 64,
    max_memory: Optional[int] = None,
    details: Literal[True],
) -> LuxDetails: ...
