#!/usr/bin/env python3
"""The 38.2 Hz cell (thesis ch. 4, Figs. 4.9–4.10): ATD continuum profiles against event-driven MD.

Runs ``configs/edmd_38hz.yaml`` (hard-sphere MD, ``--md-warmup`` + ``--md-collisions``
collisions, ``--realisations`` seeds on ``--ranks`` ranks) and its continuum partner
``configs/nmr_38hz_thesis_radius.yaml`` (ATD-Jenkins, same grains, cell, restitutions and drive),
then tabulates the cycle- and radially averaged T*(z*) and φ(z*) of both on the same 32 rows, the
mean dilute sound speed c* = √(5T*/3) (thesis: 1.17 ATD-Jenkins, 1.1 NMR) and the base values.
With ``--sensitivity`` it also measures the effect of the inelastic-collapse rules (TC threshold
edmd.tc × elastic-below edmd.v_min) on shorter MD runs.  Writes ``OUT/edmd_38hz.md``, ``.json``
and ``.png``; every run's directory is kept under OUT.

  tools/edmd_38hz.py --out /tmp/e38                          # full thesis lengths
  tools/edmd_38hz.py --out /tmp/e38 --md-warmup 100000 --md-collisions 300000 --atd-cycles 8
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _simrun as sr  # noqa: E402

MD_SCENE = sr.REPO / "configs" / "edmd_38hz.yaml"
ATD_SCENE = sr.REPO / "configs" / "nmr_38hz_thesis_radius.yaml"
SENS_TC = (1e-6, 4e-5)
SENS_VMIN = (0.0, 1e-3, 1e-2)


def run(args, scene, outdir, sets, ranks):
    cmd = sr.run_command(args.granpetsc, scene, outdir, sets=list(sets) + args.set, ranks=ranks,
                         mpiexec=args.mpiexec)
    res = sr.run_simulation(cmd, outdir, reuse=args.reuse)
    if res.returncode != 0 or res.summary is None:
        raise SystemExit(f"run failed ({outdir}):\n{sr.error_paragraph(res.stderr)}")
    return res.summary


def md_sets(args, warmup, collisions, extra=()):
    return [f"edmd.warmup_collisions={warmup}", f"edmd.collisions={collisions}",
            f"edmd.realisations={args.realisations}", *extra]


def profile_rows(md, atd):
    import numpy as np

    z = np.array(md["profiles"]["z_star"], float)
    za = np.array(atd["profiles"]["z_star"], float)
    rows = []
    for key in ("T_star", "phi"):
        a = np.interp(z, za, np.array(atd["profiles"][key], float))
        m = np.array(md["profiles"][key], float)
        rows.append((key, a, m))
    return z, rows


def sensitivity(args, out):
    rows = []
    for tc in SENS_TC:
        for vmin in SENS_VMIN:
            s = run(args, MD_SCENE, out / f"md_tc{tc:g}_vmin{vmin:g}",
                    md_sets(args, args.sens_warmup, args.sens_collisions,
                            (f"edmd.tc={tc!r}", f"edmd.v_min={vmin!r}")), args.ranks)
            e = s["edmd"]
            c = e["counts"]
            rows.append({"tc_s": tc, "v_min_m_s": vmin, "c_star_mean": s["sound_speed_star_mean"],
                         "T0_star": s["base"]["T_star"], "phi0": s["base"]["phi"],
                         "heat_flux_W_m2": s["base"]["heat_flux"],
                         "tc_fraction": e["tc_fraction"], "slow_fraction": e["slow_elastic_fraction"],
                         "pair_fraction": c["pair"] / max(c["collisions"], 1),
                         "simulated_s": sum(e["sampled_time_s"]),
                         "collisions_per_s": s["collisions_per_second"]})
    return rows


def plot(path, z, rows, md):
    import numpy as np

    plt = sr.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    for ax, (key, a, m) in zip(axes, rows):
        ax.plot(a, z, "-", label="ATD-Jenkins (continuum)")
        spread = np.array(md["profiles"].get(f"{key}_spread", [0] * len(z)), float)
        ax.errorbar(m, z, xerr=spread, fmt="o", ms=3, label="event-driven MD")
        ax.set_xlabel("T*" if key == "T_star" else "φ")
        ax.set_ylabel("z*")
        ax.legend(fontsize=8)
    axes[0].set_title("38.2 Hz cell, cycle average (cf. thesis Fig. 4.9)")
    axes[1].set_title("packing fraction (cf. Fig. 4.10)")
    sr.save_figure(fig, path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sr.add_common_arguments(ap, "edmd_38hz_out", ranks_default=2)
    ap.add_argument("--md-warmup", type=int, default=1_000_000)
    ap.add_argument("--md-collisions", type=int, default=2_000_000)
    ap.add_argument("--realisations", type=int, default=2)
    ap.add_argument("--atd-cycles", type=int, default=None, help="numerics.cycles of the ATD run")
    ap.add_argument("--sensitivity", action="store_true",
                    help="also run the tc × v_min matrix (inelastic-collapse rules)")
    ap.add_argument("--sens-warmup", type=int, default=100_000)
    ap.add_argument("--sens-collisions", type=int, default=300_000)
    ap.add_argument("--reuse", action="store_true", help="reuse finished runs in OUT")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    md = run(args, MD_SCENE, out / "md", md_sets(args, args.md_warmup, args.md_collisions),
             args.ranks)
    atd_sets = [f"numerics.cycles={args.atd_cycles}"] if args.atd_cycles else []
    atd = run(args, ATD_SCENE, out / "atd", atd_sets, args.ranks)
    z, rows = profile_rows(md, atd)
    table = [[sr.fmt(z[k], ".3f"), sr.fmt(float(rows[0][1][k])), sr.fmt(float(rows[0][2][k])),
              sr.fmt(float(rows[1][1][k])), sr.fmt(float(rows[1][2][k]))] for k in range(len(z))]
    text = ["# 38.2 Hz cell: ATD-Jenkins vs event-driven MD (thesis Figs. 4.9–4.10)", "",
            f"MD: {md['collisions']} sampled collisions over {md['edmd']['realisations']} "
            f"realisations ({sum(md['edmd']['sampled_time_s']):.3g} s simulated); "
            f"ATD: {atd.get('cycles_run')} cycles, status {atd.get('status')}.", "",
            sr.markdown_table(["quantity", "ATD", "MD"], [
                ["mean c* = √(5T*/3) (thesis: ATD 1.17, NMR 1.1)",
                 sr.fmt(atd.get("sound_speed_star_mean")), sr.fmt(md.get("sound_speed_star_mean"))],
                ["base T*", sr.fmt(atd["base"].get("T_star")), sr.fmt(md["base"].get("T_star"))],
                ["base φ", sr.fmt(atd["base"].get("phi")), sr.fmt(md["base"].get("phi"))],
                ["base heat flux [W/m²]", sr.fmt(atd["base"].get("heat_flux")),
                 sr.fmt(md["base"].get("heat_flux"))]]), "",
            "MD base values are those of the row holding the centres of grains on the base (the "
            "rows below it hold no centre; φ is the centre density × grain volume). The ATD's base "
            "flux is the wall flux of the shaking frame, where the drive enters as a body force: "
            "not the same quantity as the MD's energy given by base impacts.", "",
            sr.markdown_table(["z*", "T* ATD", "T* MD", "φ ATD", "φ MD"], table)]
    result = {"md": {k: md[k] for k in ("profiles", "base", "sound_speed_star_mean", "collisions")},
              "atd": {k: atd.get(k) for k in ("profiles", "base", "sound_speed_star_mean")}}
    if args.sensitivity:
        sens = sensitivity(args, out)
        result["sensitivity"] = sens
        text += ["", "## Inelastic-collapse rules (shorter MD runs)", "",
                 sr.markdown_table(
                     ["tc [s]", "v_min [m/s]", "mean c*", "T0*", "φ0", "flux [W/m²]",
                      "TC fraction", "slow fraction", "pair fraction", "simulated [s]",
                      "collisions/s"],
                     [[sr.fmt(r["tc_s"]), sr.fmt(r["v_min_m_s"]), sr.fmt(r["c_star_mean"], ".4f"),
                       sr.fmt(r["T0_star"], ".4f"), sr.fmt(r["phi0"], ".4f"),
                       sr.fmt(r["heat_flux_W_m2"], ".4f"), sr.fmt(r["tc_fraction"], ".3f"),
                       sr.fmt(r["slow_fraction"], ".3f"), sr.fmt(r["pair_fraction"], ".2f"),
                       sr.fmt(r["simulated_s"], ".3g"), sr.fmt(r["collisions_per_s"], ".3g")]
                      for r in sens])]
    (out / "edmd_38hz.md").write_text("\n".join(text) + "\n")
    sr.write_json(out / "edmd_38hz.json", result)
    plot(out / "edmd_38hz.png", z, rows, md)
    print("\n".join(text))
    return 0


if __name__ == "__main__":
    sr.run_main(main)
