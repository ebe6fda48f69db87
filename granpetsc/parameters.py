"""Validation of plugin parameters: raise :class:`granpetsc.errors.ParameterError` naming the key.

Plugins call these in their constructors; the config layer adds the scene path to the message.
"""

import math
import numbers

import numpy as np

from granpetsc.errors import ParameterError


def positive_finite(name, value, what):
    """``value`` as a float > 0 and finite; ``what`` says what it is (units) for the message."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(name, f"{name} must be a number ({what}), got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ParameterError(name, f"{name} must be a finite number > 0 ({what}), got {value!r}")
    return value


def restitution(value, name="restitution", symbol="e"):
    """A coefficient of restitution as a float in (0, 1]."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(name, f"{name} must be a number, got {value!r}")
    e = float(value)
    if not (0.0 < e <= 1.0):
        raise ParameterError(name, f"{name} must satisfy 0 < {symbol} <= 1, got {value!r}")
    return e


def unit_fraction(name, value, what, *, open_low, open_high):
    """``value`` as a float in [0, 1], the ends excluded where ``open_low``/``open_high``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(name, f"{name} must be a number ({what}), got {value!r}")
    v = float(value)
    above = v > 0.0 if open_low else v >= 0.0
    below = v < 1.0 if open_high else v <= 1.0
    if not (math.isfinite(v) and above and below):
        interval = ("(" if open_low else "[") + "0, 1" + (")" if open_high else "]")
        raise ParameterError(name, f"{name} must lie in {interval} ({what}), got {value!r}")
    return v


def velocity_condition(slip, name="slip"):
    """A wall's velocity condition from its ``slip`` flag: ``"slip"`` (free slip, no tangential
    stress) if true, ``"no_slip"`` if false."""
    if not isinstance(slip, (bool, np.bool_)):
        raise ParameterError(name, f"{name} must be true or false, got {slip!r}")
    return "slip" if slip else "no_slip"
