"""One drop log written in every format the analysts' tools write, with the
reference writers (nptdms, scipy.io, pyarrow) where they exist: `touchdown
analyze --json` gives the same figures, bit for bit, for all of them. And a
log simulated straight to Parquet carries its units and reads back to the
figures of the same drop written as CSV.
"""

import gzip
import json
import os
import pathlib
import subprocess

import numpy as np
import pyarrow as pa
import pyarrow.feather
import pyarrow.ipc
import pyarrow.parquet as pq
import scipy.io
from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = os.environ.get("TOUCHDOWN_BIN", str(ROOT / "target" / "debug" / "touchdown"))
FS = 10_000.0
N = 8000
CLEARANCE = "250e-6"


def columns():
    """t (s), speed_rpm, and two bearings' positions (m): levitated, then a
    drop into a whirl along the clearance, with seeded noise."""
    rng = np.random.default_rng(7)
    i = np.arange(N)
    t = i * (1.0 / FS)
    r = np.where(i < 3000, 3e-6, 240e-6)
    cols = {"t": t, "speed_rpm": 6000.0 - 0.1 * i}
    for k, b in enumerate(["de", "nde"]):
        phase = 0.04 * i + k
        cols[f"{b}_x"] = r * np.cos(phase) + rng.normal(0, 2e-7, N)
        cols[f"{b}_y"] = r * np.sin(phase) + rng.normal(0, 2e-7, N)
    return cols


def csv_text(cols):
    names = list(cols)
    lines = [",".join(names)]
    for row in zip(*(cols[n] for n in names)):
        lines.append(",".join(repr(float(v)) for v in row))
    return "\n".join(lines) + "\n"


def analyze(path, *extra):
    out = subprocess.run(
        [BIN, "analyze", str(path), "--clearance", CLEARANCE, "--start", "0.25", "--window", "500", "--json", *extra],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert out.returncode == 0, (path, out.stderr)
    return json.loads(out.stdout)


def figures(report):
    """The figures: everything but the file name, the line or row numbers and
    the column names (TDMS channels are group/channel)."""
    event = {k: v for k, v in report["event"].items() if k not in ("first_line", "last_line")}
    bearings = [{k: v for k, v in b.items() if k not in ("x_column", "y_column")} for b in report["bearings"]]
    return report["fs_hz"], event, bearings, report["warnings"]


def write_tdms(path, cols):
    props = {"wf_increment": 1.0 / FS, "wf_start_offset": 0.0, "unit_string": "m"}
    names = [n for n in cols if n != "t"]
    with TdmsWriter(str(path)) as w:
        # Two segments, as a DAQ writes blocks.
        for a, b in [(0, 5000), (5000, N)]:
            chans = [ChannelObject("g", n, cols[n][a:b], properties=props) for n in names]
            w.write_segment([RootObject(), GroupObject("g")] + chans)


def write_lvm(path, cols):
    head = (
        "LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n"
        "Decimal_Separator\t,\nMulti_Headings\tNo\nX_Columns\tOne\nTime_Pref\tRelative\n***End_of_Header***\t\n\n"
    )
    names = [n for n in cols if n != "t"]
    seg = (
        f"Channels\t{len(names)}\nSamples\t{N}\nX0\t0,0000000000000000E+0\nDelta_X\t0,0001\n***End_of_Header***\t\n"
        + "X_Value\t" + "\t".join(names) + "\tComment\n"
    )
    rows = ["\t".join(repr(float(cols[n][i])).replace(".", ",") for n in ["t"] + names) for i in range(N)]
    path.write_text(head + seg + "\n".join(rows) + "\n")


def test_every_format_gives_the_figures_of_the_csv(tmp_path):
    cols = columns()
    text = csv_text(cols)
    csv = tmp_path / "log.csv"
    csv.write_text(text)
    reference = figures(analyze(csv))
    assert reference[2][0]["vval"] > 1.0

    files = {}
    files["csv.gz"] = tmp_path / "log.csv.gz"
    files["csv.gz"].write_bytes(gzip.compress(text.encode()))
    files["csv.zst"] = tmp_path / "log.csv.zst"
    files["csv.zst"].write_bytes(pa.compress(text.encode(), codec="zstd", asbytes=True))
    table = pa.table(cols)
    files["parquet"] = tmp_path / "log.parquet"
    pq.write_table(table, files["parquet"])  # snappy, as pyarrow writes by default
    files["feather"] = tmp_path / "log.feather"
    pyarrow.feather.write_feather(table, files["feather"])  # lz4-compressed Arrow IPC
    files["arrow"] = tmp_path / "log.arrow"
    with pa.ipc.new_file(files["arrow"], table.schema) as w:
        for batch in table.to_batches(max_chunksize=3000):
            w.write_batch(batch)
    files["mat"] = tmp_path / "log.mat"
    scipy.io.savemat(files["mat"], cols, do_compression=True)
    files["mat struct"] = tmp_path / "struct.mat"
    scipy.io.savemat(files["mat struct"], {"log": cols})
    files["lvm"] = tmp_path / "log.lvm"
    write_lvm(files["lvm"], cols)
    files["tdms"] = tmp_path / "log.tdms"
    write_tdms(files["tdms"], cols)

    for what, path in files.items():
        extra = []
        if what == "tdms":
            extra = ["--bearing", "de=g/de_x,g/de_y", "--bearing", "nde=g/nde_x,g/nde_y"]
        got = figures(analyze(path, *extra))
        assert got == reference, what


def test_a_simulated_parquet_log_has_units_and_the_figures_of_its_csv(tmp_path):
    rig = ROOT / "configs" / "rigs" / "default.toml"
    for name in ["sim.csv", "sim.parquet"]:
        subprocess.run(
            [BIN, "simulate", "--rig", str(rig), "--speed-rpm", "5000", "--out", str(tmp_path / name)],
            capture_output=True,
            check=True,
            cwd=ROOT,
        )
    schema = pq.read_schema(tmp_path / "sim.parquet")
    units = {f.name: (f.metadata or {}).get(b"unit") for f in schema}
    assert units["t"] == b"s" and units["speed_rpm"] == b"rpm"
    assert all(units[n] == b"m" for n in units if n.endswith(("_x", "_y")))
    housing = [n for n in units if "_housing_" in n]
    assert housing == ["bb_left_housing_x_m", "bb_left_housing_y_m", "bb_right_housing_x_m", "bb_right_housing_y_m"]
    assert all(units[n] == b"m" for n in housing)
    args = ["--rig", str(rig), "--start", "delevitation"]

    def run(name):
        out = subprocess.run(
            [BIN, "analyze", str(tmp_path / name), *args, "--json"], capture_output=True, text=True, check=True, cwd=ROOT
        )
        return figures(json.loads(out.stdout))

    assert run("sim.parquet") == run("sim.csv")
