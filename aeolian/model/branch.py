"""Steady-state branches of the minimal model: every state with R = 1 (Eq. S20), parametrised by the salton hop.

Why this parametrisation. Fix the salton's vertical lift-off velocity w = v_up_z^s. Then, with no wind needed:
the vertical hop (Eq. S12a) and the rebound laws (Eqs. S18a-S18b) give the salton's impact and lift-off velocities;
the ejection laws (Eqs. S19a-S19c) the repton's lift-off; Eq. S12a its vertical impact; and R = 1 (Eq. S20) its impact
speed, |v_down^r| = (|v_up^r| - B v_down_z^r)/A. Inverting Eq. S12b for both trajectories gives the wind speeds
U_s = u_x(z*_s) and U_r = u_x(z*_r) that the steady state needs at the two transport heights (Eq. S13).

The wind of Eq. S17 is u_x(z) = (u*/kappa) G(z; eps_s, eps_r) with eps_i = tau_g^i(0)/tau and, since
tau_g^i(0) = phi^i dv_x^i (Eq. S15) and phi^r = N_e phi^s, eps_r = N_e eps_s dv_r/dv_s. The ratio of the two wind
conditions, G(z*_r)/G(z*_s) = U_r/U_s, no longer contains u*: it is one equation for the total surface stress
eps_1 = eps_s + eps_r in (0, 1). Then u* = kappa U_s / G(z*_s), tau = u*^2/s and phi^s = eps_s tau/dv_s.
With static splash nothing depends on s except tau and the fluxes (the paper's remark below Eq. M2c).
With cooperative splash N_e = N_e_stat X, X = phi(0)/phi_stat(0) (Eq. M3) with phi(0) from tau_g(0) (Eq. M4): X
solves the scalar equation X = f(tau_g(0)(X)), found by scanning X in [1, 1 + phi_f/phi_stat(0)] and refining.

Roots are found with scipy.optimize.elementwise.find_root (vectorised Chandrupatla bracketing) on every point of
the branch at once. The branch end where eps_1 -> 0 (phi_s -> 0, Q -> 0) is a threshold without a jump in Q.

Spurious root (Eqs. S19a-S19b). As |v_down^s| -> 40, N_e_stat -> 0 and |v_up^r|^2 = (0.038/13)|v_down^s|^2 /
(|v_down^s|/40 - 1) diverges, so R = 1 gains a root where the "repton" leaves faster than the salton arrived.
A single ejectum cannot carry more speed than its impactor brought: the branch is only built for
|v_up^r| < |v_down^s|, i.e. |v_down^s| > V_SPURIOUS = 40 (1 + 0.038/13) = 40.117.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import elementwise as ew

from aeolian import paper

from . import splash as sp
from . import trajectory as tr

V_SPURIOUS = paper.V_EJECT_MIN * (1.0 + paper.EJECT_ENERGY / paper.NE_COEF)  # |v_up^r| = |v_down^s| here (Eqs. S19a-S19b)
X_MAX = 1.0 + paper.PHI_F / paper.PHI_STAT0  # largest N_e/N_e_stat (Eqs. M3-M4)
E1_MAX = 1.5  # eps_1 = tau_g(0)/tau; above 1 the fluid shear near the bed reverses (u'|u'| in Eq. M2c)
E1_GRID = np.concatenate(([0.0], np.logspace(-7, -1.3, 10), np.linspace(0.06, 0.96, 16),
                          1.0 + np.linspace(-0.03, 0.03, 13), np.linspace(1.04, E1_MAX, 12)))
X_GRID_COARSE = np.geomspace(1.0, X_MAX, 8)
E1_SCAN_COARSE = E1_GRID[::2]  # coarser eps_1 grid of the 2D cooperative scan (Newton polishes the start)
COOP_CHUNK = 512
NEWTON_RTOL = 1e-11  # relative step at which the cooperative Newton iteration has converged
COOP_KEYS = ("zbar_s", "zbar_r", "h_s", "h_r", "U_s", "U_r", "kf")
TOL = dict(xatol=0.0, xrtol=1e-13, fatol=0.0, frtol=1e-14)

# status of a branch point (strings end up in tables; "ok" is the only success)
OK = "ok"
NO_WIND = "no eps_1 in (0, 1): the wind of Eq. S17 cannot sustain salton and repton together (phi_s <= 0)"
REPTON_DECEL = "repton would need a wind slower than its lift-off (dv_x^r <= 0)"
NO_X = "cooperative splash: no root of X = f(tau_g(0)) in [1, 1 + phi_f/phi_stat(0)] (Eqs. M3-M4)"
NOT_CONVERGED = "root finder did not converge"


def kinematics(w, v_s, no_ejecta_speed=np.nan):
    """Every velocity and height fixed by the salton lift-off w at R = 1, without the wind (dict of arrays).

    no_ejecta_speed: repton lift-off speed used where the salton cannot eject (|v_down^s| <= 40; v_up_r is inf
    there): NaN by default, a finite stand-in for callers that iterate over such points and mask them afterwards.
    """
    w = np.asarray(w, dtype=float)
    v_s = np.asarray(v_s, dtype=float)
    vdz_s = paper.impact_vz(w, v_s)  # Eq. S12a
    sal = sp.salton_from_liftoff_z(w, vdz_s)  # Eqs. S18a-S18b
    v_e = paper.ejecta_speed(sal["v_down"])  # Eqs. S19a-S19b
    vux_r, vuz_r = paper.ejecta_components(np.where(np.isfinite(v_e), v_e, no_ejecta_speed))  # Eq. S19c
    vdz_r = paper.impact_vz(vuz_r, v_s)  # Eq. S12a
    vd_r = (v_e - paper.REBOUND_B * vdz_r) / paper.REBOUND_A  # Eq. S20 with R = 1
    vdx_r = np.sqrt(np.clip(vd_r**2 - vdz_r**2, 0.0, None))
    c_r = paper.drag_factor(vuz_r, vdz_r, v_s)
    k = dict(
        w=w, v_down_s=sal["v_down"], v_down_s_x=sal["v_down_x"], v_down_s_z=vdz_s, v_up_s=sal["v_up"],
        v_up_s_x=sal["v_up_x"], v_up_s_z=w, v_up_r=v_e, v_up_r_x=vux_r, v_up_r_z=vuz_r, v_down_r=vd_r,
        v_down_r_x=vdx_r, v_down_r_z=vdz_r, h_s=paper.hop_height(w, v_s), h_r=paper.hop_height(vuz_r, v_s),  # Eq. S14
        zbar_s=paper.transport_height(w, vdz_s, v_s), zbar_r=paper.transport_height(vuz_r, vdz_r, v_s),  # Eq. S13
        N_e_stat=paper.ne_static(sal["v_down"], sal["v_up"]),  # Eq. S19a
    )
    k["dv_s"] = k["v_down_s_x"] - k["v_up_s_x"]
    k["dv_r"] = vdx_r - vux_r
    k["U_s"] = tr.required_wind(k["v_up_s_x"], k["v_down_s_x"], w, vdz_s, v_s)  # Eq. S12b inverted
    k["U_r"] = vux_r + k["dv_r"] / c_r  # Eq. S12b inverted for the repton
    k["kf"] = k["N_e_stat"] * k["dv_r"] / k["dv_s"]  # eps_r / (X eps_s)
    k["L_s"] = tr.hop_length(k["v_up_s_x"], k["v_down_s_x"], w, vdz_s)
    k["L_r"] = tr.hop_length(vux_r, vdx_r, vuz_r, vdz_r)
    k["T_s"] = tr.hop_time(w, vdz_s)
    k["T_r"] = tr.hop_time(vuz_r, vdz_r)
    return k


def _G(z, e1, q, h_s, h_r):
    """Wind of Eq. S17 in units of u*/kappa for total surface stress e1 split as eps_r = q eps_s."""
    eps_s = e1 / (1.0 + q)
    return paper.wind_profile(z, eps_s, q * eps_s, h_s, h_r, paper.KAPPA)


def _ratio(e1, q, zs, zr, hs, hr, Us, Ur):
    """G(z*_r) U_s - G(z*_s) U_r: zero where both trajectories close in one wind (u* cancels)."""
    z = np.stack(np.broadcast_arrays(zs, zr))
    G = _G(z, e1, q, hs, hr)
    return G[1] * Us - G[0] * Ur


def _first_bracket(f_grid, grid):
    """(lo, hi, found) around the first sign change of f along the last axis of f_grid (grid values)."""
    sgn = np.sign(f_grid)  # NaN where a grid value is not admissible: no bracket across it
    change = (sgn[..., :-1] * sgn[..., 1:] < 0) | (sgn[..., :-1] == 0)
    found = change.any(axis=-1)
    j = np.argmax(change, axis=-1)
    return grid[j], grid[np.minimum(j + 1, grid.size - 1)], found


def solve_e1(k_args, q):
    """Total surface stress eps_1 solving the two wind conditions for stress split q (arrays); NaN where none."""
    zs, zr, hs, hr, Us, Ur = k_args
    args = [np.asarray(a, dtype=float) for a in np.broadcast_arrays(q, zs, zr, hs, hr, Us, Ur)]
    q, zs, zr, hs, hr = (a[:, None] for a in args[:5])
    G = _G(np.stack(np.broadcast_arrays(zs, zr)), E1_GRID[None, :], q, hs, hr)
    fg = G[1] * args[5][:, None] - G[0] * args[6][:, None]
    lo, hi, found = _first_bracket(fg, E1_GRID)
    out = np.full(args[0].shape, np.nan)
    if found.any():
        sel = [a[found] for a in args]
        res = ew.find_root(_ratio, (lo[found], hi[found]), args=tuple(sel), tolerances=TOL)
        # keep roots where the wind blows downstream at the salton height (then also at the repton's, since
        # G_r = G_s U_r/U_s): roots with u_x(z*) <= 0 at eps_1 >~ 1.1 are artefacts of the Re - Im continuation
        G_s = _G(sel[1], res.x, sel[0], sel[3], sel[4])
        out[found] = np.where(res.success & (G_s > 0), res.x, np.nan)
    return out


def _interp_root(f, x, axis=-1):
    """Linear interpolation of the first sign change of f along axis (grid x); (root, index, found)."""
    f = np.moveaxis(f, axis, -1)
    sgn = np.sign(f)
    change = (sgn[..., :-1] * sgn[..., 1:] < 0) | (sgn[..., :-1] == 0)
    found = change.any(axis=-1)
    j = np.argmax(change, axis=-1)
    fa = np.take_along_axis(f, j[..., None], -1)[..., 0]
    fb = np.take_along_axis(f, np.minimum(j + 1, x.size - 1)[..., None], -1)[..., 0]
    with np.errstate(all="ignore"):
        frac = np.where(fa == fb, 0.0, fa / (fa - fb))
    return x[j] + frac * (x[np.minimum(j + 1, x.size - 1)] - x[j]), j, found


def _coop_residuals(e1, X, s, tts, mode, zs, zr, hs, hr, Us, Ur, kf):
    """(wind-ratio residual, cooperative residual, tau) at (eps_1, X): both vanish at a cooperative state."""
    G = _G(np.stack((zs, zr)), e1, X * kf, hs, hr)
    tau = (paper.KAPPA * Us / G[0]) ** 2 / s  # Eq. S17 at z*_s equals U_s
    taug0 = tau * e1 if mode == "model" else np.maximum(tau - tts, 0.0)
    return G[1] / G[0] - Ur / Us, paper.cooperative_factor(taug0) - X, tau  # Eqs. S17, M3-M4


def coop_scan(k, s, tts, mode, e1_grid=None, x_grid=None):
    """Starting (eps_1, X) of the cooperative state from a grid (NaN where the grid finds none).

    The grid in (X, eps_1) brackets the first wind root in eps_1 for every X, then the first root of
    X = f(tau_g(0)) along X; both are interpolated linearly.
    """
    E1_SCAN = E1_SCAN_COARSE if e1_grid is None else e1_grid
    X_GRID = X_GRID_COARSE if x_grid is None else x_grid
    kargs = [np.asarray(k[n], dtype=float) for n in COOP_KEYS]
    n = kargs[0].size
    s = np.broadcast_to(np.asarray(s, dtype=float), (n,))
    tts = np.broadcast_to(np.asarray(tts, dtype=float), (n,))
    zs, zr, hs, hr, Us, Ur, kf = (a[:, None, None] for a in kargs)
    G = _G(np.stack(np.broadcast_arrays(zs, zr)), E1_SCAN[None, None, :], X_GRID[None, :, None] * kf, hs, hr)
    fg = G[1] * Us - G[0] * Ur  # (n, nX, nE)
    e1_x, j, found = _interp_root(fg, E1_SCAN)
    Gs = np.take_along_axis(G[0], j[..., None], -1)[..., 0]
    with np.errstate(all="ignore"):
        tau_x = (paper.KAPPA * Us[..., 0] / Gs) ** 2 / s[:, None]
        taug0 = tau_x * e1_x if mode == "model" else np.maximum(tau_x - tts[:, None], 0.0)
        H = np.where(found & (Gs > 0), paper.cooperative_factor(taug0) - X_GRID[None, :], np.nan)
    X0, jx, fx = _interp_root(H, X_GRID)
    e0 = np.take_along_axis(e1_x, jx[:, None], -1)[:, 0]
    return np.where(fx, e0, np.nan), np.where(fx, X0, np.nan)


def coop_newton(k, s, tts, mode, e1, X, n_newton=30):
    """Damped 2D Newton iteration on (eps_1, X) from the given start; NaN where it does not converge."""
    kargs = [np.asarray(k[n], dtype=float) for n in COOP_KEYS]
    n = kargs[0].size
    s = np.broadcast_to(np.asarray(s, dtype=float), (n,))
    tts = np.broadcast_to(np.asarray(tts, dtype=float), (n,))
    e1, X = np.array(e1, dtype=float), np.array(X, dtype=float)
    live = np.flatnonzero(np.isfinite(e1) & np.isfinite(X))
    conv = np.zeros(n, dtype=bool)
    for _ in range(n_newton):
        if live.size == 0:
            break
        a = (s[live], tts[live], mode, *(v[live] for v in kargs))
        e, x = e1[live], X[live]
        r1, r2, _ = _coop_residuals(e, x, *a)
        de_, dx_ = 1e-7 * np.maximum(e, 1e-6), 1e-7 * x
        p1, p2, _ = _coop_residuals(e + de_, x, *a)
        q1, q2, _ = _coop_residuals(e, x + dx_, *a)
        j11, j21, j12, j22 = (p1 - r1) / de_, (p2 - r2) / de_, (q1 - r1) / dx_, (q2 - r2) / dx_
        det = j11 * j22 - j12 * j21
        with np.errstate(all="ignore"):
            se = -(r1 * j22 - r2 * j12) / det
            sx = -(j11 * r2 - j21 * r1) / det
        ok = np.isfinite(se) & np.isfinite(sx)
        e1[live] = np.where(ok, np.clip(e + se, 0.5 * e, E1_MAX), np.nan)
        X[live] = np.where(ok, np.clip(x + sx, 1.0, X_MAX), np.nan)
        # round-off floor: the residuals are differences of O(1) numbers, so steps stall near 1e-13
        done = ok & (np.abs(se) <= NEWTON_RTOL * e) & (np.abs(sx) <= NEWTON_RTOL * x)
        done |= ok & (np.abs(r1) < 1e-13) & (np.abs(r2) < NEWTON_RTOL * x)
        conv[live[done]] = True
        live = live[ok & ~done]
    return np.where(conv, e1, np.nan), np.where(conv, X, np.nan)


def solve_coop(k, s, tts, mode, guess=None):
    """(eps_1, X) of the cooperative state at each point (Eqs. M3-M4 with Eq. S17); NaN where none.

    guess: optional starting (eps_1, X) (e.g. interpolated along a sampled curve); points where Newton from the
    guess fails fall back to the grid scan.
    """
    n = np.size(k["kf"])
    e1, X = np.full(n, np.nan), np.full(n, np.nan)
    if guess is not None:
        e1, X = coop_newton(k, s, tts, mode, *guess)
    miss = np.flatnonzero(~np.isfinite(X))
    if miss.size:
        sub = {name: np.asarray(k[name])[miss] for name in COOP_KEYS}
        s_m, t_m = (np.broadcast_to(np.asarray(v, dtype=float), (n,))[miss] for v in (s, tts))
        e1[miss], X[miss] = coop_newton(sub, s_m, t_m, mode, *coop_scan(sub, s_m, t_m, mode))
    return e1, X


def evaluate(w, v_s, s, splash="static", taug0="model", tau_t_static=np.nan, guess=None):
    """Branch quantities at salton lift-offs w (1D arrays broadcast with v_s, s): dict of arrays + 'status'.

    tau_t_static is the static-splash threshold used by taug0 = "excess" (tau_g(0) = tau - tau_t, main text).
    guess: optional starting (eps_1, X) for the cooperative solve (see :func:`solve_coop`).
    """
    w, v_s, s, tts = (np.asarray(a, dtype=float).ravel() for a in np.broadcast_arrays(w, v_s, s, tau_t_static))
    k = kinematics(w, v_s)
    status = np.full(w.shape, OK, dtype=object)
    status[~(k["dv_r"] > 0)] = REPTON_DECEL
    kargs = [k[n] for n in ("zbar_s", "zbar_r", "h_s", "h_r", "U_s", "U_r")]
    if splash == "static":
        X = np.ones_like(w)
        e1 = solve_e1(kargs, X * k["kf"])
        status[(status == OK) & ~np.isfinite(e1)] = NO_WIND
    else:
        e1, X = np.full(w.shape, np.nan), np.full(w.shape, np.nan)
        for a in range(0, w.size, COOP_CHUNK):  # the (X, eps_1) grid is large: bounded memory per chunk
            sl = slice(a, a + COOP_CHUNK)
            g = None if guess is None else (guess[0][sl], guess[1][sl])
            e1[sl], X[sl] = solve_coop({n: k[n][sl] for n in COOP_KEYS}, s[sl], tts[sl], taug0, g)
        miss = np.flatnonzero((status == OK) & ~np.isfinite(X))
        if miss.size:  # no wind root even without cooperation?
            no_wind = ~np.isfinite(solve_e1([a[miss] for a in kargs], k["kf"][miss]))
            status[miss[no_wind]] = NO_WIND
        status[(status == OK) & ~np.isfinite(X)] = NO_X
    q = X * k["kf"]
    eps_s = e1 / (1.0 + q)
    G_s = _G(k["zbar_s"], e1, q, k["h_s"], k["h_r"])
    out = dict(k)
    out["u_star"] = paper.KAPPA * k["U_s"] / G_s  # Eq. S17 at z*_s equals U_s
    out["tau"] = out["u_star"] ** 2 / s
    out["eps_s"], out["eps_r"], out["Ne_ratio"] = eps_s, q * eps_s, X
    out["N_e"] = X * k["N_e_stat"]
    out["phi_s"] = eps_s * out["tau"] / k["dv_s"]  # tau_g^s(0) = phi^s dv_x^s (Eq. S15)
    out["phi_r"] = out["N_e"] * out["phi_s"]  # phi^r = N_e phi^s
    out["taug0"] = out["tau"] * e1
    out["Q"] = out["phi_s"] * k["L_s"] + out["phi_r"] * k["L_r"]  # Q = sum_i phi^i L^i
    out["M"] = out["phi_s"] * k["T_s"] + out["phi_r"] * k["T_r"]  # grains aloft per area, sum_i phi^i T^i
    out["s"], out["v_s"] = s, v_s
    bad = status != OK
    for key in ("u_star", "tau", "eps_s", "eps_r", "Ne_ratio", "N_e", "phi_s", "phi_r", "taug0", "Q", "M"):
        out[key] = np.where(bad, np.nan, out[key])
    out["status"] = status
    return out


def w_of_impact_speed(v_down, v_s):
    """Salton lift-off w whose impact speed is v_down (> 40.117), by root finding in ln w (vectorised)."""
    v_down, v_s = (np.asarray(a, dtype=float) for a in np.broadcast_arrays(v_down, v_s))

    def f(lnw, vd, vs):
        w = np.exp(lnw)
        return np.log(sp.salton_from_liftoff_z(w, paper.impact_vz(w, vs))["v_down"] / vd)

    lo = np.full(v_down.shape, np.log(1e-3))
    hi = np.log(v_down) + 1.0  # |v_down| > w
    res = ew.find_root(f, (lo, hi), args=(v_down, v_s), tolerances=TOL)
    return np.exp(res.x)


def impact_grid(n=240, vd_max=4e5):
    """Impact speeds |v_down^s| spanning the physical branch, dense near the spurious limit 40.117."""
    # extra points for |v_down^s|/40.117 - 1 in [1e-3, 0.2]: the undersaturated piece of large v_s is that narrow
    x = np.concatenate((np.geomspace(1e-7, vd_max / V_SPURIOUS, n), np.geomspace(1e-3, 0.2, n // 3)))
    return V_SPURIOUS * (1.0 + np.unique(x))
