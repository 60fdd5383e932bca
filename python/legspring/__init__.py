"""legspring: leg-spring analysis of human hopping recordings (Riese 2013, ch. 4).

The functions here call the Rust crates behind the ``legspring`` command; nothing of the
method is written in Python. Units are SI and in the names (``_s``, ``_n``, ``_m``, ``_hz``,
``_bw``, ``_linit``); missing samples are NaN. Settings are a dict with the CLI's
``section.key`` names, e.g. ``{"ingest.com": "force", "estimate.method": "pairwise"}``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Tuple, Union

import numpy as np
import pandas as pd

from . import _legspring
from ._legspring import InputError, LegspringError, NoStancesError, SettingError

__all__ = [
    "LegspringError",
    "InputError",
    "SettingError",
    "NoStancesError",
    "Trial",
    "Plate",
    "Stance",
    "Result",
    "inspect",
    "load_trial",
    "analyse",
    "profiles_frame",
    "run",
    "live",
    "stats",
    "Stats",
    "settings",
    "__version__",
]

__version__: str = _legspring.__version__

PathLike = Union[str, "os.PathLike[str]"]

#: Columns of the output tables that are labels, read as text (a condition "1.2" stays "1.2").
_LABELS = {"subject": str, "condition": str, "trial": str, "group": str}


def _settings(settings: Optional[Mapping[str, Any]], kwargs: Mapping[str, Any]) -> Dict[str, Any]:
    """One dict of ``section.key`` settings; keyword arguments may write ``section__key``."""
    merged: Dict[str, Any] = dict(settings or {})
    merged.update({k.replace("__", "."): v for k, v in kwargs.items()})
    return merged


def settings() -> pd.DataFrame:
    """Every setting legspring takes, one row each, indexed by ``key`` (``section.key``, the name
    in a settings dict): ``keyword`` (the same as a keyword argument, ``section__key``),
    ``default`` (None when unset by default), ``kind`` (number, integer, boolean, text, list,
    choice), ``choices``, ``unit``, ``min`` and ``max`` (the range the validation enforces,
    inclusive), ``optional`` and ``meaning``. The same list as ``legspring settings --explain``.
    """
    rows = json.loads(_legspring.explain_settings())
    df = pd.DataFrame(rows, columns=["key", "default", "kind", "choices", "unit", "min", "max", "optional", "meaning"])
    df.insert(1, "keyword", df["key"].str.replace(".", "__", regex=False))
    df["optional"] = df["optional"].astype(bool)
    return df.set_index("key")


def inspect(path: PathLike, settings: Optional[Mapping[str, Any]] = None, **kwargs: Any) -> Dict[str, Any]:
    """What a trial's files hold and their calibration: the content of ``legspring inspect --json``.

    Raises :class:`LegspringError` when the files cannot be read; a recording that cannot be
    calibrated is still described (``calibration`` is None, ``calibration_unavailable`` says why).
    """
    return json.loads(_legspring.inspect(os.fspath(path), _settings(settings, kwargs)))


@dataclass
class Trial:
    """A calibrated trial on the force time base (as ``legspring export`` writes it).

    Arrays have one row per force sample; vectors are (n, 3) in the Z-up lab frame.
    """

    #: Time from the first force sample, s.
    time_s: np.ndarray
    #: Ground-reaction force on the subject, zeroed, N (n, 3).
    force_n: np.ndarray
    #: Centre of pressure, m (n, 3); NaN below the force threshold.
    cop_m: np.ndarray
    #: Centre of mass, m (n, 3); None without kinematics.
    com_m: Optional[np.ndarray]
    #: Leg length |CoM − CoP|, m.
    leg_length_m: Optional[np.ndarray]
    #: Force along the leg F∥, N.
    leg_force_n: Optional[np.ndarray]
    #: Force across the leg F⊥, N.
    perpendicular_force_n: Optional[np.ndarray]
    #: Force sample rate, Hz.
    rate_hz: float
    #: Marker rate, Hz (markers are interpolated to the force rate).
    marker_rate_hz: Optional[float]
    #: Body weight, N, and where it came from (quiet_standing, manifest_mass, setting_mass, hop_cycles).
    body_weight_n: float
    body_weight_source: str
    #: Body mass BW/g, kg.
    body_mass_kg: float
    #: Standing CoM height l_init, m, and its source (quiet_standing, setting, touchdown).
    l_init_m: Optional[float]
    l_init_source: Optional[str]
    #: Where the CoM came from (markers, combined, force).
    com_source: Optional[str]
    #: g used, m/s².
    gravity_m_s2: float
    #: Quiet-standing window (start, end), s, if any.
    quiet_s: Optional[tuple]
    #: The files.
    force_path: str
    markers_path: Optional[str]
    #: 1-based plates summed.
    plates_used: List[int]
    #: What calibration noticed.
    warnings: List[str]
    _native: Any = field(repr=False, default=None)

    def _recording(self) -> Dict[str, Any]:
        if "_recording_cache" not in self.__dict__:
            self.__dict__["_recording_cache"] = self._native.recording()
        return self.__dict__["_recording_cache"]

    @property
    def markers(self) -> Dict[str, np.ndarray]:
        """Marker trajectories as read (before gap filling), m, Z-up lab frame: name → (m, 3) at
        ``marker_rate_hz``, NaN where missing; empty without markers."""
        m = self._recording().get("markers")
        if m is None:
            return {}
        return {name: np.asarray(p, dtype=float).reshape(-1, 3) for name, p in zip(m["names"], m["positions_m"])}

    @property
    def plates(self) -> List["Plate"]:
        """Each force plate as stored: force and moment in its own frame, CoP in the lab."""
        return [
            Plate(
                name=p["name"],
                kind=p["kind"],
                rate_hz=p["rate_hz"],
                corners_m=np.asarray(p["corners_m"], dtype=float),
                force_n=np.asarray(p["force_n"], dtype=float).reshape(-1, 3),
                moment_nm=np.asarray(p["moment_nm"], dtype=float).reshape(-1, 3),
                cop_m=np.asarray(p["cop_m"], dtype=float).reshape(-1, 3),
            )
            for p in self._recording()["plates"]
        ]

    @property
    def events(self) -> pd.DataFrame:
        """The recording's events (C3D): label, context, time_s; empty for other formats."""
        return pd.DataFrame(self._recording()["events"], columns=["label", "context", "time_s"])

    def to_pandas(self) -> pd.DataFrame:
        """The signals on the force time base, one row per sample, indexed by ``time_s``: the
        same columns as ``legspring export``'s combined ones (grf_*_n, cop_*_m, com_*_m,
        leg_length_m, leg_force_n, perpendicular_force_n)."""
        cols: Dict[str, np.ndarray] = {}
        for name, v, unit in (("grf", self.force_n, "n"), ("cop", self.cop_m, "m"), ("com", self.com_m, "m")):
            if v is not None:
                for k, axis in enumerate("xyz"):
                    cols[f"{name}_{axis}_{unit}"] = v[:, k]
        for name in ("leg_length_m", "leg_force_n", "perpendicular_force_n"):
            v = getattr(self, name)
            if v is not None:
                cols[name] = v
        return pd.DataFrame(cols, index=pd.Index(self.time_s, name="time_s"))

    def to_xarray(self):
        """The signals as an ``xarray.Dataset`` on the ``time_s`` coordinate, vectors with an
        ``axis`` dimension (x, y, z), units in each variable's ``units`` attribute, the
        calibration in the attributes (needs xarray installed)."""
        import xarray as xr

        axis = ["x", "y", "z"]
        data: Dict[str, Any] = {}
        for name, v, unit in (("force_n", self.force_n, "N"), ("cop_m", self.cop_m, "m"), ("com_m", self.com_m, "m")):
            if v is not None:
                data[name] = (("time_s", "axis"), v, {"units": unit})
        for name, unit in (("leg_length_m", "m"), ("leg_force_n", "N"), ("perpendicular_force_n", "N")):
            v = getattr(self, name)
            if v is not None:
                data[name] = (("time_s",), v, {"units": unit})
        attrs = {
            k: v
            for k, v in (
                ("rate_hz", self.rate_hz),
                ("body_weight_n", self.body_weight_n),
                ("body_weight_source", self.body_weight_source),
                ("body_mass_kg", self.body_mass_kg),
                ("l_init_m", self.l_init_m),
                ("com_source", self.com_source),
                ("force_path", self.force_path),
            )
            if v is not None
        }
        return xr.Dataset(data, coords={"time_s": self.time_s, "axis": axis}, attrs=attrs)

    @classmethod
    def from_arrays(
        cls,
        force_n: Any,
        rate_hz: float,
        cop_m: Any = None,
        free_moment_nm: Any = None,
        markers: Optional[Mapping[str, Any]] = None,
        marker_rate_hz: Optional[float] = None,
        mass_kg: Optional[float] = None,
        name: str = "arrays",
        settings: Optional[Mapping[str, Any]] = None,
        **kwargs: Any,
    ) -> "Trial":
        """A trial from arrays loaded elsewhere (ezc3d, pyomeca, kineticstoolkit), calibrated as
        a file's would be (plate zero, body weight, CoM, leg).

        ``force_n``: the ground-reaction force, N, (n, 3), or one (n, 3) per plate ((k, n, 3) or
        a list), at ``rate_hz``, in the lab frame (Z up; or Y up, found from the forces as for
        the files, ``ingest.vertical_axis``). ``cop_m``: the CoP per plate, m, the same shapes,
        NaN where undefined (needed for the leg, not for ``ingest.com="force"``).
        ``free_moment_nm``: the free moment at the CoP, N·m (default none). ``markers``: name →
        (m, 3) positions in m (NaN where missing) at ``marker_rate_hz``, from the same instant
        as the force; named as a marker set expects (``ingest.marker_set``). ``mass_kg`` is
        checked against the body weight as a manifest's mass is. ``name`` stands for the file
        name in messages. Every array is checked as a file's rows are: a NaN force is refused,
        naming the plate and sample.
        """

        def per_plate(a: Any, what: str) -> List[List[List[float]]]:
            if a is None:
                return []
            if isinstance(a, (list, tuple)) and len(a) and np.ndim(a[0]) == 2:
                arrays = [np.asarray(x, dtype=float) for x in a]
            else:
                x = np.asarray(a, dtype=float)
                arrays = [x] if x.ndim == 2 else list(x)
            for k, x in enumerate(arrays):
                if x.ndim != 2 or x.shape[1] != 3:
                    raise InputError(f"{name}: {what} of plate {k + 1}: expected an (n, 3) array, found shape {x.shape}")
            return [x.tolist() for x in arrays]

        forces = per_plate(force_n, "force_n")
        names: List[str] = []
        positions: List[List[List[float]]] = []
        if markers:
            if marker_rate_hz is None:
                raise SettingError(f"{name}: markers given without marker_rate_hz")
            for marker, p in markers.items():
                x = np.asarray(p, dtype=float)
                if x.ndim != 2 or x.shape[1] != 3:
                    raise InputError(f"{name}: marker {marker!r}: expected an (m, 3) array, found shape {x.shape}")
                names.append(str(marker))
                positions.append(x.tolist())
        native = _legspring.trial_from_arrays(
            name,
            float(rate_hz),
            forces,
            per_plate(cop_m, "cop_m"),
            per_plate(free_moment_nm, "free_moment_nm"),
            None if not markers else float(marker_rate_hz),
            names,
            positions,
            mass_kg,
            _settings(settings, kwargs),
        )
        return _trial(native)

    def __repr__(self) -> str:
        n = len(self.time_s)
        return (
            f"Trial({self.force_path!r}, {n} samples at {self.rate_hz:g} Hz ({n / self.rate_hz:.1f} s), "
            f"body weight {self.body_weight_n:.1f} N ({self.body_weight_source}), l_init "
            f"{'none' if self.l_init_m is None else f'{self.l_init_m:.3f} m'}, CoM {self.com_source}, "
            f"{len(self.warnings)} warnings)"
        )


def load_trial(path: PathLike, settings: Optional[Mapping[str, Any]] = None, **kwargs: Any) -> Trial:
    """Reads and calibrates one trial (QTM, C3D, Nexus CSV, TRC + MOT, TRC + .forces).

    Raises :class:`LegspringError` naming the file, the line or sample, what was expected and
    what was found.
    """
    return _trial(_legspring.load_trial(os.fspath(path), _settings(settings, kwargs)))


@dataclass
class Plate:
    """One force plate as stored in the files."""

    #: Name and model as exported.
    name: str
    kind: str
    #: Sample rate, Hz.
    rate_hz: float
    #: Corners in the lab frame, m (4, 3).
    corners_m: np.ndarray = field(repr=False)
    #: Force on the plate, N, plate frame (n, 3).
    force_n: np.ndarray = field(repr=False)
    #: Moment about the sensor origin, N·m, plate frame (n, 3).
    moment_nm: np.ndarray = field(repr=False)
    #: Centre of pressure in the lab, m (n, 3); NaN below ``ingest.cop_min_force_n``.
    cop_m: np.ndarray = field(repr=False)


def _trial(native: Any) -> Trial:
    """A :class:`Trial` of a native calibrated trial."""
    a = native.attributes()
    s = native.signals()

    def arr(name: str) -> Optional[np.ndarray]:
        return np.asarray(s[name], dtype=float) if name in s else None

    return Trial(
        time_s=arr("time_s"),
        force_n=arr("force_n"),
        cop_m=arr("cop_m"),
        com_m=arr("com_m"),
        leg_length_m=arr("leg_length_m"),
        leg_force_n=arr("leg_force_n"),
        perpendicular_force_n=arr("perpendicular_force_n"),
        rate_hz=a["rate_hz"],
        marker_rate_hz=a["marker_rate_hz"],
        body_weight_n=a["body_weight_n"],
        body_weight_source=a["body_weight_source"],
        body_mass_kg=a["body_mass_kg"],
        l_init_m=a["l_init_m"],
        l_init_source=a["l_init_source"],
        com_source=a["com_source"],
        gravity_m_s2=a["gravity_m_s2"],
        quiet_s=a["quiet_s"],
        force_path=str(a["force_path"]),
        markers_path=None if a["markers_path"] is None else str(a["markers_path"]),
        plates_used=list(a["plates_used"]),
        warnings=list(a["warnings"]),
        _native=native,
    )


@dataclass
class Stance:
    """One contact of a trial: timing, why it was rejected (if it was), metrics and profiles."""

    #: Contact number in the trial (0-based, all contacts).
    index: int
    touchdown_s: float
    takeoff_s: float
    contact_time_s: float
    flight_time_s: Optional[float]
    hop_period_s: Optional[float]
    jump_height_m: Optional[float]
    #: None for an accepted stance, else the reason (first_contact, marker_gap, …).
    rejected: Optional[str]
    #: Per-stance metrics (peak_force_bw, linear_stiffness_kn_per_m, …); empty if rejected.
    metrics: Dict[str, Any]
    #: 100-sample profiles over stance (leg_length_linit, force_bw, stiffness_dimless, …), NaN
    #: where a value is undefined; empty if rejected.
    profile: Dict[str, np.ndarray]


def analyse(trial: Union[Trial, PathLike], settings: Optional[Mapping[str, Any]] = None, **kwargs: Any) -> List[Stance]:
    """Stances, metrics and profiles of a trial (filter, stance detection, spring fit): a loaded
    :class:`Trial`, or a path, which is loaded with the same settings first.

    ``estimate.*`` settings default to those the trial was loaded with.
    """
    if not isinstance(trial, Trial):
        trial = load_trial(trial, settings, **kwargs)
    a = json.loads(_legspring.analyse(trial._native, _settings(settings, kwargs)))
    out = []
    for s in a["stances"]:
        prof = s.get("profile") or {}
        n = len(prof.get("leg_length_linit", []))
        # The per-sample profiles (the pair fits and their conditioning are per pair, not kept).
        profile = {
            k: np.asarray([np.nan if x is None else x for x in v], dtype=float)
            for k, v in prof.items()
            if isinstance(v, list) and len(v) == n and n and not isinstance(v[0], (dict, bool))
        }
        out.append(
            Stance(
                index=s["index"],
                touchdown_s=s["touchdown_s"],
                takeoff_s=s["takeoff_s"],
                contact_time_s=s["contact_time_s"],
                flight_time_s=s["flight_time_s"],
                hop_period_s=s["hop_period_s"],
                jump_height_m=s["jump_height_m"],
                rejected=s["rejected_reason"],
                metrics=s.get("metrics") or {},
                profile=profile,
            )
        )
    return out


def profiles_frame(stances: List[Stance]) -> pd.DataFrame:
    """The accepted stances' profiles as one tidy DataFrame: stance, sample (0–99), one column
    per profile quantity."""
    frames = []
    for s in stances:
        if s.rejected is None and s.profile:
            n = len(next(iter(s.profile.values())))
            frames.append(pd.DataFrame({"stance": s.index, "sample": np.arange(n), **s.profile}))
    if not frames:
        return pd.DataFrame(columns=["stance", "sample"])
    return pd.concat(frames, ignore_index=True)


class Result:
    """What ``run`` wrote: the tables as pandas DataFrames (read on first use), ``run.json`` as a
    dict, and the failed trials."""

    def __init__(self, out: Path, exit_code: int) -> None:
        #: The output folder.
        self.out = out
        #: 0 when every trial was analysed, 1 when some failed.
        self.exit_code = exit_code
        #: The content of run.json.
        self.run: Dict[str, Any] = json.loads((out / "run.json").read_text(encoding="utf-8"))
        #: Failed trials: dicts with trial, file and error.
        self.failures: List[Dict[str, str]] = list(self.run.get("failures", []))
        self._tables: Dict[str, pd.DataFrame] = {}

    def _table(self, name: str) -> pd.DataFrame:
        if name not in self._tables:
            path = self.out / f"{name}.csv"
            if path.exists():
                head = pd.read_csv(path, nrows=0).columns
                df = pd.read_csv(path, dtype={c: t for c, t in _LABELS.items() if c in head}, keep_default_na=True)
            else:
                # A table beyond report.csv.max_rows is Parquet only (pandas reads it with pyarrow).
                df = pd.read_parquet(self.out / f"{name}.parquet")
            # Labels are never NaN: a condition that is not split has the group "" (so
            # groupby(["condition", "group"]) keeps it); true/false columns with empty cells
            # (rejected stances) are pandas' nullable booleans, not objects.
            for c in _LABELS:
                if c in df.columns:
                    df[c] = df[c].fillna("").astype(str)
            for c in df.columns:
                if df[c].dtype == object and set(df[c].dropna().map(str).str.lower().unique()) <= {"true", "false"}:
                    df[c] = df[c].map(lambda v: pd.NA if pd.isna(v) else str(v).lower() == "true").astype("boolean")
            self._tables[name] = df
        return self._tables[name]

    @property
    def profiles(self) -> pd.DataFrame:
        """Per-stance profiles (profiles.csv)."""
        return self._table("profiles")

    @property
    def stances(self) -> pd.DataFrame:
        """One row per contact (stances.csv)."""
        return self._table("stances")

    @property
    def conditions(self) -> pd.DataFrame:
        """Per condition, group and sample means (conditions.csv)."""
        return self._table("conditions")

    @property
    def subjects(self) -> pd.DataFrame:
        """Per subject and condition (subjects.csv)."""
        return self._table("subjects")

    @property
    def summary(self) -> pd.DataFrame:
        """Per condition and group: mean, SD and n over subjects of each metric (summary.csv)."""
        return self._table("summary")

    def to_polars(self, name: str = "stances"):
        """A table as a polars DataFrame, read from its Parquet file (needs polars installed)."""
        import polars as pl

        return pl.read_parquet(self.out / f"{name}.parquet")

    def __repr__(self) -> str:
        c = self.run.get("counts", {})
        return f"Result(out={str(self.out)!r}, counts={c}, failures={len(self.failures)})"


def _in_notebook() -> bool:
    """Whether this is a Jupyter (IPython kernel) session."""
    try:
        from IPython import get_ipython  # type: ignore

        shell = get_ipython()
    except Exception:
        return False
    return shell is not None and shell.__class__.__name__ == "ZMQInteractiveShell"


def _progress(progress: Union[None, bool, Callable[[int, int, str], Any]]) -> Tuple[Optional[Callable[[int, int, str], Any]], Any]:
    """The callback for ``run(progress=…)`` and a bar to close after: a callable as given;
    ``True`` (or ``None`` in a notebook) a tqdm bar when tqdm is installed; else none."""
    if callable(progress):
        return progress, None
    if progress is False or (progress is None and not _in_notebook()):
        return None, None
    try:
        from tqdm.auto import tqdm  # type: ignore
    except ImportError:
        return None, None
    bar = tqdm(unit="trial", desc="legspring")

    def tick(done: int, total: int, line: str) -> None:
        bar.total = total
        bar.n = done
        bar.set_postfix_str(line.split("\n")[0][:60], refresh=False)
        bar.refresh()

    return tick, bar


def run(
    path: PathLike,
    out: PathLike,
    settings: Optional[Mapping[str, Any]] = None,
    jobs: Optional[int] = None,
    force: bool = False,
    progress: Union[None, bool, Callable[[int, int, str], Any]] = None,
    **kwargs: Any,
) -> Result:
    """Runs the cohort pipeline on a trial, a folder or a cohort with ``trials.csv`` into
    ``out``, as ``legspring run`` does (cached per trial; ``force`` ignores the cache).

    A trial that cannot be analysed is listed in ``Result.failures``; only a run that cannot
    start (no trials, bad settings, a locked output folder) raises :class:`LegspringError`.
    Settings are a dict of ``section.key`` names or keywords ``section__key=value``.

    The run logs to the ``logging`` logger ``"legspring"`` (a line per trial at INFO, failures
    and warnings at WARNING). ``progress`` is called as ``progress(done, total, line)`` after
    each trial; ``True`` shows a tqdm bar (the default in a notebook, when tqdm is installed),
    ``False`` nothing. Ctrl-C (``KeyboardInterrupt``) stops the run within a second: the trials
    already finished stay in ``out``'s cache, and a new run reuses them.
    """
    callback, bar = _progress(progress)
    try:
        code = _legspring.run(os.fspath(path), os.fspath(out), _settings(settings, kwargs), jobs, force, callback)
    finally:
        if bar is not None:
            bar.close()
    return Result(Path(out), code)


def live(
    qtm: Optional[str] = None,
    replay: Optional[PathLike] = None,
    speed: float = 1.0,
    fast: bool = False,
    out: Optional[PathLike] = "live",
    on_hop: Optional[Callable[[Dict[str, Any]], Any]] = None,
    settings: Optional[Mapping[str, Any]] = None,
    **kwargs: Any,
) -> Tuple[pd.DataFrame, Dict[str, Any]]:
    """Each hop's numbers while the subject hops, as ``legspring live`` gives them
    (docs/method.md §11): from QTM's real-time server (``qtm="HOST[:PORT]"``) or a trial file
    replayed through the same protocol (``replay=path``; ``speed`` times the recorded pace,
    ``fast`` as fast as it goes).

    ``on_hop(row)`` is called with each hop's row (a dict: ``touchdown_s``, ``takeoff_s``,
    ``contact_time_s``, ``k_mean_n_per_m``, …) as it comes; notes go to the ``"legspring"``
    logger. The stream is written to ``out`` as a QTM export (``None``: not written). Ctrl-C
    stops it (what was seen is written) and raises ``KeyboardInterrupt``. Settings as in
    :func:`run`, the ``[live]`` ones too (``live__lag_s=0.05``: the wait after a take-off).
    Returns the hops as a DataFrame and a summary dict (hops, frame counts, calibration,
    reconnections, the file written).
    """
    callback = None if on_hop is None else (lambda text: on_hop(json.loads(text)))
    text = _legspring.live(
        qtm,
        None if replay is None else os.fspath(replay),
        speed,
        fast,
        None if out is None else os.fspath(out),
        _settings(settings, kwargs),
        callback,
    )
    got = json.loads(text)
    return pd.DataFrame(got["hops"]), got["summary"]


@dataclass
class Stats:
    """Where in stance conditions differ (``legspring stats``; docs/method.md §10).

    Arrays run over the tested nodes, the first of which is input node ``first_node``.
    """

    #: ``ttest_paired``, ``anova1rm`` or ``regress``.
    test: str
    #: Conditions compared (paired: A, B for t of A − B).
    conditions: List[str]
    #: Subjects contributing.
    subjects: List[str]
    #: The statistic (t or F) at each node.
    z: np.ndarray
    #: The critical threshold (two-tailed for t).
    zstar: float
    #: Degrees of freedom (effect, error).
    df: tuple
    #: Residual smoothness, nodes.
    fwhm: float
    #: Whether any node exceeds z*.
    h0reject: bool
    #: One row per cluster: start_node, end_node (fractional input nodes), sign, extent_nodes,
    #: mass, p.
    clusters: pd.DataFrame
    #: Input node of z[0], and nodes per input curve.
    first_node: int
    input_nodes: int
    #: Relabellings used (None: random field theory).
    permutations: Optional[int]
    #: Subject × condition cells without a curve.
    missing: List[Dict[str, str]]
    #: Paired tests: mean_difference, cohen_d, band_lower, band_upper (arrays); else None.
    effect: Optional[Dict[str, np.ndarray]]
    #: After an ANOVA: the pairwise paired tests (Šidák level).
    post_hoc: List["Stats"]
    #: Every field as legspring wrote it.
    raw: Dict[str, Any] = field(repr=False, default_factory=dict)

    @property
    def pct_stance(self) -> np.ndarray:
        """Percent of the curve at each tested node."""
        return 100.0 * (self.first_node + np.arange(len(self.z))) / (self.input_nodes - 1)

    @classmethod
    def _from(cls, o: Dict[str, Any]) -> "Stats":
        clusters = pd.DataFrame(o["clusters"], columns=["start_node", "end_node", "sign", "extent_nodes", "mass", "p"])
        effect = o.get("effect")
        return cls(
            test=o["test"],
            conditions=o["conditions"],
            subjects=o["subjects"],
            z=np.asarray([np.nan if v is None else v for v in o["z"]], dtype=float),
            zstar=o["zstar"],
            df=tuple(o["df"]),
            fwhm=o["fwhm"],
            h0reject=o["h0reject"],
            clusters=clusters,
            first_node=o["first_node"],
            input_nodes=o["input_nodes"],
            permutations=o["permutations"],
            missing=o["missing"],
            effect=None if effect is None else {k: np.asarray(v, dtype=float) for k, v in effect.items()},
            post_hoc=[cls._from(p) for p in o["post_hoc"]],
            raw=o,
        )


def stats(
    input: PathLike,
    test: str,
    quantity: Optional[str] = None,
    conditions: Optional[List[str]] = None,
    alpha: float = 0.05,
    nonparametric: bool = False,
    permutations: Union[int, str] = 10000,
    seed: int = 0,
    smoothness: str = "model",
    jobs: Optional[int] = None,
) -> Stats:
    """Compares conditions on the subjects' mean curves, as ``legspring stats`` does.

    ``input`` is a run's output folder (its ``subject_curves.csv``; ``quantity`` defaults to
    ``stiffness_dimless``) or a CSV ``subject,condition,node,value``. ``test`` is
    ``ttest_paired`` (``conditions=[A, B]`` gives t of A − B), ``anova1rm`` (missing cells
    allowed) or ``regress``. ``nonparametric`` uses ``permutations`` relabellings (``"all"``
    for every one) drawn with ``seed``; else random field theory. ``smoothness="spm1d"``
    estimates an ANOVA's FWHM as spm1d 0.4.55 does (to reproduce its numbers).
    """
    every = nonparametric and permutations == "all"
    if nonparametric and not every and (not isinstance(permutations, int) or permutations < 1):
        raise LegspringError(f"permutations: expected a whole number ≥ 1 or 'all', found {permutations!r}")
    n = 0 if not nonparametric or every else int(permutations)
    text = _legspring.stats(os.fspath(input), test, quantity, conditions, alpha, n, every, seed, smoothness, jobs)
    return Stats._from(json.loads(text))
