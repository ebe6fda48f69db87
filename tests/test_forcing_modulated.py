"""Amplitude-modulated drives (thesis ch. 6) and the kinetic-energy phase lag at the drive's lines."""

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from granpetsc.config import scene_from_dict
from granpetsc.config.build import build_forcing
from granpetsc.errors import InputError, ParameterError
from granpetsc_dem import measure
from granpetsc_forcing.modulated import SineAMForcing, SquareAMForcing

DC40 = dict(frequency=11100.0, modulation_frequency=20.0, duty=0.4, velocity=0.23)


def drives():
    return [SquareAMForcing(**DC40),
            SquareAMForcing(**{**DC40, "duty": 0.2}, rise_time=2e-3, ratio=0.25),
            SineAMForcing(11100.0, 40.0, velocity=0.37)]


@pytest.mark.parametrize("forcing", drives(), ids=repr)
def test_derivatives_vs_finite_differences(forcing):
    t = np.linspace(0.0, 2 * forcing.period, 200_001)
    h = 1e-8
    v_fd = (forcing.position(t + h) - forcing.position(t - h)) / (2 * h)
    a_fd = (forcing.velocity(t + h) - forcing.velocity(t - h)) / (2 * h)
    assert np.max(np.abs(v_fd - forcing.velocity(t))) < 1e-6 * forcing.peak_velocity
    # A'' of the ramps jumps at their ends: the centred difference straddles it there
    assert np.max(np.abs(a_fd - forcing.acceleration(t))) < 1e-4 * forcing.peak_acceleration
    assert np.shape(forcing.acceleration(np.zeros((2, 3)))) == (2, 3)


def test_square_envelope_levels_duty_and_start():
    f = SquareAMForcing(**DC40)
    s = (np.arange(100_000) + 0.5) / 100_000
    a = f.envelope(s * f.period)
    assert a.min() == pytest.approx(0.5) and a.max() == pytest.approx(1.0)
    # 40 % of the cycle above the half level, starting at t = 0
    assert np.mean(a > 0.75) == pytest.approx(0.4, abs=1e-4)
    assert f.envelope(0.0) == pytest.approx(0.75)
    assert f.envelope(0.2 * f.period) == pytest.approx(1.0)
    assert f.envelope(0.7 * f.period) == pytest.approx(0.5)
    # the high level is 0.23 m/s peak: a_hi = V/ω_c; 50 % below it the thesis's 0.115 m/s
    assert f.amplitude * 2 * math.pi * 11100.0 == pytest.approx(0.23)
    assert f.peak_velocity * f.ratio == pytest.approx(0.115)
    assert f.period == pytest.approx(0.05) and f.periods == (f.period, 1 / 11100.0)


def test_sine_envelope():
    f = SineAMForcing(11100.0, 40.0, ratio=0.3, velocity=0.37)
    t = np.linspace(0, f.period, 9)
    np.testing.assert_allclose(f.envelope(t), 0.3 + 0.7 * 0.5 * (1 + np.cos(2 * math.pi * 40 * t)),
                               rtol=1e-14)
    assert f.envelope(0.0) == pytest.approx(1.0) and f.envelope(f.period / 2) == pytest.approx(0.3)


@pytest.mark.parametrize("forcing", drives(), ids=repr)
def test_rms_velocity_by_quadrature(forcing):
    """The carrier-averaged rms equals the rms of v_b(t) over a modulation cycle (f_c/f_m whole)."""
    n = 4_000_000
    t = (np.arange(n) + 0.5) * forcing.period / n
    assert math.sqrt(np.mean(forcing.velocity(t) ** 2)) == pytest.approx(forcing.rms_velocity,
                                                                         rel=2e-5)


@pytest.mark.parametrize(
    "kwargs, key",
    [({"modulation_frequency": 6000.0}, "modulation_frequency"),
     ({"modulation_frequency": 0.0}, "modulation_frequency"),
     ({"duty": 1.0}, "duty"), ({"duty": 0.0}, "duty"), ({"duty": "half"}, "duty"),
     ({"ratio": 1.5}, "ratio"), ({"ratio": -0.1}, "ratio"),
     ({"rise_time": 0.03}, "rise_time"), ({"rise_time": -1e-4}, "rise_time"),
     ({"velocity": None}, "amplitude"), ({"amplitude": 1e-6}, "amplitude"),
     ({"frequency": -1.0}, "frequency")],
)
def test_square_bad_values_name_the_key(kwargs, key):
    with pytest.raises(ParameterError) as info:
        SquareAMForcing(**{**DC40, **kwargs})
    assert info.value.name == key


def test_scene_builds_the_plugin_and_names_a_bad_key(scene_dict):
    scene_dict["forcing"] = {"model": "square_am", **DC40}
    f = build_forcing(scene_from_dict(scene_dict))
    assert isinstance(f, SquareAMForcing) and f.duty == 0.4
    scene_dict["forcing"]["duty"] = 1.2
    with pytest.raises(InputError) as err:
        build_forcing(scene_from_dict(scene_dict))
    assert err.value.key == "forcing.duty"
    assert "duty must lie in (0, 1)" in str(err.value)


@pytest.mark.parametrize("forcing", drives()[:1] + drives()[2:], ids=repr)
def test_drive_response_recovers_a_first_order_lag(forcing):
    """A bed whose energy relaxes to the base's v_b² with time constant τ (the thesis's estimate of
    §6.4, Eq. 6.1: 1/b ≈ 0.015 s) lags the modulation by atan(2π f_m τ); measure.drive_response
    finds it from a KE series sampled every 1e-5 s, as for thesis Table 6.1."""
    tau, dt, every = 0.015, 1e-6, 10
    cycles = 12
    t = np.arange(int(round(cycles * forcing.period / dt))) * dt
    drive = forcing.velocity(t) ** 2
    decay = math.exp(-dt / tau)  # exact relaxation over a step with v_b² held
    energy, _ = lfilter([1 - decay], [1, -decay], drive, zi=[decay * float(np.mean(drive))])
    settled = t >= 4 * forcing.period  # whole modulation cycles after the transient
    ke, ts = energy[settled][::every], t[settled][::every]
    lines = {round(r["frequency_hz"]): r for r in measure.drive_response(ke, ts, forcing)}
    fm = forcing.modulation_frequency
    slow = lines[round(fm)]
    assert slow["reference"] == "base_velocity_squared"
    assert slow["phase_lag_rad"] == pytest.approx(math.atan(2 * math.pi * fm * tau), abs=2e-3)
    assert slow["lag_time_s"] == pytest.approx(slow["phase_lag_rad"] / (2 * math.pi * fm))
    assert lines[11100]["reference"] == "base_position"
    # from the onset: the lag plus the phase of the envelope's own line (for DC40 the centre of
    # the high part, 0.2 of a cycle; for the sine envelope its maximum at t = 0)
    centre = 0.5 * forcing.duty if isinstance(forcing, SquareAMForcing) else 0.0
    onset = (slow["phase_lag_rad"] + 2 * math.pi * centre) % (2 * math.pi)
    assert slow["phase_from_onset_rad"] == pytest.approx(onset, abs=1e-3)


def test_continuum_steps_resolve_the_carrier_and_phase_over_the_modulation(scene_dict):
    """The time-resolved continuum model takes Δt ≤ (carrier period)/40 under a modulated drive
    (the carrier sets the frame force) and phase-averages over the modulation period."""
    from mpi4py import MPI
    from verification_helpers import petsc_options

    from granpetsc.hydro.model import STEPS_PER_PERIOD_MIN, KineticRZModel

    scene_dict["forcing"] = {"model": "sine_am", "frequency": 400.0, "modulation_frequency": 38.2,
                             "amplitude": 1e-4}
    model = KineticRZModel(scene_from_dict(scene_dict), MPI.COMM_WORLD)
    with petsc_options():
        dt_max = model.set_default_options()
    assert model.period * model.scales.time == pytest.approx(1 / 38.2)
    assert dt_max * model.scales.time == pytest.approx(1 / 400.0 / STEPS_PER_PERIOD_MIN)
