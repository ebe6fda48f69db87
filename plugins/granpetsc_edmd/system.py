"""The state of one event-driven realisation and the Python side of its loop.

:class:`EDMDSystem` owns the arrays of :mod:`.kernels` (grains with their own clocks, cell lists,
the event calendar, counters and sampling sums) and calls :func:`.kernels.advance` in chunks; it
never does per-event work.  :meth:`EDMDSystem.state` / :meth:`EDMDSystem.from_state` copy every
array verbatim, so a restored run continues bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from granpetsc.constants import GRAVITY
from granpetsc.contracts import forcing_traits

from granpetsc_dem.kernels import NSAMP

from . import kernels as K

#: Standard gravity [m/s²] (the DEM's value, granpetsc_dem.system.make_params).


#: Compiled drive kinds (granpetsc_edmd.kernels.base_motion) by forcing plugin name.
FORCING_KINDS = {"none": 0, "sine": 1, "sine_am": 2, "square_am": 3}


def forcing_params(forcing):
    """Compiled base-motion parameters {fkind, amplitude, omega, fm, ratio, duty, width, period}
    of a forcing plugin, checked against the plugin's own z_b, z_b', z_b'' (relative 1e-12 of
    their peak values) on a dense sample of times.

    The event loop evaluates z_b(t) in compiled code, so it accepts the drives it has compiled:
    the static base, ``sine`` and the ``sine_am`` / ``square_am`` modulations; anything else, or
    a plugin whose motion differs from these formulas, raises ValueError.
    """
    drive = forcing_traits(forcing)
    name = drive.name
    if name not in FORCING_KINDS:
        raise ValueError(f"the event loop has z_b(t) compiled for the forcings "
                         f"{', '.join(FORCING_KINDS)}; {name!r} is not one of them")
    kind = FORCING_KINDS[name]
    params = {"fkind": float(kind), "amplitude": 0.0, "omega": 0.0, "fm": 0.0, "ratio": 0.0,
              "duty": 0.0, "width": 0.0, "period": drive.period or 0.0}
    if kind >= 1:
        params.update(amplitude=float(forcing.amplitude), omega=float(forcing.omega))
    if kind >= 2:
        params.update(fm=float(forcing.modulation_frequency), ratio=float(forcing.ratio))
    if kind == 3:
        params.update(duty=float(forcing.duty),
                      width=float(forcing.rise_time * forcing.modulation_frequency))
    P = np.zeros(len(K.PARAM_NAMES))
    for key, value in params.items():
        if key != "period":
            P[K.IDX[key]] = value
    span = params["period"] or 1.0
    t = np.concatenate([np.linspace(0.0, 2.0 * span, 20001),
                        np.random.default_rng(0).uniform(0.0, 50.0 * span, 2000)])
    got = K.base_motion_array(P, t)
    for row, f in enumerate((forcing.position, forcing.velocity, forcing.acceleration)):
        want = np.asarray(f(t), dtype=float)
        scale = float(np.max(np.abs(want))) or 1.0
        if not np.allclose(got[row], want, rtol=0.0, atol=1e-12 * scale):
            raise ValueError(f"the compiled base motion of {name!r} differs from the plugin's "
                             f"(derivative {row}) by {np.max(np.abs(got[row] - want)) / scale:.2g} "
                             "of its peak")
    return params


#: Parameters of the cell grid (cells per axis and their widths), set by :func:`_set_grid`.
GRID_PARAMS = (K.NCX, K.NCY, K.NCZ, K.CWX, K.CWY, K.CWZ)


def _set_grid(P, lo, ext, ncs):
    """The cell grid in ``P``: ``ncs`` cells per axis over the box from ``lo`` [m] of extents
    ``ext`` [m]."""
    for a in range(3):
        P[K.NCX + a] = ncs[a]
        P[K.X0 + a] = lo[a]
        P[K.CWX + a] = ext[a] / ncs[a]


def _cache_aligned(a, line=64):
    """A copy of array ``a`` starting on a ``line``-byte boundary (the grain records: each row
    then spans whole cache lines)."""
    buf = np.empty(a.nbytes + line, np.uint8)
    off = -buf.ctypes.data % line
    out = buf[off:off + a.nbytes].view(a.dtype).reshape(a.shape)
    out[...] = a
    return out


class EDMDSystem:
    """One realisation: N hard spheres in the cylinder cell (``geometry="cylinder"``: base moving
    with ``forcing``, side wall of radius ``cell_radius``, optional lid ``lid_height`` above the
    base) or in a periodic cube of side ``box`` (``geometry="periodic"``, no gravity).

    Restitutions ``e`` (Eq. 2.10), ``e_base``, ``e_side``, ``e_lid`` (Eq. 2.9); ``tc`` [s] the TC
    threshold; ``v_min`` [m/s] the normal speed below which a collision is elastic; ``bins``
    (nz, nr) sampling grid over [0, R] × [0, H] in the base frame;
    ``nphase`` phases per drive period; ``sample_interval`` [s]; ``debug`` checks overlaps at
    every event; ``log_capacity`` rows of the per-collision log (:data:`.kernels.LOG_COLS`);
    ``cell_size`` [m] of the cell lists (None: automatic, see :meth:`_cell_width`).
    """

    def __init__(self, *, n, diameter, mass, e=1.0, e_base=1.0, e_side=1.0, e_lid=1.0, tc=0.0,
                 forcing=None, geometry="cylinder", cell_radius=1.0, lid_height=1.0, lid=True,
                 box=1.0, gravity=GRAVITY, bins=(1, 1), nphase=0, sample_interval=1.0,
                 debug=False, log_capacity=0, cell_size=None, v_min=0.0):
        self.n = int(n)
        P = np.zeros(len(K.PARAM_NAMES))
        periodic = geometry == "periodic"
        drive = ({"fkind": 0.0, "amplitude": 0.0, "period": 0.0} if forcing is None
                 else forcing_params(forcing))
        period, amp = drive.pop("period"), drive["amplitude"]
        vals = {**drive, "diameter": diameter, "mass": mass,
                "gravity": 0.0 if periodic else gravity, "cell_radius": cell_radius,
                "lid_height": lid_height, "e": e, "e_base": e_base, "e_side": e_side,
                "e_lid": e_lid, "tc": tc, "geom": 1.0 if periodic else 0.0, "box": box,
                "lid": float(bool(lid)), "sample_interval": sample_interval,
                "period": period, "nphase": nphase if period > 0 else 0,
                "debug": float(bool(debug)), "v_min": v_min}
        if periodic:
            cw = self._cell_width(cell_size, diameter, box**3)
            nc = int(box // cw)
            if nc < 3:
                raise ValueError(f"the periodic box ({box:g} m) must be at least 3 diameters wide")
            lo, ext, ncs = (0.0, 0.0, 0.0), (box, box, box), (nc, nc, nc)
        else:
            if cell_radius <= 0.5 * diameter:
                raise ValueError("the cell radius must exceed the grain radius")
            top = lid_height + amp
            ext_z = top + amp
            lo = (-cell_radius, -cell_radius, -amp)
            ext = (2 * cell_radius, 2 * cell_radius, ext_z)
            cw = self._cell_width(cell_size, diameter, ext[0] * ext[1] * ext[2])
            ncs = tuple(max(1, int(x // cw)) for x in ext)
        self.fixed_cells = cell_size is not None
        for name, value in vals.items():
            P[K.IDX[name]] = value
        _set_grid(P, lo, ext, ncs)
        self.P = P
        self.period = period
        self.nphase = int(P[K.NPHASE])
        ncell = int(np.prod(ncs))
        nz, nr = bins
        self.gs = _cache_aligned(np.zeros((self.n, K.NGS)))
        self.gi = _cache_aligned(np.full((self.n, K.NGI), -1, np.int32))
        self.head = np.full(ncell, -1, np.int32)
        self.hkey = np.full(self.n, K.INF)
        self.heap = np.tile(np.arange(self.n, dtype=np.int32), (2, 1))
        self.ist = np.zeros(K.NIST, np.int64)
        self.fst = np.zeros(K.NFST)
        self.acc = np.zeros(K.NACC)
        self.bins = np.zeros((self.nphase + 1, nz, nr, NSAMP))
        self.ke = np.zeros(1024)
        self.log = np.zeros((int(log_capacity), K.LOG_COLS))
        #: the event loop's context and scratch arrays (granpetsc_edmd.kernels.bind)
        self.ctx = np.zeros(K.NCTX, np.int64)
        self.scratch = (np.zeros(6), np.zeros(27, np.int64))

    #: Mean grains per cell aimed at by the automatic cell size (a dilute gas gets cells wider than
    #: d, fewer crossing events for a few more pair tests; capped at 3 d).
    GRAINS_PER_CELL = 0.2
    #: Other grains per cell, as the average grain sees them, that :meth:`fit_cells` aims at.
    #: On the 11 kHz mustard-seed beds of tools/edmd_throughput.py (1 000 grains, 1 and 2 times
    #: half a monolayer, ``--beds 1 2``) fixed cell widths of 2.2–3.0 d and 1.3–1.8 d were the
    #: fastest, within the noise of each other (2026-12-20 04:12 UTC); this target gives 2.6 and
    #: 1.5 d there, and d at 4 times (the densities: :meth:`local_density`).
    NEIGHBOURS_PER_CELL = 0.15
    #: Side [d] of the cubes :meth:`local_density` counts the grains in.
    DENSITY_CUBE = 2.0
    #: Relative change of the cell width below which :meth:`fit_cells` keeps the cells.
    FIT_TOLERANCE = 0.1
    #: At most this many cells per grain after :meth:`fit_cells` (a dense bed in a tall, wide
    #: box would otherwise get d-wide cells by the billion; 4 bytes each).
    MAX_CELLS_PER_GRAIN = 64

    @staticmethod
    def _width_for(diameter, per_cell, per_d3):
        """Cell width [m] holding ``per_cell`` grains at ``per_d3`` grains per d³, within
        [d, 3d]."""
        return diameter * min(3.0, max(1.0, (per_cell / max(per_d3, 1e-12)) ** (1 / 3)))

    def _cell_width(self, cell_size, diameter, volume):
        """Cell width [m]: ``cell_size`` (at least d) or, if None, the automatic choice."""
        if cell_size is not None:
            return max(float(cell_size), diameter)
        return self._width_for(diameter, self.GRAINS_PER_CELL, self.n * diameter**3 / volume)

    def local_density(self):
        """Grain-weighted number density n_w [grains per d³] around the grains now: the other
        grains in a grain's cube of side :data:`DENSITY_CUBE` d, averaged over the grains,
        Σ_c n_c(n_c − 1) / (V Σ_c n_c) (a vibrated bed is densest where its grains are: the
        box average misses that)."""
        d = self.P[K.DIAM]
        pos, _ = self.snapshot()
        lo = np.array([self.P[K.X0], self.P[K.Y0], self.P[K.Z0]])
        cube = np.floor((pos - lo) / (self.DENSITY_CUBE * d)).astype(np.int64)
        cube -= cube.min(axis=0)
        span = cube.max(axis=0) + 1
        counts = np.bincount(cube[:, 0] + span[0] * (cube[:, 1] + span[1] * cube[:, 2]))
        return float(np.sum(counts * (counts - 1.0)) / (self.n * self.DENSITY_CUBE**3))

    def fit_cells(self):
        """Fit the cell lists to the bed as it is now (the edmd model calls it after each tenth
        of its warm-up): the cell width d·(:data:`NEIGHBOURS_PER_CELL`/n_w)^{1/3} within
        [d, 3d] (n_w of :meth:`local_density`; no narrower than :data:`MAX_CELLS_PER_GRAIN`
        allows), unless it is within :data:`FIT_TOLERANCE` of the present one or gives the same
        number of cells on every axis, the cells were given (``cell_size``) or the box is
        periodic (a uniform gas). Every grain is moved to the current time on its flight and every event predicted
        anew: the trajectory goes on exactly (to round-off). Returns the new width [m] or None."""
        P = self.P
        if self.fixed_cells or P[K.GEOM] == 1.0:
            return None
        d, cw_now = P[K.DIAM], self.cell_width
        ext = tuple(P[K.CWX + a] * P[K.NCX + a] for a in range(3))
        cw = self._width_for(d, self.NEIGHBOURS_PER_CELL, self.local_density())
        cw = max(cw, (ext[0] * ext[1] * ext[2] / (self.MAX_CELLS_PER_GRAIN * self.n)) ** (1 / 3))
        ncs = tuple(max(1, int(x // cw)) for x in ext)
        if (abs(cw / cw_now - 1.0) <= self.FIT_TOLERANCE
                or ncs == tuple(int(P[K.NCX + a]) for a in range(3))):
            return None
        pos, vel = self.snapshot()
        self.gs[:, 0:3], self.gs[:, 3:6] = pos, vel
        self.gs[:, K.T_STATE] = self.time
        lo = (P[K.X0], P[K.Y0], P[K.Z0])
        _set_grid(P, lo, ext, ncs)
        self.head = np.full(int(np.prod(ncs)), -1, np.int32)
        self._initialise()
        return self.cell_width

    # ------------------------------------------------------------------ state

    @property
    def pos(self):
        """Stored positions [m] (a view of ``gs``; valid at each grain's own clock)."""
        return self.gs[:, 0:3]

    @pos.setter
    def pos(self, value):
        self.gs[:, 0:3] = value

    @property
    def vel(self):
        """Stored velocities [m/s] (a view of ``gs``; valid at each grain's own clock)."""
        return self.gs[:, 3:6]

    @vel.setter
    def vel(self, value):
        self.gs[:, 3:6] = value

    @property
    def cell_width(self):
        """Lateral width of the cells [m] (x and y; the z width fits the box's height)."""
        return float(self.P[K.CWX])

    @property
    def time(self):
        """Current time t [s]."""
        return float(self.fst[K.T_NOW])

    @property
    def collisions(self):
        """Collisions so far (grain–grain + base + side + lid)."""
        i = self.ist
        return int(i[K.NPAIR] + i[K.NBASE] + i[K.NSIDE] + i[K.NLID])

    def place_random(self, seed, speed):
        """Random sequential non-overlapping insertion (thesis §4.2) and Gaussian velocities of
        σ = ``speed`` per component [m/s], from ``numpy.random.default_rng(seed)``."""
        rng = np.random.default_rng(seed)
        P, d = self.P, self.P[K.DIAM]
        self.head[:] = -1
        placed, tries = 0, 0
        while placed < self.n:
            m = 4 * (self.n - placed) + 64
            if P[K.GEOM] == 1.0:
                cand = rng.uniform(0.0, P[K.BOX], size=(m, 3))
            else:
                rr = P[K.RCELL] - 0.5 * d
                r = rr * np.sqrt(rng.uniform(0.0, 1.0, m))
                a = rng.uniform(0.0, 2.0 * math.pi, m)
                zlo = P[K.AMP] + 0.5 * d
                zhi = P[K.HLID] - P[K.AMP] - 0.5 * d
                if zhi <= zlo:
                    raise ValueError("the cell is lower than a grain plus the drive's stroke")
                cand = np.column_stack([r * np.cos(a), r * np.sin(a), rng.uniform(zlo, zhi, m)])
            placed = K.insert(P, cand, self.gs, placed, self.head, self.gi)
            tries += m
            if tries > 2000 * self.n + 100000:
                raise ValueError(f"random insertion placed only {placed} of {self.n} grains: "
                                 "the cell is too full for random sequential insertion")
        self.set_state(self.pos, rng.normal(0.0, speed, size=(self.n, 3)), 0.0)

    def set_state(self, pos, vel, t=0.0):
        """All grains at time t; resets counters and the calendar."""
        self.gs[:, 0:3] = pos
        self.gs[:, 3:6] = vel
        self.gs[:, K.T_STATE] = t
        self.fst[K.T_NOW] = t
        self.gi[:, K.CNT] = 0
        self.gs[:, K.T_LAST] = -1.0e300
        self.ist[:] = 0
        self._initialise()

    ARRAYS = ("gs", "gi", "head", "hkey", "heap", "ist", "fst", "acc", "bins", "ke", "P")

    def state(self):
        """Every array of the realisation (copies), for a checkpoint."""
        return {name: getattr(self, name).copy() for name in self.ARRAYS}

    def from_state(self, data):
        """Restore :meth:`state` exactly (ValueError if the parameters differ; the cell grid may,
        as :meth:`fit_cells` changes it, unless the cells were given)."""
        settings = np.ones(self.P.size, bool)
        if not self.fixed_cells:      # given cells (``cell_size``) must be the checkpoint's
            settings[list(GRID_PARAMS)] = False
        differ = settings & (np.asarray(data["P"]) != self.P)
        if differ.any():
            diff = [K.PARAM_NAMES[q] for q in np.nonzero(differ)[0]]
            raise ValueError(f"the checkpoint was made with different settings ({', '.join(diff)})")
        if data["bins"].shape != self.bins.shape:
            raise ValueError("the checkpoint's bins do not match numerics.grid / output_phases")
        if any(name not in data or np.shape(data[name]) != getattr(self, name).shape
               for name in ("gs", "gi", "heap")):
            raise ValueError("the checkpoint was written by an older layout of the event loop's "
                             "grain records; rerun it without edmd.restart")
        for name in self.ARRAYS:
            setattr(self, name, np.array(data[name], dtype=getattr(self, name).dtype))
        self.gs, self.gi = _cache_aligned(self.gs), _cache_aligned(self.gi)

    # ------------------------------------------------------------------ running

    def start_sampling(self):
        """Zero the sums and sample from the next multiple of the sample interval."""
        dts = self.P[K.DTS]
        self.ist[K.SAMPLE_K] = int(math.floor(self.time / dts)) + 1
        self.ist[K.SAMPLE_K0] = self.ist[K.SAMPLE_K]
        self.ist[K.NSAMP] = 0
        self.bins[...] = 0.0
        self.acc[:] = 0.0

    #: (dtype, shape) of the arrays the event loop reaches through its context
    #: (:func:`.kernels.bind`), which reads them as C-contiguous buffers of exactly these
    LAYOUT = {"P": (np.float64, lambda n, c: (len(K.PARAM_NAMES),)),
              "gs": (np.float64, lambda n, c: (n, K.NGS)), "gi": (np.int32, lambda n, c: (n, K.NGI)),
              "head": (np.int32, lambda n, c: (c,)), "hkey": (np.float64, lambda n, c: (n,)),
              "heap": (np.int32, lambda n, c: (2, n)), "ist": (np.int64, lambda n, c: (K.NIST,)),
              "acc": (np.float64, lambda n, c: (K.NACC,))}

    def _check_layout(self):
        """RuntimeError unless every array of :data:`LAYOUT` has its dtype and shape and is
        C-contiguous (a wrong one would be misread through the loop's context, not refused)."""
        ncell = int(np.prod([self.P[K.NCX + a] for a in range(3)]))
        for name, (dtype, shape) in self.LAYOUT.items():
            a = getattr(self, name)
            want = shape(self.n, ncell)
            if a.dtype != dtype or a.shape != want or not a.flags.c_contiguous:
                raise RuntimeError(f"EDMD array {name} is {a.dtype}{a.shape} "
                                   f"(C-contiguous: {a.flags.c_contiguous}), the loop needs "
                                   f"{np.dtype(dtype)}{want}: a bug in granpetsc_edmd")

    def _initialise(self):
        """Cell lists and every grain's event anew (:func:`.kernels.initialise`)."""
        self._check_layout()
        K.initialise(self.P, self.gs, self.gi, self.head, self.hkey, self.heap, self.ist, self.fst,
                     self.acc, self.log, self.ctx, *self.scratch)

    def run(self, stop_collisions, t_end=math.inf, sampling=False):
        """Advance until ``stop_collisions`` collisions in total (or time ``t_end``); returns the
        kernel's reason code.  Grows the KE buffer as needed."""
        self._check_layout()
        while True:
            code = K.advance(self.P, self.gs, self.gi, self.head, self.hkey, self.heap, self.ist,
                             self.fst, self.acc, self.bins, self.ke, self.log,
                             int(stop_collisions), float(min(t_end, 1e300)), bool(sampling),
                             self.ctx, *self.scratch)
            if code == K.KE_FULL:
                self.ke = np.concatenate([self.ke, np.zeros(self.ke.size)])
            else:
                return code

    # ------------------------------------------------------------------ diagnostics

    def energy(self):
        """Total energy Σ m|v|²/2 + m g z at the current time [J]."""
        return float(K.energy(self.P, self.gs, self.time))

    def temperature(self):
        """Granular temperature θ of all grains at the current time [m²/s²]."""
        return float(K.kinetic_temperature(self.P, self.gs, self.time))

    def snapshot(self):
        """(positions, velocities) of every grain at the current time."""
        tau = self.time - self.gs[:, K.T_STATE]
        g = self.P[K.GRAV]
        pos = self.pos + self.vel * tau[:, None]
        pos[:, 2] -= 0.5 * g * tau**2
        vel = self.vel.copy()
        vel[:, 2] -= g * tau
        return pos, vel

    def counts(self):
        """Event statistics as a dict."""
        i = self.ist
        return {"collisions": self.collisions, "pair": int(i[K.NPAIR]), "base": int(i[K.NBASE]),
                "side": int(i[K.NSIDE]), "lid": int(i[K.NLID]), "cell_crossings": int(i[K.NCROSS]),
                "events": int(i[K.EVENTS]), "tc_collisions": int(i[K.NTC]),
                "slow_elastic_collisions": int(i[K.NSLOW]), "root_iterations": int(i[K.NROOT]),
                "repredictions": int(i[K.REPREDICT]),
                "overlaps": int(i[K.OVERLAPS]), "max_overlap_rel": float(self.acc[K.MAX_OVERLAP])}
