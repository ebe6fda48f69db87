#!/usr/bin/env python3
"""DEM throughput benchmark (issue 4): particle-steps per second of the granpetsc_dem kernel for
(a) the 60-grain thesis cell (R = 7 mm) and (b) a 20 000-grain vibrated bed, on 1 and 2 ranks,
beside LAMMPS on the same scene when ``lmp`` is installed (Debian package ``lammps``).

Same scene for both codes: the initial state is written by the peers' ``gen_init.py`` (jittered
lattice, Gaussian velocities σ = 0.3 m/s) in a cylinder of radius R; base at 11.11 kHz with
0.74 m/s peak velocity, no lid, Table 5-2 coefficients; warm-up ``--wsteps`` at dt = 1e-6 s, then
the timed segment ``--steps`` at the thesis dt = 1e-7 s.  LAMMPS runs the peers' ``in.thesis_cell``
deck with the cylinder radius substituted and a lateral processor grid (``processors * * 1``).
Throughput = N × steps / timed wall time (LAMMPS: its "Loop time").  Prints a table; ``--json``.

  tools/dem_throughput.py                       # both cases, 1 and 2 ranks, LAMMPS if found
  tools/dem_throughput.py --cases cell --ranks 1 --steps-cell 200000
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
PEERS = Path(os.environ.get("GRANPETSC_PEERS", HERE.parent.parent / "shared" / "reference" / "peers"))
CASES = {"cell": {"n": 60, "radius": 7e-3, "wsteps": 100_000, "steps": 1_000_000},
         "bed": {"n": 20_000, "radius": 60e-3, "wsteps": 5_000, "steps": 3_000}}
FREQ, VPK = 11110.0, 0.74
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")


def read_data(path):
    """(gid, pos, vel) of a LAMMPS data file written by gen_init.py."""
    import numpy as np

    atoms, vels, section = {}, {}, None
    for line in Path(path).read_text().splitlines():
        s = line.strip()
        if s in ("Atoms", "Velocities"):
            section = s
            continue
        parts = s.split()
        if not parts or section is None or not parts[0].isdigit():
            continue
        if section == "Atoms":
            atoms[int(parts[0])] = [float(v) for v in parts[4:7]]
        else:
            vels[int(parts[0])] = [float(v) for v in parts[1:4]]
    ids = sorted(atoms)
    return (np.array(ids) - 1, np.array([atoms[i] for i in ids]), np.array([vels[i] for i in ids]))


def worker(args):
    """One granpetsc_dem timing (run under mpiexec); prints JSON on rank 0."""
    from mpi4py import MPI

    from granpetsc_dem.system import DEMSystem, make_params
    from granpetsc_forcing.sine import SineForcing

    comm = MPI.COMM_WORLD
    from granpetsc_dem.scene import DEM_CONTACTS as contacts   # thesis Table 5-2
    forcing = SineForcing(frequency=FREQ, velocity=VPK)
    gid, pos, vel = read_data(args.data)

    def system(dt):
        P = make_params(diameter=2.3e-3, mass=6.47e-6, contacts=contacts, dt=dt,
                        cell_radius=args.radius, lid_height=1.0, lid=False)
        return DEMSystem(P, forcing, comm, ngrains=len(gid))  # decomposed as a user's run would be

    warm = system(1e-6)
    warm.set_state(gid, pos, vel)
    warm.advance(args.wsteps)
    state = warm.gather()
    timed = system(1e-7)
    timed.set_state(*state)
    timed.advance(min(1000, args.steps))  # compile / first-touch outside the timing
    comm.Barrier()
    t0 = time.perf_counter()
    timed.advance(args.steps)
    comm.Barrier()
    wall = time.perf_counter() - t0
    n = comm.allreduce(timed.nown) if timed.decomposed else timed.nown  # replicated: count once
    if comm.rank == 0:
        print(json.dumps({"n": n, "steps": args.steps, "wall_s": wall,
                          "particle_steps_per_s": n * args.steps / wall, "rebuilds": timed.rebuilds,
                          "decomposed": timed.decomposed}))


def run_dem(case, ranks, data):
    cmd = ["mpiexec", "-n", str(ranks), sys.executable, str(Path(__file__).resolve()), "--worker",
           "--data", str(data), "--radius", repr(case["radius"]), "--wsteps", str(case["wsteps"]),
           "--steps", str(case["steps"])]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=ENV)
    if proc.returncode != 0:
        raise RuntimeError(f"granpetsc_dem worker failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run_lammps(case, ranks, data, workdir):
    deck = (PEERS / "lammps" / "in.thesis_cell").read_text()
    deck = deck.replace("zcylinder 7e-3", f"zcylinder {case['radius']!r}")
    deck = deck.replace("read_data       ${data}", "processors      * * 1\nread_data       ${data}")
    path = Path(workdir) / f"in.cyl_{case['n']}"
    path.write_text(deck)
    cmd = ["mpiexec", "-n", str(ranks), "lmp", "-in", str(path), "-var", "data", str(data),
           "-var", "wsteps", str(case["wsteps"]), "-var", "steps", str(case["steps"]), "-log", "none"]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=ENV, cwd=workdir)
    if proc.returncode != 0:
        raise RuntimeError(f"LAMMPS failed:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms",
                       proc.stdout)
    wall, steps, n = float(loops[-1][0]), int(loops[-1][1]), int(loops[-1][2])
    return {"n": n, "steps": steps, "wall_s": wall, "particle_steps_per_s": n * steps / wall}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--ranks", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--steps-cell", type=int, help="timed steps of the 60-grain cell")
    ap.add_argument("--steps-bed", type=int, help="timed steps of the 20 000-grain bed")
    ap.add_argument("--no-lammps", action="store_true")
    ap.add_argument("--json", help="also write the results to this file")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--data", help=argparse.SUPPRESS)
    ap.add_argument("--radius", type=float, help=argparse.SUPPRESS)
    ap.add_argument("--wsteps", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--steps", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        return worker(args)
    lmp = None if args.no_lammps else shutil.which("lmp")
    results = []
    with tempfile.TemporaryDirectory(prefix="dem_throughput_") as work:
        for name in args.cases:
            case = dict(CASES[name])
            override = args.steps_cell if name == "cell" else args.steps_bed
            if override:
                case["steps"] = override
            data = Path(work) / f"init_{case['n']}.data"
            subprocess.run([sys.executable, str(PEERS / "gen_init.py"), "--n", str(case["n"]),
                            "--cyl-radius", repr(case["radius"]), "--out", str(data)],
                           check=True, capture_output=True)
            for ranks in args.ranks:
                row = {"case": name, "grains": case["n"], "ranks": ranks, "steps": case["steps"],
                       "dem": run_dem(case, ranks, data)}
                if lmp:
                    row["lammps"] = run_lammps(case, ranks, data, work)
                    row["ratio"] = (row["dem"]["particle_steps_per_s"]
                                    / row["lammps"]["particle_steps_per_s"])
                results.append(row)
                print(format_row(row), flush=True)
    if not lmp:
        print("(LAMMPS not run: `lmp` not found; apt-get install lammps)" if not args.no_lammps else "")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    return 0


def format_row(row):
    d = row["dem"]["particle_steps_per_s"] / 1e6
    mode = "" if row["ranks"] == 1 else (" (decomposed)" if row["dem"].get("decomposed") else " (replicated)")
    text = (f"{row['case']:5s} N={row['grains']:6d} ranks={row['ranks']}  granpetsc_dem {d:7.2f} M "
            f"particle-steps/s{mode}")
    if "lammps" in row:
        text += f"  LAMMPS {row['lammps']['particle_steps_per_s'] / 1e6:7.2f} M  ratio {row['ratio']:.2f}"
    return text


if __name__ == "__main__":
    sys.exit(main())
