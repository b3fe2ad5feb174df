"""Compiled per-grain loops (numba) for the two places where a loop over grains runs every few steps: the coupling
callback (Eq. S1 drag, force binning, diagnostics) and the profile binning (sums behind Eqs. S3-S7); and the Eq. S2
wind march, which runs at every wind update of the coupling loop.

Why compiled: at 1,000 grains the numpy versions are ~40 array passes of ~1-3 us each, fixed overhead that the
engine's steps between two calls (~1.3 ms for 10 steps) do not amortise. One pass over the grains does the same
arithmetic in a few us. The numpy versions of the same physics are :func:`aeolian.drag.drag_force` (Eq. S1, on
:func:`aeolian.paper.drag_coefficient_times_speed`), :func:`aeolian.paper.mixing_length_slope` (Eq. S2) and
:meth:`aeolian.profiles.ProfileAccumulator.add_frame` (non-uniform grids); the tests check the kernels against them.
Compiled once per machine (``cache=True``: next to this file, or under NUMBA_CACHE_DIR).

Natural units (d = rho_p = g~ = 1), as everywhere in the package.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True, fastmath=False)  # no fastmath: results must match numpy's to rounding


@numba.njit(cache=True, inline="always")
def uniform_bin(z: float, z0: float, dz: float, edges: np.ndarray) -> int:
    """Bin of height z on the uniform grid `edges` (z0 = edges[0], width dz): -1 below or NaN, nb above.

    Same rule as ProfileAccumulator._bin: truncate (z - z0)/dz, then correct against the edges themselves, so a
    height on an edge lands in the bin above it exactly as searchsorted would put it. (Written without math.floor
    and isinf: that form compiled ~10x slower, 18 ns a grain.)"""
    nb = edges.size - 1
    u = (z - z0) / dz
    if not (u >= 0.0 and u < nb):  # NaN fails both
        return nb if u >= nb else -1
    k = int(u)
    if z < edges[k]:
        k -= 1
    elif z >= edges[k + 1]:
        k += 1
    return k


@_jit
def bin_moments(z, w, w_is_radius: bool, vx, vy, vz, z0: float, dz: float, edges, out) -> int:
    """Add to `out` (9, nb) the per-bin sums n, V, V v_x, V v_y, V v_z, V v_x^2, V v_y^2, V v_z^2, V v_x v_z of the
    grains (Eq. S3 numerators, Eq. S4 volume) on a uniform grid; returns how many centres fell outside it.
    `w`: the grains' radii (w_is_radius: V = 4/3 pi r^3) or volumes, one per grain or one for all.

    Summed straight into `out`: after the engine's steps the caches are cold, and a scratch buffer of every bin
    (zeroed, then added) cost more memory traffic than the binning itself (50 against 8 us at 1,000 grains).
    The sums equal numpy's bincount to rounding (summation order)."""
    nb = edges.size - 1
    outside = 0
    one = w.size == 1
    for i in range(z.size):
        k = uniform_bin(z[i], z0, dz, edges)
        if k < 0 or k >= nb:
            outside += 1
            continue
        vol = w[0] if one else w[i]
        if w_is_radius:
            vol = (4.0 / 3.0 * math.pi) * (vol * vol * vol)
        wx, wy, wz = vol * vx[i], vol * vy[i], vol * vz[i]
        out[0, k] += 1.0
        out[1, k] += vol
        out[2, k] += wx
        out[3, k] += wy
        out[4, k] += wz
        out[5, k] += wx * vx[i]
        out[6, k] += wy * vy[i]
        out[7, k] += wz * vz[i]
        out[8, k] += wx * vz[i]
    return outside


@numba.njit(cache=True, inline="always")
def wind_cell(z: float, dz: float, ncell: int) -> tuple:
    """Wind-grid cell of height z (cells of width dz from 0, heights clipped to the grid) and the fraction of the
    cell below z, in [0, 1]: the rule of Coupler._cells, per grain."""
    q = min(max(z / dz, 0.0), float(ncell))
    k = min(int(q), ncell - 1)
    return k, q - k


#: layout of the `params` array of :func:`couple` (one array instead of ten scalars: each argument of a compiled
#: call costs its type check, which on the caches the engine's steps have just evicted is not negligible)
COUPLE_PARAMS = ("dz", "s", "nu", "re_c", "cd_inf", "m", "v_moving2", "v_limit2", "z_top", "z_zero")
#: layout of the `sums` array of :func:`couple`: the time-series sums over the calls since the last series row
COUPLE_SUMS = ("calls", "Q", "moving", "glued_fx", "drag_fx", "zmax", "top_hits")


@numba.njit(cache=True, inline="always")
def drag_and_slope(urx: float, ury: float, urz: float, d: float, pref: float, re_c: float, nu: float, cd_inf: float,
                   sq_inf: float, m: float) -> tuple:
    """Eq. S1 drag coefficient g = pi/(8 s) d^2 C_d |u_r| (F = g u_r) and the slope dF_x/du_x of the streamwise drag
    on the wind speed, g + g'(|u_r|) u_rx^2/|u_r|, with C_d |u_r| = ((Re_c nu/d)^(1/m) + (C_d_inf |u_r|)^(1/m))^m
    (finite at u_r = 0: the viscous limit)."""
    q = math.sqrt(urx * urx + ury * ury + urz * urz)
    a = re_c * nu / d
    if m == 2.0:  # the default law: square roots and a square, ~3x cheaper than float powers (every call)
        c = math.sqrt(a) + sq_inf * math.sqrt(q)
        g = pref * d * d * c * c
        gq = pref * d * d * c * sq_inf / math.sqrt(q) if q > 0.0 else 0.0  # dg/d|u_r|
    else:
        c = a ** (1.0 / m) + (cd_inf * q) ** (1.0 / m)
        g = pref * d * d * c ** m
        gq = pref * d * d * c ** (m - 1.0) * cd_inf ** (1.0 / m) * q ** (1.0 / m - 1.0) if q > 0.0 else 0.0
    return g, g + (gq * urx * urx / q if q > 0.0 else 0.0)


@_jit
def couple(x, v, radius, types, f, u, du, params, forces, edge, sums) -> tuple:
    """The coupling callback's work on the local grains, in one pass.

    For each grain: the blow-up guards (positions and velocities finite, the largest |v|^2); a grain that is not
    finite is skipped (no index is computed from a NaN). If any grain is not finite or faster than
    sqrt(v_limit2), `forces` is zeroed and the call returns (finite, max |v|^2) at once: the run stops there.
    For each mobile grain (type 1): u_x at its centre, linear on the wind grid (u on the edges k dz, du = diff(u),
    cells from wind_cell), except that the wind is 0 at and below z_zero (the wall of the wind) and, in the cell
    of the wall, linear from 0 at z_zero to the cell's upper edge; the Eq. S1 drag F = g u_r (drag_and_slope).
    Glued grains (type 2) take no drag.
    Added to `edge` (3, edges), the fluid's side of the drag, per edge: [0] the streamwise drag each edge's wind
    gives, sum of w F_x with w the grain's interpolation weight of that edge (1 on the upper edge in the wall's
    cell); [1] the diagonal and [2] the upper off-diagonal (edge k with k + 1) of dF/du, sums of w_k w_j dF_x/du_x:
    the drag's linear response that the implicit wind step takes. Grains at or below the wall add nothing there.
    Added to `sums` (layout COUPLE_SUMS): one call, sum V v_x of the mobile grains [Eq. S5 numerator], the mobile
    grains with |v|^2 > v_moving2, the streamwise force on the glued grains from `f`, the total drag F_x, the
    highest mobile centre (0 if none) and the mobile grains whose centre lies above z_top (at the reflective top)."""
    dz, s, nu, re_c, cd_inf, m = params[0], params[1], params[2], params[3], params[4], params[5]
    v_moving2, v_limit2, z_top, z_zero = params[6], params[7], params[8], params[9]
    ncell = u.size - 1
    pref = math.pi / (8.0 * s)
    sq_inf = math.sqrt(cd_inf)
    finite = True
    v2max = 0.0
    for i in range(x.shape[0]):  # the guards first: a blown-up state adds nothing to the fluid or the series
        vx, vy, vz = v[i, 0], v[i, 1], v[i, 2]
        if not (math.isfinite(x[i, 0]) and math.isfinite(x[i, 1]) and math.isfinite(x[i, 2]) and math.isfinite(vx)
                and math.isfinite(vy) and math.isfinite(vz)):
            finite = False
            continue
        v2max = max(v2max, vx * vx + vy * vy + vz * vz)
    if not finite or v2max > v_limit2:
        forces[:] = 0.0
        return finite, v2max
    qsum = 0.0
    moving = 0
    glued_fx = 0.0
    drag_fx = 0.0
    zmax = -math.inf
    nmobile = 0
    top_hits = 0
    for i in range(x.shape[0]):
        vx, vy, vz, z = v[i, 0], v[i, 1], v[i, 2], x[i, 2]
        if types[i] != 1:
            forces[i, 0] = forces[i, 1] = forces[i, 2] = 0.0
            if types[i] == 2:
                glued_fx += f[i, 0]
            continue
        k, frac = wind_cell(z, dz, ncell)
        wall_cell = False
        if z <= z_zero:
            ux = 0.0
        elif k * dz <= z_zero:  # the cell of the wall: from 0 at z_zero to u at its upper edge
            frac = (z - z_zero) / ((k + 1) * dz - z_zero)
            ux = u[k + 1] * frac
            wall_cell = True
        else:
            ux = u[k] + frac * du[k]
        urx, ury, urz = ux - vx, -vy, -vz
        g, slope = drag_and_slope(urx, ury, urz, 2.0 * radius[i], pref, re_c, nu, cd_inf, sq_inf, m)  # Eq. S1
        fx = g * urx
        forces[i, 0] = fx
        forces[i, 1] = g * ury
        forces[i, 2] = g * urz
        if wall_cell:
            edge[0, k + 1] += fx
            edge[1, k + 1] += frac * slope
        elif z > z_zero:
            wl = 1.0 - frac
            edge[0, k] += wl * fx
            edge[0, k + 1] += frac * fx
            edge[1, k] += wl * wl * slope
            edge[1, k + 1] += frac * frac * slope
            edge[2, k] += wl * frac * slope
        drag_fx += fx
        r = radius[i]
        qsum += r * r * r * vx
        if vx * vx + vy * vy + vz * vz > v_moving2:
            moving += 1
        zmax = max(zmax, z)
        if z > z_top:
            top_hits += 1
        nmobile += 1
    sums[0] += 1.0
    sums[1] += qsum * (4.0 / 3.0 * math.pi)
    sums[2] += moving
    sums[3] += glued_fx
    sums[4] += drag_fx
    sums[5] += zmax if nmobile else 0.0
    sums[6] += top_hits
    return True, v2max


@_jit
def top_dense_cell(z, radius, dz: float, ncell: int, min_volume: float) -> int:
    """Highest wind-grid cell (from wind_cell) holding a grain volume sum V_p = 4/3 pi r^3 of at least `min_volume`
    (phi >= min_volume / (A dz), Eq. S4); -1 if none."""
    vol = np.zeros(ncell)
    for i in range(z.size):
        r = radius[i]
        vol[wind_cell(z[i], dz, ncell)[0]] += (4.0 / 3.0 * math.pi) * (r * r * r)
    for k in range(ncell - 1, -1, -1):
        if vol[k] >= min_volume:
            return k
    return -1


@_jit
def cell_volumes(z, radius, dz: float, ncell: int) -> np.ndarray:
    """The grain volume sum V_p = 4/3 pi r^3 per wind-grid cell (from wind_cell), the per-rank part of
    top_dense_cell's sums: under MPI each rank bins its own grains and the sums are added across ranks."""
    vol = np.zeros(ncell)
    for i in range(z.size):
        r = radius[i]
        vol[wind_cell(z[i], dz, ncell)[0]] += (4.0 / 3.0 * math.pi) * (r * r * r)
    return vol


@numba.njit(cache=True, inline="always")
def _dq_dz(q: float, u: float, c: float, hk: float) -> float:
    """dq/dz of Eq. S2 in q = sqrt(l_m): (kappa/2) a (1 - e^-x)/x, a = sqrt(|u| / (R_c nu)), x = a q
    [(1 - e^-x)/x -> 1 as x -> 0]. c = 1/(R_c nu), hk = kappa/2."""
    a = math.sqrt(abs(u) * c)
    x = a * q
    return hk * a * (-math.expm1(-x) / x if x > 1e-12 else 1.0)


@numba.njit(cache=True, inline="always")
def _eq_s2_rhs(u: float, q: float, t: float, nu: float, nu2: float, c: float, hk: float) -> tuple:
    """(du/dz, dq/dz) of the Eq. S2 wind in (u_x, q = sqrt(l_m)) at kinematic fluid stress t:
    du/dz = 2 t / (nu + sqrt(nu^2 + 4 l^2 |t|)), l = q^2 (root of l^2 u'|u'| + nu u' = t, stable form); dq/dz from
    _dq_dz. c = 1/(R_c nu), hk = kappa/2."""
    l = q * q
    return 2.0 * t / (nu + math.sqrt(nu2 + 4.0 * l * l * abs(t))), _dq_dz(q, u, c, hk)


@_jit
def march_eq_s2(z, T, nu: float, Rc: float, kappa: float, m: int, graded) -> np.ndarray:
    """u_x on the nodes z from the kinematic fluid stress T (linear between nodes), u_x = l_m = 0 at z[0] (Eq. S2):
    explicit RK4 in (u, q = sqrt(l_m)), m substeps per cell, and the graded pieces `graded` (k, 2), fractions of a
    cell, where the flow starts from rest (q ~ z^(3/2) there). See aeolian.wind.WindSolver for the equations and
    the accuracy. (Interpreted, this loop cost ~1.5-2 us per cell and substep.)"""
    nu2 = nu * nu
    c = 1.0 / (Rc * nu)
    hk = 0.5 * kappa
    uniform = np.empty((m, 2))
    for k in range(m):
        uniform[k, 0], uniform[k, 1] = k / m, (k + 1) / m
    out = np.zeros(z.size)
    u = q = 0.0
    for i in range(z.size - 1):
        H = z[i + 1] - z[i]
        t0 = T[i]
        dT = T[i + 1] - t0
        if u == 0.0 and q == 0.0:
            if t0 == 0.0 and dT == 0.0:  # still fluid stays still (e.g. inside the bed)
                continue
            pieces = graded
        else:
            pieces = uniform
        for j in range(pieces.shape[0]):
            fa, fb = pieces[j, 0], pieces[j, 1]
            h = (fb - fa) * H
            ta, tb = t0 + fa * dT, t0 + fb * dT
            tm = 0.5 * (ta + tb)
            k1u, k1q = _eq_s2_rhs(u, q, ta, nu, nu2, c, hk)
            k2u, k2q = _eq_s2_rhs(u + 0.5 * h * k1u, q + 0.5 * h * k1q, tm, nu, nu2, c, hk)
            k3u, k3q = _eq_s2_rhs(u + 0.5 * h * k2u, q + 0.5 * h * k2q, tm, nu, nu2, c, hk)
            k4u, k4q = _eq_s2_rhs(u + h * k3u, q + h * k3q, tb, nu, nu2, c, hk)
            u += h * (k1u + 2.0 * (k2u + k3u) + k4u) / 6.0
            q += h * (k1q + 2.0 * (k2q + k3q) + k4q) / 6.0
        out[i + 1] = u
    return out


@_jit
def mixing_length(u, dz: float, z_wall: float, k1: int, nu: float, Rc: float, kappa: float, m: int,
                  graded) -> np.ndarray:
    """l_m on the edges k dz (k >= k1) of Eq. S2, dl_m/dz = kappa [1 - exp(-sqrt(u_x l_m / (R_c nu)))], marched
    upward from l_m = 0 at the wall z_wall for the wind u on the edges (0 at the wall, linear between): RK4 in
    q = sqrt(l_m), which is regular at l_m = 0 where dl_m/dz ~ sqrt(l_m) admits the spurious l_m = 0; m steps per
    cell, the graded pieces `graded` (fractions of a cell) where q starts from 0 (q ~ z^(3/2) there)."""
    n = u.size
    out = np.zeros(n)
    c = 1.0 / (Rc * nu)
    hk = 0.5 * kappa
    uniform = np.empty((m, 2))
    for j in range(m):
        uniform[j, 0], uniform[j, 1] = j / m, (j + 1) / m
    q = 0.0
    za, ua = z_wall, 0.0
    for k in range(k1, n):
        zb, ub = k * dz, u[k]
        H = zb - za
        pieces = graded if q == 0.0 else uniform
        for j in range(pieces.shape[0]):
            fa, fb = pieces[j, 0], pieces[j, 1]
            h = (fb - fa) * H
            u0, u1 = ua + fa * (ub - ua), ua + fb * (ub - ua)
            um = 0.5 * (u0 + u1)
            k1q = _dq_dz(q, u0, c, hk)
            k2q = _dq_dz(q + 0.5 * h * k1q, um, c, hk)
            k3q = _dq_dz(q + 0.5 * h * k2q, um, c, hk)
            k4q = _dq_dz(q + h * k3q, u1, c, hk)
            q += h * (k1q + 2.0 * (k2q + k3q) + k4q) / 6.0
        out[k] = q * q
        za, ua = zb, ub
    return out


@_jit
def fluid_step(u, dz: float, z_wall: float, rough: bool, z_s: float, s: float, tau: float, nu: float, Rc: float,
               kappa: float, m: int, graded, inertia: float, drag, jdiag, joff) -> tuple:
    """The wind's update: the Reynolds-averaged streamwise momentum balance of the fluid,
    inertia du_x/dt = d tau_f/dz - f_x (inertia: fluid mass per unit volume over the step, 0 = the steady
    Eq. M2c, tau_f + tau_g = tau), on the edges k dz above the wall z_wall (u_x = 0 at and below it), implicit.
    Finite volumes: u_x on the edges, the fluid stress on the cells between them (the first from the wall to the
    first edge above it), tau_f = (1/s) mu (du_x/dz),
        mixing length: mu = nu + L^2 |du_x/dz|, l_m from Eq. S2 (mixing_length, for the last wind) and L its
        log-mean over the cell (the exact cell mean of 1/l_m for l_m linear in the cell);
        fully rough:   mu = L^2 |du_x/dz|, l_m = kappa (z - z_s), L = kappa h / ln((z_hi - z_s)/(z_lo - z_s)) (the
        clean law of the wall is then exact on the edges);
    tau_f linearised about the last wind (one Newton step, its slope at least the clean wall's secant nu + L u*).
    The imposed tau at the top edge. The drag: `drag` (per edge, the momentum per bed area and time that each edge's
    wind gave the grains since the last update, from kernels.couple) plus its linear response to the new wind,
    `jdiag` and `joff` (the tridiagonal dF/du per bed area): the stiff drag of the bed grains is implicit, so the
    update cannot oscillate. Conservative: sum(drag) = tau - tau_f(wall) in steady state, to the drag's
    fluctuation. Returns (u_x on the edges, tau_f on the cells between them (cell k between edges k and k + 1; the
    wall stress on the wall's cell and below), the wall stress tau_f(wall))."""
    n = u.size
    u_new = np.zeros(n)
    tf = np.zeros(n - 1)
    k1 = int(z_wall / dz) + 1
    while k1 < n and k1 * dz <= z_wall:
        k1 += 1
    if k1 >= n:
        return u_new, tf, 0.0
    nk = n - k1  # unknowns u[k1 .. n-1]; cells [z_wall, z_k1], then [z_k, z_k+1] for k = k1 .. n-2
    u_star = math.sqrt(s * tau)
    lm = np.zeros(n) if rough else mixing_length(u, dz, z_wall, k1, nu, Rc, kappa, m, graded)
    slope = np.empty(nk)  # d tau_f / d(du) of each cell, at the last wind
    t0 = np.empty(nk)  # tau_f of each cell at the last wind, minus slope * du: tau_f ~ t0 + slope * du
    for c in range(nk):
        z_lo = z_wall if c == 0 else (k1 + c - 1) * dz
        z_hi = (k1 + c) * dz
        h = z_hi - z_lo
        du = u[k1 + c] - (0.0 if c == 0 else u[k1 + c - 1])
        g = du / h
        if rough:
            L = kappa * h / math.log((z_hi - z_s) / (z_lo - z_s))
            visc, turb = 0.0, L * L
        else:
            l_lo = 0.0 if c == 0 else lm[k1 + c - 1]
            l_hi = lm[k1 + c]
            if l_lo > 0.0 and l_hi > 0.0 and abs(l_hi - l_lo) > 1e-12 * l_hi:
                L = (l_hi - l_lo) / math.log(l_hi / l_lo)
            elif l_lo > 0.0 and l_hi > 0.0:
                L = l_hi
            else:
                L = 0.0
            visc, turb = nu, L * L
        stress = (visc + turb * abs(g)) * g / s
        # Newton's slope, but at least the secant slope of the clean law of the wall (nu + L u*): from a fluid at
        # rest (a new cell above the wall) Newton's own slope would throw the shear far past its equilibrium u*/L
        dslope = max(visc + 2.0 * turb * abs(g), visc + L * u_star) / (s * h)
        slope[c] = dslope
        t0[c] = stress - dslope * du
    # tridiagonal system a_i u_{i-1} + b_i u_i + c_i u_{i+1} = d_i, i = k - k1; row i: the momentum of edge k,
    # inertia V (u - u_old) = tau_f(above) - tau_f(below) - drag - J (u - u_old)
    a = np.zeros(nk)
    b = np.zeros(nk)
    cc = np.zeros(nk)
    d = np.zeros(nk)
    h0 = k1 * dz - z_wall
    for i in range(nk):
        k = k1 + i
        top = k == n - 1
        vol = 0.5 * (h0 if i == 0 else dz) + (0.0 if top else 0.5 * dz)
        mk = inertia * vol
        b[i] = mk + slope[i] + jdiag[k]
        d[i] = mk * u[k] - drag[k] + jdiag[k] * u[k] - t0[i]
        if i > 0:
            a[i] = -slope[i] + joff[k - 1]
            d[i] += joff[k - 1] * u[k - 1]
        if top:
            d[i] += tau
        else:
            b[i] += slope[i + 1]
            cc[i] = -slope[i + 1] + joff[k]
            d[i] += joff[k] * u[k + 1] + t0[i + 1]
    for i in range(1, nk):  # Thomas algorithm (symmetric positive definite: no pivoting)
        w = a[i] / b[i - 1]
        b[i] -= w * cc[i - 1]
        d[i] -= w * d[i - 1]
    sol = np.empty(nk)
    sol[nk - 1] = d[nk - 1] / b[nk - 1]
    for i in range(nk - 2, -1, -1):
        sol[i] = (d[i] - cc[i] * sol[i + 1]) / b[i]
    for i in range(nk):
        u_new[k1 + i] = sol[i]
    # tau_f of each cell for the new wind, as the update's linearisation has it (so the balance is exact); the cells
    # at and below the wall's carry the wall stress
    for c in range(nk):
        tf[k1 - 1 + c] = t0[c] + slope[c] * (sol[c] - (sol[c - 1] if c > 0 else 0.0))
    for k in range(k1 - 1):
        tf[k] = tf[k1 - 1]
    return u_new, tf, tf[k1 - 1]


@_jit
def rough_surface(x, v, radius, types, v_fast2: float, col_dx: float, col_dy: float, nx: int, ny: int) -> float:
    """z_s of the fully rough closure at one call: the uppermost height below which every mobile grain moves slower
    than sqrt(v_fast2) = 0.1 u* (Supplement, "Numerical sand transport models"), a grain occupying its whole
    height, centre -+ radius; taken in each column of the bed (nx x ny columns of col_dx x col_dy, one d_max,
    tiling the box) and averaged over the columns: in a column, the bottom of its lowest fast grain, but never above
    the top of its highest slow grain (the top of its packing), which is the column's height when no grain in it
    is fast. Per column, so that z_s is an intensive height: the lowest fast grain of the whole box (a bed grain
    jolted by an impact somewhere) sinks with the domain's size and opens the top of the bed to the wind, and a
    salton alone in the air above a column does not lift the wind's origin. 0.0 if no grain."""
    ncol = nx * ny
    out = np.empty(2 * ncol)
    rough_columns(x, v, radius, types, v_fast2, col_dx, col_dy, nx, ny, out)
    return rough_column_mean(out, ncol)


@_jit
def rough_columns(x, v, radius, types, v_fast2: float, col_dx: float, col_dy: float, nx: int, ny: int, out) -> None:
    """rough_surface's per-column extremes, for a reduction across MPI ranks: out[:ncol] the top of the highest slow
    mobile grain per column (-inf if none), out[ncol:] minus the bottom of the lowest fast one (-inf if none), so
    that one MAX reduction of `out` over the ranks gives the whole box's columns (rough_column_mean)."""
    ncol = nx * ny
    out[:] = -math.inf
    for i in range(x.shape[0]):
        if types[i] != 1:
            continue
        ix = min(max(int(x[i, 0] / col_dx), 0), nx - 1)
        iy = min(max(int(x[i, 1] / col_dy), 0), ny - 1)
        c = iy * nx + ix
        z = x[i, 2]
        if v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2] >= v_fast2:
            out[ncol + c] = max(out[ncol + c], radius[i] - z)
        else:
            out[c] = max(out[c], z + radius[i])


@_jit
def rough_column_mean(out, ncol: int) -> float:
    """z_s from the (reduced) column extremes of rough_columns: rough_surface's average over the columns."""
    acc = 0.0
    n = 0
    for c in range(ncol):
        top, fast = out[c], -out[ncol + c]
        h = min(fast, top) if top > -math.inf else fast
        if h < math.inf:
            acc += h
            n += 1
    return acc / n if n else 0.0


def warm_up_ranks() -> None:
    """Load (or compile) the kernels only an MPI run uses (aeolian.coupling with a communicator)."""
    x, v, r = np.zeros((2, 3)), np.zeros((2, 3)), np.full(2, 0.5)
    cell_volumes(x[:, 2], r, 0.5, 2)
    buf = np.zeros(4)
    for types in (np.ones(2, np.int32), np.ones(2, np.int64)):
        rough_columns(x, v, r, types, 0.1, 1.0, 1.0, 2, 1, buf)
    rough_column_mean(buf, 2)


def warm_up() -> None:
    """Load (or compile) the kernels for the argument types the engines hand over, so that the first coupling call
    of a run does not pay it: ~0.8 s per process from the cache (numba's start-up), seconds when compiling."""
    x, v, f = np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3))
    r, u = np.full(2, 0.5), np.linspace(0.0, 1.0, 3)
    for types in (np.ones(2, np.int32), np.ones(2, np.int64)):
        couple(x, v, r, types, f, u, np.diff(u), np.ones(len(COUPLE_PARAMS)), np.empty((2, 3)), np.zeros((3, 3)),
               np.zeros(len(COUPLE_SUMS)))
    bin_moments(x[:, 2], r, True, v[:, 0], v[:, 1], v[:, 2], 0.0, 0.5, u, np.zeros((9, 2)))
    top_dense_cell(x[:, 2], r, 0.5, 2, 1.0)
    z3 = np.zeros(3)
    for rough in (False, True):
        fluid_step(u, 0.5, 0.1, rough, 0.0, 2.0, 1.0, 1.0, 7.0, 0.4, 1, np.array([[0.0, 1.0]]), 0.0, z3, z3, z3)
    for types in (np.ones(2, np.int32), np.ones(2, np.int64)):
        rough_surface(x, v, r, types, 0.1, 1.0, 1.0, 2, 1)
