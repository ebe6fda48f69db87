"""``dem`` model: the thesis's soft-sphere simulation of the vibrated cell (DESIGN §9).

``DEMModel(scene, comm).run(outdir)`` simulates ``dem.warmup`` s, then samples ``dem.duration`` s
and writes ``result.h5`` (+ XDMF) with the same r–z bins, group names and summary keys as the
continuum model, plus ``checkpoint.h5`` (positions, velocities, accelerations, step, the sampling
sums and the scene hash) after every tenth of each phase, on SIGINT/SIGTERM and at
``numerics.wall_time_limit_s`` (status ``truncated``, the outputs of what was sampled), from which
``granpetsc run --resume`` (the same OUTDIR) and ``dem.restart`` (into another) continue: the
particles bit for bit.  The force law (Eq. 5.1) has no contact history, so positions and
velocities are the whole contact state.
"""

from __future__ import annotations

import logging
import math
import os
import time

import numpy as np

from granpetsc.config import build_forcing
from granpetsc.config.hashing import check_scene_hash, scene_hash
from granpetsc.contracts import forcing_traits
from granpetsc.errors import InputError, Interrupted, SolverError
from granpetsc.io import interrupt
from granpetsc.ranks import world_if_none
from granpetsc.simulation.record import ResultFields, RunRecord, finish, unsampled_record
from granpetsc.simulation.schedule import EveryWallSeconds, Instant
from granpetsc.simulation.stop import WallClockLimit

from . import checks, measure, vdist
from .collision import collide, contacts_from_dem
from .scene import Dem
from .system import DEMSystem, make_params

log = logging.getLogger("granpetsc.dem")

CHECKPOINT = "checkpoint.h5"
#: The state of a run that blew up (marked ``status = failed``; not a restart file).
FAILED_CHECKPOINT = "failed_checkpoint.h5"
#: Particle-steps between two checks of the state, of a pending SIGINT/SIGTERM and of the
#: wall-time limit.
CHECK_EVERY = 2.0e6


class _WallLimitReached(Exception):
    """``numerics.wall_time_limit_s`` has passed (the checkpoint is written)."""


def initial_state(n, diameter, cell_radius, lid_height, seed, sigma, lid=True):
    """N grains on a jittered square lattice (spacing 1.25 d) from just above the base, Gaussian
    velocities (σ per component); the same on every rank.  Returns (gid, pos, vel).  Without a
    ``lid`` the lattice may rise above ``lid_height``."""
    rng = np.random.default_rng(seed)
    sp = checks.SPACING * diameter
    xy, _ = checks.lattice(n, diameter, cell_radius, lid_height, lid=lid)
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
    #: honours numerics.wall_time_limit_s (granpetsc.config.preflight.check_run_control)
    wall_time_limit = True
    #: honours output.checkpoint_interval_s (checked with the wall-time limit)
    checkpoint_interval = True

    @staticmethod
    def _with_dem(scene):
        if scene.section("dem") is not None:
            return scene
        import dataclasses

        return dataclasses.replace(scene, sections={**scene.sections, "dem": Dem()})

    @classmethod
    def validate(cls, scene, ranks=1):
        """Every check of the scene the run makes before its first step (InputError naming the
        key): the time step against the contacts, and the initial lattice or the restart file."""
        scene = cls._with_dem(scene)
        forcing = build_forcing(scene)
        checks.check_drive(scene, forcing)
        checks.check_time_step(scene, forcing)
        spec = scene.section("dem").velocity_distributions
        if spec:
            vdist.check_against(spec, scene.cell, forcing_traits(forcing).period)
        if scene.section("dem").restart:
            data, attrs = checks.read_restart(scene.section("dem").restart)
            checks.validate_restart(scene, forcing, data, attrs, cls._bins_shape(scene, forcing),
                                    path=repr(scene.section("dem").restart))
        else:
            checks.lattice(scene.grains.count, scene.grains.diameter, scene.cell.radius,
                           scene.cell.height, lid=scene.section("dem").lid)
        if ranks > 1 and scene.grains.count >= DEMSystem.MIN_GRAINS_PER_RANK * ranks:
            from .system import disc_slab_bounds

            widths = np.diff(disc_slab_bounds(scene.cell.radius, ranks)[1:-1])
            cutoff = scene.grains.diameter + scene.section("dem").skin
            if widths.size and widths.min() <= cutoff:
                raise InputError(
                    f"the cell is too narrow for {ranks} ranks: a slab ({widths.min():.3g} m) must be "
                    f"wider than the interaction range d + skin ({cutoff:.3g} m). Run on fewer ranks.",
                    key="cell.radius")

    @classmethod
    def memory_estimate(cls, scene, ranks=1):
        """(bytes on one rank, what) — replicated small systems hold every grain on every rank."""
        return checks.memory_estimate(cls._with_dem(scene))

    @staticmethod
    def _bins_shape(scene, forcing):
        from . import kernels as K

        nr, nz = scene.numerics.grid
        nphase = scene.numerics.output_phases if forcing_traits(forcing).period else 0
        return (nphase + 1, nz, nr, K.NSAMP)

    def __init__(self, scene, comm=None):
        scene = self._with_dem(scene)
        comm = world_if_none(comm)
        self.scene = scene
        self.comm = comm
        self.dem = scene.section("dem") or Dem()
        self.forcing = build_forcing(scene)
        checks.check_drive(scene, self.forcing)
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
        self.vd_spec = self.dem.velocity_distributions
        #: Histogram half-width [m/s], fixed when sampling starts (NaN before).
        self.vd_half = math.nan
        if self.vd_spec:
            vdist.check_against(self.vd_spec, c, self.system.period)
            self._set_histograms(1.0)
        self.steps = {"warmup": round(self.dem.warmup / self.dem.dt),
                      "sample": round(self.dem.duration / self.dem.dt),
                      "every": max(1, round(self.dem.sample_interval / self.dem.dt))}
        #: Steps between two checks of the state, of a pending signal and of the time limit.
        self.check_steps = max(1, min(4096, int(CHECK_EVERY / max(g.count, 1))))
        self.wall_limit = WallClockLimit(n.wall_time_limit_s, comm)   # rank 0's clock decides
        self.checkpoint_every = EveryWallSeconds(scene.output.checkpoint_interval_s, comm)

    # ------------------------------------------------------------------ restitution calibration

    @staticmethod
    def restitution(scene, contact, speed):
        """One head-on collision (see :mod:`granpetsc_dem.collision`) with the scene's settings."""
        from .collision import collide_scene

        return collide_scene(scene, contact, speed)

    def _set_histograms(self, half):
        """Velocity histograms of the scene's regions over [−half, half] m/s (sums zeroed)."""
        spec, s = self.vd_spec, self.system
        boxes = np.array([g.box() for g in spec.regions.values()])
        windows = np.array([w for w in spec.phases.values()]).reshape(-1, 2) / (s.period or 1.0)
        s.set_velocity_histograms(boxes, windows, -half, 2.0 * half / spec.bins,
                                  spec.frame == "base", spec.bins)

    def _start_histograms(self):
        """Fix the histogram range from the present global state (same on any rank count)."""
        if not self.vd_spec:
            return
        s = self.system
        _, pos, vel, _ = s.gather()
        self.vd_half = vdist.half_range(self.vd_spec, vel, pos, s._base(s.k)[1],
                                        forcing_traits(self.forcing).peak_velocity)
        self._set_histograms(self.vd_half)

    # ------------------------------------------------------------------ checkpoints

    @classmethod
    def check_resume(cls, scene, path):
        """InputError unless ``path`` (``run --resume``: OUTDIR/checkpoint.h5) is a DEM
        checkpoint written by a run of ``scene``."""
        if not os.path.isfile(path):
            raise InputError(f"--resume: there is no checkpoint {str(path)!r} to continue (the "
                             f"run stopped before its first tenth, or never ran there); run the "
                             f"scene without --resume (with --overwrite to replace OUTDIR's "
                             f"files).")
        scene = cls._with_dem(scene)
        _, attrs = checks.read_restart(path)
        check_scene_hash(path, attrs.get("scene_sha256"), scene_hash(scene),
                         "continue it with --set dem.restart=FILE into another OUTDIR.")

    def write_checkpoint(self, path, status="ok"):
        """Global state and sampling sums to ``path`` (HDF5, written by rank 0, atomically);
        ``status`` "failed" marks a state that must not be restarted from."""
        import h5py

        from granpetsc.io.atomic import atomic_output

        s = self.system
        gid, pos, vel, acc = s.gather()
        bins, ke, work = s.reduced()
        vd_hist, vd_mom = s.reduced_velocities()
        if self.comm.rank != 0:
            return
        with atomic_output(path) as tmp:
            with h5py.File(tmp, "w") as f:
                for name, a in (("gid", gid), ("pos", pos), ("vel", vel), ("acc", acc),
                                ("bins", bins), ("ke", ke), ("work", work),
                                ("vd_hist", vd_hist), ("vd_mom", vd_mom)):
                    f.create_dataset(name, data=a)
                f.attrs.update({"step": s.k, "dt": s.dt, "ke_k0": s.ke_k0,
                                "sample_every": s.sample_every, "ranks": self.comm.size,
                                "vd_half_range": self.vd_half,
                                "contact_state": "none: Eq. 5.1 depends only on overlap and its rate",
                                "status": status, "scene_sha256": scene_hash(self.scene),
                                "diameter_m": self.scene.grains.diameter,
                                "mass_kg": self.scene.grains.mass,
                                "cell_radius_m": self.scene.cell.radius,
                                "lid_height_m": self.scene.cell.height})

    def read_checkpoint(self, path):
        """Restore a checkpoint written by :meth:`write_checkpoint` (validated first)."""
        data, attrs = checks.read_restart(path)
        checks.validate_restart(self.scene, self.forcing, data, attrs, self.system.bins.shape,
                                path=repr(path))
        s = self.system
        s.set_state(data["gid"], data["pos"], data["vel"], acc=data["acc"], k=int(attrs["step"]))
        if self.vd_spec:
            checks.validate_histograms(data, attrs, s.vd_hist.shape, s.k > self.steps["warmup"],
                                       path=repr(path))
            if np.isfinite(attrs.get("vd_half_range", math.nan)):
                self.vd_half = float(attrs["vd_half_range"])
                self._set_histograms(self.vd_half)
        if s.comm.rank == 0:  # replicated runs: every rank restores its copy
            s.bins[...] = data["bins"]
            s.work[...] = data["work"]
            if self.vd_spec and np.isfinite(self.vd_half):
                s.vd_hist[...] = data["vd_hist"]
                s.vd_mom[...] = data["vd_mom"]
        self._restored_ke = (int(attrs["ke_k0"]), int(attrs["sample_every"]), data["ke"])

    # ------------------------------------------------------------------ run

    def _advance(self, nsteps, sampling, label, outdir):
        """Advance in tenths, logging progress and rewriting the checkpoint after each one, so a
        run that dies can be resumed (``dem.restart``) from at most a tenth of a phase back.

        Every :attr:`check_steps` steps the state is checked (:func:`checks.state_problem`: a
        blow-up writes failed_checkpoint.h5 and raises SolverError) and so is a pending signal
        (collectively: :func:`granpetsc.io.interrupt.check` raises Interrupted on every rank), and
        after every check but the last the wall-time limit (collectively, on rank 0's clock:
        :class:`_WallLimitReached` with the checkpoint written); between tenths the checkpoint
        is also written every ``output.checkpoint_interval_s`` of wall time."""
        s = self.system
        chunk = max(1, nsteps // 10)
        done, tenth = 0, chunk
        while done < nsteps:
            m = min(self.check_steps, nsteps - done, tenth - done)
            s.advance(m, sampling=sampling)
            done += m
            self._check_state(outdir)
            interrupt.check(self.comm)
            written = done in (tenth, nsteps)
            if written:
                self.write_checkpoint(os.path.join(outdir, CHECKPOINT))
                self.checkpoint_every.reset()
                log.info("%s: t = %.4g s (%d%%)", label, s.k * s.dt, round(100 * done / nsteps))
                tenth = min(tenth + chunk, nsteps)
            elif self.checkpoint_every.due(Instant("step", s.k * s.dt, None, s.k)):  # collective
                self.write_checkpoint(os.path.join(outdir, CHECKPOINT))
                written = True
            if done < nsteps and self.wall_limit.reached():   # collective
                if not written:
                    self.write_checkpoint(os.path.join(outdir, CHECKPOINT))
                log.info("%s: numerics.wall_time_limit_s = %g s reached at t = %.6g s (step %d); "
                         "state written to %s", label, self.wall_limit.seconds, s.k * s.dt, s.k,
                         os.path.join(outdir, CHECKPOINT))
                raise _WallLimitReached

    def _check_state(self, outdir):
        s = self.system
        n = s.nown
        problem = checks.state_problem(s.pos[:n], s.vel[:n], s.gid[:n], self.scene, self.forcing,
                                       s.k * s.dt)
        problems = self.comm.allgather(problem) if s.decomposed else [problem]
        problem = next((p for p in problems if p), None)
        if problem is None:
            return
        failed = os.path.join(outdir, FAILED_CHECKPOINT)
        self.write_checkpoint(failed, status="failed")
        limits = checks.contact_limits(self.scene, self.forcing)
        _, dt_max = checks.time_step_limit({k: v[2] for k, v in limits.items()})
        raise SolverError(
            f"the DEM state broke down at t = {s.k * s.dt:.6g} s (step {s.k}): {problem}. "
            f"dem.dt = {s.dt:g} s (the contact-time limit is {dt_max:.2g} s); a smaller dem.dt, "
            f"stiffer contacts or a gentler drive may help. The broken state is in {failed} "
            f"(marked failed); {CHECKPOINT} holds the last state that passed this check.")

    def run(self, outdir, resume=None):
        """Warm up, sample, write the outputs; ``resume``: the checkpoint of ``run --resume`` to
        continue (else ``dem.restart``'s, if set). On SIGINT/SIGTERM write the checkpoint (from
        which ``--resume`` or ``dem.restart`` continues) and raise Interrupted with its path."""
        with interrupt.deferred():
            try:
                return self._run(outdir, resume)
            except Interrupted as exc:
                path = os.path.join(outdir, CHECKPOINT)
                self.write_checkpoint(path)
                exc.state_path = path
                exc.time_s = self.system.k * self.system.dt
                log.info("interrupted at t = %.6g s (step %d): state written to %s",
                         exc.time_s, self.system.k, path)
                raise

    def _run(self, outdir, resume):
        s, dem, scene = self.system, self.dem, self.scene
        start = time.perf_counter()
        self._restored_ke = None
        source = os.fspath(resume) if resume is not None else dem.restart
        resumed = {}
        if source:
            self.read_checkpoint(source)
            log.info("continued from %s at step %d", source, s.k)
            resumed = {"resumed_from_step": int(s.k)}
        else:
            gid, pos, vel = initial_state(scene.grains.count, scene.grains.diameter, scene.cell.radius,
                                          scene.cell.height, dem.seed, dem.initial_speed,
                                          lid=dem.lid)
            s.set_state(gid, pos, vel)
        n0 = self._count()
        warm, nsamp, every = self.steps["warmup"], self.steps["sample"], self.steps["every"]
        k_start = s.k
        truncated = False
        try:
            if s.k < warm:
                self._advance(warm - s.k, False, "warm-up", outdir)
            if self._restored_ke is not None and s.k > warm:  # restarted while sampling
                k0, se, ke_old = self._restored_ke
                s.sample_every, s.ke_k0 = se, k0
                s.ke = np.zeros(max(0, (warm + nsamp - k0) // se + 1))
                if s.comm.rank == 0:
                    m = min(ke_old.size, s.ke.size)
                    s.ke[:m] = ke_old[:m]
            else:
                s.start_sampling(nsamp, every)
                self._start_histograms()
            remaining = warm + nsamp - s.k
            if remaining > 0:
                self._advance(remaining, True, "sampling", outdir)
        except _WallLimitReached:
            truncated = True
        wall = time.perf_counter() - start
        if not truncated:
            self.write_checkpoint(os.path.join(outdir, CHECKPOINT))
        truncation = {}
        if truncated:
            truncation = {"truncated_by": "wall_time_limit", "truncated_at_s": s.k * s.dt,
                          "goal_s": (warm + nsamp) * s.dt}
        if truncated and self._samples_taken() < 2:
            record = unsampled_record(self.name, self.comm.size, scene, s.k * s.dt,
                                      {**truncation, **resumed,
                                       "steps_this_run": int(s.k - k_start)}, steps=int(s.k))
            return finish(record, outdir, scene.output.path)
        return self._outputs(outdir, n0, wall, s.k - k_start, {**truncation, **resumed},
                             truncated)

    def _samples_taken(self):
        """Kinetic-energy samples (and bin samples) taken so far: those at steps ke_k0,
        ke_k0 + sample_every, ... up to the present step (0 before the sampling starts)."""
        s = self.system
        if s.sample_every <= 0 or s.k < s.ke_k0:
            return 0
        return min(s.ke.size, (s.k - s.ke_k0) // s.sample_every + 1)

    def _count(self):
        return int(self.system.comm.allreduce(self.system.nown))

    # ------------------------------------------------------------------ outputs

    def _outputs(self, outdir, n0, wall, steps_run, keys=None, truncated=False):
        """result.h5 and the summary; ``keys``: summary keys of the run (``truncated_by`` ...,
        ``resumed_from_step``); ``truncated``: the wall-time limit stopped it (its outputs are
        over the samples taken)."""
        s, scene, dem = self.system, self.scene, self.dem
        g, c = scene.grains, scene.cell
        bins, ke, work = s.reduced()
        ke = ke[:self._samples_taken()]
        n1 = self._count()
        gid, _, _, _ = s.gather()
        ids_ok = bool(np.array_equal(gid, np.arange(scene.grains.count)))
        nr, nz = scene.numerics.grid
        r_edges, z_edges, volume = measure.bin_geometry(c.radius, c.height, nr, nz)
        nsamples = ke.size
        phases = measure.sample_phases(s, nsamples)
        gv, d, grav = g.volume, g.diameter, float(self.P[4])
        cycle = measure.cycle_sums(bins)
        groups = {"cycle_average": measure.fields(cycle, nsamples, volume, gv, d, grav)}
        groups["cycle_average"]["_attrs"] = {"t_start_s": self.steps["warmup"] * s.dt,
                                             "t_end_s": s.k * s.dt, "samples": nsamples}
        if s.nphase and scene.output.every_phase:
            for p in range(s.nphase):
                cnt = int(np.sum(phases == p))
                groups[f"phase_{p:02d}"] = measure.fields(bins[p], cnt, volume, gv, d, grav)
                groups[f"phase_{p:02d}"]["_attrs"] = {"phase_rad": 2.0 * math.pi * p / s.nphase,
                                                      "samples": cnt}
        prof = measure.row_profiles(cycle, nsamples, volume, gv, d, grav)
        t = s.ke_k0 * s.dt + s.sample_every * s.dt * np.arange(nsamples)
        freq, amp = measure.spectrum(ke, s.sample_every * s.dt)
        # the time the work sums cover: every step since the sampling started (for a finished
        # run the samples' span, as before; a stop between two samples adds the steps after
        # the last one)
        duration = ((s.k - self.steps["warmup"]) * s.dt if truncated
                    else nsamples * s.sample_every * s.dt)
        area = math.pi * c.radius**2
        heat_flux = work[2] / duration / area if duration > 0 else None
        base_work_flux = work[0] / duration / area if duration > 0 else None
        theta0 = float(prof["theta"][0]) if np.isfinite(prof["theta"][0]) else 0.0
        e_nominal = scene.walls["base"].params.get("restitution")
        drive = forcing_traits(self.forcing)
        vms, peak = drive.rms_velocity ** 2, drive.peak_velocity
        e_law = (collide("grain-base", peak, diameter=d, mass=g.mass,
                         contacts=contacts_from_dem(dem), dt=dem.dt, tension=dem.tension)["e"]
                 if peak > 0 else None)
        e_b = e_nominal if e_nominal is not None else e_law
        richman = (measure.richman_flux(g.count * g.mass * grav / area, theta0, vms, e_b)
                   if e_b is not None and vms > 0 else None)
        period = s.period or None
        c_star = np.sqrt(5.0 * np.asarray(prof["T_star"]) / 3.0)
        good = np.isfinite(c_star) & (prof["phi"] > 0)
        extra = {
            "steps_this_run": int(steps_run),
            "kinetic_energy": {"mean_J": float(ke.mean()) if nsamples else None,
                               "sample_interval_s": s.sample_every * s.dt,
                               "peaks": measure.peaks(freq, amp),
                               "drive": measure.drive_response(ke, t, self.forcing)},
            "dem": {**dem.to_dict(), "restitution_base_at_peak_velocity": e_law,
                    "rebuilds": int(s.rebuilds), "decomposed": s.decomposed,
                    "particle_steps_per_s": n0 * steps_run / wall if wall > 0 else None,
                    "wall_time_s": wall},
        }
        writer = None
        if self.vd_spec:
            vd_hist, vd_mom = s.reduced_velocities()
            # the "all" slot pools every sample, as its histograms do (not the phase average)
            field_slots = {vdist.ALL: measure.fields(bins[-1], nsamples, volume, gv, d, grav)}
            field_slots.update({f"phase_{p:02d}": measure.fields(bins[p], 1, volume, gv, d, grav)
                                for p in range(s.nphase)})
            vd = vdist.analyse(self.vd_spec, vd_hist, vd_mom, self.vd_half,
                               vdist.slot_names(s.nphase, self.vd_spec), field_slots, r_edges,
                               z_edges)
            extra["velocity_distributions"] = vd[1]
            writer = lambda f: vdist.write_h5(f, *vd)  # noqa: E731
        fields = None
        if self.comm.rank == 0:
            fields = ResultFields(
                r=(r_edges[:-1] + r_edges[1:]) / 2, z=(z_edges[:-1] + z_edges[1:]) / 2,
                groups=groups, series={"t": t, "kinetic_energy": ke, "fft_frequency": freq,
                                       "fft_amplitude": amp},
                attrs={"diameter_m": d}, r_edges=r_edges, z_edges=z_edges, writer=writer)
        extra.update(keys or {})
        record = RunRecord(
            model=self.name, ranks=self.comm.size,
            status="truncated" if truncated else "end_time", steps=int(s.k),
            warnings=measure.phase_window_warnings(self.forcing, s.nphase, theta0),
            t_end_s=s.k * s.dt,
            grains={"initial": n0, "final": n1, "ids_conserved": ids_ok},
            cycles_run=(duration / period) if period else None,
            profiles={"source": "time_average",
                      "z_star": ((z_edges[:-1] + z_edges[1:]) / 2 / d).tolist(),
                      "T_star": prof["T_star"].tolist(), "Tz_star": prof["Tz_star"].tolist(),
                      "phi": prof["phi"].tolist(), "v": prof["v"].tolist(),
                      "sound_speed_star": c_star.tolist()},
            sound_speed_star_mean=float(np.mean(c_star[good])) if np.any(good) else None,
            base={"T_star": float(prof["T_star"][0]) if np.isfinite(prof["T_star"][0]) else None,
                  "phi": float(prof["phi"][0]), "heat_flux": heat_flux,
                  "base_work_flux": base_work_flux,
                  "heat_flux_richman": richman,
                  "heat_flux_over_richman": (heat_flux / richman) if richman else None,
                  "restitution_richman": e_b},
            energy_budget={"base_input": work[2] / (duration / period) if period else work[2],
                           "base_work": work[0] / (duration / period) if period else work[0],
                           "lid_work": work[1] / (duration / period) if period else work[1],
                           "units": "J per cycle" if period else "J"},
            grid=[nr, nz],
            drive={"period_s": period,
                   "gamma": drive.peak_acceleration / grav if grav else None,
                   "peak_velocity_m_s": peak, "rms_velocity_m_s": math.sqrt(vms)},
            extra=extra, fields=fields)
        return finish(record, outdir, scene.output.path)
