#!/usr/bin/env python3
"""Kinetic-energy response to an AM drive: carrier-averaged continuum model beside the DEM
(thesis ch. 6, Table 6.1, §6.4 Eq. 6.1–6.2).

Runs the continuum scene (default ``configs/am_dc40_averaged.yaml``: kinetic_rz with the
``square_am_averaged`` forcing, DC40) and the DEM scene on the same drive (default
``configs/dem_am_square_dc40.yaml``: the resolved 11.1 kHz carrier), and prints for each the total
kinetic energy's line at the modulation frequency f_m (amplitude over the mean, lag behind the
drive's V² line in rad and s, phase from the onset as thesis Table 6.1), the phases at the
Table 6.1 lines (10.3, 20.1, 40.05 Hz; with t from the start of the record, as an FFT of it gives
them: lines off the modulation's harmonics have no phase against the drive), and the first-order
lag model τ dK/dt = c0 + c1 V² − K fitted to K(t) (:mod:`granpetsc.diagnostics.response`),
beside the thesis's 1/b = 0.015 s.
Both series are analysed after the DEM scene's warm-up (``dem.warmup``), the continuum's to its end.

  tools/am_response_compare.py --out out/am_dc40                         # DEM 2 s, one seed
  tools/am_response_compare.py --out /tmp/am --dem-duration 0.5           # short DEM
  tools/am_response_compare.py --out /tmp/am --no-dem                     # continuum only
  tools/am_response_compare.py --out /tmp/am --onset-cycles 5             # settle low first

``--onset-cycles N`` holds both drives at the low level for N modulation cycles first (the
forcings' ``onset_cycles``: the DEM start-up that settles the bed at the low level before the
modulation starts). ``--continuum-set`` / ``--dem-set`` pass KEY=VALUE overrides (e.g.
``forcing.duty=0.2`` on both for DC20). Writes am_compare.md, .json, .png under ``--out``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _simrun  # noqa: E402

#: Thesis Table 6-1 (DC40, 20 grains, lines 1131-1136): phase angle [rad] at each line [Hz].
THESIS_TABLE_6_1 = {10.3: -1.715, 20.1: 2.55, 40.05: 1.627}
#: Thesis §6.4, line 1115: the time constant 1/b of the energy rise [s].
THESIS_TAU = 0.015


def kinetic_energy_series(model_cls, scene, to_joule=None):
    """(t [s], K [J], wall s, summary) of a run of ``scene`` by ``model_cls``; ``to_joule(K)``
    converts the K of its result.h5 to J (None: it is in J)."""
    import h5py

    def read(out):
        with h5py.File(Path(out) / "result.h5", "r") as f:
            return f["timeseries/t"][()], f["timeseries/kinetic_energy"][()]

    summary, wall, (t, k) = _simrun.run_model_in_process(model_cls, scene, "am_compare_", read)
    return t, k if to_joule is None else to_joule(k), wall, summary


def continuum_series(scene):
    """(t [s], K [J], wall s, summary) of a kinetic_rz run of ``scene`` (K in scaled units in
    result.h5)."""
    from granpetsc.hydro.model import KineticRZModel
    from granpetsc.hydro.scales import Scales

    s = Scales(diameter=scene.grains.diameter, particle_density=scene.grains.density)
    return kinetic_energy_series(KineticRZModel, scene, lambda k: k * s.pressure * s.length ** 3)


def dem_series(scene):
    """(t [s], K [J], wall s, summary) of a DEM run of ``scene``."""
    from granpetsc_dem.model import DEMModel

    return kinetic_energy_series(DEMModel, scene)


def analyse(t, k, averaged, t_start):
    """Figures of K(t) for t ≥ t_start against the carrier-averaged drive ``averaged``."""
    import numpy as np

    from granpetsc.diagnostics import response as R

    keep = t >= t_start
    t, k = t[keep], k[keep]
    fm = averaged.modulation_frequency

    def drive_square(x):
        return averaged.rms_velocity_at(x) ** 2

    c = R.line(t, k, fm)
    lag = R.phase_lag(t, k, drive_square(t), fm)
    fit = R.first_order_fit(t, k, drive_square, fm)
    return {"window_s": [float(t[0]), float(t[-1])], "samples": int(t.size),
            "mean_J": float(np.trapz(k, t) / (t[-1] - t[0])), "amplitude_J": float(abs(c)),
            "phase_lag_rad": lag, "lag_time_s": lag / (2 * math.pi * fm),
            "phase_from_onset_rad": R.phase_from_onset(t, k, fm),
            "table_6_1_phases": {f: R.phase_from_onset(t - t[0], k, f) for f in THESIS_TABLE_6_1},
            "fit": fit}


def table(results, fm):
    header = ["", "KE line / mean", f"lag behind V² at {fm:g} Hz (rad)", "lag time (ms)",
              "phase from onset (rad)"] + [f"phase at {f:g} Hz" for f in THESIS_TABLE_6_1] + [
              "fitted τ (ms)", "τ fit R²", "lag of the fit (rad)"]
    rows = []
    for name, r in results.items():
        fit = r["fit"]
        rows.append([name, f"{r['amplitude_J'] / r['mean_J']:.3f}", f"{r['phase_lag_rad']:.2f}",
                     f"{1e3 * r['lag_time_s']:.1f}", f"{r['phase_from_onset_rad']:.2f}"]
                    + [f"{_wrap(r['table_6_1_phases'][f]):.2f}" for f in THESIS_TABLE_6_1]
                    + [f"{1e3 * fit['tau_s']:.1f}", f"{fit['r2']:.3f}", f"{fit['lag_rad']:.2f}"])
    rows.append(["thesis, DC40 (Table 6.1; §6.4's τ at this f_m)", "–", "–", "21.9 (line 1117)",
                 "2.55"]
                + [f"{v:.3f}" for v in THESIS_TABLE_6_1.values()]
                + [f"{1e3 * THESIS_TAU:.0f} (line 1115)", "–",
                   f"{math.atan(2 * math.pi * fm * THESIS_TAU):.2f}"])
    return _simrun.markdown_table(header, rows)


def _wrap(angle):
    """An angle in (−π, π], as Table 6.1 prints them."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def plot(series, averaged, path):
    import numpy as np

    plt = _simrun.pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, (t, k) in series.items():
        last = t >= t[-1] - 3 * averaged.period
        ax.plot(t[last] - t[last][0], 1e6 * k[last] / np.mean(k[last]), lw=0.8, label=name)
    t = np.linspace(0, 3 * averaged.period, 2000)
    tt = t + series[next(iter(series))][0][-1] - 3 * averaged.period
    v2 = averaged.rms_velocity_at(tt) ** 2
    ax.plot(t, 1e6 * v2 / v2.mean(), "k--", lw=0.8, label="V(t)² (drive)")
    ax.set_xlabel("t over the last 3 modulation cycles (s)")
    ax.set_ylabel("K / mean K, V² / mean V² (×1e6)")
    ax.legend(fontsize=8)
    _simrun.save_figure(fig, path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default=str(_simrun.REPO / "configs" / "am_dc40_averaged.yaml"))
    ap.add_argument("--dem-scene", default=str(_simrun.REPO / "configs" / "dem_am_square_dc40.yaml"))
    ap.add_argument("--no-dem", action="store_true", help="the continuum model only")
    ap.add_argument("--dem-duration", type=float, help="s sampled by the DEM (default: the scene's)")
    ap.add_argument("--dem-warmup", type=float, help="s of DEM warm-up (default: the scene's)")
    ap.add_argument("--seed", type=int, help="DEM seed (default: the scene's)")
    ap.add_argument("--onset-cycles", type=int, default=0,
                    help="modulation cycles at the low level before the modulation starts")
    ap.add_argument("--continuum-set", nargs="*", default=[], metavar="KEY=VALUE")
    ap.add_argument("--dem-set", nargs="*", default=[], metavar="KEY=VALUE")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)

    from granpetsc.config import build_forcing, load_scene

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    onset = [f"forcing.onset_cycles={args.onset_cycles}"] if args.onset_cycles else []
    dem_sets = list(args.dem_set) + onset
    dem_sets += [f"dem.duration={args.dem_duration!r}"] if args.dem_duration is not None else []
    dem_sets += [f"dem.warmup={args.dem_warmup!r}"] if args.dem_warmup is not None else []
    dem_sets += [f"dem.seed={args.seed}"] if args.seed is not None else []
    dem_scene = load_scene(args.dem_scene, dem_sets)
    warmup = dem_scene.section("dem").warmup
    scene = load_scene(args.scene, list(args.continuum_set) + onset)
    averaged = build_forcing(scene)
    fm = averaged.modulation_frequency

    results, series = {}, {}
    t, k, wall, summary = continuum_series(scene)
    results["continuum (carrier-averaged)"] = analyse(t, k, averaged, warmup)
    results["continuum (carrier-averaged)"]["wall_s"] = wall
    series["continuum"] = (t[t >= warmup], k[t >= warmup])
    print(f"continuum: {t[-1]:.3g} s simulated in {wall:.1f} s wall ({summary['steps']} steps), "
          f"lag {results['continuum (carrier-averaged)']['phase_lag_rad']:.2f} rad", flush=True)
    if not args.no_dem:
        t, k, wall, _ = dem_series(dem_scene)
        results["DEM"] = analyse(t, k, averaged, warmup)
        results["DEM"]["wall_s"] = wall
        series["DEM"] = (t, k)
        print(f"DEM: {t[-1] - t[0]:.3g} s sampled after {warmup:g} s in {wall:.1f} s wall, lag "
              f"{results['DEM']['phase_lag_rad']:.2f} rad", flush=True)
    text = table(results, fm)
    text += (f"\n\nDrive: {averaged!r}; analysis from t = {warmup:g} s (the DEM warm-up). The "
             "phase from the onset is −arg of the K line at f_m with t = 0 at a switch to the high "
             "level (Table 6.1's convention as read in tools/dem_am_response.py); the phases at "
             "the Table 6.1 lines take t from the start of the record.")
    print("\n" + text)
    (out / "am_compare.md").write_text(text + "\n")
    _simrun.write_json(out / "am_compare.json", {"results": results, "argv": argv or sys.argv[1:]})
    plot(series, averaged, out / "am_compare.png")
    print(f"wrote {out}/am_compare.md, am_compare.json, am_compare.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
