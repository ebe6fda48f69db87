#!/usr/bin/env python3
"""Kinetic-energy response of a DEM bed to a square-wave amplitude-modulated drive (thesis ch. 6).

Runs the ``dem`` model on ``--scene`` (default ``configs/dem_am_square_dc40.yaml``: 20 grains,
11.1 kHz carrier, 20 Hz square modulation, high level 0.23 m/s, low level half of it) for each duty
cycle and seed, and tabulates the total kinetic energy's line at the modulation frequency: its
amplitude, its phase lag behind the drive's v_b² line (the lag of the bed behind the envelope),
that lag as a time, and its phase from the switch to the high level (the convention of thesis
Table 6.1: 2.55 rad at 20 Hz for DC40, a 0.0219 s lag), as mean ± standard deviation over the
seeds.  Beside it, the thesis's estimate of the lag from transient heat conduction in a dilute
elastic gas (§6.4, Eq. 6.1: 1/b ≈ 0.015 s).  Writes ``am_response.md``, ``am_response.json`` and
``am_response.png`` (KE spectrum 0–300 Hz as Fig. 6.12, and the KE over the last modulation
cycles with the envelope, as Fig. 6.11) under ``--out``.

  tools/dem_am_response.py --out out/dem_am
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _simrun  # noqa: E402

#: Thesis Table 6.1 (DC40, 20 Hz): phase from the drive's onset [rad].
THESIS_DC40_PHASE = 2.55
#: Thesis §6.4 (Eq. 6.1, Fig. 6.13): time constant 1/b of a dilute elastic gas's energy rise [s].
THESIS_LAG_TIME_CONSTANT = 0.015


def run_one(scene_path, duty, seed, warmup=None, duration=None):
    """One DEM run: the modulation-frequency KE line and the KE series (t, KE, f, |FFT|)."""
    import h5py
    from mpi4py import MPI

    from granpetsc.config import load_scene
    from granpetsc_dem.model import DEMModel

    sets = [f"forcing.duty={duty!r}", f"dem.seed={seed}"]
    sets += [f"dem.warmup={warmup!r}"] if warmup is not None else []
    sets += [f"dem.duration={duration!r}"] if duration is not None else []
    scene = load_scene(scene_path, sets)
    with tempfile.TemporaryDirectory(prefix="dem_am_") as out:
        start = time.perf_counter()
        summary = DEMModel(scene, MPI.COMM_SELF).run(out)
        wall = time.perf_counter() - start
        with h5py.File(Path(out) / "result.h5", "r") as f:
            series = {k: f["timeseries"][k][()] for k in ("t", "kinetic_energy", "fft_frequency",
                                                          "fft_amplitude")}
    slow = summary["kinetic_energy"]["drive"][0]
    return {"duty": duty, "seed": seed, "modulation_hz": slow["frequency_hz"],
            "amplitude_J": slow["amplitude_J"], "mean_J": summary["kinetic_energy"]["mean_J"],
            "phase_lag_rad": slow["phase_lag_rad"], "lag_time_s": slow["lag_time_s"],
            "phase_from_onset_rad": slow["phase_from_onset_rad"],
            "heat_flux_W_m2": summary["base"]["heat_flux"], "wall_s": wall}, series


def circular_mean_std(angles):
    """Mean direction [0, 2π) and circular standard deviation [rad] of phases."""
    import numpy as np

    z = np.mean(np.exp(1j * np.asarray(angles, float)))
    spread = math.sqrt(max(0.0, -2.0 * math.log(max(abs(z), 1e-300))))  # max(0.0, -0.0) is +0.0
    return float(np.angle(z) % (2 * math.pi)), spread


def summarise(rows):
    """Per duty cycle: mean ± std over seeds of the modulation-line figures."""
    import numpy as np

    out = []
    for duty in sorted({r["duty"] for r in rows}):
        group = [r for r in rows if r["duty"] == duty]
        fm = group[0]["modulation_hz"]
        lag, lag_sd = circular_mean_std([r["phase_lag_rad"] for r in group])
        onset, onset_sd = circular_mean_std([r["phase_from_onset_rad"] for r in group])
        amp = np.array([r["amplitude_J"] / r["mean_J"] for r in group])
        out.append({"duty": duty, "seeds": len(group), "modulation_hz": fm,
                    "relative_amplitude": float(amp.mean()), "relative_amplitude_sd": float(amp.std()),
                    "phase_lag_rad": lag, "phase_lag_sd": lag_sd,
                    "lag_time_s": lag / (2 * math.pi * fm), "phase_from_onset_rad": onset,
                    "phase_from_onset_sd": onset_sd})
    return out


def table(summary):
    header = ["duty", "seeds", "KE line / mean KE", "lag behind v_b² (rad)", "lag time (ms)",
              "phase from onset (rad)", "thesis (rad)"]
    rows = [[f"{s['duty']:.2f}", s["seeds"],
             f"{s['relative_amplitude']:.3f} ± {s['relative_amplitude_sd']:.3f}",
             f"{s['phase_lag_rad']:.2f} ± {s['phase_lag_sd']:.2f}", f"{1e3 * s['lag_time_s']:.1f}",
             f"{s['phase_from_onset_rad']:.2f} ± {s['phase_from_onset_sd']:.2f}",
             f"{THESIS_DC40_PHASE:.2f}" if math.isclose(s["duty"], 0.4) else "–"] for s in summary]
    fm = summary[0]["modulation_hz"] if summary else 20.0
    estimate = math.atan(2 * math.pi * fm * THESIS_LAG_TIME_CONSTANT)
    return (_simrun.markdown_table(header, rows)
            + f"\n\nThesis §6.4 estimate (first-order lag, 1/b = {THESIS_LAG_TIME_CONSTANT:g} s): "
            f"{estimate:.2f} rad behind the envelope at {fm:g} Hz.")


def plot(series_by_duty, path, scene_path):
    plt = _simrun.pyplot()
    import numpy as np

    from granpetsc.config import build_forcing, load_scene

    fig, (ax_f, ax_t) = plt.subplots(2, 1, figsize=(7, 6))
    for duty, s in series_by_duty.items():
        keep = s["fft_frequency"] <= 300.0
        ax_f.plot(s["fft_frequency"][keep], 1e6 * s["fft_amplitude"][keep], label=f"DC{round(100 * duty)}")
        forcing = build_forcing(load_scene(scene_path, [f"forcing.duty={duty!r}"]))
        last = s["t"] >= s["t"][-1] - 3 * forcing.period
        ax_t.plot(s["t"][last], 1e6 * s["kinetic_energy"][last], lw=0.6, label=f"KE, DC{round(100 * duty)}")
    ke_top = ax_t.get_ylim()[1]
    t = np.linspace(*ax_t.get_xlim(), 4000)
    ax_t.plot(t, ke_top * forcing.envelope(t), "k--", lw=0.8, label="envelope (last duty, scaled)")
    ax_f.set_xlabel("frequency (Hz)")
    ax_f.set_ylabel("|KE| spectrum (µJ)")
    ax_f.legend()
    ax_t.set_xlabel("t (s)")
    ax_t.set_ylabel("total kinetic energy (µJ)")
    ax_t.legend(fontsize=8)
    _simrun.save_figure(fig, path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default=str(_simrun.REPO / "configs" / "dem_am_square_dc40.yaml"))
    ap.add_argument("--duties", nargs="+", type=float, default=[0.2, 0.4])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    ap.add_argument("--warmup", type=float, help="s before sampling (default: the scene's)")
    ap.add_argument("--duration", type=float, help="s sampled (default: the scene's, 2 s)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, series_by_duty = [], {}
    for duty in args.duties:
        for seed in args.seeds:
            row, series = run_one(args.scene, duty, seed, args.warmup, args.duration)
            rows.append(row)
            series_by_duty.setdefault(duty, series)
            print(f"duty {duty:.2f} seed {seed}: lag {row['phase_lag_rad']:.2f} rad behind v_b^2, "
                  f"{row['phase_from_onset_rad']:.2f} rad from onset ({row['wall_s']:.1f} s)", flush=True)
    summary = summarise(rows)
    text = table(summary)
    print("\n" + text)
    (out / "am_response.md").write_text(text + "\n")
    _simrun.write_json(out / "am_response.json", {"runs": rows, "summary": summary})
    plot(series_by_duty, out / "am_response.png", args.scene)
    print(f"wrote {out}/am_response.md, am_response.json, am_response.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
