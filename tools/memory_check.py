#!/usr/bin/env python3
"""Peak memory of a granpetsc scene on a large grid: peak RSS per MPI rank and their sum.

Runs ``mpiexec -n RANKS memory_check.py --launch-rank ... -- granpetsc run SCENE ...`` for a few
time steps (PETSc ``-ts_max_steps``, default 3) on ``--grid`` (default 128x512).  Each rank's
process is started by a tiny launcher (this file) that waits for it with ``os.wait4`` and records
its peak resident set size (``ru_maxrss``, the kernel's high-water mark, i.e. VmHWM); with
``--method time`` (default when /usr/bin/time exists) the launcher also wraps the rank in
``/usr/bin/time -v`` and records its "Maximum resident set size".  The sum over ranks is compared
with ``--target-gb`` (default 2 GB = 2e9 bytes) and reported as met / not met.

Example::

    .venv/bin/python tools/memory_check.py                       # 128x512, 2 ranks, 3 steps
    .venv/bin/python tools/memory_check.py --grid 4x16 --steps 2 --out /tmp/mem   # functional check

Exit code: 0 target met, 1 not met, 3 the simulation failed (no verdict).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import signal
import sys
from pathlib import Path

try:  # run as a script (tools/ on sys.path) or imported as tools.memory_check
    from _simrun import (add_common_arguments, run_main, error_paragraph, fmt, grid_set, grid_tag,
                         markdown_table, parse_grid, run_command, run_simulation, split_petsc,
                         terminate_on_sigterm, write_json)
except ImportError:  # pragma: no cover
    from tools._simrun import (add_common_arguments, run_main, error_paragraph, fmt, grid_set, grid_tag,
                               markdown_table, parse_grid, run_command, run_simulation, split_petsc,
                               terminate_on_sigterm, write_json)

LAUNCH_FLAG = "--launch-rank"
GNU_TIME = "/usr/bin/time"
GB = 1e9
_TIME_RE = re.compile(r"Maximum resident set size \(kbytes\):\s*(\d+)")


# ----------------------------------------------------------------------------- per-rank launcher


def _rank_from_env() -> int:
    for var in ("OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK", "MV2_COMM_WORLD_RANK"):
        value = os.environ.get(var, "")
        if value.isdigit():
            return int(value)
    return 0


def launch_rank(argv) -> int:
    """``--launch-rank REPORT_DIR METHOD -- CMD...``: run CMD, write REPORT_DIR/rank<N>.json.

    Runs under mpiexec, one per rank; CMD inherits the MPI environment.  Returns CMD's exit code.
    """
    try:
        report_dir, method, sep, *cmd = argv
    except ValueError:
        print(f"usage: memory_check.py {LAUNCH_FLAG} REPORT_DIR METHOD -- CMD...", file=sys.stderr)
        return 2
    if sep != "--" or not cmd:
        print(f"usage: memory_check.py {LAUNCH_FLAG} REPORT_DIR METHOD -- CMD...", file=sys.stderr)
        return 2
    rank = _rank_from_env()
    report_dir = Path(report_dir)
    time_file = report_dir / f"time.rank{rank}.txt"
    if method == "time":
        cmd = [GNU_TIME, "-v", "-o", str(time_file), *cmd]
    pid = os.posix_spawnp(cmd[0], cmd, os.environ)

    def forward(signum, _frame):
        try:
            os.kill(pid, signum)
        except ProcessLookupError:
            pass

    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, forward)
    while True:
        try:
            _, status, usage = os.wait4(pid, 0)
            break
        except InterruptedError:  # pragma: no cover (PEP 475 retries; kept for safety)
            continue
    code = os.waitstatus_to_exitcode(status)
    record = {"rank": rank, "host": os.uname().nodename, "method": method,
              "exit_code": code, "ru_maxrss_kb": usage.ru_maxrss, "time_v_maxrss_kb": None}
    if method == "time":
        m = _TIME_RE.search(time_file.read_text(errors="replace")) if time_file.exists() else None
        record["time_v_maxrss_kb"] = int(m.group(1)) if m else None
    (report_dir / f"rank{rank}.json").write_text(json.dumps(record) + "\n")
    # /usr/bin/time passes the child's code through; a signal death becomes 128+N like a shell.
    return code if code >= 0 else 128 - code


# ----------------------------------------------------------------------------- driver


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="memory_check.py", description=__doc__.split("\n\n")[0]
                                + ". Peak RSS per rank and the sum, against a target.",
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_common_arguments(p, out_default="out/memory_check")
    p.add_argument("--grid", default="128x512", help="grid NRxNZ")
    p.add_argument("--steps", type=int, default=3, help="time steps (-ts_max_steps)")
    p.add_argument("--target-gb", type=float, default=2.0, help="target for the sum over ranks [GB = 1e9 B]")
    p.add_argument("--method", choices=("auto", "time", "rusage"), default="auto",
                   help="'time': /usr/bin/time -v per rank (and wait4); 'rusage': os.wait4 ru_maxrss only; "
                        "'auto': time if /usr/bin/time exists")
    p.add_argument("--timeout", type=float, default=None, help="timeout of the run [s] (default none)")
    return p


def collect(report_dir, ranks) -> list[dict]:
    """The per-rank records of a finished run (missing ranks as records with None)."""
    out = []
    for rank in range(ranks):
        path = Path(report_dir) / f"rank{rank}.json"
        try:
            rec = json.loads(path.read_text())
        except (OSError, ValueError):
            rec = {"rank": rank, "ru_maxrss_kb": None, "time_v_maxrss_kb": None, "exit_code": None}
        kb = [v for v in (rec.get("time_v_maxrss_kb"), rec.get("ru_maxrss_kb")) if v]
        rec["peak_rss_gb"] = max(kb) * 1024 / GB if kb else math.nan
        out.append(rec)
    return out


def main(argv=None) -> int:
    """Run the check; see the module docstring for the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == LAUNCH_FLAG:
        return launch_rank(argv[1:])
    args = build_parser().parse_args(argv)
    terminate_on_sigterm()
    grid = parse_grid(args.grid)
    method = args.method
    if method == "auto":
        method = "time" if os.access(GNU_TIME, os.X_OK) else "rusage"
    if method == "time" and not os.access(GNU_TIME, os.X_OK):
        print(f"error: {GNU_TIME} missing (apt-get install time) — use --method rusage", file=sys.stderr)
        return 2
    out = Path(args.out)
    run_dir = out / f"run_{grid_tag(grid)}_n{args.ranks}"
    report_dir = (run_dir / "rss").resolve()
    if report_dir.exists():
        shutil.rmtree(report_dir)
    report_dir.mkdir(parents=True)
    wrapper = [sys.executable, str(Path(__file__).resolve()), LAUNCH_FLAG, str(report_dir), method, "--"]
    cmd = run_command(args.granpetsc, args.scene, run_dir, sets=[*args.set, grid_set(grid)],
                      petsc=["-ts_max_steps", str(args.steps), *split_petsc(args.petsc)],
                      ranks=args.ranks, mpiexec=args.mpiexec, wrapper=wrapper)
    print(f"memory check: grid {grid_tag(grid)} on {args.ranks} rank(s), {args.steps} steps, method {method}",
          flush=True)
    res = run_simulation(cmd, run_dir, timeout=args.timeout)
    ranks = collect(report_dir, args.ranks)
    peaks = [r["peak_rss_gb"] for r in ranks]
    total = sum(peaks) if all(math.isfinite(p) for p in peaks) else math.nan
    s = res.summary or {}
    ok_run = res.returncode in (0, 4)   # 4: -ts_max_steps ended the run, as asked
    met = ok_run and math.isfinite(total) and total < args.target_gb
    verdict = ("met" if met else "not met") if ok_run and math.isfinite(total) else "no verdict (run failed)"
    rows = [(r["rank"], fmt(r.get("time_v_maxrss_kb")), fmt(r.get("ru_maxrss_kb")),
             fmt(r["peak_rss_gb"], ".3f"), fmt(r.get("exit_code"))) for r in ranks]
    rows.append(("sum", "", "", fmt(total, ".3f"), ""))
    md = [f"# Memory check: {args.scene}", "",
          f"Grid {grid_tag(grid)} ({grid[0] * grid[1]} cells, {4 * grid[0] * grid[1]} unknowns), "
          f"{args.ranks} rank(s), -ts_max_steps {args.steps}; run exit {res.returncode}, status "
          f"{s.get('status', '—')}, {s.get('steps', '—')} steps, wall {fmt(res.wall_process_s, '.1f')} s.",
          "", markdown_table(("rank", "time -v maxRSS [kB]", "wait4 ru_maxrss [kB]", "peak RSS [GB]", "exit"),
                             rows), "",
          f"Peak RSS summed over ranks: {fmt(total, '.3f')} GB (1 GB = 1e9 B); max per rank "
          f"{fmt(max(peaks) if peaks else math.nan, '.3f')} GB. Target < {args.target_gb:g} GB: **{verdict}**."]
    if not ok_run:
        md += ["", f"Run failed: {error_paragraph(res.stderr) or res.stderr[-1500:]}"
               + (" (timed out)" if res.timed_out else "")]
    text = "\n".join(md) + "\n"
    print(text)
    out.mkdir(parents=True, exist_ok=True)
    (out / "memory_check.md").write_text(text)
    write_json(out / "memory_check.json", {
        "scene": str(args.scene), "grid": list(grid), "ranks": args.ranks, "steps": args.steps,
        "method": method, "run": res.to_dict(), "status": s.get("status"), "steps_run": s.get("steps"),
        "per_rank": ranks, "sum_gb": total, "target_gb": args.target_gb, "verdict": verdict})
    if not ok_run:
        return 3
    return 0 if met else 1


if __name__ == "__main__":
    run_main(main)
