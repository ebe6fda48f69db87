"""Atomic file writes: a crash never leaves a half-written file under the final name.

Everything is written to a temporary file in the destination directory, fsync'ed, then renamed over
the final name with :func:`os.replace` (atomic on POSIX).  Serial: call from one rank only.
"""

import contextlib
import json
import math
import os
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


@contextlib.contextmanager
def atomic_output(path):
    """Yield a temporary path beside ``path`` (``.<name>.tmp-<pid>``); on success fsync it and
    ``os.replace`` it to ``path``; on exception delete it and re-raise.

    The caller must have closed the temporary file before the ``with`` block ends.
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    tmp = directory / f".{path.name}.tmp-{os.getpid()}"
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"atomic_output: nothing was written to {tmp}")
        _fsync_path(tmp)
        os.replace(tmp, path)
        _fsync_dir(directory)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text, encoding="utf-8"):
    """Write ``text`` to ``path`` atomically."""
    with atomic_output(path) as tmp:
        with open(tmp, "w", encoding=encoding) as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())


def to_builtin(obj, nan=None):
    """Convert numpy scalars/arrays, tuples, sets and paths to plain Python for JSON/YAML.

    Non-finite floats are replaced by ``nan`` (default None → JSON null) unless ``nan`` is ``"keep"``.
    """

    def conv(o):
        if isinstance(o, dict):
            return {str(k): conv(v) for k, v in o.items()}
        if isinstance(o, (list, tuple, set, frozenset)):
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
