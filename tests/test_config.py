"""Scene loading and validation (granpetsc.config)."""

import math

import pytest
import yaml
from conftest import ROOT, delete_key as _delete, set_key as _set, write_scene

from granpetsc.config import (
    Scene,
    apply_overrides,
    build_closure,
    build_forcing,
    build_wall,
    build_walls,
    dump_yaml,
    load_scene,
    load_yaml,
    parse_length,
    scene_from_dict,
)
from granpetsc.errors import InputError, ParameterError

D = 2.04e-3


# ----------------------------------------------------------------------------- test-local plugins


class StrictForcing:
    """Forcing that raises ValueError (no name) for a negative frequency."""

    name = "strict"
    length_params = ("stroke",)

    def __init__(self, frequency, stroke=1.0e-3):
        if frequency < 0:
            raise ValueError("frequency must not be negative")
        self.frequency = frequency
        self.stroke = stroke
        self.period = 1.0 / frequency


class NamedErrorWall:
    """Wall that raises ParameterError for a roughness above 1."""

    velocity_condition = "no_slip"

    def __init__(self, grains, forcing=None, *, roughness=0.0):
        if roughness > 1:
            raise ParameterError("roughness", "roughness must be <= 1")
        self.grains, self.forcing, self.roughness = grains, forcing, roughness


class AnyParamsClosure:
    """Closure accepting any keyword parameter."""

    def __init__(self, restitution, diameter, particle_density, **extra):
        self.restitution, self.diameter, self.particle_density = restitution, diameter, particle_density
        self.extra = extra


class NoForcingArgWall:
    """Wall that breaks the contract (no ``forcing`` argument)."""

    velocity_condition = "slip"

    def __init__(self, grains):
        self.grains = grains


# ----------------------------------------------------------------------------- valid scenes


def test_valid_scene_parses(scene_file):
    scene = load_scene(scene_file)
    assert isinstance(scene, Scene)
    assert scene.model == "kinetic_rz"
    g = scene.grains
    assert (g.count, g.diameter, g.mass, g.restitution) == (110, D, 5.66e-6, 0.68)
    assert g.density == pytest.approx(6 * 5.66e-6 / (math.pi * D**3))
    assert scene.cell.radius == 4.5e-3
    assert scene.walls["base"].model == "jenkins_louge"
    assert scene.walls["base"].params["restitution"] == 0.58
    assert scene.walls["lid"].model == "adiabatic"
    assert scene.forcing.params["frequency"] == 38.2
    assert scene.numerics.grid == (4, 16)
    assert scene.numerics.periodic_tol == 1.0e-3  # default filled
    assert scene.output.path == "result.h5"
    assert scene.source_path == scene_file


def test_lengths_in_grain_diameters_and_units(scene_dict):
    scene_dict["cell"] = {"radius": "4.5 mm", "height": "8d"}
    scene_dict["forcing"]["amplitude"] = "0.5d"
    scene = scene_from_dict(scene_dict)
    assert scene.cell.height == pytest.approx(8 * D)
    assert scene.cell.radius == pytest.approx(4.5e-3)
    assert scene.forcing.params["amplitude"] == pytest.approx(0.5 * D)
    assert parse_length("0.45 cm", "x") == pytest.approx(4.5e-3)
    assert parse_length("0.0045 m", "x") == pytest.approx(4.5e-3)
    assert parse_length("4500um", "x") == pytest.approx(4.5e-3)
    assert parse_length(" 8 d ", "x", D) == pytest.approx(8 * D)
    assert parse_length(3, "x") == 3.0


def test_density_instead_of_mass(scene_dict):
    del scene_dict["grains"]["mass"]
    scene_dict["grains"]["density"] = 1273.0
    g = scene_from_dict(scene_dict).grains
    assert g.density == pytest.approx(1273.0)
    assert g.mass == pytest.approx(1273.0 * math.pi * D**3 / 6)


def test_defaults_filled(scene_dict):
    del scene_dict["numerics"], scene_dict["output"], scene_dict["closure"], scene_dict["model"]
    del scene_dict["walls"]["lid"]
    scene = scene_from_dict(scene_dict)
    assert scene.model == "kinetic_rz"
    assert scene.closure.model == "jenkins_richman"
    assert scene.walls["lid"].model == "adiabatic"
    assert scene.numerics.grid == (16, 64) and scene.numerics.cycles == 20
    assert scene.numerics.end_time is None and scene.numerics.petsc == {}
    assert scene.output.every_phase is True


def test_yaml_exponent_floats(tmp_path):
    assert load_yaml("a: 1e-3\nb: 1.0e3\nc: 2E+2\nd: 12\n") == {"a": 1e-3, "b": 1e3, "c": 200.0, "d": 12}


def test_plugin_shorthand_and_pluginspec_defaults(scene_dict):
    scene_dict["walls"]["lid"] = "adiabatic"
    scene = scene_from_dict(scene_dict)
    assert scene.walls["lid"].model == "adiabatic"
    assert scene.walls["lid"].params == {"slip": False}  # constructor default recorded
    assert scene.closure.params["g0"] == "carnahan_starling_torquato"


def test_overrides(scene_file):
    scene = load_scene(
        scene_file,
        [
            "numerics.grid=[8,32]",
            "walls.base.restitution=0.7",
            "cell.height=10d",
            "numerics.petsc.snes_rtol=1e-8",
            "numerics.end_time=",
            "forcing.model=sine",
        ],
    )
    assert scene.numerics.grid == (8, 32)
    assert scene.walls["base"].params["restitution"] == 0.7
    assert scene.cell.height == pytest.approx(10 * D)
    assert scene.numerics.petsc == {"snes_rtol": 1e-8}
    assert scene.numerics.end_time is None


def test_override_into_plugin_shorthand():
    d = {"walls": {"lid": "adiabatic"}}
    apply_overrides(d, ["walls.lid.slip=true"])
    assert d == {"walls": {"lid": {"model": "adiabatic", "slip": True}}}


@pytest.mark.parametrize(
    "item, key",
    [
        ("grains.count", None),  # no '='
        ("grains..count=1", "grains..count"),
        ("=3", None),
        ("grains.count.x=1", "grains.count.x"),  # through a scalar
        ("numerics.grid=[8, 32", "numerics.grid"),  # bad YAML value
    ],
)
def test_bad_override(scene_file, item, key):
    with pytest.raises(InputError) as info:
        load_scene(scene_file, [item])
    assert info.value.key == key


def test_override_unknown_key_is_named(scene_file):
    with pytest.raises(InputError) as info:
        load_scene(scene_file, ["numerics.gird=[8,32]"])
    assert info.value.key == "numerics.gird"
    assert "grid" in str(info.value)


def test_to_dict_round_trip(tmp_path, scene_dict):
    scene_dict["cell"]["height"] = "9.5d"
    scene_dict["numerics"]["petsc"] = {"-ts_type": "bdf", "snes_monitor": None}
    scene = scene_from_dict(scene_dict)
    d = scene.to_dict()
    assert d["cell"]["height"] == pytest.approx(9.5 * D) and isinstance(d["cell"]["height"], float)
    assert d["numerics"]["grid"] == [4, 16]
    assert d["numerics"]["petsc"] == {"ts_type": "bdf", "snes_monitor": None}
    assert "density" not in d["grains"]
    text = dump_yaml(d)
    assert yaml.safe_load(text) == d
    again = load_scene(write_scene(tmp_path, yaml.safe_load(text), "resolved.yaml"))
    assert again == scene
    assert again.to_dict() == d


def test_to_dict_round_trip_density(tmp_path, scene_dict):
    del scene_dict["grains"]["mass"]
    scene_dict["grains"]["density"] = 2500.0
    scene = scene_from_dict(scene_dict)
    assert scene_from_dict(yaml.safe_load(scene.to_yaml())) == scene


def test_builders(scene_dict):
    scene = scene_from_dict(scene_dict)
    forcing = build_forcing(scene)
    assert forcing.frequency == 38.2 and forcing.amplitude == 1.5e-3
    closure = build_closure(scene)
    assert closure.restitution == 0.68 and closure.diameter == D
    assert closure.particle_density == pytest.approx(scene.grains.density)
    base = build_wall(scene, "base", forcing)
    assert base.restitution == 0.58 and base.grains is scene.grains and base.forcing is forcing
    walls = build_walls(scene)
    assert set(walls) == {"base", "side", "lid"}
    assert walls["base"].forcing is walls["lid"].forcing


def test_plugin_classes_passed_directly(tmp_path, scene_dict):
    scene_dict["forcing"] = {"model": StrictForcing, "frequency": 10.0, "stroke": "0.25d"}
    scene_dict["walls"]["side"] = {"model": NamedErrorWall, "roughness": 0.5}
    scene_dict["closure"] = {"model": AnyParamsClosure, "whatever": 3}
    scene = scene_from_dict(scene_dict)
    assert scene.forcing.params["stroke"] == pytest.approx(0.25 * D)  # class-declared length
    assert build_forcing(scene).period == pytest.approx(0.1)
    assert build_closure(scene).extra == {"whatever": 3}
    assert build_wall(scene, "side").roughness == 0.5
    # a class is recorded as module:qualname (scene.yaml), but a scene file cannot load that:
    # only registered names are (issue 9 item 10)
    d = scene.to_dict()
    assert d["forcing"]["model"].endswith(":StrictForcing")
    with pytest.raises(InputError) as info:
        scene_from_dict(d)
    assert info.value.key == "forcing.model" and "import path" in str(info.value)


@pytest.mark.parametrize("condition", ["noslip", None, 1.0])
def test_unknown_velocity_condition_is_an_error(scene_dict, condition):
    """A wall's velocity condition is no_slip or slip; anything else names the wall, never slip."""
    wall = type("OddWall", (NamedErrorWall,), {"velocity_condition": condition})
    scene_dict["walls"]["lid"] = {"model": wall}
    with pytest.raises(InputError) as info:
        scene_from_dict(scene_dict)
    assert info.value.key == "walls.lid" and "no_slip" in str(info.value)


# ----------------------------------------------------------------------------- malformed scenes




def _both(*mutations):
    def mutate(d):
        for m in mutations:
            m(d)

    return mutate


MALFORMED = [
    # (id, mutation, expected key, text the message must contain)
    ("unknown-top-key", _set("grain", {}), "grain", "grains"),
    ("unknown-grains-key", _set("grains.colour", "red"), "grains.colour", "Allowed keys"),
    ("unknown-numerics-key", _set("numerics.gird", [8, 8]), "numerics.gird", "grid"),
    ("unknown-output-key", _set("output.file", "x.h5"), "output.file", "path"),
    ("unknown-wall-name", _set("walls.top", {"model": "adiabatic"}), "walls.top", "lid"),
    ("missing-diameter", _delete("grains.diameter"), "grains.diameter", "missing"),
    ("missing-mass", _delete("grains.mass"), "grains.mass", "density"),
    ("mass-and-density", _set("grains.density", 2500.0), "grains.density", "exactly one"),
    ("missing-cell", _delete("cell"), "cell", "missing"),
    ("missing-forcing", _delete("forcing"), "forcing", "missing"),
    ("missing-base-wall", _delete("walls.base"), "walls.base", "missing"),
    ("missing-wall-model", _delete("walls.base.model"), "walls.base.model", "jenkins_louge"),
    ("bool-count", _set("grains.count", True), "grains.count", "integer"),
    ("bool-diameter", _set("grains.diameter", True), "grains.diameter", "length"),
    ("bool-mass", _set("grains.mass", False), "grains.mass", "number"),
    ("string-frequency-cycles", _set("numerics.cycles", "many"), "numerics.cycles", "integer"),
    ("zero-count", _set("grains.count", 0), "grains.count", ">= 1"),
    ("negative-diameter", _set("grains.diameter", -2e-3), "grains.diameter", "positive"),
    ("negative-radius", _set("cell.radius", "-4 mm"), "cell.radius", "positive"),
    ("zero-mass", _set("grains.mass", 0.0), "grains.mass", "> 0"),
    ("restitution-above-one", _set("grains.restitution", 1.2), "grains.restitution", "0 < e <= 1"),
    ("restitution-zero", _set("grains.restitution", 0), "grains.restitution", "0 < e <= 1"),
    ("wall-restitution", _set("walls.base.restitution", 1.5), "walls.base.restitution", "0 < e <= 1"),
    ("grid-one-number", _set("numerics.grid", [16]), "numerics.grid", "two integers"),
    ("grid-too-small", _set("numerics.grid", [16, 1]), "numerics.grid", ">= 2"),
    ("grid-float", _set("numerics.grid", [16.5, 64]), "numerics.grid", "two integers"),
    ("grid-string", _set("numerics.grid", "16x64"), "numerics.grid", "two integers"),
    ("bad-unit", _set("cell.height", "8 furlongs"), "cell.height", "unknown length unit"),
    ("bad-length-string", _set("cell.radius", "wide"), "cell.radius", "length"),
    ("d-for-diameter", _set("grains.diameter", "1d"), "grains.diameter", "'d'"),
    ("bad-amplitude-unit", _set("forcing.amplitude", "2 furlongs"), "forcing.amplitude", "unit"),
    ("does-not-fit", _set("cell.height", "5d"), "cell.height", "minimum height"),
    ("diameter-ge-radius", _set("cell.radius", "1d"), "cell.radius", "larger than the grain diameter"),
    ("unknown-wall-model", _set("walls.base.model", "jenkins_lodge"), "walls.base.model", "jenkins_louge"),
    ("unknown-closure", _set("closure.model", "garzo"), "closure.model", "jenkins_richman"),
    ("unknown-forcing", _set("forcing.model", "square"), "forcing.model", "sine"),
    ("unknown-model", _set("model", "kinetic_xyz"), "model", "kinetic_rz"),
    ("unaccepted-wall-param", _set("walls.lid.restitution", 0.5), "walls.lid.restitution", "slip"),
    ("unaccepted-forcing-param", _set("forcing.frequncy", 3.0), "forcing.frequncy", "frequency"),
    ("reserved-closure-param", _set("closure.restitution", 0.9), "closure.restitution", "grains.restitution"),
    ("missing-plugin-param", _delete("forcing.frequency"), "forcing.frequency", "required"),
    ("plugin-parameter-error", _set("forcing.frequency", -38.2), "forcing.frequency", "> 0"),
    ("plugin-parameter-error-g0", _set("closure.g0", "hard_spheres"), "closure.g0", "carnahan_starling"),
    ("plugin-exclusive-params", _set("forcing.velocity", 0.3), "forcing.amplitude", "exactly one"),
    ("min-cycles-gt-cycles", _set("numerics.min_cycles", 5), "numerics.min_cycles", "cycles"),
    ("negative-end-time", _set("numerics.end_time", -1.0), "numerics.end_time", "> 0"),
    ("nested-petsc", _set("numerics.petsc", {"snes": {"rtol": 1e-8}}), "numerics.petsc.snes", "scalar"),
    ("every-phase-number", _set("output.every_phase", 1), "output.every_phase", "true or false"),
    ("grains-not-mapping", _set("grains", [110, 2e-3]), "grains", "mapping"),
    ("nan-frequency", _set("numerics.periodic_tol", float("nan")), "numerics.periodic_tol", "finite"),
    (
        "local-valueerror",
        _set("forcing", {"model": StrictForcing, "frequency": -1.0}),
        "forcing",
        "must not be negative",
    ),
    (
        "local-parametererror",
        _set("walls.side", {"model": NamedErrorWall, "roughness": 2.0}),
        "walls.side.roughness",
        "<= 1",
    ),
    (
        "local-contract-broken",
        _set("walls.side", {"model": NoForcingArgWall}),
        "walls.side.model",
        "forcing",
    ),
    (
        "local-restitution-checked",
        _both(_set("walls.side", {"model": AnyParamsClosure}), _set("walls.side.restitution", 2.0)),
        "walls.side.restitution",
        "0 < e <= 1",
    ),
]


@pytest.mark.parametrize("mutate, key, text", [m[1:] for m in MALFORMED], ids=[m[0] for m in MALFORMED])
def test_malformed_scene(scene_dict, mutate, key, text):
    mutate(scene_dict)
    with pytest.raises(InputError) as info:
        scene_from_dict(scene_dict)
    assert info.value.key == key
    assert text in str(info.value)
    assert str(info.value).startswith(f"{key}: ")


def test_yaml_syntax_error_names_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("model: kinetic_rz\ngrains: {count: 110, diameter: 2e-3\ncell: {radius: 1}\n")
    with pytest.raises(InputError) as info:
        load_scene(path)
    assert info.value.key is None
    assert "YAML syntax error" in str(info.value) and "line 3" in str(info.value)


def test_yaml_duplicate_key(tmp_path):
    path = tmp_path / "dup.yaml"
    path.write_text("model: kinetic_rz\nmodel: kinetic_rz\n")
    with pytest.raises(InputError, match="duplicate key 'model'"):
        load_scene(path)


@pytest.mark.parametrize("text", ["", "- a\n- b\n", "just a string\n", "42\n"])
def test_top_level_not_mapping(tmp_path, text):
    path = tmp_path / "top.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match="top level") as info:
        load_scene(path)
    assert info.value.key is None


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_scene(tmp_path / "nope.yaml")


def test_unknown_plugin_lists_installed(scene_dict):
    scene_dict["walls"]["side"]["model"] = "no_such_wall"   # (warr_huntley, once unknown, is a built-in now)
    with pytest.raises(InputError) as info:
        scene_from_dict(scene_dict)
    msg = str(info.value)
    assert "jenkins_louge" in msg and "adiabatic" in msg


def test_packing_message_gives_minimum_height(scene_dict):
    scene_dict["cell"]["height"] = "5d"
    with pytest.raises(InputError) as info:
        scene_from_dict(scene_dict)
    g = scene_from_dict({**scene_dict, "cell": {"radius": 4.5e-3, "height": "8d"}}).grains
    h_min = g.solid_volume / (0.64 * math.pi * 4.5e-3**2)
    assert f"{h_min:.4g} m" in str(info.value)


@pytest.mark.parametrize("path", sorted((ROOT / "configs").glob("*.yaml")), ids=lambda p: p.name)
def test_every_bundled_scene_is_valid_and_builds_its_plugins(path):
    scene = load_scene(path)
    if scene.section("column") is not None:  # the ch. 7 column has no cell: tests/test_scaled_column_scene.py
        assert scene.model_name == "scaled_column" and scene.grains is None
        return
    forcing = build_forcing(scene)
    assert scene.walls["base"] and set(build_walls(scene, forcing)) >= {"base"}
    if scene.model_name == "kinetic_rz":
        assert build_closure(scene) is not None
