"""The entry-point plugin registry (granpetsc.plugins) and `granpetsc plugins`."""

import importlib.metadata as metadata
import subprocess
import sys

import pytest

from granpetsc import plugins
from granpetsc.errors import InputError

BUILTINS = {
    "granpetsc.models": {"kinetic_rz"},
    "granpetsc.closures": {"jenkins_richman"},
    "granpetsc.walls": {"jenkins_louge", "adiabatic"},
    "granpetsc.forcing": {"sine", "none"},
}


def test_available_lists_builtins():
    for group, names in BUILTINS.items():
        eps = plugins.available(group)
        assert names <= set(eps), group
        assert all(isinstance(ep, metadata.EntryPoint) for ep in eps.values())
    assert plugins.available("granpetsc.walls")["adiabatic"].value == "granpetsc_walls.adiabatic:AdiabaticWall"
    assert plugins.names("granpetsc.forcing") == sorted(plugins.available("granpetsc.forcing"))


@pytest.mark.serial_only
def test_available_is_lazy_in_subprocess():
    code = (
        "import sys; from granpetsc import plugins; "
        "[plugins.available(g) for g in plugins.GROUPS]; plugins.describe(); "
        "print(sorted(m for m in sys.modules if m.startswith(('granpetsc_', 'granpetsc.hydro', 'petsc4py.PETSc'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_unknown_group():
    with pytest.raises(InputError, match="granpetsc.closures"):
        plugins.available("granpetsc.nonsense")


def test_load_by_name():
    cls = plugins.load("granpetsc.walls", "adiabatic")
    assert cls.__name__ == "AdiabaticWall"
    assert plugins.load("granpetsc.forcing", "sine").__name__ == "SineForcing"


def test_load_by_class_returns_it():
    class MyClosure:
        pass

    assert plugins.load("granpetsc.closures", MyClosure) is MyClosure
    fn = lambda **kw: kw  # noqa: E731
    assert plugins.load("granpetsc.forcing", fn) is fn


@pytest.mark.parametrize("group, target", [
    ("granpetsc.walls", "granpetsc_walls.jenkins_louge:JenkinsLougeWall"),
    ("granpetsc.models", "os:system"),
    ("granpetsc.models", "granpetsc_no_such_module:Model"),
])
def test_module_object_path_refused(group, target):
    """Issue 9 item 10: a scene names registered plugins only; module:attr is never imported."""
    with pytest.raises(InputError) as info:
        plugins.load(group, target)
    msg = str(info.value)
    assert "import path" in msg and "entry point" in msg
    assert "Error" not in msg  # refused before any import was tried
    assert ", ".join(plugins.names(group)) in msg


def test_unknown_name_lists_installed():
    with pytest.raises(InputError) as info:
        plugins.load("granpetsc.walls", "jenkins_lodge")
    msg = str(info.value)
    assert "'jenkins_lodge'" in msg
    assert "adiabatic" in msg and "jenkins_louge" in msg
    assert "Did you mean 'jenkins_louge'" in msg


@pytest.fixture
def add_entry_point(monkeypatch):
    """``add(group, name, value)`` makes importlib.metadata report one more entry point
    ``name = value`` in ``group`` and the registry read it (plugins.refresh()); the registry
    forgets it again after the test."""
    real = metadata.entry_points
    extra = []

    def fake(**kw):
        return list(real(**kw)) + [ep for ep in extra if ep.group == kw.get("group")]

    def add(group, name, value):
        extra.append(metadata.EntryPoint(name=name, value=value, group=group))
        monkeypatch.setattr(plugins.metadata, "entry_points", fake)
        plugins.refresh()

    yield add
    monkeypatch.undo()
    plugins.refresh()


def test_broken_plugin_names_entry_point(add_entry_point):
    add_entry_point("granpetsc.walls", "broken", "granpetsc_no_such_module:Thing")
    assert "broken" in plugins.available("granpetsc.walls")
    with pytest.raises(InputError) as info:
        plugins.load("granpetsc.walls", "broken")
    msg = str(info.value)
    assert "granpetsc_no_such_module:Thing" in msg and "ModuleNotFoundError" in msg


def test_missing_object_in_module(add_entry_point):
    add_entry_point("granpetsc.walls", "ghost", "granpetsc_walls.adiabatic:NoSuchWall")
    with pytest.raises(InputError, match="AttributeError"):
        plugins.load("granpetsc.walls", "ghost")


def test_duplicate_names_warn(add_entry_point, monkeypatch):
    monkeypatch.setattr(plugins, "_warned", set())
    add_entry_point("granpetsc.forcing", "sine", "elsewhere.forcing:Sine")
    with pytest.warns(plugins.PluginDuplicateWarning, match="sine") as record:
        eps = plugins.available("granpetsc.forcing")
    assert eps["sine"].value == "granpetsc_forcing.sine:SineForcing"  # first one wins
    assert record[0].filename == __file__   # the warning points at the caller of available()


def test_entry_points_read_once_per_group(monkeypatch):
    """A group's entry points are read at its first lookup only; refresh() reads them again (a
    plugin installed while the process runs), and a caller's copy cannot change the registry."""
    calls = []
    real = metadata.entry_points

    def counting(**kw):
        calls.append(kw.get("group"))
        return real(**kw)

    monkeypatch.setattr(plugins.metadata, "entry_points", counting)
    plugins.refresh()
    try:
        first = plugins.available("granpetsc.walls")
        plugins.load("granpetsc.walls", "adiabatic")
        plugins.names("granpetsc.walls")
        plugins.describe(["granpetsc.walls"])
        assert calls == ["granpetsc.walls"]
        first.clear()
        assert "adiabatic" in plugins.available("granpetsc.walls")
        plugins.available("granpetsc.forcing")
        assert calls == ["granpetsc.walls", "granpetsc.forcing"]
        extra = metadata.EntryPoint(name="late", value="granpetsc_walls.adiabatic:AdiabaticWall",
                                    group="granpetsc.walls")
        monkeypatch.setattr(plugins.metadata, "entry_points",
                            lambda **kw: list(counting(**kw)) + ([extra] if kw.get("group") ==
                                                           "granpetsc.walls" else []))
        assert "late" not in plugins.available("granpetsc.walls")   # still the table read first
        plugins.refresh()
        assert plugins.load("granpetsc.walls", "late").__name__ == "AdiabaticWall"
    finally:
        monkeypatch.undo()
        plugins.refresh()


def test_describe_rows():
    rows = plugins.describe()
    assert all(len(r) == 5 for r in rows)
    by_name = {(r[0], r[1]): r for r in rows}
    for group, names in BUILTINS.items():
        for name in names:
            row = by_name[(group, name)]
            assert ":" in row[2]
            assert row[3] == "granpetsc"
            assert row[4] == metadata.version("granpetsc")


@pytest.mark.serial_only
def test_cli_plugins_lists_builtins(granpetsc_exe):
    proc = subprocess.run([str(granpetsc_exe), "plugins"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    for group, names in BUILTINS.items():
        assert group in out
        for name in names:
            assert name in out
    assert "granpetsc_walls.jenkins_louge:JenkinsLougeWall" in out
    assert "DISTRIBUTION" in out and "VERSION" in out
    assert "Traceback" not in proc.stderr
