#!/usr/bin/env python3
"""Sweep overhead (issue 10's speed line): ``granpetsc sweep SWEEP -o DIR --jobs N``, ``--repeat``
times, each into a fresh DIR; printed per sweep: the load average before it, the sweep's wall
time, the sum of its runs' wall times (each the whole ``granpetsc run`` process, as the sweep
measures it), the validation time and the overhead (wall − runs / jobs) / (runs / jobs), all
from DIR/sweep_timing.json; then the median and range.

``--baseline TREE`` (a checkout with its own ``.venv``, e.g. ``git worktree add /work/base REV
&& make -C /work/base install``) runs TREE's sweep alternately with this checkout's, so that both
see the same machine. Time on a quiet machine: the 2 runs of a 2-job sweep use both cores.

Example::

    .venv/bin/python tools/sweep_overhead.py --repeat 5 --baseline /work/base
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import tempfile
from pathlib import Path

from speed_against_baseline import environment

ROOT = Path(__file__).resolve().parents[1]


def one_sweep(tree: Path, sweep: Path, jobs: int) -> dict:
    """sweep_timing.json of one fresh sweep run by ``tree``'s granpetsc, plus the load before."""
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="granpetsc-sweep-overhead-") as tmp:
        out = Path(tmp) / "sweep"
        cmd = [str(tree / ".venv/bin/granpetsc"), "sweep", str(sweep), "-o", str(out),
               "--jobs", str(jobs)]
        subprocess.run(cmd, check=True, env=environment(), cwd=tmp,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        timing = json.loads((out / "sweep_timing.json").read_text())
    return {**timing, "load": load}


def line(side: str, t: dict) -> str:
    return (f"{side:9s} load {t['load']:.2f}  wall {t['wall_s']:6.2f} s  runs {t['run_walls_sum_s']:6.2f} s"
            f"  validation {t['validation_s']:.2f} s  overhead {100 * t['overhead_rel']:.2f} %")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sweep", type=Path, default=ROOT / "configs/sweeps/smoke_4x4.yaml")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--baseline", type=Path, help="a checkout with its own .venv, run alternately")
    args = ap.parse_args(argv)
    sides = [("this", ROOT)] + ([("baseline", args.baseline.resolve())] if args.baseline else [])
    results = {side: [] for side, _ in sides}
    for _ in range(args.repeat):
        for side, tree in sides:
            t = one_sweep(tree, args.sweep.resolve(), args.jobs)
            results[side].append(t)
            print(line(side, t), flush=True)
    for side, runs in results.items():
        o = sorted(100 * t["overhead_rel"] for t in runs)
        v = sorted(t["validation_s"] for t in runs)
        print(f"{side}: overhead median {statistics.median(o):.2f} % ({o[0]:.2f}–{o[-1]:.2f} %), "
              f"validation {v[0]:.2f}–{v[-1]:.2f} s over {len(runs)} sweeps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
