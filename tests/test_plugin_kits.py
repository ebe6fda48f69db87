"""Every entry point in pyproject.toml loads and passes its group's kit; the kits catch broken
plugins (issue 10 §1: the plugin contracts of granpetsc.contracts)."""

import pathlib
import tomllib

import numpy as np
import pytest

from granpetsc import plugins
from granpetsc.testing import check_closure, check_forcing, check_model, check_wall
from granpetsc_forcing.sine import SineForcing
from granpetsc_walls.jenkins_louge import JenkinsLougeWall

PYPROJECT = pathlib.Path(__file__).resolve().parents[1] / "pyproject.toml"
ENTRY_POINTS = tomllib.loads(PYPROJECT.read_text())["project"]["entry-points"]
PLUGIN_GROUPS = ("granpetsc.closures", "granpetsc.walls", "granpetsc.forcing", "granpetsc.models")

#: Example parameters the kits build each built-in plugin with.
KIT_PARAMS = {
    ("granpetsc.walls", "jenkins_louge"): {"restitution": 0.9},
    ("granpetsc.walls", "adiabatic"): {},
    ("granpetsc.walls", "richman"): {"restitution": 0.9, "rms_velocity": 0.3},
    ("granpetsc.walls", "warr_huntley"): {"restitution": 0.7, "rms_velocity": 0.26},
    ("granpetsc.walls", "kumaran"): {"restitution": 0.7, "rms_velocity": 0.26},
    ("granpetsc.forcing", "sine"): {"frequency": 38.2, "acceleration": 4.0},
    ("granpetsc.forcing", "none"): {},
    ("granpetsc.forcing", "square_am"): {"frequency": 200.0, "modulation_frequency": 10.0,
                                         "duty": 0.4, "ratio": 0.5, "rise_time": 2e-3,
                                         "acceleration": 4.0},
    ("granpetsc.forcing", "sine_am"): {"frequency": 200.0, "modulation_frequency": 10.0,
                                       "ratio": 0.5, "acceleration": 4.0},
    ("granpetsc.forcing", "frequency_flux"): {"frequency": 11110.0, "velocity": 0.37,
                                              "flux_table": "mustard_seeds"},
    ("granpetsc.forcing", "square_am_averaged"): {"frequency": 11100.0, "modulation_frequency": 20.0,
                                                  "duty": 0.4, "rise_time": 2e-3, "velocity": 0.23,
                                                  "contact_time": 4e-5},
    ("granpetsc.forcing", "sine_am_averaged"): {"frequency": 11100.0, "modulation_frequency": 40.0,
                                                "velocity": 0.37, "flux_factor": 1.0},
}

DECLARED = [(group, name) for group in PLUGIN_GROUPS for name in ENTRY_POINTS.get(group, {})]


def test_every_plugin_group_has_entry_points():
    for group in PLUGIN_GROUPS:
        assert ENTRY_POINTS.get(group), f"pyproject.toml declares no {group} entry point"


@pytest.mark.parametrize("group,name", DECLARED, ids=[f"{g}:{n}" for g, n in DECLARED])
def test_entry_point_loads_and_passes_its_kit(group, name):
    assert name in plugins.available(group), f"{group}:{name} is declared but not installed"
    cls = plugins.load(group, name)
    if group == "granpetsc.closures":
        report = check_closure(cls)
    elif group == "granpetsc.models":
        report = check_model(cls)
    else:
        assert (group, name) in KIT_PARAMS, f"add example parameters of {group}:{name} to KIT_PARAMS"
        kit = check_wall if group == "granpetsc.walls" else check_forcing
        report = kit(cls, **KIT_PARAMS[(group, name)])
    assert report.passed and cls.__name__ in str(report)


# ------------------------------------------------------------------- the kits catch faults
class ScalarOnlyWall(JenkinsLougeWall):
    def heat_flux(self, phi, theta, p, t):
        return float(np.sum(super().heat_flux(phi, theta, p, t)))


class SidewaysWall(JenkinsLougeWall):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.velocity_condition = "sideways"


class HeatsWithoutGasWall(JenkinsLougeWall):
    def heat_flux(self, phi, theta, p, t):
        return super().heat_flux(phi, theta, p, t) + 1.0


class InPlaceWall(JenkinsLougeWall):
    def heat_flux(self, phi, theta, p, t):
        theta = np.asarray(theta)
        np.maximum(theta, 1e-3, out=theta)
        return super().heat_flux(phi, theta, p, t)


class FalselyAdiabaticWall(JenkinsLougeWall):
    zero_heat_flux = True


@pytest.mark.parametrize("cls,check", [(ScalarOnlyWall, "shapes"), (SidewaysWall, "velocity_condition"),
                                       (HeatsWithoutGasWall, "empty"), (InPlaceWall, "read_only"),
                                       (FalselyAdiabaticWall, "zero_heat_flux")])
def test_wall_kit_catches(cls, check):
    with pytest.raises(AssertionError, match=f"'{check}'"):
        check_wall(cls, restitution=0.9)


class WrongAcceleration(SineForcing):
    def acceleration(self, t):
        return 0.9 * super().acceleration(t)


class WrongRms(SineForcing):
    @property
    def rms_velocity(self):
        return self.peak_velocity

    @rms_velocity.setter
    def rms_velocity(self, value):
        pass


class LostPeriod(SineForcing):
    def position(self, t):
        return super().position(t) + 1e-6 * np.asarray(t)


@pytest.mark.parametrize("cls,check", [(WrongAcceleration, "derivatives"), (WrongRms, "rms"),
                                       (LostPeriod, "periodic")])
def test_forcing_kit_catches(cls, check):
    with pytest.raises(AssertionError, match=f"'{check}'"):
        check_forcing(cls, frequency=38.2, acceleration=4.0)


def test_model_kit_catches_a_bad_constructor():
    class NoComm:
        def __init__(self, scene):
            self.scene = scene

        def run(self, outdir):
            return {}

    with pytest.raises(AssertionError, match="'constructor'"):
        check_model(NoComm)


# ------------------------------------------------ model plugins' scene sections and commands
def test_declared_sections_parse_their_defaults(scene_dict):
    from granpetsc.config import scene_from_dict

    owner = {section: model for model in ENTRY_POINTS["granpetsc.scene_layouts"]
             for section in plugins.load("granpetsc.scene_layouts", model).sections}
    for name in ENTRY_POINTS["granpetsc.sections"]:
        parse = plugins.load("granpetsc.sections", name)
        # a section of a scene layout without a cell (ch. 7 column) sits in that model's scene
        base = {"model": owner[name]} if name in owner else scene_dict
        scene = scene_from_dict({**base, name: {}})
        value = scene.section(name)
        assert value is not None and value.to_dict() == parse({}, scene.grains).to_dict()
        assert scene_from_dict(scene.to_dict()) == scene     # the section round-trips


def test_declared_scene_layouts_make_scenes_without_a_cell():
    from granpetsc.config import scene_from_dict, scene_layout

    for model in ENTRY_POINTS["granpetsc.scene_layouts"]:
        layout = plugins.load("granpetsc.scene_layouts", model)
        scene = scene_from_dict({"model": model})
        assert scene_layout(model) is layout and scene.grains is None and scene.cell is None
        assert set(scene.sections) == set(layout.sections)
        assert f"model     {model}" in layout.describe(scene)
        assert scene_from_dict(scene.to_dict()) == scene


def test_declared_commands_have_the_command_interface():
    import argparse

    for name in ENTRY_POINTS["granpetsc.commands"]:
        cmd = plugins.load("granpetsc.commands", name)
        assert cmd.help and cmd.description and callable(cmd.run)
        cmd.add_arguments(argparse.ArgumentParser())
