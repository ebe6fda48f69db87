"""The figures a physicist compares with the thesis, from a run's result.h5 and summary.json, or
from a sweep directory (issue 10 §4).  The one plotting module of granpetsc: the tools
``overlay_profiles.py`` and ``compare_closures.py`` are thin wrappers around it.

- :func:`profiles`: radially averaged T*(z*) and φ(z*), cycle-averaged (thick) and at each phase;
- :func:`fields`: r–z maps of φ, T*, the velocity (arrows over the speed) and the vorticity
  Ω* = ½(∂u*/∂z* − ∂v*/∂r*) at one phase (or the cycle average);
- :func:`timeseries`: grain count and energy against time (what the model wrote);
- :func:`velocity_distributions`: the DEM's pdfs of v_r, v_θ, v_z per sampling region with their
  Gaussian fits (thesis Figs. 5.5, 6.4–6.5);
- :func:`sweep`: a swept scalar against its parameters (a line for one axis, a map for two);
- :func:`overlay`, :func:`compare_closures`: several runs on one figure.

matplotlib is imported only when a figure is drawn (Agg backend, no pyplot state); every PNG is
written atomically.  Any model's result.h5 works (continuum, DEM, EDMD): missing groups are
skipped.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from granpetsc.errors import InputError

#: The PNGs a run writes into OUTDIR (unless ``output.plots: false``).
DEFAULT_PLOTS = {"profiles": "plot_profiles.png", "fields": "plot_fields.png",
                 "timeseries": "plot_timeseries.png"}


#: The result.h5 group of the DEM's velocity distributions (granpetsc_dem.vdist.write_h5).
VDIST = "velocity_distributions"


# ----------------------------------------------------------------------------- reading


def _figure(ncols=1, nrows=1, size=(4.2, 4.2)):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size[0] * ncols, size[1] * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def save(fig, path, dpi=110):
    """Lay out and write ``fig`` to ``path`` (PNG) atomically; returns the path."""
    from granpetsc.io.atomic import atomic_output

    path = Path(path)
    fig.tight_layout()
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    return path


def load_summary(run_dir) -> dict:
    """summary.json of a run directory (or the path of one)."""
    path = Path(run_dir)
    path = path if path.suffix == ".json" else path / "summary.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{str(path)!r} not found: {str(path.parent)!r} is not a finished run. "
                         "Give the OUTDIR of a `granpetsc run`.") from None


def result_path(run_dir) -> Path:
    """The run's result file: the scene's output.path (from scene.yaml), else result.h5."""
    run_dir = Path(run_dir)
    try:
        import yaml

        name = yaml.safe_load((run_dir / "scene.yaml").read_text())["output"]["path"]
        if (run_dir / name).is_file():
            return run_dir / name
    except Exception:
        pass
    path = run_dir / "result.h5"
    if not path.is_file():
        raise InputError(f"{str(run_dir)!r} has no result.h5: not the OUTDIR of a finished "
                         "`granpetsc run` (or it wrote no fields).")
    return path


class Fields:
    """The grid and field groups of a result.h5 (read once, numpy arrays in memory)."""

    def __init__(self, path):
        import h5py

        self.path = Path(path)
        with h5py.File(self.path, "r") as h5:
            self.attrs = dict(h5.attrs)
            self.d = float(h5.attrs.get("diameter_m", 1.0))
            self.r = h5["grid/r"][...] if "grid/r" in h5 else None
            self.z = h5["grid/z"][...] if "grid/z" in h5 else None
            self.groups = {}
            for name in h5:
                g = h5[name]
                if name in ("grid", "timeseries", VDIST) or not hasattr(g, "keys"):
                    continue
                self.groups[name] = ({k: g[k][...] for k in g if hasattr(g[k], "shape")},
                                     dict(g.attrs))
            self.series = ({k: h5["timeseries"][k][...] for k in h5["timeseries"]}
                           if "timeseries" in h5 else {})

    @property
    def phases(self):
        """[(name, phase in rad)] of the phase groups, by phase."""
        out = [(n, float(a.get("phase_rad", 0.0))) for n, (_, a) in self.groups.items()
               if n.startswith("phase_")]
        return sorted(out, key=lambda x: x[1])

    def radial_average(self, values):
        """Area-weighted (∝ r) radial average of an (nz, nr) field, NaN-aware."""
        w = np.broadcast_to(self.r, values.shape)
        ok = np.isfinite(values)
        num = np.where(ok, values * w, 0.0).sum(axis=1)
        den = np.where(ok, w, 0.0).sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(den > 0, num / den, np.nan)

    def group(self, which=None):
        """(name, arrays) of a phase index, group name, or the default (cycle_average, final)."""
        if isinstance(which, int):
            phases = self.phases
            if not phases:
                raise InputError(f"{str(self.path)!r} has no phase groups: drop --phase.")
            if not 0 <= which < len(phases):
                raise InputError(f"--phase {which}: {str(self.path)!r} has phases 0 to "
                                 f"{len(phases) - 1}.")
            name = phases[which][0]
        elif which is None:
            name = next((n for n in ("cycle_average", "final") if n in self.groups),
                        next(iter(self.groups), None))
            if name is None:
                raise InputError(f"{str(self.path)!r} holds no fields to plot.")
        else:
            name = which
        return name, self.groups[name][0]


# ----------------------------------------------------------------------------- run figures


def _profile(summary, key):
    """(z*, values) of a summary profile with null entries dropped."""
    prof = summary.get("profiles") or {}
    pairs = [(a, b) for a, b in zip(prof.get("z_star", []), prof.get(key, [])) if b is not None]
    return [a for a, _ in pairs], [b for _, b in pairs]


def profiles(run_dir, path=None):
    """T*(z*) and φ(z*): cycle-averaged (black) and at every phase (coloured)."""
    run_dir = Path(run_dir)
    summary = load_summary(run_dir)
    try:
        f = Fields(result_path(run_dir))
    except InputError:
        f = None
    if f is None and not any(_profile(summary, key)[1] for key in ("T_star", "phi")):
        raise InputError(f"{str(run_dir)!r} has no profiles to plot yet: its run stopped before "
                         f"it sampled (no result file, empty summary profiles). Continue it with "
                         f"granpetsc run SCENE -o {run_dir} --resume, then plot it.")
    fig, axes = _figure(2, 1)
    ax_t, ax_p = axes[0]
    if f is not None and f.r is not None:
        import matplotlib

        phases = f.phases
        cmap = matplotlib.colormaps["twilight"]
        zs = f.z / f.d
        for k, (name, phase) in enumerate(phases):
            arrays = f.groups[name][0]
            colour = cmap(k / max(len(phases), 1))
            label = f"{np.degrees(phase):.0f}°"
            if "T_star" in arrays:
                ax_t.plot(f.radial_average(arrays["T_star"]), zs, color=colour, lw=1, label=label)
            if "phi" in arrays:
                ax_p.plot(f.radial_average(arrays["phi"]), zs, color=colour, lw=1, label=label)
    for ax, key, xlabel in ((ax_t, "T_star", "T* (radial average)"), (ax_p, "phi", "φ (radial average)")):
        z, v = _profile(summary, key)
        if v:
            src = (summary.get("profiles") or {}).get("source", "summary")
            ax.plot(v, z, color="k", lw=2.2, label=src.replace("_", " "))
        ax.set(xlabel=xlabel, ylabel="z*")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, ncol=2)
    title = f"{run_dir.name}: {summary.get('model')}, {summary.get('closure') or '—'}, {summary.get('status')}"
    ax_t.set_title(title, fontsize=9)
    return save(fig, path or run_dir / DEFAULT_PLOTS["profiles"])


def _finite_max(values) -> float:
    """Largest finite value (0 if there is none: e.g. the empty bins of a particle run)."""
    values = np.asarray(values)
    finite = values[np.isfinite(values)]
    return float(finite.max()) if finite.size else 0.0


def vorticity_star(f: Fields, u, v):
    """Ω* = ½(∂u*/∂z* − ∂v*/∂r*) of cell-centre velocities (m/s), scaled by √(g d) and d: for
    the models whose result.h5 has no ``vorticity_star`` (the particle models' binned fields)."""
    from granpetsc.constants import GRAVITY

    scale = np.sqrt(GRAVITY * f.d)
    rs, zs = f.r / f.d, f.z / f.d
    us, vs = u / scale, v / scale
    dudz = np.gradient(us, zs, axis=0) if len(zs) > 1 else np.zeros_like(us)
    dvdr = np.gradient(vs, rs, axis=1) if len(rs) > 1 else np.zeros_like(vs)
    return 0.5 * (dudz - dvdr)


def fields(run_dir, path=None, phase=None):
    """r–z maps of φ, T*, velocity arrows and vorticity at phase index ``phase`` (default: the
    first phase if any, else the cycle average)."""
    run_dir = Path(run_dir)
    f = Fields(result_path(run_dir))
    if f.r is None or f.z is None or len(f.r) < 2:
        raise InputError(f"{str(f.path)!r} has no r–z grid (a 1-D model?): nothing to map; "
                         "plot its profiles with --what profiles.")
    if phase is None and f.phases:
        phase = 0
    name, a = f.group(phase)
    rs, zs = f.r / f.d, f.z / f.d
    panels = [("phi", "φ", a.get("phi")), ("T_star", "T*", a.get("T_star"))]
    u, v = a.get("u"), a.get("v")
    fig, axes = _figure(4, 1, size=(2.8, 5.0))
    for ax, (key, label, data) in zip(axes[0][:2], panels):
        if data is None:
            ax.set_axis_off()
            continue
        m = ax.pcolormesh(rs, zs, data, shading="nearest", cmap="viridis")
        fig.colorbar(m, ax=ax, label=label)
        ax.set(xlabel="r*", ylabel="z*", title=label)
    ax_u, ax_w = axes[0][2], axes[0][3]
    if u is not None and v is not None:
        from granpetsc.constants import GRAVITY

        scale = np.sqrt(GRAVITY * f.d)
        speed = np.hypot(u, v) / scale
        m = ax_u.pcolormesh(rs, zs, speed, shading="nearest", cmap="Greys")
        fig.colorbar(m, ax=ax_u, label="|u|/√(gd)")
        if _finite_max(speed) > 0:  # at most ~16 x 32 arrows, whatever the grid
            sr, sz = max(1, len(rs) // 16), max(1, len(zs) // 32)
            R, Z = np.meshgrid(rs[::sr], zs[::sz])
            ax_u.quiver(R, Z, u[::sz, ::sr] / scale, v[::sz, ::sr] / scale, color="tab:red",
                        pivot="mid")
        ax_u.set(xlabel="r*", ylabel="z*", title="velocity")
        w = a.get("vorticity_star")          # written by kinetic_rz from its face velocities
        if w is None:
            w = vorticity_star(f, u, v)
        lim = _finite_max(np.abs(w)) or 1.0
        m = ax_w.pcolormesh(rs, zs, w, shading="nearest", cmap="RdBu_r", vmin=-lim, vmax=lim)
        fig.colorbar(m, ax=ax_w, label="Ω*")
        ax_w.set(xlabel="r*", ylabel="z*", title="vorticity Ω*")
    else:
        ax_u.set_axis_off()
        ax_w.set_axis_off()
    attrs = f.groups[name][1]
    when = (f"phase {np.degrees(attrs['phase_rad']):.0f}°" if "phase_rad" in attrs
            else name.replace("_", " "))
    fig.suptitle(f"{run_dir.name}: {when}", fontsize=9)
    return save(fig, path or run_dir / DEFAULT_PLOTS["fields"])


def timeseries(run_dir, path=None):
    """Grain count and energy (or the DEM's kinetic energy) against time."""
    run_dir = Path(run_dir)
    f = Fields(result_path(run_dir))
    s = f.series
    t = s.get("t")
    panels = [(k, lab) for k, lab in (("grains", "grain count N_g"), ("energy", "energy (scaled)"),
                                      ("kinetic_energy", "kinetic energy (J)")) if k in s]
    if not panels:
        raise InputError(f"{str(f.path)!r} has no time series of grains or energy to plot.")
    fig, axes = _figure(len(panels), 1, size=(4.5, 3.6))
    for ax, (key, label) in zip(axes[0], panels):
        y = s[key]
        x = t if t is not None and len(t) == len(y) else np.arange(len(y))
        ax.plot(x, y, lw=1)
        ax.set(xlabel="t (s)" if x is t else "sample", ylabel=label)
        if key == "grains" and len(y):
            drift = (y[-1] - y[0]) / y[0] if y[0] else 0.0
            ax.set_title(f"relative drift {drift:.2e}", fontsize=9)
            ax.ticklabel_format(axis="y", useOffset=False)
    return save(fig, path or run_dir / DEFAULT_PLOTS["timeseries"])


def velocity_distributions(run_dir, path=None):
    """pdf of the fluctuation c = v − ⟨v⟩ (markers) and its Gaussian fit (line) per region (rows)
    and component v_r, v_θ, v_z (columns): the named phase windows if the run has any (e.g. TR1–TR3),
    else every sample; the legend gives σ_fit and σ²/θ_region."""
    import h5py

    run_dir = Path(run_dir)
    h5path = result_path(run_dir)
    with h5py.File(h5path, "r") as h5:
        if VDIST not in h5:
            raise InputError(f"{str(h5path)!r} has no velocity distributions: add "
                             "dem.velocity_distributions (regions) to the scene of a DEM run.")
        top = h5[VDIST]
        comps = str(top.attrs.get("components", "v_r,v_theta,v_z")).split(",")
        data = {}
        for region in str(top.attrs.get("regions", ",".join(top))).split(","):
            slots = str(top[region].attrs.get("slots", ",".join(top[region]))).split(",")
            named = [s for s in slots if s != "all" and not s.startswith("phase_")]
            data[region] = {s: ({k: top[region][s][k][...] for k in ("edges", "pdf", "fit_pdf")},
                                dict(top[region][s].attrs)) for s in (named or ["all"])}
        frame = str(top.attrs.get("frame", ""))
    fig, axes = _figure(len(comps), len(data), size=(3.6, 3.0))
    for row, (region, slots) in zip(axes, data.items()):
        for c, (ax, comp) in enumerate(zip(row, comps)):
            for k, (slot, (a, attrs)) in enumerate(slots.items()):
                centres = 0.5 * (a["edges"][c][1:] + a["edges"][c][:-1])
                colour = f"C{k}"
                sig = attrs.get(f"{comp}.sigma_fit", np.nan)
                ratio = attrs.get(f"{comp}.sigma2_over_theta_region", np.nan)
                ax.plot(centres, a["pdf"][c], "o", ms=2.5, color=colour,
                        label=f"{slot}: σ={sig:.3g} m/s, σ²/θ={ratio:.2f}")
                ax.plot(centres, a["fit_pdf"][c], "-", lw=1, color=colour)
            ax.set(xlabel=f"{comp} − mean (m/s)", ylabel="pdf (s/m)")
            ax.set_title(f"{region} ({frame} frame)", fontsize=8)
            ax.legend(fontsize=6)
    return save(fig, path or run_dir / "plot_velocity_distributions.png")


def default_plots(run_dir) -> list:
    """The default set of PNGs of a finished run (each figure that applies)."""
    written = []
    for fn in (profiles, fields, timeseries):
        try:
            written.append(fn(run_dir))
        except InputError:
            continue
    return written


# ----------------------------------------------------------------------------- sweeps


#: Columns of a sweep table that are bookkeeping or timing, not results to plot by default.
_NOT_RESULTS = ("point", "ranks", "wall_time_s", "steps", "function_evaluations", "solved_on_ranks")


def sweep(sweep_dir, path=None, y=None):
    """Scalar ``y`` of the sweep table against the parameters: a line for one parameter, a map for
    two (product), lines against the first parameter for more."""
    from granpetsc.sweep.collect import rows

    sweep_dir = Path(sweep_dir)
    manifest, columns, table = rows(sweep_dir)
    params = list(manifest["parameters"])
    numeric = [c for c in columns if c not in params and c not in ("hash", "status", "run_status")
               and any(isinstance(r.get(c), (int, float)) and not isinstance(r.get(c), bool) for r in table)]
    if y is None:
        pref = [c for c in ("base.heat_flux", "base.T_star", "sound_speed_star_mean") if c in numeric]
        y = (pref or [c for c in numeric if c not in _NOT_RESULTS] or [None])[0]
        if y is None:
            raise InputError(f"the sweep in {str(sweep_dir)!r} has no finished point with a numeric "
                             "result yet: run it first (granpetsc sweep status shows what is done).")
    elif y not in columns:
        raise InputError(f"--y {y!r} is not a column of the sweep table; numeric columns: "
                         f"{', '.join(numeric[:30])}.")

    def val(row):
        v = row.get(y)
        return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else np.nan

    fig, axes = _figure(1, 1, size=(5.5, 4.2))
    ax = axes[0][0]
    x_key = params[0]
    xs = list(manifest["parameters"][x_key])
    x_numeric = all(isinstance(x, (int, float)) for x in xs)
    if len(params) == 2 and manifest["mode"] == "product":
        y_key = params[1]
        ys = list(manifest["parameters"][y_key])
        grid = np.full((len(ys), len(xs)), np.nan)
        for row in table:
            grid[ys.index(row[y_key]), xs.index(row[x_key])] = val(row)
        m = ax.pcolormesh(np.arange(len(xs)), np.arange(len(ys)), grid, shading="nearest", cmap="viridis")
        for (j, i), v in np.ndenumerate(grid):
            if np.isfinite(v):
                ax.text(i, j, f"{v:.3g}", ha="center", va="center", fontsize=7, color="w")
        ax.set_xticks(range(len(xs)), [f"{x:g}" if isinstance(x, float) else str(x) for x in xs])
        ax.set_yticks(range(len(ys)), [f"{v:g}" if isinstance(v, float) else str(v) for v in ys])
        ax.set(xlabel=x_key, ylabel=y_key)
        fig.colorbar(m, ax=ax, label=y)
    else:
        others = params[1:]
        lines = {}
        for row in table:
            lines.setdefault(tuple(row[k] for k in others), []).append((row[x_key], val(row)))
        for key, pts in lines.items():
            pts = sorted(pts, key=lambda p: p[0]) if x_numeric else pts
            xv = [p[0] for p in pts] if x_numeric else list(range(len(pts)))
            label = ", ".join(f"{k}={v}" for k, v in zip(others, key)) or None
            ax.plot(xv, [p[1] for p in pts], "o-", label=label)
        if not x_numeric:
            ax.set_xticks(range(len(xs)), [str(x) for x in xs])
        ax.set(xlabel=x_key, ylabel=y)
        if others:
            ax.legend(fontsize=7)
    done = sum(1 for r in table if r["status"] == "done")
    ax.set_title(f"{Path(manifest['sweep_file']).name}: {done}/{len(table)} points done", fontsize=9)
    return save(fig, path or sweep_dir / f"plot_sweep_{y}.png")


# ----------------------------------------------------------------------------- several runs


def base_table(runs):
    """Markdown table of status and base values of (label, summary) pairs."""
    lines = ["| run | status | base T* | base φ | base heat flux W/m² |", "|---|---|---|---|---|"]
    for label, s in runs:
        b = s.get("base", {})
        cells = [f"{b.get(k):.4g}" if isinstance(b.get(k), (int, float)) else "—"
                 for k in ("T_star", "phi", "heat_flux")]
        lines.append(f"| {label} | {s.get('status')} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def overlay(runs, path):
    """T*(z*) and φ(z*) of several (label, summary) runs, continuum or DEM, on one figure."""
    fig, axes = _figure(2, 1, size=(4.5, 4.5))
    for label, s in runs:
        for ax, key in zip(axes[0], ("T_star", "phi")):
            z, values = _profile(s, key)
            ax.plot(values, z, marker="." if s.get("model") == "dem" else None, label=label)
    axes[0][0].set(xlabel="T* (radial average)", ylabel="z*")
    axes[0][1].set(xlabel="φ (radial average)")
    axes[0][0].legend(fontsize=8)
    return save(fig, path)


def phase_profiles(h5_path):
    """{phase_rad: (z*, radially averaged T*)} of the phase groups of a result.h5."""
    f = Fields(h5_path)
    return {phase: (f.z / f.d, f.radial_average(f.groups[name][0]["T_star"]))
            for name, phase in f.phases}


def compare_closures(runs, path):
    """Cycle averages (left) and phase-resolved T*(z*) (one panel per run) of
    {label: {"summary": ..., "phases": phase_profiles(...)}}."""
    import matplotlib

    fig, axes = _figure(2 + len(runs), 1, size=(4.2, 4.5))
    axes = axes[0]
    for label, run in runs.items():
        prof = run["summary"]["profiles"]
        axes[0].plot(prof["T_star"], prof["z_star"], label=label)
        axes[1].plot(prof["phi"], prof["z_star"], label=label)
    axes[0].set(xlabel="T* (cycle average)", ylabel="z*", title="temperature")
    axes[1].set(xlabel="φ (cycle average)", ylabel="z*", title="packing fraction")
    for ax in axes[:2]:
        ax.legend()
    cmap = matplotlib.colormaps["twilight"]
    for ax, (label, run) in zip(axes[2:], runs.items()):
        phases = run["phases"]
        for k, (phase, (z, T)) in enumerate(sorted(phases.items())):
            ax.plot(T, z, color=cmap(k / max(len(phases), 1)), label=f"{np.degrees(phase):.0f}°")
        ax.set(xlabel="T* (radial average)", ylabel="z*", title=f"{label}: phases")
        ax.legend(fontsize=7, ncol=2)
    return save(fig, path)
