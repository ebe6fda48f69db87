"""Anderson acceleration of the period map: the periodic state in fewer drive cycles.

The periodic state of a vibrated bed is a fixed point x* = G(x*) of the period map G (integrate
one drive period from a cycle-start state). The plain march iterates x_{k+1} = G(x_k), which
converges only as fast as the slowest relaxation of the bed (the thermal and mass
redistribution, many cycles). Anderson (1965) mixing, in the form of Walker & Ni (2011, SIAM J.
Numer. Anal. 49, 1715), extrapolates from the last m cycles:

    f_k = G(x_k) − x_k,   γ = argmin ‖f_k − ΔF γ‖₂,   x_{k+1} = G(x_k) − ΔG γ,

with ΔF, ΔG the differences of successive f and G. The new state is an affine combination of
states the model produced (weights summing to one), so it holds exactly their grain count. The
norm weights each component (φ, θ, u, v) by the inverse of its rms after the first cycle, so that
no unknown dominates;
the inner products are global sums, identical on every rank. A combination that would make φ or
θ non-positive anywhere is refused: the step falls back to the plain G(x_k) and the history
restarts.
"""

import logging

import numpy as np

from granpetsc.grid import PHI, THETA

log = logging.getLogger("granpetsc.hydro")

DEFAULT_DEPTH = 4    # m: cycles of history (Walker & Ni recommend small m for noisy maps)
REGULARISATION = 1e-10  # relative Tikhonov term of the least-squares problem


class PeriodAccelerator:
    """Anderson(m) on the cycle-start states of a :class:`granpetsc.grid.Grid` state vector."""

    def __init__(self, grid, depth=DEFAULT_DEPTH, theta_floor=0.0):
        self.grid = grid
        self.depth = int(depth)
        self.theta_floor = float(theta_floor)
        self.comm = grid.comm.tompi4py()
        self._f = []          # residuals f_i (weighted, owned arrays)
        self._g = []          # images G(x_i) (owned arrays)
        self._x = None        # the last cycle-start state handed out
        self._w = None        # component weights of the norm
        self.updates = 0
        self.fallbacks = 0

    def start(self, X):
        """Record the state the first cycle starts from."""
        self._x = self.grid.owned(X).copy()

    def _weights(self, g):
        ss = np.array([np.sum(g[..., c] ** 2) for c in range(g.shape[-1])])
        total = self.comm.allreduce(ss)
        n = self.comm.allreduce(g[..., 0].size)
        rms = np.sqrt(total / max(n, 1))
        return 1.0 / np.where(rms > 0.0, rms, 1.0)

    def _dot(self, a, b):
        return self.comm.allreduce(float(np.sum(a * b)))

    def update(self, X):
        """``X`` holds G(x_k) at the end of a cycle: replace it by the accelerated x_{k+1}.

        Returns True if ``X`` was changed (the time stepper must restart its history).
        """
        g = self.grid.owned(X).copy()
        if self._w is None:   # fixed from the first cycle's image: comparable residuals
            self._w = self._weights(g)
        f = (g - self._x) * self._w
        self._f.append(f)
        self._g.append(g)
        if len(self._f) > self.depth + 1:
            self._f.pop(0)
            self._g.pop(0)
        m = len(self._f) - 1
        if m == 0:
            self._x = g
            return False
        dF = [self._f[i + 1] - self._f[i] for i in range(m)]
        dG = [self._g[i + 1] - self._g[i] for i in range(m)]
        A = np.array([[self._dot(a, b) for b in dF] for a in dF])
        rhs = np.array([self._dot(a, f) for a in dF])
        A += REGULARISATION * np.trace(A) / m * np.eye(m)
        gamma = np.linalg.solve(A, rhs)
        x_new = g - sum(gi * dg for gi, dg in zip(gamma, dG))
        bad = np.any(x_new[..., PHI] <= 0.0) or np.any(x_new[..., THETA] <= self.theta_floor)
        if self.comm.allreduce(bool(bad), op=_lor()):
            self.fallbacks += 1
            log.debug("Anderson step refused (non-positive φ or θ); plain cycle, history reset")
            self._f, self._g = [f], [g]
            self._x = g
            return False
        with X as a:
            a.reshape(x_new.shape)[...] = x_new
        self._x = x_new
        self.updates += 1
        return True

    def save(self, fields):
        """Put the history into ``fields`` (:class:`granpetsc.hydro.checkpoint.Fields`; collective)."""
        g = "anderson"
        fields.attr(g, "depth", self.depth)
        fields.attr(g, "updates", self.updates)
        fields.attr(g, "fallbacks", self.fallbacks)
        fields.attr(g, "history", len(self._f))
        fields.attr(g, "has_x", self._x is not None)
        fields.attr(g, "has_w", self._w is not None)
        if self._x is not None:
            fields.array(f"{g}/x", self._x)
        if self._w is not None:
            fields.plain(f"{g}/w", self._w)
        for i, (f, gi) in enumerate(zip(self._f, self._g)):
            fields.array(f"{g}/f/{i}", f)
            fields.array(f"{g}/g/{i}", gi)

    def load(self, loaded):
        """Restore what :meth:`save` stored (:class:`granpetsc.hydro.checkpoint.Loaded`)."""
        g = "anderson"
        a = loaded.group(g)
        if not a:
            raise KeyError("the checkpoint has no Anderson history")
        self.depth = int(a["depth"])
        self.updates, self.fallbacks = int(a["updates"]), int(a["fallbacks"])
        self._x = loaded.owned(f"{g}/x") if a["has_x"] else None
        self._w = loaded.plain(f"{g}/w") if a["has_w"] else None
        n = int(a["history"])
        self._f = [loaded.owned(f"{g}/f/{i}") for i in range(n)]
        self._g = [loaded.owned(f"{g}/g/{i}") for i in range(n)]


def _lor():
    from mpi4py import MPI

    return MPI.LOR
