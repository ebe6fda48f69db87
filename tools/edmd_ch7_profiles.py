#!/usr/bin/env python3
"""The ch. 7 profile cases (thesis Figs. 7.2–7.11): the scaled column against hard-sphere MD.

For each scene configs/ch7_column_*.yaml (N*, Fr, e; the thesis gives no e for its profile
figures, the scenes take 0.85) the ``scaled_column`` solution (Eq. 7.12–7.16, the scene's a and
printed-defect choices) is compared with an ``edmd`` run of the bed the thesis's MD describes
(§7.6): constant restitution e grain–grain (Eq. 2.10), an elastic base (e_w = 1) and elastic side
wall, no lid, a random start, ``--warmup-collisions`` then ``--collisions`` sampled collisions
(the thesis ran 10⁶) on bins ``--bin`` d tall (its grid points were 0.5–1 d apart), up to
``--height`` times the column's height.

The MD bed: ch. 5 mustard seeds (d = 2.3 mm, m = 6.47 mg) in a cylinder of radius ``--radius``
d holding N = N* π R²/(d² √(1−e²)) grains (N* = N d² √(1−e²) per unit base area), on a sine
drive of mean-square velocity ⟨V²⟩ = Fr g d and amplitude ``--amplitude`` d (a base much faster
than the bed, as the column's Richman-type base flux assumes; the frequency follows).  Its
profiles are put into the column's variables: z* = (z − d/2)√(1−e²)/d from a grain touching
the base, T* = θ√(1−e²)/(g d), η = φ; the base values η0, T0* extrapolate the first three
occupied bins at or above z = d/2 (the thesis's three grid points,
:func:`ch7_cphi_fit.base_values`), and the MD's C_φ (Eq. 7.16) is taken at them
(:func:`ch7_cphi_fit.measure_run`).

Per case the table gives both models' T0*, η0, η_max and its height z*_max, the centre of mass
z*_cm, C_φ, and the root-mean-square differences of η (relative to the model's η_max) over the
bins between 1 % and 99 % of the MD bed's mass and of T* (relative to the model's T0*) over
those of them below the column's top (:func:`differences`), and the share of the MD's
collisions made elastic against inelastic collapse.  A second table gives the same for the
column whose a makes its C_φ the MD's (:func:`model_with_cphi`), which separates the base flux
closure (Eq. 7.15–7.16) from the bulk equations (Eq. 7.12–7.13); a third the MD's equation of
state, m(z*)/T* against η (Fig. 7.12, :func:`state_law`).  Runs are dealt over MPI ranks (each
serial).  Writes ``ch7_profiles.json``, ``ch7_profiles.md``, ``ch7_profiles.png`` and
``ch7_state_law.png`` under ``--out``.

  tools/edmd_ch7_profiles.py --out out/ch7_md                    # 10⁶ collisions a case
  mpiexec -n 2 .venv/bin/python tools/edmd_ch7_profiles.py --out out/ch7_md
  tools/edmd_ch7_profiles.py --out /tmp/ch7_md --cases N1_Fr4 --warmup-collisions 20000 \\
      --collisions 50000
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _simrun  # noqa: E402
import ch7_cphi_fit  # noqa: E402
import ch7_scaling  # noqa: E402

from granpetsc.constants import GRAVITY  # noqa: E402

DIAMETER, MASS = 2.3e-3, 6.47e-6
#: mass fractions bounding the bed the profile differences are taken over
BED_MASS = (0.01, 0.99)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="out/ch7_md", help="output directory (out/ch7_md)")
    p.add_argument("--cases", nargs="*", default=None,
                   help="scene name parts to run, e.g. N1_Fr4 (default: every ch7_column_*)")
    p.add_argument("--warmup-collisions", type=int, default=200_000)
    p.add_argument("--collisions", type=int, default=1_000_000)
    p.add_argument("--radius", type=float, default=10.0, help="cell radius in d (10)")
    p.add_argument("--amplitude", type=float, default=0.01, help="drive amplitude in d (0.01)")
    p.add_argument("--bin", type=float, default=0.5, help="bin height in d (0.5)")
    p.add_argument("--height", type=float, default=4.0,
                   help="binned height over the column's (to 10⁻⁴ of its mass above) (4)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--no-plots", action="store_true")
    return p.parse_args(argv)


def case_scenes(names=None):
    """{case name: scene path} of configs/ch7_column_*.yaml (those matching ``names``)."""
    paths = sorted((_simrun.REPO / "configs").glob("ch7_column_*.yaml"))
    cases = {p.stem.removeprefix("ch7_column_"): p for p in paths}
    if names:
        unknown = [n for n in names if n not in cases]
        if unknown:
            raise SystemExit(f"--cases: no scene configs/ch7_column_{unknown[0]}.yaml; the cases "
                             f"are {', '.join(cases)}")
        cases = {n: cases[n] for n in names}
    return cases


def model_case(path):
    """(column section, scaled_column figures and profile) of a case scene."""
    from granpetsc.config import load_scene
    from granpetsc_column.model import ScaledColumnModel

    scene = load_scene(path)
    return scene.section("column"), _solved(ScaledColumnModel(scene).solve())


def _solved(sol):
    from granpetsc_column.model import figures

    return {**figures(sol), "profile": ch7_scaling.profile_of(sol, 400)}


def model_with_cphi(column, target, iterations=30):
    """The column whose base coefficient equals ``target`` (the MD's C_φ): the a of
    C_φ = 1 + aη0χ(η0) found by the secant method on the solution's own η0 (to 1e-10), with
    the figures and profile of that solve; the other settings are the scene's."""
    import dataclasses

    from granpetsc_column.model import problem_from_column
    from granpetsc_column.solver import solve

    def miss(a):
        sol = solve(problem_from_column(dataclasses.replace(column, a=a)), tol=column.tolerance)
        return float(sol.state["cphi"]) - target, sol

    if target is None or not math.isfinite(target):
        raise ValueError(f"the MD gave no C_φ ({target}): too few occupied bins at the base")
    a0, a1 = column.a, column.a + max(1.0, column.a)
    f0, _ = miss(a0)
    f1, sol = miss(a1)
    for _ in range(iterations):
        if abs(f1) <= 1e-10 * target or f1 == f0:
            break
        a0, f0, a1 = a1, f1, a1 - f1 * (a1 - a0) / (f1 - f0)
        f1, sol = miss(a1)
    if abs(f1) > 1e-8 * target:
        raise RuntimeError(f"no a gives C_φ = {target:.4g} (last a = {a1:.4g}, miss {f1:.2g})")
    return {"a": a1, **_solved(sol)}


def md_scene(column, top_star, args):
    """The edmd scene of a case: the bed of N*, the drive of Fr, elastic walls, no lid, bins up
    to ``--height`` times ``top_star`` (column z*) above the base (at least 20 d): the MD bed may
    reach higher than the column's."""
    e = column.restitution
    root = math.sqrt(1.0 - e * e)
    radius = args.radius * DIAMETER
    count = max(1, round(column.N_star * math.pi * args.radius**2 / root))
    peak = math.sqrt(2.0 * column.Fr * GRAVITY * DIAMETER)          # ⟨V²⟩ = peak²/2 = Fr g d
    frequency = peak / (2.0 * math.pi * args.amplitude * DIAMETER)
    height_d = max(20.0, math.ceil(0.5 + args.height * top_star / root))
    return {
        "model": "edmd",
        "grains": {"count": int(count), "diameter": DIAMETER, "mass": MASS, "restitution": e},
        "cell": {"radius": radius, "height": f"{height_d:g}d"},
        "walls": {"base": {"model": "jenkins_louge", "restitution": 1.0},
                  "side": {"model": "jenkins_louge", "restitution": 1.0}},
        "forcing": {"model": "sine", "frequency": frequency, "velocity": peak},
        "numerics": {"grid": [2, int(round(height_d / args.bin))]},
        "edmd": {"warmup_collisions": args.warmup_collisions, "collisions": args.collisions,
                 "seed": args.seed, "tc": 1.0e-6, "v_min": 0.01, "lid": False,
                 "realisations": 1, "sample_interval": 2.0e-3},
    }


def md_profile(summary, e):
    """The MD profile in the column's variables: z* from a grain touching the base, T*, η."""
    import numpy as np

    root = math.sqrt(1.0 - e * e)
    prof = summary["profiles"]
    z = (np.asarray(prof["z_star"], float) - 0.5) * root
    T = np.array([np.nan if x is None else x for x in prof["T_star"]], float) * root
    eta = np.array([0.0 if x is None else x for x in prof["phi"]], float)
    return z, T, eta


def md_figures(summary, e, measured):
    """T0*, η0, η_max and z*_max (0 when the densest bin is the first above contact; the bins
    are 0.26 z* apart at the default 0.5 d and e = 0.85), z*_cm and C_φ of an MD run; η0 and C_φ
    are ``measured``'s (:func:`ch7_cphi_fit.measure_run`: both at the base values extrapolated
    to z = d/2), T0* extrapolated alike (:func:`ch7_cphi_fit.base_values`)."""
    import numpy as np

    root = math.sqrt(1.0 - e * e)
    z, T, eta = md_profile(summary, e)
    above = z >= 0.0
    k = int(np.argmax(np.where(above, eta, -1.0)))
    first = int(np.argmax(above & (eta > 0.0)))
    prof = summary["profiles"]
    return {"T0_star": ch7_cphi_fit.base_values(prof["z_star"], prof["T_star"]) * root,
            "phi0": measured["eta0"], "phi_max": float(eta[k]),
            "z_star_max": 0.0 if k == first else float(z[k]),
            "z_star_centre_of_mass": float(np.sum(z * eta) / np.sum(eta)),
            "C_phi": measured["C_phi"]}


def _rms(a):
    """Root mean square of array ``a`` (NaN when empty)."""
    import numpy as np

    return float(np.sqrt(np.mean(a * a))) if a.size else math.nan


def state_law(summary, e):
    """The MD's reduced pressure against η (thesis Fig. 7.12): the column's momentum balance
    d(ηZ(η)T*)/dz* = −η integrates to ηZ T* = m(z*), the mass above z* (exact for a stationary
    bed), so each bin gives p'_T = m/T* (and m/T_z*, with the vertical temperature) beside its η,
    to set against the equation of state ηZ(η) = η(1 + 4ηχ) (Eq. 7.6); bins with η ≥ 10⁻³."""
    import numpy as np

    from granpetsc_column.closures import ColumnClosure

    root = math.sqrt(1.0 - e * e)
    z, T, eta = md_profile(summary, e)
    Tz = np.array([np.nan if x is None else x for x in summary["profiles"]["Tz_star"]],
                  float) * root
    dz = float(z[1] - z[0])
    above = np.cumsum(eta[::-1])[::-1] * dz - 0.5 * eta * dz     # m at the bin centres
    use = (eta >= 1e-3) & (z >= 0.0) & np.isfinite(T) & np.isfinite(Tz)
    law = ColumnClosure().reduced_pressure(eta[use])[0]
    pT, pTz = above[use] / T[use], above[use] / Tz[use]
    dev, dev_z = pT / law - 1.0, pTz / law - 1.0
    worst = int(np.argmax(np.abs(dev))) if dev.size else 0
    return {"phi": eta[use].tolist(), "pT": pT.tolist(), "pTz": pTz.tolist(),
            "rms_pT_over_law": _rms(dev), "rms_pTz_over_law": _rms(dev_z),
            "max_pT_over_law": float(np.abs(dev).max()) if dev.size else math.nan,
            "max_pTz_over_law": float(np.abs(dev_z).max()) if dev.size else math.nan,
            "worst_z_star": float(z[use][worst]) if dev.size else math.nan}


def elastic_fraction(summary):
    """The share of the MD's collisions made elastic against inelastic collapse (TC model and
    below v_min)."""
    return summary["edmd"]["tc_fraction"] + summary["edmd"]["slow_elastic_fraction"]


def differences(model, summary, e):
    """RMS differences MD − model of η (over the model's η_max) on the MD bins between
    :data:`BED_MASS` of the MD bed's mass (the model's η is 0 above its profile's top, where
    10⁻⁴ of its mass lies above), and of T* (over the model's T0*) on those of them below that
    top; how many bins, and how many lie above the top."""
    import numpy as np

    z, T, eta = md_profile(summary, e)
    mass = np.cumsum(eta) / np.sum(eta)
    use = (mass >= BED_MASS[0]) & (mass <= BED_MASS[1]) & np.isfinite(T) & (z >= 0.0)
    prof = model["profile"]
    top = prof["z_star"][-1]
    low = use & (z <= top)
    Tm = np.interp(z[low], prof["z_star"], prof["T_star"])
    em = np.interp(z[use], prof["z_star"], prof["phi"], right=0.0)
    return {"T_rms_over_T0": _rms((T[low] - Tm) / model["T0_star"]),
            "eta_rms_over_eta_max": _rms((eta[use] - em) / model["phi_max"]),
            "bins": int(use.sum()), "bins_above_top": int((use & ~low).sum())}


def run_cases(cases, args, out):
    """Model solves and MD runs of every case, dealt over the ranks; {case: result} on rank 0,
    in order of (N*, Fr)."""
    from mpi4py import MPI

    from granpetsc.config import scene_from_dict
    from granpetsc_edmd.model import EDMDModel

    comm = MPI.COMM_WORLD
    mine = {}
    for i, (name, path) in enumerate(cases.items()):
        if i % comm.size != comm.rank:
            continue
        column, model = model_case(path)
        top = model["profile"]["z_star"][-1]
        raw = md_scene(column, top, args)
        d = Path(out) / f"edmd_{name}"
        d.mkdir(parents=True, exist_ok=True)
        scene = scene_from_dict(raw)
        summary = EDMDModel(scene, MPI.COMM_SELF).run(str(d))
        (d / "scene.yaml").write_text(scene.to_yaml(), encoding="utf-8")
        _simrun.write_json(d / "summary.json", summary)
        e = column.restitution
        measured = ch7_cphi_fit.measure_run(d, e)
        z, T, eta = md_profile(summary, e)
        mine[name] = {"scene": path.name, "N_star": column.N_star, "Fr": column.Fr, "e": e,
                      "grains": raw["grains"]["count"], "frequency_hz": raw["forcing"]["frequency"],
                      "run": str(d), "collisions": summary["collisions"],
                      "elastic_fraction": elastic_fraction(summary), "model": model,
                      "md": {**md_figures(summary, e, measured),
                             "profile": {"z_star": z.tolist(), "T_star": T.tolist(),
                                         "phi": eta.tolist()}},
                      "difference": differences(model, summary, e)}
        mine[name]["state_law"] = state_law(summary, e)
        with_md = model_with_cphi(column, mine[name]["md"]["C_phi"])
        mine[name]["model_md_cphi"] = with_md
        mine[name]["difference_md_cphi"] = differences(with_md, summary, e)
        print(f"  rank {comm.rank}: {name}: {raw['grains']['count']} grains, "
              f"{summary['collisions']} collisions -> {d}", flush=True)
    found = comm.gather(mine, root=0)
    if comm.rank != 0:
        return None
    merged = {k: v for part in found for k, v in part.items()}
    return dict(sorted(merged.items(), key=lambda kv: (kv[1]["N_star"], kv[1]["Fr"])))


def report(results, args):
    fmt = _simrun.fmt
    lines = ["# Ch. 7 profile cases: scaled column against hard-sphere MD (Figs. 7.2–7.11)\n",
             f"MD: {args.collisions} sampled collisions after {args.warmup_collisions}, cell radius "
             f"{args.radius:g} d, drive amplitude {args.amplitude:g} d, bins {args.bin:g} d, "
             f"seed {args.seed}; elastic base and side wall, no lid "
             f"(`tools/edmd_ch7_profiles.py`).\n",
             "Model / MD per quantity; RMS differences over the bins holding 1–99 % of the "
             "bed's mass.\n"]
    header = ["case", "grains", "f [kHz]", "T0*", "η0", "η_max", "z*_max", "z*_cm", "C_φ",
              "RMS ΔT*/T0*", "RMS Δη/η_max", "bins (above top)", "MD elastic"]
    rows = []
    for name, r in results.items():
        m, md, diff = r["model"], r["md"], r["difference"]
        pair = lambda key: f"{fmt(m[key])} / {fmt(md[key])}"  # noqa: E731
        rows.append([f"N* {r['N_star']:g}, Fr {r['Fr']:g}", r["grains"],
                     fmt(r["frequency_hz"] / 1e3), pair("T0_star"), pair("phi0"),
                     pair("phi_max"), pair("z_star_max"), pair("z_star_centre_of_mass"),
                     pair("C_phi"), fmt(diff["T_rms_over_T0"], ".2f"),
                     fmt(diff["eta_rms_over_eta_max"], ".2f"),
                     f"{diff['bins']} ({diff['bins_above_top']})",
                     f"{100 * r['elastic_fraction']:.1f} %"])
    lines += [_simrun.markdown_table(header, rows), "",
              "## The column with the MD's C_φ\n",
              "The same columns with a chosen so that their C_φ = 1 + aη0χ(η0) is the MD's: "
              "column / MD per quantity.\n"]
    header = ["case", "a", "T0*", "η0", "η_max", "z*_max", "z*_cm", "RMS ΔT*/T0*",
              "RMS Δη/η_max", "bins (above top)"]
    rows = []
    for r in results.values():
        m, md, diff = r["model_md_cphi"], r["md"], r["difference_md_cphi"]
        pair = lambda key: f"{fmt(m[key])} / {fmt(md[key])}"  # noqa: E731
        rows.append([f"N* {r['N_star']:g}, Fr {r['Fr']:g}", fmt(m["a"]), pair("T0_star"),
                     pair("phi0"), pair("phi_max"), pair("z_star_max"),
                     pair("z_star_centre_of_mass"), fmt(diff["T_rms_over_T0"], ".2f"),
                     fmt(diff["eta_rms_over_eta_max"], ".2f"),
                     f"{diff['bins']} ({diff['bins_above_top']})"])
    lines += [_simrun.markdown_table(header, rows), "",
              "## The MD's equation of state (Fig. 7.12)\n",
              "p'_T = m(z*)/T* per bin (m the mass above, the column's momentum balance) against "
              "ηZ(η) = η(1 + 4ηχ): RMS relative deviations, with T* and with the vertical T_z*.\n"]
    header = ["case", "η range", "RMS p'_T/ηZ − 1 (T*)", "max (T*)", "at z*", "RMS (T_z*)",
              "max (T_z*)"]
    rows = [[f"N* {r['N_star']:g}, Fr {r['Fr']:g}",
             f"{fmt(min(r['state_law']['phi']))}–{fmt(max(r['state_law']['phi']))}",
             fmt(r["state_law"]["rms_pT_over_law"], ".3f"),
             fmt(r["state_law"]["max_pT_over_law"], ".2f"), fmt(r["state_law"]["worst_z_star"]),
             fmt(r["state_law"]["rms_pTz_over_law"], ".3f"),
             fmt(r["state_law"]["max_pTz_over_law"], ".2f")] for r in results.values()]
    lines += [_simrun.markdown_table(header, rows), ""]
    return "\n".join(lines)


def plot(results, out):
    import numpy as np

    plt = _simrun.pyplot()
    n = len(results)
    fig, axes = plt.subplots(2, n, figsize=(3.2 * n, 6.0), squeeze=False)
    for j, (name, r) in enumerate(results.items()):
        for row, key, label in ((0, "T_star", "T*"), (1, "phi", "η")):
            ax = axes[row, j]
            ax.plot(r["model"]["profile"]["z_star"], r["model"]["profile"][key], "-",
                    label="scaled column")
            ax.plot(r["model_md_cphi"]["profile"]["z_star"], r["model_md_cphi"]["profile"][key],
                    "--", label="column, MD's C_φ")
            ax.plot(r["md"]["profile"]["z_star"], r["md"]["profile"][key], "o", ms=3,
                    label="hard-sphere MD")
            ax.set_xlabel("z*")
            ax.set_ylabel(label)
            z = r["md"]["profile"]["z_star"]
            mass = np.cumsum(r["md"]["profile"]["phi"]) / np.sum(r["md"]["profile"]["phi"])
            ax.set_xlim(0.0, max(r["model"]["profile"]["z_star"][-1],
                                 r["model_md_cphi"]["profile"]["z_star"][-1],
                                 z[int(np.searchsorted(mass, 0.99))]))
        axes[0, j].set_title(f"N* = {r['N_star']:g}, Fr = {r['Fr']:g}")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    _simrun.save_figure(fig, Path(out) / "ch7_profiles.png")

    from granpetsc_column.closures import ColumnClosure

    fig, ax = plt.subplots(figsize=(5.0, 4.0))
    top = max(max(r["state_law"]["phi"]) for r in results.values())
    eta = np.linspace(0.0, 1.1 * top, 200)
    ax.plot(eta, ColumnClosure().reduced_pressure(eta)[0], "k-", label="ηZ(η), Eq. 7.6")
    for r in results.values():
        ax.plot(r["state_law"]["phi"], r["state_law"]["pT"], "o", ms=3,
                label=f"MD N* = {r['N_star']:g}, Fr = {r['Fr']:g}")
    ax.set_xlabel("η")
    ax.set_ylabel("p'_T = m / T*")
    ax.legend(fontsize=7)
    fig.tight_layout()
    _simrun.save_figure(fig, Path(out) / "ch7_state_law.png")


def main(argv=None) -> int:
    from mpi4py import MPI

    args = parse_args(argv)
    out = Path(args.out)
    if MPI.COMM_WORLD.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    MPI.COMM_WORLD.Barrier()
    results = run_cases(case_scenes(args.cases), args, out)
    if results is None:
        return 0
    _simrun.write_json(out / "ch7_profiles.json",
                       {"settings": vars(args), "ranks": MPI.COMM_WORLD.size, "cases": results})
    text = report(results, args)
    (out / "ch7_profiles.md").write_text(text, encoding="utf-8")
    print(text)
    if not args.no_plots:
        plot(results, out)
    return 0


if __name__ == "__main__":
    _simrun.run_main(main)
