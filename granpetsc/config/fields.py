"""Checks of scene values shared by the core's sections and the plugins' own (DESIGN §4).

Each takes the raw value, its dotted ``key`` in the scene and a short ``what`` for the message,
and returns the validated value or raises :class:`~granpetsc.errors.InputError` naming the key
and what is allowed. A model plugin that declares a scene section (entry-point group
``granpetsc.sections``) validates it with these.
"""

from __future__ import annotations

import difflib
import math
import numbers

from granpetsc.errors import InputError, shorten

from .units import _show, parse_length


def join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else str(name)


def mapping(value, key: str, what: str) -> dict:
    if not isinstance(value, dict):
        where = f"'{key}'" if key else "the top level of a scene file"
        raise InputError(
            f"{where} must be a mapping of {what}, got {_show(value)}. "
            "Write it as indented 'key: value' lines or as a flow mapping {key: value, ...}.",
            key=key or None,
        )
    return value


def check_keys(d: dict, prefix: str, allowed, required=(), where=None) -> None:
    where = where or (f"'{prefix}'" if prefix else "the top level")
    for k in d:
        if not isinstance(k, str):
            raise InputError(
                f"keys must be strings, got {_show(k)} in {where}", key=prefix or None
            )
        if k not in allowed:
            close = difflib.get_close_matches(k, list(allowed), n=1, cutoff=0.6)
            hint = f" Did you mean {close[0]!r}?" if close else ""
            raise InputError(
                f"unknown key {shorten(k)} in {where}.{hint} Allowed keys: {', '.join(allowed)}.",
                key=join(prefix, k),
            )
    for k in required:
        if k not in d:
            raise InputError(
                f"missing required key {k!r} in {where}. Allowed keys: {', '.join(allowed)}.",
                key=join(prefix, k),
            )


def number(value, key: str, what: str, *, minimum=None, exclusive=True, maximum=None, null=False):
    """A finite real (bool is not a number) in the given range, as float; None if ``null`` allows."""
    if value is None and null:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        extra = " or null" if null else ""
        raise InputError(f"expected a number{extra} ({what}), got {_show(value)}.", key=key)
    value = float(value)
    if not math.isfinite(value):
        raise InputError(f"must be a finite number ({what}), got {value!r}.", key=key)
    check_range(value, key, what, minimum, exclusive, maximum)
    return value


def check_range(value, key, what, minimum, exclusive, maximum):
    if minimum is not None:
        bad = value <= minimum if exclusive else value < minimum
        if bad:
            op = ">" if exclusive else ">="
            raise InputError(f"must be {op} {minimum:g} ({what}), got {value!r}.", key=key)
    if maximum is not None and value > maximum:
        raise InputError(f"must be <= {maximum:g} ({what}), got {value!r}.", key=key)


def integer(value, key: str, what: str, *, minimum=1):
    """An integer >= ``minimum`` (integral floats such as 1e3 are accepted)."""
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"expected an integer ({what}), got {_show(value)}.", key=key)
    value = int(value)
    if value < minimum:
        raise InputError(f"must be an integer >= {minimum} ({what}), got {value}.", key=key)
    return value


#: Largest length a scene may give [m]: larger ones are typos (and overflow d³ near 1e103 m).
MAX_LENGTH = 1.0e3
#: Most output phases per cycle (each one keeps a copy of the fields in memory).
MAX_OUTPUT_PHASES = 1000
#: Names a run writes itself; output.path may not take them (its stem is used for .h5 and .xdmf).
RESERVED_OUTPUT_STEMS = ("checkpoint", "failed_checkpoint", "summary", "scene", "run")


def length(value, key: str, what: str, diameter=None) -> float:
    value = parse_length(value, key, diameter)
    if value <= 0.0:
        raise InputError(f"must be a positive length ({what}), got {value!r} m.", key=key)
    if value > MAX_LENGTH:
        raise InputError(
            f"{value:g} m is not a plausible {what}: lengths above {MAX_LENGTH:g} m are refused "
            "(check the units: a bare number is in metres).", key=key)
    return value


def restitution(value, key: str, what="coefficient of restitution") -> float:
    value = number(value, key, f"{what}, 0 < e <= 1")
    if not (0.0 < value <= 1.0):
        raise InputError(
            f"a {what} must satisfy 0 < e <= 1 (1 is elastic), got {value!r}.", key=key
        )
    return value


def boolean(value, key: str, what: str) -> bool:
    if not isinstance(value, bool):
        raise InputError(f"expected true or false ({what}), got {_show(value)}.", key=key)
    return value


def string(value, key: str, what: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise InputError(f"expected a non-empty string ({what}), got {_show(value)}.", key=key)
    return value.strip()
