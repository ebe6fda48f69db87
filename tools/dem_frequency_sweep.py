#!/usr/bin/env python3
"""Base heat flux vs drive frequency at fixed base velocity with the DEM (thesis Fig. 5.16).

Runs the ``dem`` model on a scene (default ``configs/dem_highfreq_11khz.yaml``: 40 grains, R = 7 mm,
0.74 m/s peak-to-peak) for each frequency, keeping the peak base velocity of the scene, and
tabulates the base heat flux Q_b (the energy the base contacts give the grains per unit area and
time: base work minus what the contacts dissipate) against Richman's
flat-base value (thesis Eq. 3.34) evaluated with the DEM's own base temperature and
P = N m g / (π R²), and against the frequency-independent hard-sphere prediction of the steady
continuum model (``--continuum``, default configs/highfreq_11khz_steady.yaml: SSM-Jenkins with a
Richman base).  The thesis finds Q_b close to the hard-sphere value up to ~5 kHz, collapsing
towards ~20 kHz (grain–base contact ~40 µs becomes comparable to the period: the base work then
goes into the contact's damping, not into the grains; the base work is tabulated too).  Writes
``sweep.md``, ``sweep.json`` and ``sweep.png`` under ``--out``.

  tools/dem_frequency_sweep.py --out out/dem_sweep
  tools/dem_frequency_sweep.py --out /tmp/sw --freqs 2 20 --warmup 0.01 --duration 0.01   # quick

With ``--seeds`` the DEM runs once per seed and the table gives the mean DEM/Richman ratio ± its
standard deviation; ``--flux-table PATH`` writes that ratio as the flux-factor table F(f) of the
``frequency_flux`` forcings (granpetsc_forcing.frequency_flux; the shipped mustard-seed table is
granpetsc_forcing/data/flux_factor_mustard_seeds.csv, its command in its header).

The same frequencies as a resumable, parallel sweep (any number of ranks or a SLURM array) with a
collect step: ``granpetsc sweep configs/sweeps/dem_frequency.yaml -o DIR``, then
``granpetsc sweep collect DIR`` (table.csv: base.heat_flux, base.heat_flux_richman,
base.heat_flux_over_richman, base.base_work_flux per frequency) and
``granpetsc plot DIR --y base.heat_flux_over_richman``.  This tool adds the continuum reference.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _simrun  # noqa: E402

DEFAULT_FREQS_KHZ = (1.0, 2.0, 3.0, 5.0, 8.0, 11.11, 15.0, 20.0, 25.0, 30.0)


def run_one(scene_path, freq_hz, warmup, duration, grains=None, seed=None, phases=None):
    """One DEM run at ``freq_hz``; ``phases``: numerics.output_phases (default
    granpetsc_dem.measure.CYCLE_AVERAGE_PHASES), over which the base θ0 (and so the Richman
    reference) is the phase average (granpetsc_dem.measure.cycle_sums)."""
    from granpetsc.config import load_scene
    from granpetsc_dem.measure import CYCLE_AVERAGE_PHASES
    from granpetsc_dem.model import DEMModel

    phases = CYCLE_AVERAGE_PHASES if phases is None else phases
    sets = [f"forcing.frequency={freq_hz!r}", f"dem.warmup={warmup!r}", f"dem.duration={duration!r}",
            f"numerics.output_phases={phases}"]
    if grains:
        sets.append(f"grains.count={grains}")
    if seed is not None:
        sets.append(f"dem.seed={seed}")
    scene = load_scene(scene_path, sets)
    summary, wall = _simrun.run_model_in_process(DEMModel, scene, "dem_sweep_")
    base = summary["base"]
    return {"frequency_hz": freq_hz, "heat_flux_W_m2": base["heat_flux"],
            "base_work_W_m2": base["base_work_flux"], "richman_W_m2": base["heat_flux_richman"],
            "ratio": base["heat_flux_over_richman"],
            "base_T_star": base["T_star"], "peak_velocity_m_s": summary["drive"]["peak_velocity_m_s"],
            "grains": scene.grains.count, "wall_s": wall}


def run_continuum(scene_path, dem_scene_path, grains=None):
    """Base heat flux [W/m²] of the steady continuum model (frequency independent), with the
    DEM scene's grain count and rms base velocity."""
    from mpi4py import MPI

    from granpetsc.config import build_forcing, load_scene
    from granpetsc.hydro.model import KineticRZModel

    dem_scene = load_scene(dem_scene_path, [f"grains.count={grains}"] if grains else [])
    rms = build_forcing(dem_scene).rms_velocity
    scene = load_scene(scene_path, [f"grains.count={dem_scene.grains.count}",
                                    f"walls.base.rms_velocity={rms!r}"])
    with tempfile.TemporaryDirectory(prefix="dem_sweep_continuum_") as out:
        summary = KineticRZModel(scene, MPI.COMM_SELF).run(out)
    return {"heat_flux_W_m2": summary["base"]["heat_flux"], "status": summary["status"],
            "base_T_star": summary["base"]["T_star"], "scene": str(scene_path)}


def flux_factor_rows(rows):
    """Per frequency: mean and standard deviation of the DEM/Richman ratio over the seeds."""
    import numpy as np

    out = []
    for f in sorted({r["frequency_hz"] for r in rows}):
        ratios = np.array([r["ratio"] for r in rows if r["frequency_hz"] == f])
        out.append({"frequency_hz": f, "flux_factor": float(ratios.mean()),
                    "flux_factor_sd": float(ratios.std()), "seeds": ratios.size})
    return out


def table(rows, continuum):
    q_c = continuum["heat_flux_W_m2"] if continuum else None
    header = ["f (kHz)", "Q_b DEM (W/m²)", "base work DEM (W/m²)", "Q_b Richman (W/m²)",
              "DEM / Richman", "base T*"] + (["DEM / continuum"] if q_c else [])
    body = [[f"{r['frequency_hz'] / 1e3:.2f}", f"{r['heat_flux_W_m2']:.4g}", f"{r['base_work_W_m2']:.4g}",
             f"{r['richman_W_m2']:.4g}", f"{r['ratio']:.3f}",
             r["base_T_star"] if r["base_T_star"] is None else round(r["base_T_star"], 3)]
            + ([f"{r['heat_flux_W_m2'] / q_c:.3f}"] if q_c else []) for r in rows]
    text = _simrun.markdown_table(header, body)
    if q_c:
        text += (f"\n\nContinuum steady model ({continuum['scene']}, status {continuum['status']}): "
                 f"Q_b = {q_c:.4g} W/m², base T* = {continuum['base_T_star']:.3f}.")
    return text


def plot(rows, path, continuum=None):
    plt = _simrun.pyplot()

    f = [r["frequency_hz"] / 1e3 for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(f, [r["heat_flux_W_m2"] for r in rows], "o-", label="soft-sphere DEM")
    ax.plot(f, [r["base_work_W_m2"] for r in rows], "^-.", color="0.5", label="DEM base work")
    ax.plot(f, [r["richman_W_m2"] for r in rows], "s--", label="Richman (Eq. 3.34, DEM base T)")
    ax.set_xlabel("base frequency (kHz)")
    ax.set_ylabel("base heat flux Q_b (W/m²)")
    ax.set_title(f"{rows[0]['grains']} grains, peak base velocity {rows[0]['peak_velocity_m_s']:.2f} m/s")
    if continuum:
        ax.axhline(continuum["heat_flux_W_m2"], color="k", ls=":",
                   label="continuum steady model (hard spheres, Richman base)")
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.legend()
    _simrun.save_figure(fig, path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default=str(_simrun.REPO / "configs" / "dem_highfreq_11khz.yaml"))
    ap.add_argument("--freqs", nargs="+", type=float, default=list(DEFAULT_FREQS_KHZ), help="kHz")
    ap.add_argument("--warmup", type=float, default=0.3,
                    help="s before sampling (default 0.3: the bed settles slowest at high frequency)")
    ap.add_argument("--duration", type=float, default=0.3, help="s sampled (default 0.3)")
    ap.add_argument("--grains", type=int, help="override grains.count")
    ap.add_argument("--seeds", nargs="+", type=int, default=[None],
                    help="DEM seeds, one run each (default: the scene's)")
    ap.add_argument("--flux-table", help="write the mean DEM/Richman ratio per frequency as a "
                    "flux-factor table (CSV) for the frequency_flux forcings")
    ap.add_argument("--continuum", default=str(_simrun.REPO / "configs" / "highfreq_11khz_steady.yaml"),
                    help="steady kinetic_rz scene giving the hard-sphere prediction ('' to skip)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    continuum = run_continuum(args.continuum, args.scene, args.grains) if args.continuum else None
    if continuum:
        print(f"continuum steady model: Q_b = {continuum['heat_flux_W_m2']:.4g} W/m^2", flush=True)
    rows = []
    for f in args.freqs:
        for seed in args.seeds:
            row = run_one(args.scene, f * 1e3, args.warmup, args.duration, args.grains, seed)
            row["seed"] = seed
            rows.append(row)
            print(f"{f:6.2f} kHz seed {seed}: Q_b = {row['heat_flux_W_m2']:.4g} W/m^2, Richman "
                  f"{row['richman_W_m2']:.4g}, ratio {row['ratio']:.3f} ({row['wall_s']:.1f} s)",
                  flush=True)
    text = table(rows, continuum)
    factors = flux_factor_rows(rows)
    text += "\n\n" + _simrun.markdown_table(
        ["f (kHz)", "DEM / Richman, mean over seeds", "sd", "seeds"],
        [[f"{r['frequency_hz'] / 1e3:.2f}", f"{r['flux_factor']:.3f}", f"{r['flux_factor_sd']:.3f}",
          r["seeds"]] for r in factors])
    print(text)
    (out / "sweep.md").write_text(text + "\n")
    _simrun.write_json(out / "sweep.json", {"dem": rows, "continuum": continuum,
                                            "flux_factor": factors})
    if args.flux_table:
        from granpetsc_forcing.frequency_flux import write_flux_table

        write_flux_table(args.flux_table, factors, [
            "Base heat-flux factor F(f) = Q_b(soft-sphere DEM) / Q_b(Richman, thesis Eq. 3.34 at "
            "the DEM's base temperature)",
            f"(thesis Sec. 5.6, Fig. 5.16), mean over {len(args.seeds)} seed(s); scene "
            f"{Path(args.scene).name}, {rows[0]['grains']} grains, peak base velocity "
            f"{rows[0]['peak_velocity_m_s']:.3g} m/s, warm-up {args.warmup:g} s, sampled "
            f"{args.duration:g} s. Written by",
            "tools/dem_frequency_sweep.py " + shlex.join(argv if argv is not None else sys.argv[1:])])
        print(f"wrote the flux-factor table {args.flux_table}")
    plot(rows, out / "sweep.png", continuum)
    print(f"wrote {out / 'sweep.md'}, sweep.json, sweep.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
