"""The DEM state and its time loop, serial or spatially decomposed with mpi4py.

Decomposition: slabs along x (lateral, so a bed sitting on the base is shared evenly) of equal
disc area; each rank owns the grains whose centre lies in its slab and keeps ghost copies of the
grains within the interaction range d + skin of its slab faces.  Ghost positions and predicted
velocities are exchanged every step; when any grain has moved more than half the skin since the
last rebuild, grains migrate to their new owners, ghosts are re-selected and the Verlet lists are
rebuilt (all ranks together).  On one rank the whole loop, rebuilds included, runs inside the
compiled kernel.  Because forces are summed in global-id order (see :mod:`.kernels`), the
trajectories are the same bit for bit on any rank count and across a restart.
"""

from __future__ import annotations

import math

import numpy as np

from granpetsc.constants import GRAVITY
from granpetsc.contracts import forcing_traits

from . import kernels as K

#: Global steps per block of the base-motion table (blocks are aligned to the global step, so
#: the table's values do not depend on where a run or a restart started).
BLOCK = 4096


def make_params(*, diameter, mass, contacts, dt=1.0e-7, gravity=GRAVITY, cell_radius=1.0,
                lid_height=1.0, skin=None, tension=True, side=True, base=True, lid=True):
    """Parameter vector of the kernels; ``contacts`` maps grain_grain/_wall/_base/_lid to (k, γ)."""
    P = np.zeros(len(K.PARAM_NAMES))
    values = {
        "dt": dt, "radius": 0.5 * diameter, "diameter": diameter, "mass": mass,
        "gravity": gravity, "cell_radius": cell_radius, "lid_height": lid_height,
        "skin": 0.2 * diameter if skin is None else skin, "tension": float(bool(tension)),
        "lid": float(bool(lid)), "side": float(bool(side)), "base": float(bool(base)),
    }
    for short, name in (("gg", "grain_grain"), ("gw", "grain_wall"), ("gb", "grain_base"),
                        ("gl", "grain_lid")):
        k, gamma = contacts[name]
        values["k_" + short] = k
        values["gamma_" + short] = gamma
    for name, value in values.items():
        P[K.IDX[name]] = value
    return P


def disc_slab_bounds(radius, nslabs):
    """x boundaries (nslabs + 1, ±inf at the ends) cutting the disc |r| < radius into equal areas."""
    def area_left(x):
        return radius**2 * math.acos(-x / radius) + x * math.sqrt(max(radius**2 - x * x, 0.0))

    total = math.pi * radius**2
    bounds = [-math.inf]
    for q in range(1, nslabs):
        target = total * q / nslabs
        lo, hi = -radius, radius
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            if area_left(mid) < target:
                lo = mid
            else:
                hi = mid
        bounds.append(0.5 * (lo + hi))
    bounds.append(math.inf)
    return np.array(bounds)


class DEMSystem:
    """Grains of one size in the cylinder cell; ``advance`` runs the kernels.

    ``P`` from :func:`make_params`; ``forcing`` a granpetsc forcing plugin (base motion z_b(t));
    ``bins`` shape (nz, nr) of the r–z sampling grid over [0, R] × [0, H] (base frame);
    ``nphase`` output phases per period of ``forcing.period``.
    """

    #: With ``decompose="auto"``, decompose only when every rank gets at least this many grains;
    #: smaller systems run replicated (every rank runs the whole serial kernel: the per-step ghost
    #: exchange would cost more than it saves).
    MIN_GRAINS_PER_RANK = 2500

    def __init__(self, P, forcing, comm=None, bins=(1, 1), nphase=0, decompose="auto", ngrains=None):
        self.P = np.asarray(P, dtype=float)
        self.forcing = forcing
        from mpi4py import MPI

        if comm is None:
            comm = MPI.COMM_SELF
        if decompose == "auto":
            decompose = ngrains is None or ngrains >= self.MIN_GRAINS_PER_RANK * comm.size
        #: Replicated runs keep ``comm`` = COMM_SELF: every rank holds every grain.
        self.decomposed = bool(decompose) and comm.size > 1
        self.comm = comm if self.decomposed else MPI.COMM_SELF
        self.rank, self.size = self.comm.rank, self.comm.size
        self.dt = float(self.P[K.IDX["dt"]])
        self.cutoff = float(self.P[K.IDX["diameter"]] + self.P[K.IDX["skin"]])
        self.period = forcing_traits(forcing).period or 0.0
        self.nphase = int(nphase) if self.period > 0 else 0
        nz, nr = bins
        self.bins = np.zeros((self.nphase + 1, nz, nr, K.NSAMP))
        self.work = np.zeros(3)
        self.k = 0
        self.rebuilds = 0
        self._block = None
        self.bounds = disc_slab_bounds(float(self.P[K.IDX["cell_radius"]]), self.size)
        if self.size > 1:
            widths = np.diff(self.bounds[1:-1])
            if widths.size and widths.min() <= self.cutoff:
                raise ValueError(
                    f"the cell is too narrow for {self.size} ranks: a slab ({widths.min():.3g} m) "
                    f"must be wider than the interaction range d + skin ({self.cutoff:.3g} m)")
        self.ke = np.zeros(0)
        self.ke_k0 = 0
        self.sample_every = 1
        self.set_velocity_histograms(np.zeros((0, 4)), np.zeros((0, 2)), -1.0, 1.0, False, 1)

    # ------------------------------------------------------------------ state

    def set_state(self, gid, pos, vel, acc=None, k=0):
        """Global state (same arrays on every rank); computes a_k unless ``acc`` is given."""
        gid = np.asarray(gid, dtype=np.int64)
        order = np.argsort(gid, kind="stable")
        gid = gid[order]
        pos = np.array(pos, dtype=float)[order]
        vel = np.array(vel, dtype=float)[order]
        self.k = int(k)
        self.ngrains = gid.size
        mine = self._owner(pos[:, 0]) == self.rank
        self.gid = gid[mine].copy()
        self.pos = pos[mine].copy()
        self.vel = vel[mine].copy()
        self.vpred = self.vel.copy()
        self.acc = np.zeros_like(self.pos) if acc is None else np.array(acc, dtype=float)[order][mine]
        self.nown = self.gid.size
        self._rebuild(migrate=False)
        if acc is None:
            zb, vb = self._base(self.k)
            K.forces(self.pos, self.vpred, self.acc, self.nown, self.nbr_start, self.nbr_idx,
                     self.P, zb, vb)

    def _owner(self, x):
        return np.searchsorted(self.bounds[1:-1], x, side="right")

    def gather(self):
        """Global (gid, pos, vel, acc) sorted by id, on every rank."""
        n = self.nown
        parts = [(self.gid[:n], self.pos[:n], self.vel[:n], self.acc[:n])]
        if self.size > 1:
            parts = self.comm.allgather(parts[0])
        gid = np.concatenate([p[0] for p in parts])
        order = np.argsort(gid, kind="stable")
        return tuple(np.concatenate([p[i] for p in parts])[order] for i in range(4))

    # ------------------------------------------------------------------ base motion

    def _table(self, block):
        if self._block is None or self._block[0] != block:
            t = (block * BLOCK + np.arange(BLOCK + 1)).astype(float) * self.dt
            zb = np.ascontiguousarray(self.forcing.position(t), dtype=float)
            vb = np.ascontiguousarray(self.forcing.velocity(t), dtype=float)
            self._block = (block, zb, vb)
        return self._block

    def _base(self, k):
        block = k // BLOCK
        _, zb, vb = self._table(block)
        return float(zb[k - block * BLOCK]), float(vb[k - block * BLOCK])

    # ------------------------------------------------------------------ decomposition

    def _rebuild(self, migrate=True):
        n = self.nown
        own = (self.gid[:n], self.pos[:n], self.vel[:n], self.acc[:n], self.vpred[:n])
        if self.size > 1 and migrate:
            dest = self._owner(own[1][:, 0])
            send = [tuple(a[dest == r] for a in own) for r in range(self.size)]
            recv = self.comm.alltoall(send)
            own = tuple(np.concatenate([p[i] for p in recv]) for i in range(5))
            order = np.argsort(own[0], kind="stable")
            own = tuple(a[order] for a in own)
        gid, pos, vel, acc, vpred = own
        self.nown = n = gid.size
        ghosts_g, ghosts_b = [], []
        self.send_idx = []
        if self.size > 1:
            x = pos[:, 0]
            lo, hi = self.bounds[self.rank], self.bounds[self.rank + 1]
            left = np.nonzero(x < lo + self.cutoff)[0] if self.rank > 0 else np.zeros(0, np.int64)
            right = (np.nonzero(x > hi - self.cutoff)[0] if self.rank < self.size - 1
                     else np.zeros(0, np.int64))
            self.send_idx = [left.astype(np.int64), right.astype(np.int64)]
            self.nbrs = [self.rank - 1 if self.rank > 0 else None,
                         self.rank + 1 if self.rank < self.size - 1 else None]
            for side in (0, 1):  # 0: to the left neighbour, 1: to the right
                other = self.nbrs[1 - side]
                idx = self.send_idx[side]
                payload = (gid[idx], np.hstack([pos[idx], vpred[idx]]))
                got = self.comm.sendrecv(payload if self.nbrs[side] is not None else None,
                                         dest=self._peer(self.nbrs[side]), source=self._peer(other))
                if got is not None:
                    ghosts_g.append(got[0])
                    ghosts_b.append(got[1])
        ng = sum(g.size for g in ghosts_g)
        self.recv_counts = [g.size for g in ghosts_g]
        self.gid = np.concatenate([gid, *ghosts_g]).astype(np.int64)
        buf = np.concatenate(ghosts_b) if ghosts_b else np.zeros((0, 6))
        self.pos = np.ascontiguousarray(np.vstack([pos, buf[:, :3]]))
        self.vpred = np.ascontiguousarray(np.vstack([vpred, buf[:, 3:]]))
        self.vel = np.ascontiguousarray(vel)
        self.acc = np.ascontiguousarray(acc)
        self.xref = self.pos.copy()
        self.ntot = n + ng
        self.nbr_start, self.nbr_idx = K.build_neighbours(self.pos, self.gid, n, self.ntot,
                                                          self.cutoff)
        if self.size > 1:
            self._sendbufs = [np.empty((i.size, 6)) for i in self.send_idx]
            # ghosts from the left neighbour come first (they were sent "to the right")
            self._recv_layout = self._layout()

    def _peer(self, r):
        from mpi4py import MPI

        return MPI.PROC_NULL if r is None else r

    def _layout(self):
        # receive order in _rebuild: side 0 receives from the right neighbour, side 1 from the left
        out, first = [], self.nown
        sources = [self.nbrs[1], self.nbrs[0]]
        ci = 0
        for side in (0, 1):
            if sources[side] is None:
                out.append(None)
                continue
            cnt = self.recv_counts[ci]
            ci += 1
            out.append((first, np.empty((cnt, 6))))
            first += cnt
        return out

    def _exchange(self):
        for side in (0, 1):
            K.pack(self.pos, self.vpred, self.send_idx[side], self._sendbufs[side])
        for side in (0, 1):
            lay = self._recv_layout[side]
            recvbuf = lay[1] if lay is not None else np.empty((0, 6))
            self.comm.Sendrecv(self._sendbufs[side], dest=self._peer(self.nbrs[side]),
                               recvbuf=recvbuf, source=self._peer(self.nbrs[1 - side]))
            if lay is not None:
                K.unpack(self.pos, self.vpred, lay[0], recvbuf)

    # ------------------------------------------------------------------ sampling set-up

    def start_sampling(self, n_steps, sample_every):
        """Sample the next ``n_steps`` steps every ``sample_every`` steps (kinetic energy series)."""
        self.sample_every = int(sample_every)
        first = (self.k // self.sample_every + 1) * self.sample_every
        last = self.k + int(n_steps)
        count = max(0, (last - first) // self.sample_every + 1)
        self.ke_k0 = first
        self.ke = np.zeros(count)

    def set_velocity_histograms(self, boxes, windows, lo, width, base_frame, nbins):
        """Velocity histograms (:func:`.kernels.sample_velocities`) of the regions ``boxes``
        (nreg, 4: r0, r1, z0, z1 [m]) in ``nbins`` bins from ``lo`` [m/s] of ``width`` [m/s], per
        output phase, per window of ``windows`` (nwin, 2, fractions of the period) and overall;
        ``base_frame``: v_z relative to the base.  Zeroes the sums."""
        boxes = np.ascontiguousarray(boxes, dtype=float).reshape(-1, 4)
        windows = np.ascontiguousarray(windows, dtype=float).reshape(-1, 2)
        nslot = self.nphase + (windows.shape[0] if self.period > 0 else 0) + 1
        self.vd_hist = np.zeros((boxes.shape[0], nslot, 3, int(nbins) + 2))
        self.vd_mom = np.zeros((boxes.shape[0], nslot, 3, 4))
        self.vd = (boxes, windows, float(lo), float(width), float(bool(base_frame)), self.vd_hist,
                   self.vd_mom)

    # ------------------------------------------------------------------ time loop

    def advance(self, nsteps, sampling=False):
        """Advance ``nsteps`` steps (sampling into bins/ke/work when ``sampling``)."""
        nsteps = int(nsteps)
        end = self.k + nsteps
        ke = self.ke if sampling else np.zeros(1)
        while self.k < end:
            block = self.k // BLOCK
            _, zb, vb = self._table(block)
            off = self.k - block * BLOCK
            m = min(end - self.k, BLOCK - off)
            if self.size == 1:
                self.nbr_start, self.nbr_idx, nreb = K.run_serial(
                    self.pos, self.vel, self.acc, self.vpred, self.xref, self.gid, self.nown,
                    self.nbr_start, self.nbr_idx, self.P, zb[off:], vb[off:], self.k, m,
                    self.sample_every, sampling, self.period, self.bins, ke, self.ke_k0, self.work,
                    self.vd)
                self.rebuilds += nreb
                self.k += m
            else:
                self._advance_parallel(m, zb, vb, off, sampling, ke)

    def _advance_parallel(self, m, zb, vb, off, sampling, ke):
        from mpi4py import MPI

        half_skin = 0.5 * float(self.P[K.IDX["skin"]])
        flag = np.zeros(1, dtype=np.int32)
        total = np.zeros(1, dtype=np.int32)
        for s in range(m):
            flag[0] = K.drift(self.pos, self.vel, self.acc, self.vpred, self.xref, self.nown,
                              self.dt, half_skin)
            self.comm.Allreduce(flag, total, op=MPI.MAX)
            if total[0]:
                self._rebuild()
                self.rebuilds += 1
            else:
                self._exchange()
            k = self.k + 1
            K.finish_step(self.pos, self.vel, self.acc, self.vpred, self.nown, self.nbr_start,
                          self.nbr_idx, self.P, zb[off + s + 1], vb[off + s + 1], k,
                          self.sample_every, sampling, self.period, self.bins, ke, self.ke_k0,
                          self.work, self.vd)
            self.k = k

    # ------------------------------------------------------------------ diagnostics

    def reduced(self):
        """(bins, ke, work) summed over ranks."""
        if self.size == 1:
            return self.bins.copy(), self.ke.copy(), self.work.copy()
        from mpi4py import MPI

        out = []
        for a in (self.bins, self.ke, self.work):
            r = np.empty_like(a)
            self.comm.Allreduce(a, r, op=MPI.SUM)
            out.append(r)
        return tuple(out)

    def reduced_velocities(self):
        """(vd_hist, vd_mom) of :meth:`set_velocity_histograms` summed over ranks."""
        if self.size == 1:
            return self.vd_hist.copy(), self.vd_mom.copy()
        from mpi4py import MPI

        out = []
        for a in (self.vd_hist, self.vd_mom):
            r = np.empty_like(a)
            self.comm.Allreduce(a, r, op=MPI.SUM)
            out.append(r)
        return tuple(out)

    def energy(self):
        """Total energy (kinetic + gravitational + elastic δ^{5/2} terms) of the global state [J].

        O(N²) pair search: for small test systems.
        """
        P = self.P
        gid, pos, vel, _ = self.gather()
        m, g, d = P[K.IDX["mass"]], P[K.IDX["gravity"]], P[K.IDX["diameter"]]
        rad, R, H = 0.5 * d, P[K.IDX["cell_radius"]], P[K.IDX["lid_height"]]
        zb, _ = self._base(self.k)
        e = 0.5 * m * np.sum(vel**2) + m * g * np.sum(pos[:, 2])
        if pos.shape[0] > 1:
            diff = pos[:, None, :] - pos[None, :, :]
            r = np.sqrt(np.sum(diff**2, axis=-1))
            iu = np.triu_indices(pos.shape[0], 1)
            delta = np.maximum(d - r[iu], 0.0)
            e += 0.4 * P[K.IDX["k_gg"]] * np.sum(delta**2.5)
        if P[K.IDX["side"]]:
            delta = np.maximum(np.hypot(pos[:, 0], pos[:, 1]) + rad - R, 0.0)
            e += 0.4 * P[K.IDX["k_gw"]] * np.sum(delta**2.5)
        if P[K.IDX["base"]]:
            delta = np.maximum(zb + rad - pos[:, 2], 0.0)
            e += 0.4 * P[K.IDX["k_gb"]] * np.sum(delta**2.5)
        if P[K.IDX["lid"]]:
            delta = np.maximum(pos[:, 2] + rad - zb - H, 0.0)
            e += 0.4 * P[K.IDX["k_gl"]] * np.sum(delta**2.5)
        return float(e)
