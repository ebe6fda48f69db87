"""Frequency-dependent base flux and carrier-averaged drives (issue 11 §4–5; thesis §5.6, ch. 6)."""

import copy
import math
from pathlib import Path

import numpy as np
import pytest

from conftest import shared_dir
from granpetsc.config import scene_from_dict
from granpetsc.config.build import build_walls
from granpetsc.contracts import forcing_traits
from granpetsc.diagnostics import response
from granpetsc.errors import InputError, ParameterError
from granpetsc.testing import check_forcing
from granpetsc_forcing import frequency_flux as ff
from granpetsc_forcing.modulated import SineAMForcing, SquareAMForcing
from granpetsc_walls.richman import RichmanWall
from granpetsc_walls.warr_huntley import WarrHuntleyWall

DC40 = dict(frequency=11100.0, modulation_frequency=20.0, duty=0.4, velocity=0.23)
REPO = Path(__file__).resolve().parents[1]
MUSTARD = dict(count=20, diameter=2.3e-3, mass=6.47e-6, restitution=0.66)


# ----------------------------------------------------------------------------- F(f)
def test_shipped_table_rows_and_interpolation():
    freq, factor = ff.read_flux_table("mustard_seeds")
    assert freq[0] == 1000.0 and freq[-1] >= 20000.0
    for f, value in zip(freq, factor):
        assert ff.table_factor(f, freq, factor) == pytest.approx(value, abs=1e-12)
    mid = 0.5 * (freq[3] + freq[4])
    assert ff.table_factor(mid, freq, factor) == pytest.approx(0.5 * (factor[3] + factor[4]))
    # below the first row: the first row's value (the low-frequency plateau)
    assert ff.table_factor(250.0, freq, factor) == pytest.approx(factor[0])
    with pytest.raises(ParameterError) as err:
        ff.table_factor(1.01 * freq[-1], freq, factor)
    assert err.value.name == "frequency" and "--flux-table" in str(err.value)
    # the collapse of thesis Fig. 5.16 (line 948): flat to a few kHz (0.80 of Richman's flux at the
    # DEM's base temperature), near 0 at 20 kHz
    assert 0.75 < ff.table_factor(1000.0, freq, factor) < 0.9
    assert ff.table_factor(20000.0, freq, factor) < 0.05


def test_written_table_reads_back(tmp_path):
    rows = [{"frequency_hz": 2000.0, "flux_factor": 0.9, "flux_factor_sd": 0.01, "seeds": 3},
            {"frequency_hz": 8000.0, "flux_factor": 0.3, "flux_factor_sd": 0.02, "seeds": 3}]
    path = tmp_path / "table.csv"
    ff.write_flux_table(path, rows, ["a comment", "the command"])
    assert path.read_text().startswith("# a comment\n# the command\nfrequency_hz,")
    freq, factor = ff.read_flux_table(str(path))
    np.testing.assert_allclose(freq, [2000.0, 8000.0])
    np.testing.assert_allclose(factor, [0.9, 0.3])
    forcing = ff.FrequencyFluxForcing(5000.0, velocity=0.37, flux_table=str(path))
    assert forcing.flux_factor == pytest.approx(0.6)


@pytest.mark.parametrize("text", ["frequency_hz,flux_factor\n", "frequency_hz,F\n1000,1\n",
                                  "frequency_hz,flux_factor\n2000,1\n1000,0.5\n"])
def test_bad_tables_name_the_key(tmp_path, text):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ParameterError) as err:
        ff.read_flux_table(str(path))
    assert err.value.name == "flux_table"


def test_closed_form():
    xc = ff.DEFAULT_COLLAPSE
    np.testing.assert_allclose(ff.closed_form_factor([0.0, xc / math.sqrt(2), xc, 2 * xc]),
                               [1.0, 0.25, 0.0, 0.0], atol=1e-15)
    tc = 4e-5
    f = ff.FrequencyFluxForcing(11110.0, velocity=0.37, contact_time=tc)
    x = 2 * math.pi * 11110.0 * tc
    assert f.flux_factor == pytest.approx((1 - (x / xc) ** 2) ** 2, rel=1e-12)
    g = ff.FrequencyFluxForcing(11110.0, velocity=0.37, contact_time=tc, collapse=2 * xc)
    assert g.flux_factor == pytest.approx((1 - (x / (2 * xc)) ** 2) ** 2, rel=1e-12)
    h = ff.FrequencyFluxForcing(11110.0, velocity=0.37, contact_time=tc, plateau=0.8)
    assert h.flux_factor == pytest.approx(0.8 * f.flux_factor, rel=1e-12)


def test_closed_form_fits_table():
    """(DEFAULT_COLLAPSE, MUSTARD_SEED_PLATEAU) is the least-squares (x_c, F0) of the closed form
    at t_c = 40 µs on the shipped table (to 0.01 and 0.005), which it then follows to within 0.04
    in F (measured: 0.038 at 2 kHz)."""
    from scipy.optimize import minimize

    freq, factor = ff.read_flux_table("mustard_seeds")
    x = 2 * math.pi * freq * ff.DEFAULT_CONTACT_TIME
    best = minimize(lambda p: np.sum((ff.closed_form_factor(x, *p) - factor) ** 2),
                    [4.0, 1.0], method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-12}).x
    assert best[0] == pytest.approx(ff.DEFAULT_COLLAPSE, abs=0.01)
    assert best[1] == pytest.approx(ff.MUSTARD_SEED_PLATEAU, abs=0.005)
    fitted = ff.closed_form_factor(x, ff.DEFAULT_COLLAPSE, ff.MUSTARD_SEED_PLATEAU)
    assert np.max(np.abs(fitted - factor)) < 0.04


@pytest.mark.parametrize("kwargs, key", [
    ({}, "flux_table"), ({"flux_table": "mustard_seeds", "flux_factor": 1.0}, "flux_table"),
    ({"flux_table": "no_such_table"}, "flux_table"), ({"contact_time": -1.0}, "contact_time"),
    ({"flux_factor": 1.0, "collapse": 5.0}, "collapse"), ({"flux_factor": float("nan")}, "flux_factor"),
    ({"flux_factor": 1.0, "plateau": 0.8}, "plateau"), ({"contact_time": 4e-5, "plateau": 0.0}, "plateau"),
    ({"flux_table": "mustard_seeds", "frequency": 5e5}, "frequency")])
def test_bad_flux_options_name_the_key(kwargs, key):
    params = {"frequency": 11110.0, "velocity": 0.37, **kwargs}
    with pytest.raises(ParameterError) as err:
        ff.FrequencyFluxForcing(**params)
    assert err.value.name == key


# ----------------------------------------------------------------- carrier-averaged V(t)
def _square_mean_square(a_hi, omega, fm, duty, r, w):
    """Closed-form cycle mean of V² = a_hi²(ω² A² + A'²)/2 for raised-sine ramps of width w."""
    ramp_a2 = r * r + r * (1 - r) + 3.0 / 8.0 * (1 - r) ** 2    # ⟨A²⟩ over a ramp
    mean_a2 = (duty - w) * 1.0 + (1 - duty - w) * r * r + 2 * w * ramp_a2
    mean_da2 = 2 * w * (1 - r) ** 2 * math.pi ** 2 / (8 * w * w) * fm * fm
    return 0.5 * a_hi ** 2 * (omega ** 2 * mean_a2 + mean_da2)


def test_square_carrier_averaged_velocity_closed_form():
    f = ff.SquareAMAveragedForcing(**DC40, rise_time=2e-3, ratio=0.3, flux_factor=1.0)
    high = 0.23 / math.sqrt(2)
    t = np.array([0.1, 0.5, 0.75]) * f.period                  # high, low, low
    np.testing.assert_allclose(f.rms_velocity_at(t), [high, 0.3 * high, 0.3 * high], rtol=1e-14)
    # on a ramp: V² = a_hi²(ω² A² + A'²)/2 with A, A' of the resolved drive
    d = f.drive
    ts = 0.3e-3
    a, da, _ = d._envelope(d.modulation_frequency * ts)
    expect = d.amplitude * math.sqrt(0.5 * (d.omega ** 2 * a ** 2 + (da * 20.0) ** 2))
    assert f.rms_velocity_at(ts) == pytest.approx(expect, rel=1e-14)
    w = 2e-3 * 20.0
    ms = _square_mean_square(d.amplitude, d.omega, 20.0, 0.4, 0.3, w)
    assert f.rms_velocity == pytest.approx(math.sqrt(ms), rel=1e-8)


def test_sine_carrier_averaged_velocity_closed_form():
    r, fm = 0.4, 40.0
    f = ff.SineAMAveragedForcing(11100.0, fm, ratio=r, velocity=0.37, flux_factor=1.0)
    a_hi, w = f.amplitude, f.drive.omega
    t = np.linspace(0.0, f.period, 17)
    arg = 2 * math.pi * fm * t
    a = r + (1 - r) * 0.5 * (1 + np.cos(arg))
    da = -(1 - r) * math.pi * fm * np.sin(arg)
    np.testing.assert_allclose(f.rms_velocity_at(t), a_hi * np.sqrt(0.5 * (w * w * a * a + da * da)),
                               rtol=1e-13)
    m = 0.5 * (1 + r)
    ms = 0.5 * a_hi ** 2 * (w * w * (m * m + (1 - r) ** 2 / 8) + (1 - r) ** 2 * math.pi ** 2 * fm ** 2 / 2)
    assert f.rms_velocity == pytest.approx(math.sqrt(ms), rel=1e-10)
    # the carrier-averaged rms is the resolved drive's rms (f_c ≫ f_m)
    n = 2_000_000
    ts = (np.arange(n) + 0.5) * f.period / n
    assert f.rms_velocity == pytest.approx(math.sqrt(np.mean(f.drive.velocity(ts) ** 2)), rel=1e-4)


def test_averaged_drive_is_a_static_frame_on_the_modulation_alone():
    f = ff.SquareAMAveragedForcing(**DC40, flux_table="mustard_seeds")
    traits = forcing_traits(f)
    assert traits.carrier_averaged and traits.periods == (0.05,) and traits.period == 0.05
    assert traits.peak_acceleration == 0.0
    assert np.all(f.acceleration(np.linspace(0, 1, 11)) == 0.0)
    freq, factor = ff.read_flux_table("mustard_seeds")
    assert traits.flux_factor == pytest.approx(ff.table_factor(11100.0, freq, factor))


@pytest.mark.parametrize("cls, kwargs", [
    (SquareAMForcing, dict(DC40, rise_time=2e-3)), (SineAMForcing, dict(frequency=11100.0,
                                                                         modulation_frequency=40.0,
                                                                         velocity=0.37))])
def test_onset_holds_the_low_level_then_modulates(cls, kwargs):
    n = 3
    held = cls(**kwargs, onset_cycles=n)
    free = cls(**kwargs)
    period = free.period
    start = n * period - held._rise_start * period
    t_low = np.linspace(0.0, start, 1001)
    np.testing.assert_allclose(held.envelope(t_low), free.ratio, rtol=1e-14)
    t_on = np.linspace(start, start + 2 * period, 1001)
    np.testing.assert_allclose(held.envelope(t_on), free.envelope(t_on), rtol=1e-14)
    # z_b stays smooth through the start: the velocity changes by no more than the carrier's
    # acceleration allows over 2 ns
    eps = 1e-9
    v = held.velocity(np.array([start - eps, start + eps]))
    assert abs(v[1] - v[0]) < 2 * eps * held.peak_acceleration
    with pytest.raises(ParameterError) as err:
        cls(**kwargs, onset_cycles=1.5)
    assert err.value.name == "onset_cycles"


# --------------------------------------------------------------------------- the wall
def test_richman_wall_takes_v_of_t_and_the_flux_factor():
    from granpetsc.config.scene import Grains

    grains = Grains(**MUSTARD)
    forcing = ff.SquareAMAveragedForcing(**DC40, flux_factor=0.6)
    wall = RichmanWall(grains, forcing, restitution=0.7)
    theta, p = np.array([1e-3, 1e-2]), np.array([0.5, 2.0])
    for t in (0.01, 0.03, 0.0001):
        v2 = float(forcing.rms_velocity_at(t)) ** 2
        s = np.sqrt(theta + v2)
        expect = 0.6 * math.sqrt(2 / math.pi) * p * (2 * v2 / s - 0.3 * s)
        np.testing.assert_allclose(wall.heat_flux(0.1, theta, p, t), expect, rtol=1e-14)
    # the energy-integral walls take the same V(t) and F
    wh = WarrHuntleyWall(grains, forcing, restitution=0.7)
    plain = WarrHuntleyWall(grains, None, restitution=0.7, rms_velocity=0.23 / math.sqrt(2))
    np.testing.assert_allclose(wh.heat_flux(0.1, theta, p, 0.01),
                               0.6 * plain.heat_flux(0.1, theta, p, 0.01), rtol=1e-12)
    with pytest.raises(ParameterError) as err:
        RichmanWall(grains, forcing, restitution=0.7, rms_velocity=0.2)
    assert err.value.name == "rms_velocity"
    static = RichmanWall(grains, forcing, restitution=0.7, rms_velocity=0)
    assert static.flux_factor == 1.0 and static.velocity_at(0.01) == 0.0


def test_steady_scene_flux_is_f_times_richman():
    d = {"model": "kinetic_rz", "grains": dict(MUSTARD, count=40),
         "cell": {"radius": 7e-3, "height": "40d"},
         "walls": {"base": {"model": "richman", "restitution": 0.7},
                   "side": {"model": "jenkins_louge", "restitution": 0.74},
                   "lid": {"model": "adiabatic"}},
         "forcing": {"model": "frequency_flux", "frequency": 11110.0, "velocity": 0.37,
                     "flux_factor": 0.5}}
    walls = build_walls(scene_from_dict(d))
    base = walls["base"]
    assert base.base_pressure == "weight"            # a steady base (Eq. 3.35)
    assert base.rms_velocity == pytest.approx(0.37 / math.sqrt(2)) and base.flux_factor == 0.5
    d["forcing"] = {"model": "none"}
    d["walls"]["base"]["rms_velocity"] = 0.37 / math.sqrt(2)
    richman = build_walls(scene_from_dict(d))["base"]
    theta, p = np.array([1e-3, 0.05]), np.array([1.0, 1.0])
    np.testing.assert_allclose(base.heat_flux(0.1, theta, p, 0.0),
                               0.5 * richman.heat_flux(0.1, theta, p, 0.0), rtol=1e-14)


def test_dem_refuses_a_carrier_averaged_drive():
    from granpetsc.config import load_scene
    from granpetsc_dem.model import DEMModel

    scene = load_scene(REPO / "configs" / "dem_am_square_dc40.yaml",
                       ["forcing.model=square_am_averaged", "forcing.flux_factor=1.0"])
    with pytest.raises(InputError) as err:
        DEMModel.validate(scene)
    assert err.value.key == "forcing.model" and "sine, square_am or sine_am" in str(err.value)


@pytest.mark.parametrize("cls, params", [
    (ff.FrequencyFluxForcing, dict(frequency=11110.0, velocity=0.37, flux_table="mustard_seeds")),
    (ff.SquareAMAveragedForcing, dict(DC40, rise_time=2e-3, contact_time=4e-5)),
    (ff.SineAMAveragedForcing, dict(frequency=11100.0, modulation_frequency=40.0, velocity=0.37,
                                    flux_factor=1.0))])
def test_kit_passes(cls, params):
    report = check_forcing(cls, **params)
    assert "carrier" in report.passed and "static" in report.passed


def test_kit_catches_an_averaged_drive_with_the_wrong_rms():
    class WrongRms(ff.SineAMAveragedForcing):
        def __init__(self, **params):
            super().__init__(**params)
            self.rms_velocity *= 1.05

    with pytest.raises(AssertionError, match="'rms' check"):
        check_forcing(WrongRms, frequency=11100.0, modulation_frequency=40.0, velocity=0.37,
                      flux_factor=1.0)


# ------------------------------------------------------------------ a carrier-averaged run
def test_carrier_averaged_run_lags_the_envelope_as_a_first_order_lag(tmp_path):
    """20 mustard seeds under the DC40 envelope, carrier averaged (2 × 16 cells, 12 modulation
    cycles): the time step is bounded by the modulation, not the 11.1 kHz carrier; the bed's
    kinetic energy lags V(t)² by less than a quarter cycle, and the first-order lag model (thesis
    §6.4) fits it with the lag it predicts at f_m close to the measured one."""
    from granpetsc.hydro.model import STEPS_PER_PERIOD_MIN, KineticRZModel

    d = {"model": "kinetic_rz", "grains": MUSTARD, "cell": {"radius": 7e-3, "height": "20d"},
         "walls": {"base": {"model": "richman", "restitution": 0.7},
                   "side": {"model": "jenkins_louge", "restitution": 0.74},
                   "lid": {"model": "adiabatic"}},
         "forcing": {"model": "square_am_averaged", **DC40, "flux_factor": 0.5},
         "closure": {"model": "jenkins_richman", "g0": "carnahan_starling_torquato"},
         "numerics": {"grid": [2, 16], "cycles": 12, "min_cycles": 12, "output_phases": 4,
                      "initial_temperature": 0.01}}
    model = KineticRZModel(scene_from_dict(copy.deepcopy(d)))
    summary = model.run(str(shared_dir(tmp_path)))
    assert summary["cycles_run"] == 12
    series = model.simulation.tracker.series_arrays()
    s = model.scales
    t = series["t"] * s.time
    dt = series["dt"][1:] * s.time
    assert dt.max() <= 0.05 / STEPS_PER_PERIOD_MIN * (1 + 1e-9)
    assert dt.max() > 10 / 11100.0                      # far longer than a carrier period
    keep = t >= 6 * 0.05
    t, k = t[keep], series["kinetic_energy"][keep]
    forcing = model.forcing

    def v2(x):
        return forcing.rms_velocity_at(x) ** 2

    lag = response.phase_lag(t, k, v2(t), 20.0)
    assert 0.05 < lag < 0.5 * math.pi
    fit = response.first_order_fit(t, k, v2, 20.0)
    assert fit["r2"] > 0.9 and fit["c1"] > 0
    assert fit["lag_rad"] == pytest.approx(lag, abs=0.15)


@pytest.mark.parametrize("onset", [0, 5])
def test_first_order_fit_recovers_a_lag_on_uneven_samples(onset):
    """τ of a first-order response to V(t)², also after an onset (the drive is periodic only
    from the onset's end, 0.125 s here, on)."""
    f = ff.SineAMAveragedForcing(11100.0, 40.0, velocity=0.37, flux_factor=1.0, onset_cycles=onset)

    def v2(x):
        return f.rms_velocity_at(x) ** 2

    t = np.sort(np.random.default_rng(1).uniform(0.2, 1.0, 5000))
    k = 2.0 + 3.0 * response.lagged_drive(t, v2, 40.0, 0.015)
    fit = response.first_order_fit(t, k, v2, 40.0)
    assert fit["tau_s"] == pytest.approx(0.015, rel=1e-3)
    assert fit["c1"] == pytest.approx(3.0, rel=1e-5) and fit["r2"] > 0.999999
    assert response.phase_lag(t, k, v2(t), 40.0) == pytest.approx(
        math.atan(2 * math.pi * 40 * 0.015), abs=2e-3)
