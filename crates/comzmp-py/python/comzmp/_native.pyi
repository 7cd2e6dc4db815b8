"""Type stubs of comzmp's native module (``comzmp._native``). Use the names ``comzmp`` exports;
the functions here return the plain dicts that ``comzmp`` wraps."""

from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike[str]]
_Box = Tuple[Tuple[float, float], Tuple[float, float]]

def version() -> str: ...
def read_c3d(path: _Path, zero: str = "auto", min_fz_n: float = 20.0) -> Dict[str, Any]: ...
def cop(path: _Path, plates: Optional[Sequence[int]] = None, min_fz_n: float = 20.0, zero: str = "auto") -> Dict[str, Any]: ...
def identify(
    session: Union["Session", _Path],
    method: str = "structured",
    omega: str = "auto",
    bootstrap: int = 200,
    seed: int = 1,
    loto: bool = True,
    max_delay_s: float = 0.3,
    switch_guard_s: float = 0.1,
    start_guard_s: Optional[float] = None,
    jump_guard_s: Optional[float] = None,
    end_guard_s: Optional[float] = None,
) -> "NativeResults": ...
def simulate(
    out: _Path,
    protocol: str = "paper",
    seed: int = 1,
    trials_per_type: int = 16,
    conditions: str = "both",
    effects: Sequence[str] = ...,
    params: Union[None, str, Dict[str, Any]] = None,
    force: bool = False,
) -> Tuple[int, str]: ...
def butter_filtfilt(
    x: npt.NDArray[np.float64],
    fs_hz: float,
    cutoff_hz: float,
    order: int = 2,
    padding: Optional[float] = None,
    axis: int = 0,
) -> npt.NDArray[np.float64]: ...

def sway(
    path: str,
    ml: Optional[str],
    ap: Optional[str],
    ml_axis: Optional[str],
    ap_axis: Optional[str],
    units: List[Tuple[str, str]],
    plates: List[int],
    min_fz_n: float,
    cutoff_hz: float,
    window_s: Optional[Tuple[float, float]],
    segment_s: float,
    spectrum_max_hz: float,
    com_height_m: Optional[float],
    height_m: Optional[float],
    support_ml: Optional[Tuple[float, float]],
    support_ap: Optional[Tuple[float, float]],
    mos_threshold_m: float,
) -> str: ...
def sway_measures(
    ml_m: npt.NDArray[np.float64],
    ap_m: npt.NDArray[np.float64],
    fs_hz: float,
    cutoff_hz: float,
    window_s: Optional[Tuple[float, float]],
    segment_s: float,
    spectrum_max_hz: float,
) -> str: ...

class C3dParameters:
    """Every parameter of a C3D file (``read_c3d``'s "parameters"), converted on request."""

    def to_dict(self) -> Dict[str, Dict[str, List[Any]]]: ...

class Session:
    """A session manifest (docs/session.md): subject, lab axes, COM source, plates, filter, trials."""

    @staticmethod
    def load(path: _Path) -> "Session": ...
    @staticmethod
    def from_dict(manifest: Dict[str, Any], base_dir: _Path = ".") -> "Session": ...
    def to_toml(self) -> str: ...
    @property
    def path(self) -> Any: ...
    @property
    def mass_kg(self) -> float: ...
    @property
    def trials(self) -> List[Dict[str, Any]]: ...
    @property
    def conditions(self) -> List[str]: ...
    def process(self) -> List["ProcessedTrial"]: ...

class ProcessedTrial:
    """One processed trial: SI time series at the point rate and the valid span."""

    @property
    def arrays(self) -> Dict[str, npt.NDArray[Any]]: ...
    def to_pandas(self) -> Any: ...
    @property
    def file(self) -> Any: ...
    @property
    def motion(self) -> str: ...
    @property
    def condition(self) -> str: ...
    @property
    def output_stem(self) -> str: ...
    @property
    def rate_hz(self) -> float: ...
    @property
    def valid_start(self) -> int: ...
    @property
    def valid_end(self) -> int: ...
    @property
    def valid_start_s(self) -> float: ...
    @property
    def warnings(self) -> List[str]: ...
    def __len__(self) -> int: ...

class NativeResults:
    def to_json(self) -> str: ...
    def table(self) -> str: ...
    def not_identified(self) -> int: ...
    def write(self, folder: _Path) -> None: ...

class StableRegion:
    """The exact stable region of the saturated controller (paper eqs. 3-8)."""

    def __init__(
        self,
        omega: float,
        zmp_min: float,
        zmp_max: float,
        *,
        k1: Optional[float] = None,
        k2: Optional[float] = None,
        poles: Union[None, str, Sequence[complex]] = None,
        reference: float = 0.0,
        box: Optional[_Box] = None,
    ) -> None: ...
    def contains(self, x: Any, xd: Any) -> Any: ...
    def boundary(self, box: Optional[_Box] = None) -> Dict[str, List[npt.NDArray[np.float64]]]: ...
    def share(self, box: Optional[_Box] = None, rows: int = 2000) -> Dict[str, float]: ...
    def summary_json(self, box: Optional[_Box] = None, rows: int = 2000) -> str: ...
    def portrait(
        self,
        loci: Sequence[Tuple[str, str, Sequence[Sequence[float]]]] = ...,
        box: Optional[_Box] = None,
        title: Optional[str] = None,
        width: int = 900,
        height: int = 760,
        streamlines: bool = True,
        format: str = "svg",
    ) -> Union[str, bytes]: ...
    @property
    def omega(self) -> float: ...
    @property
    def zmp_min(self) -> float: ...
    @property
    def zmp_max(self) -> float: ...
    @property
    def k1(self) -> float: ...
    @property
    def k2(self) -> float: ...
    @property
    def reference(self) -> float: ...
    @property
    def poles(self) -> Tuple[Tuple[float, float], Tuple[float, float]]: ...
    @property
    def kind(self) -> str: ...
    @property
    def reason(self) -> Optional[str]: ...
    @property
    def box(self) -> _Box: ...
