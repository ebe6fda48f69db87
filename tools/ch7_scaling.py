#!/usr/bin/env python3
"""The thesis's chapter-7 (N*, Fr, e) study with the ``scaled_column`` model, in-process.

Runs the scaled column of ``--scene`` (default configs/ch7_scaling.yaml: its gravity and
collisional-conductivity variants apply to every point) over a grid N* = 0.3–10 × Fr = 0.25–361
(log-spaced) for e = 0.70, 0.85, 0.98 (a = 4.14, 5.31, 5.97, the thesis's C_φ fits), the profile
lines of Figs. 7.13 (Fr = 36), 7.14 (Fr = 1.44) and 7.15 (N* = 2), the thesis's profile scenes
configs/ch7_column_*.yaml (Figs. 7.2–7.11) and the Table 7-1 limits (exponents fitted deep in
each regime, granpetsc_column.scaling).  Under ``mpiexec -n R`` the grid's rows (one e and N*,
a sweep over Fr that starts each solve from its neighbour) are dealt out over the ranks.

Writes under ``--out``: ``ch7_scaling.json`` (every point), ``ch7_scaling.md`` (profile cases,
Table 7-1 exponents, timing), ``fig7_13.png``, ``fig7_14.png``, ``fig7_15.png``,
``regime_map.png`` and ``profiles.png``.

  tools/ch7_scaling.py --out out/ch7
  mpiexec -n 2 .venv/bin/python tools/ch7_scaling.py --out out/ch7
  tools/ch7_scaling.py --out /tmp/ch7 --nstar 4 --nfr 4 --no-limits     # quick
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _simrun  # noqa: E402

DEFAULT_SCENE = _simrun.REPO / "configs" / "ch7_scaling.yaml"
#: Loadings of Figs. 7.13–7.14 ("N* from 1.37 to 3.12", §7.7b) and drives of Fig. 7.15 (N* = 2).
FIG_LOADINGS = (1.37, 1.8, 2.2, 2.7, 3.12)
FIG_DRIVES = (1.44, 4.0, 9.0, 16.0, 25.0, 36.0)
FIGURES = {"fig7_13": ("N_star", FIG_LOADINGS, {"Fr": 36.0}),
           "fig7_14": ("N_star", FIG_LOADINGS, {"Fr": 1.44}),
           "fig7_15": ("Fr", FIG_DRIVES, {"N_star": 2.0})}
KEYS = ("T0_star", "T_inf_star", "T0_over_Tinf", "phi0", "phi_max", "z_star_max",
        "z_star_centre_of_mass", "base_heat_flux_star", "base_gradient_star")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scene", default=str(DEFAULT_SCENE), help="base scene (default: %(default)s)")
    p.add_argument("--out", default="out/ch7", help="output directory (default: %(default)s)")
    p.add_argument("--nstar", type=int, default=30, help="N* values, log-spaced 0.3-10 (default 30)")
    p.add_argument("--nfr", type=int, default=30, help="Fr values, log-spaced 0.25-361 (default 30)")
    p.add_argument("--e", type=float, nargs="+", default=[0.70, 0.85, 0.98],
                   help="restitution values (default: 0.70 0.85 0.98)")
    p.add_argument("--no-limits", action="store_true", help="skip the Table 7-1 limit fits")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    return p.parse_args(argv)


def grid_rows(nstar, nfr, es):
    """Rows (e, N*, [Fr...]) of the regime grid; Fr descending (hot to cold) for the continuation."""
    import numpy as np

    frs = list(np.geomspace(361.0, 0.25, nfr))
    return [(e, float(n), frs) for e in es for n in np.geomspace(0.3, 10.0, nstar)]


def problem_for(column, e, n_star, fr):
    from dataclasses import replace

    from granpetsc_column.scene import column_a
    from granpetsc_column.model import problem_from_column

    return problem_from_column(replace(column, restitution=e, a=column_a(e), N_star=n_star, Fr=fr))


def run_row(column, e, n_star, frs):
    """One grid row: solve over ``frs`` (each from its neighbour); list of point dicts."""
    from granpetsc_column.model import figures
    from granpetsc_column.solver import ColumnSolveError, solve

    out, prev = [], None
    for fr in frs:
        start = time.perf_counter()
        try:
            sol = solve(problem_for(column, e, n_star, fr), initial=prev)
        except ColumnSolveError as exc:
            out.append({"e": e, "N_star": n_star, "Fr": fr, "error": str(exc)})
            prev = None
            continue
        wall = time.perf_counter() - start
        out.append({"e": e, "N_star": n_star, "Fr": fr, **figures(sol), "nodes": sol.grid.n + 1,
                    "solve_ms": 1e3 * wall})
        prev = sol
    return out


def profile_of(sol, points=160):
    import numpy as np

    z = np.linspace(0.0, float(sol.height(1e-4 * sol.problem.mass)), points)
    _, T, eta = sol.profile(z)
    return {"z_star": z.tolist(), "T_star": T.tolist(), "phi": eta.tolist()}


def figure_lines(column):
    """Profiles of Figs. 7.13–7.15 at the scene's e."""
    from granpetsc_column.model import figures
    from granpetsc_column.solver import solve

    lines = {}
    for name, (vary, values, hold) in FIGURES.items():
        rows = []
        for v in values:
            pars = {**hold, vary: v}
            sol = solve(problem_for(column, column.restitution, pars["N_star"], pars["Fr"]))
            rows.append({**pars, **figures(sol), "profile": profile_of(sol)})
        lines[name] = rows
    return lines


def profile_cases():
    """The thesis's profile scenes (configs/ch7_column_*.yaml) through the model's own solve."""
    from granpetsc.config import load_scene
    from granpetsc_column.model import ScaledColumnModel, figures

    cases = []
    for path in sorted((_simrun.REPO / "configs").glob("ch7_column_*.yaml")):
        scene = load_scene(path)
        sol = ScaledColumnModel(scene).solve()
        c = scene.section("column")
        cases.append({"scene": path.name, "N_star": c.N_star, "Fr": c.Fr, "e": c.restitution,
                      **figures(sol), "profile": profile_of(sol)})
    return sorted(cases, key=lambda r: (r["N_star"], r["Fr"]))


def deal(items, rank, size):
    return [x for i, x in enumerate(items) if i % size == rank]


def markdown(points, cases, limits, column, ranks, wall):
    fmt = _simrun.fmt
    ok = [p for p in points if "error" not in p]
    lines = [f"# Chapter 7 scaling study (scaled_column)\n",
             f"Variants: gravity **{column.gravity}**, collisional conductivity "
             f"**{column.collisional_conductivity}**. {len(points)} grid points "
             f"({len(points) - len(ok)} failed) on {ranks} rank(s) in {wall:.1f} s.\n"]
    if ok:
        import numpy as np

        ms = np.array([p["solve_ms"] for p in ok])
        lines.append(f"Solve time per point: median {np.median(ms):.1f} ms, 90th percentile "
                     f"{np.percentile(ms, 90):.1f} ms, max {ms.max():.0f} ms.\n")
    lines.append("## Profile cases (Figs. 7.2–7.11; the thesis prints profiles, no values)\n")
    header = ["scene", "N*", "Fr", "e", "T0*", "T∞*", "T0/T∞", "φ0", "φ_max", "z*_max", "z*_cm",
              "q*_base"]
    rows = [[c["scene"], fmt(c["N_star"]), fmt(c["Fr"]), fmt(c["e"]), fmt(c["T0_star"], ".4g"),
             fmt(c["T_inf_star"], ".4g"), fmt(c["T0_over_Tinf"], ".4g"), fmt(c["phi0"], ".4f"),
             fmt(c["phi_max"], ".4f"), fmt(c["z_star_max"], ".3f"),
             fmt(c["z_star_centre_of_mass"], ".3f"), fmt(c["base_heat_flux_star"], ".4g")]
            for c in cases]
    lines += [_simrun.markdown_table(header, rows), ""]
    if limits:
        lines.append("## Table 7-1 limits (exponent of a power-law fit deep in each regime)\n")
        header = ["regime", "quantity", "Table 7-1", "vs", "held", "expected", "fitted", "agrees",
                  "note"]
        rows = [[r["regime"], r["quantity"], r["table"], r["vary"],
                 ", ".join(f"{k}={v:g}" for k, v in r["hold"].items()), fmt(r["expected"]),
                 fmt(r["exponent"], ".3f"), fmt(r["within_tolerance"]), r.get("note", "")]
                for r in limits]
        lines += [_simrun.markdown_table(header, rows), ""]
    return "\n".join(lines) + "\n"


def plot_lines(plt, lines, out):
    for name, rows in lines.items():
        vary = FIGURES[name][0]
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
        for r in rows:
            label = f"{'N*' if vary == 'N_star' else 'Fr'} = {r[vary]:g}"
            ax1.plot(r["profile"]["z_star"], r["profile"]["phi"], label=label)
            ax2.plot(r["profile"]["z_star"], r["profile"]["T_star"], label=label)
        held = ", ".join(f"{k} = {v:g}" for k, v in FIGURES[name][2].items())
        ax1.set(xlabel="z*", ylabel="η", title=f"{name.replace('fig', 'Fig. ').replace('_', '.')} ({held})")
        ax2.set(xlabel="z*", ylabel="T*")
        ax1.legend(fontsize=8)
        _simrun.save_figure(fig, out / f"{name}.png")


def plot_cases(plt, cases, out):
    fig, axes = plt.subplots(2, len(cases), figsize=(3 * len(cases), 5.5), squeeze=False)
    for j, c in enumerate(cases):
        axes[0, j].plot(c["profile"]["z_star"], c["profile"]["T_star"])
        axes[1, j].plot(c["profile"]["z_star"], c["profile"]["phi"])
        axes[0, j].set(title=f"N* = {c['N_star']:g}, Fr = {c['Fr']:g}", ylabel="T*" if j == 0 else "")
        axes[1, j].set(xlabel="z*", ylabel="η" if j == 0 else "")
    _simrun.save_figure(fig, out / "profiles.png")


def plot_map(plt, points, out):
    import numpy as np

    es = sorted({p["e"] for p in points})
    fig, axes = plt.subplots(1, len(es), figsize=(5 * len(es), 4.2), squeeze=False)
    for ax, e in zip(axes[0], es):
        pts = [p for p in points if p["e"] == e and "error" not in p]
        N = np.array([p["N_star"] for p in pts])
        F = np.array([p["Fr"] for p in pts])
        r = np.log10([p["T0_over_Tinf"] for p in pts])
        sc = ax.scatter(N, F, c=r, s=18, cmap="viridis")
        dense = np.array([p["phi_max"] > 0.5 for p in pts])
        ax.scatter(N[dense], F[dense], facecolors="none", edgecolors="r", s=40, linewidths=0.6)
        n = np.geomspace(0.3, 10, 50)
        ax.plot(n, n, "k--", lw=0.8, label="N*/Fr = 1")
        ax.axvline(1.0, color="k", lw=0.8, ls=":", label="N* = 1")
        ax.set(xscale="log", yscale="log", xlabel="N*", ylabel="Fr", title=f"e = {e:g}")
        fig.colorbar(sc, ax=ax, label="log10 T0/T∞ (red rings: φ_max > 0.5)")
        ax.legend(fontsize=7, loc="lower right")
    _simrun.save_figure(fig, out / "regime_map.png")


def main(argv=None) -> int:
    args = parse_args(argv)
    from mpi4py import MPI

    from granpetsc.config import load_scene
    from granpetsc_column.scaling import fit_limits

    comm = MPI.COMM_WORLD
    column = load_scene(args.scene).section("column")
    if column is None:
        raise SystemExit(f"error: {args.scene} is not a scaled_column scene")
    start = time.perf_counter()
    mine = []
    for e, n, frs in deal(grid_rows(args.nstar, args.nfr, args.e), comm.rank, comm.size):
        mine += run_row(column, e, n, frs)
    # the profile lines, the profile cases and the limits are three more tasks for the ranks
    extra = {}
    tasks = {"lines": lambda: figure_lines(column), "cases": profile_cases,
             "limits": (lambda: []) if args.no_limits else
             (lambda: fit_limits(a=column.a, gravity=column.gravity,
                                 closure=problem_for(column, column.restitution, 1.0, 1.0).closure))}
    for name in deal(list(tasks), comm.rank, comm.size):
        extra[name] = tasks[name]()
    gathered = comm.gather((mine, extra), root=0)
    if comm.rank != 0:
        return 0
    wall = time.perf_counter() - start
    points = sorted((p for part, _ in gathered for p in part), key=lambda p: (p["e"], p["N_star"], -p["Fr"]))
    found = {k: v for _, ex in gathered for k, v in ex.items()}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = {"scene": str(args.scene), "column": column.to_dict(), "ranks": comm.size,
              "wall_time_s": wall, "points": points, "figure_lines": found["lines"],
              "profile_cases": found["cases"], "table_7_1": found["limits"]}
    _simrun.write_json(out / "ch7_scaling.json", result)
    text = markdown(points, found["cases"], found["limits"], column, comm.size, wall)
    (out / "ch7_scaling.md").write_text(text, encoding="utf-8")
    if not args.no_plots:
        plt = _simrun.pyplot()
        plot_lines(plt, found["lines"], out)
        plot_cases(plt, found["cases"], out)
        plot_map(plt, points, out)
    print(text)
    print(f"wrote {out}/ch7_scaling.json, ch7_scaling.md" + ("" if args.no_plots else " and the PNGs"))
    return 0


if __name__ == "__main__":
    _simrun.run_main(main)
