"""Length values in scene files: SI numbers [m] or strings such as ``"8d"``, ``"4.5 mm"``, ``"0.45 cm"``."""

from __future__ import annotations

import math
import numbers
import re

from granpetsc.errors import InputError, shorten

#: Length units accepted in strings, in metres per unit; ``d`` (grain diameter) is handled separately.
LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6}

_LENGTH_RE = re.compile(
    r"^\s*(?P<num>[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)\s*(?P<unit>[^\d\s.+-][^\s]*)?\s*$"
)

_HELP = (
    "Give a length as a number in metres (0.0045), or as a string with a unit: "
    "\"4.5 mm\", \"0.45 cm\", \"0.0045 m\", \"2200 um\", or a multiple of the grain diameter \"8d\"."
)


def parse_length(value, key: str, diameter: float | None = None) -> float:
    """``value`` as a length in metres; ``"<x>d"`` means x grain diameters ``diameter`` [m].

    Raises InputError at ``key`` for a non-length (bool, list, bad unit) or a non-finite number.
    ``diameter=None`` forbids the ``d`` unit (used for the grain diameter itself).
    """
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, str)):
        raise InputError(f"expected a length, got {_show(value)}. {_HELP}", key=key)
    if isinstance(value, numbers.Real):
        result = float(value)
    else:
        match = _LENGTH_RE.match(value)
        if not match:
            raise InputError(f"cannot read {shorten(value)} as a length. {_HELP}", key=key)
        number = float(match["num"])
        unit = match["unit"] or "m"
        if unit == "d":
            if diameter is None:
                raise InputError(
                    f"{shorten(value)}: the unit 'd' (grain diameter) cannot be used here; "
                    "give the grain diameter in metres or with a unit such as \"2.04 mm\".",
                    key=key,
                )
            result = number * diameter
        elif unit in LENGTH_UNITS:
            result = number * LENGTH_UNITS[unit]
        else:
            units = ", ".join([*LENGTH_UNITS, "d"])
            raise InputError(
                f"unknown length unit {shorten(unit)} in {shorten(value)}; allowed units: {units}. {_HELP}", key=key
            )
    if not math.isfinite(result):
        raise InputError(f"length must be finite, got {shorten(value)}. {_HELP}", key=key)
    return result


def _show(value) -> str:
    """Short description of a wrong-typed YAML value for error messages."""
    kind = {bool: "boolean", type(None): "null", list: "list", dict: "mapping", str: "string"}.get(
        type(value), type(value).__name__
    )
    return f"{kind} {shorten(value)}" if not isinstance(value, (list, dict)) else kind
