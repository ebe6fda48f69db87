"""The thesis ch. 4 checks for both 38.2 Hz cells and both closures, against the thesis's numbers.

Runs (``granpetsc run`` under mpiexec, or reuses with --reuse) the R = 9.0 mm model cell
(configs/nmr_38hz.yaml, configs/nmr_38hz_garzo.yaml) and the R = 4.5 mm experimental cell
(configs/nmr_38hz_experimental_cell.yaml, and the same with ``closure.model=garzo_dufty``), reads
their summary.json and writes a Markdown table (default tools/results/ch4_table.md) and the
figures as JSON beside it: mean sound speed c* over the whole column below the lid and over the
continuum region, the continuum-limit height over the output phases, the axis/wall T* ratio at
φ = π and over the phases, cycles and scaled time t* = t/√(d/g) to the periodic state, then one
line per phase of each run (continuum height, axis/wall ratio, radial cumulative T* gradient,
peak |Ω*| normalised by the ATD-Jenkins peak of the same cell, as thesis Fig. 4.8).

    .venv/bin/python tools/ch4_table.py --out out/ch4_table
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _simrun  # noqa: E402

CONFIGS = _simrun.REPO / "configs"
THESIS = "/work/shared/reference/thesis.txt"
#: (cell label, closure label, scene, --set overrides)
CASES = (
    ("R = 9.0 mm (model, R* = 4.4117)", "ATD-Jenkins", CONFIGS / "nmr_38hz.yaml", ()),
    ("R = 9.0 mm (model, R* = 4.4117)", "ATD-Garzo", CONFIGS / "nmr_38hz_garzo.yaml", ()),
    ("R = 4.5 mm (experimental)", "ATD-Jenkins", CONFIGS / "nmr_38hz_experimental_cell.yaml", ()),
    ("R = 4.5 mm (experimental)", "ATD-Garzo", CONFIGS / "nmr_38hz_experimental_cell.yaml",
     ("closure.model=garzo_dufty",)),
)
#: The thesis's values (ch. 4) with the line of THESIS that states them.
THESIS_VALUES = {
    "ATD-Jenkins": {"c_star": "1.17 (l. 671)"},
    "ATD-Garzo": {"c_star": "1.21 (l. 671)"},
    "NMR": {"c_star": "1.1 (l. 671)"},
    "continuum_height": "6.2d – 8d over a cycle (l. 646)",
    "axis_wall_at_pi": "≈ 1.4 (l. 693)",
    "periodic": "after τ* = 6.0 (l. 665)",
}
#: Cycle change below which a run counts as settled for the "settled" column (the run's own
#: periodic-state test uses numerics.periodic_tol, 1e-3 in these scenes).
SETTLED_CHANGE = 1e-2
GRAVITY = 9.81


def resolved_scene(outdir) -> dict:
    """The resolved scene a run wrote to ``outdir/scene.yaml``."""
    import yaml

    return yaml.safe_load((Path(outdir) / "scene.yaml").read_text(encoding="utf-8"))


def phase_at(phases, target):
    """The phase record whose phase_rad is closest to ``target`` (on the circle)."""
    def distance(p):
        d = abs(p["phase_rad"] - target) % (2 * math.pi)
        return min(d, 2 * math.pi - d)
    return min(phases, key=distance)


def figures(summary, scene) -> dict:
    """The table's figures of one run's summary and resolved scene."""
    t_unit = math.sqrt(float(scene["grains"]["diameter"]) / GRAVITY)     # √(d/g) [s]
    phases = summary["phases"]
    heights = [p["continuum_limit_z_star"] for p in phases]
    ratios = [p["axis_wall_T_ratio"] for p in phases]
    changes = summary.get("cycle_changes") or []
    # cycle_changes[k] compares cycle k + 2 with cycle k + 1
    settled = next((k + 2 for k, c in enumerate(changes) if c < SETTLED_CHANGE), None)
    period = summary["drive"]["period_s"]
    return {
        "status": summary["status"],
        "c_column": summary["sound_speed_star_mean_column"],
        "c_continuum": summary["sound_speed_star_mean"],
        "continuum_height_cycle_average": summary["continuum_limit_z_star"],
        "continuum_height_min": min(heights) if heights else math.nan,
        "continuum_height_max": max(heights) if heights else math.nan,
        "axis_wall_at_pi": phase_at(phases, math.pi)["axis_wall_T_ratio"] if phases else math.nan,
        "axis_wall_min": min(ratios) if ratios else math.nan,
        "axis_wall_max": max(ratios) if ratios else math.nan,
        "cycles_run": summary["cycles_run"],
        "t_star_periodic": summary["t_end_s"] / t_unit,
        "cycles_settled": settled,
        "t_star_settled": None if settled is None else settled * period / t_unit,
        "wall_time_s": summary.get("wall_time_s"),
        "ranks": summary["ranks"],
        "amplitude_m": float(scene["forcing"]["amplitude"]),
    }


def tables(records) -> str:
    """The Markdown of the summary table and the per-phase tables."""
    f = _simrun.fmt
    header = ["cell", "closure", "a0 mm", "c* column", "c* continuum", "thesis c*",
              "continuum height z* over phases (cycle avg.)", "axis/wall T* at φ = π (range)",
              "cycles to periodic (t*)", f"cycles to change < {SETTLED_CHANGE:g} (t*)", "wall_time_s"]
    rows = []
    for r in records:
        x = r["figures"]
        rows.append([r["cell"], r["closure"], f(r["figures"]["amplitude_m"] * 1e3, ".3f"),
                     f(x["c_column"], ".3f"), f(x["c_continuum"], ".3f"),
                     THESIS_VALUES[r["closure"]]["c_star"],
                     f"{f(x['continuum_height_min'], '.2f')} – {f(x['continuum_height_max'], '.2f')}"
                     f" ({f(x['continuum_height_cycle_average'], '.2f')})",
                     f"{f(x['axis_wall_at_pi'], '.2f')} ({f(x['axis_wall_min'], '.2f')} – "
                     f"{f(x['axis_wall_max'], '.2f')})",
                     f"{x['cycles_run']} ({f(x['t_star_periodic'], '.1f')})",
                     "—" if x["cycles_settled"] is None else
                     f"{x['cycles_settled']} ({f(x['t_star_settled'], '.1f')})",
                     f(x["wall_time_s"], ".1f")])
    rows.append(["thesis (R* = 4.4117)", "", "not given", "", "", f"NMR: {THESIS_VALUES['NMR']['c_star']}",
                 THESIS_VALUES["continuum_height"], THESIS_VALUES["axis_wall_at_pi"],
                 THESIS_VALUES["periodic"], "", ""])
    parts = [_simrun.markdown_table(header, rows)]
    peaks = {}
    for r in records:
        if r["closure"] == "ATD-Jenkins":
            peaks[r["cell"]] = max(p["vorticity_star_peak"] for p in r["phases"]) or math.nan
    for r in records:
        norm = peaks.get(r["cell"], math.nan)
        prow = [[f(math.degrees(p["phase_rad"]), ".0f"), f(p["continuum_limit_z_star"], ".2f"),
                 f(p["axis_wall_T_ratio"], ".2f"), f(p["radial_cumulative_T_gradient"], ".3f"),
                 f(p["vorticity_star_peak"] / norm, ".2f")] for p in r["phases"]]
        parts.append(f"{r['cell']}, {r['closure']}: per phase\n\n" + _simrun.markdown_table(
            ["phase °", "continuum height z*", "axis/wall T*", "radial cumulative T* gradient",
             "peak |Ω*| / ATD-Jenkins peak"], prow))
    return "\n\n".join(parts)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    _simrun.add_common_arguments(parser, out_default="out/ch4_table")
    parser.add_argument("--table", default=str(_simrun.REPO / "tools" / "results" / "ch4_table.md"),
                        help="Markdown table to write (JSON beside it)")
    parser.add_argument("--reuse", action="store_true", help="reuse finished runs in OUT/runs")
    parser.add_argument("--timeout", type=float, default=1800.0, help="seconds per run")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _simrun.terminate_on_sigterm()
    records = []
    for k, (cell, closure, scene, sets) in enumerate(CASES):
        outdir = out / "runs" / f"{k}_{scene.stem}_{closure.split('-')[1].lower()}"
        cmd = _simrun.run_command(args.granpetsc, scene, outdir, [*sets, *args.set],
                                  _simrun.split_petsc(args.petsc), args.ranks, args.mpiexec)
        res = _simrun.run_simulation(cmd, outdir, timeout=args.timeout, reuse=args.reuse)
        if res.returncode != 0 or res.summary is None:
            print(f"{cell}, {closure}: run failed (exit {res.returncode}):\n"
                  f"{_simrun.error_paragraph(res.stderr)}", file=sys.stderr)
            return 1
        x = figures(res.summary, resolved_scene(outdir))
        records.append({"cell": cell, "closure": closure, "scene": str(scene.relative_to(_simrun.REPO)),
                        "set": list(sets) + list(args.set),
                        "figures": x, "phases": res.summary["phases"]})
    command = "tools/ch4_table.py " + " ".join(argv if argv is not None else sys.argv[1:])
    text = (f"# Thesis ch. 4 checks: both cells × both closures\n\n"
            f"Written by `.venv/bin/python {command.strip()}` on {args.ranks} rank(s); thesis values "
            f"with their line in {THESIS}. c* = √(5T*/3) of the radially and cycle-averaged T*(z*), "
            f"averaged over the column below the lid (`sound_speed_star_mean_column`) and over the "
            f"continuum region (`sound_speed_star_mean`). Phases φ are of the base displacement "
            f"a0 cos(2πft) (12 a cycle, the last cycle); axis/wall T* over the continuum region. "
            f"t* = t/√(d/g).\n\n{tables(records)}\n")
    table = Path(args.table)
    table.parent.mkdir(parents=True, exist_ok=True)
    table.write_text(text, encoding="utf-8")
    _simrun.write_json(table.with_suffix(".json"), records)
    print(text)
    print(f"wrote {table} and {table.with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    _simrun.run_main(main)
