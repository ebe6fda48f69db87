"""Velocity distributions of the DEM grains in chosen r–z regions (thesis Figs. 5.5, 6.4–6.5).

Scene (section ``dem.velocity_distributions``)::

    velocity_distributions:
      regions: {z8mm: {r: [0, 7mm], z: [6.85mm, 9.15mm]}, ...}   # SI or "<x>d"; z from the base
      bins: 60                 # bins over [-half, half] m/s
      range_sigma: 5           # half = range_sigma σ_ref + peak base velocity (unless range)
      range: null              # or the half-width [m/s]
      frame: lab               # lab: v as the NMR measures it; base: v_z minus the base velocity
      phases: {TR1: [0.0173, 0.0197], ...}   # named windows [t0, t1) s into the drive's cycle

On every sample the kernel :func:`.kernels.sample_velocities` adds (v_r, v_θ, v_z) of each grain
whose centre is in a region to a histogram with fixed edges and to the power sums Σv … Σv⁴, per
output phase (numerics.output_phases), per named window and over all samples.  The fluctuation
velocity c = v − ⟨v⟩ of a region and slot is then the histogram with its edges shifted by the
exact mean ⟨v⟩ (from Σv), so no second pass is needed.  Per region, slot and component this
module gives the pdf (counts / (N Δv), N including the grains outside the range), mean,
variance, skewness and excess kurtosis from the power sums, the width σ of a least-squares
Gaussian fit to the pdf (the thesis's §5.2 e post-processing, line 821 of thesis.txt), and the
ratios σ²/θ against the coarse-grained θ of the region.

σ_ref is the rms fluctuation per component of all grains at the first sample (the state after
``dem.warmup``); the range is stored in checkpoint.h5 so a restart keeps the same edges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from granpetsc.config import fields
from granpetsc.config.units import parse_length
from granpetsc.errors import InputError

COMPONENTS = ("v_r", "v_theta", "v_z")
FRAMES = ("lab", "base")
#: Slot of every sample (the names of the output phases are phase_00 …, as the field groups).
ALL = "all"


@dataclass(frozen=True)
class Region:
    """Grains with r0 <= r < r1 and z0 <= z − z_b < z1 [m]."""

    r: tuple
    z: tuple

    def box(self):
        return (*self.r, *self.z)


@dataclass(frozen=True)
class VelocityDistributions:
    """Section ``dem.velocity_distributions`` (see the module docstring); lengths in m, times in s."""

    regions: dict = field(default_factory=dict)
    bins: int = 60
    range_sigma: float = 5.0
    range: float | None = None
    frame: str = "lab"
    phases: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"regions": {n: {"r": list(g.r), "z": list(g.z)} for n, g in self.regions.items()},
                "bins": self.bins, "range_sigma": self.range_sigma, "range": self.range,
                "frame": self.frame, "phases": {n: list(w) for n, w in self.phases.items()}}


KEYS = tuple(VelocityDistributions().to_dict())


def _name(name, key, reserved=()):
    if not isinstance(name, str) or not name.strip() or "/" in name or name in reserved:
        raise InputError(f"{name!r} cannot name a {key.rsplit('.', 1)[-1][:-1]}: give a non-empty "
                         f"name without '/'{', not ' + ' or '.join(reserved) if reserved else ''}.",
                         key=key)
    return name


def _interval(value, key, what, parse):
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise InputError(f"expected [start, end] ({what}), got {value!r}.", key=key)
    a, b = (parse(v, f"{key}[{i}]") for i, v in enumerate(value))
    if not (0.0 <= a < b):
        raise InputError(f"needs 0 <= start < end ({what}), got [{a:g}, {b:g}]. Swap or fix the "
                         "bounds.", key=key)
    return (a, b)


def parse(raw, diameter) -> VelocityDistributions | None:
    """The validated section (None when ``raw`` is None); lengths SI or multiples of ``diameter``."""
    if raw is None:
        return None
    k = "dem.velocity_distributions"
    d = fields.mapping(raw, k, "velocity-distribution settings")
    fields.check_keys(d, k, KEYS, required=("regions",))
    regs = fields.mapping(d["regions"], k + ".regions", "regions {name: {r: [r0, r1], z: [z0, z1]}}")
    if not regs:
        raise InputError("needs at least one region, e.g. {bed: {r: [0, 7mm], z: [0, 40d]}}.",
                         key=k + ".regions")
    regions = {}
    for name, spec in regs.items():
        rk = f"{k}.regions.{_name(name, k + '.regions')}"
        spec = fields.mapping(spec, rk, "the region's r and z ranges")
        fields.check_keys(spec, rk, ("r", "z"), required=("r", "z"))
        regions[name] = Region(*(_interval(spec[c], f"{rk}.{c}", f"{c} range, m or d",
                                           lambda v, kk: parse_length(v, kk, diameter))
                                 for c in ("r", "z")))
    base = {**VelocityDistributions().to_dict(), **d}
    frame = fields.string(base["frame"], k + ".frame", "lab or base")
    if frame not in FRAMES:
        raise InputError(f"must be one of {', '.join(FRAMES)}, got {frame!r}.", key=k + ".frame")
    phases = {}
    ph = fields.mapping(base["phases"], k + ".phases", "phase windows {name: [t0, t1]} in s")
    for name, w in ph.items():
        pk = f"{k}.phases.{_name(name, k + '.phases', (ALL,))}"
        if name.startswith("phase_"):
            raise InputError(f"{name!r} is the name of an output phase: choose another.", key=pk)
        phases[name] = _interval(w, pk, "window start and end in s into the drive's cycle",
                                 lambda v, kk: fields.number(v, kk, "time in s", minimum=0.0,
                                                             exclusive=False))
    return VelocityDistributions(
        regions=regions,
        bins=fields.integer(base["bins"], k + ".bins", "histogram bins", minimum=4),
        range_sigma=fields.number(base["range_sigma"], k + ".range_sigma",
                                  "half-range in units of the rms velocity", minimum=0.0),
        range=fields.number(base["range"], k + ".range", "half-width in m/s", minimum=0.0,
                            null=True),
        frame=frame, phases=phases)


def check_against(spec: VelocityDistributions, cell, period):
    """InputError unless every region meets the cell and every window lies in the drive's cycle."""
    k = "dem.velocity_distributions"
    for name, g in spec.regions.items():
        if g.r[0] >= cell.radius or g.z[0] >= cell.height:
            raise InputError(f"region {name!r} (r from {g.r[0]:g} m, z from {g.z[0]:g} m) lies outside "
                             f"the cell (radius {cell.radius:g} m, height {cell.height:g} m).",
                             key=f"{k}.regions.{name}")
    if spec.phases and not period:
        raise InputError("phase windows need a periodic forcing; this one has no period. Remove "
                         "the phases.", key=k + ".phases")
    for name, (t0, t1) in spec.phases.items():
        if t1 > period * (1 + 1e-12):
            raise InputError(f"the window [{t0:g}, {t1:g}] s ends after the drive's period "
                             f"{period:g} s: give times into one cycle.", key=f"{k}.phases.{name}")


def slot_names(nphase, spec):
    """Names of the histogram slots: phase_00 …, the named windows, then ``all``."""
    return [f"phase_{p:02d}" for p in range(nphase)] + list(spec.phases) + [ALL]


def half_range(spec, vel, pos, vb, peak_velocity):
    """Histogram half-width [m/s]: ``spec.range``, else range_sigma σ_ref + peak base velocity,
    σ_ref the rms fluctuation per component of the grains (``vel``, ``pos``: global state)."""
    if spec.range is not None:
        return spec.range
    c = components(vel, pos, vb if spec.frame == "base" else 0.0)
    sigma = math.sqrt(float(np.mean(np.var(c, axis=0)))) if c.shape[0] else 0.0
    half = spec.range_sigma * sigma + peak_velocity
    if not half > 0.0:
        raise InputError("the grains are at rest and the base does not move: no velocity scale "
                         "for the histograms. Set dem.velocity_distributions.range (m/s).",
                         key="dem.velocity_distributions.range")
    return half


def components(vel, pos, vb=0.0):
    """(N, 3) v_r, v_θ, v_z − vb of grains at ``pos`` with velocities ``vel`` (as the kernel)."""
    x, y = pos[:, 0], pos[:, 1]
    r = np.hypot(x, y)
    with np.errstate(invalid="ignore", divide="ignore"):
        vr = np.where(r > 0, (vel[:, 0] * x + vel[:, 1] * y) / r, 0.0)
        vt = np.where(r > 0, (vel[:, 1] * x - vel[:, 0] * y) / r, 0.0)
    return np.stack([vr, vt, vel[:, 2] - vb], axis=1)


# ----------------------------------------------------------------------------- analysis


def _bin_gaussian(edges, amplitude, mean, sigma):
    """Mean of amplitude × N(mean, σ²) over each bin (the pdf a histogram of it estimates)."""
    from scipy.special import ndtr

    cdf = ndtr((edges - mean) / sigma)
    return amplitude * np.diff(cdf) / np.diff(edges)


def gaussian_fit(edges, counts, total):
    """Unweighted least-squares fit of a bin-averaged Gaussian A N(μ, σ²) to the pdf
    counts/(total Δv) (as thesis §5.2 e fits the NMR spectra, thesis.txt line 821).  Returns
    {amplitude, mean, sigma, sigma_error}, σ_error from the covariance scaled by the residuals
    (it treats the bins as independent: samples correlated in time make it an underestimate),
    or None when fewer than 3 bins are occupied or the fit fails."""
    from scipy.optimize import curve_fit

    counts = np.asarray(counts, float)
    if total <= 0 or np.count_nonzero(counts) < 3:
        return None
    w = np.diff(edges)
    centres = 0.5 * (edges[1:] + edges[:-1])
    pdf = counts / (total * w)
    frac = counts.sum() / total
    mu0 = float(np.sum(centres * counts) / counts.sum())
    s0 = float(np.sqrt(max(np.sum((centres - mu0) ** 2 * counts) / counts.sum(), w.min() ** 2)))
    try:
        p, cov = curve_fit(lambda _, a, m, s: _bin_gaussian(edges, a, m, abs(s)), centres, pdf,
                           p0=(frac, mu0, s0), maxfev=5000)
    except (RuntimeError, ValueError):
        return None
    if not np.all(np.isfinite(cov)):
        return None
    return {"amplitude": float(p[0]), "mean": float(p[1]), "sigma": float(abs(p[2])),
            "sigma_error": float(math.sqrt(cov[2, 2]))}


def moments(hist, mom):
    """(n, mean, variance, skewness, excess kurtosis) over the last axis of the power sums
    ``mom`` (…, 4: Σv … Σv⁴) with n = the histogram total; NaN where n < 2 or variance 0."""
    n = hist.sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        m1, m2, m3, m4 = (np.where(n > 0, mom[..., i] / n, np.nan) for i in range(4))
        var = m2 - m1 * m1
        c3 = m3 - 3 * m1 * m2 + 2 * m1**3
        c4 = m4 - 4 * m1 * m3 + 6 * m1**2 * m2 - 3 * m1**4
        ok = (n > 1) & (var > 0)
        skew = np.where(ok, c3 / var**1.5, np.nan)
        kurt = np.where(ok, c4 / var**2 - 3.0, np.nan)
    return n, m1, np.where(n > 1, var, np.nan), skew, kurt


def region_weights(box, r_edges, z_edges, n):
    """(nz, nr) weights of the coarse-grained bins for a region: the bin's sample count ``n``
    times the fraction of its volume inside the region (so bin averages combine like grains)."""
    r0, r1, z0, z1 = box
    a_lo, a_hi = np.maximum(r_edges[:-1], r0), np.minimum(r_edges[1:], r1)
    fr = np.clip(a_hi**2 - a_lo**2, 0, None) / (r_edges[1:] ** 2 - r_edges[:-1] ** 2)
    fz = np.clip(np.minimum(z_edges[1:], z1) - np.maximum(z_edges[:-1], z0), 0, None) / np.diff(z_edges)
    return np.outer(fz, fr) * n


def _weighted(field, w):
    ok = np.isfinite(field) & (w > 0)
    return float(np.sum(field[ok] * w[ok]) / np.sum(w[ok])) if np.any(ok) else None


def _num(x):
    return float(x) if x is not None and np.isfinite(x) else None


def analyse(spec, hist, mom, half, slots, field_slots, r_edges, z_edges):
    """Per region and slot: arrays for result.h5 and the summary dict.

    ``hist``/``mom`` reduced sums (nreg, nslot, 3, ·); ``half`` the histogram half-width [m/s];
    ``slots`` slot names; ``field_slots`` {slot: coarse-grained field dict (measure.fields)} for
    the slots with fields (output phases and ``all``).  θ_fields is the count- and
    overlap-weighted mean of the field θ over the bins the region covers, θ_z_fields the same of
    θ_z, θ_region the mean of the region's three component variances.
    """
    nb = spec.bins
    edges = np.linspace(-half, half, nb + 1)
    n, mean, var, skew, kurt = moments(hist, mom)
    arrays, summary = {}, {}
    for g, (name, reg) in enumerate(spec.regions.items()):
        reg_arrays, reg_sum = {}, {}
        for s, slot in enumerate(slots):
            f = field_slots.get(slot)
            w = region_weights(reg.box(), r_edges, z_edges, f["n_samples"]) if f else None
            theta_f = _weighted(f["theta"], w) if f else None
            theta_zf = _weighted(f["theta_z"], w) if f else None
            variances = [_num(var[g, s, c]) for c in range(3)]
            theta_reg = (sum(variances) / 3.0) if all(v is not None for v in variances) else None
            a = {"counts": hist[g, s, :, 1:-1], "outside": hist[g, s, :, [0, -1]].T,
                 "mean": mean[g, s], "edges": np.empty((3, nb + 1)), "pdf": np.zeros((3, nb)),
                 "fit_pdf": np.full((3, nb), np.nan)}
            entry = {"samples": int(n[g, s, 0]), "theta_fields": theta_f,
                     "theta_z_fields": theta_zf, "theta_region": theta_reg}
            for c, comp in enumerate(COMPONENTS):
                total = n[g, s, c]
                m = mean[g, s, c] if np.isfinite(mean[g, s, c]) else 0.0
                e = edges - m
                a["edges"][c] = e
                if total > 0:
                    a["pdf"][c] = hist[g, s, c, 1:-1] / (total * np.diff(e))
                fit = gaussian_fit(e, hist[g, s, c, 1:-1], total)
                if fit:
                    a["fit_pdf"][c] = _bin_gaussian(e, fit["amplitude"], fit["mean"], fit["sigma"])
                sig2 = fit["sigma"] ** 2 if fit else None
                v = variances[c]
                entry[comp] = {
                    "samples": int(total), "outside_range": int(hist[g, s, c, 0] + hist[g, s, c, -1]),
                    "mean": _num(mean[g, s, c]), "variance": v, "skewness": _num(skew[g, s, c]),
                    "kurtosis_excess": _num(kurt[g, s, c]),
                    "sigma_fit": fit["sigma"] if fit else None,
                    "sigma_fit_error": fit["sigma_error"] if fit else None,
                    "fit_mean": fit["mean"] if fit else None,
                    "fit_amplitude": fit["amplitude"] if fit else None,
                    "sigma2_over_theta": sig2 / theta_f if sig2 is not None and theta_f else None,
                    "variance_over_theta": v / theta_f if v is not None and theta_f else None,
                    "sigma2_over_theta_region": (sig2 / theta_reg if sig2 is not None and theta_reg
                                                 else None),
                }
            if theta_zf and entry["v_z"]["sigma_fit"] is not None:
                entry["v_z"]["sigma2_over_theta_z"] = entry["v_z"]["sigma_fit"] ** 2 / theta_zf
            reg_arrays[slot] = a
            reg_sum[slot] = entry
        arrays[name] = reg_arrays
        summary[name] = {"r_m": list(reg.r), "z_m": list(reg.z), "slots": reg_sum}
    return arrays, {"frame": spec.frame, "bins": nb, "half_range_m_s": half,
                    "components": list(COMPONENTS),
                    "phases_s": {n: list(w) for n, w in spec.phases.items()}, "regions": summary}


def write_h5(h5, arrays, summary):
    """Group ``velocity_distributions/<region>/<slot>`` of the open h5py file ``h5`` (written
    inside :func:`granpetsc.io.hdf5.write_result`'s atomic write): datasets counts (3, bins),
    outside (3, 2: below, above the range), mean (3) [m/s], edges (3, bins + 1) of the
    fluctuation c = v − mean [m/s], pdf (3, bins) [s/m], fit_pdf (3, bins) the fitted Gaussian's
    bin means; attrs of the region (r_m, z_m) and of the slot (samples, θ's, per component
    sigma_fit, kurtosis_excess …); ``regions`` (top) and ``slots`` (region) attrs keep the
    scene's order."""
    top = h5.require_group("velocity_distributions")
    top.attrs.update({"frame": summary["frame"], "half_range_m_s": summary["half_range_m_s"],
                      "components": ",".join(COMPONENTS), "regions": ",".join(arrays)})
    for name, slots in arrays.items():
        reg = top.require_group(name)
        info = summary["regions"][name]
        reg.attrs.update({"r_m": info["r_m"], "z_m": info["z_m"], "slots": ",".join(slots)})
        for slot, a in slots.items():
            g = reg.require_group(slot)
            for k, v in a.items():
                g.create_dataset(k, data=np.asarray(v, float))
            entry = info["slots"][slot]
            for k, v in entry.items():
                if isinstance(v, dict):
                    for kk, vv in v.items():
                        g.attrs[f"{k}.{kk}"] = np.nan if vv is None else vv
                else:
                    g.attrs[k] = np.nan if v is None else v
