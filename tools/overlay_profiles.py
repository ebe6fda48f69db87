"""Overlay the T*(z*) and φ(z*) profiles of finished runs, continuum or DEM alike.

Both models write summary.json with the same ``profiles`` block (z_star, T_star, phi: radially
averaged, cycle-averaged where a cycle completed; empty DEM bins are null) and the same ``base``
block, so any mix of run directories can be compared:

    .venv/bin/python tools/overlay_profiles.py out/dem11k out/hf_steady -o out/overlay.png

Prints a table of the base values and writes the PNG (temperature left, packing fraction right).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _simrun  # noqa: E402


def load_run(run_dir):
    """(label, summary) of a run directory (or of a summary.json path)."""
    path = Path(run_dir)
    summary_path = path if path.suffix == ".json" else path / "summary.json"
    summary = json.loads(summary_path.read_text())
    label = f"{summary_path.parent.name} ({summary.get('model')}, {summary.get('closure') or '—'})"
    return label, summary


def profile(summary, key):
    """(z*, values) of a profile with null entries dropped."""
    z = summary["profiles"]["z_star"]
    values = summary["profiles"][key]
    pairs = [(a, b) for a, b in zip(z, values) if b is not None]
    return [a for a, _ in pairs], [b for _, b in pairs]


def base_table(runs):
    """Markdown table of status and base values of each run."""
    lines = ["| run | status | base T* | base φ | base heat flux W/m² |", "|---|---|---|---|---|"]
    for label, s in runs:
        b = s.get("base", {})
        cells = [f"{b.get(k):.4g}" if isinstance(b.get(k), (int, float)) else "—"
                 for k in ("T_star", "phi", "heat_flux")]
        lines.append(f"| {label} | {s.get('status')} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot(runs, path):
    plt = _simrun.pyplot()

    fig, axes = plt.subplots(1, 2, figsize=(9, 4.5), sharey=True)
    for label, s in runs:
        for ax, key in zip(axes, ("T_star", "phi")):
            z, values = profile(s, key)
            ax.plot(values, z, marker="." if s.get("model") == "dem" else None, label=label)
    axes[0].set(xlabel="T* (radial average)", ylabel="z*")
    axes[1].set(xlabel="φ (radial average)")
    axes[0].legend(fontsize=8)
    _simrun.save_figure(fig, path)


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
