#!/usr/bin/env python3
"""Thesis Fig. 5.15: the base heat-flux energy integral I_e* = I_e/(g d)² against the base
temperature T* = θ/(g d) at V_b* = V/√(g d) = 1.74 (the 11.1 kHz drive, 0.74 m/s peak to peak) for
the Richman (Eq. 3.34), Warr–Huntley (Eq. 5.3) and Kumaran (Eq. 5.4) base walls, e_b = 0.70.

All three in the form J = P I_e/(4√(2π) θ^{3/2}) (Eq. 5.3; granpetsc_walls.vibrating), so I_e* is a
function of T*, V_b* and e_b only. Prints a table (I_e* < 0: the base takes energy out of the bed)
and the temperature where each changes sign; writes ``fig5_15.md``, ``.json`` and, if matplotlib
is importable, ``.png`` (|I_e*| on a log scale, dashed where I_e* < 0) under ``--out``.
The thesis gives the figure but no values in its text; what the text says (line 946: the Warr
model is comparable with Richman's at high T*, with substantial discrepancies at low T*) is
checked by tests/test_walls_ch5.py.

  tools/fig5_15_wall_flux.py --out /tmp/fig515
  tools/fig5_15_wall_flux.py --vb 1.17 --e 0.9 --tmin 0.1 --tmax 100
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from granpetsc_walls.kumaran import KumaranWall
from granpetsc_walls.richman import RichmanWall
from granpetsc_walls.warr_huntley import WarrHuntleyWall

WALLS = {"richman": RichmanWall, "warr_huntley": WarrHuntleyWall, "kumaran": KumaranWall}


def energy_integrals(t_star, vb_star, e):
    """{wall: I_e*(T*)} at V_b* and e_b (units g = d = 1: I_e* = I_e, T* = θ, V_b* = V)."""
    t_star = np.asarray(t_star, dtype=float)
    return {name: cls(None, restitution=e, rms_velocity=vb_star).energy_integral(t_star)
            for name, cls in WALLS.items()}


def sign_change(name, vb_star, e, lo=1e-4, hi=1e6):
    """T* where wall ``name``'s I_e* changes sign (it takes energy out above it)."""
    wall = WALLS[name](None, restitution=e, rms_velocity=vb_star)
    return brentq(lambda t: float(wall.energy_integral(t)), lo, hi, xtol=1e-12, rtol=1e-12)


def table(vb_star, e, t_star):
    values = energy_integrals(t_star, vb_star, e)
    rows = [{"T_star": float(t), **{k: float(v[i]) for k, v in values.items()}}
            for i, t in enumerate(t_star)]
    zeros = {k: sign_change(k, vb_star, e) for k in WALLS}
    return rows, zeros


def markdown(rows, zeros, vb_star, e):
    lines = [f"# Fig. 5.15: I_e* against T* at V_b* = {vb_star}, e_b = {e}", "",
             "| T* | Richman | Warr–Huntley | Kumaran | WH/Richman |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['T_star']:.4g} | {r['richman']:.5g} | {r['warr_huntley']:.5g} | "
                     f"{r['kumaran']:.5g} | {r['warr_huntley'] / r['richman']:.4g} |")
    lines += ["", "T* above which the base takes energy out (I_e* < 0): "
              + ", ".join(f"{k} {v:.4g}" for k, v in zeros.items()), ""]
    return "\n".join(lines)


def plot(rows, vb_star, e, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    t = np.geomspace(rows[0]["T_star"], rows[-1]["T_star"], 400)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for (name, value), label in zip(energy_integrals(t, vb_star, e).items(),
                                    ("Richman (Eq. 3.34)", "Warr–Huntley (Eq. 5.3)",
                                     "Kumaran (Eq. 5.4)")):
        line, = ax.loglog(t, np.where(value > 0, value, np.nan), label=label)
        ax.loglog(t, np.where(value < 0, -value, np.nan), "--", color=line.get_color())
    ax.set_xlabel("T*")
    ax.set_ylabel("|I_e*|  (dashed: I_e* < 0)")
    ax.set_title(f"V_b* = {vb_star}, e_b = {e}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vb", type=float, default=1.74, help="V_b* = V_rms/sqrt(g d) (1.74)")
    ap.add_argument("--e", type=float, default=0.70, help="particle-base restitution (0.70)")
    ap.add_argument("--tmin", type=float, default=0.01)
    ap.add_argument("--tmax", type=float, default=100.0)
    ap.add_argument("--points", type=int, default=13)
    ap.add_argument("--out", type=Path, default=None, help="directory for fig5_15.md/json/png")
    args = ap.parse_args(argv)
    t_star = np.geomspace(args.tmin, args.tmax, args.points)
    rows, zeros = table(args.vb, args.e, t_star)
    text = markdown(rows, zeros, args.vb, args.e)
    print(text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "fig5_15.md").write_text(text)
        (args.out / "fig5_15.json").write_text(json.dumps(
            {"V_b_star": args.vb, "restitution": args.e, "rows": rows,
             "sign_change_T_star": zeros}, indent=1))
        if plot(rows, args.vb, args.e, args.out / "fig5_15.png"):
            print(f"wrote {args.out / 'fig5_15.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
