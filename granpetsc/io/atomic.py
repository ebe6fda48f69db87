"""Atomic file writes: a crash never leaves a half-written file under the final name.

Everything is written to a temporary file in the destination directory, fsync'ed, then renamed
over the final name with :func:`os.replace` (atomic on POSIX), and the directory fsync'ed (the
rename made durable). Within :func:`synced_together` the files of one output (a run's last
checkpoint, result.h5 and result.xdmf) are fsync'ed together at the end of the block,
concurrently, which the file system commits as one (ext4 here: three fresh 130 kB files took
0.5–3 ms against 1.4–15 ms one after the other, under the load of other jobs), then renamed,
with one directory fsync. Serial: call from one rank only.
"""

import contextlib
import json
import math
import os
import threading
from pathlib import Path

import numpy as np


def _fsync_path(path):
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(directory):
    try:
        _fsync_path(directory)
    except OSError:  # not every platform/filesystem allows fsync on a directory
        pass


def _fsync_all(paths):
    """fsync every path, concurrently (one thread per path but the last); the first error."""
    errors = []

    def sync(path):
        try:
            _fsync_path(path)
        except OSError as exc:
            errors.append(exc)

    threads = [threading.Thread(target=sync, args=(p,)) for p in paths[:-1]]
    for thread in threads:
        thread.start()
    if paths:
        sync(paths[-1])
    for thread in threads:
        thread.join()
    if errors:
        raise errors[0]


#: (temporary, final path) pairs of the open :func:`synced_together` block (None: outside one)
_pending = None


@contextlib.contextmanager
def synced_together():
    """Within the block, :func:`atomic_output` leaves each file under its temporary name; at the
    end of the block all are fsync'ed concurrently, renamed in the order written and each
    directory fsync'ed once. On an exception in the block (or in the fsyncs) every temporary is
    deleted and none renamed: the old files stay. A nested block joins the outer one."""
    global _pending
    if _pending is not None:
        yield
        return
    _pending = pending = []
    try:
        yield
        _fsync_all([tmp for tmp, _ in pending])
        for tmp, path in pending:
            os.replace(tmp, path)
        for directory in dict.fromkeys(path.parent for _, path in pending):
            _fsync_dir(directory)
    except BaseException:
        for tmp, _ in pending:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise
    finally:
        _pending = None


@contextlib.contextmanager
def atomic_output(path):
    """Yield a temporary path beside ``path`` (``.<name>.tmp-<pid>``); on success fsync it and
    ``os.replace`` it to ``path`` (within :func:`synced_together`: at the end of that block);
    on exception delete it and re-raise.

    The caller must have closed the temporary file before the ``with`` block ends.
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    tmp = directory / f".{path.name}.tmp-{os.getpid()}"
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"atomic_output: nothing was written to {tmp}")
        if _pending is not None:
            if all(t != tmp for t, _ in _pending):   # a path written twice: renamed once
                _pending.append((tmp, directory / path.name))
            return
        _fsync_path(tmp)
        os.replace(tmp, path)
        _fsync_dir(directory)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text, encoding="utf-8"):
    """Write ``text`` to ``path`` atomically (:func:`atomic_output` fsyncs it)."""
    with atomic_output(path) as tmp:
        with open(tmp, "w", encoding=encoding) as fh:
            fh.write(text)


def to_builtin(obj, nan=None):
    """Convert numpy scalars/arrays, tuples, sets and paths to plain Python for JSON/YAML.

    Mapping keys become strings, a set a list sorted by ``repr`` (the same for equal sets).
    Non-finite floats are replaced by ``nan`` (default None → JSON null) unless ``nan`` is ``"keep"``.
    """

    def conv(o):
        if isinstance(o, dict):
            return {str(k): conv(v) for k, v in o.items()}
        if isinstance(o, (set, frozenset)):
            return sorted((conv(v) for v in o), key=repr)
        if isinstance(o, (list, tuple)):
            return [conv(v) for v in o]
        if isinstance(o, np.ndarray):
            return conv(o.tolist())
        if isinstance(o, np.generic):
            return conv(o.item())
        if isinstance(o, os.PathLike):
            return os.fspath(o)
        if isinstance(o, float) and not math.isfinite(o):
            return o if nan == "keep" else nan
        return o

    return conv(obj)


def write_json(path, obj):
    """Write ``obj`` as strict JSON (indent 2) atomically; numpy converted, NaN/inf → null."""
    text = json.dumps(to_builtin(obj), indent=2, allow_nan=False) + "\n"
    atomic_write_text(path, text)


def write_yaml(path, mapping):
    """Write ``mapping`` as block-style YAML atomically (key order kept; numpy converted)."""
    import yaml

    text = yaml.safe_dump(
        to_builtin(mapping, nan="keep"), sort_keys=False, default_flow_style=False, allow_unicode=True
    )
    atomic_write_text(path, text)
