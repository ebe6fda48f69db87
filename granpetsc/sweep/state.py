"""What a sweep directory holds: the manifest and the state of each point (done / running / failed /
to do), read from the files the runs and the sweep driver leave (nothing is kept in memory).

- done: OUTDIR/summary.json is complete (written atomically at the end of a run, has ``status``)
  and OUTDIR/scene.yaml resolves to the point's scene hash;
- running: OUTDIR/.granpetsc.lock names a live process on this host (the lock is not touched);
- failed: the sweep driver recorded a failed attempt in OUTDIR/sweep_point.json;
- to do: anything else (never started, interrupted, or stopped at its ``numerics.wall_time_limit_s``:
  ``resumable`` when a checkpoint.h5 is there).
"""

from __future__ import annotations

import json
import os
import socket
from pathlib import Path

from granpetsc.errors import InputError

from .spec import MANIFEST

POINT_RECORD = "sweep_point.json"
STATES = ("done", "running", "failed", "todo")


def read_manifest(directory) -> dict:
    """The manifest a sweep wrote into ``directory``; InputError if there is none."""
    path = Path(directory) / MANIFEST
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{str(directory)!r} is not a sweep directory (no {MANIFEST}). Give the "
                         "directory a `granpetsc sweep SWEEP.yaml -o DIR` wrote into.") from None
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read {str(path)!r}: {exc}. Rerun the sweep to rewrite it.") from None


def write_manifest(directory, sweep) -> None:
    """Write DIR/sweep.json (atomically, only if it changed)."""
    from granpetsc.io.atomic import to_builtin, write_json

    path = Path(directory) / MANIFEST
    data = to_builtin(sweep.to_manifest())
    try:
        if json.loads(path.read_text(encoding="utf-8")) == data:
            return
    except (OSError, ValueError):
        pass
    write_json(path, data)


def _json(path):
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _lock_alive(outdir: Path) -> bool:
    try:
        text = (outdir / ".granpetsc.lock").read_text(encoding="utf-8").split()
    except OSError:
        return False
    # "pid N on HOST"
    if len(text) < 4 or text[0] != "pid" or not text[1].isdigit():
        return False
    if text[3] != socket.gethostname():
        return True  # another host's run: trust the lock file
    try:
        os.kill(int(text[1]), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def summary_complete(outdir: Path):
    """The summary of a finished run in ``outdir``, or None."""
    s = _json(outdir / "summary.json")
    return s if isinstance(s, dict) and "status" in s else None


def stopped_at_wall_limit(summary) -> bool:
    """Whether ``summary`` is that of a run ``numerics.wall_time_limit_s`` stopped (status
    truncated, resumable from its checkpoint): its point is still to do."""
    return (isinstance(summary, dict) and summary.get("status") == "truncated"
            and summary.get("truncated_by") == "wall_time_limit")


def scene_hash_of(outdir: Path):
    """The scene hash of OUTDIR/scene.yaml (None if missing or no longer valid)."""
    from granpetsc.config import load_scene

    from .spec import scene_hash

    if not (outdir / "scene.yaml").is_file():
        return None
    try:
        return scene_hash(load_scene(outdir / "scene.yaml"))
    except Exception:
        return None


def _scene_stamp(outdir: Path):
    try:
        st = (Path(outdir) / "scene.yaml").stat()
    except OSError:
        return None
    return [st.st_mtime_ns, st.st_size]


def _recorded_hash(outdir, record):
    """The hash the driver recorded for OUTDIR/scene.yaml, if that file has not changed since."""
    stamp = record.get("scene_stamp")
    if stamp and stamp == _scene_stamp(outdir):
        return record.get("scene_hash")
    return None


def point_state(directory, point_hash) -> tuple[str, dict]:
    """(state, details) of the point with scene hash ``point_hash`` under sweep dir ``directory``."""
    outdir = Path(directory) / point_hash
    info = {"dir": str(outdir), "resumable": (outdir / "checkpoint.h5").is_file()}
    if not outdir.is_dir():
        return "todo", info
    if _lock_alive(outdir):
        return "running", info
    record = _json(outdir / POINT_RECORD) or {}
    info["record"] = record
    summary = summary_complete(outdir)
    if summary is not None:
        if _recorded_hash(outdir, record) == point_hash or scene_hash_of(outdir) == point_hash:
            if stopped_at_wall_limit(summary):
                info["wall_limited"] = True
                return "todo", info
            info["summary"] = summary
            return "done", info
        info["stale"] = True
        return "todo", info
    if record.get("status") == "failed" and record.get("hash") == point_hash:
        return "failed", info
    return "todo", info


def write_record(outdir, point, status, **extra) -> None:
    """OUTDIR/sweep_point.json: the sweep driver's record of the point's last attempt."""
    from granpetsc.io.atomic import write_json

    previous = _json(Path(outdir) / POINT_RECORD) or {}
    record = {"index": point.index, "hash": point.hash, "values": point.values, "status": status,
              "attempts": int(previous.get("attempts", 0)) + 1, **extra}
    stamp = _scene_stamp(outdir)
    if stamp is not None:  # so that a later status check need not re-validate scene.yaml
        scene_hash = scene_hash_of(Path(outdir))
        if scene_hash is not None:
            record.update(scene_stamp=stamp, scene_hash=scene_hash)
    write_json(Path(outdir) / POINT_RECORD, record)


def states(directory, points) -> dict:
    """{index: (state, details)} of ``points`` (objects or manifest entries with hash/index)."""
    out = {}
    for p in points:
        h = p["hash"] if isinstance(p, dict) else p.hash
        i = p["index"] if isinstance(p, dict) else p.index
        out[i] = point_state(directory, h)
    return out
