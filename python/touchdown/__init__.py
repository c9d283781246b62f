"""touchdown in Python: rotor-drop severity (Vval) on active-magnetic-bearing machines.

The figures are those of the ``touchdown`` command line, computed by the same
Rust libraries in this process (docs/python.md):

* :func:`analyze` scores a drop log (a pandas DataFrame, a dict of numpy
  arrays, or a log file) and returns the object ``touchdown analyze --json``
  prints, as a dict;
* :func:`sliding_vval` is the severity engine's sliding Vval after every sample;
* :func:`read_log` reads the columns of a log file in any format the command
  line reads;
* :func:`simulate` simulates a drop on a rig and returns its log and the
  summary ``touchdown simulate --json`` prints.

For samples ``(x_i, y_i)`` in metres at rate ``fs`` and radial clearance ``r``
(docs/design.md section 2)::

    s_i        = |p_{i+1} - p_i|                  segment length, m
    Dval(k, n) = (1/r) * sum_{i=k}^{k+n-1} s_i    clearance radii travelled
    Vval(n)    = fs/n * max_j Dval(j*n, n)        tumbling windows, 1/s
    Vvala      = fs/M * (1/r) * sum_{i<M} s_i     whole event of M segments, 1/s

Bad input raises ``ValueError`` (a missing column, a NaN at a row, a bad
clearance; the message names what and where), a file that cannot be read
``OSError``, a simulation that fails ``RuntimeError``.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native

__all__ = ["analyze", "read_log", "simulate", "sliding_vval"]

# The command line's defaults, from the libraries: the regime window (s) and
# the turns that make a whirl (crates/severity, regime), the drop's duration
# after delevitation and the delevitation time (s, crates/sim).
DEFAULT_REGIME_WINDOW_S: float = _native.DEFAULT_REGIME_WINDOW_S
DEFAULT_WHIRL_TURNS: float = _native.DEFAULT_WHIRL_TURNS
DEFAULT_DROP_DURATION_S: float = _native.DEFAULT_DROP_DURATION_S
DEFAULT_DELEVITATION_S: float = _native.DEFAULT_DELEVITATION_S

PathLike = Union[str, "os.PathLike[str]"]


def _as_float64(values: Any, what: str) -> np.ndarray:
    """A 1-d contiguous float64 array of ``values``: the array itself when it
    already is one (no copy), else converted once."""
    try:
        a = np.ascontiguousarray(values, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{what}: not numbers ({e})") from None
    if a.ndim != 1:
        raise ValueError(f"{what}: must be one-dimensional, not of shape {a.shape}")
    return a


def _columns(data: Any, needed: Sequence[str]) -> Tuple[str, list, list]:
    """The name, column names and float64 arrays of a DataFrame or a mapping
    of arrays: every numeric column, and the ``needed`` ones whatever their
    type (converted, or a ValueError naming the column)."""
    if hasattr(data, "columns") and hasattr(data, "__getitem__") and hasattr(data, "dtypes"):
        name = "<DataFrame>"
        items = [(str(c), data[c]) for c in data.columns]

        def to_numpy(v: Any) -> Any:
            return v.to_numpy()

    elif isinstance(data, Mapping):
        name = "<dict>"
        items = [(str(k), v) for k, v in data.items()]

        def to_numpy(v: Any) -> Any:
            return v

    else:
        raise TypeError(
            "data: a pandas DataFrame, a dict of numpy arrays keyed by column name, "
            f"or a path to a log file, not {type(data).__name__}"
        )
    names, arrays = [], []
    for k, v in items:
        v = to_numpy(v)
        kind = np.asarray(v).dtype.kind if not isinstance(v, np.ndarray) else v.dtype.kind
        if k in needed or kind in "fiub":
            names.append(k)
            arrays.append(_as_float64(v, f"column {k!r}"))
    return name, names, arrays


def analyze(
    data: Any,
    *,
    bearings: Optional[Mapping[str, Tuple[str, str]]] = None,
    clearance: Union[float, Mapping[str, float], None] = None,
    rig: Optional[PathLike] = None,
    fs: Optional[float] = None,
    time_column: str = "t",
    length_unit: str = "m",
    start: Union[float, str, None] = None,
    duration: Optional[float] = None,
    window: int = 1000,
    window_s: Optional[float] = None,
    noise_sigma_m: Optional[float] = None,
    amb_column: Optional[str] = None,
    spin: str = "ccw",
    skip_bad_rows: bool = False,
    regime_window_s: float = DEFAULT_REGIME_WINDOW_S,
    whirl_turns: float = DEFAULT_WHIRL_TURNS,
    delimiter: str = ",",
    threads: int = 0,
) -> Dict[str, Any]:
    """Scores a drop log: the dict ``touchdown analyze --json`` prints.

    ``data`` is a pandas DataFrame, a dict of numpy arrays keyed by column
    name, or a path to a log file (CSV, .csv.gz, .csv.zst, TDMS, LVM, MAT,
    Parquet, Arrow IPC). Contiguous float64 columns are read in place, other
    numeric ones converted once. ``bearings`` maps a bearing name to its
    ``(x_column, y_column)`` (default: the column pairs ``<name>_x``,
    ``<name>_y``); ``clearance`` is the radial clearance in metres for every
    bearing or a dict per bearing, ``rig`` a rig file whose backup bearings
    give them. The other keywords are the flags of ``touchdown analyze``:
    ``fs`` (Hz, default inferred from ``time_column``), ``length_unit``
    (``"m"``, ``"mm"``, ``"um"`` for unsuffixed columns), ``start`` (s, or
    ``"delevitation"``), ``duration`` (s), ``window`` (segments) or
    ``window_s`` (s), ``noise_sigma_m``, ``amb_column``, ``spin`` (``"ccw"``
    or ``"cw"``), ``skip_bad_rows``, ``regime_window_s``, ``whirl_turns``,
    ``delimiter``, ``threads``.

    Per bearing, ``vval`` is ``fs/n * max_j Dval(j*n, n)`` (1/s), ``vvala``
    the whole event's, ``vval_sliding_max`` the largest sliding Vval, ``dval``
    every tumbling window's Dval in clearance radii (docs/design.md
    section 2). Raises ValueError (naming the column, row or setting) on bad
    input, OSError when a file cannot be read.
    """
    if isinstance(data, (str, os.PathLike)):
        name, names, arrays = os.fspath(data), [], None
    else:
        needed = [time_column, amb_column or "amb_on", "speed_rpm"]
        for x, y in (bearings or {}).values():
            needed += [x, y]
        name, names, arrays = _columns(data, needed)
    if isinstance(clearance, Mapping):
        clearance_all, clearance_per = None, [(str(k), float(v)) for k, v in clearance.items()]
    elif clearance is None:
        clearance_all, clearance_per = None, []
    else:
        clearance_all, clearance_per = float(clearance), []
    start_s, at_delevitation = None, False
    if isinstance(start, str):
        if start.strip().lower() != "delevitation":
            raise ValueError(f"start {start!r}: neither a time in seconds nor 'delevitation'")
        at_delevitation = True
    elif start is not None:
        start_s = float(start)
    text = _native.analyze(
        name,
        names,
        arrays,
        bearings=None
        if bearings is None
        else [(str(n), str(xy[0]), str(xy[1])) for n, xy in bearings.items()],
        clearance_all=clearance_all,
        clearance_per=clearance_per,
        rig=None if rig is None else os.fspath(rig),
        fs=None if fs is None else float(fs),
        time_column=None if time_column == "t" else time_column,
        length_unit=length_unit,
        start=start_s,
        start_at_delevitation=at_delevitation,
        amb_column=amb_column,
        duration=None if duration is None else float(duration),
        window=int(window),
        window_s=None if window_s is None else float(window_s),
        noise_sigma_m=None if noise_sigma_m is None else float(noise_sigma_m),
        spin=spin,
        skip_bad_rows=bool(skip_bad_rows),
        regime_window_s=float(regime_window_s),
        whirl_turns=float(whirl_turns),
        delimiter=delimiter,
        threads=int(threads),
    )
    return json.loads(text)


def sliding_vval(
    x: Any, y: Any, *, clearance: float, fs: float, window: int = 1000
) -> np.ndarray:
    """The severity engine's sliding Vval after every sample, 1/s.

    ``x``, ``y``: the rotor centre at one backup-bearing plane, m, sampled at
    ``fs`` Hz; ``clearance``: its radial clearance ``r``, m; ``window``: ``n``
    segments. Entry ``i`` is ``fs/(n r) * sum_{k=i-n}^{i-1} |p_{k+1} - p_k|``
    for ``i >= n`` and NaN before (docs/design.md section 2), summed exactly
    in fixed point as the live monitor does. Raises ValueError for a
    non-finite sample (naming its index), arrays of different lengths, or a
    clearance, rate or window out of range.
    """
    return _native.sliding_vval(
        _as_float64(x, "x"),
        _as_float64(y, "y"),
        clearance=float(clearance),
        fs=float(fs),
        window=int(window),
    )


def read_log(
    path: PathLike,
    *,
    columns: Optional[Sequence[str]] = None,
    delimiter: str = ",",
    skip_bad_rows: bool = False,
    threads: int = 0,
) -> Dict[str, np.ndarray]:
    """The columns of a log file as numpy float64 arrays, keyed by name.

    Every format ``touchdown analyze`` reads, by the file's name: CSV (a
    header row; ``delimiter``), .csv.gz, .csv.zst, .tdms (channels
    ``group/channel``), .lvm, .mat (v5/v7), .parquet, .arrow. ``columns``
    picks columns by name (default: every named one). A value that is not a
    finite number raises ValueError naming its row and column; with
    ``skip_bad_rows`` it (and a row that cannot be read) is NaN instead.
    """
    pairs = _native.read_log(
        os.fspath(path),
        columns=None if columns is None else [str(c) for c in columns],
        delimiter=delimiter,
        skip_bad_rows=bool(skip_bad_rows),
        threads=int(threads),
    )
    return dict(pairs)


def _set_arg(key: str, value: Any) -> str:
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, (int, float)):
        text = repr(value)
    else:
        text = str(value)
    return f"{key}={text}"


def simulate(
    rig: PathLike,
    *,
    speed_rpm: float,
    set: Union[Mapping[str, Any], Sequence[str], None] = None,
    duration: float = DEFAULT_DROP_DURATION_S,
    delevitation_s: float = DEFAULT_DELEVITATION_S,
    start: str = "equilibrium",
    angle_deg: Optional[float] = None,
    offset: float = 0.0,
    offset_angle_deg: Optional[float] = None,
    sensor_noise_m: float = 0.0,
    adc_resolution_m: Optional[float] = None,
    seed: int = 0,
    delevitation_jitter_s: float = 0.0,
    rtol: Optional[float] = None,
    displacement_atol_m: Optional[float] = None,
) -> Tuple[Dict[str, np.ndarray], Dict[str, Any]]:
    """Simulates a drop on the rig file ``rig``: ``(log, summary)``.

    ``log`` holds the drop log's columns as ``touchdown simulate --out``
    writes them (``t`` s, ``speed_rpm``, ``<bearing>_x``/``_y`` m as
    measured, per bearing ``_race_speed_rpm``, ``_normal_force_n``,
    ``_penetration_m``, and ``amb_on``) at full precision; ``summary`` is the
    dict ``simulate --json`` prints. ``set`` overrides rig values by key path
    (``{"backup_bearings[*].friction_coefficient": 0.1}`` or
    ``["KEY=VALUE", ...]``); the other keywords are ``simulate``'s flags
    (speeds in rpm, times in s, lengths in m, angles in degrees). Raises
    ValueError for a bad rig, override or option, OSError when the rig file
    cannot be read, RuntimeError when the integration fails.
    """
    if set is None:
        sets: list = []
    elif isinstance(set, Mapping):
        sets = [_set_arg(str(k), v) for k, v in set.items()]
    elif isinstance(set, str):
        sets = [set]
    else:
        sets = [str(s) for s in set]
    text, pairs = _native.simulate(
        os.fspath(rig),
        speed_rpm=float(speed_rpm),
        set=sets,
        duration=float(duration),
        delevitation_s=float(delevitation_s),
        start=start,
        angle_deg=None if angle_deg is None else float(angle_deg),
        offset=float(offset),
        offset_angle_deg=None if offset_angle_deg is None else float(offset_angle_deg),
        sensor_noise_m=float(sensor_noise_m),
        adc_resolution_m=None if adc_resolution_m is None else float(adc_resolution_m),
        seed=int(seed),
        delevitation_jitter_s=float(delevitation_jitter_s),
        rtol=None if rtol is None else float(rtol),
        displacement_atol_m=None if displacement_atol_m is None else float(displacement_atol_m),
    )
    return dict(pairs), json.loads(text)
