#!/usr/bin/env python3
"""Thesis Fig. 5.21: granular temperature T*(z*) of 80 grains at an rms base velocity V_b* = 1.17
for drive frequencies from 55 Hz to 11 kHz, hard-sphere MD against the steady continuum model
(SSH-Jenkins, frequency independent).

Each frequency is one event-driven MD run of ``configs/dem_highfreq_11khz.yaml`` with
``model=edmd``, 80 grains and the peak base velocity √2 V_b* √(g d) (tools/edmd_base_flux.run_one);
with ``--continuum configs/highfreq_11khz_steady.yaml`` also the steady model with the same grains
and rms velocity
(the wall's rms_velocity set to V_b* √(g d)).  The time-dependent ATD-Jenkins curves of the figure are
not run here (one continuum run per frequency; use ``granpetsc run`` on the ATD scene).  Writes
``series.md``, ``.json`` and ``.png`` under ``--out``.

  tools/edmd_frequency_series.py --out /tmp/fs --continuum configs/highfreq_11khz_steady.yaml
  tools/edmd_frequency_series.py --out /tmp/fs --freqs 55 11110 --collisions 100000
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _simrun as sr  # noqa: E402
from edmd_base_flux import SCENE, run_one  # noqa: E402

D, G = 2.3e-3, 9.81
FREQS = (55.0, 110.0, 440.0, 1760.0, 5000.0, 11110.0)


def steady_profile(scene_path, grains, rms):
    """T*(z*) and base values of the steady continuum model with ``grains`` and rms base velocity."""
    from granpetsc.config import load_scene
    from granpetsc.hydro.model import KineticRZModel

    scene = load_scene(scene_path, [f"grains.count={grains}", f"walls.base.rms_velocity={rms!r}"])
    s, _ = sr.run_model_in_process(KineticRZModel, scene, "edmd_series_steady_")
    return {"z_star": s["profiles"]["z_star"], "T_star": s["profiles"]["T_star"],
            "status": s["status"], "base_T_star": s["base"]["T_star"], "scene": str(scene_path)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--freqs", nargs="+", type=float, default=list(FREQS), help="Hz")
    ap.add_argument("--grains", type=int, default=80)
    ap.add_argument("--vb-star", type=float, default=1.17, help="rms base velocity / √(g d)")
    ap.add_argument("--warmup", type=int, default=200_000, help="warm-up collisions")
    ap.add_argument("--collisions", type=int, default=600_000, help="sampled collisions")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--continuum", default="",
                    help="steady kinetic_rz scene to compare with, e.g. "
                         "configs/highfreq_11khz_steady.yaml (slow: minutes on a shared core)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    peak = math.sqrt(2.0) * args.vb_star * math.sqrt(G * D)
    rows = []
    for f in args.freqs:
        row = run_one(SCENE, args.grains, f, args.warmup, args.collisions, args.seed,
                      (f"forcing.velocity={peak!r}",))
        rows.append(row)
        print(f"{f:8.1f} Hz: mean c* {row['sound_speed_star_mean']:.3f}, base T* "
              f"{row['base_T_star']:.3f} ({row['simulated_s']:.3g} s simulated)", flush=True)
    steady = steady_profile(args.continuum, args.grains, peak / math.sqrt(2.0)) if args.continuum \
        else None
    import numpy as np

    z = np.array(rows[0]["z_star"], float)
    header = ["z*"] + [f"T* MD {r['frequency_hz']:g} Hz" for r in rows]
    body = [[sr.fmt(z[k], ".2f")] + [sr.fmt(float(np.array(r["T_star"], float)[k]))
                                     for r in rows] for k in range(z.size)]
    if steady:
        zs, ts = np.array(steady["z_star"], float), np.array(steady["T_star"], float)
        header.append("T* SSH-Jenkins")
        for k, row in enumerate(body):
            row.append(sr.fmt(float(np.interp(z[k], zs, ts))))
    text = (f"# T*(z*) of {args.grains} grains at V_b* = {args.vb_star} over frequency "
            f"(hard-sphere side of thesis Fig. 5.21)\n\n" + sr.markdown_table(header, body))
    print(text)
    (out / "series.md").write_text(text + "\n")
    sr.write_json(out / "series.json", {"md": rows, "steady": steady})
    plt = sr.pyplot()
    fig, ax = plt.subplots(figsize=(5, 5))
    for r in rows:
        ax.plot(np.array(r["T_star"], float), z, "o-", ms=3, label=f"MD {r['frequency_hz']:g} Hz")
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
