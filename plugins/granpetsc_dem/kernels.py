"""Compiled inner loops of the soft-sphere DEM (numba, ``@njit(cache=True)``).

One step of the scheme, from (x_k, v_k, a_k) to step k+1:

1. ``drift``: v_h = v_k + a_k dt/2, x_{k+1} = x_k + v_h dt and the predicted velocity
   v_p = v_h + a_k dt/2 (= v_k + a_k dt, second order) that enters the damping term of the force;
2. (ghost exchange / neighbour-list rebuild when a grain moved more than half the skin);
3. ``forces``: a_{k+1} from x_{k+1}, v_p (pairs, side wall, base, lid, gravity);
4. ``kick``: v_{k+1} = v_h + a_{k+1} dt/2, then sampling.

With γ = 0 this is velocity Verlet (symplectic).  Using v_p rather than v_h in the damping term
keeps the scheme second order for the velocity-dependent Kuwabara–Kono force (Eq. 5.1).

Determinism: the force on a grain is summed over its neighbours in increasing global id, then side
wall, base, lid and gravity, in that order, without fast-math; a pair that is not in contact adds
nothing.  Trajectories are therefore independent of when the neighbour list was built, of the rank
count and of a restart (bit for bit).

Parameter vector ``P`` (float64), see :data:`PARAM_NAMES`.
"""

import math

import numpy as np
from numba import njit

PARAM_NAMES = (
    "dt", "radius", "diameter", "mass", "gravity", "cell_radius", "lid_height",
    "k_gg", "gamma_gg", "k_gw", "gamma_gw", "k_gb", "gamma_gb", "k_gl", "gamma_gl",
    "skin", "tension", "lid", "side", "base",
)
IDX = {name: i for i, name in enumerate(PARAM_NAMES)}
NSAMP = 6  # per-bin sums: count, v_r, v_theta, v_z (base frame), |v|^2 (base frame), v_z^2


@njit(cache=True)
def _normal_force(k, gamma, delta, ddot, tension):
    """F = k δ^{3/2} + γ δ^{1/2} dδ/dt (δ > 0); no tension when ``tension`` is 0."""
    sd = math.sqrt(delta)
    f = k * delta * sd + gamma * sd * ddot
    if tension == 0.0 and f < 0.0:
        f = 0.0
    return f


@njit(cache=True)
def drift(pos, vel, acc, vpred, xref, nown, dt, half_skin):
    """Half kick, drift and predicted velocity of the owned grains; True if one moved > skin/2."""
    h = 0.5 * dt
    moved = False
    lim = half_skin * half_skin
    for i in range(nown):
        d2 = 0.0
        for c in range(3):
            vh = vel[i, c] + h * acc[i, c]
            vel[i, c] = vh
            pos[i, c] = pos[i, c] + dt * vh
            vpred[i, c] = vh + h * acc[i, c]
            dx = pos[i, c] - xref[i, c]
            d2 += dx * dx
        if d2 > lim:
            moved = True
    return moved


@njit(cache=True)
def forces(pos, vpred, acc, nown, nbr_start, nbr_idx, P, zb, vb):
    """Accelerations a_{k+1} of the owned grains; returns the powers [W] at t_{k+1}.

    ``(F_b v_b, F_l v_b, F_b v_z)``: the work rate of the base and of the lid on the grains (base
    work, which includes what the contact itself dissipates) and the rate at which the base contacts
    change the grains' energy, Σ F_b v_z (the heat flux into the bed: base work minus the
    γ δ^{1/2} (dδ/dt)² dissipated in the contact, up to the elastic energy stored in it).
    ``zb``, ``vb``: base position and velocity at t_{k+1}.
    """
    rad = P[1]
    diam = P[2]
    mass = P[3]
    g = P[4]
    rcell = P[5]
    hlid = P[6]
    kgg, ggg, kgw, ggw, kgb, ggb, kgl, ggl = P[7], P[8], P[9], P[10], P[11], P[12], P[13], P[14]
    tension = P[16]
    use_lid, use_side, use_base = P[17], P[18], P[19]
    inv_m = 1.0 / mass
    pbase = 0.0
    plid = 0.0
    pgrain = 0.0
    d2max = diam * diam
    for i in range(nown):
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        fx = 0.0
        fy = 0.0
        fz = 0.0
        for q in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_idx[q]
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            dz = zi - pos[j, 2]
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= d2max:
                continue
            r = math.sqrt(r2)
            nx, ny, nz = dx / r, dy / r, dz / r
            delta = diam - r
            ddot = -((vpred[i, 0] - vpred[j, 0]) * nx + (vpred[i, 1] - vpred[j, 1]) * ny
                     + (vpred[i, 2] - vpred[j, 2]) * nz)
            f = _normal_force(kgg, ggg, delta, ddot, tension)
            fx += f * nx
            fy += f * ny
            fz += f * nz
        if use_side != 0.0:
            rr = math.sqrt(xi * xi + yi * yi)
            delta = rr + rad - rcell
            if delta > 0.0 and rr > 0.0:
                ex, ey = xi / rr, yi / rr
                ddot = vpred[i, 0] * ex + vpred[i, 1] * ey
                f = _normal_force(kgw, ggw, delta, ddot, tension)
                fx -= f * ex
                fy -= f * ey
        if use_base != 0.0:
            delta = zb + rad - zi
            if delta > 0.0:
                ddot = vb - vpred[i, 2]
                f = _normal_force(kgb, ggb, delta, ddot, tension)
                fz += f
                pbase += f * vb
                pgrain += f * vpred[i, 2]
        if use_lid != 0.0:
            delta = zi + rad - (zb + hlid)
            if delta > 0.0:
                ddot = vpred[i, 2] - vb
                f = _normal_force(kgl, ggl, delta, ddot, tension)
                fz -= f
                plid -= f * vb
        acc[i, 0] = fx * inv_m
        acc[i, 1] = fy * inv_m
        acc[i, 2] = fz * inv_m - g
    return pbase, plid, pgrain


@njit(cache=True)
def kick(vel, acc, nown, dt):
    """v_{k+1} = v_h + a_{k+1} dt/2."""
    h = 0.5 * dt
    for i in range(nown):
        for c in range(3):
            vel[i, c] += h * acc[i, c]


@njit(cache=True)
def _add(bins, p, iz, ir, vr, vt, wz, v2):
    bins[p, iz, ir, 0] += 1.0
    bins[p, iz, ir, 1] += vr
    bins[p, iz, ir, 2] += vt
    bins[p, iz, ir, 3] += wz
    bins[p, iz, ir, 4] += v2
    bins[p, iz, ir, 5] += wz * wz


@njit(cache=True)
def sample(pos, vel, nown, mass, zb, vb, cell_radius, height, bins, phase):
    """Add the owned grains to the r–z bin sums (base frame) of ``phase`` and of the total row.

    ``bins``: (nphase + 1, nz, nr, NSAMP); the last phase index is every sample.  Returns the
    kinetic energy (lab frame) of the owned grains.
    """
    nz = bins.shape[1]
    nr = bins.shape[2]
    last = bins.shape[0] - 1
    ke = 0.0
    for i in range(nown):
        vx, vy, vz = vel[i, 0], vel[i, 1], vel[i, 2]
        ke += 0.5 * mass * (vx * vx + vy * vy + vz * vz)
        x, y = pos[i, 0], pos[i, 1]
        zr = pos[i, 2] - zb
        r = math.sqrt(x * x + y * y)
        # written so that NaN fails: no bin index is ever computed from a non-finite position
        if not (zr >= 0.0 and zr < height and r < 2.0 * cell_radius):
            continue
        ir = min(int(r / cell_radius * nr), nr - 1)
        iz = min(int(zr / height * nz), nz - 1)
        if r > 0.0:
            vr = (vx * x + vy * y) / r
            vt = (vy * x - vx * y) / r
        else:
            vr = 0.0
            vt = 0.0
        wz = vz - vb
        v2 = vx * vx + vy * vy + wz * wz
        if phase >= 0:
            _add(bins, phase, iz, ir, vr, vt, wz, v2)
        _add(bins, last, iz, ir, vr, vt, wz, v2)
    return ke


@njit(cache=True)
def sample_velocities(pos, vel, nown, zb, vb, k, dt, period, nphase, vd_box, vd_win, vd_lo,
                      vd_width, vd_frame, vd_hist, vd_mom):
    """Add the owned grains' (v_r, v_θ, v_z) to the velocity histograms of their regions.

    ``vd_box`` (nreg, 4): r0, r1, z0, z1 [m] (z from the base, r0 <= r < r1, z0 <= z < z1);
    ``vd_win`` (nwin, 2): phase windows [lo, hi) as fractions of ``period``; ``vd_lo``,
    ``vd_width`` [m/s]: the first bin edge and the bin width; ``vd_frame`` 1.0 subtracts the
    base velocity from v_z (base frame), 0.0 keeps the lab frame.  Slots (axis 1): the
    ``nphase`` output phases (:func:`phase_index`), then the windows, then every sample.
    ``vd_hist`` (nreg, nslot, 3, nbins + 2): counts, bin 0 below and bin nbins + 1 above the
    range; ``vd_mom`` (nreg, nslot, 3, 4): Σv, Σv², Σv³, Σv⁴.
    """
    nreg = vd_box.shape[0]
    if nreg == 0:
        return
    nslot = vd_hist.shape[1]
    nbins = vd_hist.shape[3] - 2
    slots = np.empty(nslot, dtype=np.int64)
    ns = 0
    p = phase_index(k, dt, period, nphase)
    if p >= 0:
        slots[ns] = p
        ns += 1
    if period > 0.0:
        t = k * dt
        frac = t / period - math.floor(t / period)
        for w in range(vd_win.shape[0]):
            if frac >= vd_win[w, 0] and frac < vd_win[w, 1]:
                slots[ns] = nphase + w
                ns += 1
    slots[ns] = nslot - 1
    ns += 1
    comp = np.empty(3)
    for i in range(nown):
        x, y = pos[i, 0], pos[i, 1]
        zr = pos[i, 2] - zb
        r = math.sqrt(x * x + y * y)
        if r > 0.0:
            comp[0] = (vel[i, 0] * x + vel[i, 1] * y) / r
            comp[1] = (vel[i, 1] * x - vel[i, 0] * y) / r
        else:
            comp[0] = 0.0
            comp[1] = 0.0
        comp[2] = vel[i, 2] - vd_frame * vb
        for g in range(nreg):
            if not (r >= vd_box[g, 0] and r < vd_box[g, 1] and zr >= vd_box[g, 2]
                    and zr < vd_box[g, 3]):
                continue
            for c in range(3):
                v = comp[c]
                f = (v - vd_lo) / vd_width
                if f >= 0.0 and f < nbins:
                    b = int(f) + 1
                elif f < 0.0:
                    b = 0
                else:
                    b = nbins + 1
                v2 = v * v
                for q in range(ns):
                    s = slots[q]
                    vd_hist[g, s, c, b] += 1.0
                    vd_mom[g, s, c, 0] += v
                    vd_mom[g, s, c, 1] += v2
                    vd_mom[g, s, c, 2] += v2 * v
                    vd_mom[g, s, c, 3] += v2 * v2


@njit(cache=True)
def build_neighbours(pos, gid, nown, ntot, cutoff):
    """Verlet list (CSR) of the owned grains over all ``ntot`` local grains (owned + ghosts).

    Cell list of the bounding box with cells >= ``cutoff``; each grain's list is sorted by
    global id.  Returns (start[nown + 1], idx).
    """
    start = np.zeros(nown + 1, dtype=np.int64)
    if ntot == 0:
        return start, np.zeros(0, dtype=np.int64)
    lo = np.empty(3)
    hi = np.empty(3)
    for c in range(3):
        lo[c] = pos[0, c]
        hi[c] = pos[0, c]
    for i in range(1, ntot):
        for c in range(3):
            v = pos[i, c]
            if v < lo[c]:
                lo[c] = v
            if v > hi[c]:
                hi[c] = v
    cs = cutoff
    limit = 4 * ntot + 64
    while True:
        nc = np.empty(3, dtype=np.int64)
        total = 1
        for c in range(3):
            span = (hi[c] - lo[c]) / cs
            # a blown-up state (NaN, inf, km-sized box) never makes an overflowing cell count:
            # too many cells grow cs; a non-finite box is one cell
            if span >= 1.0 and span <= limit:
                nc[c] = int(span)
            elif span > limit and span < math.inf:
                nc[c] = limit + 1
            else:
                nc[c] = 1
            total *= nc[c]
            if total > limit:
                break
        if total <= limit:
            break
        cs *= 1.5
    width = np.empty(3)
    for c in range(3):
        width[c] = (hi[c] - lo[c]) / nc[c] if hi[c] > lo[c] and hi[c] - lo[c] < math.inf else 1.0
    cell = np.empty(ntot, dtype=np.int64)
    count = np.zeros(total + 1, dtype=np.int64)
    for i in range(ntot):
        key = 0
        for c in range(3):
            f = (pos[i, c] - lo[c]) / width[c]
            if f >= 0.0 and f < nc[c]:  # NaN fails: cell 0
                ic = int(f)
            elif f >= nc[c]:
                ic = nc[c] - 1
            else:
                ic = 0
            key = key * nc[c] + ic
        cell[i] = key
        count[key + 1] += 1
    for k in range(total):
        count[k + 1] += count[k]
    order = np.empty(ntot, dtype=np.int64)
    fill = count[:-1].copy()
    for i in range(ntot):
        order[fill[cell[i]]] = i
        fill[cell[i]] += 1
    cut2 = cutoff * cutoff
    cap = 16 * nown + 16
    idx = np.empty(cap, dtype=np.int64)
    n = 0
    for i in range(nown):
        key = cell[i]
        iz0 = key % nc[2]
        iy0 = (key // nc[2]) % nc[1]
        ix0 = key // (nc[2] * nc[1])
        s = n
        for ix in range(max(ix0 - 1, 0), min(ix0 + 2, nc[0])):
            for iy in range(max(iy0 - 1, 0), min(iy0 + 2, nc[1])):
                for iz in range(max(iz0 - 1, 0), min(iz0 + 2, nc[2])):
                    k = (ix * nc[1] + iy) * nc[2] + iz
                    for q in range(count[k], count[k + 1]):
                        j = order[q]
                        if j == i:
                            continue
                        dx = pos[i, 0] - pos[j, 0]
                        dy = pos[i, 1] - pos[j, 1]
                        dz = pos[i, 2] - pos[j, 2]
                        if dx * dx + dy * dy + dz * dz < cut2:
                            if n == cap:
                                cap *= 2
                                grown = np.empty(cap, dtype=np.int64)
                                grown[:n] = idx[:n]
                                idx = grown
                            # insertion by global id keeps the list sorted
                            p = n
                            while p > s and gid[idx[p - 1]] > gid[j]:
                                idx[p] = idx[p - 1]
                                p -= 1
                            idx[p] = j
                            n += 1
        start[i + 1] = n
    return start, idx[:n].copy()


@njit(cache=True)
def set_reference(pos, xref, ntot):
    for i in range(ntot):
        for c in range(3):
            xref[i, c] = pos[i, c]


@njit(cache=True)
def run_serial(pos, vel, acc, vpred, xref, gid, n, nbr_start, nbr_idx, P, zb, vb, k0, nsteps,
               sample_every, sampling, period, bins, ke, ke_k0, work, vd):
    """Advance ``nsteps`` steps from global step ``k0`` (all grains owned, no ghosts).

    ``zb``/``vb`` hold the base motion at t_{k0} ... t_{k0+nsteps}.  When ``sampling`` is true, every
    step k with k % sample_every == 0 adds to ``bins`` (phase from k dt mod ``period``; no phases
    when period <= 0) and stores the kinetic energy in ke[(k - ke_k0) // sample_every]; ``work``
    accumulates [base work, lid work, energy the base contacts gave the grains] in J; ``vd`` the
    arguments (vd_box, vd_win, vd_lo, vd_width, vd_frame, vd_hist, vd_mom) of
    :func:`sample_velocities`.  Returns (nbr_start, nbr_idx, rebuilds).
    """
    dt = P[0]
    half_skin = 0.5 * P[15]
    cutoff = P[2] + P[15]
    nphase = bins.shape[0] - 1
    rebuilds = 0
    for s in range(nsteps):
        k = k0 + s + 1
        if drift(pos, vel, acc, vpred, xref, n, dt, half_skin):
            nbr_start, nbr_idx = build_neighbours(pos, gid, n, n, cutoff)
            set_reference(pos, xref, n)
            rebuilds += 1
        pb, pl, pg = forces(pos, vpred, acc, n, nbr_start, nbr_idx, P, zb[s + 1], vb[s + 1])
        kick(vel, acc, n, dt)
        if sampling:
            work[0] += pb * dt
            work[1] += pl * dt
            work[2] += pg * dt
            if k % sample_every == 0:
                ph = phase_index(k, dt, period, nphase)
                e = sample(pos, vel, n, P[3], zb[s + 1], vb[s + 1], P[5], P[6], bins, ph)
                sample_velocities(pos, vel, n, zb[s + 1], vb[s + 1], k, dt, period, nphase, *vd)
                q = (k - ke_k0) // sample_every
                if q >= 0 and q < ke.shape[0]:
                    ke[q] += e
    return nbr_start, nbr_idx, rebuilds


@njit(cache=True)
def phase_index(k, dt, period, nphase):
    """Output phase of step k (−1 without a period)."""
    if period <= 0.0 or nphase <= 0:
        return -1
    t = k * dt
    frac = t / period - math.floor(t / period)
    p = int(frac * nphase)
    if p >= nphase:
        p = nphase - 1
    return p


@njit(cache=True)
def finish_step(pos, vel, acc, vpred, nown, nbr_start, nbr_idx, P, zb, vb, k, sample_every,
                sampling, period, bins, ke, ke_k0, work, vd):
    """Steps 3–4 of one step (parallel path): forces, kick and sampling at global step k."""
    dt = P[0]
    pb, pl, pg = forces(pos, vpred, acc, nown, nbr_start, nbr_idx, P, zb, vb)
    kick(vel, acc, nown, dt)
    if sampling:
        work[0] += pb * dt
        work[1] += pl * dt
        work[2] += pg * dt
        if k % sample_every == 0:
            ph = phase_index(k, dt, period, bins.shape[0] - 1)
            e = sample(pos, vel, nown, P[3], zb, vb, P[5], P[6], bins, ph)
            sample_velocities(pos, vel, nown, zb, vb, k, dt, period, bins.shape[0] - 1, *vd)
            q = (k - ke_k0) // sample_every
            if q >= 0 and q < ke.shape[0]:
                ke[q] += e


@njit(cache=True)
def pack(pos, vpred, send_idx, buf):
    for q in range(send_idx.shape[0]):
        i = send_idx[q]
        for c in range(3):
            buf[q, c] = pos[i, c]
            buf[q, 3 + c] = vpred[i, c]


@njit(cache=True)
def unpack(pos, vpred, first, buf):
    for q in range(buf.shape[0]):
        for c in range(3):
            pos[first + q, c] = buf[q, c]
            vpred[first + q, c] = buf[q, 3 + c]
