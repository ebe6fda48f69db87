#!/usr/bin/env python3
"""Fit a in the base-flux coefficient C_φ = 1 + a η0 χ(η0) (thesis Eq. 7.16, Figs. 7.16–7.18).

From particle runs of vibrated beds (``granpetsc run`` output directories of the ``dem`` or
``edmd`` model: summary.json + scene.yaml), per run: the base heat flux J [W/m²]
(``base.heat_flux``, energy the base gives the grains), the base packing fraction η0 and
temperature θ0 (quadratic extrapolation of the first three occupied bins at or above z = d/2 to
the height of a grain touching the base, z = d/2, as the thesis extrapolates its first three grid
points, §7.6), and ⟨V²⟩ of the drive.  Eq. 7.15 reads
κ_c |dT*/dz*|_0 = C_φ η0 Fr; the scaled flux is q* = κ_c √T0* |dT*/dz*|_0, so in physical units

    C_φ = J_b*/(η0 Fr),   J_b* = J d²/(m g √θ0)   ⇔   C_φ = J d³/(m η0 ⟨V²⟩ √θ0),

independent of g and e.  For each e the tool fits a with the thesis's intercept 1 (least squares
of C_φ − 1 = a x, x = η0χ(η0), with its standard error) and, as a check of that form, a free
intercept c0 + b x; Richman's elastic flat base (thesis Eq. 3.34 with the Jenkins–Richman
pressure) gives C_φ = √(2/π)(6/π)·2 (1 + 2(1+e)x)·√(θ0/(θ0+⟨V²⟩)), i.e. 12√2/π^{3/2} ≈ 3.05 at
η0 → 0: the thesis's intercept 1 is not what the kinetic-theory normalisation gives (reported).

With ``--run`` the tool first makes the runs, with ``--source`` (default ``dem``):

* ``dem``, the soft-sphere DEM: it has no constant-restitution contact (only the Kuwabara–Kono
  law, Eq. 5.1, whose e falls with impact speed), so the grain–grain damping γ is calibrated to
  give e at ``--impact-speed``;
* ``edmd``, the event-driven hard-sphere MD (the thesis's own MD, §2.2): constant restitution e
  grain–grain (Eq. 2.10), ``--warmup-collisions`` then ``--collisions`` sampled collisions, the
  TC model (t_c = 1 µs) and elastic impacts below 1 cm/s against inelastic collapse.

Both use the same vibrated bed (ch. 5 mustard seeds, R = 7 mm, sine drive), elastic base and side
walls (the thesis's MD used e_base = 1 and elastic side walls), no lid, the same (e, grain count,
drive) points; different grain counts give the spread of η0.  Runs are dealt over MPI ranks.  The
measurement and the fit are the same for both (the EDMD writes the DEM's summary fields); runs of
either model can be fitted together, the fits are kept apart per model.

  tools/ch7_cphi_fit.py --run --out out/cphi                     # DEM runs (a few minutes) + fit
  tools/ch7_cphi_fit.py --run --source edmd --out out/cphi_md    # hard-sphere MD runs + fit
  tools/ch7_cphi_fit.py --out out/cphi RUN_DIR [RUN_DIR ...]     # fit existing runs
  tools/ch7_cphi_fit.py --run --out /tmp/cphi --e 0.85 --grains 20 60 --warmup 0.02 --duration 0.03
  tools/ch7_cphi_fit.py --run --source edmd --out /tmp/cphi --e 0.85 --grains 20 60 \
      --warmup-collisions 20000 --collisions 50000
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _simrun  # noqa: E402

RICHMAN_DILUTE = 12.0 * math.sqrt(2.0) / math.pi**1.5


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="*", help="run directories (summary.json + scene.yaml) to fit")
    p.add_argument("--out", default="out/cphi", help="output directory (default: %(default)s)")
    p.add_argument("--run", action="store_true", help="make the runs first (under --out)")
    p.add_argument("--source", choices=sorted(RUNNERS), default="dem",
                   help="particle model of --run: soft-sphere dem or hard-sphere edmd "
                        "(default dem)")
    p.add_argument("--e", type=float, nargs="+", default=[0.70, 0.85, 0.98],
                   help="grain-grain restitution targets (default: 0.70 0.85 0.98)")
    p.add_argument("--grains", type=int, nargs="+", default=[15, 30, 60, 100, 160],
                   help="grain counts per e (default: 15 30 60 100 160)")
    p.add_argument("--impact-speed", type=float, default=0.5,
                   help="speed [m/s] at which the grain-grain e is calibrated (default 0.5)")
    p.add_argument("--frequency", type=float, default=200.0, help="drive frequency [Hz] (200)")
    p.add_argument("--velocity", type=float, default=0.5, help="peak base velocity [m/s] (0.5)")
    p.add_argument("--warmup", type=float, default=0.1, help="DEM warm-up [s] (0.1)")
    p.add_argument("--duration", type=float, default=0.2, help="DEM sampled time [s] (0.2)")
    p.add_argument("--warmup-collisions", type=int, default=200_000,
                   help="EDMD warm-up collisions (200000)")
    p.add_argument("--collisions", type=int, default=1_000_000,
                   help="EDMD sampled collisions (1000000)")
    p.add_argument("--seed", type=int, default=1, help="EDMD seed of the insertion (1)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG")
    return p.parse_args(argv)


# ----------------------------------------------------------------------------- runs


def bed_scene(model, e_target, count, args):
    """The vibrated bed of a C_φ run (ch. 5 mustard seeds, R = 7 mm, elastic walls, no lid)."""
    from granpetsc_dem.measure import CYCLE_AVERAGE_PHASES

    return {
        "model": model,
        "grains": {"count": int(count), "diameter": 2.3e-3, "mass": 6.47e-6, "restitution": e_target},
        "cell": {"radius": 7.0e-3, "height": "60d"},
        "walls": {"base": {"model": "jenkins_louge", "restitution": 1.0},
                  "side": {"model": "jenkins_louge", "restitution": 1.0}},
        "forcing": {"model": "sine", "frequency": args.frequency, "velocity": args.velocity},
        # the cycle-averaged θ0 is the phase average (granpetsc_dem.measure.cycle_sums)
        "numerics": {"grid": [2, 120], "output_phases": CYCLE_AVERAGE_PHASES},
    }


def dem_scene(e_target, gamma_gg, count, args):
    """:func:`bed_scene` for the DEM, grain–grain damping ``gamma_gg`` (Eq. 5.1), elastic walls."""
    return {**bed_scene("dem", e_target, count, args),
            "dem": {"dt": 1.0e-6, "warmup": args.warmup, "duration": args.duration,
                    "sample_interval": 1.0e-4, "lid": False,
                    "grain_grain": {"k": 5.60e6, "gamma": gamma_gg},
                    "grain_base": {"k": 1.47e7, "gamma": 0.0},
                    "grain_wall": {"k": 1.45e7, "gamma": 0.0}}}


def edmd_scene(e_target, count, args):
    """:func:`bed_scene` for the hard-sphere MD: constant restitution ``e_target`` (Eq. 2.10)."""
    return {**bed_scene("edmd", e_target, count, args),
            "edmd": {"warmup_collisions": args.warmup_collisions, "collisions": args.collisions,
                     "seed": args.seed, "tc": 1.0e-6, "v_min": 0.01, "sample_interval": 1.0e-4,
                     "lid": False, "realisations": 1}}


def calibrate_gamma(e_target, speed, diameter=2.3e-3, mass=6.47e-6, k=5.60e6, dt=1.0e-6):
    """Grain–grain γ [N s m^-3/2] of Eq. 5.1 giving restitution ``e_target`` at ``speed``."""
    from granpetsc_dem.scene import Dem
    from granpetsc_dem.collision import collide, contacts_from_dem

    def e_of(gamma):
        contacts = contacts_from_dem(Dem())
        contacts["grain_grain"] = (k, gamma)
        return collide("grain-grain", speed, diameter=diameter, mass=mass, contacts=contacts,
                       dt=dt)["e"]

    lo, hi = 0.0, 10.0
    while e_of(hi) > e_target:
        hi *= 2.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if e_of(mid) > e_target else (lo, mid)
    gamma = 0.5 * (lo + hi)
    return gamma, e_of(gamma)


def dem_jobs(args):
    """(raw scene, run record) per (e, count) for the DEM; γ calibrated on rank 0."""
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    gammas = {e: calibrate_gamma(e, args.impact_speed) for e in args.e} if comm.rank == 0 else None
    gammas = comm.bcast(gammas, root=0)
    return {(e, n): (dem_scene(e, gammas[e][0], n, args),
                     {"e_target": e, "gamma_grain_grain": gammas[e][0],
                      "e_at_impact_speed": gammas[e][1], "impact_speed_m_s": args.impact_speed})
            for e in args.e for n in args.grains}


def edmd_jobs(args):
    """(raw scene, run record) per (e, count) for the hard-sphere MD."""
    return {(e, n): (edmd_scene(e, n, args), {"e_target": e}) for e in args.e for n in args.grains}


def _model_class(source):
    if source == "edmd":
        from granpetsc_edmd.model import EDMDModel

        return EDMDModel
    from granpetsc_dem.model import DEMModel

    return DEMModel


#: ``--source`` -> the job maker of its runs.
RUNNERS = {"dem": dem_jobs, "edmd": edmd_jobs}


def make_runs(args, out):
    """Runs of ``args.source`` for every (e, count), dealt over the MPI ranks (each run serial);
    returns the run directories."""
    from mpi4py import MPI

    from granpetsc.config import scene_from_dict
    from granpetsc.io.atomic import write_json

    comm = MPI.COMM_WORLD
    jobs = RUNNERS[args.source](args)
    model = _model_class(args.source)
    dirs = {key: Path(out) / f"{args.source}_e{key[0]:g}_n{key[1]}" for key in jobs}
    for i, key in enumerate(jobs):
        if i % comm.size != comm.rank:
            continue
        d = dirs[key]
        d.mkdir(parents=True, exist_ok=True)
        raw, record = jobs[key]
        scene = scene_from_dict(raw)
        summary = model(scene, MPI.COMM_SELF).run(str(d))
        summary["cphi_run"] = {"source": args.source, **record}
        (d / "scene.yaml").write_text(scene.to_yaml(), encoding="utf-8")
        write_json(d / "summary.json", summary)
        print(f"  rank {comm.rank}: {args.source} e = {key[0]:g}, {key[1]} grains -> {d}",
              flush=True)
    comm.Barrier()
    return [str(dirs[key]) for key in jobs]


# ----------------------------------------------------------------------------- measurement


def base_values(z_star, values, diameter_units=True):
    """Quadratic through the first three occupied bins centred at or above z* = 1/2 (a grain on
    the base), evaluated there; ``values`` NaN/0 in empty bins are skipped, and so are bins below
    z* = 1/2, where a grain's centre is only in rare samples (DEM: overlapping the base; EDMD: a
    few samples, e.g. φ < 10⁻⁵ at 15 grains): such a near-zero first point made the extrapolated
    η0 of the dilute EDMD beds differ by up to 70 % between seeds."""
    import numpy as np

    z = np.asarray(z_star, dtype=float)
    v = np.asarray([np.nan if x is None else x for x in values], dtype=float)
    use = np.flatnonzero(np.isfinite(v) & (v > 0) & (z >= 0.5 - 1e-9))[:3]
    if use.size < 3:
        raise ValueError("fewer than three occupied bins near the base")
    return float(np.polyval(np.polyfit(z[use], v[use], 2), 0.5))


def measure_run(run_dir, e=None):
    """{source, e, eta0, theta0, J, V2, C_phi, C_phi_richman, Fr, J_b_star} of one run directory
    (a ``dem`` or ``edmd`` run: both write ``profiles``, ``base.heat_flux`` and ``drive``)."""
    from granpetsc.config import load_scene
    from granpetsc_closures.radial_distribution import carnahan_starling

    d = Path(run_dir)
    summary = json.loads((d / "summary.json").read_text())
    scene = load_scene(d / "scene.yaml")
    g = scene.grains
    grav = 9.81
    prof = summary["profiles"]
    eta0 = base_values(prof["z_star"], prof["phi"])
    theta0 = base_values(prof["z_star"], prof["T_star"]) * grav * g.diameter
    J = summary["base"]["heat_flux"]
    V2 = summary["drive"]["rms_velocity_m_s"] ** 2
    e = e if e is not None else summary.get("cphi_run", {}).get("e_target", g.restitution)
    cphi = J * g.diameter**3 / (g.mass * eta0 * V2 * math.sqrt(theta0))
    chi = float(carnahan_starling(eta0)[0])
    # the base packing the column model would assign: η0 Z(η0) θ0 ρ_p = N m g/A (weight of the bed)
    from granpetsc_column.closures import ColumnClosure

    weight = g.count * g.mass * grav / (math.pi * scene.cell.radius**2)
    eta_h = float(ColumnClosure().packing(weight / (g.density * theta0)))
    # Richman's elastic base, J = (2/π)^½ p 2V²/√(θ+V²), p = ρ_p η θ (1 + 2(1+e) η χ)
    richman = (RICHMAN_DILUTE * (1.0 + 2.0 * (1.0 + e) * eta0 * chi)
               * math.sqrt(theta0 / (theta0 + V2)))
    return {"run": str(d), "source": summary["model"], "e": float(e), "grains": g.count,
            "eta0": eta0, "chi0": chi,
            "theta0_m2_s2": theta0, "J_W_m2": J, "V2_m2_s2": V2, "Fr": V2 / (grav * g.diameter),
            "J_b_star": J * g.diameter**2 / (g.mass * grav * math.sqrt(theta0)),
            "C_phi": cphi, "C_phi_richman": richman, "eta0_hydrostatic": eta_h,
            "chi0_hydrostatic": float(carnahan_starling(eta_h)[0]),
            "C_phi_hydrostatic": J * g.diameter**3 / (g.mass * eta_h * V2 * math.sqrt(theta0))}


def fit(points, suffix=""):
    """a of C_φ = 1 + a x with its standard error, and the free line c0 + b x (x = η0 χ);
    ``suffix`` "_hydrostatic" fits the η0 from the bed's weight instead of the extrapolated one."""
    import numpy as np

    x = np.array([p["eta0" + suffix] * p["chi0" + suffix] for p in points])
    y = np.array([p["C_phi" + suffix] for p in points])
    a = float(np.sum(x * (y - 1.0)) / np.sum(x * x))
    res = y - 1.0 - a * x
    n = x.size
    sigma_a = float(math.sqrt(np.sum(res**2) / max(n - 1, 1) / np.sum(x * x))) if n > 1 else math.nan
    out = {"n": n, "a": a, "sigma_a": sigma_a, "rms_residual": float(np.sqrt(np.mean(res**2))),
           "eta0_range": [float(min(p["eta0" + suffix] for p in points)),
                          float(max(p["eta0" + suffix] for p in points))]}
    if n >= 3:
        (b, c0), cov = np.polyfit(x, y, 1, cov=True)
        out.update(free_intercept=float(c0), free_slope=float(b),
                   sigma_free_intercept=float(math.sqrt(cov[1, 1])),
                   sigma_free_slope=float(math.sqrt(cov[0, 0])),
                   free_a=float(b / c0))
    return out


THESIS_A = {0.70: 4.14, 0.85: 5.31, 0.98: 5.97}


def group_fits(points):
    """{source: {e: {"extrapolated": fit, "weight": fit}}} of the measured points."""
    out = {}
    for src, e in sorted({(p["source"], p["e"]) for p in points}):
        pts = [p for p in points if p["source"] == src and p["e"] == e]
        out.setdefault(src, {})[e] = {"extrapolated": fit(pts), "weight": fit(pts, "_hydrostatic")}
    return out


def report(points, fits):
    fmt = _simrun.fmt
    lines = ["# C_φ fit (thesis Eq. 7.16, Figs. 7.16–7.18)\n",
             "C_φ = J d³/(m η0 ⟨V²⟩ √θ0) per run; thesis form C_φ = 1 + a η0 χ(η0). η0 extrapolated "
             "from the first three bins (the thesis's way), or from the bed's weight through the "
             "equation of state (η0 Z(η0) ρ_p θ0 = N m g/A, what the column model imposes).\n"]
    header = ["model", "e", "η0 from", "runs", "η0 range", "a (intercept 1)", "± σ", "thesis a",
              "free c0", "free b", "b/c0"]
    rows = [[src, fmt(e), how, f["n"], f"{f['eta0_range'][0]:.3f}–{f['eta0_range'][1]:.3f}",
             fmt(f["a"], ".3f"), fmt(f["sigma_a"], ".3f"), fmt(THESIS_A.get(round(e, 2))),
             fmt(f.get("free_intercept"), ".3f"), fmt(f.get("free_slope"), ".3f"),
             fmt(f.get("free_a"), ".3f")]
            for src, per_e in fits.items() for e, both in per_e.items() for how, f in both.items()]
    lines += [_simrun.markdown_table(header, rows), "", "## Runs\n"]
    header = ["model", "e", "grains", "η0", "η0 weight", "θ0 (m²/s²)", "J (W/m²)", "Fr", "J_b*",
              "C_φ", "C_φ weight", "C_φ Richman"]
    rows = [[p["source"], fmt(p["e"]), p["grains"], fmt(p["eta0"], ".4f"),
             fmt(p["eta0_hydrostatic"], ".4f"),
             fmt(p["theta0_m2_s2"], ".4g"), fmt(p["J_W_m2"], ".4g"), fmt(p["Fr"], ".3g"),
             fmt(p["J_b_star"], ".4g"), fmt(p["C_phi"], ".3f"), fmt(p["C_phi_hydrostatic"], ".3f"),
             fmt(p["C_phi_richman"], ".3f")] for p in points]
    lines += [_simrun.markdown_table(header, rows), ""]
    return "\n".join(lines) + "\n"


def plot(points, fits, out):
    import numpy as np

    plt = _simrun.pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for src, e, both in ((s, e, b) for s, per_e in fits.items() for e, b in per_e.items()):
        f = both["extrapolated"]
        pts = [p for p in points if p["source"] == src and p["e"] == e]
        x = np.array([p["eta0"] for p in pts])
        line = ax.plot(x, [p["C_phi"] for p in pts], "o" if src == "dem" else "s",
                       label=f"{src} e = {e:g}")[0]
        eta = np.linspace(0.0, max(x.max(), 0.05) * 1.1, 50)
        from granpetsc_closures.radial_distribution import carnahan_starling

        gx = eta * carnahan_starling(eta)[0]
        ax.plot(eta, 1 + f["a"] * gx, "-", color=line.get_color(), label=f"1 + {f['a']:.2f} ηχ")
        ax.plot(x, [p["C_phi_richman"] for p in pts], "x", color=line.get_color())
    ax.set(xlabel="η0", ylabel="C_φ", title="C_φ (o DEM, □ MD, x Richman at the run's η0, θ0)")
    ax.legend(fontsize=7)
    _simrun.save_figure(fig, out / "cphi_fit.png")


def main(argv=None) -> int:
    args = parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs = list(args.runs)
    if args.run:
        runs += make_runs(args, out)
        from mpi4py import MPI

        if MPI.COMM_WORLD.rank != 0:
            return 0
    if not runs:
        raise SystemExit("error: give run directories or --run")
    points = sorted((measure_run(r) for r in runs),
                    key=lambda p: (p["source"], p["e"], p["grains"]))
    fits = group_fits(points)
    _simrun.write_json(out / "cphi_fit.json", {"points": points,
                                               "fits": {src: {str(e): v for e, v in per_e.items()}
                                                        for src, per_e in fits.items()},
                                               "richman_dilute_C_phi": RICHMAN_DILUTE})
    text = report(points, fits)
    (out / "cphi_fit.md").write_text(text, encoding="utf-8")
    if not args.no_plots:
        plot(points, fits, out)
    print(text)
    return 0


if __name__ == "__main__":
    _simrun.run_main(main)
