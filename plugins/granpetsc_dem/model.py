"""``dem`` model: the thesis's soft-sphere simulation of the vibrated cell (DESIGN §9).

``DEMModel(scene, comm).run(outdir)`` simulates ``dem.warmup`` s, then samples ``dem.duration`` s
and writes ``result.h5`` (+ XDMF) with the same r–z bins, group names and summary keys as the
continuum model, plus ``checkpoint.h5`` (positions, velocities, accelerations, step and the
sampling sums) from which ``dem.restart`` continues bit for bit.  The force law (Eq. 5.1) has no
contact history, so positions and velocities are the whole contact state.
"""

from __future__ import annotations

import logging
import math
import os
import time

import numpy as np

from granpetsc.config import Dem, build_forcing
from granpetsc.errors import InputError

from . import measure
from .collision import collide, contacts_from_dem
from .system import DEMSystem, make_params

log = logging.getLogger("granpetsc.dem")

CHECKPOINT = "checkpoint.h5"


def initial_state(n, diameter, cell_radius, lid_height, seed, sigma):
    """N grains on a jittered square lattice (spacing 1.25 d) from just above the base, Gaussian
    velocities (σ per component); the same on every rank.  Returns (gid, pos, vel)."""
    rng = np.random.default_rng(seed)
    sp = 1.25 * diameter
    g = np.arange(-cell_radius, cell_radius + 1e-12, sp)
    gx, gy = (a.ravel() for a in np.meshgrid(g, g, indexing="ij"))
    xy = np.column_stack([gx, gy])[np.hypot(gx, gy) < cell_radius - 0.65 * diameter]
    if xy.size == 0:
        raise InputError("the cell is too narrow for one grain per layer", key="cell.radius")
    layers = -(-n // len(xy))
    top = diameter + (layers - 1) * sp + 0.5 * diameter
    if top >= lid_height:
        raise InputError(
            f"the initial lattice of {n} grains ({layers} layers) reaches z = {top:.4g} m, above the "
            f"lid at {lid_height:.4g} m: raise cell.height or reduce grains.count", key="cell.height")
    pos = np.zeros((n, 3))
    layer, q = np.divmod(np.arange(n), len(xy))
    pos[:, :2] = xy[q]
    pos[:, 2] = diameter + layer * sp
    pos[:, :2] += rng.uniform(-0.05, 0.05, size=(n, 2)) * diameter
    vel = rng.normal(0.0, sigma, size=(n, 3))
    return np.arange(n, dtype=np.int64), pos, vel


class DEMModel:
    """Soft-sphere DEM of ``scene`` (section ``dem``, defaults of thesis Table 5-2)."""

    name = "dem"

    def __init__(self, scene, comm=None):
        if comm is None:
            from mpi4py import MPI

            comm = MPI.COMM_WORLD
        self.scene = scene
        self.comm = comm
        self.dem = scene.dem or Dem()
        self.forcing = build_forcing(scene)
        g, c, n = scene.grains, scene.cell, scene.numerics
        self.P = make_params(diameter=g.diameter, mass=g.mass, contacts=contacts_from_dem(self.dem),
                             dt=self.dem.dt, cell_radius=c.radius, lid_height=c.height,
                             skin=self.dem.skin, tension=self.dem.tension, lid=self.dem.lid)
        nr, nz = n.grid
        try:
            self.system = DEMSystem(self.P, self.forcing, comm, bins=(nz, nr),
                                    nphase=n.output_phases, ngrains=g.count)
        except ValueError as exc:
            raise InputError(str(exc), key="cell.radius") from exc
        self.steps = {"warmup": round(self.dem.warmup / self.dem.dt),
                      "sample": round(self.dem.duration / self.dem.dt),
                      "every": max(1, round(self.dem.sample_interval / self.dem.dt))}

    # ------------------------------------------------------------------ restitution calibration

    @staticmethod
    def restitution(scene, contact, speed):
        """One head-on collision (see :mod:`granpetsc_dem.collision`) with the scene's settings."""
        from .collision import collide_scene

        return collide_scene(scene, contact, speed)

    # ------------------------------------------------------------------ checkpoints

    def write_checkpoint(self, path):
        """Global state and sampling sums to ``path`` (HDF5, written by rank 0, atomically)."""
        import h5py

        from granpetsc.io.atomic import atomic_output

        s = self.system
        gid, pos, vel, acc = s.gather()
        bins, ke, work = s.reduced()
        if self.comm.rank != 0:
            return
        with atomic_output(path) as tmp:
            with h5py.File(tmp, "w") as f:
                for name, a in (("gid", gid), ("pos", pos), ("vel", vel), ("acc", acc),
                                ("bins", bins), ("ke", ke), ("work", work)):
                    f.create_dataset(name, data=a)
                f.attrs.update({"step": s.k, "dt": s.dt, "ke_k0": s.ke_k0,
                                "sample_every": s.sample_every, "ranks": self.comm.size,
                                "contact_state": "none: Eq. 5.1 depends only on overlap and its rate"})

    def read_checkpoint(self, path):
        """Restore a checkpoint written by :meth:`write_checkpoint`."""
        import h5py

        try:
            with h5py.File(path, "r") as f:
                data = {k: f[k][()] for k in ("gid", "pos", "vel", "acc", "bins", "ke", "work")}
                attrs = dict(f.attrs)
        except OSError as exc:
            raise InputError(f"cannot read the checkpoint {path!r}: {exc}", key="dem.restart") from exc
        if float(attrs["dt"]) != self.system.dt:
            raise InputError(f"the checkpoint was made with dt = {attrs['dt']} s, the scene has "
                             f"{self.system.dt} s", key="dem.restart")
        if data["bins"].shape != self.system.bins.shape:
            raise InputError("the checkpoint's bins do not match numerics.grid / output_phases",
                             key="dem.restart")
        s = self.system
        s.set_state(data["gid"], data["pos"], data["vel"], acc=data["acc"], k=int(attrs["step"]))
        if s.comm.rank == 0:  # replicated runs: every rank restores its copy
            s.bins[...] = data["bins"]
            s.work[...] = data["work"]
        self._restored_ke = (int(attrs["ke_k0"]), int(attrs["sample_every"]), data["ke"])

    # ------------------------------------------------------------------ run

    def _advance(self, nsteps, sampling, label, checkpoint):
        """Advance in tenths, logging progress and rewriting ``checkpoint`` after each one, so a
        run that dies can be resumed (``dem.restart``) from at most a tenth of a phase back."""
        s = self.system
        chunk = max(1, nsteps // 10)
        done = 0
        while done < nsteps:
            m = min(chunk, nsteps - done)
            s.advance(m, sampling=sampling)
            done += m
            self.write_checkpoint(checkpoint)
            log.info("%s: t = %.4g s (%d%%)", label, s.k * s.dt, round(100 * done / nsteps))

    def run(self, outdir):
        s, dem, scene = self.system, self.dem, self.scene
        start = time.perf_counter()
        self._restored_ke = None
        if dem.restart:
            self.read_checkpoint(dem.restart)
            log.info("restarted from %s at step %d", dem.restart, s.k)
        else:
            gid, pos, vel = initial_state(scene.grains.count, scene.grains.diameter, scene.cell.radius,
                                          scene.cell.height, dem.seed, dem.initial_speed)
            s.set_state(gid, pos, vel)
        n0 = self._count()
        warm, nsamp, every = self.steps["warmup"], self.steps["sample"], self.steps["every"]
        k_start = s.k
        checkpoint = os.path.join(outdir, CHECKPOINT)
        if s.k < warm:
            self._advance(warm - s.k, False, "warm-up", checkpoint)
        if self._restored_ke is not None and s.k > warm:  # restarted while sampling
            k0, se, ke_old = self._restored_ke
            s.sample_every, s.ke_k0 = se, k0
            s.ke = np.zeros(max(0, (warm + nsamp - k0) // se + 1))
            if s.comm.rank == 0:
                m = min(ke_old.size, s.ke.size)
                s.ke[:m] = ke_old[:m]
        else:
            s.start_sampling(nsamp, every)
        remaining = warm + nsamp - s.k
        if remaining > 0:
            self._advance(remaining, True, "sampling", checkpoint)
        wall = time.perf_counter() - start
        self.write_checkpoint(checkpoint)
        summary = self._outputs(outdir, n0, wall, s.k - k_start)
        return summary

    def _count(self):
        return int(self.system.comm.allreduce(self.system.nown))

    # ------------------------------------------------------------------ outputs

    def _outputs(self, outdir, n0, wall, steps_run):
        from granpetsc.io.hdf5 import write_result, write_xdmf, xdmf_groups

        s, scene, dem = self.system, self.scene, self.dem
        g, c = scene.grains, scene.cell
        bins, ke, work = s.reduced()
        n1 = self._count()
        gid, _, _, _ = s.gather()
        ids_ok = bool(np.array_equal(gid, np.arange(scene.grains.count)))
        nr, nz = scene.numerics.grid
        r_edges, z_edges, volume = measure.bin_geometry(c.radius, c.height, nr, nz)
        nsamples = ke.size
        phases = measure.sample_phases(s, nsamples)
        gv, d, grav = g.volume, g.diameter, float(self.P[4])
        groups = {"cycle_average": measure.fields(bins[-1], nsamples, volume, gv, d, grav)}
        groups["cycle_average"]["_attrs"] = {"t_start_s": self.steps["warmup"] * s.dt,
                                             "t_end_s": s.k * s.dt, "samples": nsamples}
        if s.nphase and scene.output.every_phase:
            for p in range(s.nphase):
                cnt = int(np.sum(phases == p))
                groups[f"phase_{p:02d}"] = measure.fields(bins[p], cnt, volume, gv, d, grav)
                groups[f"phase_{p:02d}"]["_attrs"] = {"phase_rad": 2.0 * math.pi * p / s.nphase,
                                                      "samples": cnt}
        prof = measure.row_profiles(bins[-1], nsamples, volume, gv, d, grav)
        t = s.ke_k0 * s.dt + s.sample_every * s.dt * np.arange(nsamples)
        freq, amp = measure.spectrum(ke, s.sample_every * s.dt)
        duration = nsamples * s.sample_every * s.dt
        area = math.pi * c.radius**2
        heat_flux = work[2] / duration / area if duration > 0 else None
        base_work_flux = work[0] / duration / area if duration > 0 else None
        theta0 = float(prof["theta"][0]) if np.isfinite(prof["theta"][0]) else 0.0
        e_nominal = scene.walls["base"].params.get("restitution")
        vms = float(getattr(self.forcing, "rms_velocity", 0.0)) ** 2
        peak = float(getattr(self.forcing, "peak_velocity", 0.0) or 0.0)
        e_law = (collide("grain-base", peak, diameter=d, mass=g.mass,
                         contacts=contacts_from_dem(dem), dt=dem.dt, tension=dem.tension)["e"]
                 if peak > 0 else None)
        e_b = e_nominal if e_nominal is not None else e_law
        richman = (measure.richman_flux(g.count * g.mass * grav / area, theta0, vms, e_b)
                   if e_b is not None and vms > 0 else None)
        period = s.period or None
        c_star = np.sqrt(5.0 * np.asarray(prof["T_star"]) / 3.0)
        good = np.isfinite(c_star) & (prof["phi"] > 0)
        summary = {
            "status": "end_time",
            "model": self.name,
            "closure": None,
            "ranks": self.comm.size,
            "steps": int(s.k),
            "steps_this_run": int(steps_run),
            "t_end_s": s.k * s.dt,
            "grains": {"initial": n0, "final": n1, "relative_drift": abs(n1 - n0) / max(n0, 1),
                       "ids_conserved": ids_ok},
            "cycles_run": (duration / period) if period else None,
            "periodic_state": False,
            "cycle_change": None,
            "profiles": {"source": "time_average", "z_star": ((z_edges[:-1] + z_edges[1:]) / 2 / d).tolist(),
                         "T_star": prof["T_star"].tolist(), "Tz_star": prof["Tz_star"].tolist(),
                         "phi": prof["phi"].tolist(), "v": prof["v"].tolist(),
                         "sound_speed_star": c_star.tolist()},
            "sound_speed_star_mean": float(np.mean(c_star[good])) if np.any(good) else None,
            "base": {"T_star": float(prof["T_star"][0]) if np.isfinite(prof["T_star"][0]) else None,
                     "phi": float(prof["phi"][0]), "heat_flux": heat_flux,
                     "base_work_flux": base_work_flux,
                     "heat_flux_richman": richman,
                     "heat_flux_over_richman": (heat_flux / richman) if richman else None,
                     "restitution_richman": e_b},
            "energy_budget": {"base_input": work[2] / (duration / period) if period else work[2],
                              "base_work": work[0] / (duration / period) if period else work[0],
                              "lid_work": work[1] / (duration / period) if period else work[1],
                              "units": "J per cycle" if period else "J"},
            "grid": [nr, nz],
            "drive": {"period_s": period,
                      "gamma": abs(float(getattr(self.forcing, "peak_acceleration", 0.0) or 0.0)) / grav
                      if grav else None,
                      "peak_velocity_m_s": peak, "rms_velocity_m_s": math.sqrt(vms)},
            "kinetic_energy": {"mean_J": float(ke.mean()) if nsamples else None,
                               "sample_interval_s": s.sample_every * s.dt,
                               "peaks": measure.peaks(freq, amp),
                               "drive": measure.drive_response(ke, t, self.forcing)},
            "dem": {**dem.to_dict(), "restitution_base_at_peak_velocity": e_law,
                    "rebuilds": int(s.rebuilds), "decomposed": s.decomposed,
                    "particle_steps_per_s": n0 * steps_run / wall if wall > 0 else None,
                    "wall_time_s": wall},
        }
        if self.comm.rank == 0:
            name = os.path.splitext(scene.output.path)[0]
            h5 = os.path.join(outdir, name + ".h5")
            series = {"t": t, "kinetic_energy": ke, "fft_frequency": freq, "fft_amplitude": amp}
            attrs = {"status": "complete", "model": self.name, "closure": "none",
                     "ranks": self.comm.size, "grid": [nr, nz], "diameter_m": d}
            write_result(h5, (r_edges[:-1] + r_edges[1:]) / 2, (z_edges[:-1] + z_edges[1:]) / 2,
                         groups, attrs=attrs, series=series, r_edges=r_edges, z_edges=z_edges)
            write_xdmf(os.path.join(outdir, name + ".xdmf"), os.path.basename(h5), nr, nz,
                       r_edges, z_edges, xdmf_groups(h5))
        return summary
