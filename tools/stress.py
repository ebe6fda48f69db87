#!/usr/bin/env python3
"""Stability matrix of a granpetsc scene: run ≥ 24 variants and classify how each one ends.

The variants override the scene (default configs/nmr_38hz.yaml) with ``--set``: grain-grain
restitution e ∈ {0.3, 0.6, 0.9, 1.0} (``grains.restitution``; the walls are kept), loading
``grains.count`` from a few grains to the most that fit under the lid (5, 20, 110, 145; 300 is
over-full and must be rejected as invalid input), drive Γ = a0 ω²/g from 2 to 50 (set as
``forcing.amplitude`` = Γ g/ω², ω = 2π f, f from the scene, 38.2 Hz), coarse and fine grids
(4x16, 8x32), and a few cycles (``--cycles``, default 2).  The matrix is not full factorial: it
crosses the extremes (see ``--list``).

Each variant runs as ``mpiexec -n RANKS granpetsc run`` with a timeout and is classified:

========== ===============================================================================
finished   exit 0 (the summary.json status is shown)
failed     exit 3, the solver gave up cleanly (its one-paragraph reason is shown)
invalid    exit 2, the scene was rejected (reason shown)
crashed    any other exit code, a Python traceback on stderr, exit 0 without summary.json,
           NaN (null) in summary.json, or NaN in result.h5 — these are bugs
timeout    killed after ``--timeout`` seconds
========== ===============================================================================

Besides the class, each run gets sanity warnings (not counted as crashes unless ``--strict``):
grains.initial differing from grains.count by more than 0.1 % (the initial state does not hold the
requested grains), grain drift above 1e-8, energy-budget imbalance above 25 %, and Python warnings
(e.g. numpy "invalid value" = NaN in the residual) on stderr.

Writes OUT/stress.md and OUT/stress.json (runs in OUT/runs/<variant>); exit code 1 if any variant
crashed (with ``--strict``: or has a warning), else 0.  ``--quick`` runs 4 variants for a smoke check.

Example::

    .venv/bin/python tools/stress.py --out out/stress                # the full matrix (long)
    .venv/bin/python tools/stress.py --quick --cycles 1 --out /tmp/stress
"""

from __future__ import annotations

import argparse
import fnmatch
import math
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

try:  # run as a script (tools/ on sys.path) or imported as tools.stress
    from _simrun import (add_common_arguments, run_main, error_paragraph, fmt, grid_set, grid_tag,
                         kill_active, markdown_table, null_in_numeric_lists, resolve_scene,
                         run_command, run_simulation, runtime_warnings, split_petsc,
                         terminate_on_sigterm, traceback_text, write_json)
except ImportError:  # pragma: no cover
    from tools._simrun import (add_common_arguments, run_main, error_paragraph, fmt, grid_set, grid_tag,
                               kill_active, markdown_table, null_in_numeric_lists, resolve_scene,
                               run_command, run_simulation, runtime_warnings, split_petsc,
                               terminate_on_sigterm, traceback_text, write_json)

G = 9.81  # m/s², as granpetsc's sine forcing
COARSE, FINE = (4, 16), (8, 32)
CLASSES = ("finished", "failed", "invalid", "timeout", "crashed")
#: summary.json entries that must be finite numbers in a finished run (null there = NaN).
REQUIRED_FINITE = ("wall_time_s", "steps", "grains.initial", "grains.final", "grains.relative_drift",
                   "sound_speed_star_mean", "base.T_star", "base.phi", "base.heat_flux")


@dataclass
class Variant:
    """One scene variant; ``restitution`` None keeps the scene's grain restitution."""

    name: str
    restitution: float | None
    count: int
    gamma: float
    grid: tuple
    expect: str | None = None

    def amplitude(self, frequency) -> float:
        """a0 [m] giving Γ = a0 ω²/g at ``frequency`` [Hz]."""
        return self.gamma * G / (2.0 * math.pi * frequency) ** 2

    def sets(self, frequency, cycles) -> list[str]:
        out = []
        if self.restitution is not None:
            out.append(f"grains.restitution={self.restitution:g}")
        out += [f"grains.count={self.count}", f"forcing.amplitude={self.amplitude(frequency):.6g}",
                grid_set(self.grid), f"numerics.cycles={cycles}", f"numerics.min_cycles={cycles}"]
        return out


def _v(e, n, gamma, grid, expect=None, tag="") -> Variant:
    es = "eScene" if e is None else f"e{e:g}"
    return Variant(f"{es}_N{n}_G{gamma:g}_{grid_tag(grid)}{tag}", e, n, gamma, tuple(grid), expect)


def build_matrix() -> list[Variant]:
    """The 27 variants: extremes of e × Γ × loading on the coarse grid, corners on the fine grid."""
    m = []
    # A: every restitution at both drive extremes, thesis loading, coarse grid (8)
    m += [_v(e, 110, g, COARSE) for e in (0.3, 0.6, 0.9, 1.0) for g in (2, 50)]
    # B: loading extremes × drive extremes × restitution extremes, coarse grid (8)
    m += [_v(e, n, g, COARSE) for n in (5, 145) for g in (2, 50) for e in (0.3, 1.0)]
    # C: restitution × drive corners on the fine grid (4), loading extremes at Γ = 50 (2)
    m += [_v(e, 110, g, FINE) for e in (0.3, 1.0) for g in (2, 50)]
    m += [_v(0.9, 5, 50, FINE), _v(0.6, 145, 50, FINE)]
    # D: the thesis scene itself (Γ = 8.8, scene's e = 0.68) on both grids (2), intermediate cases (2)
    m += [_v(None, 110, 8.8, COARSE), _v(None, 110, 8.8, FINE)]
    m += [_v(0.9, 20, 20, COARSE), _v(0.6, 20, 5, FINE)]
    # E: over-full cell (packing > random close packing): must be rejected as invalid input (1)
    m += [_v(0.6, 300, 8.8, COARSE, expect="invalid")]
    return m


def quick_matrix() -> list[Variant]:
    """4 variants for a smoke check: thesis scene, two extreme corners, one invalid."""
    return [_v(None, 110, 8.8, COARSE), _v(1.0, 5, 50, COARSE), _v(0.3, 145, 2, COARSE),
            _v(0.6, 300, 8.8, COARSE, expect="invalid")]


# ----------------------------------------------------------------------------- classification


def _lookup(d, dotted):
    for part in dotted.split("."):
        if not isinstance(d, dict) or part not in d:
            return KeyError
        d = d[part]
    return d


def summary_problems(summary) -> list[str]:
    """Reasons a finished run's summary.json shows NaN (granpetsc writes NaN/inf as null)."""
    problems = []
    for key in REQUIRED_FINITE:
        v = _lookup(summary, key)
        if v is None:
            problems.append(f"{key} is null (NaN)")
    budget = summary.get("energy_budget")
    if isinstance(budget, dict):
        problems += [f"energy_budget.{k} is null (NaN)" for k, v in budget.items() if v is None]
    nulls = null_in_numeric_lists(summary)
    if nulls:
        problems.append(f"null (NaN) in {len(nulls)} list entries, e.g. {', '.join(nulls[:3])}")
    return problems


def h5_nonfinite(path) -> list[str]:
    """Datasets of result.h5 holding NaN/inf (``[]`` if none or if h5py is missing)."""
    try:
        import h5py
        import numpy as np
    except ImportError:
        return []
    bad = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "fc" and obj.size:
            if not np.all(np.isfinite(obj[()])):
                bad.append(name)

    try:
        with h5py.File(path, "r") as f:
            f.visititems(visit)
    except OSError as exc:
        return [f"unreadable ({exc})"]
    return bad


def classify(res) -> tuple[str, str]:
    """(class, reason) of a RunResult; see the module docstring."""
    tb = traceback_text(res.stderr)
    if res.timed_out:
        return "timeout", "killed after the timeout"
    rc = res.returncode
    if tb:
        return "crashed", f"exit {rc}; traceback: " + " | ".join(tb.splitlines()[-3:])
    if rc == 0:
        if res.summary is None:
            return "crashed", res.summary_problem or "exit 0 but no summary.json"
        problems = []
        if res.summary_nonfinite:
            problems.append("NaN/Infinity literal at " + ", ".join(res.summary_nonfinite[:3]))
        problems += summary_problems(res.summary)
        h5 = Path(res.outdir) / "result.h5"
        if h5.exists():
            bad = h5_nonfinite(h5)
            if bad:
                problems.append(f"NaN in result.h5: {', '.join(bad[:4])}")
        else:
            problems.append("exit 0 but no result.h5")
        if problems:
            return "crashed", "; ".join(problems)
        return "finished", ""
    if rc == 3:
        return "failed", error_paragraph(res.stderr) or res.stderr.strip()[-800:]
    if rc == 2:
        return "invalid", error_paragraph(res.stderr) or res.stderr.strip()[-800:]
    para = error_paragraph(res.stderr) or res.stderr.strip()[-800:]
    return "crashed", f"exit {rc}: {para}"


def sanity_warnings(variant, res) -> list[str]:
    """Suspicious but not fatal facts of a run (see the module docstring)."""
    out = []
    s = res.summary or {}
    grains = s.get("grains") or {}
    initial = grains.get("initial")
    if isinstance(initial, (int, float)) and variant.count:
        rel = abs(initial - variant.count) / variant.count
        if rel > 1e-3:
            out.append(f"grains.initial = {initial:.4g} but grains.count = {variant.count} ({rel:.1%} off)")
    drift = grains.get("relative_drift")
    if isinstance(drift, (int, float)) and drift > 1e-8:
        out.append(f"grain drift {drift:.2g}")
    budget = s.get("energy_budget")
    imb = budget.get("imbalance_rel") if isinstance(budget, dict) else None
    if isinstance(imb, (int, float)) and abs(imb) > 0.25:
        out.append(f"energy imbalance {imb:.2g}")
    warns = runtime_warnings(res.stderr)
    if warns:
        out.append(f"{len(warns)} Python warning(s) on stderr, first: {warns[0]}")
    return out


# ----------------------------------------------------------------------------- driver


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="stress.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_common_arguments(p, out_default="out/stress")
    p.add_argument("--cycles", type=int, default=2, help="numerics.cycles (and min_cycles) of every variant")
    p.add_argument("--timeout", type=float, default=300.0, help="per-variant timeout [s]")
    p.add_argument("--jobs", type=int, default=1, help="variants run at once (each uses --ranks cores)")
    p.add_argument("--quick", action="store_true", help="only 4 variants (smoke check)")
    p.add_argument("--only", action="append", default=[], metavar="PATTERN",
                   help="run only variants whose name matches this glob (repeatable)")
    p.add_argument("--frequency", type=float, default=None,
                   help="drive frequency [Hz] for Γ -> a0 (default: the scene's forcing.frequency)")
    p.add_argument("--list", action="store_true", help="print the matrix and exit")
    p.add_argument("--strict", action="store_true", help="exit 1 also when a run has sanity warnings")
    return p


def _row(v, frequency, rec):
    s = rec.get("summary") or {}
    budget = s.get("energy_budget") if isinstance(s.get("energy_budget"), dict) else {}
    note = "; ".join(x for x in (rec["reason"], *(f"WARNING {w}" for w in rec["warnings"])) if x)
    if v.expect and rec["class"] != v.expect:
        note = f"(expected {v.expect}) {note}"
    if len(note) > 400:
        note = note[:397] + "..."
    return (v.name, fmt(v.restitution) if v.restitution is not None else "scene", v.count,
            fmt(v.gamma), fmt(v.amplitude(frequency) * 1e3, ".3g"), grid_tag(v.grid), rec["class"],
            s.get("status", "—"), fmt(rec["returncode"]), fmt(s.get("steps")), fmt(s.get("cycles_run")),
            fmt(rec["wall_process_s"], ".1f"), fmt((s.get("grains") or {}).get("relative_drift"), ".1e"),
            fmt(budget.get("imbalance_rel"), ".2g"), note)


HEADER = ("variant", "e", "N", "Γ", "a0 [mm]", "grid", "class", "status", "exit", "steps", "cycles",
          "wall [s]", "grain drift", "imbalance", "reason / note")


def main(argv=None) -> int:
    """Run the matrix; 1 if any variant crashed, else 0."""
    args = build_parser().parse_args(argv)
    terminate_on_sigterm()
    matrix = quick_matrix() if args.quick else build_matrix()
    if args.only:
        matrix = [v for v in matrix if any(fnmatch.fnmatch(v.name, pat) for pat in args.only)]
    frequency = args.frequency
    if frequency is None:
        forcing = resolve_scene(args.granpetsc, args.scene, args.set).get("forcing", {})
        frequency = float(forcing.get("frequency") or 38.2)
    if args.list:
        for v in matrix:
            print(f"{v.name:28s} " + " ".join(f"--set {s}" for s in v.sets(frequency, args.cycles)))
        print(f"{len(matrix)} variants")
        return 0
    if args.jobs * args.ranks > 2:
        print(f"warning: {args.jobs} jobs x {args.ranks} ranks on a 2-core machine oversubscribes; "
              "wall times and timeouts will suffer", file=sys.stderr)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    petsc = split_petsc(args.petsc)

    def one(v):
        run_dir = out / "runs" / v.name
        cmd = run_command(args.granpetsc, args.scene, run_dir, sets=[*args.set, *v.sets(frequency, args.cycles)],
                          petsc=petsc, ranks=args.ranks, mpiexec=args.mpiexec)
        res = run_simulation(cmd, run_dir, timeout=args.timeout, echo=False)
        cls, reason = classify(res)
        return {"variant": asdict(v), "amplitude_m": v.amplitude(frequency), "class": cls, "reason": reason,
                "warnings": sanity_warnings(v, res),
                "returncode": res.returncode, "wall_process_s": res.wall_process_s, "cmd": res.to_dict()["cmd"],
                "outdir": res.outdir, "summary": res.summary}

    print(f"stress: {len(matrix)} variants of {args.scene}, {args.cycles} cycles, {args.ranks} rank(s), "
          f"timeout {args.timeout:g} s, {args.jobs} job(s)", flush=True)
    start = time.perf_counter()
    results = {}

    def report(i, v, rec):
        results[v.name] = rec
        print(f"[{i}/{len(matrix)}] {v.name:28s} {rec['class']:8s} exit {fmt(rec['returncode'])} "
              f"{fmt(rec['wall_process_s'], '.1f')} s {rec['reason'][:200]}"
              + "".join(f"\n      WARNING {w}" for w in rec["warnings"]), flush=True)

    if args.jobs <= 1:
        for i, v in enumerate(matrix, 1):
            report(i, v, one(v))  # Ctrl-C: run_simulation ends the run's process group
    else:
        pool = ThreadPoolExecutor(max_workers=args.jobs)
        try:
            futures = {pool.submit(one, v): v for v in matrix}
            for i, fut in enumerate(as_completed(futures), 1):
                report(i, futures[fut], fut.result())
        except KeyboardInterrupt:
            pool.shutdown(wait=False, cancel_futures=True)
            kill_active()
            print("interrupted", file=sys.stderr)
            return 130
        pool.shutdown()
    rows = [_row(v, frequency, results[v.name]) for v in matrix]
    counts = {c: sum(1 for r in results.values() if r["class"] == c) for c in CLASSES}
    unexpected = [v.name for v in matrix if v.expect and results[v.name]["class"] != v.expect]
    md = [f"# Stress matrix: {args.scene}", "",
          f"{len(matrix)} variants, {args.cycles} cycles each, {args.ranks} rank(s), timeout {args.timeout:g} s, "
          f"f = {frequency:g} Hz (a0 = Γ g / ω²); total {time.perf_counter() - start:.0f} s.", "",
          "Counts: " + ", ".join(f"{c} {n}" for c, n in counts.items())
          + f"; {sum(1 for r in results.values() if r['warnings'])} run(s) with warnings.", "",
          markdown_table(HEADER, rows)]
    if unexpected:
        md += ["", "Unexpected classification: " + ", ".join(unexpected) + "."]
    crashed = [v.name for v in matrix if results[v.name]["class"] == "crashed"]
    if crashed:
        md += ["", "## Crashes (bugs)", ""]
        md += [f"- **{n}**: {results[n]['reason']}\n  `{results[n]['cmd']}`" for n in crashed]
    warned = [v.name for v in matrix if results[v.name]["warnings"]]
    if warned:
        md += ["", "## Warnings", ""]
        md += [f"- **{n}**: " + "; ".join(results[n]["warnings"]) for n in warned]
    text = "\n".join(md) + "\n"
    print()
    print(text)
    (out / "stress.md").write_text(text)
    write_json(out / "stress.json", {
        "scene": str(args.scene), "cycles": args.cycles, "ranks": args.ranks, "timeout_s": args.timeout,
        "frequency_hz": frequency, "counts": counts, "unexpected": unexpected,
        "variants": [{k: v for k, v in results[m.name].items() if k != "summary"}
                     | {"status": (results[m.name]["summary"] or {}).get("status"),
                        "steps": (results[m.name]["summary"] or {}).get("steps"),
                        "cycles_run": (results[m.name]["summary"] or {}).get("cycles_run")}
                     for m in matrix]})
    return 1 if crashed or (args.strict and warned) else 0


if __name__ == "__main__":
    run_main(main)
