#!/usr/bin/env python3
"""Publishes a drop log into a touchdown monitor's sample feed, in real
time (paced on absolute deadlines, so lateness never accumulates) or, with
--unpaced, as fast as the monitor takes (lossless).

Columns as the shipped log has them: `t` (s), optional `speed_rpm` and
`amb_on` (1 levitated, 0 off), and per bearing `<name>_x`, `<name>_y` with
an optional unit suffix `_m`, `_mm`, `_um` (unsuffixed: --length-unit).
Bearings become planes in the order of their x columns, as the monitor's
`plane` indices expect for a log replayed with `touchdown replay`. For other
column names, use `touchdown ingest stdin` (the full mapping of `analyze`).

    python publish_log.py configs/logs/synthetic-drop.csv --prefix touchdown
"""

import argparse
import csv
import math
import sys
import time

import touchdown_feed as td

UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6}


def bearing_columns(header, default_unit):
    """[(name, x index, y index, x scale, y scale)] in x-column order, as touchdown finds them."""
    def axis(col):
        stem, scale = col, UNITS[default_unit]
        head, _, suffix = col.rpartition("_")
        if head and suffix.lower() in UNITS:
            stem, scale = head, UNITS[suffix.lower()]
        if len(stem) > 2 and stem[-2:].lower() in ("_x", "_y"):
            return stem[:-2], stem[-1].lower(), scale
        return None

    parsed = [axis(c) for c in header]
    out = []
    for i, p in enumerate(parsed):
        if p and p[1] == "x":
            j = next((j for j, q in enumerate(parsed) if q and q[1] == "y" and q[0] == p[0]), None)
            if j is None:
                sys.exit(f"publish_log: column {header[i]!r} has no matching {p[0]}_y column")
            out.append((p[0], i, j, p[2], parsed[j][2]))
    # <name>_housing_x, <name>_housing_y of a bearing <name>: its housing, not a bearing.
    names = {b[0] for b in out}
    out = [b for b in out if not (b[0].endswith("_housing") and b[0][: -len("_housing")] in names)]
    if not out:
        sys.exit(f"publish_log: no <name>_x, <name>_y column pairs in {header}")
    if len(out) > td.MAX_PLANES:
        sys.exit(f"publish_log: {len(out)} bearings, a sample carries at most {td.MAX_PLANES}")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("--prefix", default=td.DEFAULT_PREFIX)
    ap.add_argument("--fs", type=float, help="sampling rate, Hz (default: from the time column)")
    ap.add_argument("--rate", type=float, default=1.0, help="time scale (2: twice as fast)")
    ap.add_argument("--unpaced", action="store_true", help="as fast as the monitor takes, lossless")
    ap.add_argument("--length-unit", default="m", choices=sorted(UNITS))
    ap.add_argument("--wait-for", type=int, default=1, help="subscribers to wait for")
    args = ap.parse_args()

    with open(args.log, newline="") as f:
        rows = csv.reader(f)
        header = [c.strip().lstrip("\ufeff") for c in next(rows)]
        data = [r for r in rows if r]
    col = {c: i for i, c in enumerate(header)}
    if "t" not in col:
        sys.exit("publish_log: no time column `t`")
    bearings = bearing_columns(header, args.length_unit)
    t = [float(r[col["t"]]) for r in data]
    fs = args.fs or (len(t) - 1) / (t[-1] - t[0])
    period_ns = round(1e9 / (fs * args.rate))

    pub = td.SamplePublisher(args.prefix, block=args.unpaced)
    pub.wait_for_subscribers(args.wait_for)
    s = td.Sample()
    s.planes = len(bearings)
    late = 0
    start = td.monotonic_ns()
    for k, r in enumerate(data):
        s.seq = k
        s.t_s = t[k]
        s.speed_rpm = float(r[col["speed_rpm"]]) if "speed_rpm" in col else math.nan
        amb = r[col["amb_on"]].strip() if "amb_on" in col else "0"
        s.flags = td.SampleFlags.AMB_ON if amb not in ("0", "0.0", "false") else 0
        for p, (_, xi, yi, xs, ys) in enumerate(bearings):
            s.xy_m[p][0] = float(r[xi]) * xs
            s.xy_m[p][1] = float(r[yi]) * ys
        if not args.unpaced:
            deadline = start + k * period_ns
            wait = deadline - td.monotonic_ns()
            if wait > 0:
                time.sleep(wait / 1e9)
            elif wait < -period_ns:
                late += 1
        pub.send(s)
    took = (td.monotonic_ns() - start) / 1e9
    print(
        f"publish_log: {len(data)} samples in {took:.3f} s ({len(data) / took:.0f} samples/s, "
        f"{'unpaced' if args.unpaced else f'{late} later than one period'})",
        file=sys.stderr,
    )


if __name__ == "__main__":
    main()
