"""Overlay the T*(z*) and φ(z*) profiles of finished runs, continuum or DEM alike.

Both models write summary.json with the same ``profiles`` block (z_star, T_star, phi: radially
averaged, cycle-averaged where a cycle completed; empty DEM bins are null) and the same ``base``
block, so any mix of run directories can be compared:

    .venv/bin/python tools/overlay_profiles.py out/dem11k out/hf_steady -o out/overlay.png

Prints a table of the base values and writes the PNG (temperature left, packing fraction right).
A thin wrapper: the figure and the table are :mod:`granpetsc.plot.figures` (``overlay``,
``base_table``), as is every other figure (``granpetsc plot``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from granpetsc.plot import figures


def load_run(run_dir):
    """(label, summary) of a run directory (or of a summary.json path)."""
    path = Path(run_dir)
    summary_path = path if path.suffix == ".json" else path / "summary.json"
    summary = json.loads(summary_path.read_text())
    label = f"{summary_path.parent.name} ({summary.get('model')}, {summary.get('closure') or '—'})"
    return label, summary


def profile(summary, key):
    """(z*, values) of a profile with null entries dropped."""
    return figures._profile(summary, key)


base_table = figures.base_table


def plot(runs, path):
    """Temperature (left) and packing fraction (right) of every run: :func:`granpetsc.plot.figures.overlay`."""
    figures.overlay(runs, path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", help="run directories (or summary.json files)")
    parser.add_argument("-o", "--output", default="overlay_profiles.png", help="PNG to write")
    args = parser.parse_args(argv)
    runs = [load_run(r) for r in args.runs]
    print(base_table(runs))
    plot(runs, args.output)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
