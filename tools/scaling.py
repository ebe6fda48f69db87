#!/usr/bin/env python3
"""Strong scaling of the continuum core: time per step, peak memory and the 1 → 2-rank speed-up.

For each ``--grids`` entry (default 32x128, 64x256, 128x512) and each rank count of ``--ranks``
(default 1 and 2) one ``granpetsc run`` of the scene takes ``--steps`` time steps
(``-ts_max_steps``) with ``numerics.min_cells_per_rank=1`` (every rank works, whatever the size)
and ``-log_view``. Reported per run: seconds per time step (PETSc's TSStep time over its count:
set-up, the hydrostatic start and output are excluded), the linear solver PETSc used, peak RSS
summed over ranks (each rank started by ``memory_check.py``'s launcher, which records its
high-water mark), and per grid the speed-up t(1 rank)/t(2 ranks). Markdown table on stdout and in
OUT/scaling.md, figures in OUT/scaling.json.

Time on a quiet machine: Open MPI busy-polls, so a 2-rank figure taken while anything else runs
is meaningless.

Example::

    .venv/bin/python tools/scaling.py --out out/scaling
    .venv/bin/python tools/scaling.py --grids 8x32 --steps 3 --out /tmp/scaling   # quick check
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
from pathlib import Path

try:  # run as a script (tools/ on sys.path) or imported as tools.scaling
    from _simrun import (add_common_arguments, error_paragraph, fmt, grid_set, grid_tag,
                         markdown_table, parse_grids, run_command, run_main, run_simulation,
                         split_petsc, terminate_on_sigterm, write_json)
    from memory_check import GNU_TIME, LAUNCH_FLAG, collect
    from work_precision import parse_log_view
except ImportError:  # pragma: no cover
    from tools._simrun import (add_common_arguments, error_paragraph, fmt, grid_set, grid_tag,
                               markdown_table, parse_grids, run_command, run_main, run_simulation,
                               split_petsc, terminate_on_sigterm, write_json)
    from tools.memory_check import GNU_TIME, LAUNCH_FLAG, collect
    from tools.work_precision import parse_log_view

DEFAULT_GRIDS = ["32x128", "64x256", "128x512"]
TRUNCATED = 4   # granpetsc's exit code for a run that -ts_max_steps ended, as here on purpose


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="scaling.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_common_arguments(p, out_default="out/scaling")
    p.set_defaults(ranks=None)
    p.add_argument("--grids", nargs="+", default=DEFAULT_GRIDS, help="grids NRxNZ")
    p.add_argument("--rank-counts", nargs="+", type=int, default=[1, 2], help="rank counts")
    p.add_argument("--steps", type=int, default=10, help="time steps per run (-ts_max_steps)")
    p.add_argument("--timeout", type=float, default=None, help="timeout of one run [s]")
    return p


def one_run(args, grid, ranks, out):
    """Run one grid on ``ranks`` ranks; its figures as a dict."""
    run_dir = out / f"run_{grid_tag(grid)}_n{ranks}"
    report_dir = (run_dir / "rss").resolve()
    if report_dir.exists():
        shutil.rmtree(report_dir)
    report_dir.mkdir(parents=True)
    method = "time" if Path(GNU_TIME).exists() else "rusage"
    wrapper = [sys.executable, str(Path(__file__).with_name("memory_check.py").resolve()),
               LAUNCH_FLAG, str(report_dir), method, "--"]
    log_view = (run_dir / "log_view.txt").resolve()
    cmd = run_command(args.granpetsc, args.scene, run_dir,
                      sets=[*args.set, grid_set(grid), "numerics.min_cells_per_rank=1"],
                      petsc=["-ts_max_steps", str(args.steps), "-log_view", f":{log_view}",
                             *split_petsc(args.petsc)],
                      ranks=ranks, mpiexec=args.mpiexec, wrapper=wrapper)
    res = run_simulation(cmd, run_dir, timeout=args.timeout)
    record = {"grid": list(grid), "ranks": ranks, "returncode": res.returncode,
              "s_per_step": math.nan, "steps": None, "peak_rss_gb": math.nan, "solver": None,
              "error": None}
    if res.returncode not in (0, TRUNCATED):
        record["error"] = error_paragraph(res.stderr) or res.stderr[-500:]
        return record
    text = log_view.read_text(errors="replace") if log_view.exists() else ""
    step = parse_log_view(text)["events"].get("TSStep")
    if step and step["count"]:
        record["s_per_step"] = step["time_s"] / step["count"]
        record["steps"] = step["count"]
    record["solver"] = (res.summary or {}).get("linear_solver")
    peaks = [r["peak_rss_gb"] for r in collect(report_dir, ranks)]
    record["peak_rss_gb"] = sum(peaks)
    return record


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    terminate_on_sigterm()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs = []
    for grid in parse_grids(args.grids):
        for ranks in args.rank_counts:
            print(f"scaling: {grid_tag(grid)} on {ranks} rank(s), {args.steps} steps", flush=True)
            runs.append(one_run(args, grid, ranks, out))
    base = {tuple(r["grid"]): r["s_per_step"] for r in runs if r["ranks"] == min(args.rank_counts)}
    rows = []
    for r in runs:
        speedup = base.get(tuple(r["grid"]), math.nan) / r["s_per_step"]
        r["speedup"] = speedup
        rows.append((grid_tag(r["grid"]), 4 * r["grid"][0] * r["grid"][1], r["ranks"],
                     fmt(r["s_per_step"], ".3g"), fmt(speedup, ".2f"), fmt(r["peak_rss_gb"], ".3f"),
                     r["solver"] or "—", r["error"] or ""))
    text = "\n".join([
        f"# Scaling: {args.scene}, {args.steps} time steps per run", "",
        markdown_table(("grid", "unknowns", "ranks", "s/step", "speed-up", "peak RSS [GB, sum]",
                        "linear solver", "error"), rows), "",
        "s/step: PETSc TSStep time / steps (set-up and output excluded); speed-up against the "
        f"{min(args.rank_counts)}-rank run of the same grid; peak RSS summed over ranks (1 GB = 1e9 B)."])
    print(text)
    (out / "scaling.md").write_text(text + "\n")
    write_json(out / "scaling.json", {"scene": str(args.scene), "steps": args.steps, "runs": runs})
    return 0 if all(r["returncode"] in (0, TRUNCATED) for r in runs) else 3


if __name__ == "__main__":
    run_main(main)
