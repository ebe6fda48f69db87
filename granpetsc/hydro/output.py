"""Results of a kinetic_rz run: summary.json contents and result.h5 / result.xdmf (DESIGN §11).

Fields are gathered to rank 0 in natural order, so the files are the same whatever the rank count.
SI units in the files; starred quantities are scaled by d and g (z* = z/d, T* = θ/(g d)).
"""

import math
import os

import numpy as np

from granpetsc.contracts import forcing_traits
from granpetsc.diagnostics import profiles
from granpetsc.grid import PHI, THETA, U, V
from granpetsc.io.hdf5 import write_result, write_xdmf, xdmf_groups


def gather_owned(model, owned):
    """Natural-order (nz, nr, 4) array on rank 0 (None elsewhere) from a rank-local owned array."""
    work = model.grid.da.createGlobalVec()
    with work as a:
        a.reshape(owned.shape)[...] = owned
    fields = model.grid.gather_fields(work)
    work.destroy()
    return fields


def si_fields(model, state):
    """SI output fields of a natural-order scaled state (nz, nr, 4)."""
    s = model.scales
    phi, theta = state[..., PHI], state[..., THETA]
    u_c, v_c = profiles.face_to_centre(state[..., U], state[..., V])
    p = model.disc.pressure(phi, theta) * s.pressure
    vorticity = profiles.vorticity(state[..., U], state[..., V], model.grid.dr, model.grid.dz)
    return {"phi": phi, "theta": theta * s.theta, "T_star": theta, "u": u_c * s.velocity,
            "v": v_c * s.velocity, "p": p, "u_face": state[..., U] * s.velocity,
            "v_face": state[..., V] * s.velocity, "vorticity_star": vorticity}


def gathered_states(model, tracker, X):
    """(final state, last cycle average or None) in natural order on rank 0 (None elsewhere)."""
    last = tracker.last_cycle
    average = gather_owned(model, last["average"]) if last is not None else None
    return model.grid.gather_fields(X), average


def gathered_phases(model, tracker):
    """{phase k: natural-order state on rank 0 (None elsewhere)} of the last cycle (collective;
    empty for a steady run or without ``output.every_phase``)."""
    last = tracker.last_cycle
    if last is None or not model.scene.output.every_phase or tracker.steady:
        return {}
    return {k: gather_owned(model, last["phases"][k]) for k in sorted(last["phases"])}


def phase_diagnostics(model, phases, n, r, z):
    """Per phase of the last cycle (rank 0): the figures of thesis §4.4 — continuum-limit height
    z* (Fig. 4.10's band), axis/wall T* ratio and radial cumulative T* gradient over the
    continuum region (Fig. 4.7), peak |Ω*| (Fig. 4.8); ``n`` phases per cycle."""
    out = []
    for k, state in phases.items():
        phi, T = state[..., PHI], state[..., THETA]
        z_cont = profiles.continuum_limit_height(z, profiles.radial_average(phi, r),
                                                 profiles.radial_average(T, r))
        rows = z < z_cont
        if not np.any(rows):
            rows[:] = True
        omega = profiles.vorticity(state[..., U], state[..., V], model.grid.dr, model.grid.dz)
        out.append({"phase_rad": 2.0 * math.pi * k / n, "continuum_limit_z_star": z_cont,
                    "axis_wall_T_ratio": profiles.axis_wall_ratio(T, rows),
                    "radial_cumulative_T_gradient": profiles.radial_cumulative_gradient(T, r, rows),
                    "vorticity_star_peak": float(np.max(np.abs(omega)))})
    return out


def cycle_mean_velocity_gradient_sq(model, phases, r):
    """(∇u)² (scaled, g/d) averaged over the output phases of the last cycle, (nz, nr), the
    quantity of thesis Fig. 4.11 (rank 0; None without phases). The phases sample one period
    evenly, so their mean is the trapezoidal cycle average of a periodic field."""
    if not phases:
        return None
    g = model.grid
    return np.mean([profiles.velocity_gradient_squared(x[..., U], x[..., V], r, g.dr, g.dz)
                    for x in phases.values()], axis=0)


def build_summary(model, tracker, steps, t_end, final, average):
    """The summary.json mapping of a run that took ``steps`` (time or pseudo-time) steps and
    ended at scaled time ``t_end`` (identical on every rank)."""
    s = model.scales
    grid = model.grid
    comm = grid.comm.tompi4py()
    series = tracker.series_arrays()
    grains0, grains1 = series["grains"][0], series["grains"][-1]
    last = tracker.last_cycle
    source = "cycle_average" if last is not None else "final_state"
    state = average if last is not None else final
    phases = gathered_phases(model, tracker)
    out = None
    if comm.rank == 0:
        r, z = grid.global_r(), grid.global_z()
        phi_prof = profiles.radial_average(state[..., PHI], r)
        T_prof = profiles.radial_average(state[..., THETA], r)
        z_cont = profiles.continuum_limit_height(z, phi_prof, T_prof)
        continuum = z < z_cont
        if not np.any(continuum):
            continuum[:] = True
        c_dilute = profiles.dilute_sound_speed(T_prof)

        def compressibility(phi):
            return model.disc.pressure(phi, np.ones_like(phi)) / np.maximum(phi, model.disc.phi_floor)

        c_general = profiles.general_sound_speed(phi_prof, T_prof, compressibility)
        grad_u_sq = cycle_mean_velocity_gradient_sq(model, phases, r)
        out = {
            "profiles": {"source": source, "z_star": z.tolist(), "T_star": T_prof.tolist(),
                         "phi": phi_prof.tolist(),
                         "sound_speed_star": c_dilute.tolist(),
                         "sound_speed_general_star": c_general.tolist(),
                         "velocity_gradient_sq_star": None if grad_u_sq is None else
                         profiles.radial_average(grad_u_sq, r).tolist()},
            "sound_speed_star_mean": float(np.mean(c_dilute[continuum])),
            "sound_speed_general_star_mean": float(np.mean(c_general[continuum])),
            "sound_speed_star_mean_column": float(np.mean(c_dilute)),
            "sound_speed_general_star_mean_column": float(np.mean(c_general)),
            "profiles_at_r_star": [
                {"r_star": r_star, "T_star": profiles.at_radius(state[..., THETA], r, r_star).tolist(),
                 "phi": profiles.at_radius(state[..., PHI], r, r_star).tolist()}
                for r_star in model.scene.output.profiles_at_r_star],
            "phases": phase_diagnostics(model, phases, max(tracker.phases, 1), r, z),
            "continuum_limit_z_star": z_cont,
            "warnings": state_warnings(state, final, r, z, phi_prof),
        }
    out = comm.bcast(out, root=0)
    base_area = math.pi * grid.radius ** 2
    budget = tracker.budget()
    if budget is not None:
        span = last["t_end"] - last["t_start"]
        base = {"T_star": budget["base_theta"] / base_area / span,
                "phi": budget["base_phi"] / base_area / span,
                "heat_flux": budget["base_flux_in"] / base_area / span * s.heat_flux}
        energy_scale = s.particle_density * s.gravity * s.length ** 4
        energy_budget = {
            "base_input": budget["input_rate"] * energy_scale,
            "wall_loss": budget["wall_loss_rate"] * energy_scale,
            "dissipation": budget["dissipation_rate"] * energy_scale,
            "energy_change": budget["energy_change"] * energy_scale,
            "imbalance_rel": budget["imbalance_rel"],
            "units": "J per cycle",
        }
    else:
        base = {"T_star": series["base_theta"][-1] / base_area,
                "phi": series["base_phi"][-1] / base_area,
                "heat_flux": series["base_flux_in"][-1] / base_area * s.heat_flux}
        energy_budget = None
    status = ("steady" if tracker.steady else "periodic") if tracker.periodic else "end_time"
    summary = {
        "status": status,
        "model": model.name,
        "closure": model.scene.closure.name,
        "ranks": grid.comm.getSize(),
        "steps": int(steps),
        "function_evaluations": int(model.disc.function_evaluations),
        "t_end_s": float(t_end * s.time),
        "grains": {"initial": grains0, "final": grains1,
                   "relative_drift": abs(grains1 - grains0) / grains0},
        "cycles_run": tracker.cycles_run,
        "periodic_state": bool(tracker.periodic),
        "cycle_change": tracker.cycle_change,
        "cycle_changes": list(tracker.changes),
        "base": base,
        "energy_budget": energy_budget,
        "grid": [grid.nr, grid.nz],
        "drive": {"period_s": None if model.period is None else model.period * s.time,
                  "gamma": forcing_traits(model.forcing).peak_acceleration / s.gravity},
    }
    summary.update(out)
    if energy_budget is not None and energy_budget["imbalance_rel"] > IMBALANCE_WARNING:
        summary["warnings"].append(
            f"the energy budget does not close: imbalance {100 * energy_budget['imbalance_rel']:.3g} % "
            f"of the input over the last cycle (> {100 * IMBALANCE_WARNING:g} %): refine "
            f"numerics.grid or tighten -ts_rtol")
    return summary


#: Relative energy imbalance above which a run's summary warns.
IMBALANCE_WARNING = 0.01
#: Fewest cells that should hold the bed (90 % of its grains) vertically.
BED_CELLS_WARNING = 4


def state_warnings(state, final, r, z, phi_profile):
    """Warnings about a result a user should not trust as it is: negative φ or θ anywhere in the
    reported or the final state (natural-order arrays), a bed resolved by too few cells."""
    warnings = []
    for name, fields in (("reported", state), ("final", final)):
        for comp, symbol in ((PHI, "φ"), (THETA, "T*")):
            f = fields[..., comp]
            j, i = np.unravel_index(int(np.argmin(f)), f.shape)
            if f[j, i] < 0.0:
                warnings.append(f"negative {symbol} = {f[j, i]:.3g} in the {name} state at "
                                f"r* = {r[i]:.3g}, z* = {z[j]:.3g}: the grid does not resolve "
                                f"the bed there; refine numerics.grid")
    held = np.cumsum(np.clip(phi_profile, 0.0, None))
    if held[-1] > 0.0:
        cells = int(np.searchsorted(held, 0.9 * held[-1])) + 1
        if cells < BED_CELLS_WARNING:
            warnings.append(f"90 % of the grains sit in the lowest {cells} cell(s) (Δz* = "
                            f"{z[1] - z[0] if len(z) > 1 else float('nan'):.3g}): the bed is "
                            f"under-resolved; use more cells in z (numerics.grid) or a lower lid")
    return warnings


def write_outputs(model, outdir, tracker, final, average, failed):
    """Write result.h5 and result.xdmf (or failed_checkpoint.h5 when ``failed``) on rank 0, from
    the states of :func:`gathered_states`."""
    grid = model.grid
    s = model.scales
    last = tracker.last_cycle
    phase_states = gathered_phases(model, tracker)
    if grid.comm.getRank() != 0:
        return
    groups = {"final": si_fields(model, final)}
    groups["final"]["_attrs"] = {"t_s": float(tracker.series["t"][-1] * s.time)}
    if average is not None:
        groups["cycle_average"] = si_fields(model, average)
        grad_u_sq = cycle_mean_velocity_gradient_sq(model, phase_states, grid.global_r())
        if grad_u_sq is not None:
            groups["cycle_average"]["velocity_gradient_sq_star"] = grad_u_sq
        groups["cycle_average"]["_attrs"] = {"t_start_s": last["t_start"] * s.time,
                                             "t_end_s": last["t_end"] * s.time}
    n = max(tracker.phases, 1)
    for k, state in phase_states.items():
        name = f"phase_{k:02d}"
        groups[name] = si_fields(model, state)
        groups[name]["_attrs"] = {"phase_rad": 2.0 * math.pi * k / n,
                                  "t_s": (last["t_start"] + k * model.period / n) * s.time}
    series = tracker.series_arrays()
    series["t"] = series["t"] * s.time
    series["dt"] = series["dt"] * s.time
    r = grid.global_r() * s.length
    z = grid.global_z() * s.length
    name = "failed_checkpoint" if failed else os.path.splitext(model.scene.output.path)[0]
    h5_path = os.path.join(outdir, name + ".h5")
    attrs = {"status": "failed" if failed else "complete", "model": model.name,
             "closure": model.scene.closure.name, "ranks": grid.comm.getSize(),
             "grid": [grid.nr, grid.nz], "diameter_m": s.length}
    write_result(h5_path, r, z, groups, attrs=attrs, series=series)
    if not failed:
        write_xdmf(os.path.join(outdir, name + ".xdmf"), os.path.basename(h5_path), grid.nr,
                   grid.nz, np.linspace(0.0, grid.radius * s.length, grid.nr + 1),
                   np.linspace(0.0, grid.height * s.length, grid.nz + 1), xdmf_groups(h5_path))
