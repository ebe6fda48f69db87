"""Compiled event loop of the event-driven hard-sphere MD (numba, ``@njit(cache=True,
error_model="numpy")``: no zero-division checks; every division is guarded or cannot meet 0).

Grains fly on parabolas under gravity between instantaneous binary collisions (thesis §2.2):
grain–grain by Eq. 2.10 with restitution e, grain–wall (base, cylinder side, lid) by Eq. 2.9 with
the wall's e_w, the base and the lid moving with the drive z_b(t).  Each grain keeps its own clock:
its state, the row ``gs[i]`` of position (columns 0–2) and velocity (3–5) valid at the time
``gs[i, T_STATE]`` and the time of its last collision ``gs[i, T_LAST]`` (the first 64 bytes of
the row, so a pair test reads one cache line), is moved only when it collides (lazy update, no
O(N) work per event; a cell crossing leaves it as it is).  What else the loop keeps per grain is
in the rest of that row and in one row of the integer record ``gi`` (columns :data:`CX` ...,
64-byte aligned), so an event touches three cache lines of its grain rather than one per array,
and the kernels pass few arrays.

Event calendar: one entry per grain (Rapaport; Lubachevsky), its earliest predicted event, in
an indexed 4-ary min-heap (``hkey`` times in heap order, ``heap[0]`` their grains, ``heap[1, i]``
grain i's place, compact, as the sifts write it at every level), updated in place whenever the
grain is re-predicted.  The event is the grain's cell crossing through face ``gi[i, EF]`` (0..5:
−x, +x, −y, +y, −z, +z) or, when that is −1, its remembered earliest other event: time
``gs[i, BT]``, partner ``gi[i, BP]`` (≥ 0 a grain, :data:`BASE`, :data:`SIDE`, :data:`LID` or
:data:`NONE`: re-predict) and the partner's collision counter ``gi[i, BC]`` at prediction; when
that counter has changed since, the event is void and the grain is re-predicted then (lazy
invalidation).  The loop prefetches the records of the grain with the second earliest entry
(the root's earliest child), most often the next event's.  Cell lists: a uniform grid of cells
at least one diameter wide (``gi[i, CX:CX+3]`` grain i's cell), doubly linked lists per cell, a
crossing event when a grain leaves its cell, so a pair is searched only over the 27
neighbouring cells; after a crossing only the 9 newly neighbouring cells, and only the crossed
axis' next crossing is computed anew (each axis' next crossing is remembered, ``gs[i, XT:]``,
``gi[i, XF:]``).  The base and the lid are searched only up to the grain's next crossing (and
again after it), and only from the layers of cells that reach down to max z_b + d/2 (up to the
lowest lid position − d/2): higher up no contact is possible before the next crossing
(:func:`_walls_in_reach`).

Argument passing: the per-event kernels reach the loop's arrays through one context address
(:func:`bind`, :func:`_arrays`), not as numba array arguments, whose seven to nine words each
are pushed at every call.

Exact event times: pairs from the quadratic |r + v τ| = d (gravity is common, so the relative
motion is straight); side wall |x_⊥ + v_⊥ τ| = R − d/2; the base from the first root of
h(t) = z(t) − d/2 − z_b(t), bracketed by the times the parabola enters the band
[min z_b, max z_b] + d/2 and leaves it below, then a safeguarded Newton iteration from the left:
with h'' ≥ −M (M = g + max|z_b''|) the curve h(t) + h'(t)s − M s²/2 bounds h from below, so
stepping to its first zero never passes a root of h (no early root is missed, grazing included)
and converges quadratically onto a crossing; where the grain is out of the band (a rebound) it
goes straight to the parabola's return into it.  The time up to which a search proved no
contact is kept per grain and flight (``gs[i, BLO]``), and the search after a crossing starts
there.  The lid likewise with h = z_b + H − d/2 − z (``gs[i, LLO]``).

Inelastic collapse: the TC model (Luding & McNamara 1998): a collision whose grain(s) collided
less than t_c before uses restitution 1; and, optionally, a collision approaching slower than
v_min is elastic (restitution → 1 at vanishing impact speed, as for real viscoelastic grains:
this stops the collapse of a grain gliding along the concave side wall, whose chord times shrink
with its normal speed and never fall below t_c while the sequence converges).  Both are counted.

Geometry ``P[GEOM]``: 0 the vibrated cylinder cell (base, side wall, optional lid, gravity −g ẑ),
1 a periodic cube of side L (no walls; for the equation of state and homogeneous cooling).
Forcing ``P[FKIND]``: 0 static base z_b = 0, 1 z_b = a0 cos(ωt) (granpetsc_forcing.sine), 2 and 3
the sine and square amplitude modulations of granpetsc_forcing.modulated (the same formulas,
compiled; :func:`granpetsc_edmd.system.forcing_params` checks them against the plugin).
"""

import math

import numpy as np
from llvmlite import ir
from numba import carray, njit
from numba.core import cgutils, types
from numba.extending import intrinsic

from granpetsc_dem.kernels import phase_index, sample

PARAM_NAMES = (
    "diameter", "mass", "gravity", "cell_radius", "lid_height", "e", "e_base", "e_side", "e_lid",
    "tc", "fkind", "amplitude", "omega", "geom", "box", "lid", "ncx", "ncy", "ncz", "x0", "y0",
    "z0", "cwx", "cwy", "cwz", "sample_interval", "period", "nphase", "debug", "v_min",
    "fm", "ratio", "duty", "width",
)
IDX = {name: i for i, name in enumerate(PARAM_NAMES)}
DIAM, MASS, GRAV, RCELL, HLID, E_PP, E_BASE, E_SIDE, E_LID, TC = range(10)
FKIND, AMP, OMEGA, GEOM, BOX, HASLID, NCX, NCY, NCZ, X0, Y0, Z0, CWX, CWY, CWZ = range(10, 25)
DTS, PERIOD, NPHASE, DEBUG, VMIN = range(25, 30)
FM, RATIO, DUTY, WIDTH = range(30, 34)

# columns of the float grain record ``gs`` after position (0-2) and velocity (3-5): the state's
# time, the last collision's, the remembered non-crossing event's and the next crossing's per axis
# (XT + 0..2) and the base's and lid's search frontiers (BLO, LLO: on the current flight no
# contact before these times); 16 columns, two cache lines (state and clock in the first, for
# the pair tests)
T_STATE, T_LAST, BT, XT, BLO, LLO = 6, 7, 8, 9, 12, 13
NGS = 16
# columns of the integer grain record ``gi`` (int32, 16 columns, one cache line): cell
# coordinates (CX + 0..2), cell-list links, the scheduled crossing's face (−1: the remembered
# event), the remembered partner and its collision counter at prediction, the grain's own
# collision counter and its next crossing's face per axis (XF + 0..2)
CX, NXT, PRV, EF, BP, BC, CNT, XF = 0, 3, 4, 5, 6, 7, 8, 9
NGI = 16
# integer state ``ist``
EVENTS, NPAIR, NBASE, NSIDE, NLID, NCROSS, NTC, SAMPLE_K, NSAMP, OVERLAPS, NLOG, REPREDICT, \
    SAMPLE_K0, NSLOW, NROOT = range(15)
NIST = 15
# float state ``fst``
T_NOW = 0
NFST = 1
# accumulators ``acc``
BASE_IN, LID_IN, VIRIAL, DISSIPATED, SIDE_IN, MAX_OVERLAP = range(6)
NACC = 6
# log columns
LOG_COLS = 8  # t, i, j, e used, v_n before, v_n after, v_z(i) after, z(i)

BASE, SIDE, LID, NONE = -1, -2, -3, -10
INF = 1.0e300
# return codes of :func:`advance`
DONE_COLLISIONS, DONE_TIME, KE_FULL, LOG_FULL = range(4)


# ----------------------------------------------------------------------------- memory


@intrinsic
def _prefetch(typingctx, arr, i, col):
    """Ask the CPU to fetch the cache line of ``arr[i, col]`` (llvm.prefetch: a read, kept in all
    cache levels); no effect on results."""
    def codegen(context, builder, sig, args):
        aryty = sig.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        idx = [context.cast(builder, v, t, types.intp) for v, t in zip(args[1:], sig.args[1:])]
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, idx)
        i8p, i32 = ir.IntType(8).as_pointer(), ir.IntType(32)
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
            "llvm.prefetch.p0i8")
        builder.call(fn, [builder.bitcast(ptr, i8p), ir.Constant(i32, 0), ir.Constant(i32, 3),
                          ir.Constant(i32, 1)])
        return context.get_dummy_value()
    return types.void(arr, i, col), codegen


def _pointer_intrinsic(dtype):
    """An intrinsic that reads an int64 address as a pointer to ``dtype``."""
    @intrinsic
    def pointer(typingctx, address):
        sig = types.CPointer(dtype)(types.int64)

        def codegen(context, builder, sig, args):
            return builder.inttoptr(args[0], context.get_value_type(sig.return_type))
        return sig, codegen
    return pointer


_f8_at, _i4_at, _i8_at = (_pointer_intrinsic(t) for t in (types.float64, types.int32, types.int64))
# the loop's context ``ctx`` (int64): the addresses of its arrays and their sizes (:func:`bind`)
C_P, C_GS, C_GI, C_HEAD, C_HKEY, C_HEAP, C_IST, C_ACC, C_LOG, C_SI, C_SC, C_N, C_NCELL, \
    C_NLOG = range(14)
NCTX = 16


@njit(cache=True, error_model="numpy")
def bind(ctx, P, gs, gi, head, hkey, heap, ist, acc, log, si, sc):
    """Write into ``ctx`` the addresses and sizes of the event loop's arrays; returns the address
    of ``ctx``, the one argument through which the per-event kernels (:func:`predict`,
    :func:`crossing`, ...) reach them all (:func:`_arrays`).  A numba call passes each array as
    seven to nine words on the stack; with its five per-event kernels called through the context
    the loop ran 1.22x faster at 1 000 grains and 1.11x at 20 000 (bitwise the same
    trajectories; the notes above :func:`_scan_list`).  The address is valid while the arrays
    live and keep their buffers: within the :func:`advance` or :func:`initialise` call that
    bound them (they are its arguments; ``ctx`` keeps stale addresses after it returns, so the
    per-event kernels must not be called from elsewhere).  The views trust the arrays' dtypes,
    shapes and C order: :meth:`granpetsc_edmd.system.EDMDSystem._check_layout` checks them
    before every call."""
    ctx[C_P], ctx[C_GS], ctx[C_GI], ctx[C_HEAD] = (P.ctypes.data, gs.ctypes.data, gi.ctypes.data,
                                                   head.ctypes.data)
    ctx[C_HKEY], ctx[C_HEAP], ctx[C_IST], ctx[C_ACC] = (hkey.ctypes.data, heap.ctypes.data,
                                                       ist.ctypes.data, acc.ctypes.data)
    ctx[C_LOG], ctx[C_SI], ctx[C_SC] = log.ctypes.data, si.ctypes.data, sc.ctypes.data
    ctx[C_N], ctx[C_NCELL], ctx[C_NLOG] = gs.shape[0], head.shape[0], log.shape[0]
    return ctx.ctypes.data


@njit(cache=True, error_model="numpy")
def _arrays(cp):
    """The arrays :func:`bind` put in the context at address ``cp``: (P, gs, gi, head, hkey,
    heap, ist, acc, log, si, sc), views with the types of the originals."""
    ctx = carray(_i8_at(cp), (NCTX,))
    n = ctx[C_N]
    return (carray(_f8_at(ctx[C_P]), (len(PARAM_NAMES),)), carray(_f8_at(ctx[C_GS]), (n, NGS)),
            carray(_i4_at(ctx[C_GI]), (n, NGI)), carray(_i4_at(ctx[C_HEAD]), (ctx[C_NCELL],)),
            carray(_f8_at(ctx[C_HKEY]), (n,)), carray(_i4_at(ctx[C_HEAP]), (2, n)),
            carray(_i8_at(ctx[C_IST]), (NIST,)), carray(_f8_at(ctx[C_ACC]), (NACC,)),
            carray(_f8_at(ctx[C_LOG]), (ctx[C_NLOG], LOG_COLS)), carray(_f8_at(ctx[C_SI]), (6,)),
            carray(_i8_at(ctx[C_SC]), (27,)))


# ----------------------------------------------------------------------------- base motion


@njit(cache=True, error_model="numpy")
def _envelope_shape(P, s):
    """Unit envelope H(s) ∈ [0, 1], dH/ds, d²H/ds² at modulation phase s of the AM drives
    (granpetsc_forcing.modulated: kind 2 sine_am, kind 3 square_am with raised-sine ramps)."""
    if P[FKIND] == 2.0:
        arg = 2.0 * math.pi * s
        return 0.5 * (1.0 + math.cos(arg)), -math.pi * math.sin(arg), \
            -2.0 * math.pi * math.pi * math.cos(arg)
    s = s - math.floor(s)
    w, duty = P[WIDTH], P[DUTY]
    up = s - math.floor(s + 0.5)
    down = s - duty
    if abs(up) < 0.5 * w or abs(down) < 0.5 * w:
        sign = 1.0 if abs(up) < 0.5 * w else -1.0
        u = (up if sign > 0.0 else down) * (math.pi / w)
        k = math.pi / w
        return 0.5 * (1.0 + sign * math.sin(u)), sign * 0.5 * k * math.cos(u), \
            -sign * 0.5 * k * k * math.sin(u)
    return (1.0 if 0.5 * w <= s <= duty - 0.5 * w else 0.0), 0.0, 0.0


@njit(cache=True, error_model="numpy")
def base_motion(P, t):
    """(z_b, z_b', z_b'') at time t [m, m/s, m/s²]: static (kind 0), a0 cos ωt (1), or
    a_hi A(t) cos ωt with the sine (2) or square (3) envelope A = ratio + (1 − ratio) H(f_m t)."""
    kind = P[FKIND]
    if kind == 0.0:
        return 0.0, 0.0, 0.0
    a, w = P[AMP], P[OMEGA]
    c = math.cos(w * t)
    s = math.sin(w * t)
    if kind == 1.0:
        return a * c, -a * w * s, -a * w * w * c
    fm, span = P[FM], 1.0 - P[RATIO]
    h, dh, d2h = _envelope_shape(P, fm * t)
    A, dA, d2A = P[RATIO] + span * h, span * dh * fm, span * d2h * fm * fm
    return a * A * c, a * (dA * c - A * w * s), a * ((d2A - A * w * w) * c - 2.0 * dA * w * s)


@njit(cache=True, error_model="numpy")
def base_motion_array(P, t):
    """:func:`base_motion` over an array of times: (3, n)."""
    out = np.empty((3, t.size))
    for k in range(t.size):
        out[0, k], out[1, k], out[2, k] = base_motion(P, t[k])
    return out


@njit(cache=True, error_model="numpy")
def _zb_bound(P):
    """Bounds of |z_b| [m] and |z_b''| [m/s²] over all times."""
    kind = P[FKIND]
    if kind == 0.0:
        return 0.0, 0.0
    a, w = P[AMP], P[OMEGA]
    if kind == 1.0:
        return a, a * w * w
    span, fm = 1.0 - P[RATIO], P[FM]
    if kind == 2.0:
        dh, d2h = math.pi, 2.0 * math.pi * math.pi
    else:
        k = math.pi / P[WIDTH]
        dh, d2h = 0.5 * k, 0.5 * k * k
    return a, a * (span * d2h * fm * fm + 2.0 * span * dh * fm * w + w * w)


# ----------------------------------------------------------------------------- flight


@njit(cache=True, error_model="numpy")
def at_time(gs, i, t, g, out):
    """Position and velocity of grain i at time t (parabola) into ``out`` (6,)."""
    tau = t - gs[i, T_STATE]
    out[0] = gs[i, 0] + gs[i, 3] * tau
    out[1] = gs[i, 1] + gs[i, 4] * tau
    out[2] = gs[i, 2] + gs[i, 5] * tau - 0.5 * g * tau * tau
    out[3] = gs[i, 3]
    out[4] = gs[i, 4]
    out[5] = gs[i, 5] - g * tau


@njit(cache=True, error_model="numpy")
def move(gs, i, t, g):
    """Advance grain i's stored state to time t."""
    tau = t - gs[i, T_STATE]
    if tau != 0.0:
        gs[i, 0] += gs[i, 3] * tau
        gs[i, 1] += gs[i, 4] * tau
        gs[i, 2] += gs[i, 5] * tau - 0.5 * g * tau * tau
        gs[i, 5] -= g * tau
        gs[i, T_STATE] = t


@njit(cache=True, error_model="numpy")
def _descend_to(z0, w, g, level):
    """First τ ≥ 0 at which z0 + wτ − gτ²/2 falls to ``level`` (z0 ≥ level); INF if never."""
    delta = z0 - level
    if delta <= 0.0:
        return 0.0
    if g > 0.0:
        s = math.sqrt(w * w + 2.0 * g * delta)
        if w >= 0.0:
            return (w + s) / g
        return 2.0 * delta / (s - w)
    if w < 0.0:
        return delta / (-w)
    return INF


@njit(cache=True, error_model="numpy")
def _rise_to(z0, w, g, level):
    """First τ ≥ 0 at which z0 + wτ − gτ²/2 rises to ``level``; 0 if already there and rising,
    INF if never (or already there but not rising)."""
    delta = level - z0
    if w <= 0.0:
        return INF
    if delta <= 0.0:
        return 0.0
    if g > 0.0:
        disc = w * w - 2.0 * g * delta
        if disc < 0.0:
            return INF
        return 2.0 * delta / (w + math.sqrt(disc))
    return delta / w


@njit(cache=True, error_model="numpy")
def _fall_to(z0, w, g, level):
    """First τ ≥ 0 at which z0 + wτ − gτ²/2 comes down to ``level`` moving down, also from
    (round-off) below it: a grain there and rising comes back after its apex."""
    if z0 > level:
        return _descend_to(z0, w, g, level)
    if w <= 0.0:
        return 0.0
    if g > 0.0:
        return (w + math.sqrt(max(w * w + 2.0 * g * (z0 - level), 0.0))) / g
    return INF


@njit(cache=True, error_model="numpy")
def _first_root(P, t0, z0, w, g, sign, offset, tstart, tend, tol, ist):
    """First root in [tstart, tend] (absolute times) of h(t) = sign·(z(t) − z_b(t)) − offset,
    z(t) = z0 + w(t − t0) − g(t − t0)²/2, h(tstart) ≥ 0.  Safeguarded Newton from the left (see
    the module docstring): each step goes to the first zero of the lower bound
    h + h's − Ms²/2, so no root is passed; where the grain is out of the band the wall sweeps
    (h ≥ sign·z − offset − max|z_b| > 0) it goes straight to the parabola's return into it.
    Returns (root, frontier): the root, or INF when none before ``tend``, and the time up to
    which there is proven to be none (the last iterate, beyond ``tend``), from which a later
    search on the same flight may start.
    """
    zbmax, zb2max = _zb_bound(P)
    if sign > 0.0:
        M = g + zb2max      # h'' = −g − z_b'' ≥ −(g + max|z_b''|)
    else:
        M = zb2max - g      # h'' = z_b'' + g ≥ −(max|z_b''| − g)
    edge = offset + zbmax   # the band's edge on the grain's side: sign·z > edge is out of it
    t = tstart
    for _ in range(100000):
        ist[NROOT] += 1
        tau = t - t0
        z = z0 + w * tau - 0.5 * g * tau * tau
        if sign * z > edge:
            wz = w - g * tau
            t += _descend_to(z, wz, g, edge) if sign > 0.0 else _rise_to(z, wz, g, -edge)
            if t > tend:
                return INF, t
            tau = t - t0
            z = z0 + w * tau - 0.5 * g * tau * tau
        zb, vb, _ab = base_motion(P, t)
        h = sign * (z - zb) - offset
        hp = sign * (w - g * tau - vb)
        if h <= tol and hp < 0.0:
            return t, t
        hh = h if h > 0.0 else 0.0
        if M > 0.0:
            s = (hp + math.sqrt(hp * hp + 2.0 * M * hh)) / M
        elif hp < 0.0:
            s = hh / (-hp)
        else:
            return INF, INF
        if s < 1e-15 * (1.0 + abs(t)):
            s = 1e-15 * (1.0 + abs(t))
        t = t + s
        if t > tend:
            return INF, t
    return t, t  # a grazing approach that never separates within the cap: collide there


@njit(cache=True, error_model="numpy")
def base_time(P, s6, t, limit, ist, start):
    """(time, frontier) of the next base collision of a grain with state ``s6`` at t: the time
    (INF if after ``limit``) and the time before which it is proven none (:func:`_first_root`);
    the search starts at ``start`` if later than t, a frontier of an earlier search on the same
    flight."""
    g, rad = P[GRAV], 0.5 * P[DIAM]
    zbmax, _ = _zb_bound(P)
    z, w = s6[2], s6[5]
    if zbmax == 0.0:  # static base: the parabola's root
        tau = _fall_to(z, w, g, rad)
        return (t + tau if t + tau <= limit else INF), start
    ta = max(t + _descend_to(z, w, g, zbmax + rad), start)
    if ta > limit:
        return INF, ta
    tb = t + _descend_to(z, w, g, -zbmax + rad)
    tol = 1e-20 * P[DIAM]
    return _first_root(P, t, z, w, g, 1.0, rad, ta, min(tb, limit), tol, ist)


@njit(cache=True, error_model="numpy")
def lid_time(P, s6, t, limit, ist, start):
    """(time, frontier) of the next lid collision (lid at z_b(t) + H) of a grain with state
    ``s6`` at t, as :func:`base_time`."""
    g, rad, H = P[GRAV], 0.5 * P[DIAM], P[HLID]
    zbmax, _ = _zb_bound(P)
    z, w = s6[2], s6[5]
    if zbmax == 0.0:
        tau = _rise_to(z, w, g, H - rad)
        return (t + tau if t + tau <= limit else INF), start
    low = H - zbmax - rad  # the lowest lid position, less a radius
    ta = max(t if z >= low else t + _rise_to(z, w, g, low), start)
    if ta > limit:
        return INF, ta
    # the window closes when the grain falls back below the lowest lid position
    if g > 0.0:
        tapex = t + max(w / g, 0.0)
        zapex = z + 0.5 * max(w, 0.0) * max(w / g, 0.0)
        tend = tapex + _descend_to(zapex, 0.0, g, H - zbmax - rad)
    else:
        tend = limit
    tol = 1e-20 * P[DIAM]
    return _first_root(P, t, z, w, g, -1.0, rad - H, ta, min(tend, limit), tol, ist)


@njit(cache=True, error_model="numpy")
def side_time(P, s6, t):
    """Time of the next side-wall collision (|x_⊥| = R − d/2, moving outward); INF if none."""
    x, y, vx, vy = s6[0], s6[1], s6[3], s6[4]
    a = vx * vx + vy * vy
    if a == 0.0:
        return INF
    b = x * vx + y * vy
    rr = P[RCELL] - 0.5 * P[DIAM]
    c = x * x + y * y - rr * rr
    if c >= 0.0 and b > 0.0:
        return t
    sq = math.sqrt(max(b * b - a * c, 0.0))
    if b > 0.0:
        tau = -c / (b + sq)
    else:
        tau = (sq - b) / a
    return t + tau


@njit(cache=True, error_model="numpy")
def pair_time(P, rx, ry, rz, vx, vy, vz, t):
    """Time of the next contact |r + v τ| = d of two grains whose separation r = r_i − r_j and
    relative velocity v are given at time t; INF if none.  The rejection (receding, b ≥ 0, or
    passing by, b² ≤ a c: nearly every pair of a scan) is one branch on quantities computed
    without a branch, which the CPU predicts well, rather than b's sign, which it cannot."""
    if P[GEOM] == 1.0:
        L = P[BOX]
        rx -= L * math.floor(rx / L + 0.5)
        ry -= L * math.floor(ry / L + 0.5)
        rz -= L * math.floor(rz / L + 0.5)
    b = rx * vx + ry * vy + rz * vz
    d = P[DIAM]
    c = rx * rx + ry * ry + rz * rz - d * d
    disc = b * b - (vx * vx + vy * vy + vz * vz) * c
    if (b < 0.0) & (disc > 0.0):  # approaching and meeting (disc > 0 whenever c ≤ 0)
        if c <= 0.0:
            return t
        return t + c / (-b + math.sqrt(disc))
    return INF


# ----------------------------------------------------------------------------- cells


@njit(cache=True, error_model="numpy")
def cell_index(P, cx, cy, cz):
    """Linear index of the cell with coordinates (cx, cy, cz)."""
    return cx + int(P[NCX]) * (cy + int(P[NCY]) * cz)


@njit(cache=True, error_model="numpy")
def cell_of(P, x, y, z):
    """Cell coordinates of a point (clamped to the grid; periodic coordinates assumed wrapped)."""
    cx = min(max(int(math.floor((x - P[X0]) / P[CWX])), 0), int(P[NCX]) - 1)
    cy = min(max(int(math.floor((y - P[Y0]) / P[CWY])), 0), int(P[NCY]) - 1)
    cz = min(max(int(math.floor((z - P[Z0]) / P[CWZ])), 0), int(P[NCZ]) - 1)
    return cx, cy, cz


@njit(cache=True, error_model="numpy")
def _link(head, gi, i, c):
    """Put grain i at the head of the list of the cell of linear index c."""
    gi[i, PRV] = -1
    gi[i, NXT] = head[c]
    if head[c] >= 0:
        gi[head[c], PRV] = i
    head[c] = i


@njit(cache=True, error_model="numpy")
def _unlink(head, gi, i, c):
    """Take grain i out of the list of its cell, of linear index c."""
    p, q = gi[i, PRV], gi[i, NXT]
    if p >= 0:
        gi[p, NXT] = q
    else:
        head[c] = q
    if q >= 0:
        gi[q, PRV] = p
    gi[i, NXT] = -1
    gi[i, PRV] = -1


@njit(cache=True, error_model="numpy")
def cell_insert(P, head, gi, i, cx, cy, cz):
    """Put grain i at the head of the list of cell (cx, cy, cz)."""
    gi[i, CX], gi[i, CX + 1], gi[i, CX + 2] = cx, cy, cz
    _link(head, gi, i, cell_index(P, cx, cy, cz))


@njit(cache=True, error_model="numpy")
def build_cells(P, gs, head, gi):
    """(Re)build the cell lists from the stored positions (grains in increasing index)."""
    head[:] = -1
    for i in range(gs.shape[0] - 1, -1, -1):
        cx, cy, cz = cell_of(P, gs[i, 0], gs[i, 1], gs[i, 2])
        cell_insert(P, head, gi, i, cx, cy, cz)


@njit(cache=True, error_model="numpy")
def _axis_cross(P, s6, gi, i, ax, t):
    """(time [s], face) at which grain i with state ``s6`` at t leaves its cell
    through one of the two faces normal to axis ``ax``; (INF, −1) if never."""
    per = P[GEOM] == 1.0
    g = P[GRAV]
    ci, n, w = gi[i, CX + ax], int(P[NCX + ax]), P[CWX + ax]
    lo = P[X0 + ax] + ci * w
    q, v = s6[ax], s6[3 + ax]
    hi = lo + w
    if ax < 2 or g == 0.0:  # straight: the face ahead, selected without a branch on v's sign
        up = v > 0.0
        ok = (up & (per | (ci < n - 1))) | ((v < 0.0) & (per | (ci > 0)))
        tc = t + max(hi - q if up else q - lo, 0.0) / abs(v)
        return (tc if ok else INF), (2 * ax + up if ok else -1)
    # vertical (g > 0): a rise through the upper face comes before any fall; both times are
    # computed (as _rise_to and _fall_to would) and selected without a branch on v's sign
    rise, fall = hi - q, q - lo
    disc = v * v - 2.0 * g * rise
    up = (ci < n - 1) & (v > 0.0) & (disc >= 0.0)
    t_up = max(2.0 * rise / (v + math.sqrt(max(disc, 0.0))), 0.0)
    s = math.sqrt(max(v * v + 2.0 * g * fall, 0.0))
    t_down = max((v + s) / g if v >= 0.0 else 2.0 * fall / (s - v), 0.0)
    if up:
        return t + t_up, 5
    return (t + t_down if ci > 0 else INF), (4 if ci > 0 else -1)


@njit(cache=True, error_model="numpy")
def cross_time(P, s6, gs, gi, i, t, axis):
    """(time [s], face) at which grain i with state ``s6`` at t leaves its cell: the earliest of
    its axes' crossings remembered in ``gs[i, XT:XT+3]`` (times), ``gi[i, XF:XF+3]`` (faces), which
    are first computed anew for every axis (``axis`` < 0: a new trajectory) or only for axis
    ``axis`` (just crossed: on the same trajectory only that axis' cell coordinate changed)."""
    for ax in range(3):
        if axis < 0 or ax == axis:
            gs[i, XT + ax], gi[i, XF + ax] = _axis_cross(P, s6, gi, i, ax, t)
    best, face = gs[i, XT], gi[i, XF]
    if gs[i, XT + 1] < best:
        best, face = gs[i, XT + 1], gi[i, XF + 1]
    if gs[i, XT + 2] < best:
        best, face = gs[i, XT + 2], gi[i, XF + 2]
    return best, face


# ----------------------------------------------------------------------------- calendar


@njit(cache=True, error_model="numpy")
def _sift_up(hkey, heap, k):
    t, i = hkey[k], heap[0, k]
    while k > 0:
        p = (k - 1) >> 2
        if hkey[p] <= t:
            break
        hkey[k] = hkey[p]
        heap[0, k] = heap[0, p]
        heap[1, heap[0, k]] = k
        k = p
    hkey[k] = t
    heap[0, k] = i
    heap[1, i] = k


@njit(cache=True, error_model="numpy")
def _sift_down(hkey, heap, k):
    n = hkey.shape[0]
    t, i = hkey[k], heap[0, k]
    while True:
        c = 4 * k + 1
        if c + 3 < n:  # a full node (all but at most one): the four children unrolled
            m, tm = c, hkey[c]
            if hkey[c + 1] < tm:
                m, tm = c + 1, hkey[c + 1]
            if hkey[c + 2] < tm:
                m, tm = c + 2, hkey[c + 2]
            if hkey[c + 3] < tm:
                m, tm = c + 3, hkey[c + 3]
        elif c < n:
            m, tm = c, hkey[c]
            for q in range(c + 1, n):
                if hkey[q] < tm:
                    m, tm = q, hkey[q]
        else:
            break
        if tm >= t:
            break
        hkey[k] = tm
        heap[0, k] = heap[0, m]
        heap[1, heap[0, k]] = k
        k = m
    hkey[k] = t
    heap[0, k] = i
    heap[1, i] = k


@njit(cache=True, error_model="numpy")
def schedule(hkey, heap, i, t):
    """Set the time of grain i's one calendar entry to t [s] and restore the heap order."""
    k = heap[1, i]
    old = hkey[k]
    hkey[k] = t
    if t < old:
        _sift_up(hkey, heap, k)
    else:
        _sift_down(hkey, heap, k)


# ----------------------------------------------------------------------------- prediction
# _scan_list and _schedule_best are inlined (numba IR) into the two prediction kernels: on a quiet
# machine 0.41-0.50 M collisions/CPU-s with it against 0.35 without (tools/edmd_throughput.py
# --grains 1000 --dem-steps 0). Inlining the small helpers (pair_time, cross_time, schedule) as
# well gave no gain beyond the noise but raised the first (uncached) compile of these kernels
# from 21 s to 87 s (granpetsc run configs/edmd_smoke.yaml with an empty numba cache).  Measured
# the same way on 2026-12-20 (--collisions 1000, alternating with the previous loop): inlining
# at_time, move, the cell-list helpers and _wrap, or pair_time with scalar arguments and the
# parabola helpers, gave nothing; inlining crossing (alone, or with predict_after_crossing) into
# advance made the loop about 12 % (2.2x) slower; branch-free selects in the heap's sift-down
# about 6 % slower.
# Where the time goes (perf, with a map of the compiled functions' addresses, 2026-12-20 02:20
# UTC, the 1 000-grain bed): predict_after_crossing 28 % (mostly the neighbours' state rows),
# predict 20 %, the heap's sift-down 12 %, the crossing times 15 % (divisions, the z root),
# advance 7 %, the base's root search 9 % (sin/cos of the drive), crossing 5 %; for 20 000 grains
# predict_after_crossing is 44 %, nearly half of it waiting for the neighbours' rows (cache
# misses).  Alternated in one process with the commit before each (the median of 40 ratios of
# 0.15 s chunks at 1 000 grains, of 16 at 20 000; load 0.8-2): the per-grain records
# gi/gs 1.08x and 1.04x, the heap place back in a compact array 1.07x and 1.00x, prefetching the
# next grain's records 0.99x and 1.18x, keeping void remembered events at a crossing 1.00x and
# 1.05x.  Tried and dropped: a ghost layer of empty cells instead of the scans' bounds tests
# (1.0x); an 8-ary heap (0.96x at 1 000); a calendar queue (Brown 1988: 2N buckets of twice the
# mean time between events, re-tuned every N events; bitwise the heap's results) 0.95x and
# 0.70x; the cell-list links in a compact array of their own 1.04x and 0.93x, or the next link
# in the state's cache line 1.02x and 1.00x; a straight axis' next crossing as the last plus the
# remembered cell width / |v| (no division) 0.98x; prefetching every scanned cell's first grain
# before the scan 0.94x and 0.96x; the neighbour loops over one flat cell counter 0.66x;
# inlining _axis_cross 1.02x and 0.98x.
# 2026-12-20 03:20-04:00 UTC, the 1 000-grain bed, load 0.9-1.8 (another engineer's job on the
# other core); each change alternated in one process with the commit before it, on copies of one
# warmed state (the median of 20-40 ratios of 75 000-collision chunks per run; the loop against
# itself gives 0.99 and 1.04, the noise of a run): the root search's jump over a rebound out of
# the band and its per-flight frontier (root iterations per base collision 18.6 -> 8.0) 1.04x
# and 1.06x; gathering the occupied cells' heads before the scans 1.02x in
# predict_after_crossing, then 1.06x more in predict; pair_time's one-branch rejection 1.09x,
# 1.01x, 1.04x; a straight axis' face by selects 1.04x, 1.02x; the vertical axis' rise and fall
# both computed and selected 1.03-1.06x (four runs).  Where the time goes now (perf, 03:52 UTC):
# predict_after_crossing 28 %, predict 17 %, the sift-down 14 %, advance 10 % (half its samples
# on pushing the exploded array arguments of its calls), _axis_cross 9 %, cross_time 7 %,
# crossing 6.5 %, the root search with its sincos 4 %.  Tried and dropped: a bottom-up sift-down (Wegener, the
# same places) 0.96x, 0.99x; unsigned places in the sift-down (no wrap-around code for negative
# indices) 0.95-1.04x, 1.01x on the mean of four runs; prefetching the gathered cells' first
# grains before the scan 0.94x; cross_time calling _axis_cross once outside its loop after a
# crossing 0.95x, also with the earliest axis selected from values loaded beforehand 0.98x;
# _axis_cross with scalar arguments instead of arrays 1.00x.  Cells taller than wide (1.5 and 2
# times the width: 4.6 and 4.1 crossings per collision instead of 5.3) gave 0.91x and 0.87x, the
# grid's top lowered to 20 d or 12 d (all above in the top layer) 0.85x and 0.80x (single runs of
# tools/edmd_throughput.py --collisions 300, one after another, against the automatic cells).
# With these changes the automatic cell size is still as good as any near it: cubic cells of
# 2.1, 2.6 (the automatic one), 3.0 and 3.2 d gave 0.67, 0.71, 0.71 and 0.71 M collisions/CPU-s
# (means of two rounds of 500 collisions per grain, 04:06 UTC, load 0.7-0.8).
# 2026-12-20 07:10-07:23 UTC, quiet: the per-event kernels predict, predict_after_crossing,
# crossing, collide_pair and collide_wall take the address of the loop's context (bind) instead
# of 4-9 arrays.  In-process alternating chunks against the loop before (medians of 40 ratios at
# 1 000 grains, of 16 at 20 000): with _arrays inlined at numba IR level 1.18x and 1.14x; as a
# plain call (the final code) 1.22x and 1.11x, and 1.02x against the inlined one,
# whose first compile took 59 s instead of 26 s (19-23 s before this change; a 200-grain run with
# an empty NUMBA_CACHE_DIR, 07:17 UTC).  Reaching cross_time and the heap's sifts through the
# context as well: 0.99x against the five kernels alone (dropped).


@njit(cache=True, error_model="numpy", inline="always")
def _scan_list(P, gs, gi, i, t, k, si, best, partner):
    """Earliest pair event of grain i (state ``si`` at t) with grain k and those after it in
    its cell's list.  The prediction kernels first gather the heads of the occupied cells in
    reach into a scratch list ``sc`` (the occupancy test a branch-free count, no branch per
    cell that the CPU cannot predict, most cells being empty in a dilute bed) and then scan
    those lists."""
    g = P[GRAV]
    while k >= 0:
        if k != i:
            tau = t - gs[k, T_STATE]
            rx = si[0] - (gs[k, 0] + gs[k, 3] * tau)
            ry = si[1] - (gs[k, 1] + gs[k, 4] * tau)
            rz = si[2] - (gs[k, 2] + (gs[k, 5] - 0.5 * g * tau) * tau)
            tk = pair_time(P, rx, ry, rz, si[3] - gs[k, 3], si[4] - gs[k, 4],
                           si[5] - (gs[k, 5] - g * tau), t)
            if tk < best:
                best, partner = tk, k
        k = gi[k, NXT]
    return best, partner


@njit(cache=True, error_model="numpy")
def _wrap(q, n, per):
    """Cell coordinate q on an axis of n cells: wrapped (periodic) or −1 when outside."""
    if per:
        return q % n
    return q if 0 <= q < n else -1


@njit(cache=True, error_model="numpy")
def _walls_in_reach(P, cz):
    """(base, lid): whether a grain in z-cell ``cz`` may touch the base / the lid before it
    leaves the cell.  Inside the cell z ≥ its lower face (the grid's lowest layer holds
    everything below), so no base contact while that face is above max z_b + d/2 (by a margin
    of 1e-6 d against round-off); likewise the lid below the upper face of a layer under the
    top one (the top layer holds everything above)."""
    d, zbmax = P[DIAM], _zb_bound(P)[0]
    margin = 1e-6 * d
    low = P[Z0] + cz * P[CWZ]
    base = cz == 0 or low <= zbmax + 0.5 * d + margin
    lid = P[HASLID] != 0.0 and (cz == int(P[NCZ]) - 1
                                or low + P[CWZ] >= P[HLID] - zbmax - 0.5 * d - margin)
    return base, lid


@njit(cache=True, error_model="numpy", inline="always")
def _schedule_best(cp, i, t, best, partner, walls, axis):
    """Finish grain i's prediction from its earliest pair / side event (``best``, ``partner``):
    with ``walls``, the base and the lid searched only up to its cell crossing (it is
    re-predicted there, so a later impact need not be found now); remember the earliest
    non-crossing event (columns BT, BP, BC) and schedule it or the earlier crossing.  ``axis``
    ≥ 0 (after a crossing): ``best``, ``partner`` may be the remembered event, whose partner's
    counter at prediction is kept, so it is found void when due if the partner collided since.
    The loop's arrays at context address ``cp`` (:func:`bind`); grain i's state at t in ``si``."""
    P, gs, gi, _, hkey, heap, ist, _, _, si, _ = _arrays(cp)
    tcross, face = cross_time(P, si, gs, gi, i, t, axis)
    if walls:
        reach_base, reach_lid = _walls_in_reach(P, gi[i, CX + 2])
        if axis < 0:  # a new flight: no frontier yet
            gs[i, BLO], gs[i, LLO] = t, t
        if reach_base:
            tb, gs[i, BLO] = base_time(P, si, t, min(best, tcross), ist, gs[i, BLO])
            if tb < best:
                best, partner = tb, BASE
        if reach_lid:
            tlid, gs[i, LLO] = lid_time(P, si, t, min(best, tcross), ist, gs[i, LLO])
            if tlid < best:
                best, partner = tlid, LID
    if axis < 0 or partner != gi[i, BP]:  # a new event; a kept one keeps the counter it had
        gi[i, BC] = gi[partner, CNT] if partner >= 0 else 0
    gs[i, BT] = best
    gi[i, BP] = partner
    gi[i, EF] = -1
    if tcross < best:
        best, gi[i, EF] = tcross, face
    elif best >= INF:
        best = t + 1.0
    schedule(hkey, heap, i, best)


@njit(cache=True, error_model="numpy")
def predict(cp, i, t):
    """Schedule grain i's earliest event after time t: pairs over the 27 cells around it, the
    walls, its cell crossing (the loop's arrays at context address ``cp``, :func:`bind`)."""
    P, gs, gi, head, _, _, _, _, _, si, sc = _arrays(cp)
    at_time(gs, i, t, P[GRAV], si)
    best, partner = INF, NONE
    cx, cy, cz = gi[i, CX], gi[i, CX + 1], gi[i, CX + 2]
    ncx, ncy, ncz = int(P[NCX]), int(P[NCY]), int(P[NCZ])
    per = P[GEOM] == 1.0
    xs = (_wrap(cx - 1, ncx, per), np.int64(cx), _wrap(cx + 1, ncx, per))
    ys = (_wrap(cy - 1, ncy, per), np.int64(cy), _wrap(cy + 1, ncy, per))
    zs = (_wrap(cz - 1, ncz, per), np.int64(cz), _wrap(cz + 1, ncz, per))
    n = 0
    for z in zs:
        if z < 0:
            continue
        for y in ys:
            if y < 0:
                continue
            c0 = ncx * (y + ncy * z)
            for x in xs:
                if x >= 0:
                    k = head[c0 + x]
                    sc[n] = k
                    n += k >= 0
    for m in range(n):
        best, partner = _scan_list(P, gs, gi, i, t, sc[m], si, best, partner)
    if not per:
        ts = side_time(P, si, t)
        if ts < best:
            best, partner = ts, SIDE
    _schedule_best(cp, i, t, best, partner, not per, -1)


@njit(cache=True, error_model="numpy")
def predict_after_crossing(cp, i, t, face):
    """Re-schedule grain i after it crossed ``face`` into its current cell (the loop's arrays at
    context address ``cp``, :func:`bind`): its trajectory is
    unchanged, so its remembered non-crossing event still holds, only the 9 cells that have
    just come into range (the slab beyond the new cell) are searched, and the base and lid
    again up to the next crossing unless the remembered event is one of them.  A remembered
    pair event whose partner has collided since is kept as it is: it bounds the search as well
    as a valid one (no grain whose flight is unchanged meets i before it; one that changed
    re-predicted itself, with i among its neighbours) and is found void when due, when i is
    re-predicted (lazy invalidation, as in :func:`advance`)."""
    P, gs, gi, head, _, _, _, _, _, si, sc = _arrays(cp)
    at_time(gs, i, t, P[GRAV], si)
    best, partner = gs[i, BT], gi[i, BP]
    per = P[GEOM] == 1.0
    ax = face // 2
    a1, a2 = (1 if ax == 0 else 0), (1 if ax == 2 else 2)  # the other two axes, in order
    n0, n1, n2 = int(P[NCX + ax]), int(P[NCX + a1]), int(P[NCX + a2])
    stride = (1, int(P[NCX]), int(P[NCX]) * int(P[NCY]))
    q = _wrap(gi[i, CX + ax] + (1 if face % 2 == 1 else -1), n0, per)
    if q >= 0:
        c0 = q * stride[ax]
        n = 0
        for d1 in range(-1, 2):
            u = _wrap(gi[i, CX + a1] + d1, n1, per)
            if u < 0:
                continue
            c1 = c0 + u * stride[a1]
            for d2 in range(-1, 2):
                w = _wrap(gi[i, CX + a2] + d2, n2, per)
                if w >= 0:
                    k = head[c1 + w * stride[a2]]
                    sc[n] = k
                    n += k >= 0
        for m in range(n):
            best, partner = _scan_list(P, gs, gi, i, t, sc[m], si, best, partner)
    walls = not per and gi[i, BP] != BASE and gi[i, BP] != LID
    _schedule_best(cp, i, t, best, partner, walls, ax)


# ----------------------------------------------------------------------------- collisions


@njit(cache=True, error_model="numpy")
def _log(log, ist, t, i, j, e, vn0, vn1, vz, z):
    k = ist[NLOG]
    if k < log.shape[0]:
        log[k, 0], log[k, 1], log[k, 2], log[k, 3] = t, i, j, e
        log[k, 4], log[k, 5], log[k, 6], log[k, 7] = vn0, vn1, vz, z
        ist[NLOG] = k + 1


@njit(cache=True, error_model="numpy")
def _restitution(P, gs, i, j, t, e, vn, ist):
    """The restitution of a collision of grains i, j (j < 0: a wall) at time t, approaching at
    normal speed |vn|: 1 when a grain collided less than t_c before (the TC model, counted in
    ``ist[NTC]``) or when |vn| < v_min (counted in ``ist[NSLOW]``), else ``e``."""
    tc = P[TC]
    if tc > 0.0 and (t - gs[i, T_LAST] < tc or (j >= 0 and t - gs[j, T_LAST] < tc)):
        ist[NTC] += 1
        return 1.0
    if abs(vn) < P[VMIN]:
        ist[NSLOW] += 1
        return 1.0
    return e


@njit(cache=True, error_model="numpy")
def collide_pair(cp, i, j, t):
    """Eq. 2.10 for grains i, j at time t (the loop's arrays at context address ``cp``)."""
    P, gs, _, _, _, _, ist, acc, log, _, _ = _arrays(cp)
    g = P[GRAV]
    move(gs, i, t, g)
    move(gs, j, t, g)
    L = P[BOX]
    rx, ry, rz = gs[i, 0] - gs[j, 0], gs[i, 1] - gs[j, 1], gs[i, 2] - gs[j, 2]
    if P[GEOM] == 1.0:
        rx -= L * math.floor(rx / L + 0.5)
        ry -= L * math.floor(ry / L + 0.5)
        rz -= L * math.floor(rz / L + 0.5)
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    nx, ny, nz = rx / r, ry / r, rz / r
    vn = (gs[i, 3] - gs[j, 3]) * nx + (gs[i, 4] - gs[j, 4]) * ny + (gs[i, 5] - gs[j, 5]) * nz
    e = _restitution(P, gs, i, j, t, P[E_PP], vn, ist)
    if vn < 0.0:
        dv = 0.5 * (1.0 + e) * vn
        gs[i, 3] -= dv * nx
        gs[i, 4] -= dv * ny
        gs[i, 5] -= dv * nz
        gs[j, 3] += dv * nx
        gs[j, 4] += dv * ny
        gs[j, 5] += dv * nz
        acc[VIRIAL] += -r * dv
        acc[DISSIPATED] += 0.25 * P[MASS] * (1.0 - e * e) * vn * vn
    gs[i, T_LAST] = t
    gs[j, T_LAST] = t
    ist[NPAIR] += 1
    if ist[NLOG] < log.shape[0]:
        vn1 = ((gs[i, 3] - gs[j, 3]) * nx + (gs[i, 4] - gs[j, 4]) * ny
               + (gs[i, 5] - gs[j, 5]) * nz)
        _log(log, ist, t, i, j, e, vn, vn1, gs[i, 5], gs[i, 2])


@njit(cache=True, error_model="numpy")
def collide_wall(cp, i, kind, t):
    """Eq. 2.9 for grain i on the base, side wall or lid at time t (wall velocity z_b' ẑ; the
    loop's arrays at context address ``cp``)."""
    P, gs, _, _, _, _, ist, acc, log, _, _ = _arrays(cp)
    g, m = P[GRAV], P[MASS]
    move(gs, i, t, g)
    if kind == SIDE:
        rho = math.hypot(gs[i, 0], gs[i, 1])
        nx, ny = gs[i, 0] / rho, gs[i, 1] / rho
        vn = gs[i, 3] * nx + gs[i, 4] * ny          # outward normal speed (> 0 approaching)
        e = _restitution(P, gs, i, -1, t, P[E_SIDE], vn, ist)
        k0 = gs[i, 3] ** 2 + gs[i, 4] ** 2
        if vn > 0.0:
            gs[i, 3] -= (1.0 + e) * vn * nx
            gs[i, 4] -= (1.0 + e) * vn * ny
        acc[SIDE_IN] += 0.5 * m * (gs[i, 3] ** 2 + gs[i, 4] ** 2 - k0)
        vn1 = gs[i, 3] * nx + gs[i, 4] * ny
        ist[NSIDE] += 1
        vn, vn1 = -vn, -vn1
    else:
        _, vb, _ab = base_motion(P, t)
        w = gs[i, 5]
        if kind == BASE:
            vn = w - vb                                # normal (+z) relative speed, < 0 approaching
            e = _restitution(P, gs, i, -1, t, P[E_BASE], vn, ist)
            if vn < 0.0:
                gs[i, 5] = vb - e * vn
            acc[BASE_IN] += 0.5 * m * (gs[i, 5] ** 2 - w * w)
            ist[NBASE] += 1
            vn1 = gs[i, 5] - vb
        else:
            vn = vb - w                                # normal (−z) relative speed
            e = _restitution(P, gs, i, -1, t, P[E_LID], vn, ist)
            if vn < 0.0:
                gs[i, 5] = vb + e * vn
            acc[LID_IN] += 0.5 * m * (gs[i, 5] ** 2 - w * w)
            ist[NLID] += 1
            vn1 = vb - gs[i, 5]
    gs[i, T_LAST] = t
    if ist[NLOG] < log.shape[0]:
        _log(log, ist, t, i, kind, e, vn, vn1, gs[i, 5], gs[i, 2])


@njit(cache=True, error_model="numpy")
def crossing(cp, i, face):
    """Move grain i into the cell across ``face`` (wrapping its coordinate in a periodic box; the
    loop's arrays at context address ``cp``).  Its stored state is not advanced: the flight is
    unchanged, and advancing it would only round it differently."""
    P, gs, gi, head, _, _, _, _, _, _, _ = _arrays(cp)
    c = cell_index(P, gi[i, CX], gi[i, CX + 1], gi[i, CX + 2])
    _unlink(head, gi, i, c)
    ax = face // 2
    q, n = gi[i, CX + ax] + (1 if face % 2 == 1 else -1), int(P[NCX + ax])
    if q < 0:
        q = n - 1
        gs[i, ax] += P[BOX]
    elif q >= n:
        q = 0
        gs[i, ax] -= P[BOX]
    stride = 1 if ax == 0 else (int(P[NCX]) if ax == 1 else int(P[NCX]) * int(P[NCY]))
    _link(head, gi, i, c + (q - gi[i, CX + ax]) * stride)
    gi[i, CX + ax] = q


@njit(cache=True, error_model="numpy")
def overlap_check(P, gs, i, t, acc, ist, si, sj):
    """Debug: overlap of grain i at t with every other grain and the walls (relative to d)."""
    g, d = P[GRAV], P[DIAM]
    at_time(gs, i, t, g, si)
    worst = 0.0
    L = P[BOX]
    for k in range(gs.shape[0]):
        if k == i:
            continue
        at_time(gs, k, t, g, sj)
        rx, ry, rz = si[0] - sj[0], si[1] - sj[1], si[2] - sj[2]
        if P[GEOM] == 1.0:
            rx -= L * math.floor(rx / L + 0.5)
            ry -= L * math.floor(ry / L + 0.5)
            rz -= L * math.floor(rz / L + 0.5)
        ov = 1.0 - math.sqrt(rx * rx + ry * ry + rz * rz) / d
        worst = max(worst, ov)
    if P[GEOM] == 0.0:
        zb, _, _ = base_motion(P, t)
        worst = max(worst, (zb + 0.5 * d - si[2]) / d)
        worst = max(worst, (math.hypot(si[0], si[1]) + 0.5 * d - P[RCELL]) / d)
        if P[HASLID] != 0.0:
            worst = max(worst, (si[2] + 0.5 * d - zb - P[HLID]) / d)
    if worst > acc[MAX_OVERLAP]:
        acc[MAX_OVERLAP] = worst
    if worst > 1e-9:
        ist[OVERLAPS] += 1


# ----------------------------------------------------------------------------- sampling


@njit(cache=True, error_model="numpy")
def take_sample(P, gs, t, bins, k):
    """Bin every grain at time t (base frame, :func:`granpetsc_dem.kernels.sample`); returns KE [J]."""
    n = gs.shape[0]
    tp = np.empty((n, 3))
    tv = np.empty((n, 3))
    s6 = np.empty(6)
    for i in range(n):
        at_time(gs, i, t, P[GRAV], s6)
        tp[i, 0], tp[i, 1], tp[i, 2] = s6[0], s6[1], s6[2]
        tv[i, 0], tv[i, 1], tv[i, 2] = s6[3], s6[4], s6[5]
    zb, vb, _ = base_motion(P, t)
    ph = phase_index(k, P[DTS], P[PERIOD], int(P[NPHASE]))
    height = P[HLID] if P[GEOM] == 0.0 else P[BOX]
    radius = P[RCELL] if P[GEOM] == 0.0 else 0.5 * P[BOX]
    return sample(tp, tv, n, P[MASS], zb, vb, radius, height, bins, ph)


@njit(cache=True, error_model="numpy")
def energy(P, gs, t):
    """Total energy Σ m|v|²/2 + m g z of the grains at time t [J]."""
    s6 = np.empty(6)
    e = 0.0
    m, g = P[MASS], P[GRAV]
    for i in range(gs.shape[0]):
        at_time(gs, i, t, g, s6)
        e += 0.5 * m * (s6[3] * s6[3] + s6[4] * s6[4] + s6[5] * s6[5]) + m * g * s6[2]
    return e


@njit(cache=True, error_model="numpy")
def kinetic_temperature(P, gs, t):
    """θ = ⟨|c − ⟨c⟩|²⟩/3 of all grains at time t [m²/s²]."""
    s6 = np.empty(6)
    n = gs.shape[0]
    sx = sy = sz = s2 = 0.0
    for i in range(n):
        at_time(gs, i, t, P[GRAV], s6)
        sx += s6[3]
        sy += s6[4]
        sz += s6[5]
        s2 += s6[3] * s6[3] + s6[4] * s6[4] + s6[5] * s6[5]
    return (s2 / n - (sx * sx + sy * sy + sz * sz) / (n * n)) / 3.0


# ----------------------------------------------------------------------------- the loop


@njit(cache=True, error_model="numpy")
def initialise(P, gs, gi, head, hkey, heap, ist, fst, acc, log, ctx, si, sc):
    """Cell lists and one calendar entry per grain at the current time (``ctx``, ``si``,
    ``sc``: the loop's context and scratch arrays, :func:`bind`)."""
    build_cells(P, gs, head, gi)
    hkey[:] = INF
    for i in range(gs.shape[0]):
        heap[0, i] = i
        heap[1, i] = i
    cp = bind(ctx, P, gs, gi, head, hkey, heap, ist, acc, log, si, sc)
    for i in range(gs.shape[0]):
        predict(cp, i, fst[T_NOW])


@njit(cache=True, error_model="numpy")
def _prefetch_next(gs, gi, hkey, heap):
    """Prefetch the records of the grain with the second earliest event (the root's earliest
    child), most often the next event's grain: its records then arrive while the current event
    is processed, instead of stalling the next one."""
    n = hkey.shape[0]
    if n < 5:
        return
    m, tm = 1, hkey[1]
    for c in range(2, 5):
        if hkey[c] < tm:
            m, tm = c, hkey[c]
    j = heap[0, m]
    _prefetch(gs, j, 0)
    _prefetch(gs, j, 8)
    _prefetch(gi, j, 0)


@njit(cache=True, error_model="numpy")
def advance(P, gs, gi, head, hkey, heap, ist, fst, acc, bins, ke, log, stop_collisions, t_end,
            sampling, ctx, si, sc):
    """Process events until ``stop_collisions`` collisions in total, time ``t_end``, a full KE
    buffer or log; returns the reason (:data:`DONE_COLLISIONS`, ...).

    With ``sampling``, the grains are binned at t_k = k·``P[DTS]`` (k from ``ist[SAMPLE_K]``) into
    ``bins`` and the kinetic energy into ``ke[ist[NSAMP]]``.  The whole state lives in the arrays,
    so stopping and calling again continues the same trajectory bit for bit.  ``ctx``, ``si``,
    ``sc``: the loop's context and scratch arrays (:func:`bind`).
    """
    cp = bind(ctx, P, gs, gi, head, hkey, heap, ist, acc, log, si, sc)
    sj = np.empty(6)
    dts = P[DTS]
    debug = P[DEBUG] != 0.0
    while True:
        if ist[NPAIR] + ist[NBASE] + ist[NSIDE] + ist[NLID] >= stop_collisions:
            return DONE_COLLISIONS
        te = hkey[0]
        if sampling:
            while ist[SAMPLE_K] * dts <= te and ist[SAMPLE_K] * dts <= t_end:
                if ist[NSAMP] >= ke.shape[0]:
                    return KE_FULL
                ts = ist[SAMPLE_K] * dts
                ke[ist[NSAMP]] = take_sample(P, gs, ts, bins, ist[SAMPLE_K])
                ist[NSAMP] += 1
                ist[SAMPLE_K] += 1
        if te > t_end:
            fst[T_NOW] = t_end
            return DONE_TIME
        if log.shape[0] > 0 and ist[NLOG] >= log.shape[0]:
            return LOG_FULL
        i = heap[0, 0]
        fst[T_NOW] = te
        _prefetch_next(gs, gi, hkey, heap)
        if gi[i, EF] >= 0:
            face = gi[i, EF]
            crossing(cp, i, face)
            ist[NCROSS] += 1
            ist[EVENTS] += 1
            if debug:
                overlap_check(P, gs, i, te, acc, ist, si, sj)
            predict_after_crossing(cp, i, te, face)
            continue
        j = gi[i, BP]
        if j >= 0:
            if gi[i, BC] != gi[j, CNT]:
                ist[REPREDICT] += 1
                predict(cp, i, te)
                continue
            collide_pair(cp, i, j, te)
            gi[i, CNT] += 1
            gi[j, CNT] += 1
            ist[EVENTS] += 1
            if debug:
                overlap_check(P, gs, i, te, acc, ist, si, sj)
                overlap_check(P, gs, j, te, acc, ist, si, sj)
            predict(cp, i, te)
            predict(cp, j, te)
            continue
        if j != NONE:
            collide_wall(cp, i, j, te)
            gi[i, CNT] += 1
        ist[EVENTS] += 1
        if debug:
            overlap_check(P, gs, i, te, acc, ist, si, sj)
        predict(cp, i, te)


# ----------------------------------------------------------------------------- insertion


@njit(cache=True, error_model="numpy")
def _overlaps(P, gs, head, gi, x, y, z, c):
    """True if the point (x, y, z) is closer than d to a grain of cell c."""
    d2 = P[DIAM] * P[DIAM]
    L = P[BOX]
    k = head[c]
    while k >= 0:
        rx, ry, rz = x - gs[k, 0], y - gs[k, 1], z - gs[k, 2]
        if P[GEOM] == 1.0:
            rx -= L * math.floor(rx / L + 0.5)
            ry -= L * math.floor(ry / L + 0.5)
            rz -= L * math.floor(rz / L + 0.5)
        if rx * rx + ry * ry + rz * rz < d2:
            return True
        k = gi[k, NXT]
    return False


@njit(cache=True, error_model="numpy")
def insert(P, cand, gs, nplaced, head, gi):
    """Random sequential insertion: accept candidate points (rows of ``cand``, in order) that
    overlap no grain placed so far; returns the new count.  ``gs`` rows [0, nplaced) are placed;
    the cell lists hold them."""
    ncx, ncy, ncz = int(P[NCX]), int(P[NCY]), int(P[NCZ])
    per = P[GEOM] == 1.0
    for q in range(cand.shape[0]):
        if nplaced >= gs.shape[0]:
            break
        x, y, z = cand[q, 0], cand[q, 1], cand[q, 2]
        cx, cy, cz = cell_of(P, x, y, z)
        ok = True
        for dz in range(-1, 2):
            for dy in range(-1, 2):
                for dx in range(-1, 2):
                    xx, yy = _wrap(cx + dx, ncx, per), _wrap(cy + dy, ncy, per)
                    zz = _wrap(cz + dz, ncz, per)
                    if ok and xx >= 0 and yy >= 0 and zz >= 0:
                        ok = not _overlaps(P, gs, head, gi, x, y, z, xx + ncx * (yy + ncy * zz))
        if ok:
            gs[nplaced, 0], gs[nplaced, 1], gs[nplaced, 2] = x, y, z
            cell_insert(P, head, gi, nplaced, cx, cy, cz)
            nplaced += 1
    return nplaced
