#!/usr/bin/env python3
"""Work–precision benchmark of a granpetsc scene: wall time against error of the T*(z*) profile.

1. A reference run on ``--reference-grid`` (default 4x the scene's grid in each direction) with a
   tight time-step tolerance (``-ts_rtol 1e-5``, ``--reference-rtol``).
2. A ladder of runs over ``--grids`` x ``--rtols`` (``-ts_rtol``), each on ``--ranks`` ranks.
3. For each run: the error ``max_z |T*(z) - T*_ref(z)| / max T*_ref`` between the radially averaged
   (cycle-averaged when a cycle completed) profiles of summary.json, the reference interpolated
   linearly to the run's z*; wall_time_s from summary.json and the process wall time.
4. A Markdown table (printed, OUT/work_precision.md), OUT/work_precision.json and a log-log plot
   OUT/work_precision.png (wall time vs error, one line per grid, the 1 %/60 s target box).
5. Where time goes: the best run (the fastest meeting the error target, else the most accurate)
   is repeated with ``-log_view`` and the times of the main PETSc events are tabulated.

Example (the lead's full benchmark; expensive)::

    .venv/bin/python tools/work_precision.py --out out/wp
    # quick functional check
    .venv/bin/python tools/work_precision.py --out /tmp/wp --grids 4x16 --rtols 1e-2 \\
        --reference-grid 4x16 --cycles 1

Runs are kept in OUT/runs/*; ``--reuse`` skips runs whose directory already holds a successful run
of the same command, ``--reference-dir`` takes the reference from an existing run directory.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

try:  # run as a script (tools/ on sys.path) or imported as tools.work_precision
    from _simrun import (add_common_arguments, run_main, error_paragraph, fmt, grid_set, grid_tag,
                         load_summary, markdown_table, parse_floats, parse_grid, parse_grids, pyplot,
                         resolve_scene, run_command, run_simulation, save_figure,
                         split_petsc, terminate_on_sigterm, write_json)
except ImportError:  # pragma: no cover
    from tools._simrun import (add_common_arguments, run_main, error_paragraph, fmt, grid_set, grid_tag,
                               load_summary, markdown_table, parse_floats, parse_grid, parse_grids, pyplot,
                               resolve_scene, run_command, run_simulation, save_figure,
                               split_petsc, terminate_on_sigterm, write_json)

DEFAULT_GRIDS = ["4x16", "8x32", "16x64"]
DEFAULT_RTOLS = ["1e-2", "3e-3", "1e-3", "3e-4"]
#: PETSc events reported for the profiled run, in this order.
PROFILE_EVENTS = ("TSStep", "SNESSolve", "SNESFunctionEval", "SNESJacobianEval", "MatFDColorApply",
                  "MatLUFactorSym", "MatLUFactorNum", "KSPSolve", "MatSolve")


# ----------------------------------------------------------------------------- analysis


def profile_error(z, T, z_ref, T_ref) -> float:
    """``max_z |T(z) - T_ref(z)| / max T_ref`` with T_ref linearly interpolated to ``z``.

    np.interp holds the end values of T_ref outside its z range.  NaN if anything is missing.
    """
    import numpy as np

    try:
        z, T = np.asarray(z, float), np.asarray(T, float)
        z_ref, T_ref = np.asarray(z_ref, float), np.asarray(T_ref, float)
    except (TypeError, ValueError):  # None inside a profile (granpetsc writes NaN as null)
        return math.nan
    if z.size == 0 or z.shape != T.shape or z_ref.size == 0 or z_ref.shape != T_ref.shape:
        return math.nan
    order = np.argsort(z_ref)
    ref_at_z = np.interp(z, z_ref[order], T_ref[order])
    scale = np.max(np.abs(T_ref))
    if not np.isfinite(scale) or scale == 0.0:
        return math.nan
    err = float(np.max(np.abs(T - ref_at_z)) / scale)
    return err if math.isfinite(err) else math.nan


def profiles_of(summary):
    """(z_star, T_star, source) of a summary dict, or (None, None, None)."""
    prof = (summary or {}).get("profiles") or {}
    if "z_star" not in prof or "T_star" not in prof:
        return None, None, None
    return prof["z_star"], prof["T_star"], prof.get("source")


_EVENT_RE = re.compile(
    r"^(?P<name>[A-Za-z]\w*)\s+(?P<count>\d+)\s+\S+\s+(?P<time>[-+.\deE]+)\s+\S+\s+\S+\s+\S+\s+\S+"
    r"\s+\S+\s+\S+\s+(?P<pct>\d+)\s")


def parse_log_view(text: str) -> dict:
    """Events of a PETSc ``-log_view`` text: {"total_s": t, "events": {name: {count, time_s, percent}}}.

    Times are the maximum over ranks, summed over stages; ``percent`` is of the total run time.
    """
    total = math.nan
    m = re.search(r"^Time \(sec\):\s+([-+.\deE]+)", text, re.M)
    if m:
        total = float(m.group(1))
    events: dict = {}
    in_events = False
    for line in text.splitlines():
        if line.startswith("Event ") and "Count" in line:
            in_events = True
            continue
        if in_events and ("Object Type" in line or line.startswith("Memory usage")):
            break
        if not in_events:
            continue
        m = _EVENT_RE.match(line)
        if m:
            e = events.setdefault(m.group("name"), {"count": 0, "time_s": 0.0})
            e["count"] += int(m.group("count"))
            e["time_s"] += float(m.group("time"))
    for e in events.values():
        e["percent"] = 100.0 * e["time_s"] / total if total and math.isfinite(total) else math.nan
    return {"total_s": total, "events": events}


def choose_best(runs, target_error):
    """The fastest run meeting ``target_error``, else the one with the smallest error (or None)."""
    ok = [r for r in runs if r["returncode"] == 0 and math.isfinite(r["error"])]
    if not ok:
        return None
    meeting = [r for r in ok if r["error"] <= target_error]
    if meeting:
        return min(meeting, key=lambda r: r["wall_time_s"])
    return min(ok, key=lambda r: (r["error"], r["wall_time_s"]))


# ----------------------------------------------------------------------------- output


TABLE_HEADER = ("grid", "ts_rtol", "exit", "status", "steps", "cycles", "periodic", "wall_time_s",
                "process_s", "error", "profile", "target")


def table_rows(runs, target_error, target_time):
    rows = []
    for r in runs:
        met = (r["returncode"] == 0 and math.isfinite(r["error"]) and r["error"] <= target_error
               and r["wall_time_s"] <= target_time)
        rows.append((grid_tag(r["grid"]), f"{r['rtol']:.0e}", r["returncode"], r["status"] or "—",
                     fmt(r["steps"]), fmt(r["cycles_run"]), fmt(r["periodic_state"]),
                     fmt(r["wall_time_s"], ".1f"), fmt(r["wall_process_s"], ".1f"),
                     fmt(r["error"], ".2e"), r["profile_source"] or "—", "met" if met else ""))
    return rows


def profile_rows(profile):
    rows = []
    for name in PROFILE_EVENTS:
        e = profile["events"].get(name)
        if e is not None:
            rows.append((name, e["count"], fmt(e["time_s"], ".3g"), fmt(e["percent"], ".1f")))
    return rows


def plot(runs, reference, target_error, target_time, path) -> None:
    """log–log wall time vs error, one line per grid, the target box shaded."""
    plt = pyplot()
    from matplotlib.patches import Rectangle

    fig, ax = plt.subplots(figsize=(7, 5), dpi=120)
    grids = sorted({tuple(r["grid"]) for r in runs}, key=lambda g: g[0] * g[1])
    xs, ys = [target_error], [target_time]
    for g in grids:
        pts = sorted(((r["error"], r["wall_time_s"], r["rtol"]) for r in runs
                      if tuple(r["grid"]) == g and r["returncode"] == 0
                      and math.isfinite(r["error"]) and r["error"] > 0 and r["wall_time_s"] > 0),
                     key=lambda p: -p[2])
        if not pts:
            continue
        x, y, _ = zip(*pts)
        xs += x
        ys += y
        (line,) = ax.plot(x, y, "o-", label=f"grid {grid_tag(g)}")
        for xi, yi, ti in pts:
            ax.annotate(f"{ti:.0e}", (xi, yi), textcoords="offset points", xytext=(4, 4),
                        fontsize=7, color=line.get_color())
    ax.set_xscale("log")
    ax.set_yscale("log")
    xlo, xhi = min(xs) / 2.5, max(xs) * 2.5
    ylo, yhi = min(ys) / 2.5, max(ys) * 2.5
    ax.add_patch(Rectangle((xlo, ylo), target_error - xlo, target_time - ylo, facecolor="tab:green",
                           alpha=0.12, edgecolor="tab:green", label="target region"))
    ax.plot([target_error], [target_time], marker="*", markersize=14, color="tab:green",
            linestyle="none", label=f"target {target_error:.0%} / {target_time:g} s")
    ax.set_xlim(xlo, xhi)
    ax.set_ylim(ylo, yhi)
    ax.set_xlabel(r"error  $\max_z |T^*-T^*_{ref}| / \max T^*_{ref}$")
    ax.set_ylabel("wall time [s] (summary.json wall_time_s)")
    ref = f"reference {grid_tag(reference['grid'])}, ts_rtol {reference['rtol']:.0e}"
    ax.set_title(f"work–precision: {Path(reference.get('scene', '')).name} ({ref})", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, path)


# ----------------------------------------------------------------------------- driver


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="work_precision.py",
        description=__doc__.split("\n\n")[0] + " A reference run, a (grid, ts_rtol) ladder, "
        "a table/JSON/PNG, and a -log_view profile of the best run.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_common_arguments(p, out_default="out/work_precision")
    p.add_argument("--grids", nargs="+", default=DEFAULT_GRIDS,
                   help="ladder grids NRxNZ (also '[4,16],[8,32]')")
    p.add_argument("--rtols", nargs="+", default=DEFAULT_RTOLS, help="ladder -ts_rtol values")
    p.add_argument("--reference-grid", default=None,
                   help="reference grid NRxNZ (default: 4x the scene's numerics.grid)")
    p.add_argument("--reference-rtol", type=float, default=1e-5, help="-ts_rtol of the reference")
    p.add_argument("--reference-dir", default=None,
                   help="use the summary.json of this existing run as the reference instead of running it")
    p.add_argument("--cycles", type=int, default=None,
                   help="numerics.cycles for every run (min_cycles is capped to it)")
    p.add_argument("--target-error", type=float, default=0.01, help="error target (fraction)")
    p.add_argument("--target-time", type=float, default=60.0, help="wall-time target [s]")
    p.add_argument("--timeout", type=float, default=None, help="per-run timeout [s] (default none)")
    p.add_argument("--reuse", action="store_true",
                   help="skip runs whose OUT/runs/<name> already holds a successful run of the same command")
    p.add_argument("--no-profile", action="store_true", help="skip the -log_view re-run of the best run")
    p.add_argument("--dry-run", action="store_true", help="print the commands and exit")
    return p


def _run_record(name, grid, rtol, res):
    s = res.summary or {}
    z, T, source = profiles_of(s)
    return {"name": name, "grid": list(grid), "rtol": rtol, "returncode": res.returncode,
            "timed_out": res.timed_out, "status": s.get("status"), "steps": s.get("steps"),
            "cycles_run": s.get("cycles_run"), "periodic_state": s.get("periodic_state"),
            "cycle_change": s.get("cycle_change"),
            "wall_time_s": float(s["wall_time_s"]) if s.get("wall_time_s") is not None else math.nan,
            "wall_process_s": res.wall_process_s, "profile_source": source,
            "z_star": z, "T_star": T, "error": math.nan, "outdir": res.outdir,
            "cmd": res.to_dict()["cmd"], "reason": error_paragraph(res.stderr) if res.returncode else ""}


def main(argv=None) -> int:
    """Run the benchmark; 0 if the reference and at least one ladder run succeeded."""
    args = build_parser().parse_args(argv)
    terminate_on_sigterm()
    out = Path(args.out)
    grids = parse_grids(args.grids)
    rtols = parse_floats(args.rtols)
    petsc = split_petsc(args.petsc)
    sets = list(args.set)
    resolved = resolve_scene(args.granpetsc, args.scene, sets)
    num = resolved.get("numerics", {})
    if args.cycles is not None:
        min_cycles = min(args.cycles, int(num.get("min_cycles") or args.cycles))
        sets += [f"numerics.cycles={args.cycles}", f"numerics.min_cycles={min_cycles}"]
    base_grid = tuple(num["grid"])
    ref_grid = parse_grid(args.reference_grid) if args.reference_grid else (4 * base_grid[0], 4 * base_grid[1])

    def command(grid, rtol, outdir, extra=()):
        return run_command(args.granpetsc, args.scene, outdir, sets=[*sets, grid_set(grid)],
                           petsc=["-ts_rtol", f"{rtol:g}", *petsc, *extra], ranks=args.ranks,
                           mpiexec=args.mpiexec)

    ladder = [(g, r) for g in grids for r in rtols]
    ref_dir = out / "runs" / f"reference_{grid_tag(ref_grid)}_rtol{args.reference_rtol:.0e}"
    if args.dry_run:
        if not args.reference_dir:
            print(" ".join(command(ref_grid, args.reference_rtol, ref_dir)))
        for g, r in ladder:
            print(" ".join(command(g, r, out / "runs" / f"{grid_tag(g)}_rtol{r:.0e}")))
        return 0
    out.mkdir(parents=True, exist_ok=True)

    # ---- reference
    if args.reference_dir:
        ref_summary, bad = load_summary(Path(args.reference_dir) / "summary.json")
        ref_grid = tuple(ref_summary.get("grid") or ref_grid)
        reference = {"name": "reference", "grid": list(ref_grid), "rtol": math.nan,
                     "outdir": str(args.reference_dir), "returncode": 0,
                     "status": ref_summary.get("status"), "steps": ref_summary.get("steps"),
                     "cycles_run": ref_summary.get("cycles_run"),
                     "periodic_state": ref_summary.get("periodic_state"),
                     "wall_time_s": ref_summary.get("wall_time_s"), "wall_process_s": math.nan}
        reference["z_star"], reference["T_star"], reference["profile_source"] = profiles_of(ref_summary)
        print(f"reference: {args.reference_dir} (grid {grid_tag(ref_grid)})", flush=True)
    else:
        print(f"reference: grid {grid_tag(ref_grid)}, ts_rtol {args.reference_rtol:g}, "
              f"{args.ranks} rank(s)", flush=True)
        res = run_simulation(command(ref_grid, args.reference_rtol, ref_dir), ref_dir,
                             timeout=args.timeout, reuse=args.reuse)
        reference = _run_record("reference", ref_grid, args.reference_rtol, res)
        if res.returncode != 0 or reference["z_star"] is None:
            print(f"error: the reference run failed (exit {res.returncode}): "
                  f"{reference['reason'] or res.stderr[-2000:]}", file=sys.stderr)
            return 3
        print(f"  reference done: {fmt(reference['wall_time_s'], '.1f')} s, {reference['steps']} steps, "
              f"{reference['cycles_run']} cycles, periodic={reference['periodic_state']}", flush=True)
    reference["scene"] = str(args.scene)
    if reference.get("z_star") is None:
        print("error: the reference has no profiles in its summary.json", file=sys.stderr)
        return 3
    if not reference.get("periodic_state"):
        print("warning: the reference did not reach a periodic state; errors include the "
              "transient (consider --cycles / a looser numerics.periodic_tol)", file=sys.stderr)

    # ---- ladder
    runs = []
    for i, (g, r) in enumerate(ladder, 1):
        name = f"{grid_tag(g)}_rtol{r:.0e}"
        print(f"[{i}/{len(ladder)}] grid {grid_tag(g)}, ts_rtol {r:g}", flush=True)
        res = run_simulation(command(g, r, out / "runs" / name), out / "runs" / name,
                             timeout=args.timeout, reuse=args.reuse)
        rec = _run_record(name, g, r, res)
        if rec["z_star"] is not None and res.returncode == 0:
            rec["error"] = profile_error(rec["z_star"], rec["T_star"], reference["z_star"], reference["T_star"])
        print(f"  exit {res.returncode}, wall {fmt(rec['wall_time_s'], '.1f')} s, error {fmt(rec['error'], '.2e')}"
              + (f" — {rec['reason']}" if rec["reason"] else ""), flush=True)
        runs.append(rec)

    # ---- report
    md = [f"# Work–precision: {args.scene}", "",
          f"Reference: grid {grid_tag(reference['grid'])}, ts_rtol {fmt(reference['rtol'], '.0e')}, "
          f"{reference.get('steps')} steps, {reference.get('cycles_run')} cycles, periodic "
          f"{reference.get('periodic_state')}, wall {fmt(reference.get('wall_time_s'), '.1f')} s. "
          f"Runs on {args.ranks} rank(s); error = max_z |T*(z) - T*_ref(z)| / max T*_ref "
          f"(radially and, where a cycle completed, cycle-averaged profiles); target "
          f"{args.target_error:.0%} within {args.target_time:g} s.", "",
          markdown_table(TABLE_HEADER, table_rows(runs, args.target_error, args.target_time))]
    mismatched = [r["name"] for r in runs if r["returncode"] == 0
                  and r["cycles_run"] != reference.get("cycles_run")]
    if mismatched:
        md += ["", f"Note: cycles_run differs from the reference's ({reference.get('cycles_run')}) for: "
               + ", ".join(mismatched) + "."]
    best = choose_best(runs, args.target_error)
    profile = None
    if best is not None:
        md += ["", f"Best run: {best['name']} (error {fmt(best['error'], '.2e')}, "
               f"{fmt(best['wall_time_s'], '.1f')} s)."]
    if best is not None and not args.no_profile:
        prof_dir = out / "runs" / f"profile_{best['name']}"
        log_file = (prof_dir / "log_view.txt").resolve()
        prof_dir.mkdir(parents=True, exist_ok=True)
        print(f"profiling the best run {best['name']} with -log_view", flush=True)
        res = run_simulation(command(tuple(best["grid"]), best["rtol"], prof_dir,
                                     extra=["-log_view", f":{log_file}"]),
                             prof_dir, timeout=args.timeout, reuse=args.reuse)
        if res.returncode == 0 and log_file.exists():
            profile = parse_log_view(log_file.read_text(errors="replace"))
            profile["run"] = best["name"]
            profile["log_file"] = str(log_file)
            md += ["", f"## Where time goes ({best['name']}, -log_view, max over ranks; "
                   f"total {fmt(profile['total_s'], '.3g')} s; this re-run's wall_time_s "
                   f"{fmt((res.summary or {}).get('wall_time_s'), '.1f')} s)", "",
                   markdown_table(("event", "count", "time_s", "% of total"), profile_rows(profile)),
                   "", "Nesting: TSStep ⊃ SNESSolve ⊃ {SNESFunctionEval, SNESJacobianEval, KSPSolve}; "
                   "KSPSolve ⊃ MatSolve (and the factorisations, when the PC is set up inside it); "
                   "MatFDColorApply (inside SNESJacobianEval) appears only with -snes_fd_color."]
        else:
            md += ["", f"Profiling run failed (exit {res.returncode}); see {prof_dir}."]
    text = "\n".join(md) + "\n"
    print()
    print(text)
    (out / "work_precision.md").write_text(text)
    strip = ("z_star", "T_star")
    write_json(out / "work_precision.json", {
        "scene": str(args.scene), "ranks": args.ranks, "sets": sets, "petsc": petsc,
        "target": {"error": args.target_error, "wall_time_s": args.target_time},
        "reference": reference,
        "runs": [{k: v for k, v in r.items() if k not in strip} for r in runs],
        "best": best["name"] if best else None, "profile": profile})
    try:
        plot(runs, reference, args.target_error, args.target_time, out / "work_precision.png")
    except ImportError as exc:
        print(f"warning: no plot ({exc})", file=sys.stderr)
    print(f"wrote {out / 'work_precision.md'}, .json, .png")
    return 0 if any(r["returncode"] == 0 for r in runs) else 3


if __name__ == "__main__":
    run_main(main)
