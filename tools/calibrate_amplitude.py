"""Drive amplitude a0 for a target mean sound speed c*, from a collected amplitude sweep.

Reads the table.csv of ``granpetsc sweep collect`` (one row a run), groups the rows by every
swept parameter except ``forcing.amplitude`` (e.g. ``cell.radius`` and ``numerics.grid`` of
configs/sweeps/nmr_38hz_calibration.yaml), and in each group interpolates a0 linearly between the
two amplitudes that bracket the target c* in each of the sound-speed columns (default both means
of summary.json: ``sound_speed_star_mean_column``, over the whole column below the lid, and
``sound_speed_star_mean``, over the continuum region). Prints one line per group and column;
``--json`` also writes them.

    granpetsc sweep configs/sweeps/nmr_38hz_calibration.yaml -o out/nmr_calibration --jobs 2
    granpetsc sweep collect out/nmr_calibration
    .venv/bin/python tools/calibrate_amplitude.py out/nmr_calibration/table.csv --target 1.17

A group whose c* does not bracket the target, or is not monotone in a0 around it, is reported as
such (widen the sweep's amplitudes); rows whose run did not reach the periodic state are left out.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

AMPLITUDE = "forcing.amplitude"
COLUMNS = ("sound_speed_star_mean_column", "sound_speed_star_mean")
#: table.csv columns that are not parameters (the sweep's own and the summary scalars start here).
FIRST_NON_PARAMETER = "status"


def parameters(header):
    """The swept parameter columns of a table.csv header (between ``hash`` and ``status``)."""
    return header[header.index("hash") + 1:header.index(FIRST_NON_PARAMETER)]


def read_table(path):
    """(parameter names, rows) of a table.csv; each row a dict of strings."""
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        header = reader.fieldnames or []
    if AMPLITUDE not in header:
        raise SystemExit(f"{path}: no {AMPLITUDE!r} column; this tool reads the table of a sweep "
                         f"over {AMPLITUDE}.")
    return parameters(header), rows


def interpolate(points, target):
    """a0 where the piecewise-linear c*(a0) through ``points`` [(a0, c*), ...] meets ``target``:
    (a0, (a_lo, a_hi)) from the first bracketing pair in increasing a0, or (None, None)."""
    points = sorted(points)
    for (a0, c0), (a1, c1) in zip(points, points[1:]):
        if (c0 - target) * (c1 - target) <= 0 and c0 != c1:
            return a0 + (a1 - a0) * (target - c0) / (c1 - c0), (a0, a1)
    return None, None


def calibrate(params, rows, target, columns=COLUMNS):
    """One record per (group of the other parameters, column): its values, the interpolated a0
    (None if the sweep does not bracket the target) and the points used."""
    others = [p for p in params if p != AMPLITUDE]
    groups = {}
    for row in rows:
        if row.get("run_status") not in ("periodic", "steady"):
            continue
        key = tuple(row[p] for p in others)
        groups.setdefault(key, []).append(row)
    out = []
    for key, members in groups.items():
        for column in columns:
            points = [(float(r[AMPLITUDE]), float(r[column])) for r in members
                      if r.get(column) not in (None, "")]
            a0, bracket = interpolate(points, target)
            out.append({"group": dict(zip(others, key)), "column": column, "target": target,
                        "amplitude": a0, "bracket": bracket, "points": sorted(points)})
    return out


def format_record(rec):
    group = ", ".join(f"{k}={v}" for k, v in rec["group"].items()) or "(all rows)"
    if rec["amplitude"] is None:
        c = [p[1] for p in rec["points"]]
        span = f"{min(c):.4g}–{max(c):.4g}" if c else "no runs"
        return (f"{group}  {rec['column']}: c* = {rec['target']:g} not bracketed (c* {span} over "
                f"a0 = {[p[0] for p in rec['points']]}); widen the sweep's amplitudes")
    lo, hi = rec["bracket"]
    return (f"{group}  {rec['column']}: a0 = {rec['amplitude']:.4e} m for c* = {rec['target']:g} "
            f"(between a0 = {lo:g} and {hi:g} m)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("table", type=Path, help="table.csv of `granpetsc sweep collect DIR`")
    ap.add_argument("--target", type=float, default=1.17,
                    help="mean sound speed c* to reach (default 1.17: thesis §4.2b, ATD-Jenkins)")
    ap.add_argument("--column", choices=COLUMNS, action="append",
                    help="summary scalar(s) to calibrate (default: both means)")
    ap.add_argument("--json", type=Path, help="also write the records to this file")
    args = ap.parse_args(argv)
    if not math.isfinite(args.target) or args.target <= 0:
        ap.error(f"--target must be a positive sound speed, got {args.target}")
    params, rows = read_table(args.table)
    records = calibrate(params, rows, args.target, tuple(args.column or COLUMNS))
    for rec in records:
        print(format_record(rec))
    if args.json:
        args.json.write_text(json.dumps(records, indent=1) + "\n", encoding="utf-8")
    return 0 if all(r["amplitude"] is not None for r in records) else 1


if __name__ == "__main__":
    sys.exit(main())
