"""What an analyst would otherwise write: pandas.read_csv plus numpy, on the
same log as `cargo bench -p touchdown-droplog --bench analyze`.

    python3 crates/droplog/benches/pandas_baseline.py /tmp/touchdown-bench-100mb.csv

Prints the median wall time of 5 runs and MB/s, and the Vval/Vvala it finds
(they agree with `touchdown analyze ... --start 1` to rounding).
"""
import os
import sys
import time

import numpy as np
import pandas as pd

path = sys.argv[1]
size = os.path.getsize(path)
times = []
for _ in range(5):
    t0 = time.perf_counter()
    df = pd.read_csv(path)
    fs = 1.0 / np.median(np.diff(df["t"].to_numpy()[:10001]))
    ev = df[df["t"] >= 1.0]
    out = {}
    for b in ("bb_left", "bb_right"):
        x = ev[f"{b}_x_um"].to_numpy() * 1e-6
        y = ev[f"{b}_y_um"].to_numpy() * 1e-6
        s = np.hypot(np.diff(x), np.diff(y)) / 250e-6
        n = 1000
        m = len(s) // n * n
        dval = s[:m].reshape(-1, n).sum(axis=1)
        out[b] = (dval.max() * fs / n, s.sum() * fs / len(s))
    times.append(time.perf_counter() - t0)
med = sorted(times)[len(times) // 2]
print(f"pandas+numpy: median {med:.3f} s, {size / med / 1e6:.0f} MB/s; {out}")
