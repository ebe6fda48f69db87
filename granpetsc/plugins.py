"""Entry-point registry of granpetsc plugins (DESIGN §2, §11).

Groups: ``granpetsc.closures``, ``granpetsc.walls``, ``granpetsc.forcing``, ``granpetsc.models``,
and for model plugins' extras ``granpetsc.sections`` (a scene section: name → ``parse(raw,
grains)`` returning a value with ``to_dict()``) and ``granpetsc.commands`` (a ``granpetsc``
subcommand: name → an object with ``help``, ``description``, ``add_arguments(parser)`` and
``run(args, echo)``).
Built-in plugins register through the same groups as third-party ones (``pyproject.toml``).
The registry is lazy: listing never imports a plugin module; :func:`load` imports only the one named.
Each group's entry points are read once per process (a scan of every installed distribution costs
~4 ms, and a run looks plugins up a dozen times); :func:`refresh` reads them again, for code that
installs or removes plugins while it runs.

>>> Closure = load("granpetsc.closures", "jenkins_richman")   # doctest: +SKIP
>>> load("granpetsc.closures", MyClosure) is MyClosure        # classes pass through  # doctest: +SKIP
"""

from __future__ import annotations

import difflib
import importlib
import importlib.metadata as metadata
import warnings

from granpetsc.errors import InputError, shorten

#: Every entry-point group granpetsc reads, in display order.
GROUPS = ("granpetsc.models", "granpetsc.closures", "granpetsc.walls", "granpetsc.forcing",
          "granpetsc.sections", "granpetsc.scene_layouts", "granpetsc.commands")

_KIND = {
    "granpetsc.models": "model",
    "granpetsc.closures": "closure",
    "granpetsc.walls": "wall model",
    "granpetsc.forcing": "forcing",
    "granpetsc.sections": "scene section",
    "granpetsc.scene_layouts": "scene layout",
    "granpetsc.commands": "command",
}

# Duplicates already warned about, so each conflict warns once per process.
_warned: set[tuple[str, str]] = set()
# {group: {name: EntryPoint}} of the groups read so far (see refresh()).
_table: dict[str, dict[str, metadata.EntryPoint]] = {}


class PluginDuplicateWarning(UserWarning):
    """Two installed distributions register the same plugin name in one group."""


def _check_group(group):
    if group not in GROUPS:
        raise InputError(f"unknown plugin group {group!r}; the groups are: {', '.join(GROUPS)}")


def _dist_name(ep):
    dist = getattr(ep, "dist", None)
    return dist.name if dist is not None else "?"


def available(group: str) -> dict[str, metadata.EntryPoint]:
    """Installed plugins of ``group`` as {name: EntryPoint}; imports no plugin module.

    Read from the installed distributions at the first call per group and process (see
    :func:`refresh`). When two entry points share a name the first one found wins and a
    :class:`PluginDuplicateWarning` names both.
    """
    _check_group(group)
    found = _table.get(group)
    if found is None:
        found = _table[group] = _read(group)
    return dict(found)


def refresh() -> None:
    """Forget the entry points read so far: the next lookup of each group reads the installed
    distributions again (after installing or removing a plugin package in this process)."""
    _table.clear()
    importlib.invalidate_caches()


def _read(group):
    """{name: EntryPoint} of ``group`` from the installed distributions, sorted by name."""
    found: dict[str, metadata.EntryPoint] = {}
    for ep in metadata.entry_points(group=group):
        first = found.get(ep.name)
        if first is None:
            found[ep.name] = ep
            continue
        if first.value == ep.value and _dist_name(first) == _dist_name(ep):
            continue  # the same distribution seen twice on sys.path
        tag = (group, ep.name)
        if tag not in _warned:
            _warned.add(tag)
            warnings.warn(
                f"plugin name {ep.name!r} in group {group} is registered twice: "
                f"{first.value} (distribution {_dist_name(first)}) and {ep.value} "
                f"(distribution {_dist_name(ep)}); using {first.value}",
                PluginDuplicateWarning,
                stacklevel=3,
            )
    return dict(sorted(found.items()))


def names(group: str) -> list[str]:
    """Sorted names of the installed plugins of ``group`` (no imports)."""
    return list(available(group))


def _import_target(target: str):
    """Import ``"module:object"`` (object may be dotted)."""
    module_name, _, attr = target.partition(":")
    obj = importlib.import_module(module_name)
    for part in attr.split(".") if attr else ():
        obj = getattr(obj, part)
    return obj


def refuse_import_path(group: str, name: str, key=None):
    """Raise InputError for a ``module:object`` plugin string (only entry-point names are loaded)."""
    _check_group(group)
    installed = ", ".join(available(group)) or "(none installed)"
    raise InputError(
        f"{shorten(name)} is a Python import path (module:object); a scene names plugins only by "
        f"their registered names, so that a scene file cannot make granpetsc import and run "
        f"arbitrary code. Installed {group} plugins: {installed}. To use your own class, register "
        f"it as an entry point of the group {group} in its package's pyproject.toml (run "
        "`granpetsc plugins` to list them), or pass the class itself from Python.",
        key=key,
    )


def load(group: str, name_or_class):
    """The plugin class (or callable) ``name_or_class`` of ``group``.

    A class or other non-string object is returned unchanged (tests, notebooks).  A string is an
    installed plugin name (an entry point of ``group``); ``"package.module:Object"`` is refused:
    a scene file must not make granpetsc import arbitrary code.
    Raises :class:`~granpetsc.errors.InputError` for an unknown name (the message lists the
    installed names), a ``module:object`` string, or a plugin whose import fails (the message
    names ``module:object`` and the import error).
    """
    if not isinstance(name_or_class, str):
        return name_or_class
    name = name_or_class.strip()
    kind = _KIND.get(group, "plugin")
    if ":" in name:
        refuse_import_path(group, name)
    eps = available(group)
    if name not in eps:
        installed = ", ".join(eps) or "(none installed)"
        close = difflib.get_close_matches(name, list(eps), n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise InputError(
            f"unknown {kind} {shorten(name)}. Installed {group} plugins: {installed}.{hint} "
            "Plugins are registered as entry points of that group by an installed package "
            "(run `granpetsc plugins` to list them)."
        )
    target = eps[name].value
    try:
        return _import_target(target)
    except Exception as exc:  # any failure while importing a plugin is the plugin's fault
        raise InputError(
            f"the {kind} plugin {name!r} ({target}) could not be imported: "
            f"{type(exc).__name__}: {exc}. Reinstall or fix the package that provides it "
            "(`granpetsc plugins` shows which distribution that is)."
        ) from exc


def describe(groups=GROUPS) -> list[tuple[str, str, str, str, str]]:
    """Rows (group, name, "module:object", distribution, version) of every installed plugin.

    Imports no plugin module.
    """
    rows = []
    for group in groups:
        for name, ep in available(group).items():
            dist = getattr(ep, "dist", None)
            rows.append(
                (
                    group,
                    name,
                    ep.value,
                    dist.name if dist is not None else "?",
                    dist.version if dist is not None else "?",
                )
            )
    return rows
