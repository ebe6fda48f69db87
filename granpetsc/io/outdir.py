"""The output directory of one run (DESIGN §11): locked, free of another run's files, undone on
invalid input.

- :meth:`OutputDir.open` creates OUTDIR if needed and takes an exclusive lock on
  ``OUTDIR/.granpetsc.lock`` (``flock``; released when the process ends, whatever the way), so a
  second run into the same OUTDIR is refused while the first one runs.
- OUTDIR must not hold another run's files (:data:`RUN_FILES`, the result named by this scene's
  ``output.path`` and by the previous run's scene.yaml, their temporary files): the run is refused
  unless ``overwrite``, which deletes exactly those files first, or ``resume`` (``granpetsc run
  --resume``), which continues that run in place.  Files granpetsc does not write (e.g. a tool's
  logs) are left alone.
- :meth:`OutputDir.discard` removes everything this run added (and OUTDIR if this run created it):
  for input errors found after start-up, so that "exit 2, nothing written" holds.

Filesystem work is done by rank 0; the other ranks get the outcome by broadcast.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import socket
from pathlib import Path

from granpetsc.errors import InputError

LOCK = ".granpetsc.lock"
#: Files a granpetsc run writes besides its result file.
RUN_FILES = ("run.log", "scene.yaml", "summary.json", "checkpoint.h5", "failed_checkpoint.h5")


def _stems_of(name: str):
    stem = os.path.splitext(name)[0]
    return (f"{stem}.h5", f"{stem}.xdmf")


def _previous_result(directory: Path):
    """The result files named by the output.path of the scene.yaml a previous run left."""
    try:
        import yaml

        old = yaml.safe_load((directory / "scene.yaml").read_text(encoding="utf-8"))
        name = old["output"]["path"]
    except Exception:  # no, or an unreadable, previous scene: only the default names count
        return ()
    if not isinstance(name, str) or "/" in name or name.startswith("."):
        return ()
    return _stems_of(name)


def run_files(directory: Path, output_name: str):
    """Sorted names of the entries of ``directory`` that a granpetsc run writes."""
    names = set(RUN_FILES) | set(_stems_of(output_name)) | set(_stems_of("result.h5"))
    names |= set(_previous_result(directory))
    found = []
    for entry in os.listdir(directory):
        base = entry
        if entry.startswith(".") and ".tmp-" in entry:  # an atomic write that never finished
            base = entry[1:].rsplit(".tmp-", 1)[0]
        if base in names:
            found.append(entry)
    return sorted(found)


class OutputDir:
    """OUTDIR of one run on communicator ``comm`` (mpi4py); see the module docstring."""

    def __init__(self, path, output_name="result.h5", comm=None):
        self.path = Path(path)
        self.output_name = output_name
        self.comm = comm
        self.created = []  # the directories open() made, deepest first
        self._fd = None
        self._before = set()

    # ------------------------------------------------------------------ collective helpers

    def _collective(self, fn):
        """Run ``fn`` on rank 0; re-raise its InputError on every rank."""
        rank = self.comm.rank if self.comm is not None else 0
        problem = None
        if rank == 0:
            try:
                fn()
            except InputError as exc:
                problem = exc
        if self.comm is not None and self.comm.size > 1:
            problem = self.comm.bcast(problem, root=0)
        if problem is not None:
            raise problem

    # ------------------------------------------------------------------ open / close

    def open(self, overwrite=False, resume=False):
        """Create, lock and check OUTDIR (InputError: nothing of it left behind); with
        ``resume`` a previous run's files stay (the run continues them)."""
        self._collective(lambda: self._open(overwrite, resume))
        return self

    def _open(self, overwrite, resume=False):
        where = str(self.path)
        fix = "Choose another directory with -o OUTDIR."
        if self.path.exists() and not self.path.is_dir():
            raise InputError(f"the output directory {where!r} exists and is not a directory. {fix}")
        try:
            missing = [p for p in (self.path, *self.path.parents) if not p.exists()]
            self.path.mkdir(parents=True, exist_ok=True)
            self.created = missing  # deepest first
        except OSError as exc:
            raise InputError(f"cannot create the output directory {where!r}: "
                             f"{exc.strerror or exc}. {fix}") from None
        try:
            self._lock()
        except InputError:
            self._remove_created()
            raise
        try:
            if not resume:
                self._check_files(overwrite)
        except InputError:
            self.release()
            raise
        self._before = set(os.listdir(self.path)) - {LOCK}

    def _lock(self):
        where = str(self.path)
        lock = self.path / LOCK
        for _ in range(10):
            try:
                fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise InputError(
                    f"cannot write into the output directory {where!r}: {exc.strerror or exc}. "
                    "Choose a directory you can write to with -o OUTDIR.") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = _read(lock)
                os.close(fd)
                raise InputError(
                    f"the output directory {where!r} is in use by another granpetsc run "
                    f"({holder or 'holder unknown'}). Wait for it to end, or choose another "
                    "directory with -o OUTDIR.") from None
            try:
                same = os.fstat(fd).st_ino == os.stat(lock).st_ino
            except FileNotFoundError:
                same = False
            if same:  # not a lock file its previous holder had just removed
                os.ftruncate(fd, 0)
                os.write(fd, f"pid {os.getpid()} on {socket.gethostname()}\n".encode())
                self._fd = fd
                return
            os.close(fd)
        raise InputError(f"could not lock the output directory {where!r}. Try again.")

    def _check_files(self, overwrite):
        found = run_files(self.path, self.output_name)
        if not found:
            return
        if not overwrite:
            shown = ", ".join(found[:8]) + (" ..." if len(found) > 8 else "")
            raise InputError(
                f"the output directory {str(self.path)!r} holds another run's files ({shown}); "
                "they would be mixed with this run's. Choose another directory with -o OUTDIR, or "
                "add --overwrite to delete them first.")
        for name in found:
            target = self.path / name
            try:
                if target.is_dir() and not target.is_symlink():
                    shutil.rmtree(target)
                else:
                    target.unlink()
            except OSError as exc:
                raise InputError(f"--overwrite could not delete {str(target)!r}: "
                                 f"{exc.strerror or exc}.") from None

    def release(self):
        """Drop the lock (rank 0) and delete the lock file."""
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.path / LOCK)
        os.close(self._fd)
        self._fd = None

    def discard(self):
        """Delete what this run added to OUTDIR (and OUTDIR if it created it); then release."""
        if self._fd is not None:
            for name in set(os.listdir(self.path)) - self._before - {LOCK}:
                target = self.path / name
                with contextlib.suppress(OSError):
                    if target.is_dir() and not target.is_symlink():
                        shutil.rmtree(target)
                    else:
                        target.unlink()
        self.release()
        self._remove_created()

    def _remove_created(self):
        for directory in self.created:
            try:
                directory.rmdir()  # only if empty
            except OSError:
                break
        self.created = []


def _read(path) -> str:
    try:
        return Path(path).read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError):
        return ""


def write_summary(scene, summary, comm, wall_time_s, outdir) -> dict:
    """Complete a model's ``summary`` with the keys every summary.json has (DESIGN §11: model,
    closure, ranks, wall_time_s) where the model left them out, write OUTDIR/summary.json and the
    default PNGs (:mod:`granpetsc.plot`) on rank 0, and return it."""
    summary = dict(summary or {})
    summary.setdefault("model", scene.model_name)
    summary.setdefault("closure", scene.closure.name if scene.closure is not None else None)
    summary.setdefault("ranks", comm.size)
    summary.setdefault("wall_time_s", wall_time_s)
    if comm.rank == 0:
        from granpetsc.io.atomic import write_json
        from granpetsc.plot import run_default_plots

        write_json(Path(outdir) / "summary.json", summary)
        run_default_plots(scene, outdir)
    return summary
