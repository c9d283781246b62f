"""Benchmark (not a test): `touchdown analyze` of one drop log written as CSV,
Parquet, Arrow IPC and NI TDMS (by pyarrow and nptdms, the reference
writers), timed as whole runs of the binary: reading, checking and scoring.

The log is levitated then whirling along the clearance, two bearings and a
speed column, `--samples` rows at 10 kHz. Each format is run `--repeats`
times, the formats alternating so that a change in the machine's load falls
on all of them; prints per format the median wall time, the file's MB/s
(file size over that time), the rows per second, and both against CSV.
Every format must give the same Vval and Vvala (checked).

    python python/bench/bench_readers.py --bin target/release/touchdown [--samples 5000000] [--repeats 3] [--dir /tmp/readers]
"""

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import time

import numpy as np
import pyarrow as pa
import pyarrow.feather
import pyarrow.parquet as pq
from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

FS = 10_000.0
BEARINGS = ["de", "nde"]


def columns(n):
    rng = np.random.default_rng(7)
    i = np.arange(n)
    r = np.where(i < 3000, 3e-6, 240e-6)
    cols = {"t": i / FS, "speed_rpm": 6000.0 - 1e-4 * i}
    for k, b in enumerate(BEARINGS):
        phase = 0.04 * i + k
        cols[f"{b}_x"] = r * np.cos(phase) + rng.normal(0, 2e-7, n)
        cols[f"{b}_y"] = r * np.sin(phase) + rng.normal(0, 2e-7, n)
    return cols


def write_all(cols, d):
    names = list(cols)
    with open(d / "log.csv", "w") as f:
        f.write(",".join(names) + "\n")
        np.savetxt(f, np.column_stack([cols[c] for c in names]), delimiter=",", fmt="%.17g")
    table = pa.table(cols)
    pq.write_table(table, d / "log.parquet")
    pyarrow.feather.write_feather(table, d / "log.arrow", compression="uncompressed")
    props = {"wf_increment": 1.0 / FS, "wf_start_offset": 0.0}
    n = len(cols["t"])
    step = 1_000_000
    with TdmsWriter(str(d / "log.tdms")) as w:
        for a in range(0, n, step):
            chans = [ChannelObject("g", c, cols[c][a : a + step], properties=props) for c in names if c != "t"]
            w.write_segment([RootObject(), GroupObject("g")] + chans)


def run(binary, path):
    extra = []
    if path.suffix == ".tdms":
        for b in BEARINGS:
            extra += ["--bearing", f"{b}=g/{b}_x,g/{b}_y"]
    t0 = time.perf_counter()
    out = subprocess.run(
        [binary, "analyze", str(path), "--clearance", "250e-6", "--json", *extra],
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise SystemExit(f"{path}: {out.stderr}")
    report = json.loads(out.stdout)
    return wall, [(b["vval"], b["vvala"]) for b in report["bearings"]]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", required=True, help="the touchdown binary (a release build)")
    ap.add_argument("--samples", type=int, default=5_000_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--dir", default="/tmp/touchdown-bench-readers")
    a = ap.parse_args()
    d = pathlib.Path(a.dir)
    d.mkdir(parents=True, exist_ok=True)
    write_all(columns(a.samples), d)
    files = [d / f for f in ("log.csv", "log.parquet", "log.arrow", "log.tdms")]
    times = {f.name: [] for f in files}
    figures = {}
    for _ in range(a.repeats):
        for f in files:
            wall, figs = run(a.bin, f)
            times[f.name].append(wall)
            figures[f.name] = figs
    ref = figures["log.csv"]
    for name, figs in figures.items():
        if figs != ref:
            raise SystemExit(f"{name}: Vval/Vvala {figs} differ from the CSV's {ref}")
    csv_s = statistics.median(times["log.csv"])
    csv_mb_s = os.path.getsize(d / "log.csv") / 1e6 / csv_s
    print(f"{a.samples} rows x {2 * len(BEARINGS) + 2} columns, median of {a.repeats} runs each; same Vval and Vvala in every format")
    print(f"{'format':<8} {'size MB':>8} {'median s':>9} {'MB/s':>7} {'MB/s / CSV':>11} {'M rows/s':>9} {'rows/s / CSV':>13}")
    for f in files:
        s = statistics.median(times[f.name])
        mb = os.path.getsize(f) / 1e6
        print(
            f"{f.suffix[1:]:<8} {mb:>8.1f} {s:>9.3f} {mb / s:>7.1f} {mb / s / csv_mb_s:>11.2f} "
            f"{a.samples / s / 1e6:>9.2f} {csv_s / s:>13.2f}"
        )


if __name__ == "__main__":
    main()
