#!/usr/bin/env python3
"""Hard-sphere side of thesis Fig. 5.16: the event-driven MD base heat flux against Richman's
(Eq. 3.34) for 20–80 grains in the high-frequency cell, over drive frequency at fixed peak base
velocity.

Scene: ``configs/dem_highfreq_11khz.yaml`` run with ``model=edmd`` (40 → ``--grains`` mustard seeds,
R = 7 mm, restitution 0.66 / 0.74 / 0.70, lid at 40d, 0.37 m/s peak base velocity), one run per
(grain count, frequency), in-process on one core.  Q_b is the energy the base impacts give the
grains per unit area and time (Σ ΔE at base collisions / (π R² t)); Richman's value uses the MD's
own base temperature, P = N m g/(π R²) and e_w = 0.70.  Hard spheres collide instantaneously, so Q_b
should not depend on the frequency (the DEM's collapse above ~5 kHz, tools/dem_frequency_sweep.py,
comes from the finite contact time).  Writes ``base_flux.md``, ``.json`` and ``.png`` under
``--out``.

  tools/edmd_base_flux.py --out /tmp/bf
  tools/edmd_base_flux.py --out /tmp/bf --grains 20 80 --freqs 1 11.11 --collisions 100000
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _simrun as sr  # noqa: E402

SCENE = sr.REPO / "configs" / "dem_highfreq_11khz.yaml"
#: s between field samples: not a simple multiple of any drive period of the tools (55 Hz –
#: 11.11 kHz), so the samples sweep the phases (1e-4 s is two periods at 5 kHz: every sample fell
#: on one phase, and that run's base T* read 0.586 against 1.042 with this interval)
SAMPLE_INTERVAL = 1.03e-4


def run_one(scene_path, grains, freq_hz, warmup, collisions, seed, extra=()):
    """One EDMD run (``extra``: more scene overrides); returns the base-flux row with the
    radially averaged profiles."""
    from granpetsc.config import load_scene
    from granpetsc_edmd.model import EDMDModel

    sets = ["model=edmd", f"grains.count={grains}", f"forcing.frequency={freq_hz!r}",
            f"edmd.warmup_collisions={warmup}", f"edmd.collisions={collisions}",
            f"edmd.seed={seed}", f"edmd.sample_interval={SAMPLE_INTERVAL!r}", *extra]
    s, wall = sr.run_model_in_process(EDMDModel, load_scene(scene_path, sets), "edmd_flux_")
    b = s["base"]
    return {"grains": grains, "frequency_hz": freq_hz, "heat_flux_W_m2": b["heat_flux"],
            "richman_W_m2": b["heat_flux_richman"], "ratio": b["heat_flux_over_richman"],
            "base_T_star": b["T_star"], "simulated_s": sum(s["edmd"]["sampled_time_s"]),
            "collisions": s["collisions"], "collisions_per_s": s["collisions_per_second"],
            "wall_s": wall, "z_star": s["profiles"]["z_star"], "T_star": s["profiles"]["T_star"],
            "phi": s["profiles"]["phi"], "sound_speed_star_mean": s["sound_speed_star_mean"]}


def plot(rows, path):
    plt = sr.pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for n in sorted({r["grains"] for r in rows}):
        sub = [r for r in rows if r["grains"] == n]
        f = [r["frequency_hz"] / 1e3 for r in sub]
        line, = ax.plot(f, [r["heat_flux_W_m2"] for r in sub], "o-", label=f"MD {n} grains")
        ax.plot(f, [r["richman_W_m2"] for r in sub], "s--", color=line.get_color(), alpha=0.6,
                label=f"Richman {n} grains")
    ax.set_xscale("log")
    ax.set_xlabel("base frequency (kHz)")
    ax.set_ylabel("base heat flux Q_b (W/m²)")
    ax.set_title("hard-sphere MD vs Richman (cf. thesis Fig. 5.16)")
    ax.legend(fontsize=7)
    sr.save_figure(fig, path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default=str(SCENE))
    ap.add_argument("--grains", nargs="+", type=int, default=[20, 40, 60, 80])
    ap.add_argument("--freqs", nargs="+", type=float, default=[1.0, 5.0, 11.11, 20.0], help="kHz")
    ap.add_argument("--warmup", type=int, default=100_000, help="warm-up collisions")
    ap.add_argument("--collisions", type=int, default=400_000, help="sampled collisions")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for n in args.grains:
        for f in args.freqs:
            row = run_one(args.scene, n, f * 1e3, args.warmup, args.collisions, args.seed)
            rows.append(row)
            print(f"N = {n:3d}, {f:6.2f} kHz: Q_b = {row['heat_flux_W_m2']:.4g} W/m^2, Richman "
                  f"{row['richman_W_m2']:.4g}, ratio {row['ratio']:.3f} "
                  f"({row['simulated_s']:.3g} s simulated, {row['wall_s']:.1f} s)", flush=True)
    table = sr.markdown_table(
        ["grains", "f (kHz)", "Q_b MD (W/m²)", "Q_b Richman (W/m²)", "MD / Richman", "base T*",
         "simulated (s)"],
        [[r["grains"], f"{r['frequency_hz'] / 1e3:.2f}", sr.fmt(r["heat_flux_W_m2"], ".4g"),
          sr.fmt(r["richman_W_m2"], ".4g"), sr.fmt(r["ratio"], ".3f"), sr.fmt(r["base_T_star"]),
          sr.fmt(r["simulated_s"])] for r in rows])
    text = "# Event-driven MD base heat flux vs Richman (hard-sphere side of Fig. 5.16)\n\n" + table
    print(text)
    (out / "base_flux.md").write_text(text + "\n")
    sr.write_json(out / "base_flux.json", rows)
    plot(rows, out / "base_flux.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
