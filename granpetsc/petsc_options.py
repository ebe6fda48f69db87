"""PETSc options: command line > scene ``numerics.petsc`` > code defaults (DESIGN §4).

The command line reaches PETSc through ``petsc4py.init``; everything here only fills options that
are not set yet, so the command line always wins.  ``petsc4py.PETSc`` is imported lazily, after the
CLI has called ``petsc4py.init``.
"""

from __future__ import annotations

import math
import os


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
RUN_OPTIONS = {"-o": 1, "--outdir": 1, "--set": 1, "--overwrite": 0, "--resume": 0, "-h": 0,
               "--help": 0}
#: Options of ``granpetsc check``.
CHECK_OPTIONS = {"--set": 1, "--dump": 0, "-h": 0, "--help": 0}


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


# ----------------------------------------------------------------------------- validation

#: Options naming a PETSc type, checked by setting that type on a throwaway object of the class.
TYPE_OPTIONS = {"ts_type": "TS", "snes_type": "SNES", "ksp_type": "KSP", "pc_type": "PC"}
#: Options naming a type petsc4py 3.18 has no object for: PETSc 3.18's built-in names.
NAMED_VALUES = {
    "snes_linesearch_type": ("basic", "bt", "l2", "cp", "nleqerr", "shell"),
    "ts_adapt_type": ("none", "basic", "dsp", "cfl", "glee", "history"),
}
def _real(what, closed=False, high=None):
    """A real > 0 (``closed``: >= 0), at most ``high``."""
    return ("real", 0.0, closed, high, what)


def _int(what, low, high=None):
    """An integer >= ``low`` (-1 where PETSc reads it as "unlimited"), at most ``high``."""
    return ("int", low, True, high, what)


#: Numeric options: (kind, lower bound, lower bound included, upper bound or None, what it is).
NUMERIC_OPTIONS = {
    "ts_adapt_dt_max": _real("largest time step"),
    "ts_adapt_dt_min": _real("smallest time step"),
    "ts_dt": _real("initial time step"),
    "ts_max_time": _real("end time"),
    "ts_rtol": _real("relative error tolerance of the time step", closed=True),
    "ts_atol": _real("absolute error tolerance of the time step", closed=True),
    "ts_adapt_safety": _real("step-size safety factor", high=1.0),
    "ts_adapt_reject_safety": _real("safety factor after a rejected step", high=1.0),
    "ts_max_steps": _int("maximum number of time steps", low=0),
    "ts_max_reject": _int("rejected steps allowed per step, -1 unlimited", low=-1),
    "ts_max_snes_failures": _int("nonlinear failures allowed, -1 unlimited", low=-1),
    "ts_bdf_order": _int("BDF order", low=1, high=6),
    "snes_rtol": _real("relative residual tolerance", closed=True),
    "snes_atol": _real("absolute residual tolerance", closed=True),
    "snes_stol": _real("step-length tolerance", closed=True),
    "snes_max_it": _int("maximum Newton iterations", low=0),
    "snes_max_funcs": _int("maximum residual evaluations, -1 unlimited", low=-1),
    "snes_max_fail": _int("nonlinear failures allowed", low=1),
    "snes_max_linear_solve_fail": _int("linear-solve failures allowed", low=1),
    "snes_lag_jacobian": ("lag", None, True, None, "Jacobian lag"),
    "snes_lag_preconditioner": ("lag", None, True, None, "preconditioner lag"),
    "snes_linesearch_damping": _real("line-search damping"),
    "snes_linesearch_maxstep": _real("line-search maximum step"),
    "ksp_rtol": _real("relative linear tolerance", closed=True, high=1.0),
    "ksp_atol": _real("absolute linear tolerance", closed=True),
    "ksp_divtol": _real("linear divergence tolerance"),
    "ksp_max_it": _int("maximum linear iterations", low=0),
    "ksp_gmres_restart": _int("GMRES restart length", low=1),
    "pc_factor_levels": _int("ILU fill levels", low=0),
    "pc_asm_overlap": _int("ASM overlap", low=0),
    "pc_factor_shift_amount": _real("factor shift", closed=True),
}
#: Values PETSc reads as "use the default" for a numeric option.
_DEFAULT_WORDS = {"default", "petsc_default", "decide", "petsc_decide", "determine",
                  "petsc_determine"}


def parse_args(petsc_args):
    """Command-line PETSc words -> [(name without '-', value string)] (a flag's value is "")."""
    out = []
    words = list(petsc_args)
    i = 0
    while i < len(words):
        name = option_name(words[i])
        value = ""
        if i + 1 < len(words) and (not words[i + 1].startswith("-") or _is_number(words[i + 1])):
            value = words[i + 1]
            i += 1
        out.append((name, value))
        i += 1
    return out


def _shown(value: str) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "...'"


def petsc(argv=()):
    """The petsc4py.PETSc module, initialised once (with ``argv`` if this is the first call): the
    checks that need PETSc call it, so a process that validates scenes without them (the
    parent of a local sweep) never starts MPI and PETSc (≈0.4 s)."""
    import sys

    if "petsc4py.PETSc" not in sys.modules:
        from granpetsc.cli import _import_parallel_stack

        petsc4py, _ = _import_parallel_stack()
        petsc4py.init([os.environ.get("GRANPETSC_PROG", "granpetsc"), *argv])
    from petsc4py import PETSc

    return PETSc


class _PETScOnFirstUse:
    """Stands for the ``petsc4py.PETSc`` module and imports it (:func:`petsc`) on the first
    attribute read: the modules of the continuum models bind ``PETSc`` from here, so that
    importing a model class (as validating a scene does) starts neither MPI nor PETSc."""

    __slots__ = ()
    _module = None

    def __getattr__(self, name):
        module = _PETScOnFirstUse._module
        if module is None:
            module = _PETScOnFirstUse._module = petsc()
        return getattr(module, name)

    def __repr__(self):
        return "<petsc4py.PETSc, imported on first use>"


#: ``petsc4py.PETSc``, imported on first use (see :class:`_PETScOnFirstUse`).
PETSc = _PETScOnFirstUse()


def _check_type(name, value, where):
    PETSc = petsc()
    if name in TYPE_OPTIONS:
        cls = getattr(PETSc, TYPE_OPTIONS[name])
        obj = cls().create(PETSc.COMM_SELF)
        try:
            obj.setType(value)
            return None
        except PETSc.Error:
            pass
        finally:
            obj.destroy()
        known = sorted({v for k, v in vars(cls.Type).items() if not k.startswith("_")
                        and isinstance(v, str)})
    else:
        known = NAMED_VALUES[name]
        if value in known:
            return None
    return (f"PETSc option -{name}{where}: unknown or unavailable {name.replace('_type', '')} "
            f"type {_shown(value)}. PETSc's built-in types are: {', '.join(known)}.")


def _check_number(name, value, where):
    kind, low, inclusive, high, what = NUMERIC_OPTIONS[name]
    text = value.strip()
    if text.lower() in _DEFAULT_WORDS:
        return None
    try:
        number = float(text) if kind == "real" else int(text)
    except ValueError:
        number = None
    if kind == "real" and number is not None and not math.isfinite(number):
        number = None
    if number is None:
        noun = "a finite number" if kind == "real" else "an integer"
        return f"PETSc option -{name}{where} must be {noun} ({what}), got {_shown(value)}."
    if kind == "lag":
        if number in (-2, -1) or number >= 1:
            return None
        return (f"PETSc option -{name}{where} must be -2 (never), -1 (only once) or >= 1 "
                f"({what}), got {number}.")
    bad_low = low is not None and (number < low if inclusive else number <= low)
    bad_high = high is not None and number > high
    if bad_low or bad_high:
        parts = []
        if low is not None:
            parts.append(f"{'>=' if inclusive else '>'} {low:g}")
        if high is not None:
            parts.append(f"<= {high:g}")
        return (f"PETSc option -{name}{where} must be {' and '.join(parts)} ({what}), "
                f"got {_shown(value)}.")
    return None


def validate_options(scene_options=None, petsc_args=()):
    """Check the values of known PETSc options from the scene's ``numerics.petsc`` mapping and the
    command line (PETSc must be initialised); InputError naming the first bad one.

    Types (``ts_type``, ``snes_type``, ``ksp_type``, ``pc_type``) are set on throwaway objects, so
    any type this PETSc build knows passes; numeric options are checked for kind and range
    (:data:`NUMERIC_OPTIONS`).  Unknown option names are not errors here (PETSc may read options
    of objects granpetsc does not know); :func:`unused_options` reports them after a run.
    """
    from granpetsc.errors import InputError

    items = [(option_name(k), option_value(v), "") for k, v in (scene_options or {}).items()]
    items += [(n, v, " (command line)") for n, v in parse_args(petsc_args)]
    for name, value, where in items:
        problem = None
        if name in TYPE_OPTIONS or name in NAMED_VALUES:
            problem = _check_type(name, value, where)
        elif name in NUMERIC_OPTIONS:
            problem = _check_number(name, value, where)
        if problem:
            key = None if where else f"numerics.petsc.{name}"
            raise InputError(problem + " Fix the value or drop the option.", key=key)


def _petsc_library():
    """ctypes handle of the libpetsc this process loaded (None if it cannot be found)."""
    import ctypes
    import re

    try:
        with open("/proc/self/maps", encoding="utf-8") as fh:
            paths = sorted(set(re.findall(r"(/\S*/libpetsc\S*\.so[.\d]*)", fh.read())))
    except OSError:
        paths = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
            lib.PetscOptionsUsed.argtypes = [ctypes.c_void_p, ctypes.c_char_p,
                                             ctypes.POINTER(ctypes.c_int)]
            return lib
        except (OSError, AttributeError):
            continue
    return None


def unused_options(names):
    """The option names (without '-') among ``names`` that PETSc has not read; None if this
    cannot be told (libpetsc not found)."""
    import ctypes

    lib = _petsc_library()
    if lib is None:
        return None
    unused = []
    for name in names:
        flag = ctypes.c_int(0)
        if lib.PetscOptionsUsed(None, option_name(name).encode(), ctypes.byref(flag)) != 0:
            return None
        if not flag.value and option_name(name) not in unused:
            unused.append(option_name(name))
    return unused
