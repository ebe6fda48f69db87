"""Running the points of a sweep: local subprocesses, groups of an MPI allocation, one point, SLURM.

- :func:`run_local` (``granpetsc sweep SWEEP.yaml -o DIR --jobs N``): up to N concurrent
  ``granpetsc run`` subprocesses (``mpiexec -n ranks_per_run`` in front when it is > 1), each in
  its own session, with ``PR_SET_PDEATHSIG`` so that a kill -9 of the sweep ends them too (with
  SIGTERM: they save their state).  A point whose OUTDIR has a cycle-end checkpoint.h5
  (:func:`exact_checkpoint`), or that its ``numerics.wall_time_limit_s`` stopped, is continued
  with ``granpetsc run ... --resume`` (:func:`continues`); any other point
  without a complete summary is rerun with ``--overwrite``, so a killed and rerun sweep gives the
  table of an uninterrupted one.
- :func:`run_groups` (``mpiexec -n K granpetsc sweep ...``): COMM_WORLD split into K /
  ranks_per_run groups; a group that is free takes the next point of the to-do list
  (:class:`PointCounter`) and runs it in this process, its PETSc objects on the group's
  communicator (:func:`run_point_here`).
- :func:`run_point_here` also serves ``--point I`` (on COMM_WORLD).
- :func:`write_sbatch` (``--slurm``): DIR/sweep.sbatch, a job array of ``--point I`` tasks.
"""

from __future__ import annotations

import logging
import os
import select
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from granpetsc.errors import EXIT_TRUNCATED, GranpetscError, InputError, Interrupted

from . import state

log = logging.getLogger("granpetsc")


# ----------------------------------------------------------------------------- commands


def exact_checkpoint(path) -> bool:
    """Whether ``path`` is a checkpoint that resumes the same integration (attribute
    ``exact_resume``): a continuum one taken at a cycle end (:mod:`granpetsc.hydro.checkpoint`),
    an edmd realisation's at any event. A continuum one taken within a cycle (the SIGTERM of a
    killed sweep) resumes as a valid but different integration, so its point is rerun instead
    and the sweep's table equals an uninterrupted one."""
    if not os.path.isfile(path):
        return False
    try:
        import h5py

        with h5py.File(path, "r") as f:
            return bool(f.attrs.get("exact_resume", False))
    except OSError:
        return False


def checkpoints(outdir) -> list:
    """The checkpoints a run left in OUTDIR: ``checkpoint.h5``, or the realisations'
    ``checkpoint_rKKK.h5`` of an ensemble (edmd)."""
    return sorted(Path(outdir).glob("checkpoint*.h5"))


def continues(outdir) -> bool:
    """Whether a point's OUTDIR is continued with ``--resume`` rather than rerun: its
    checkpoints are all exact, or they are those of a run its wall-time limit stopped (a valid
    restart, as ``granpetsc run --resume`` makes it; a continuum BDF history restarts there)."""
    found = checkpoints(outdir)
    if not found:
        return False
    return (all(exact_checkpoint(p) for p in found)
            or state.stopped_at_wall_limit(state.summary_complete(Path(outdir))))


def resume_supported() -> bool:
    """Whether ``granpetsc run`` has ``--resume`` (being added alongside this module)."""
    from granpetsc.petsc_options import RUN_OPTIONS

    if "--resume" in RUN_OPTIONS:
        return True
    try:
        from granpetsc.cli import build_parser

        sub = next(a for a in build_parser()._actions if getattr(a, "choices", None)
                   and "run" in a.choices)
        return "--resume" in sub.choices["run"]._option_string_actions
    except Exception:
        return False


def granpetsc_command() -> list:
    """How to start ``granpetsc`` from here: the console script beside the interpreter if there
    is one, else ``python -m granpetsc.cli``."""
    exe = Path(sys.executable).with_name("granpetsc")
    if exe.exists():
        return [str(exe)]
    return [sys.executable, "-m", "granpetsc.cli"]


def run_command(sweep, point, outdir, resume=False, mpiexec="mpiexec") -> list:
    """The ``[mpiexec -n R] granpetsc run SCENE -o OUTDIR --set ... (--resume|--overwrite)`` of a point."""
    cmd = [*granpetsc_command(), "run", str(sweep.scene), "-o", str(outdir)]
    for s in point.overrides:
        cmd += ["--set", s]
    cmd.append("--resume" if resume else "--overwrite")
    if sweep.ranks_per_run > 1:
        cmd = [mpiexec, "-n", str(sweep.ranks_per_run), *cmd]
    return cmd


def _child_env() -> dict:
    """This environment without the variables an MPI launcher sets for its ranks (a child is its
    own MPI job, also when the sweep runs under ``mpiexec -n 1``); the user's settings such as
    OMPI_ALLOW_RUN_AS_ROOT or OMPI_MCA_rmaps_base_oversubscribe are kept."""
    drop = ("PMIX_", "PMI_", "HYDRA_", "MPI_LOCALNRANKS", "MPI_LOCALRANKID", "OMPI_COMM_WORLD",
            "OMPI_UNIVERSE", "OMPI_FIRST_RANKS", "OMPI_APP_CTX", "OMPI_NUM_APP_CTX",
            "OMPI_FILE_LOCATION", "OMPI_ARGV", "OMPI_COMMAND", "OMPI_MCA_ess", "OMPI_MCA_orte",
            "OMPI_MCA_pmix", "OMPI_MCA_initial_wdir", "OMPI_MCA_shmem_RUNTIME", "OMPI_MCA_mpi_yield")
    env = {k: v for k, v in os.environ.items() if not k.startswith(drop)}
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def _load_prctl():
    try:
        import ctypes

        return ctypes.CDLL("libc.so.6", use_errno=True).prctl
    except Exception:  # not Linux/glibc: children outlive a killed sweep
        return None


#: libc's prctl, resolved in the parent so that the child after fork imports nothing.
_PRCTL = _load_prctl()


def _die_with_parent():
    """preexec_fn: SIGTERM this child when the sweep process dies (PR_SET_PDEATHSIG)."""
    if _PRCTL is not None:
        _PRCTL(1, signal.SIGTERM)


# ----------------------------------------------------------------------------- progress


def _clock(seconds) -> str:
    seconds = int(round(max(seconds, 0)))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """A one-line progress bar on stderr (redrawn in place on a terminal, else a line per event)."""

    WIDTH = 24

    def __init__(self, total, done=0, failed=0, jobs=1, stream=None):
        self.total, self.done, self.failed, self.jobs = total, done, failed, jobs
        self.running = 0
        self.start = time.perf_counter()
        self.finished_here = 0
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.run_times = []

    def line(self) -> str:
        finished = self.done + self.failed
        filled = int(self.WIDTH * finished / self.total) if self.total else self.WIDTH
        elapsed = time.perf_counter() - self.start
        left = self.total - finished
        if self.run_times:
            mean = sum(self.run_times) / len(self.run_times)
            eta = f"ETA {_clock(mean * left / max(self.jobs, 1))}"
        else:
            eta = "ETA ?"
        return (f"sweep [{'#' * filled}{'.' * (self.WIDTH - filled)}] {finished}/{self.total} "
                f"({self.done} done, {self.failed} failed, {self.running} running)  "
                f"elapsed {_clock(elapsed)}  {eta if left else 'finished'}")

    def show(self, note=None):
        if self.tty:
            self.stream.write("\r\033[K" + self.line())
            if note:
                self.stream.write("\n" + note + "\n")
        else:
            if note:
                self.stream.write(note + "\n")
            self.stream.write(self.line() + "\n")
        self.stream.flush()

    def close(self):
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


# ----------------------------------------------------------------------------- selection


def select(sweep, directory, retry_failed=False, only=None):
    """(to run, states) of the sweep's points: done and running ones are skipped, failed ones too
    unless ``retry_failed``.  ``only``: a list of point indices."""
    found = state.states(directory, sweep.points)
    todo = []
    for p in sweep.points:
        if only is not None and p.index not in only:
            continue
        st, _ = found[p.index]
        if st == "todo" or (st == "failed" and retry_failed):
            todo.append(p)
    return todo, found


# ----------------------------------------------------------------------------- local


class _Interrupt:
    signum = 0

    @classmethod
    def handler(cls, signum, frame):
        cls.signum = signum


def run_local(sweep, directory, jobs, retry_failed=False, stream=None) -> dict:
    """Run the points to do as subprocesses, ``jobs`` at a time; returns the timing record."""
    directory = Path(directory)
    todo, found = select(sweep, directory, retry_failed)
    counts = _count(found)
    resume_ok = resume_supported()
    progress = Progress(len(sweep.points), done=counts["done"],
                        failed=counts["failed"] if not retry_failed else 0, jobs=jobs, stream=stream)
    if counts["done"] or counts["running"]:
        progress.show(f"{counts['done']} point(s) already done, {counts['running']} running elsewhere, "
                      f"{len(todo)} to run")
    start = time.perf_counter()
    running = {}  # Popen -> (point, started, logfile)
    pending = list(todo)
    run_walls = []
    no_resume = set()
    previous = {s: signal.signal(s, _Interrupt.handler) for s in (signal.SIGINT, signal.SIGTERM)}
    _Interrupt.signum = 0
    try:
        while (pending or running) and not _Interrupt.signum:
            while pending and len(running) < jobs and not _Interrupt.signum:
                p = pending.pop(0)
                outdir = directory / p.dirname
                resume = resume_ok and p.index not in no_resume and continues(outdir)
                outdir.mkdir(parents=True, exist_ok=True)
                logfile = open(outdir / "sweep_run.log", "w", encoding="utf-8")
                proc = subprocess.Popen(
                    run_command(sweep, p, outdir, resume=resume), stdin=subprocess.DEVNULL,
                    stdout=logfile, stderr=subprocess.STDOUT, env=_child_env(),
                    start_new_session=True, preexec_fn=_die_with_parent)
                running[proc] = (p, time.perf_counter(), logfile, resume)
                progress.running = len(running)
            if not pending and len(running) < jobs:
                _prefetch_collect()  # a core is idle for the last runs: load what collect needs
            ended = [proc for proc in running if proc.poll() is not None]
            if not ended:
                _wait_for_exit(running)
                continue
            for proc in ended:
                p, t0, logfile, resumed = running.pop(proc)
                logfile.close()
                wall = time.perf_counter() - t0
                outdir = directory / p.dirname
                if resumed and proc.returncode == 2 and not _Interrupt.signum:
                    no_resume.add(p.index)  # the checkpoint could not be resumed: run afresh
                    pending.insert(0, p)
                    continue
                summary = state.summary_complete(outdir)
                ok = proc.returncode in (0, 4) and summary is not None
                if proc.returncode in (130, 143) or proc.returncode < 0:
                    status = "interrupted"
                elif ok and state.stopped_at_wall_limit(summary):
                    status = "wall_limited"
                else:
                    status = "done" if ok else "failed"
                state.write_record(outdir, p, status, exit_code=proc.returncode, wall_s=wall,
                                   resumed=resumed, mode="local")
                run_walls.append(wall)
                progress.running = len(running)
                note = None
                if status == "done":
                    progress.done += 1
                    progress.run_times.append(wall)
                elif status == "failed":
                    progress.failed += 1
                    note = (f"point {p.index} ({p.label()}) failed with exit code {proc.returncode}: "
                            f"see {outdir / 'sweep_run.log'}")
                elif status == "wall_limited":
                    note = (f"point {p.index} ({p.label()}) stopped at its "
                            "numerics.wall_time_limit_s: rerun the sweep to continue it")
                progress.show(note)
    finally:
        if running:  # interrupted: stop the runs in flight (they save their state), wait for them
            for proc in running:
                _signal_group(proc, signal.SIGTERM)
            deadline = time.time() + 60
            for proc, (p, t0, logfile, resumed) in running.items():
                try:
                    proc.wait(timeout=max(deadline - time.time(), 0.1))
                except subprocess.TimeoutExpired:
                    _signal_group(proc, signal.SIGKILL)
                    proc.wait()
                logfile.close()
                state.write_record(directory / p.dirname, p, "interrupted", exit_code=proc.returncode,
                                   wall_s=time.perf_counter() - t0, mode="local")
        for s, h in previous.items():
            signal.signal(s, h)
        progress.close()
    if _Interrupt.signum:
        raise Interrupted(_Interrupt.signum)
    return {"wall_s": time.perf_counter() - start, "run_walls_s": run_walls, "jobs": jobs,
            "ran": len(run_walls), "failed": progress.failed, "resume_supported": resume_ok}


def _wait_for_exit(procs, timeout=0.5):
    """Sleep until one of ``procs`` exits (woken at once through Linux pidfds, ``timeout`` at
    most so that a signal is seen); where pidfds are missing, a 20 ms nap."""
    fds = []
    try:
        fds = [os.pidfd_open(proc.pid) for proc in procs]
        select.select(fds, [], [], timeout)
    except (AttributeError, OSError):  # no pidfd_open (not Linux >= 5.3), or a child just reaped
        time.sleep(0.02)
    finally:
        for fd in fds:
            os.close(fd)


_PREFETCH = []


def _prefetch_collect():
    """Import xarray and netCDF4 (≈1 s) in a thread, once: sweep.nc is written after the runs."""
    if _PREFETCH:
        return
    import threading

    def load():
        try:
            import netCDF4  # noqa: F401
            import xarray  # noqa: F401
        except ImportError:
            pass

    thread = threading.Thread(target=load, name="granpetsc-sweep-prefetch", daemon=True)
    _PREFETCH.append(thread)
    thread.start()


def _signal_group(proc, signum):
    try:
        os.killpg(proc.pid, signum)
    except (ProcessLookupError, PermissionError):
        pass


def _count(found) -> dict:
    counts = dict.fromkeys(state.STATES, 0)
    for st, _ in found.values():
        counts[st] += 1
    return counts


# ----------------------------------------------------------------------------- in this process


class _PetscOptionsScope:
    """Restore PETSc's options database after a point (a model's defaults must not leak into the
    next point run in the same process)."""

    def __enter__(self):
        from petsc4py import PETSc

        self.opts = PETSc.Options()
        self.before = dict(self.opts.getAll())
        return self

    def __exit__(self, *exc):
        after = dict(self.opts.getAll())
        for name in after:
            if name not in self.before:
                self.opts.delValue(name)
        for name, value in self.before.items():
            if after.get(name) != value:
                self.opts.setValue(name, value)
        return False


def run_point_here(sweep, point, directory, comm) -> dict:
    """Run ``point`` in this process on mpi4py communicator ``comm`` (every rank of it calls this),
    as ``granpetsc run`` would: OUTDIR locked and overwritten, scene.yaml, run.log, summary.json
    and the default plots; a point whose OUTDIR holds an exact (cycle-end) checkpoint continues
    from it as ``granpetsc run --resume`` does, and is run afresh if the
    checkpoint is refused.  Returns the point's record; a failure is recorded, not raised
    (Interrupted is raised)."""
    from granpetsc.cli import _agree, _FILE_ONLY
    from granpetsc.config import load_scene
    from granpetsc.config.preflight import preflight
    from granpetsc.io.atomic import atomic_write_text
    from granpetsc.io.outdir import OutputDir, write_summary
    from granpetsc.petsc_options import apply_scene_options
    from granpetsc.ranks import run_model

    outdir = Path(directory) / point.dirname
    t0 = time.perf_counter()
    scene = _agree(comm, lambda: load_scene(sweep.scene, point.overrides))
    model_cls = _agree(comm, lambda: preflight(scene, (), ranks=comm.size, ranks_on_node=comm.size))
    checkpoint = outdir / "checkpoint.h5"
    check = getattr(model_cls, "check_resume", None)
    resume = check is not None and comm.bcast(
        continues(outdir) if comm.rank == 0 else None, root=0)
    if resume:
        try:
            _agree(comm, lambda: check(scene, checkpoint))
        except InputError:
            resume = False     # another scene's checkpoint: the point runs afresh
    out = OutputDir(outdir, scene.output.path, comm).open(overwrite=not resume, resume=resume)
    if comm.rank == 0 and not resume:
        from granpetsc.plot import remove_default_plots

        remove_default_plots(outdir)
    handler = None
    level, propagate = log.level, log.propagate
    record = None
    try:
        if comm.rank == 0:
            handler = logging.FileHandler(outdir / "run.log", mode="a" if resume else "w",
                                          encoding="utf-8")
            handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)-7s %(name)s: %(message)s"))
            handler.setLevel(logging.DEBUG)
            log.addHandler(handler)
            log.setLevel(logging.DEBUG)
            log.propagate = False
            atomic_write_text(outdir / "scene.yaml", scene.to_yaml())
        log.info("granpetsc sweep point %d (%s) of %s on %d rank(s) -> %s", point.index,
                 point.label(), sweep.path, comm.size, outdir)
        with _PetscOptionsScope():
            apply_scene_options(scene.numerics.petsc)
            start = time.perf_counter()
            try:
                summary = dict(run_model(model_cls, scene, comm, outdir,
                                         resume=checkpoint if resume else None) or {})
            except Interrupted:
                raise
            except (GranpetscError, Exception) as exc:
                log.error("point failed: %s", exc, extra=_FILE_ONLY)
                record = {"status": "failed", "exit_code": getattr(exc, "exit_code", 1),
                          "error": f"{type(exc).__name__}: {exc}"}
        if record is None:
            wall = time.perf_counter() - start
            summary = write_summary(scene, summary, comm, wall, outdir)
            log.info("done in %.1f s (status %s)", wall, summary.get("status", "?"))
            record = ({"status": "wall_limited", "exit_code": EXIT_TRUNCATED}
                      if state.stopped_at_wall_limit(summary) else {"status": "done", "exit_code": 0})
    finally:
        if handler is not None:
            log.removeHandler(handler)
            handler.close()
            log.setLevel(level)
            log.propagate = propagate
        out.release()
    record.update(wall_s=time.perf_counter() - t0, ranks=comm.size, mode="mpi", resumed=bool(resume))
    if comm.rank == 0:
        state.write_record(outdir, point, record.pop("status"), **record)
        record["status"] = state.point_state(directory, point.hash)[0]
    return record


class PointCounter:
    """The sweep's shared to-do counter: one integer at rank 0 of ``comm`` that every group's
    leader advances atomically (MPI one-sided ``Fetch_and_op``), so a group that finishes early
    takes the next point instead of waiting on a fixed share (a dynamic deal; which group runs a
    point does not change its result). Collective to create and to :meth:`free`."""

    def __init__(self, comm):
        from mpi4py import MPI

        self._mpi = MPI
        self._value = np.zeros(1, dtype=np.int64)
        self.win = MPI.Win.Create(self._value if comm.rank == 0 else None, disp_unit=8, comm=comm)
        comm.Barrier()

    def take(self):
        """The counter's value before this call's increment (called by one rank of a group)."""
        one, got = np.ones(1, dtype=np.int64), np.zeros(1, dtype=np.int64)
        self.win.Lock(0, self._mpi.LOCK_SHARED)
        self.win.Fetch_and_op(one, got, 0, 0, self._mpi.SUM)
        self.win.Unlock(0)
        return int(got[0])

    def free(self):
        self.win.Free()


def run_groups(sweep, directory, comm, retry_failed=False, stream=None) -> dict:
    """Run the points to do on groups of ``ranks_per_run`` ranks of ``comm`` (in this process);
    each group takes the next point of the to-do list from a :class:`PointCounter` when it is
    free, until none is left."""
    rpr = sweep.ranks_per_run
    if comm.size % rpr:
        raise InputError(f"mpiexec -n {comm.size} cannot be split into groups of ranks_per_run = "
                         f"{rpr} ranks. Launch a multiple of {rpr} ranks, or change ranks_per_run.",
                         key="ranks_per_run")
    groups = comm.size // rpr
    todo = None
    if comm.rank == 0:
        todo, _ = select(sweep, directory, retry_failed)
        todo = [p.index for p in todo]
    todo = comm.bcast(todo, root=0)
    color = comm.rank // rpr
    sub = comm.Split(color, comm.rank)
    counter = PointCounter(comm)
    stream = stream or sys.stderr
    start = time.perf_counter()
    results = []
    try:
        while True:
            slot = sub.bcast(counter.take() if sub.rank == 0 else None, root=0)
            if slot >= len(todo):
                break
            p = sweep.points[todo[slot]]
            rec = run_point_here(sweep, p, directory, sub)
            results.append((p.index, rec.get("status", "?"), rec.get("wall_s", 0.0)))
            if sub.rank == 0:
                stream.write(f"[group {color}] point {p.index} ({p.label()}): {rec.get('status')} in "
                             f"{rec.get('wall_s', 0.0):.1f} s\n")
                stream.flush()
    finally:
        counter.free()
        sub.Free()
    gathered = comm.gather(results if (comm.rank % rpr) == 0 else [], root=0)
    wall = time.perf_counter() - start
    if comm.rank != 0:
        return {}
    flat = [r for part in gathered for r in part]
    failed = sum(1 for _, st, _ in flat if st == "failed")
    return {"wall_s": wall, "run_walls_s": [w for _, _, w in flat], "jobs": groups,
            "ran": len(flat), "failed": failed, "resume_supported": True}


# ----------------------------------------------------------------------------- SLURM


def write_sbatch(sweep, directory, sweep_file) -> Path:
    """DIR/sweep.sbatch: a job array with one task per point, each ``granpetsc sweep SWEEP -o DIR
    --point $SLURM_ARRAY_TASK_ID`` on ``ranks_per_run`` tasks (srun)."""
    from granpetsc.io.atomic import atomic_write_text

    directory = Path(directory).resolve()
    n = len(sweep.points)
    rpr = sweep.ranks_per_run
    exe = " ".join(shlex.quote(c) for c in granpetsc_command())
    cmd = (f"{exe} sweep {shlex.quote(str(Path(sweep_file).resolve()))} -o "
           f"{shlex.quote(str(directory))} --point \"$SLURM_ARRAY_TASK_ID\"")
    if rpr > 1:
        cmd = f"srun -n {rpr} {cmd}"
    text = "\n".join([
        "#!/bin/bash",
        f"# granpetsc sweep of {sweep.path} ({n} points, {rpr} rank(s) each); written by",
        "# `granpetsc sweep --slurm`. Submit with: sbatch " + shlex.quote(str(directory / "sweep.sbatch")),
        f"#SBATCH --job-name=granpetsc-sweep-{Path(sweep_file).stem}",
        f"#SBATCH --array=0-{n - 1}",
        f"#SBATCH --ntasks={rpr}",
        "#SBATCH --cpus-per-task=1",
        f"#SBATCH --output={directory}/slurm-%A_%a.out",
        "set -euo pipefail",
        f"cd {shlex.quote(str(Path.cwd()))}",
        "export OMP_NUM_THREADS=1",
        cmd,
        "",
    ])
    path = directory / "sweep.sbatch"
    directory.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text)
    os.chmod(path, 0o755)
    return path
