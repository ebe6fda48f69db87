"""What a kinetic_rz state means: the run record (summary.json and result.h5, DESIGN §11) of a run.

:func:`run_record` turns a Simulation's outcome and the gathered states into a
:class:`~granpetsc.simulation.record.RunRecord`, which the one builder of
:mod:`granpetsc.simulation.record` writes. Fields are gathered to rank 0 in natural order, so the files are the same whatever the rank count.
SI units in the files; starred quantities are scaled by d and g (z* = z/d, T* = θ/(g d)).
"""

import math

import numpy as np

from granpetsc.contracts import forcing_traits
from granpetsc.diagnostics import profiles
from granpetsc.grid import PHI, THETA, U, V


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


def run_record(model, outcome, final, average, phases):
    """The :class:`~granpetsc.simulation.record.RunRecord` of a run of ``model`` (collective).

    ``outcome``: the Simulation's :class:`~granpetsc.simulation.continuum.Outcome` (status,
    steps, time series, cycles, the last cycle's budget); ``final``, ``average`` and ``phases``
    ({k: state}) are natural-order scaled states on rank 0 (None elsewhere; ``average`` None and
    ``phases`` empty before a cycle closed). What the states mean (profiles, sound speeds, base
    values, the figures of thesis §4.4) is this model's; the rest is the run's.
    """
    from granpetsc.simulation.record import RunRecord

    s = model.scales
    grid = model.grid
    comm = grid.comm.tompi4py()
    series = outcome.series
    last = outcome.last_cycle
    source = "cycle_average" if last is not None else "final_state"
    out, fields = None, None
    if comm.rank == 0:
        state = average if average is not None else final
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
            "extra": {
                "sound_speed_general_star_mean": float(np.mean(c_general[continuum])),
                "sound_speed_star_mean_column": float(np.mean(c_dilute)),
                "sound_speed_general_star_mean_column": float(np.mean(c_general)),
                "profiles_at_r_star": [
                    {"r_star": r_star,
                     "T_star": profiles.at_radius(state[..., THETA], r, r_star).tolist(),
                     "phi": profiles.at_radius(state[..., PHI], r, r_star).tolist()}
                    for r_star in model.scene.output.profiles_at_r_star],
                "phases": phase_diagnostics(model, phases, outcome.phases_per_cycle, r, z),
                "continuum_limit_z_star": z_cont},
            "warnings": state_warnings(state, final, r, z, phi_prof),
        }
        fields = result_fields(model, outcome, final, average, phases, grad_u_sq)
    out = comm.bcast(out, root=0)
    base_area = math.pi * grid.radius ** 2
    if last is not None:
        budget = last["budget"]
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
            "units": "J per cycle",
        }
    else:
        base = {"T_star": series["base_theta"][-1] / base_area,
                "phi": series["base_phi"][-1] / base_area,
                "heat_flux": series["base_flux_in"][-1] / base_area * s.heat_flux}
        energy_budget = None
    extra = {"function_evaluations": int(model.disc.function_evaluations),
             "cycle_changes": list(outcome.changes)}
    extra.update(out["extra"])
    extra.update(outcome.extra)
    extra["jacobian_evaluations"] = int(model.disc.jacobian_evaluations)
    extra["linear_solver"] = model.linear_solver
    extra.update(model.summary_extra)
    return RunRecord(
        model=model.name, closure=model.scene.closure.name, ranks=grid.comm.getSize(),
        status=outcome.status, steps=outcome.steps, t_end_s=float(outcome.t_final * s.time),
        grains={"initial": series["grains"][0], "final": series["grains"][-1]},
        cycles_run=outcome.cycles_run, periodic_state=outcome.status in ("periodic", "steady"),
        cycle_change=outcome.cycle_change, profiles=out["profiles"], base=base,
        sound_speed_star_mean=out["sound_speed_star_mean"], energy_budget=energy_budget,
        grid=model.summary_grid(),
        drive={"period_s": None if model.period is None else model.period * s.time,
               "gamma": forcing_traits(model.forcing).peak_acceleration / s.gravity},
        extra=extra, warnings=out["warnings"],
        fields=fields)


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


def result_fields(model, outcome, final, average, phases, grad_u_sq=None):
    """result.h5's :class:`~granpetsc.simulation.record.ResultFields` (rank 0): the final state,
    the last cycle's average (with the cycle-mean (∇u)² ``grad_u_sq`` of
    :func:`cycle_mean_velocity_gradient_sq`, if any) and phases in SI, the time series."""
    from granpetsc.simulation.record import ResultFields

    grid = model.grid
    s = model.scales
    last = outcome.last_cycle
    groups = {"final": si_fields(model, final)}
    groups["final"]["_attrs"] = {"t_s": float(outcome.series["t"][-1] * s.time)}
    if average is not None:   # a steady solve's average is its final state: the same fields
        same = np.array_equal(average, final)
        groups["cycle_average"] = dict(groups["final"]) if same else si_fields(model, average)
        if grad_u_sq is not None:
            groups["cycle_average"]["velocity_gradient_sq_star"] = grad_u_sq
        groups["cycle_average"]["_attrs"] = {"t_start_s": last["t_start"] * s.time,
                                             "t_end_s": last["t_end"] * s.time}
    n = outcome.phases_per_cycle
    for k, state in phases.items():
        name = f"phase_{k:02d}"
        groups[name] = si_fields(model, state)
        groups[name]["_attrs"] = {"phase_rad": 2.0 * math.pi * k / n,
                                  "t_s": (last["t_start"] + k * model.period / n) * s.time}
    series = dict(outcome.series)
    series["t"] = series["t"] * s.time
    series["dt"] = series["dt"] * s.time
    return ResultFields(r=grid.global_r() * s.length, z=grid.global_z() * s.length, groups=groups,
                        series=series, attrs={"grid": [grid.nr, grid.nz], "diameter_m": s.length})
