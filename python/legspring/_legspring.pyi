"""Type stubs of the native module (crates/python): the functions legspring/__init__.py wraps."""

from os import PathLike
from typing import Any, Callable, Dict, Mapping, Optional, Union

_Path = Union[str, PathLike[str]]

__version__: str

class LegspringError(ValueError):
    """An input legspring cannot use, or a run that could not start; the message names the file,
    the place, what was expected and what was found."""

class InputError(LegspringError):
    """A file legspring cannot read or use."""

class SettingError(LegspringError):
    """A setting or argument out of range or unknown."""

class NoStancesError(LegspringError):
    """A recording with no usable hop stance."""

class NativeTrial:
    """A calibrated trial held on the Rust side."""

    def attributes(self) -> Dict[str, Any]:
        """Scalars and labels of the calibration."""
    def signals(self) -> Dict[str, list]:
        """Signals on the force time base as lists (NaN where missing)."""
    def recording(self) -> Dict[str, Any]:
        """What the files held: markers, plates as stored, events."""

def inspect(path: _Path, settings: Optional[Mapping[str, Any]] = None) -> str:
    """`legspring inspect --json` of a trial, as JSON text."""

def load_trial(path: _Path, settings: Optional[Mapping[str, Any]] = None) -> NativeTrial:
    """Reads and calibrates one trial."""

def analyse(trial: NativeTrial, settings: Optional[Mapping[str, Any]] = None) -> str:
    """The trial's analysis as JSON text."""

def run(
    path: _Path,
    out: _Path,
    settings: Optional[Mapping[str, Any]] = None,
    jobs: Optional[int] = None,
    force: bool = False,
    progress: Optional[Callable[[int, int, str], Any]] = None,
) -> int:
    """Runs the cohort pipeline, logging to the `legspring` logger and calling progress after
    each trial; returns the exit code (1 when some trials failed). Ctrl-C raises
    KeyboardInterrupt within a second."""

def live(
    qtm: Optional[str],
    replay: Optional[_Path],
    speed: float = 1.0,
    fast: bool = False,
    out: Optional[_Path] = None,
    settings: Optional[Mapping[str, Any]] = None,
    on_hop: Optional[Callable[[str], Any]] = None,
) -> str:
    """Streams from QTM or replays a trial through the protocol; calls on_hop with each hop's
    row as JSON text; returns {"hops": [...], "summary": {...}} as JSON text."""

def stats(
    input: _Path,
    test: str,
    quantity: Optional[str] = None,
    conditions: Optional[list] = None,
    alpha: float = 0.05,
    permutations: int = 0,
    all_permutations: bool = False,
    seed: int = 0,
    smoothness: str = "model",
    jobs: Optional[int] = None,
) -> str:
    """`legspring stats --json` as JSON text."""

def explain_settings() -> str:
    """Every setting with its default, kind, choices, unit, range and meaning, as JSON text."""

def trial_from_arrays(
    name: str,
    rate_hz: float,
    forces: list,
    cops: list,
    torques: list,
    marker_rate_hz: Optional[float] = None,
    marker_names: list = ...,
    markers: list = ...,
    mass_kg: Optional[float] = None,
    settings: Optional[Mapping[str, Any]] = None,
) -> NativeTrial:
    """Makes and calibrates a trial from per-plate arrays and markers (lab frame)."""
