#!/usr/bin/env python3
"""Stability matrix of granpetsc: run ≥ 50 variants and classify how each one ends (issue 9).

The variants override the continuum scene (``--scene``, default configs/nmr_38hz.yaml) or the DEM
scene (``--dem-scene``, default configs/dem_smoke.yaml) with ``--set``: grain restitution e from
0.3 to 1, mean packing φ̄ from 0.01 to 0.6 (``grains.count`` from φ̄ π R² H / (π d³/6); 0.7 is over
random close packing and must be rejected), drive frequencies from 10 Hz to 20 kHz at Γ = a0 ω²/g
from 2 to 50 (``forcing = {model: sine, frequency: f, acceleration: Γ}``), lids from 4 d to 200 d,
grids from 4×16 to 64×256 (and 256×1024 for a few steps: ``numerics.end_time`` = a few of the
largest steps, period/40), and the DEM with ``dem.dt`` at 0.5 and 0.9 of its contact-time limit
(1.1 must be rejected).  The matrix is not full factorial: it crosses the extremes (``--list``).

Each variant runs as ``mpiexec -n RANKS granpetsc run --overwrite`` with a timeout and is
classified:

========== ===============================================================================
finished   exit 0 (the summary.json status is shown)
failed     exit 3, the solver gave up cleanly (its one-paragraph reason is shown)
invalid    exit 2, the scene was rejected (reason shown)
crashed    any other exit code, a Python traceback on stderr, exit 0 without summary.json,
           NaN (null) in summary.json, NaN in result.h5, or exit 0 for a run that stopped
           before its end time (truncated) — these are bugs
timeout    killed after ``--timeout`` seconds (a hang)
========== ===============================================================================

Besides the class, each run gets sanity warnings (not counted as crashes unless ``--strict``):
grains.initial differing from grains.count by more than 0.1 % (the initial state does not hold the
requested grains), grain drift above 1e-8, energy-budget imbalance above 25 %, negative
temperatures or φ above random close packing in the profiles (an unphysical summary), and Python
warnings (e.g. numpy "invalid value" = NaN in the residual) on stderr.

Writes OUT/stress.md and OUT/stress.json (runs in OUT/runs/<variant>) and prints the table; exit
code 1 if any variant crashed (with ``--strict``: or has a warning), else 0.  ``--quick`` runs 4
variants for a smoke check; ``--only PATTERN`` a subset.  The full matrix takes hours on two
cores: do not run it on a shared machine.

Example::

    .venv/bin/python tools/stress.py --out out/stress                # the full matrix (long)
    .venv/bin/python tools/stress.py --quick --cycles 1 --out /tmp/stress
    .venv/bin/python tools/stress.py --only 'dem_*' --out /tmp/stress-dem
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
    from _simrun import (REPO, add_common_arguments, run_main, error_paragraph, fmt, grid_set, grid_tag,
                         kill_active, markdown_table, null_in_numeric_lists, resolve_scene,
                         run_command, run_simulation, runtime_warnings, split_petsc,
                         terminate_on_sigterm, traceback_text, write_json)
except ImportError:  # pragma: no cover
    from tools._simrun import (REPO, add_common_arguments, run_main, error_paragraph, fmt, grid_set,
                               grid_tag, kill_active, markdown_table, null_in_numeric_lists,
                               resolve_scene, run_command, run_simulation, runtime_warnings,
                               split_petsc, terminate_on_sigterm, traceback_text, write_json)

G = 9.81  # m/s², as granpetsc's sine forcing
COARSE, FINE = (4, 16), (8, 32)
DEM_SCENE = REPO / "configs" / "dem_smoke.yaml"
CLASSES = ("finished", "failed", "invalid", "timeout", "crashed")
#: summary.json entries that must be finite numbers in a finished run (null there = NaN).
REQUIRED_FINITE = ("wall_time_s", "steps", "grains.initial", "grains.final", "grains.relative_drift",
                   "sound_speed_star_mean", "base.T_star", "base.phi", "base.heat_flux")
MAX_PACKING = 0.64


@dataclass
class Variant:
    """One scene variant; None keeps the scene's value.

    ``restitution`` grains.restitution; ``count`` grains.count, or ``packing`` φ̄ giving it; ``gamma``
    Γ at ``frequency`` [Hz]; ``grid`` numerics.grid; ``lid_d`` cell.height in d; ``dem`` runs the DEM
    scene, with ``dt_factor`` × its contact-time limit as dem.dt; ``end_steps`` stops a continuum run
    after that many of its largest steps (period/40) instead of after the cycles.
    """

    name: str
    restitution: float | None
    count: int | None
    gamma: float
    grid: tuple
    expect: str | None = None
    frequency: float | None = None
    packing: float | None = None
    lid_d: float | None = None
    dem: bool = False
    dt_factor: float | None = None
    end_steps: int | None = None

    def amplitude(self, frequency) -> float:
        """a0 [m] giving Γ = a0 ω²/g at ``frequency`` [Hz]."""
        return self.gamma * G / (2.0 * math.pi * frequency) ** 2

    def drive_frequency(self, scene) -> float:
        return float(self.frequency or (scene.get("forcing") or {}).get("frequency") or 38.2)

    def grains(self, scene) -> int | None:
        """grains.count: ``count``, or from ``packing`` in the variant's cell."""
        if self.packing is None:
            return self.count
        d = scene["grains"]["diameter"]
        height = self.lid_d * d if self.lid_d else scene["cell"]["height"]
        return max(1, round(self.packing * scene["cell"]["radius"] ** 2 * height * 6.0 / d**3))

    def sets(self, scene, cycles) -> list[str]:
        """--set items against ``scene``, the resolved base scene (dict)."""
        f = self.drive_frequency(scene)
        out = []
        if self.restitution is not None:
            out.append(f"grains.restitution={self.restitution:g}")
        count = self.grains(scene)
        if count is not None:
            out.append(f"grains.count={count}")
        if self.lid_d is not None:
            out.append(f"cell.height={self.lid_d:g}d")
        out += [f"forcing={{model: sine, frequency: {f:g}, acceleration: {self.gamma:g}}}",
                grid_set(self.grid)]
        if self.dem:
            if self.dt_factor is not None:
                dt = self.dt_factor * dem_dt_limit(scene, out)
                out += [f"dem.dt={dt:.4g}", f"dem.sample_interval={max(dt, 1e-5):.4g}"]
            return out
        out += [f"numerics.cycles={cycles}", f"numerics.min_cycles={cycles}"]
        if self.end_steps is not None:
            out.append(f"numerics.end_time={self.end_steps / (40.0 * f):.6g}")
        return out

    def end_time(self, scene, cycles) -> float:
        """The simulated time [s] a complete run reaches."""
        if self.dem:
            return scene["dem"]["warmup"] + scene["dem"]["duration"]
        if self.end_steps is not None:
            return self.end_steps / (40.0 * self.drive_frequency(scene))
        return cycles / self.drive_frequency(scene)


def dem_dt_limit(scene, sets) -> float:
    """The largest dem.dt the DEM accepts for the resolved ``scene`` with ``sets`` applied."""
    from granpetsc.config import apply_overrides, build_forcing, scene_from_dict
    from granpetsc_dem import checks

    import copy

    sc = scene_from_dict(apply_overrides(copy.deepcopy(scene), sets))
    limits = checks.contact_limits(sc, build_forcing(sc))
    return checks.time_step_limit({k: v[2] for k, v in limits.items()})[1]


def _v(e, n, gamma, grid, expect=None, tag="", **kw) -> Variant:
    es = "eScene" if e is None else f"e{e:g}"
    ns = f"N{n}" if kw.get("packing") is None else f"phi{kw['packing']:g}"
    parts = [f"{es}_{ns}_G{gamma:g}_{grid_tag(grid)}"]
    if kw.get("frequency"):
        parts.append(f"f{kw['frequency']:g}")
    if kw.get("lid_d"):
        parts.append(f"H{kw['lid_d']:g}d")
    if kw.get("end_steps"):
        parts.append(f"{kw['end_steps']}steps")
    return Variant("_".join(parts) + tag, e, n, gamma, tuple(grid), expect, **kw)


def _dem(name, gamma=8.8, frequency=100.0, expect=None, **kw) -> Variant:
    kw.setdefault("dt_factor", 0.9)
    return Variant(f"dem_{name}", None, kw.pop("count", None), gamma, (4, 10), expect,
                   frequency=frequency, dem=True, **kw)


def build_matrix() -> list[Variant]:
    """The 56 variants: extremes of e, Γ, loading, frequency, lid, grid; the DEM near its dt limit."""
    m = []
    # A: every restitution at both drive extremes, thesis loading, coarse grid (8)
    m += [_v(e, 110, g, COARSE) for e in (0.3, 0.6, 0.9, 1.0) for g in (2, 50)]
    # B: loading φ̄ from 0.01 to 0.6 × restitution extremes (10); over-full must be invalid (1)
    m += [_v(e, None, 8.8, COARSE, packing=p) for p in (0.01, 0.1, 0.3, 0.45, 0.6) for e in (0.3, 1.0)]
    m += [_v(0.6, None, 8.8, COARSE, expect="invalid", packing=0.7)]
    # C: drive frequency 10 Hz – 20 kHz at Γ = 2 and 50 (10)
    m += [_v(0.9, 110, g, COARSE, frequency=f) for f in (10.0, 100.0, 1000.0, 5000.0, 20000.0)
          for g in (2, 50)]
    # D: lids from 4 d to 200 d (5), and one the 110 grains of configs/nmr_38hz.yaml (R = 9 mm)
    #    cannot fit under: 1.2 d, where they would fill 0.78 of the cell (under 4 d 0.24) (1)
    m += [_v(0.9, 110, 8.8, COARSE, lid_d=h) for h in (4, 8, 20, 50, 200)]
    m += [_v(0.9, 110, 8.8, COARSE, expect="invalid", lid_d=1.2)]
    # E: grids 4×16 … 64×256 on the thesis scene (5), 128×512 and 256×1024 for a few steps (2)
    m += [_v(None, 110, 8.8, g) for g in ((4, 16), (8, 32), (16, 64), (32, 128), (64, 256))]
    m += [_v(None, 110, 8.8, g, end_steps=3) for g in ((128, 512), (256, 1024))]
    # F: corners on the fine grid (4)
    m += [_v(e, 110, g, FINE) for e in (0.3, 1.0) for g in (2, 50)]
    # G: the DEM near its time-step limit (10): dt 0.5, 0.9 and 1.1 (invalid) of the limit, drive
    #    extremes, frequency extremes, lids 4 d – 200 d, no lid, a dense bed
    m += [_dem("dt0.5", dt_factor=0.5), _dem("dt0.9"), _dem("dt1.1", dt_factor=1.1, expect="invalid")]
    m += [_dem("G2", gamma=2), _dem("G50", gamma=50), _dem("f10_G2", gamma=2, frequency=10.0),
          _dem("f20000_G50", gamma=50, frequency=20000.0)]
    m += [_dem("H4d", lid_d=4, count=20), _dem("H200d", lid_d=200), _dem("phi0.1", packing=0.1)]
    return m


def quick_matrix() -> list[Variant]:
    """4 variants for a smoke check: thesis scene, an extreme corner, one invalid, one DEM."""
    return [_v(None, 110, 8.8, COARSE), _v(1.0, 5, 50, COARSE),
            _v(0.6, None, 8.8, COARSE, expect="invalid", packing=0.7), _dem("dt0.9")]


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
        empty_base = key == "base.T_star" and _lookup(summary, "base.phi") == 0
        if v is None and not empty_base:  # no grain at the base: no temperature there
            problems.append(f"{key} is null (NaN)")
    budget = summary.get("energy_budget")
    if isinstance(budget, dict):
        problems += [f"energy_budget.{k} is null (NaN)" for k, v in budget.items() if v is None]
    nulls = [n for n in null_in_numeric_lists(summary) if not _empty_row(summary, n)]
    if nulls:
        problems.append(f"null (NaN) in {len(nulls)} list entries, e.g. {', '.join(nulls[:3])}")
    return problems


def _empty_row(summary, path) -> bool:
    """Whether the null at ``path`` is a profile value of a row no grain visited (φ = 0 there: the
    DEM's documented NaN for "no data", not a numerical failure)."""
    if not path.startswith("profiles.") or "[" not in path:
        return False
    i = int(path.rsplit("[", 1)[1].rstrip("]"))
    phi = (summary.get("profiles") or {}).get("phi") or []
    return i < len(phi) and phi[i] == 0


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
            data = obj[()]
            bad_at = ~np.isfinite(data)
            phi = obj.parent.get("phi")
            if phi is not None and phi.shape == data.shape:  # empty bins hold NaN by design
                bad_at &= phi[()] != 0
            if bad_at.any():
                bad.append(name)

    try:
        with h5py.File(path, "r") as f:
            f.visititems(visit)
    except OSError as exc:
        return [f"unreadable ({exc})"]
    return bad


def classify(res, end_time=None) -> tuple[str, str]:
    """(class, reason) of a RunResult; see the module docstring.  ``end_time`` [s]: where a
    complete run ends (a finished run that stopped earlier, not periodic or steady, is truncated)."""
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
        t_end = res.summary.get("t_end_s")
        if (end_time and isinstance(t_end, (int, float)) and t_end < (1 - 1e-3) * end_time
                and res.summary.get("status") not in ("periodic", "steady")):
            problems.append(f"exit 0 but truncated: t_end = {t_end:.6g} s of {end_time:.6g} s "
                            f"(status {res.summary.get('status')})")
        if problems:
            return "crashed", "; ".join(problems)
        return "finished", ""
    if rc == 3:
        return "failed", error_paragraph(res.stderr) or res.stderr.strip()[-800:]
    if rc == 2:
        return "invalid", error_paragraph(res.stderr) or res.stderr.strip()[-800:]
    para = error_paragraph(res.stderr) or res.stderr.strip()[-800:]
    return "crashed", f"exit {rc}: {para}"


def sanity_warnings(variant, res, count=None) -> list[str]:
    """Suspicious but not fatal facts of a run (see the module docstring); ``count`` the grains
    the variant asked for (default ``variant.count``)."""
    out = []
    s = res.summary or {}
    grains = s.get("grains") or {}
    initial = grains.get("initial")
    count = variant.count if count is None else count
    if isinstance(initial, (int, float)) and count:
        rel = abs(initial - count) / count
        if rel > 1e-3:
            out.append(f"grains.initial = {initial:.4g} but grains.count = {count} ({rel:.1%} off)")
    drift = grains.get("relative_drift")
    if isinstance(drift, (int, float)) and drift > 1e-8:
        out.append(f"grain drift {drift:.2g}")
    budget = s.get("energy_budget")
    imb = budget.get("imbalance_rel") if isinstance(budget, dict) else None
    if isinstance(imb, (int, float)) and abs(imb) > 0.25:
        out.append(f"energy imbalance {imb:.2g}")
    prof = s.get("profiles") or {}
    temps = [t for t in (prof.get("T_star") or []) if isinstance(t, (int, float))]
    if temps and min(temps) < 0:
        out.append(f"unphysical: negative temperature in the profile (T* = {min(temps):.3g})")
    phis = [p for p in (prof.get("phi") or []) if isinstance(p, (int, float))]
    if phis and (min(phis) < 0 or max(phis) > MAX_PACKING):
        out.append(f"unphysical: φ from {min(phis):.3g} to {max(phis):.3g} in the profile "
                   f"(outside [0, {MAX_PACKING}])")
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
                   help="drive frequency [Hz] of the variants without their own (default: the "
                   "scene's forcing.frequency)")
    p.add_argument("--dem-scene", default=str(DEM_SCENE), help="base scene of the DEM variants")
    p.add_argument("--list", action="store_true", help="print the matrix and exit")
    p.add_argument("--strict", action="store_true", help="exit 1 also when a run has sanity warnings")
    return p


def _row(v, scene, rec):
    s = rec.get("summary") or {}
    frequency = v.drive_frequency(scene)
    budget = s.get("energy_budget") if isinstance(s.get("energy_budget"), dict) else {}
    note = "; ".join(x for x in (rec["reason"], *(f"WARNING {w}" for w in rec["warnings"])) if x)
    if v.expect and rec["class"] != v.expect:
        note = f"(expected {v.expect}) {note}"
    if len(note) > 400:
        note = note[:397] + "..."
    return (v.name, "dem" if v.dem else "continuum",
            fmt(v.restitution) if v.restitution is not None else "scene", fmt(v.grains(scene)),
            fmt(frequency), fmt(v.gamma), fmt(v.amplitude(frequency) * 1e3, ".3g"),
            f"{v.lid_d:g}d" if v.lid_d else "scene", grid_tag(v.grid), rec["class"],
            s.get("status", "—"), fmt(rec["returncode"]), fmt(s.get("steps")), fmt(s.get("cycles_run")),
            fmt(rec["wall_process_s"], ".1f"), fmt((s.get("grains") or {}).get("relative_drift"), ".1e"),
            fmt(budget.get("imbalance_rel"), ".2g"), note)


HEADER = ("variant", "model", "e", "N", "f [Hz]", "Γ", "a0 [mm]", "lid", "grid", "class", "status", "exit", "steps", "cycles",
          "wall [s]", "grain drift", "imbalance", "reason / note")


def main(argv=None) -> int:
    """Run the matrix; 1 if any variant crashed, else 0."""
    args = build_parser().parse_args(argv)
    terminate_on_sigterm()
    matrix = quick_matrix() if args.quick else build_matrix()
    if args.only:
        matrix = [v for v in matrix if any(fnmatch.fnmatch(v.name, pat) for pat in args.only)]
    scenes = {False: resolve_scene(args.granpetsc, args.scene, args.set)}
    if any(v.dem for v in matrix):
        scenes[True] = resolve_scene(args.granpetsc, args.dem_scene)
    if args.frequency is not None:
        for sc in scenes.values():
            sc["forcing"] = {"model": "sine", "frequency": args.frequency, "acceleration": 1.0}
    paths = {False: args.scene, True: args.dem_scene}
    if args.list:
        for v in matrix:
            print(f"{v.name:28s} {paths[v.dem]} "
                  + " ".join(f"--set '{s}'" for s in v.sets(scenes[v.dem], args.cycles)))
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
        scene = scenes[v.dem]
        sets = [*(() if v.dem else args.set), *v.sets(scene, args.cycles)]
        # --overwrite: a rerun of the matrix replaces the variant's previous run
        cmd = run_command(args.granpetsc, paths[v.dem], run_dir, sets=sets,
                          petsc=[*petsc, "--overwrite"], ranks=args.ranks, mpiexec=args.mpiexec)
        res = run_simulation(cmd, run_dir, timeout=args.timeout, echo=False)
        cls, reason = classify(res, end_time=v.end_time(scene, args.cycles))
        return {"variant": asdict(v), "amplitude_m": v.amplitude(v.drive_frequency(scene)),
                "class": cls, "reason": reason,
                "warnings": sanity_warnings(v, res, count=v.grains(scene)),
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
    rows = [_row(v, scenes[v.dem], results[v.name]) for v in matrix]
    counts = {c: sum(1 for r in results.values() if r["class"] == c) for c in CLASSES}
    unexpected = [v.name for v in matrix if v.expect and results[v.name]["class"] != v.expect]
    md = [f"# Stress matrix: {args.scene}", "",
          f"{len(matrix)} variants, {args.cycles} cycles each, {args.ranks} rank(s), timeout {args.timeout:g} s, "
          f"continuum variants of {args.scene}, DEM variants of {args.dem_scene} (a0 = Γ g / ω²); "
          f"total {time.perf_counter() - start:.0f} s.", "",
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
        "dem_scene": str(args.dem_scene), "counts": counts, "unexpected": unexpected,
        "variants": [{k: v for k, v in results[m.name].items() if k != "summary"}
                     | {"status": (results[m.name]["summary"] or {}).get("status"),
                        "steps": (results[m.name]["summary"] or {}).get("steps"),
                        "cycles_run": (results[m.name]["summary"] or {}).get("cycles_run")}
                     for m in matrix]})
    return 1 if crashed or (args.strict and warned) else 0


if __name__ == "__main__":
    run_main(main)
