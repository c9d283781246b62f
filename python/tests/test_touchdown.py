"""The Python module `touchdown` against the command line (`$TOUCHDOWN_BIN`,
scripts/test): the same dicts, key by key, from a log file, a dict of
arrays and a DataFrame; the sliding Vval against numpy and the definition
(docs/design.md section 2); every log format; a short simulated drop; and
the messages of bad input.
"""

import json
import math
import os
import pathlib
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import touchdown

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = os.environ.get("TOUCHDOWN_BIN", str(ROOT / "target" / "debug" / "touchdown"))
LOG = ROOT / "configs" / "logs" / "synthetic-drop.csv"
RIG = ROOT / "configs" / "rigs" / "default.toml"


def cli(*args):
    out = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def without_rows(report):
    """The report less what names the input (the file name, its line numbers)."""
    r = dict(report)
    r.pop("file")
    r["event"] = {k: v for k, v in r["event"].items() if k not in ("first_line", "last_line")}
    return r


def assert_same(got, want, path="report"):
    """Key by key, in order, numbers bit for bit."""
    if isinstance(want, dict):
        assert isinstance(got, dict), path
        assert list(got) == list(want), path
        for k in want:
            assert_same(got[k], want[k], f"{path}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), path
        for i, (g, w) in enumerate(zip(got, want)):
            assert_same(g, w, f"{path}[{i}]")
    else:
        assert type(got) is type(want) and got == want, (path, got, want)


def test_analyze_of_the_shipped_log_is_the_cli_json():
    want = cli("analyze", LOG, "--rig", RIG, "--start", 1, "--json")
    got = touchdown.analyze(str(LOG), rig=RIG, start=1)
    assert_same(got, want)
    assert got["bearings"][0]["vval"] == pytest.approx(157.006, abs=1e-3)


def test_a_dict_of_arrays_and_a_dataframe_give_the_cli_figures():
    want = cli("analyze", LOG, "--rig", RIG, "--start", 1, "--duration", 0.5, "--json")
    cols = touchdown.read_log(LOG)
    assert all(a.dtype == np.float64 and a.flags.c_contiguous for a in cols.values())
    from_dict = touchdown.analyze(cols, rig=RIG, start=1, duration=0.5)
    assert from_dict["file"] == "<dict>"
    # Rows count from 1, the file's lines from its header line.
    assert from_dict["event"]["first_line"] + 1 == want["event"]["first_line"]
    assert_same(without_rows(from_dict), without_rows(want))
    frame = pd.DataFrame(cols)
    from_frame = touchdown.analyze(frame, rig=RIG, start=1, duration=0.5)
    assert from_frame["file"] == "<DataFrame>"
    assert_same(without_rows(from_frame), without_rows(from_dict))


def test_explicit_bearings_clearances_and_units():
    cols = touchdown.read_log(LOG)
    data = {
        "t": cols["t"],
        "speed_rpm": cols["speed_rpm"],
        "left_x": cols["bb_left_x_um"],
        "left_y": cols["bb_left_y_um"].astype(np.float32).astype(np.float64),
        "note": np.array(["x"] * len(cols["t"])),  # not numeric: left out
    }
    want = cli(
        "analyze", LOG, "--clearance", "bb_left=250e-6", "--clearance", "1", "--start", 1, "--json",
        "--bearing", "bb_left=bb_left_x_um,bb_left_y_um",
    )
    got = touchdown.analyze(
        {**data, "left_y": cols["bb_left_y_um"]},
        bearings={"bb_left": ("left_x", "left_y")},
        clearance={"bb_left": 250e-6},
        length_unit="um",
        start=1,
    )
    assert got["bearings"][0]["x_column"] == "left_x"
    for k in ("vval", "vvala", "vval_sliding_max", "dval", "regimes"):
        assert got["bearings"][0][k] == want["bearings"][0][k], k
    # A float32 column is converted once, to the numbers it holds.
    assert touchdown.analyze(data, bearings={"b": ("left_x", "left_y")}, clearance=250e-6,
                             length_unit="um", start=1)["bearings"][0]["vval"] > 100


def numpy_sliding_vval(x, y, r, fs, n):
    """The definition: after sample i >= n, fs/(n r) * sum of segments i-n..i-1."""
    s = np.hypot(np.diff(x), np.diff(y))
    c = np.concatenate([[0.0], np.cumsum(s)])
    out = np.full(len(x), np.nan)
    out[n:] = (c[n:] - c[:-n]) * fs / (n * r)
    return out


def test_sliding_vval_is_the_definition_and_its_max_is_the_analysis():
    cols = touchdown.read_log(LOG)
    start = int(np.searchsorted(cols["t"], 1.0))
    x = cols["bb_left_x_um"][start:] * 1e-6
    y = cols["bb_left_y_um"][start:] * 1e-6
    got = touchdown.sliding_vval(x, y, clearance=250e-6, fs=10_000.0, window=1000)
    want = numpy_sliding_vval(x, y, 250e-6, 10_000.0, 1000)
    assert got.shape == x.shape
    assert np.isnan(got[:1000]).all() and not np.isnan(got[1000:]).any()
    np.testing.assert_allclose(got[1000:], want[1000:], rtol=1e-9)
    report = touchdown.analyze(str(LOG), rig=RIG, start=1)
    assert np.nanmax(got) == report["bearings"][0]["vval_sliding_max"]
    # A circle of radius a at f turns per second: 2 pi a f / r (chords, within 5e-5).
    k = np.arange(3001)
    a, f = 200e-6, 50.0
    phi = 2 * np.pi * f * k / 10_000.0
    v = touchdown.sliding_vval(a * np.cos(phi), a * np.sin(phi), clearance=250e-6, fs=10_000.0)
    assert v[-1] == pytest.approx(2 * np.pi * a * f / 250e-6, rel=5e-5)


def test_read_log_of_every_format_gives_the_cli_figures(tmp_path):
    sys.path.insert(0, str(ROOT / "tests" / "python"))
    import test_formats as tf  # the reference writers of the formats

    cols = tf.columns()
    text = tf.csv_text(cols)
    files = {"csv": tmp_path / "log.csv"}
    files["csv"].write_text(text)
    import gzip

    import pyarrow as pa
    import pyarrow.parquet as pq
    import scipy.io

    files["csv.gz"] = tmp_path / "log.csv.gz"
    files["csv.gz"].write_bytes(gzip.compress(text.encode()))
    files["csv.zst"] = tmp_path / "log.csv.zst"
    files["csv.zst"].write_bytes(pa.compress(text.encode(), codec="zstd", asbytes=True))
    files["parquet"] = tmp_path / "log.parquet"
    pq.write_table(pa.table(cols), files["parquet"])
    files["arrow"] = tmp_path / "log.arrow"
    with pa.ipc.new_file(files["arrow"], pa.table(cols).schema) as w:
        w.write_table(pa.table(cols))
    files["mat"] = tmp_path / "log.mat"
    scipy.io.savemat(files["mat"], cols)
    files["lvm"] = tmp_path / "log.lvm"
    tf.write_lvm(files["lvm"], cols)
    files["tdms"] = tmp_path / "log.tdms"
    tf.write_tdms(files["tdms"], cols)
    for what, path in files.items():
        extra = []
        bearings = None
        if what == "tdms":
            extra = ["--bearing", "de=g/de_x,g/de_y", "--bearing", "nde=g/nde_x,g/nde_y"]
            bearings = {"de": ("g/de_x", "g/de_y"), "nde": ("g/nde_x", "g/nde_y")}
        want = tf.analyze(path, *extra)
        data = touchdown.read_log(path)
        # An LVM log's time is its X_Value column.
        t = "X_Value" if what == "lvm" else "t"
        got = touchdown.analyze(data, bearings=bearings, clearance=250e-6, start=0.25, window=500,
                                time_column=t)
        assert tf.figures(got) == tf.figures(want), what
        assert touchdown.analyze(path, bearings=bearings, clearance=250e-6, start=0.25,
                                 window=500)["bearings"] == want["bearings"], what
    some = touchdown.read_log(files["parquet"], columns=["t", "de_x"])
    assert list(some) == ["t", "de_x"]
    np.testing.assert_array_equal(some["de_x"], cols["de_x"])


def test_simulate_gives_the_cli_summary_and_log():
    args = dict(speed_rpm=5000, delevitation_s=0.2, duration=0.2)
    want = cli("simulate", "--rig", RIG, "--speed-rpm", 5000, "--delevitation-s", 0.2,
               "--duration", 0.2, "--json", "--no-progress")
    log, summary = touchdown.simulate(RIG, **args)
    assert summary.pop("wall_s") > 0
    want.pop("wall_s")
    assert_same(summary, want)
    assert list(log)[:6] == ["t", "speed_rpm", "bb_left_x", "bb_left_y", "bb_right_x", "bb_right_y"]
    assert log["amb_on"][0] == 1.0 and log["amb_on"][-1] == 0.0
    assert len(log["t"]) == len(log["bb_left_x"])
    # The log analysed from delevitation gives the summary's event.
    rep = touchdown.analyze(log, rig=RIG, start="delevitation")
    assert rep["event"]["samples"] == summary["event_samples"]
    # Overrides by key path, as --set.
    _, softer = touchdown.simulate(RIG, set={"backup_bearings[*].friction_coefficient": 0.05}, **args)
    assert softer["bearings"][0]["vval"] != summary["bearings"][0]["vval"]
    # The drop's tolerances, as --rtol and --displacement-atol-m.
    want = cli("simulate", "--rig", RIG, "--speed-rpm", 5000, "--delevitation-s", 0.2,
               "--duration", 0.2, "--rtol", 2.4e-3, "--displacement-atol-m", 2.4e-7,
               "--json", "--no-progress")
    _, looser = touchdown.simulate(RIG, rtol=2.4e-3, displacement_atol_m=2.4e-7, **args)
    looser.pop("wall_s")
    want.pop("wall_s")
    assert_same(looser, want)


def test_bad_input_says_what_and_where():
    cols = touchdown.read_log(LOG)
    x = cols["bb_left_x_um"].copy()
    x[2000] = np.nan
    with pytest.raises(ValueError, match=r"<dict>, row 2001: column 3 \(bb_left_x_um\): \"NaN\" is not a finite number"):
        touchdown.analyze({**cols, "bb_left_x_um": x}, rig=RIG)
    with pytest.raises(ValueError, match=r"no column|bearing"):
        touchdown.analyze(cols, bearings={"de": ("de_x", "de_y")}, clearance=1e-3)
    with pytest.raises(ValueError, match=r"clearance .*must be > 0 m"):
        touchdown.analyze(cols, clearance=-1.0)
    with pytest.raises(ValueError, match=r"no clearance for bearing"):
        touchdown.analyze(cols)
    with pytest.raises(ValueError, match=r"the columns must be of one length"):
        touchdown.analyze({"t": np.zeros(3), "a_x": np.zeros(2), "a_y": np.zeros(3)}, clearance=1.0)
    with pytest.raises(OSError, match=r"nope\.csv"):
        touchdown.read_log(ROOT / "nope.csv")
    with pytest.raises(ValueError, match=r"no column `nope`"):
        touchdown.read_log(LOG, columns=["nope"])
    with pytest.raises(ValueError, match=r"sample 3: x is NaN, not a finite number"):
        touchdown.sliding_vval([0, 0, 0, math.nan], [0, 0, 0, 0], clearance=1.0, fs=10.0, window=2)
    with pytest.raises(ValueError, match=r"x has 2 samples, y 3"):
        touchdown.sliding_vval([0, 0], [0, 0, 0], clearance=1.0, fs=10.0)
    with pytest.raises(ValueError, match=r"clearance"):
        touchdown.sliding_vval([0, 0], [0, 0], clearance=0.0, fs=10.0)
    with pytest.raises(ValueError, match=r"speed_rpmm"):
        touchdown.simulate(RIG, speed_rpm=5000, set={"speed_rpmm": 1}, duration=0.01)
    with pytest.raises(OSError, match=r"cannot read rig file"):
        touchdown.simulate(ROOT / "no-rig.toml", speed_rpm=5000)
    with pytest.raises(ValueError, match=r"displacement_atol_m must be > 0 m"):
        touchdown.simulate(RIG, speed_rpm=5000, duration=0.01, displacement_atol_m=0.0)
    with pytest.raises(TypeError, match=r"DataFrame"):
        touchdown.analyze(42, clearance=1.0)
