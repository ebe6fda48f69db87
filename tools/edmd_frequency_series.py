#!/usr/bin/env python3
"""Thesis Fig. 5.21: granular temperature T*(z*) of 80 grains at an rms base velocity V_b* = 1.17
for drive frequencies from 55 Hz to 11 kHz, hard-sphere MD against the steady continuum model
(SSH-Jenkins, frequency independent) and the time-dependent one (ATD-Jenkins).

Each frequency is one event-driven MD run of ``configs/dem_highfreq_11khz.yaml`` with
``model=edmd``, 80 grains and the peak base velocity √2 V_b* √(g d) (tools/edmd_base_flux.run_one);
with ``--continuum configs/highfreq_11khz_steady.yaml`` also the steady model with the same grains
and rms velocity
(the wall's rms_velocity set to V_b* √(g d)); with ``--atd configs/highfreq_atd_jenkins.yaml`` the
time-dependent model in the shaking frame at each of ``--atd-freqs`` (default ``--freqs``), with
the same grains and the peak base velocity (forcing.velocity), its cycle-averaged T*(z*) over the
last cycle.  The bed relaxes in a time that is about fixed in seconds, so a cycle-to-cycle change
says little at kHz drives (thousands of cycles, each changing the state a little): the run may
declare its periodic state only after ``--atd-settle`` seconds of drive (numerics.min_cycles =
⌈settle·f⌉, numerics.cycles = ⌈2·settle·f⌉).  Writes ``series.md``, ``.json`` and ``.png`` under
``--out``.

  tools/edmd_frequency_series.py --out /tmp/fs --continuum configs/highfreq_11khz_steady.yaml
  tools/edmd_frequency_series.py --out /tmp/fs --freqs 55 11110 --collisions 100000
  tools/edmd_frequency_series.py --out /tmp/fs --continuum configs/highfreq_11khz_steady.yaml \
      --atd configs/highfreq_atd_jenkins.yaml --atd-freqs 55 110 440
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _simrun as sr  # noqa: E402
from edmd_base_flux import SCENE, run_one  # noqa: E402

D, G = 2.3e-3, 9.81
FREQS = (55.0, 110.0, 440.0, 1760.0, 5000.0, 11110.0)
#: Heights z* of the trend table, and the top of the mean: the thesis's hydrodynamic limit at
#: 55 Hz (z* = 7.4, thesis.txt line 992).
TREND_Z = (1.0, 3.0, 6.0)
MEAN_TOP = 7.4


def steady_profile(scene_path, grains, rms):
    """T*(z*) and base values of the steady continuum model with ``grains`` and rms base velocity."""
    from granpetsc.config import load_scene
    from granpetsc.hydro.model import KineticRZModel

    scene = load_scene(scene_path, [f"grains.count={grains}", f"walls.base.rms_velocity={rms!r}"])
    s, _ = sr.run_model_in_process(KineticRZModel, scene, "edmd_series_steady_")
    return {"z_star": s["profiles"]["z_star"], "T_star": s["profiles"]["T_star"],
            "status": s["status"], "base_T_star": s["base"]["T_star"], "scene": str(scene_path)}


def atd_profile(scene_path, grains, freq_hz, peak, settle_s, extra=()):
    """Cycle-averaged T*(z*) of the time-dependent continuum model driven at ``freq_hz`` [Hz] with
    peak base velocity ``peak`` [m/s], periodic no earlier than ``settle_s`` [s] of drive;
    ``extra``: more scene overrides."""
    from granpetsc.config import load_scene
    from granpetsc.hydro.model import KineticRZModel

    settle = max(1, math.ceil(settle_s * freq_hz))
    sets = [f"grains.count={grains}", f"forcing.frequency={freq_hz!r}",
            f"forcing.velocity={peak!r}", *extra]
    scene = load_scene(scene_path, sets)
    least = max(scene.numerics.min_cycles, settle)
    sets += [f"numerics.min_cycles={least}",
             f"numerics.cycles={max(scene.numerics.cycles, 2 * least)}"]
    s, wall = sr.run_model_in_process(KineticRZModel, load_scene(scene_path, sets),
                                      "edmd_series_atd_")
    return {"frequency_hz": freq_hz, "z_star": s["profiles"]["z_star"],
            "T_star": s["profiles"]["T_star"], "source": s["profiles"]["source"],
            "status": s["status"], "base_T_star": s["base"]["T_star"], "cycles": s["cycles_run"],
            "min_cycles": least, "steps": s["steps"], "simulated_s": s["t_end_s"],
            "wall_s": wall, "warnings": s["warnings"], "scene": str(scene_path)}


def trend(z, T):
    """T* at :data:`TREND_Z` and the mean over z* ≤ :data:`MEAN_TOP` of the profile T(z)."""
    z, T = np.asarray(z, float), np.asarray(T, float)
    return [float(np.interp(h, z, T)) for h in TREND_Z] + [float(np.mean(T[z <= MEAN_TOP]))]


def trend_table(rows, steady, atd):
    """Markdown table of :func:`trend` for every MD, ATD and SSH curve."""
    curves = [(f"MD {r['frequency_hz']:g} Hz", r, "") for r in rows]
    curves += [(f"ATD-Jenkins {a['frequency_hz']:g} Hz", a,
                f"{a['status']}, {a['cycles']} cycles ({a['simulated_s']:.3g} s), "
                f"{a['wall_s']:.0f} s wall") for a in atd]
    if steady:
        curves.append(("SSH-Jenkins", steady, steady["status"]))
    header = ["curve"] + [f"T* at z* = {h:g}" for h in TREND_Z] + \
        [f"mean T*, z* ≤ {MEAN_TOP:g}", "base T*", "run"]
    body = [[name] + [sr.fmt(v) for v in trend(c["z_star"], c["T_star"])] +
            [sr.fmt(c["base_T_star"]), note] for name, c, note in curves]
    return sr.markdown_table(header, body)


def main(argv=None):
    from granpetsc_dem.measure import CYCLE_AVERAGE_PHASES

    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--freqs", nargs="+", type=float, default=list(FREQS), help="Hz")
    ap.add_argument("--grains", type=int, default=80)
    ap.add_argument("--vb-star", type=float, default=1.17, help="rms base velocity / √(g d)")
    ap.add_argument("--warmup", type=int, default=200_000, help="warm-up collisions")
    ap.add_argument("--collisions", type=int, default=600_000, help="sampled collisions")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--md-phases", type=int, default=CYCLE_AVERAGE_PHASES,
                    help="numerics.output_phases of the MD runs: its cycle-averaged θ is the "
                         "average of the phase-resolved θ (granpetsc_dem.measure.cycle_sums)")
    ap.add_argument("--continuum", default="",
                    help="steady kinetic_rz scene to compare with, e.g. "
                         "configs/highfreq_11khz_steady.yaml (slow: minutes on a shared core)")
    ap.add_argument("--atd", default="",
                    help="time-dependent kinetic_rz scene to compare with, e.g. "
                         "configs/highfreq_atd_jenkins.yaml (slow at kHz drives)")
    ap.add_argument("--atd-freqs", nargs="+", type=float, default=None,
                    help="Hz of the ATD runs (default: --freqs)")
    ap.add_argument("--atd-settle", type=float, default=1.4,
                    help="s of drive before an ATD run may be periodic")
    ap.add_argument("--atd-set", action="append", default=[], metavar="KEY=VALUE",
                    help="more overrides of the ATD scene, e.g. numerics.grid=[4,10]")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    peak = math.sqrt(2.0) * args.vb_star * math.sqrt(G * D)
    rows = []
    for f in args.freqs:
        row = run_one(SCENE, args.grains, f, args.warmup, args.collisions, args.seed,
                      (f"forcing.velocity={peak!r}", f"numerics.output_phases={args.md_phases}"))
        rows.append(row)
        print(f"{f:8.1f} Hz: mean c* {row['sound_speed_star_mean']:.3f}, base T* "
              f"{row['base_T_star']:.3f} ({row['simulated_s']:.3g} s simulated)", flush=True)
    steady = steady_profile(args.continuum, args.grains, peak / math.sqrt(2.0)) if args.continuum \
        else None
    atd = []
    for f in (args.atd_freqs or args.freqs) if args.atd else ():
        a = atd_profile(args.atd, args.grains, f, peak, args.atd_settle, args.atd_set)
        atd.append(a)
        print(f"{f:8.1f} Hz ATD: {a['status']} after {a['cycles']} cycles ({a['simulated_s']:.3g} s"
              f" simulated, {a['steps']} steps, {a['wall_s']:.1f} s wall), base T* "
              f"{a['base_T_star']:.3f}", flush=True)

    z = np.array(rows[0]["z_star"], float)
    header = ["z*"] + [f"T* MD {r['frequency_hz']:g} Hz" for r in rows]
    body = [[sr.fmt(z[k], ".2f")] + [sr.fmt(float(np.array(r["T_star"], float)[k]))
                                     for r in rows] for k in range(z.size)]
    continuum = [(f"T* ATD-Jenkins {a['frequency_hz']:g} Hz", a) for a in atd]
    continuum += [("T* SSH-Jenkins", steady)] if steady else []
    for name, c in continuum:
        header.append(name)
        zc, tc = np.array(c["z_star"], float), np.array(c["T_star"], float)
        for k, row in enumerate(body):
            row.append(sr.fmt(float(np.interp(z[k], zc, tc))))
    text = (f"# T*(z*) of {args.grains} grains at V_b* = {args.vb_star} over frequency "
            f"(thesis Fig. 5.21)\n\n" + sr.markdown_table(header, body) +
            "\n\n## Trend\n\n" + trend_table(rows, steady, atd))
    print(text)
    (out / "series.md").write_text(text + "\n")
    sr.write_json(out / "series.json", {"md": rows, "steady": steady, "atd": atd})
    plt = sr.pyplot()
    fig, ax = plt.subplots(figsize=(5, 5))
    for r in rows:
        ax.plot(np.array(r["T_star"], float), z, "o-", ms=3, label=f"MD {r['frequency_hz']:g} Hz")
    for a in atd:
        ax.plot(np.array(a["T_star"], float), np.array(a["z_star"], float), "--",
                label=f"ATD-Jenkins {a['frequency_hz']:g} Hz")
    if steady:
        ax.plot(np.array(steady["T_star"], float), np.array(steady["z_star"], float), "k-",
                label="SSH-Jenkins (steady)")
    ax.set_xlabel("T*")
    ax.set_ylabel("z*")
    ax.legend(fontsize=7)
    ax.set_title(f"{args.grains} grains, V_b* = {args.vb_star}")
    sr.save_figure(fig, out / "series.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
