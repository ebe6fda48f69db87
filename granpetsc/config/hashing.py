"""The hash by which a checkpoint knows the scene that wrote it (``run --resume`` refuses the
checkpoint of another scene): every model's checkpoints use it, so it needs no solver stack."""

from __future__ import annotations

import hashlib
import json

#: Scene keys a resumed run may change: they do not enter the hash.
UNHASHED = (("output", "checkpoint_interval_s"), ("numerics", "wall_time_limit_s"))


def hashed_scene(scene) -> dict:
    """``scene.to_dict()`` without the :data:`UNHASHED` keys."""
    d = scene.to_dict()
    for section, key in UNHASHED:
        if isinstance(d.get(section), dict):
            d[section] = {k: v for k, v in d[section].items() if k != key}
    return d


def scene_hash(scene) -> str:
    """SHA-256 of the resolved scene (:func:`hashed_scene`) as canonical JSON
    (:func:`~granpetsc.io.atomic.to_builtin`: string keys, sorted sets; sorted keys): 7 µs
    against 0.14 ms for its YAML text (a steady column scene, fastest of 300), a cost every run
    pays."""
    from granpetsc.io.atomic import to_builtin

    text = json.dumps(to_builtin(hashed_scene(scene), nan="keep"), sort_keys=True,
                      separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def yaml_scene_hash(scene) -> str:
    """The scene hash of kinetic_rz checkpoints before version 4: SHA-256 of the YAML text."""
    from granpetsc.config.yamlio import dump_yaml

    return hashlib.sha256(dump_yaml(hashed_scene(scene)).encode("utf-8")).hexdigest()


def check_scene_hash(path, recorded, want, unhashed_fix=None) -> None:
    """The InputError of ``run --resume`` unless the scene hash ``recorded`` in the checkpoint
    ``path`` is ``want`` (this scene's); ``recorded`` None (a checkpoint of a granpetsc that
    wrote none) is refused with ``unhashed_fix``, how to continue it instead."""
    if recorded == want:
        return
    from granpetsc.errors import InputError

    if recorded is None:
        raise InputError(f"--resume: the checkpoint {str(path)!r} has no scene hash (an older "
                         f"granpetsc wrote it): {unhashed_fix}")
    free = " and ".join(".".join(key) for key in UNHASHED)
    raise InputError(
        f"--resume: the checkpoint {str(path)!r} was written by a run of another scene (its "
        f"scene hash {str(recorded)[:12]}… differs from this scene's {want[:12]}…; every key "
        f"counts except {free}). Resume with the scene and --set options of the run that wrote "
        f"it (OUTDIR/scene.yaml is its resolved scene), or start this scene afresh in another "
        f"directory.")
