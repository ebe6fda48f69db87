#!/usr/bin/env python3
"""Speed of this checkout against a baseline checkout (issue 8: the code at afeea4e), job by job.

Each job runs on the baseline and on this checkout one right after the other, ``--repeat`` times,
as ``granpetsc run`` subprocesses; printed per run: the process time, ``wall_time_s`` of
summary.json (the run itself: start-up imports and the PNGs excluded), the load average, steps,
residuals, Jacobians, cycles, status and T0* at the base; then per job the medians and their
ratio. The jobs (scenes in ``tools/scenes/``):

- ``main``: the main scene of afeea4e (8×32, ``ts_rtol`` 1e-3, ``periodic_tol`` 1e-3), 1 rank,
  and on 2 ranks (this checkout only: the baseline's 2-rank time is not a target);
- ``column``: the PEPT column 2×120, lid at 60 d, steady: the baseline marches it
  (``-ts_adapt_dt_max 20``, ``periodic_tol`` 1e-10), this checkout solves it
  (``walls.base.base_pressure=local``, the wall pressure the baseline's richman wall used).

The baseline is a checkout with its own ``.venv`` (``git worktree add /work/baseline afeea4e &&
make -C /work/baseline install``). Time on a quiet machine (2 cores, Open MPI busy-polls): the
load average is printed beside every run so that a disturbed one shows.

Example::

    .venv/bin/python tools/speed_against_baseline.py --baseline /work/baseline --repeat 3
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENES = Path(__file__).resolve().parent / "scenes"
MAIN = SCENES / "nmr_38hz_afeea4e.yaml"
COLUMN = SCENES / "pept_column_2x120.yaml"


def environment():
    env = dict(os.environ, PETSC_DIR=os.environ.get("PETSC_DIR", "/usr/lib/petsc"),
               OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")
    return env


def jobs(baseline: Path):
    """(job, side, ranks, command without -o) of every run, in the order they alternate."""
    base, here = baseline / ".venv/bin/granpetsc", ROOT / ".venv/bin/granpetsc"
    no_plots = ["--set", "output.plots=false"]
    return [
        ("main", "baseline", 1, [str(base), "run", str(MAIN)]),
        ("main", "this", 1, [str(here), "run", str(MAIN), *no_plots]),
        ("main 2 ranks", "this", 2, [str(here), "run", str(MAIN), *no_plots]),
        ("column", "baseline", 1, [str(base), "run", str(COLUMN), "-ts_adapt_dt_max", "20"]),
        ("column", "this", 1, [str(here), "run", str(COLUMN), *no_plots,
                               "--set", "walls.base.base_pressure=local"]),
    ]


def run_once(command, ranks, outdir: Path):
    """Run ``command`` -o ``outdir`` on ``ranks`` ranks; return the measured record."""
    shutil.rmtree(outdir, ignore_errors=True)
    launch = ["mpiexec", "-n", str(ranks)] if ranks > 1 else []
    load = os.getloadavg()[0]
    start = time.perf_counter()
    proc = subprocess.run([*launch, *command, "-o", str(outdir)], capture_output=True, text=True,
                          env=environment())
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"error: {' '.join(command)} exited with {proc.returncode}:\n"
                         f"{proc.stderr[-2000:]}")
    s = json.loads((outdir / "summary.json").read_text())
    return {"process_s": elapsed, "wall_time_s": s["wall_time_s"], "load": load,
            "steps": s["steps"], "residuals": s["function_evaluations"],
            "jacobians": s.get("jacobian_evaluations"), "cycles": s.get("cycles_run"),
            "status": s["status"], "T0_star": s["base"]["T_star"]}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", type=Path, required=True,
                        help="checkout of the baseline commit with its own .venv")
    parser.add_argument("--repeat", type=int, default=3, help="runs of every job and side")
    parser.add_argument("--out", type=Path, default=None, help="keep the runs here (default: a "
                        "temporary directory) and write speed.json")
    args = parser.parse_args(argv)
    if not (args.baseline / ".venv/bin/granpetsc").exists():
        parser.error(f"{args.baseline}/.venv/bin/granpetsc not found: make -C {args.baseline} "
                     "install first")
    out = args.out or Path(tempfile.mkdtemp(prefix="speed_"))
    out.mkdir(parents=True, exist_ok=True)
    records = {}
    for k in range(args.repeat):
        for job, side, ranks, command in jobs(args.baseline):
            tag = f"{job.replace(' ', '_')}_{side}_{k}"
            rec = run_once(command, ranks, out / tag)
            records.setdefault((job, side), []).append(rec)
            print(f"{job:13s} {side:8s} run {k}: process {rec['process_s']:6.2f} s  wall_time_s "
                  f"{rec['wall_time_s']:6.2f}  load {rec['load']:.2f}  steps {rec['steps']}  "
                  f"residuals {rec['residuals']}  Jacobians {rec['jacobians']}  cycles "
                  f"{rec['cycles']}  {rec['status']}  T0* {rec['T0_star']:.8g}", flush=True)
    print("\n| job | baseline wall_time_s [process] | this | ratio |\n|---|---|---|---|")
    median = {key: {m: statistics.median(r[m] for r in recs) for m in ("wall_time_s", "process_s")}
              for key, recs in records.items()}
    for job in ("main", "main 2 ranks", "column"):
        here = median.get((job, "this"))
        base = median.get((job, "baseline")) or (median[("main", "this")] if job == "main 2 ranks"
                                                  else None)
        label = "this, 1 rank" if job == "main 2 ranks" else "baseline"
        ratio = base["wall_time_s"] / here["wall_time_s"]
        print(f"| {job} | {label}: {base['wall_time_s']:.2f} s [{base['process_s']:.2f} s] | "
              f"{here['wall_time_s']:.2f} s [{here['process_s']:.2f} s] | {ratio:.1f}× "
              f"[{base['process_s'] / here['process_s']:.1f}×] |")
    (out / "speed.json").write_text(json.dumps(
        {f"{job}|{side}": recs for (job, side), recs in records.items()}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
