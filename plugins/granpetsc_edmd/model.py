"""``edmd`` model: event-driven hard-sphere MD of the vibrated cell, the thesis's particle reference
(§2.2; used in §4.4, §5.3–5.6, ch. 7).

``EDMDModel(scene, comm).run(outdir)``: grains inserted at random without overlap, ``edmd.
warmup_collisions`` collisions to reach the stationary state (the cell lists fitted to the bed
after each tenth of them, :meth:`~granpetsc_edmd.system.EDMDSystem.fit_cells`), then
``edmd.collisions`` sampled collisions, binned on the continuum model's r–z grid
(``numerics.grid``) every ``edmd.sample_interval`` s, phase-resolved over
``numerics.output_phases`` phases of the drive (:mod:`granpetsc_dem.measure` conventions).
Restitutions: ``grains.restitution`` (Eq. 2.10) and ``walls.{base,side,lid}.restitution``
(Eq. 2.9; a wall without one, e.g. ``adiabatic``, is elastic).  Drives: the forcing plugins whose z_b(t) the event loop has compiled (``none``,
``sine``, ``sine_am``, ``square_am``; checked against the plugin at start-up), others are an input
error naming ``forcing.model``.  ``result.h5`` (+ XDMF) and ``summary.json`` as the DEM writes
them, plus collision counts and rates, the energy over the sampled part, the collisional virial
sums, the base heat flux, J_b* and C_φ (Eq. 7.16).

Ensembles: realisations k = 0 … K−1 (K = ``edmd.realisations``, default one per MPI rank), seed
``edmd.seed`` + k, dealt round-robin to the ranks; each is serial, and rank 0 combines them in
order of k, so the average is the same for any rank count.  Each realisation rewrites
``checkpoint_rKKK.h5`` (every array of its state and the scene hash) after every tenth of each
stage, on SIGINT/SIGTERM and when ``numerics.wall_time_limit_s`` has passed; the loop looks for
both every :data:`CHECK_SECONDS` of wall time.  ``granpetsc run --resume`` continues the run in
its own OUTDIR (the same scene; a realisation without a checkpoint starts afresh) and
``edmd.restart`` continues the run of another directory into a new one; both bit for bit.  A run
the wall-time limit stopped has status ``truncated`` and its outputs over what was sampled.
"""

from __future__ import annotations

import logging
import math
import os
import re
import time

import numpy as np

from granpetsc.config import build_forcing
from granpetsc.config.hashing import check_scene_hash, scene_hash
from granpetsc.contracts import forcing_traits
from granpetsc.errors import InputError, Interrupted
from granpetsc.io import interrupt
from granpetsc.ranks import world_if_none
from granpetsc.simulation.record import ResultFields, RunRecord, finish, unsampled_record
from granpetsc.simulation.schedule import EveryWallSeconds, Instant
from granpetsc.simulation.stop import WallClockLimit
from granpetsc_dem import measure

from . import kernels as K
from .scene import Edmd
from .system import GRAVITY, EDMDSystem

log = logging.getLogger("granpetsc.edmd")

#: Wall seconds the event loop runs between two looks at a pending signal and at the wall-time
#: limit: the loop runs in pieces whose collision counts follow the measured rate (the
#: trajectory does not depend on them)
CHECK_SECONDS = 0.5
#: Collisions of the first piece, and the fewest of any
FIRST_PIECE, SMALLEST_PIECE = 10_000, 1_000
#: Seconds between two looks at a signal while a rank waits for the others' realisations
WAIT_POLL_SECONDS = 0.01
_CHECKPOINT = re.compile(r"checkpoint_r(\d{3,})\.h5")


def checkpoint_name(k):
    """File name of realisation k's checkpoint."""
    return f"checkpoint_r{k:03d}.h5"


def checkpoints_in(directory):
    """{k: path} of the realisation checkpoints in ``directory`` ({} if there is none)."""
    try:
        names = os.listdir(directory)
    except OSError:
        return {}
    found = ((_CHECKPOINT.fullmatch(name), name) for name in names)
    return {int(m.group(1)): os.path.join(directory, name) for m, name in found if m}


class _WallLimitReached(Exception):
    """``numerics.wall_time_limit_s`` has passed (the realisation's state is consistent)."""


def wall_restitution(scene, name):
    """Restitution e_w of wall ``name`` (Eq. 2.9): its ``restitution`` parameter, else 1."""
    spec = scene.walls.get(name)
    if spec is None:
        return 1.0
    return float(spec.params.get("restitution", 1.0))


class EDMDModel:
    """Event-driven hard-sphere MD of ``scene`` (section ``edmd``)."""

    name = "edmd"
    #: honours numerics.wall_time_limit_s (granpetsc.config.preflight.check_run_control)
    wall_time_limit = True
    #: honours output.checkpoint_interval_s (checked with the wall-time limit, between pieces)
    checkpoint_interval = True

    def __init__(self, scene, comm=None):
        comm = world_if_none(comm)
        self.scene, self.comm = scene, comm
        self.ed = scene.section("edmd") or Edmd()
        self.forcing = build_forcing(scene)
        self.nreal = self.ed.realisations or comm.size
        inelastic = min(scene.grains.restitution, *(wall_restitution(scene, w)
                                                    for w in ("base", "side", "lid"))) < 1.0
        if inelastic and self.ed.tc == 0.0 and self.ed.v_min == 0.0:
            raise InputError(
                "edmd.tc and edmd.v_min are both 0 with inelastic collisions: nothing stops an "
                "inelastic collapse (infinitely many collisions in a finite time, e.g. a grain "
                "settling on the base); give a TC threshold tc [s] or a speed v_min [m/s] below "
                "which collisions are elastic.", key="edmd.tc")
        from mpi4py import MPI

        # each rank's realisations are its own: its own clock decides for them
        self.wall_limit = WallClockLimit(scene.numerics.wall_time_limit_s, MPI.COMM_SELF)
        self.checkpoint_every = EveryWallSeconds(scene.output.checkpoint_interval_s,
                                                 MPI.COMM_SELF)
        self._piece = FIRST_PIECE
        self._progressed = False      # a piece has run: the next looks at the signal and limit
        self._running = None          # (system, checkpoint path, meta) of the realisation running
        try:
            self.make_system()
        except ValueError as exc:
            key = "forcing.model" if "z_b" in str(exc) or "base motion" in str(exc) else "cell.radius"
            raise InputError(f"{exc}.", key=key) from exc

    def make_system(self, **overrides):
        """A fresh :class:`EDMDSystem` with the scene's settings (keywords override)."""
        sc, ed = self.scene, self.ed
        g, c, n = sc.grains, sc.cell, sc.numerics
        nr, nz = n.grid
        kw = dict(n=g.count, diameter=g.diameter, mass=g.mass, e=g.restitution,
                  e_base=wall_restitution(sc, "base"), e_side=wall_restitution(sc, "side"),
                  e_lid=wall_restitution(sc, "lid"), tc=ed.tc, v_min=ed.v_min, forcing=self.forcing,
                  cell_radius=c.radius, lid_height=c.height, lid=ed.lid, bins=(nz, nr),
                  nphase=n.output_phases, sample_interval=ed.sample_interval, debug=ed.debug)
        kw.update(overrides)
        return EDMDSystem(**kw)

    # ------------------------------------------------------------------ checkpoints

    @staticmethod
    def write_checkpoint(path, system, meta):
        """Every array of ``system`` and the run's bookkeeping ``meta`` to ``path`` (atomically)."""
        import h5py

        from granpetsc.io.atomic import atomic_output

        with atomic_output(path) as tmp:
            with h5py.File(tmp, "w") as f:
                for name, a in system.state().items():
                    f.create_dataset(name, data=a)
                f.attrs.update(meta)
                f.attrs["exact_resume"] = True   # the run continues bit for bit from any event

    def read_checkpoint(self, path, system):
        """Restore ``system`` from ``path``; returns the bookkeeping attributes."""
        import h5py

        try:
            with h5py.File(path, "r") as f:
                data = {k: f[k][()] for k in f.keys()}
                meta = dict(f.attrs)
            system.from_state(data)
        except (OSError, KeyError, ValueError) as exc:
            raise InputError(f"cannot continue from the checkpoint {path!r}: {exc}.",
                             key="edmd.restart") from exc
        return meta

    @staticmethod
    def check_resume(scene, path):
        """InputError unless the directory of ``path`` (``run --resume`` passes
        OUTDIR/checkpoint.h5) holds realisation checkpoints written by a run of ``scene``."""
        import h5py

        outdir = os.path.dirname(os.fspath(path))
        found = checkpoints_in(outdir)
        if not found:
            raise InputError(
                f"--resume: {outdir!r} holds no checkpoint of an edmd run (checkpoint_rKKK.h5); "
                f"run the scene without --resume (with --overwrite to replace OUTDIR's files).")
        want = scene_hash(scene)
        for _, name in sorted(found.items()):
            try:
                with h5py.File(name, "r") as f:
                    got = f.attrs.get("scene_sha256")
            except OSError as exc:
                raise InputError(f"--resume: cannot read the checkpoint {name!r}: {exc}; run "
                                 f"the scene afresh (with --overwrite).") from exc
            check_scene_hash(name, got, want,
                             "continue it with --set edmd.restart=OUTDIR into another OUTDIR.")

    # ------------------------------------------------------------------ one realisation

    def _advance(self, s, goal, sampling):
        """Run ``s`` to ``goal`` collisions in pieces of about :data:`CHECK_SECONDS` of wall
        time, looking before each (but the process's first) for a signal
        (:func:`granpetsc.io.interrupt.check` raises Interrupted), for the wall-time limit
        (raises :class:`_WallLimitReached`) and for ``output.checkpoint_interval_s`` (writes the
        checkpoint): never after a tenth's last piece, so a stop falls after that tenth's cell
        fit and checkpoint, and a run whose last piece is done is complete."""
        while s.collisions < goal:
            if self._progressed:
                interrupt.check()
                if self.wall_limit.reached():
                    raise _WallLimitReached
                if self.checkpoint_every.due(Instant("step", s.time, None, s.collisions)):
                    _, ck, meta = self._running
                    self.write_checkpoint(ck, s, meta)
            before, clock = s.collisions, time.perf_counter()
            s.run(min(goal, before + self._piece), sampling=sampling)
            spent = time.perf_counter() - clock
            self._progressed = True
            if spent > 0.0 and s.collisions > before:
                self._piece = max(SMALLEST_PIECE,
                                  int((s.collisions - before) * CHECK_SECONDS / spent))

    def _stage(self, s, first, target, sampling, ck, meta, label):
        """Run the stage from ``first`` to ``target`` collisions in tenths (counted from
        ``first``, so a continued run stops where the uninterrupted one did), rewriting the
        checkpoint after each; in the warm-up (not ``sampling``) the cell lists are fitted to the
        bed after each tenth (:meth:`~granpetsc_edmd.system.EDMDSystem.fit_cells`)."""
        chunk = max(1, (target - first) // 10)
        while s.collisions < target:
            done = (s.collisions - first) // chunk + 1
            self._advance(s, min(target, first + done * chunk), sampling)
            width = None if sampling else s.fit_cells()
            self.write_checkpoint(ck, s, meta)
            self.checkpoint_every.reset()
            log.info("realisation %d %s: %d collisions, t = %.4g s%s", meta["realisation"], label,
                     s.collisions, s.time, "" if width is None else
                     f"; cells fitted to the bed, {width / s.P[K.DIAM]:.3g} d wide")

    def run_realisation(self, k, outdir, previous=None):
        """Warm-up and sampled run of realisation k, continued from the checkpoint ``previous``
        if given (else from a random insertion); returns its raw results (a dict; ``complete``
        False when the wall-time limit stopped it, its checkpoint written)."""
        ed = self.ed
        s = self.make_system()
        ck = os.path.join(outdir, checkpoint_name(k))
        meta = {"realisation": k, "seed": ed.seed + k, "stage": "warmup", "energy_initial": 0.0,
                "t_sample_start": 0.0, "collisions_sample_start": 0, "events_sample_start": 0}
        if previous is not None:
            meta.update(self.read_checkpoint(previous, s))
            if int(meta["seed"]) != ed.seed + k:
                raise InputError(f"the checkpoint of realisation {k} was made with seed "
                                 f"{meta['seed']}, the scene gives {ed.seed + k}", key="edmd.seed")
        else:
            s.place_random(ed.seed + k, ed.initial_speed)
        meta.update(scene_sha256=scene_hash(self.scene), realisations_total=self.nreal)
        c0, ev0 = s.collisions, int(s.ist[K.EVENTS])
        clock, cpu = time.perf_counter(), time.process_time()
        warm, total = ed.warmup_collisions, ed.warmup_collisions + ed.collisions
        self._running = (s, ck, meta)
        complete = True
        try:
            if meta["stage"] == "warmup":
                self._stage(s, 0, warm, False, ck, meta, "warm-up")
                s.start_sampling()
                meta.update(stage="sampling", energy_initial=s.energy(), t_sample_start=s.time,
                            collisions_sample_start=s.collisions,
                            events_sample_start=int(s.ist[K.EVENTS]))
            self._stage(s, warm, total, True, ck, meta, "sampling")
        except _WallLimitReached:
            complete = False
            log.info("realisation %d: numerics.wall_time_limit_s = %g s reached after %d "
                     "collisions (%s); state written to %s", k, self.wall_limit.seconds,
                     s.collisions, meta["stage"], ck)
        wall, cpu = time.perf_counter() - clock, time.process_time() - cpu
        self.write_checkpoint(ck, s, meta)
        self._running = None
        nsamp = int(s.ist[K.NSAMP]) if meta["stage"] == "sampling" else 0
        return {"k": k, "seed": ed.seed + k, "bins": s.bins.copy(), "ke": s.ke[:nsamp].copy(),
                "sample_k0": int(s.ist[K.SAMPLE_K0]), "acc": s.acc.copy(), "counts": s.counts(),
                "t0": float(meta["t_sample_start"]) if nsamp else s.time, "t1": s.time,
                "c0": int(meta["collisions_sample_start"]) if nsamp else s.collisions,
                "e0": float(meta["energy_initial"]) if nsamp else s.energy(), "e1": s.energy(),
                "collisions_run": s.collisions - c0, "events_run": int(s.ist[K.EVENTS]) - ev0,
                "wall": wall, "cpu": cpu, "complete": complete, "collisions_total": s.collisions,
                "events_sampled": (int(s.ist[K.EVENTS]) - int(meta["events_sample_start"])
                                   if nsamp else 0)}

    # ------------------------------------------------------------------ run

    def run(self, outdir, resume=None):
        """Every realisation of this rank, then (rank 0) the outputs; returns the summary on
        every rank. ``resume``: OUTDIR/checkpoint.h5 of ``run --resume``, whose directory's
        realisation checkpoints are continued. On SIGINT/SIGTERM the running realisation's
        checkpoint is written and Interrupted raised with its path."""
        with interrupt.deferred():
            try:
                return self._run(outdir, resume)
            except Interrupted as exc:
                if self._running is not None:
                    s, ck, meta = self._running
                    self.write_checkpoint(ck, s, meta)
                    exc.state_path, exc.time_s = ck, s.time
                    log.info("realisation %d interrupted after %d collisions (%s): state "
                             "written to %s", meta["realisation"], s.collisions, meta["stage"], ck)
                raise

    def _sources(self, resume):
        """{k: checkpoint} each realisation continues from: OUTDIR's own (``resume``, the
        OUTDIR/checkpoint.h5 of ``run --resume``), else ``edmd.restart``'s; a realisation with
        neither starts afresh. With ``edmd.realisations`` unset the run's realisation count is
        that of the checkpoints (``realisations_total``), so a run continued on another rank
        count keeps its ensemble."""
        import h5py

        restart = checkpoints_in(self.ed.restart) if self.ed.restart else {}
        if self.ed.restart and not restart:
            raise InputError(f"edmd.restart: {self.ed.restart!r} holds no checkpoint of an edmd "
                             f"run (checkpoint_rKKK.h5): give the OUTDIR of the run to continue.",
                             key="edmd.restart")
        own = checkpoints_in(os.path.dirname(os.fspath(resume))) if resume is not None else {}
        sources = {**restart, **own}
        if self.ed.realisations is None and sources:
            try:
                with h5py.File(sources[min(sources)], "r") as f:
                    self.nreal = int(f.attrs.get("realisations_total", self.nreal))
            except OSError as exc:
                raise InputError(f"cannot read the checkpoint {sources[min(sources)]!r}: {exc}.",
                                 key="edmd.restart") from exc
        return sources

    def _wait_for_the_other_ranks(self):
        """Wait until every rank has run its realisations, sleeping between tests (Open MPI's
        blocking wait would spin a core the ranks still running need) and looking for a signal,
        so a rank done early still stops on SIGTERM."""
        if self.comm.size == 1:
            return
        request = self.comm.Ibarrier()
        while not request.Test():
            interrupt.check()
            time.sleep(WAIT_POLL_SECONDS)

    def _run(self, outdir, resume):
        sources = self._sources(resume)
        mine = [k for k in range(self.nreal) if k % self.comm.size == self.comm.rank]
        start = time.perf_counter()
        results = []
        for k in mine:
            if results and not results[-1]["complete"]:
                break            # the wall-time limit passed: the rest start on --resume
            if sources and k not in sources:
                log.info("realisation %d: no checkpoint to continue, it starts afresh", k)
            results.append(self.run_realisation(k, outdir, sources.get(k)))
        self._wait_for_the_other_ranks()
        gathered = self.comm.gather(results, root=0)
        summary = None
        if self.comm.rank == 0:
            allres = sorted((r for part in gathered for r in part), key=lambda r: r["k"])
            summary = self._outputs(outdir, allres, time.perf_counter() - start)
        return self.comm.bcast(summary, root=0)

    # ------------------------------------------------------------------ outputs

    def _phases(self, r):
        dts, period = self.ed.sample_interval, self.make_period()
        nphase = self.scene.numerics.output_phases if period else 0
        k = r["sample_k0"] + np.arange(r["ke"].size)
        return np.array([K.phase_index(int(q), dts, period, nphase) for q in k], dtype=np.int64)

    def make_period(self):
        """The drive's period [s] (0 for a static base)."""
        return forcing_traits(self.forcing).period or 0.0

    def _truncation(self, run):
        """The summary keys of a run the wall-time limit stopped (results ``run`` of the
        realisations started), or {} for a complete run."""
        if len(run) == self.nreal and all(r["complete"] for r in run):
            return {}
        total = self.ed.warmup_collisions + self.ed.collisions
        return {"truncated_by": "wall_time_limit",
                "truncated_at_collisions": int(sum(r["collisions_total"] for r in run)),
                "goal_collisions": int(self.nreal * total),
                "realisations_complete": int(sum(r["complete"] for r in run))}

    def _outputs(self, outdir, run, wall):
        """Outputs and summary of the realisations' results ``run`` (in order of k): over those
        that sampled at least twice when the wall-time limit stopped the run."""
        run_keys = self._truncation(run)
        continued = sum(r["collisions_total"] - r["collisions_run"] for r in run)
        if continued:         # collisions the continued realisations had run before
            run_keys["resumed_from_collisions"] = int(continued)
        res = [r for r in run if r["ke"].size >= 2] if "truncated_by" in run_keys else run
        if not res:    # stopped before any realisation sampled twice
            record = unsampled_record(
                self.name, self.comm.size, self.scene,
                float(max((r["t1"] for r in run), default=0.0)),
                {**run_keys, "collisions": 0,
                 "edmd": {**self.ed.to_dict(), "realisations": 0}})
            return finish(record, outdir, self.scene.output.path)
        sc, ed = self.scene, self.ed
        g, c = sc.grains, sc.cell
        nr, nz = sc.numerics.grid
        d, grav, gv = g.diameter, GRAVITY, g.volume
        r_edges, z_edges, volume = measure.bin_geometry(c.radius, c.height, nr, nz)
        bins = sum(r["bins"] for r in res)
        nsamp = sum(r["ke"].size for r in res)
        period = self.make_period()
        cycle = measure.cycle_sums(bins)
        groups = {"cycle_average": measure.fields(cycle, nsamp, volume, gv, d, grav)}
        groups["cycle_average"]["_attrs"] = {"samples": nsamp, "realisations": len(res)}
        nphase = bins.shape[0] - 1
        if nphase and sc.output.every_phase:
            counts = np.zeros(nphase, np.int64)
            for r in res:
                counts += np.bincount(self._phases(r), minlength=nphase)[:nphase]
            for p in range(nphase):
                grp = measure.fields(bins[p], int(counts[p]), volume, gv, d, grav)
                grp["_attrs"] = {"phase_rad": 2.0 * math.pi * p / nphase, "samples": int(counts[p])}
                groups[f"phase_{p:02d}"] = grp
        prof = measure.row_profiles(cycle, nsamp, volume, gv, d, grav)
        per = [measure.row_profiles(measure.cycle_sums(r["bins"]), r["ke"].size, volume, gv, d, grav)
               for r in res]
        spread = {name: np.std([p[name] for p in per], axis=0) for name in ("T_star", "phi")}
        area = math.pi * c.radius**2
        durations = np.array([r["t1"] - r["t0"] for r in res])
        base_in = np.array([r["acc"][K.BASE_IN] for r in res])
        flux_each = base_in / np.where(durations > 0, durations, np.nan) / area
        heat_flux = float(base_in.sum() / durations.sum() / area) if durations.sum() > 0 else None
        # the row holding the centres of grains in contact with the base (z − z_b = d/2; on a bin
        # edge the row above it, where those centres fall, not the empty row below by round-off)
        b = min(nz - 1, int(0.5 * d / (c.height / nz) * (1.0 + 1e-9)))
        theta0 = float(prof["theta"][b]) if np.isfinite(prof["theta"][b]) else 0.0
        e_b = wall_restitution(sc, "base")
        drive = forcing_traits(self.forcing)
        vms = drive.rms_velocity ** 2
        richman = (measure.richman_flux(g.count * g.mass * grav / area, theta0, vms, e_b)
                   if vms > 0 else None)
        with np.errstate(invalid="ignore"):   # a bin's variance can round below 0 (one visit)
            c_star = np.sqrt(5.0 * np.asarray(prof["T_star"]) / 3.0)
        good = np.isfinite(c_star) & (prof["phi"] > 0)
        sampled = np.array([r["counts"]["collisions"] - r["c0"] for r in res])
        run_coll = sum(r["collisions_run"] for r in res)
        loop_wall = sum(r["wall"] for r in res)
        loop_cpu = sum(r["cpu"] for r in res)
        e0 = np.array([r["e0"] for r in res])
        e1 = np.array([r["e1"] for r in res])
        # ch. 7 (Eq. 7.15–7.16) as tools/ch7_cphi_fit.py reads them: J_b* = κ_c|dT*/dz*|_0 =
        # q*/√T0* = J d²/(m g √θ0) (mass density scale m/d³, Eq. 7.6; independent of g and e),
        # C_φ = J_b*/(η0 Fr), Fr = ⟨V²⟩/(gd); here at the base row's η0, θ0 (the tool
        # extrapolates both to z = d/2)
        eta0 = float(prof["phi"][b])
        jb_star = (heat_flux * d * d / (g.mass * grav * math.sqrt(theta0))
                   if heat_flux is not None and theta0 > 0 else None)
        fr = vms / (grav * d)
        c_phi = jb_star / (eta0 * fr) if jb_star is not None and eta0 > 0 and fr > 0 else None
        # collisional virial (periodic-box EOS): Z = 1 + Σ r·Δv / (3 N θ Δt)
        freq_amp = [measure.spectrum(r["ke"], ed.sample_interval) for r in res]
        m = min(f[0].size for f in freq_amp)
        freq = freq_amp[0][0][:m]
        amp = np.mean([f[1][:m] for f in freq_amp], axis=0) if m else np.zeros(0)
        ke0 = res[0]["ke"]
        t_series = (res[0]["sample_k0"] + np.arange(ke0.size)) * ed.sample_interval
        tot = {key: int(sum(r["counts"][key] for r in res)) for key in res[0]["counts"]
               if key != "max_overlap_rel"}
        series = {"t": t_series, "kinetic_energy": ke0, "fft_frequency": freq, "fft_amplitude": amp}
        for r in res[1:]:
            series[f"kinetic_energy_r{r['k']:03d}"] = r["ke"]
        fields = ResultFields(r=(r_edges[:-1] + r_edges[1:]) / 2, z=(z_edges[:-1] + z_edges[1:]) / 2,
                              groups=groups, series=series,
                              attrs={"diameter_m": d, "realisations": len(res)},
                              r_edges=r_edges, z_edges=z_edges)
        record = RunRecord(
            model=self.name, ranks=self.comm.size,
            status="truncated" if "truncated_by" in run_keys else "end_time",
            warnings=measure.phase_window_warnings(self.forcing, bins.shape[0] - 1, theta0),
            t_end_s=float(max(r["t1"] for r in res)),
            grains={"initial": g.count, "final": g.count},
            cycles_run=float(durations.sum() / period) if period else None,
            profiles={"source": "time_average",
                      "z_star": ((z_edges[:-1] + z_edges[1:]) / 2 / d).tolist(),
                      "T_star": prof["T_star"].tolist(), "Tz_star": prof["Tz_star"].tolist(),
                      "phi": prof["phi"].tolist(), "v": prof["v"].tolist(),
                      "sound_speed_star": c_star.tolist(),
                      "T_star_spread": spread["T_star"].tolist(),
                      "phi_spread": spread["phi"].tolist()},
            sound_speed_star_mean=float(np.mean(c_star[good])) if np.any(good) else None,
            base={"T_star": float(prof["T_star"][b]) if np.isfinite(prof["T_star"][b]) else None,
                  "phi": eta0, "row": b, "z_star": float((z_edges[b] + z_edges[b + 1]) / 2 / d),
                  "heat_flux": heat_flux,
                  "heat_flux_spread": float(np.nanstd(flux_each)) if len(res) > 1 else None,
                  "heat_flux_richman": richman,
                  "heat_flux_over_richman": heat_flux / richman if richman and heat_flux else None,
                  "restitution_richman": e_b,
                  "J_b_star": jb_star, "eta0": eta0, "Fr": fr, "C_phi": c_phi},
            energy_budget={"base_input": float(base_in.sum() / (durations.sum() / period))
                           if period and durations.sum() > 0 else float(base_in.sum()),
                           "dissipation": float(sum(r["acc"][K.DISSIPATED] for r in res)
                                                / (durations.sum() / period))
                           if period and durations.sum() > 0
                           else float(sum(r["acc"][K.DISSIPATED] for r in res)),
                           "units": "J per cycle" if period else "J"},
            grid=[nr, nz],
            drive={"period_s": period or None,
                   "gamma": drive.peak_acceleration / grav,
                   "peak_velocity_m_s": drive.peak_velocity,
                   "rms_velocity_m_s": math.sqrt(vms)},
            extra={
                **run_keys,
                "energy": {"initial": float(e0.mean()), "final": float(e1.mean()),
                           "relative_drift": float(np.max(np.abs(e1 - e0) / np.abs(e0))),
                           "units": "J, mean over realisations; drift the largest over the "
                                    "sampled part"},
                "collisions": int(sampled.sum()),
                "collisions_per_second": run_coll / loop_wall if loop_wall > 0 else None,
                "collisions_per_cpu_second": run_coll / loop_cpu if loop_cpu > 0 else None,
                "events_per_second": (sum(r["events_run"] for r in res) / loop_wall
                                      if loop_wall > 0 else None),
                "kinetic_energy": {"mean_J": float(np.mean(np.concatenate([r["ke"] for r in res])))
                                   if nsamp else None,
                                   "sample_interval_s": ed.sample_interval,
                                   "peaks": measure.peaks(freq, amp),
                                   "drive": measure.drive_response(ke0, t_series, self.forcing)},
                "edmd": {**ed.to_dict(), "realisations": len(res),
                         "seeds": [r["seed"] for r in res], "counts": tot,
                         "events_sampled": sum(r["events_sampled"] for r in res),
                         "tc_fraction": tot["tc_collisions"] / max(tot["collisions"], 1),
                         "slow_elastic_fraction": tot["slow_elastic_collisions"]
                         / max(tot["collisions"], 1),
                         "max_overlap_rel": max(r["counts"]["max_overlap_rel"] for r in res),
                         "sampled_time_s": durations.tolist(), "wall_time_s": wall,
                         "virial_sum_m2_s": [float(r["acc"][K.VIRIAL]) for r in res]}},
            fields=fields)
        return finish(record, outdir, sc.output.path)
