"""comzmp: identify how a person controls lateral standing balance, from motion-capture and
force-plate recordings, with the COM-ZMP model and a saturated piecewise-linear ZMP controller
(Kaneta, Murai, Sugihara).

Every function calls the same Rust library as the ``comzmp`` command line, so results equal its
outputs. Arrays are numpy arrays, time first, in SI units (m, s, N, N m, rad).

    >>> import comzmp
    >>> c = comzmp.read_c3d("trial.c3d")                  # points, analogs, plates, events
    >>> s = comzmp.Session.load("session/session.toml")
    >>> r = comzmp.identify(s, method="robust", bootstrap=200)
    >>> r.parameters("uncontrolled-height")["k1"]         # value, ci95, status
    >>> region = comzmp.StableRegion(2.27, -0.22, 0.21, k1=2.03, k2=0.67)
    >>> region.contains(x, xd)                            # vectorised
    >>> comzmp.portrait(region)                           # SVG, shown by notebooks

Errors are subclasses of :class:`comzmp.Error` (and of ``OSError`` or ``ValueError``).
numpy is imported on first use, not by ``import comzmp``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, Tuple, Union

from . import _native
from ._errors import DataError, Error, FileError, FormatError, SessionError, SettingError
from ._native import ProcessedTrial, Session, StableRegion

if TYPE_CHECKING:  # pragma: no cover
    import os

    import numpy as np

    PathLike = Union[str, "os.PathLike[str]"]
    Box = Tuple[Tuple[float, float], Tuple[float, float]]

__version__: str = _native.version()

__all__ = [
    "Analogs",
    "C3dFile",
    "Cop",
    "DataError",
    "Error",
    "Event",
    "FileError",
    "FormatError",
    "Plate",
    "Points",
    "Portrait",
    "ProcessedTrial",
    "Results",
    "Session",
    "SessionError",
    "SettingError",
    "Simulation",
    "StableRegion",
    "butter_filtfilt",
    "cop",
    "identify",
    "portrait",
    "read_c3d",
    "simulate",
    "sway",
    "sway_measures",
]


class _Record:
    """Attributes from a dict, with a short repr."""

    __slots__ = ()

    def __init__(self, d: Dict[str, Any]) -> None:
        for k in self.__slots__:
            object.__setattr__(self, k, d[k])

    def _summary(self) -> str:  # pragma: no cover - overridden
        return ""

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._summary()})"


class Points(_Record):
    """3D points of a C3D file (markers and model outputs), lab frame.

    Attributes:
        positions_m: ``(frames, points, 3)`` positions (m); NaN where a point is invalid.
        residuals_m: ``(frames, points)`` residuals (m), negative where invalid.
        labels, descriptions: ``POINT:LABELS`` and ``POINT:DESCRIPTIONS``.
        rate_hz: frame rate (Hz).
        source_unit: ``POINT:UNITS`` as written; to_m: its factor to m.
    """

    __slots__ = ("positions_m", "residuals_m", "labels", "descriptions", "rate_hz", "source_unit", "to_m")

    def index(self, label: str) -> int:
        """The index of a point by label (exact, then ignoring case, then a ``Subject:`` prefix)."""
        strip = lambda s: s.rsplit(":", 1)[-1].strip().lower()  # noqa: E731
        for test in (lambda l: l == label, lambda l: l.lower() == label.lower(), lambda l: strip(l) == strip(label)):
            for i, l in enumerate(self.labels):
                if test(l):
                    return i
        raise KeyError(f"no point {label!r}; the file has {len(self.labels)}: {', '.join(self.labels[:12])}")

    def __getitem__(self, label: str) -> "np.ndarray":
        """The ``(frames, 3)`` trajectory of a point (m)."""
        return self.positions_m[:, self.index(label), :]

    def _summary(self) -> str:
        return f"{self.positions_m.shape[0]} frames x {len(self.labels)} points at {self.rate_hz} Hz"


class Analogs(_Record):
    """Analog channels of a C3D file, scaled as ``(raw - OFFSET) * SCALE * GEN_SCALE`` and in SI
    units where the unit is known.

    Attributes:
        values: ``(samples, channels)``.
        labels, descriptions: ``ANALOG:LABELS``, ``ANALOG:DESCRIPTIONS``.
        units: the SI unit of each channel (the source unit when it is not known).
        source_units: ``ANALOG:UNITS`` as written; si_factors: from the file's values to SI.
        rate_hz: sample rate (Hz); samples_per_frame: analog samples per point frame.
    """

    __slots__ = ("values", "labels", "descriptions", "units", "source_units", "si_factors", "rate_hz", "samples_per_frame")

    def __getitem__(self, label: str) -> "np.ndarray":
        """One channel by label."""
        try:
            return self.values[:, self.labels.index(label)]
        except ValueError:
            raise KeyError(f"no analog channel {label!r}; the file has {', '.join(self.labels[:16])}") from None

    def _summary(self) -> str:
        return f"{self.values.shape[0]} samples x {len(self.labels)} channels at {self.rate_hz} Hz"


class Plate(_Record):
    """One force plate, at the analog rate, lab frame.

    Attributes:
        number: 1-based plate number; type: ``FORCE_PLATFORM:TYPE`` (1 to 4).
        force_n: ``(samples, 3)`` ground reaction on the subject (N), positive up when loaded.
        moment_n_m: ``(samples, 3)`` its moment about the surface centre (N m).
        cop_m: ``(samples, 3)`` centre of pressure (m); NaN where the vertical load is under ``min_fz_n``.
        free_moment_n_m: ``(samples,)`` free moment about the vertical (N m); NaN where unloaded.
        corners_m, centre_m, origin_m (as stored, plate frame), origin_used_m, lab_from_plate (3 x 3).
        vertical_axis: the lab axis along the plate's normal ("z" in most labs).
        reaction_sign: +1 when the file stores the reaction, -1 the action on the plate.
        baseline: what became of ``FORCE_PLATFORM:ZERO`` ("none", "subtracted", "skipped-loaded");
        baseline_window_fz_n: the load found in that window when skipped.
        channels: 0-based analog channels; notes: how the plate was interpreted.
    """

    __slots__ = (
        "number", "type", "channels", "corners_m", "centre_m", "origin_m", "origin_used_m", "lab_from_plate",
        "vertical_axis", "force_n", "moment_n_m", "cop_m", "free_moment_n_m", "reaction_sign", "baseline",
        "baseline_window_fz_n", "notes",
    )

    def _summary(self) -> str:
        return f"number={self.number}, type={self.type}, {self.force_n.shape[0]} samples, baseline {self.baseline}"


class Event(_Record):
    """One C3D event: label, context (Left, Right, General) and time (s)."""

    __slots__ = ("label", "context", "time_s")

    def _summary(self) -> str:
        return f"{self.label!r}, {self.context!r}, {self.time_s} s"


class C3dFile(_Record):
    """A C3D file read into memory, in SI units (see :func:`read_c3d`).

    Attributes:
        points: :class:`Points`; analogs: :class:`Analogs`; plates: list of :class:`Plate`;
        events: list of :class:`Event`; parameters: ``{group: {name: values}}``, every parameter of
        the file (numbers as a flat list in file order, first dimension fastest; text as a list
        of strings); processor: the number format; float_storage; first_frame; zero and min_fz_n:
        the plate settings used; warnings: what a user should know.
    """

    __slots__ = (
        "path", "processor", "float_storage", "first_frame", "points", "analogs", "plates", "zero", "min_fz_n",
        "events", "warnings", "_native_parameters", "_parameters",
    )

    def __init__(self, d: Dict[str, Any]) -> None:
        d = dict(d)
        d["points"] = Points(d["points"])
        d["analogs"] = Analogs(d["analogs"])
        d["plates"] = [Plate(p) for p in d["plates"]]
        d["events"] = [Event(e) for e in d["events"]]
        d["_native_parameters"] = d.pop("parameters")
        d["_parameters"] = None
        super().__init__(d)

    @property
    def parameters(self) -> Dict[str, Dict[str, Any]]:
        """Every parameter of the file, ``{group: {name: values}}`` (converted on first use)."""
        if self._parameters is None:
            object.__setattr__(self, "_parameters", self._native_parameters.to_dict())
        return self._parameters

    def _summary(self) -> str:
        return f"{self.path!r}, {self.points._summary()}, {len(self.analogs.labels)} analog channels, {len(self.plates)} plates, {len(self.events)} events"


def read_c3d(path: "PathLike", *, zero: str = "auto", min_fz_n: float = 20.0) -> C3dFile:
    """Read a C3D file (every processor format, integer or float, force plates of TYPE 1 to 4).

    Args:
        path: the file.
        zero: the ``FORCE_PLATFORM:ZERO`` baseline: "auto" (subtract it unless the subject stood
            on the plate then), "as-specified" (as the C3D specification says) or "never" (as ezc3d).
        min_fz_n: vertical load (N) below which a plate's COP is NaN.

    Returns:
        :class:`C3dFile` with points (m), analogs (SI), plates (lab frame), events and parameters.

    Raises:
        FileError: the file is missing or unreadable. FormatError: it is not a valid C3D file.
    """
    return C3dFile(_native.read_c3d(path, zero, float(min_fz_n)))


class Cop(_Record):
    """Per-plate force and COP and the net COP of some plates (what ``comzmp cop`` writes).

    Attributes:
        time_s: ``(samples,)`` from the first analog sample; rate_hz: the analog rate.
        plates: the plate numbers, in the order of the arrays.
        force_n: ``(samples, plates, 3)`` ground reaction per plate (N, lab axes).
        cop_m: ``(samples, plates, 3)`` COP per plate (m, lab frame; NaN where unloaded).
        net_cop_m: ``(samples, 3)`` net COP of the plates (m; NaN where none is loaded): the ZMP.
        vertical_axis: the lab axis along the plates' normal; horizontal_axes: the two across it.
        notes, warnings: as the command line prints them.
    """

    __slots__ = ("time_s", "rate_hz", "plates", "force_n", "cop_m", "net_cop_m", "vertical_axis", "horizontal_axes", "notes", "warnings")

    def columns(self) -> Dict[str, "np.ndarray"]:
        """The columns of ``comzmp cop -o FILE.csv``, by their names there."""
        index = {"x": 0, "y": 1, "z": 2}
        a, b = self.horizontal_axes
        out = {"time_s": self.time_s}
        for j, k in enumerate(self.plates):
            for i, axis in enumerate("xyz"):
                out[f"p{k}_f{axis}_n"] = self.force_n[:, j, i]
            out[f"p{k}_cop_{a}_m"] = self.cop_m[:, j, index[a]]
            out[f"p{k}_cop_{b}_m"] = self.cop_m[:, j, index[b]]
        out[f"net_cop_{a}_m"] = self.net_cop_m[:, index[a]]
        out[f"net_cop_{b}_m"] = self.net_cop_m[:, index[b]]
        return out

    def to_pandas(self) -> Any:
        """The columns as a pandas DataFrame (needs pandas)."""
        return _pandas().DataFrame(self.columns())

    def _summary(self) -> str:
        return f"plates {self.plates}, {self.time_s.shape[0]} samples at {self.rate_hz} Hz"


def cop(path: "PathLike", plates: Optional[Sequence[int]] = None, min_fz_n: float = 20.0, zero: str = "auto") -> Cop:
    """The net COP (the ZMP) of some force plates of a C3D file, with each plate's force and COP.

    Args:
        path: the C3D file.
        plates: 1-based plate numbers (default: all).
        min_fz_n: vertical load (N) below which a plate's COP is NaN and left out of the net COP.
        zero: the ``FORCE_PLATFORM:ZERO`` baseline ("auto", "as-specified" or "never").

    Raises:
        FileError, FormatError; DataError when the plates do not lie in one plane.
    """
    return Cop(_native.cop(path, None if plates is None else [int(k) for k in plates], float(min_fz_n), zero))


class Results:
    """The identification of every condition of a session (see :func:`identify`).

    ``to_dict()`` is results.json (what ``comzmp identify --json`` prints); ``table()`` the text
    tables; in a notebook the results show as a table of parameters with their 95 % intervals and
    status. A parameter whose status is not "identified" carries its reason: read it before
    using the value.
    """

    def __init__(self, native: "_native.NativeResults") -> None:
        self._native = native
        self._dict: Optional[Dict[str, Any]] = None

    def to_dict(self) -> Dict[str, Any]:
        """results.json as a dict (a new copy each call)."""
        import json

        return json.loads(self._native.to_json())

    def to_json(self) -> str:
        """results.json as text."""
        return self._native.to_json()

    def table(self) -> str:
        """The tables of ``comzmp identify``."""
        return self._native.table()

    def write(self, folder: "PathLike") -> None:
        """Write results.json, table.txt and switches.csv into ``folder`` (created)."""
        self._native.write(folder)

    def _data(self) -> Dict[str, Any]:
        if self._dict is None:
            self._dict = self.to_dict()
        return self._dict

    @property
    def conditions(self) -> List[str]:
        """The condition labels."""
        return list(self._data()["conditions"])

    def condition(self, label: str) -> Dict[str, Any]:
        """One condition's results (its part of results.json)."""
        try:
            return self._data()["conditions"][label]
        except KeyError:
            raise KeyError(f"no condition {label!r}; the session has {self.conditions}") from None

    def parameters(self, condition: Optional[str] = None) -> Dict[str, Dict[str, Any]]:
        """The parameters of a condition (default: the only one): ``{name: {value, ci95, status,
        reason}}`` for omega, zmp_min_m, zmp_max_m, k1, k2, reference_m and delay_s."""
        if condition is None:
            if len(self.conditions) != 1:
                raise ValueError(f"the session has {len(self.conditions)} conditions: name one of {self.conditions}")
            condition = self.conditions[0]
        c = self.condition(condition)
        return {k: c[k] for k in _PARAMETERS if k in c}

    @property
    def not_identified(self) -> int:
        """How many parameters are not ``identified``."""
        return self._native.not_identified()

    def __str__(self) -> str:
        return self.table()

    def __repr__(self) -> str:
        return f"Results(conditions={self.conditions}, not_identified={self.not_identified})"

    def _repr_html_(self) -> str:
        from html import escape

        d = self._data()
        rows = []
        for label, c in d["conditions"].items():
            rows.append(
                f"<tr><th colspan='5' style='text-align:left'>{escape(label)}: method {escape(str(c.get('method')))}, "
                f"omega {escape(str(c.get('omega_mode')))}, {c.get('n_trials')} trials, {c.get('n_samples')} samples</th></tr>"
            )
            for name in _PARAMETERS:
                p = c.get(name)
                if not isinstance(p, dict):
                    continue
                ci = p.get("ci95")
                ci_text = "-" if ci is None else f"[{ci[0]:.4g}, {ci[1]:.4g}]"
                status = p.get("status", "")
                colour = "" if status == "identified" else " style='color:#a40'"
                rows.append(
                    f"<tr><td>{escape(_LABELS[name])}</td><td>{p['value']:.4g}</td><td>{ci_text}</td>"
                    f"<td{colour}>{escape(status)}</td><td>{escape(p.get('reason') or '')}</td></tr>"
                )
            for w in c.get("warnings", []):
                rows.append(f"<tr><td colspan='5' style='color:#a40'>warning {escape(w['code'])}: {escape(w['message'])}</td></tr>")
        head = "<tr><th>parameter</th><th>value</th><th>95 % interval</th><th>status</th><th>reason</th></tr>"
        return f"<table>{head}{''.join(rows)}</table><p>{d['bootstrap']} bootstrap replicates, seed {d['seed']}</p>"


_PARAMETERS = ("omega", "zmp_min_m", "zmp_max_m", "k1", "k2", "reference_m", "delay_s")
_LABELS = {
    "omega": "omega (1/s)",
    "zmp_min_m": "x_Zmin (m)",
    "zmp_max_m": "x_Zmax (m)",
    "k1": "k1",
    "k2": "k2 (s)",
    "reference_m": "reference (m)",
    "delay_s": "delay (s)",
}


def identify(
    session: Union[Session, "PathLike"],
    *,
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
) -> Results:
    """Process a session and identify the controller of each condition, with bootstrap
    intervals, diagnostics and warnings: ``comzmp identify`` with the same defaults.

    Args:
        session: a :class:`Session` or the path of a session manifest.
        method: "structured" (default), "paper" (the paper's least squares per mode), "robust"
            (per-trial references and a feedback delay), "kmeans" or "em".
        omega: "auto" (the plates' physical omega where the session has it), "fit", "physical"
            or "varying".
        bootstrap: replicates for the 95 % intervals (0: none); seed: their random seed.
        loto: compute the leave-one-trial-out prediction error.
        max_delay_s: largest delay the robust method scans (s).
        switch_guard_s: samples this close to a mode switch are not fitted (s).
        start_guard_s, jump_guard_s, end_guard_s: guards after a valid start, after a ZMP jump
            and before a trial's end (s); None: the method's defaults.

    Raises:
        SessionError, FileError, FormatError, DataError, SettingError.
    """
    return Results(
        _native.identify(
            session, method, omega, int(bootstrap), int(seed), bool(loto), float(max_delay_s), float(switch_guard_s),
            start_guard_s, jump_guard_s, end_guard_s,
        )
    )


class Portrait:
    """A phase portrait (SVG); notebooks show it. ``save(path)`` writes .svg or .png."""

    def __init__(self, svg: str, render: Any) -> None:
        self.svg = svg
        self._render = render

    def _repr_svg_(self) -> str:
        return self.svg

    def save(self, path: "PathLike") -> None:
        """Write the portrait as SVG or PNG (by the extension), atomically."""
        import os
        import tempfile

        path = os.fspath(path)
        ext = os.path.splitext(path)[1].lower()
        if ext == ".svg":
            data = self.svg.encode()
        elif ext == ".png":
            data = self._render("png")
        else:
            raise SettingError(f"{path}: the portrait's file must end in .svg or .png")
        folder = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".comzmp-", suffix=ext)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    def __repr__(self) -> str:
        return f"Portrait({len(self.svg)} bytes of SVG)"


def _loci_list(loci: Any) -> List[Tuple[str, str, List[List[float]]]]:
    """Loci as (label, trial, points): an (n, 2) array, a list of them, or {label: array or list}."""
    if loci is None:
        return []
    import numpy as np

    def one(label: str, trial: str, a: Any) -> Tuple[str, str, List[List[float]]]:
        a = np.asarray(a, dtype=float)
        if a.ndim != 2 or a.shape[1] != 2:
            raise SettingError(f"loci: {label or 'a locus'} must be an (n, 2) array of (x, xd), not shape {a.shape}")
        return (label, trial, a.tolist())

    def many(label: str, v: Any) -> List[Tuple[str, str, List[List[float]]]]:
        if isinstance(v, np.ndarray) and v.ndim == 2:
            return [one(label, f"{label}0", v)]
        return [one(label, f"{label}{i}", a) for i, a in enumerate(v)]

    if isinstance(loci, dict):
        return [x for label, v in loci.items() for x in many(str(label), v)]
    return many("", loci)


def portrait(
    region: StableRegion,
    loci: Any = None,
    *,
    box: Optional["Box"] = None,
    title: Optional[str] = None,
    width: int = 900,
    height: int = 760,
    streamlines: bool = True,
) -> Portrait:
    """The phase portrait of a region (``comzmp portrait``): the stable region, switching lines,
    manifolds, streamlines and optional measured loci.

    Args:
        region: a :class:`StableRegion`.
        loci: an ``(n, 2)`` array of ``(x, xd)``, a list of them, or ``{label: array or list}``
            (one colour per label).
        box: ``((x_min, x_max), (xd_min, xd_max))`` (default: the region's box).
        title, width, height (pixels), streamlines.
    """
    args = (_loci_list(loci), box, title, int(width), int(height), bool(streamlines))
    return Portrait(region.portrait(*args, "svg"), lambda fmt: region.portrait(*args, fmt))


class Simulation:
    """A simulated session written to disk (see :func:`simulate`).

    Attributes:
        path: the folder; session: its :class:`Session`; truth: truth.json as a dict (the
        parameters and effects simulated); trials: how many trial files were written.
    """

    def __init__(self, path: str, session: Session, truth: Dict[str, Any], trials: int) -> None:
        self.path = path
        self.session = session
        self.truth = truth
        self.trials = trials

    def __repr__(self) -> str:
        return f"Simulation({self.path!r}, {self.trials} trials)"


def simulate(
    out: "PathLike",
    protocol: str = "paper",
    *,
    seed: int = 1,
    trials_per_type: int = 16,
    conditions: str = "both",
    effects: Sequence[str] = (),
    params: Union[None, str, Dict[str, Any]] = None,
    force: bool = False,
) -> Simulation:
    """Simulate a session (``comzmp simulate``) into the folder ``out``: C3D trials with force
    plates, session.toml and truth.json.

    Args:
        out: the folder (new, empty, or an earlier simulation's unless ``force``).
        protocol: "paper" (motion types a, c, d, e), "push", "full" or "quiet".
        seed: the same seed gives the same files.
        trials_per_type: per motion type and condition.
        conditions: "both", "controlled" or "uncontrolled" (COM height).
        effects: any of "p1" (torque about the COM), "p2" (height varying with x), "p3"
            (per-trial references), "p4" (delay and ZMP lag).
        params: the parameter file (TOML text, or a dict of its sections: uncontrolled,
            controlled, effects, sensors, plates).
    """
    import json
    import os

    trials, truth = _native.simulate(out, protocol, int(seed), int(trials_per_type), conditions, list(effects), params, bool(force))
    path = os.fspath(out)
    return Simulation(path, Session.load(os.path.join(path, "session.toml")), json.loads(truth), trials)


def butter_filtfilt(
    x: Any,
    fs_hz: float,
    cutoff_hz: float,
    order: int = 2,
    padding: Optional[float] = None,
    axis: int = 0,
) -> "np.ndarray":
    """Zero-phase Butterworth low-pass: scipy's ``filtfilt(*butter(order, cutoff_hz, fs=fs_hz), x,
    axis=axis)`` (odd padding of ``3 * (order + 1)`` samples), or odd padding of ``padding``
    seconds. The paper filters at 2 Hz, order 2. Along ``axis`` (default 0: time first).

    Raises:
        SettingError: an order outside 1 to 4, a cutoff at or above Nyquist, a signal shorter
        than the padding.
    """
    import numpy as np

    return _native.butter_filtfilt(np.asarray(x, dtype=np.float64), float(fs_hz), float(cutoff_hz), int(order), padding, int(axis))


def sway(
    path: "PathLike",
    ml: Optional[str] = None,
    ap: Optional[str] = None,
    ml_axis: Optional[str] = None,
    ap_axis: Optional[str] = None,
    units: Optional[Dict[str, str]] = None,
    plates: Sequence[int] = (),
    min_fz_n: float = 20.0,
    cutoff_hz: float = 10.0,
    window_s: Optional[Tuple[float, float]] = None,
    segment_s: float = 20.0,
    spectrum_max_hz: float = 5.0,
    com_height_m: Optional[float] = None,
    height_m: Optional[float] = None,
    support_ml: Optional[Tuple[float, float]] = None,
    support_ap: Optional[Tuple[float, float]] = None,
    mos_threshold_m: float = 0.0,
) -> Dict[str, Any]:
    """The sway report of a recording, as ``comzmp sway --json`` prints it (docs/sway.md): the COP's
    measures under "measures", the COM by force integration under "com" and the margins of
    stability under "margin_of_stability" (each with "status" and, where not estimated, "reason"),
    the settings and the trajectory's "source".

    Which axis is medio-lateral is never assumed: name a text file's COP columns (``ml``, ``ap``,
    with ``units`` such as ``{"CoPx": "mm"}`` where its header gives none), or a C3D file's lab
    axes (``ml_axis``, ``ap_axis``: "x", "y" or "z"); the BDS and PDS layouts are known.

    Raises:
        FileError: the file cannot be read. FormatError: it is not a readable recording.
        SettingError: axes not named, or an option out of range. DataError: too few samples, or
        undefined samples in the window.
    """
    import json
    import os

    text = _native.sway(
        os.fspath(path), ml, ap, ml_axis, ap_axis, list((units or {}).items()), [int(p) for p in plates],
        float(min_fz_n), float(cutoff_hz), None if window_s is None else (float(window_s[0]), float(window_s[1])),
        float(segment_s), float(spectrum_max_hz), com_height_m, height_m,
        None if support_ml is None else (float(support_ml[0]), float(support_ml[1])),
        None if support_ap is None else (float(support_ap[0]), float(support_ap[1])),
        float(mos_threshold_m),
    )
    return json.loads(text)


def sway_measures(
    ml_m: Any,
    ap_m: Any,
    fs_hz: float,
    cutoff_hz: float = 10.0,
    window_s: Optional[Tuple[float, float]] = None,
    segment_s: float = 20.0,
    spectrum_max_hz: float = 5.0,
) -> Dict[str, Any]:
    """The sway measures of a trajectory given as arrays (m, medio-lateral and antero-posterior,
    sampled at ``fs_hz``): the keys of ``sway(...)["measures"]`` (SI, the unit in each key).

    Raises:
        SettingError: an option out of range. DataError: too few samples, axes of different
        lengths, or undefined samples in the window.
    """
    import json

    import numpy as np

    return json.loads(
        _native.sway_measures(
            np.ascontiguousarray(ml_m, dtype=np.float64), np.ascontiguousarray(ap_m, dtype=np.float64), float(fs_hz),
            float(cutoff_hz), None if window_s is None else (float(window_s[0]), float(window_s[1])),
            float(segment_s), float(spectrum_max_hz),
        )
    )


def _pandas() -> Any:
    try:
        import pandas
    except ImportError:
        raise ImportError("this needs pandas (not a dependency of comzmp): pip install pandas") from None
    return pandas
