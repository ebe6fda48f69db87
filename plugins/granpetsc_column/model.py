"""``scaled_column`` model: the thesis's chapter-7 steady, inviscid, semi-infinite column.

``ScaledColumnModel(scene, comm).run(outdir)`` solves the column of ``scene.section("column")`` (see
:mod:`granpetsc_column.solver` for the equations, Eq. 7.12–7.16) on rank 0, writes ``result.h5``
(+ XDMF: group ``profile`` with T_star, phi, m on a uniform z* grid, one "radial" cell) and returns
the summary (the same dict on every rank).  All quantities are in the scaled variables of
Eq. 7.10–7.11 (z* = z√(1−e²)/d, T* = T√(1−e²)/(gd)); the grid's lengths are z*, not metres.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from granpetsc.constants import RANDOM_CLOSE_PACKING
from granpetsc.errors import SolverError
from granpetsc.ranks import world_if_none
from granpetsc.simulation.record import ResultFields, RunRecord, finish

from .closures import CONDUCTIVITY, ColumnClosure
from .scene import ColumnScene
from .solver import ColumnProblem, ColumnSolveError, solve

log = logging.getLogger("granpetsc.column")

#: The figures result.h5's root attributes repeat (the summary has all of :func:`figures`).
FIGURE_KEYS = ("T0_star", "T_inf_star", "T0_over_Tinf", "phi0", "phi_max", "z_star_max",
               "z_star_centre_of_mass", "base_heat_flux_star")


def problem_from_column(column) -> ColumnProblem:
    """The :class:`ColumnProblem` of a validated :class:`~granpetsc_column.scene.Column`."""
    return ColumnProblem(N_star=column.N_star, Fr=column.Fr, a=column.a, gravity=column.gravity,
                         closure=ColumnClosure(collisional=CONDUCTIVITY[column.collisional_conductivity]))


def figures(sol) -> dict:
    """The chapter-7 figures of one solution (the keys a sweep tabulates)."""
    T0, Tinf = sol.T0, sol.T_inf
    m_max, phi_max = sol.density_maximum()
    return {
        "T0_star": T0,
        "T_inf_star": Tinf,
        "T0_over_Tinf": T0 / Tinf,
        "phi0": sol.phi0,
        "phi_max": phi_max,
        "z_star_max": 0.0 if m_max >= sol.problem.mass else float(sol.height(m_max)),
        "z_star_centre_of_mass": sol.z_centre_of_mass,
        "base_heat_flux_star": sol.base_heat_flux,
        "base_gradient_star": sol.base_gradient,
        "C_phi": float(sol.state["cphi"]),
    }


class ScaledColumnModel:
    """The ``scaled_column`` model of a scene with a ``column`` section."""

    name = "scaled_column"
    #: its scenes' layout: no cell, a ``column`` section
    scene_layout = ColumnScene

    def __init__(self, scene, comm=None):
        comm = world_if_none(comm)
        self.scene, self.comm = scene, comm
        self.column = scene.section("column")
        self.problem = problem_from_column(self.column)

    def solve(self):
        """The :class:`~granpetsc_column.solver.ColumnSolution`; SolverError if Newton fails."""
        c = self.column
        try:
            return solve(self.problem, nodes=c.nodes, tol=c.tolerance)
        except ColumnSolveError as exc:
            raise SolverError(f"the scaled column (N* = {c.N_star:g}, Fr = {c.Fr:g}) did not "
                              f"converge: {exc}") from exc

    def run(self, outdir):
        summary, problem = None, None
        if self.comm.rank == 0:
            try:
                summary = self._run_rank0(outdir)
            except SolverError as exc:
                problem = str(exc)
        problem = self.comm.bcast(problem, root=0)
        if problem:
            raise SolverError(problem)
        return self.comm.bcast(summary, root=0)

    def _run_rank0(self, outdir):
        c = self.column
        start = time.perf_counter()
        sol = self.solve()
        solve_time = time.perf_counter() - start
        fig = figures(sol)
        log.info("scaled column N* = %g, Fr = %g, a = %g (%s): T0* = %.6g, T0/Tinf = %.4g, "
                 "phi0 = %.4g, phi_max = %.4g at z* = %.4g; %d nodes, %d Newton steps, %.1f ms",
                 c.N_star, c.Fr, c.a, c.a_source, fig["T0_star"], fig["T0_over_Tinf"], fig["phi0"],
                 fig["phi_max"], fig["z_star_max"], sol.grid.n + 1, sol.iterations, 1e3 * solve_time)
        if fig["phi_max"] > RANDOM_CLOSE_PACKING:
            log.warning("phi_max = %.3f exceeds random close packing (%g): the Carnahan-Starling "
                        "column of Eq. 7.6-7.8 has no packing limit; read this state as outside "
                        "the model's range (thesis §7.7)", fig["phi_max"], RANDOM_CLOSE_PACKING)
        M = self.problem.mass
        mass = sol.mass_by_height()
        z_top = float(sol.height(c.profile_mass_fraction * M))
        z = np.linspace(0.0, z_top, c.profile_points)
        m, T, eta = sol.profile(z)
        base_input, dissipation = sol.base_heat_flux, sol.dissipation
        closure = f"ch7_{c.collisional_conductivity}"
        column = {**c.to_dict(), "a_source": c.a_source, "mass_M": M,
                  "gravity_factor": self.problem.alpha}
        col = lambda a: np.asarray(a, dtype=float)[:, None]  # noqa: E731  (nz, nr = 1)
        fields = ResultFields(
            r=[0.0], z=z, length_units="1 (z* and r* scaled)",
            groups={"profile": {"T_star": col(T), "phi": col(eta), "m": col(m),
                                "_attrs": {"z_units": "z* = z sqrt(1-e^2)/d"}}},
            attrs={"column": column, **{k: fig[k] for k in FIGURE_KEYS}})
        record = RunRecord(
            model=self.name, closure=closure, ranks=self.comm.size, status="steady",
            steps=sol.iterations,
            grains={"initial": M, "final": mass,
                    "units": "N* pi/6 = integral of eta dz* (Eq. 7.14)"},
            profiles={"z_star": z.tolist(), "T_star": T.tolist(), "phi": eta.tolist(),
                      "m": m.tolist()},
            base={"T_star": fig["T0_star"], "phi": fig["phi0"],
                  "heat_flux": base_input, "units": "scaled: q* = kappa_c sqrt(T*) dT*/dz*"},
            energy_budget={"base_input": base_input, "wall_loss": 0.0,
                           "dissipation": dissipation,
                           "imbalance_rel": abs(base_input - dissipation) / base_input},
            extra={**fig, "column": column,
                   "solver": {"method": "mapped Chebyshev collocation in the mass coordinate, "
                                        "Newton",
                              "nodes": sol.grid.n + 1, "map_beta": sol.grid.beta,
                              "newton_iterations": sol.iterations,
                              "spectral_tail": sol.resolution(), "solve_time_s": solve_time}},
            fields=fields)
        return finish(record, outdir, self.scene.output.path)
