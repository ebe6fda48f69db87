"""``granpetsc sweep``: the command (argument parsing lives in :mod:`granpetsc.cli`).

Exit codes: 0 every point done, 2 invalid sweep or point (nothing run), 3 some point failed
(the others ran; rerun with --retry-failed), 4 some point stopped at its numerics.wall_time_limit_s
(rerun to continue it), 130/143 interrupted (rerun to continue).
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

from granpetsc.errors import EXIT_TRUNCATED, InputError, Interrupted

USAGE = ("granpetsc sweep SWEEP.yaml -o DIR [--jobs N] [--point I] [--slurm] [--retry-failed] | "
         "granpetsc sweep collect DIR | granpetsc sweep status DIR")


def _world_size() -> int:
    for var in ("OMPI_COMM_WORLD_SIZE", "PMIX_SIZE", "PMI_SIZE"):
        value = os.environ.get(var)
        if value and value.isdigit():
            return int(value)
    return 1


def _cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def add_parser(sub, parser_class):
    """The ``sweep`` sub-command of the granpetsc parser."""
    p = sub.add_parser(
        "sweep", help="run, collect or inspect a parameter sweep",
        description="Run every point of SWEEP.yaml (a scene, dotted scene keys with value lists, "
        "mode product|zip, ranks_per_run) into DIR, one OUTDIR per point named by a hash of its "
        "resolved scene; rerunning skips done points, resumes interrupted ones, retries failed ones "
        "only with --retry-failed. Under `mpiexec -n K` the points run on groups of ranks_per_run "
        "ranks. `sweep collect DIR` writes DIR/table.csv and DIR/sweep.nc; `sweep status DIR` "
        "prints done / running / failed / to do.", usage=USAGE)
    p.add_argument("target", nargs="+", metavar="SWEEP.yaml | collect DIR | status DIR")
    p.add_argument("-o", "--outdir", metavar="DIR", help="sweep directory (required to run)")
    p.add_argument("--jobs", type=int, metavar="N",
                   help="concurrent runs (default: cores / ranks_per_run)")
    p.add_argument("--point", type=int, metavar="I", help="run only point I (0-based), on these ranks")
    p.add_argument("--slurm", action="store_true",
                   help="write DIR/sweep.sbatch (a SLURM job array of --point tasks); run nothing")
    p.add_argument("--retry-failed", action="store_true", help="rerun the points that failed")
    return p


def cmd_sweep(args, out=None, err=None) -> int:
    """Dispatch ``granpetsc sweep ...``."""
    out = out or (lambda text: print(text, flush=True))
    err = err or sys.stderr
    target = args.target
    if target[0] in ("collect", "status") and len(target) == 2 and not target[0].endswith(".yaml"):
        from . import collect

        if target[0] == "collect":
            collect.state.read_manifest(target[1])
            return collect.collect(target[1], out=out)
        return collect.status(target[1], out=out)
    if len(target) != 1:
        raise InputError(f"unexpected arguments {' '.join(target[1:])!r}. Usage: {USAGE}")
    if not args.outdir or not args.outdir.strip():
        raise InputError(f"granpetsc sweep {target[0]} needs the sweep directory: add -o DIR. "
                         f"Usage: {USAGE}")
    return run_sweep(target[0], Path(args.outdir), jobs=args.jobs, point=args.point,
                     slurm=args.slurm, retry_failed=args.retry_failed, out=out, err=err)


def run_sweep(sweep_file, directory, jobs=None, point=None, slurm=False, retry_failed=False,
              out=print, err=sys.stderr) -> int:
    from . import collect, runner, state
    from .spec import load_sweep, validate_points

    t0 = time.perf_counter()
    size = _world_size()
    sweep = load_sweep(sweep_file)
    if point is not None and not 0 <= point < len(sweep.points):
        raise InputError(f"--point {point} is not a point of {sweep_file!r}, which has "
                         f"{len(sweep.points)} (0 to {len(sweep.points) - 1}).")
    if jobs is not None and jobs < 1:
        raise InputError(f"--jobs must be at least 1, got {jobs}.")
    comm = None
    if size > 1 or point is not None:
        from granpetsc.cli import _agree
        from granpetsc.petsc_options import petsc

        petsc()
        from mpi4py import MPI

        comm = MPI.COMM_WORLD
        ranks = comm.size if point is not None else sweep.ranks_per_run
        _agree(comm, lambda: validate_points(sweep, ranks=ranks))
        rank = comm.rank
    else:
        validate_points(sweep)
        rank = 0
    if rank == 0:
        directory.mkdir(parents=True, exist_ok=True)
        state.write_manifest(directory, sweep)
    if comm is not None:
        comm.Barrier()
    if slurm:
        if rank == 0:
            path = runner.write_sbatch(sweep, directory, sweep_file)
            out(f"wrote {path}: a SLURM job array of {len(sweep.points)} tasks "
                f"({sweep.ranks_per_run} rank(s) each). Submit it with\n  sbatch {path}\n"
                f"then watch it with `granpetsc sweep status {directory}` and collect with "
                f"`granpetsc sweep collect {directory}`.")
        return 0
    validated = time.perf_counter() - t0
    if point is not None:
        p = sweep.points[point]
        st = state.point_state(directory, p.hash)[0] if rank == 0 else None
        st = comm.bcast(st, root=0)
        if st == "done" or (st == "failed" and not retry_failed) or st == "running":
            if rank == 0:
                out(f"point {point} ({p.label()}) is {st}: nothing to do"
                    + (" (add --retry-failed to rerun it)" if st == "failed" else ""))
            return 0 if st != "failed" else 3
        record = runner.run_point_here(sweep, p, directory, comm)
        if rank == 0:
            out(f"point {point} ({p.label()}): {record.get('status')} in {record.get('wall_s', 0):.1f} s "
                f"-> {directory / p.dirname}")
        if record.get("exit_code") == EXIT_TRUNCATED:   # stopped at its wall-time limit
            return EXIT_TRUNCATED
        return 0 if record.get("status") == "done" else 3
    if comm is not None:
        timing = runner.run_groups(sweep, directory, comm, retry_failed=retry_failed, stream=err)
    else:
        if jobs is None:
            jobs = max(1, _cores() // sweep.ranks_per_run)
        try:
            timing = runner.run_local(sweep, directory, jobs, retry_failed=retry_failed, stream=err)
        except Interrupted as exc:
            err.write(f"granpetsc: sweep interrupted by {exc.signal_name}; the runs in flight were "
                      "stopped (their state saved where the model can). Rerun the same command to "
                      "continue.\n")
            return exc.exit_code
    if rank != 0:
        return 0
    collect.write_table(directory)
    try:
        collect.write_dataset(directory)
        nc = ", sweep.nc"
    except ImportError:
        nc = " (sweep.nc not written: python3-xarray is not installed)"
    wall = time.perf_counter() - t0
    runs = sum(timing["run_walls_s"])
    jobs_used = timing["jobs"]
    ideal = runs / jobs_used if jobs_used else 0.0
    overhead = (wall - ideal) / ideal if ideal > 0 else None
    record = {"wall_s": wall, "validation_s": validated, "runs": timing["ran"],
              "run_walls_sum_s": runs, "jobs": jobs_used, "overhead_rel": overhead,
              "resume_supported": timing["resume_supported"]}
    from granpetsc.io.atomic import write_json

    write_json(directory / "sweep_timing.json", record)
    counts = {s: 0 for s in state.STATES}
    limited = 0
    for st, info in state.states(directory, sweep.points).values():
        counts[st] += 1
        limited += bool(info.get("wall_limited"))
    out(f"sweep {sweep_file}: {counts['done']} done, {counts['failed']} failed, {counts['todo']} to do, "
        f"{counts['running']} running elsewhere; wrote {directory / 'table.csv'}{nc}")
    if timing["ran"]:
        out(f"wall time {wall:.1f} s for {timing['ran']} run(s) of {runs:.1f} s in total on "
            f"{jobs_used} job(s) (validation {validated:.2f} s"
            + (f"; overhead {100 * overhead:.1f} % over runs / jobs" if overhead is not None else "")
            + ")")
    if counts["failed"]:
        out(f"{counts['failed']} point(s) failed: see `granpetsc sweep status {directory}`; rerun "
            "with --retry-failed to run them again.")
        return 3
    if limited:
        out(f"{limited} point(s) stopped at numerics.wall_time_limit_s: rerun the same command "
            "(with the same or another limit) to continue them from their checkpoints.")
        return EXIT_TRUNCATED
    return 0


def timing_of(directory) -> dict:
    """DIR/sweep_timing.json of the last sweep run."""
    return json.loads((Path(directory) / "sweep_timing.json").read_text())

main = cmd_sweep
