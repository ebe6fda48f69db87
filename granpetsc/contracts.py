"""What the core asks of plugins, beyond their documented methods (DESIGN §3).

A wall plugin's ``velocity_condition`` is one of :class:`VelocityCondition`'s values; anything
else is an input error, never silently a slip wall.
"""

import enum

from granpetsc.errors import InputError


class VelocityCondition(enum.Enum):
    """A wall's tangential velocity condition; ``reflection`` is the sign of its ghost velocity."""

    NO_SLIP = "no_slip"
    SLIP = "slip"

    @property
    def reflection(self):
        return -1.0 if self is VelocityCondition.NO_SLIP else 1.0


def velocity_condition(wall, name):
    """The validated :class:`VelocityCondition` of wall plugin ``wall`` at ``walls.<name>``."""
    value = getattr(wall, "velocity_condition", None)
    try:
        return VelocityCondition(value)
    except ValueError:
        known = ", ".join(repr(c.value) for c in VelocityCondition)
        raise InputError(
            f"the wall plugin {type(wall).__name__} gives velocity_condition = {str(value)[:200]!r}, "
            f"which is none of {known}: set the plugin's velocity_condition attribute to one of them.",
            key=f"walls.{name}") from None
