"""Benchmark (not a test): `touchdown.analyze` on 10 M samples per bearing
against numpy's vectorised Vval of the same samples, in one process.

numpy computes what analyze reports for each bearing (docs/design.md
section 2): the segment lengths `np.hypot(np.diff(x), np.diff(y))`, the
tumbling-window sums (Vval), the sliding-window sums from a cumulative sum
(their maximum) and the whole-event sum (Vvala). analyze does that in exact
fixed point and also classifies the whirl regimes, checks every sample and
finds the noise floor. Prints the median wall time of each over the repeats
and their ratio (numpy time / touchdown time). Run it on the installed
module (`pip install ./python` builds it optimised):

    python python/bench/bench_analyze.py [--samples 10000000] [--repeats 5]
"""

import argparse
import statistics
import time

import numpy as np

import touchdown

FS = 10_000.0
R = 250e-6
N = 1000


def drop(samples, seed):
    """A whirl along the clearance with 0.5 um of sensor noise, m."""
    rng = np.random.default_rng(seed)
    phi = 2 * np.pi * 40.0 * np.arange(samples) / FS
    x = 0.95 * R * np.cos(phi) + rng.normal(0, 0.5e-6, samples)
    y = 0.95 * R * np.sin(phi) + rng.normal(0, 0.5e-6, samples)
    return x, y


def numpy_figures(x, y):
    s = np.hypot(np.diff(x), np.diff(y))
    m = len(s)
    windows = s[: m // N * N].reshape(-1, N).sum(axis=1)
    c = np.cumsum(s)
    sliding = c[N - 1 :] - np.concatenate([[0.0], c[:-N]])
    return {
        "vval": FS / N * windows.max() / R,
        "vval_sliding_max": FS / N * sliding.max() / R,
        "vvala": FS / m * c[-1] / R,
    }


def median_s(f, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=10_000_000, help="samples per bearing")
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    data = {}
    for k, b in enumerate(["de", "nde"]):
        data[f"{b}_x"], data[f"{b}_y"] = drop(a.samples, k)
    report = touchdown.analyze(data, fs=FS, clearance=R, window=N)
    for b in report["bearings"]:
        ref = numpy_figures(data[b["x_column"]], data[b["y_column"]])
        for key, v in ref.items():
            assert abs(b[key] / v - 1) < 1e-9, (b["name"], key, b[key], v)
    t_td = median_s(lambda: touchdown.analyze(data, fs=FS, clearance=R, window=N), a.repeats)
    t_np = median_s(
        lambda: [numpy_figures(data[f"{b}_x"], data[f"{b}_y"]) for b in ["de", "nde"]], a.repeats
    )
    first = report["bearings"][0]
    t_sl = median_s(
        lambda: [touchdown.sliding_vval(data[f"{b}_x"], data[f"{b}_y"], clearance=R, fs=FS, window=N)
                 for b in ["de", "nde"]],
        a.repeats,
    )
    print(f"{a.samples} samples per bearing, 2 bearings, window n = {N}, medians of {a.repeats}")
    print(f"  Vval {first['vval']:.3f} 1/s, sliding max {first['vval_sliding_max']:.3f} 1/s (both agree to 1e-9)")
    print(f"  touchdown.analyze      {t_td:8.3f} s  ({2 * a.samples / t_td / 1e6:6.1f} M samples/s)")
    print(f"  numpy Vval, Vvala, max {t_np:8.3f} s  ({2 * a.samples / t_np / 1e6:6.1f} M samples/s)")
    print(f"  touchdown.sliding_vval {t_sl:8.3f} s  ({2 * a.samples / t_sl / 1e6:6.1f} M samples/s)")
    print(f"  ratio numpy / analyze  {t_np / t_td:8.2f}")


if __name__ == "__main__":
    main()
