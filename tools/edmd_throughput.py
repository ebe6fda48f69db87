#!/usr/bin/env python3
"""EDMD throughput benchmark (issue 13): collisions per second of the granpetsc_edmd event loop on
one core for a dilute vibrated bed of 1 000 and 20 000 grains, and the soft-sphere DEM's cost for
the same simulated time.

The bed: ch. 5 mustard seeds (d = 2.3 mm, m = 6.47 mg; restitution 0.66 pair, 0.74 side, 0.70
base; TC threshold 1 µs, elastic below 1 cm/s as the scenes' edmd.v_min), about half a
close-packed monolayer on the base (R = d √(N/2)), no lid, the ch. 5 drive
(11.11 kHz sine, 0.74 m/s peak); random insertion below 40 d.  After
``--warmup`` collisions per grain, ``--collisions`` collisions per grain are timed (process CPU
time and wall time).  The DEM (granpetsc_dem, Table 5-2 coefficients, the thesis dt = 1e-7 s) is
timed for ``--dem-steps`` steps on the EDMD's final state, and its cost for the EDMD's simulated
time is extrapolated: N × (t_sim/dt) / (particle-steps/s).  Prints a table (with the events per
timed collision: all, and cell crossings); ``--json`` also has every event kind per collision.

  tools/edmd_throughput.py                       # 1 000 and 20 000 grains
  tools/edmd_throughput.py --grains 1000 --collisions 200 --dem-steps 2000
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

D, M = 2.3e-3, 6.47e-6
FREQ, VPK = 11110.0, 0.74
#: Event counters reported per timed collision (EDMDSystem.counts keys).
EVENT_KINDS = ("events", "pair", "base", "side", "lid", "cell_crossings", "repredictions",
               "root_iterations")


def edmd_case(n, warmup, per_grain, v_min, seed=1, bed=1.0, fit=True):
    """Time the EDMD on the n-grain bed (``bed`` times half a monolayer); returns the results and
    the final state; ``fit``: the cells fitted to the bed after the warm-up."""
    from granpetsc_edmd.system import EDMDSystem
    from granpetsc_forcing.sine import SineForcing

    radius = D * math.sqrt(n / (2.0 * bed))
    s = EDMDSystem(n=n, diameter=D, mass=M, e=0.66, e_base=0.70, e_side=0.74, tc=1e-6,
                   v_min=v_min, forcing=SineForcing(frequency=FREQ, velocity=VPK), cell_radius=radius,
                   lid_height=40 * D, lid=False)
    s.place_random(seed, 0.3)
    s.run(warmup * n)
    if fit:
        s.fit_cells()                  # once after the warm-up (the model: after each tenth)
    before, t_sim0 = s.counts(), s.time
    c0, ev0 = before["collisions"], before["events"]
    cpu0, wall0 = time.process_time(), time.perf_counter()
    s.run(c0 + per_grain * n)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    counts = s.counts()
    coll = s.collisions - c0
    per_collision = {k: (counts[k] - before[k]) / coll for k in EVENT_KINDS}
    res = {"grains": n, "bed": bed, "radius_m": radius, "cell_width_d": s.cell_width / D,
           "collisions": coll, "events": counts["events"] - ev0,
           "simulated_s": s.time - t_sim0, "cpu_s": cpu, "wall_s": wall,
           "collisions_per_cpu_s": coll / cpu, "collisions_per_wall_s": coll / wall,
           "events_per_cpu_s": (counts["events"] - ev0) / cpu,
           "tc_fraction": counts["tc_collisions"] / max(counts["collisions"], 1),
           "slow_fraction": counts["slow_elastic_collisions"] / max(counts["collisions"], 1),
           "pair_fraction": counts["pair"] / max(counts["collisions"], 1),
           "per_collision": per_collision}
    return res, s


def dem_cost(system, steps, simulated):
    """Particle-steps/s of the DEM on the EDMD system's state and its CPU time for ``simulated`` s."""
    from mpi4py import MPI

    from granpetsc_dem.system import DEMSystem, make_params
    from granpetsc_forcing.sine import SineForcing

    from granpetsc_dem.scene import DEM_CONTACTS as contacts   # thesis Table 5-2
    pos, vel = system.snapshot()
    forcing = SineForcing(frequency=FREQ, velocity=VPK)
    P = make_params(diameter=D, mass=M, contacts=contacts, dt=1e-7,
                    cell_radius=float(system.P[3]), lid_height=1.0, lid=False)
    dem = DEMSystem(P, forcing, MPI.COMM_SELF)
    import numpy as np

    dem.set_state(np.arange(system.n), pos, vel)
    dem.advance(min(200, steps))  # compile outside the timing
    cpu0 = time.process_time()
    dem.advance(steps)
    cpu = time.process_time() - cpu0
    rate = system.n * steps / cpu
    return {"steps": steps, "cpu_s": cpu, "particle_steps_per_cpu_s": rate,
            "cpu_s_for_edmd_simulated_time": system.n * (simulated / 1e-7) / rate}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grains", nargs="+", type=int, default=[1000, 20000])
    ap.add_argument("--beds", nargs="+", type=float, default=[1.0],
                    help="grains per base area in units of the default bed's (πR² = N πd²/2, a "
                         "projected area fraction of one half)")
    ap.add_argument("--no-fit", action="store_true",
                    help="keep the cells sized by the box's mean density (no fit_cells)")
    ap.add_argument("--warmup", type=int, default=50, help="warm-up collisions per grain")
    ap.add_argument("--collisions", type=int, default=200, help="timed collisions per grain")
    ap.add_argument("--v-min", type=float, default=1e-2,
                    help="m/s below which collisions are elastic (edmd.v_min)")
    ap.add_argument("--dem-steps", type=int, default=2000, help="timed DEM steps (0: skip)")
    ap.add_argument("--json", help="also write the results to this file")
    args = ap.parse_args(argv)
    from granpetsc_edmd.system import EDMDSystem

    EDMDSystem(n=4, diameter=D, mass=M, cell_radius=10 * D, lid_height=10 * D).place_random(0, 0.1)
    rows = []
    for n, bed in ((n, bed) for bed in args.beds for n in args.grains):
        row, system = edmd_case(n, args.warmup, args.collisions, args.v_min, bed=bed,
                                fit=not args.no_fit)
        if args.dem_steps:
            row["dem"] = dem_cost(system, args.dem_steps, row["simulated_s"])
            row["dem_over_edmd_cpu"] = row["dem"]["cpu_s_for_edmd_simulated_time"] / row["cpu_s"]
        rows.append(row)
        print(format_row(row), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


def format_row(row):
    text = (f"N={row['grains']:6d} bed {row['bed']:g}, cells {row['cell_width_d']:.2f} d: "
            f"{row['collisions']:9d} collisions in {row['simulated_s']:.4g} s "
            f"simulated: {row['collisions_per_cpu_s'] / 1e6:.3f} M collisions/CPU-s "
            f"({row['collisions_per_wall_s'] / 1e6:.3f} M/wall-s), "
            f"{row['events_per_cpu_s'] / 1e6:.3f} M events/CPU-s, "
            f"{row['per_collision']['events']:.2f} events/collision "
            f"({row['per_collision']['cell_crossings']:.2f} cell crossings), "
            f"pairs {row['pair_fraction']:.2f}, "
            f"TC {row['tc_fraction']:.3f}, below v_min {row['slow_fraction']:.3f}")
    if "dem" in row:
        text += (f"; DEM {row['dem']['particle_steps_per_cpu_s'] / 1e6:.2f} M particle-steps/CPU-s "
                 f"would need {row['dem']['cpu_s_for_edmd_simulated_time']:.4g} CPU-s "
                 f"({row['dem_over_edmd_cpu']:.3g}x the EDMD)")
    return text


if __name__ == "__main__":
    sys.exit(main())
