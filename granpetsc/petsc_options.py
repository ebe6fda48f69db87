"""PETSc options: command line > scene ``numerics.petsc`` > code defaults (DESIGN §4).

The command line reaches PETSc through ``petsc4py.init``; everything here only fills options that
are not set yet, so the command line always wins.  ``petsc4py.PETSc`` is imported lazily, after the
CLI has called ``petsc4py.init``.
"""

from __future__ import annotations

import math


def option_name(key: str) -> str:
    """``key`` without leading dashes (``"-ts_type"`` -> ``"ts_type"``)."""
    name = str(key).strip().lstrip("-")
    if not name:
        raise ValueError(f"empty PETSc option name {key!r}")
    return name


def option_value(value) -> str:
    """PETSc's string for ``value``: True/None -> "" (a flag), False -> "false", numbers via repr."""
    if value is True or value is None:
        return ""
    if value is False:
        return "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


def _options():
    from petsc4py import PETSc

    return PETSc.Options()


def is_set(key: str) -> bool:
    """Whether the PETSc option ``key`` is already in the options database."""
    return bool(_options().hasName(option_name(key)))


def set_default(key: str, value) -> bool:
    """Set PETSc option ``key`` (with or without '-') to ``value`` unless already set; True if set."""
    opts = _options()
    name = option_name(key)
    if opts.hasName(name):
        return False
    opts.setValue(name, option_value(value))
    return True


def apply_scene_options(mapping) -> list[str]:
    """Apply a scene's ``numerics.petsc`` mapping below the command line; returns the names set."""
    applied = []
    for key, value in (mapping or {}).items():
        if set_default(key, value):
            applied.append(option_name(key))
    return applied


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


#: Options of ``granpetsc run`` (number of values each takes); the default of :func:`split_petsc_args`.
RUN_OPTIONS = {"-o": 1, "--outdir": 1, "--set": 1, "-h": 0, "--help": 0}


def split_petsc_args(argv, own_options=None):
    """Split ``argv`` into (own arguments, PETSc arguments).

    ``own_options`` maps each option of the caller to how many values it takes (default
    :data:`RUN_OPTIONS`);
    ``--name=value`` forms are recognised.  Every other token that starts with a single '-' is a PETSc
    option; the token after it is its value unless it starts with '-' (negative numbers are values)
    or is a YAML file name (``*.yaml``/``*.yml``).  Tokens after ``--`` are all the caller's.
    Tokens starting with ``--`` that are not the caller's stay with the caller (argparse reports them).
    """
    own_options = dict(RUN_OPTIONS if own_options is None else own_options)
    own, petsc = [], []
    tokens = list(argv)
    i = 0
    while i < len(tokens):
        tok = tokens[i]
        if tok == "--":
            own.extend(tokens[i:])
            break
        name = tok.split("=", 1)[0] if tok.startswith("--") else tok
        if name in own_options:
            nvals = 0 if "=" in tok and tok.startswith("--") else own_options[name]
            own.extend(tokens[i : i + 1 + nvals])
            i += 1 + nvals
            continue
        if tok.startswith("-") and not tok.startswith("--") and len(tok) > 1 and not _is_number(tok):
            petsc.append(tok)
            nxt = tokens[i + 1] if i + 1 < len(tokens) else None
            if nxt is not None and (not nxt.startswith("-") or _is_number(nxt)) and not nxt.endswith(
                (".yaml", ".yml")
            ):
                petsc.append(nxt)
                i += 2
            else:
                i += 1
            continue
        own.append(tok)
        i += 1
    return own, petsc
