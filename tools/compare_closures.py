"""Compare closures on the 38.2 Hz scene: ATD-Jenkins against ATD-Garzo (thesis Fig. 4.9, 4.10).

Runs each scene (default configs/nmr_38hz.yaml and configs/nmr_38hz_garzo.yaml) with
``granpetsc run`` under mpiexec — or reuses finished runs with --reuse — then plots side by side
the cycle-averaged, radially averaged T*(z*) and φ(z*), and the phase-resolved T*(z*) of every
output phase, and prints a table of the summary figures (mean sound speed, base T*, base heat flux,
cycles to the periodic state). Writes OUT/compare_closures.png, .md and .json.

    .venv/bin/python tools/compare_closures.py --out out/compare

The figures are :mod:`granpetsc.plot.figures` (``compare_closures``, ``phase_profiles``); the same
comparison as a sweep: ``granpetsc sweep configs/sweeps/nmr_38hz_closures.yaml -o DIR``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _simrun  # noqa: E402

from granpetsc.plot import figures  # noqa: E402

DEFAULT_SCENES = [_simrun.REPO / "configs" / "nmr_38hz.yaml",
                  _simrun.REPO / "configs" / "nmr_38hz_garzo.yaml"]


def phase_profiles(h5_path):
    """{phase_rad: (z*, radially averaged T*)} of the phase groups of a result.h5."""
    return figures.phase_profiles(h5_path)


def plot(runs, path):
    """Cycle averages (left) and phase-resolved T*(z*) (one panel per closure) to ``path``."""
    figures.compare_closures(runs, path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    _simrun.add_common_arguments(parser, out_default="out/compare_closures")
    parser.add_argument("--scenes", nargs="+", default=[str(s) for s in DEFAULT_SCENES],
                        help="scenes to compare (the first --scene option is ignored)")
    parser.add_argument("--reuse", action="store_true", help="reuse finished runs in OUT/runs")
    parser.add_argument("--timeout", type=float, default=3600.0, help="seconds per run")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _simrun.terminate_on_sigterm()
    runs = {}
    for scene in args.scenes:
        label = Path(scene).stem
        outdir = out / "runs" / label
        cmd = _simrun.run_command(args.granpetsc, scene, outdir, args.set,
                                  _simrun.split_petsc(args.petsc), args.ranks, args.mpiexec)
        res = _simrun.run_simulation(cmd, outdir, timeout=args.timeout, reuse=args.reuse)
        if res.returncode != 0 or res.summary is None:
            print(f"{label}: run failed (exit {res.returncode}):\n"
                  f"{_simrun.error_paragraph(res.stderr)}", file=sys.stderr)
            return 1
        runs[label] = {"summary": res.summary, "phases": phase_profiles(outdir / "result.h5")}
    header = ["scene", "closure", "status", "cycles", "c* mean", "base T*", "base φ",
              "base heat flux W/m²", "max T* (z* > 2)", "wall s"]
    rows = []
    for label, run in runs.items():
        s = run["summary"]
        upper = [T for z, T in zip(s["profiles"]["z_star"], s["profiles"]["T_star"]) if z > 2.0]
        rows.append([label, s["closure"], s["status"], s["cycles_run"],
                     _simrun.fmt(s["sound_speed_star_mean"], ".3f"),
                     _simrun.fmt(s["base"]["T_star"], ".3f"), _simrun.fmt(s["base"]["phi"], ".3f"),
                     _simrun.fmt(s["base"]["heat_flux"], ".3g"),
                     _simrun.fmt(max(upper) if upper else float("nan"), ".3f"),
                     _simrun.fmt(s.get("wall_time_s"), ".1f")])
    table = _simrun.markdown_table(header, rows)
    print(table)
    (out / "compare_closures.md").write_text(table + "\n")
    _simrun.write_json(out / "compare_closures.json",
                       {label: run["summary"] for label, run in runs.items()})
    plot(runs, out / "compare_closures.png")
    print(f"wrote {out / 'compare_closures.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
