"""The compiled part of ``touchdown`` (Rust, PyO3): the libraries' analysis,
sliding Vval, log reading and drop simulation. Call it through the functions
of ``touchdown``, which take DataFrames, dicts and paths and return dicts."""

from typing import List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

DEFAULT_REGIME_WINDOW_S: float
"""Window of the whirl-regime classification, s (its time resolution)."""
DEFAULT_WHIRL_TURNS: float
"""Full turns round the clearance in one direction, in contact, that make a whirl."""
DEFAULT_DROP_DURATION_S: float
"""Drop duration after delevitation, s."""
DEFAULT_DELEVITATION_S: float
"""Delevitation time (AMBs and drive off), s."""

def analyze(
    name: str,
    names: Sequence[str],
    arrays: Optional[Sequence[npt.NDArray[np.float64]]],
    *,
    bearings: Optional[Sequence[Tuple[str, str, str]]],
    clearance_all: Optional[float],
    clearance_per: Sequence[Tuple[str, float]],
    rig: Optional[str],
    fs: Optional[float],
    time_column: Optional[str],
    length_unit: str,
    start: Optional[float],
    start_at_delevitation: bool,
    amb_column: Optional[str],
    duration: Optional[float],
    window: int,
    window_s: Optional[float],
    noise_sigma_m: Optional[float],
    spin: str,
    skip_bad_rows: bool,
    regime_window_s: float,
    whirl_turns: float,
    delimiter: str,
    threads: int,
) -> str:
    """Analyses the contiguous float64 columns ``arrays`` named ``names`` (a
    log called ``name`` in the report), or the log file at ``name`` when
    ``arrays`` is None, with the options of ``touchdown analyze``; returns the
    ``--json`` object as JSON text. Releases the GIL while it runs."""

def sliding_vval(
    x: npt.NDArray[np.float64],
    y: npt.NDArray[np.float64],
    *,
    clearance: float,
    fs: float,
    window: int,
) -> npt.NDArray[np.float64]:
    """The sliding Vval after every sample, ``fs/(n r) * sum of the last n
    segment lengths``, 1/s; NaN until the window spans ``n`` segments."""

def read_log(
    path: str,
    *,
    columns: Optional[Sequence[str]],
    delimiter: str,
    skip_bad_rows: bool,
    threads: int,
) -> List[Tuple[str, npt.NDArray[np.float64]]]:
    """The columns of the log at ``path`` (every format the command line
    reads), as (name, float64 array) pairs."""

def simulate(
    rig: str,
    *,
    speed_rpm: float,
    set: Sequence[str],
    duration: float,
    delevitation_s: float,
    start: str,
    angle_deg: Optional[float],
    offset: float,
    offset_angle_deg: Optional[float],
    sensor_noise_m: float,
    adc_resolution_m: Optional[float],
    seed: int,
    delevitation_jitter_s: float,
    rtol: Optional[float],
    displacement_atol_m: Optional[float],
) -> Tuple[str, List[Tuple[str, npt.NDArray[np.float64]]]]:
    """Simulates one drop on the rig file ``rig`` with ``KEY=VALUE``
    overrides; returns the ``simulate --json`` summary as JSON text and the
    drop log's columns."""
