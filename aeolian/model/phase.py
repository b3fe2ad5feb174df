"""Continuous phase line of the minimal model: every salton hop that the wind it shapes can sustain.

Parametrisation. A salton state is labelled by its vertical lift-off velocity w = v_up_z^s. The vertical hop
(Eq. S12a) and the rebound laws (Eqs. S18a-S18b) then fix its impact and lift-off velocities, the ejecta speed
(Eqs. S19a-S19c) fixes the repton's lift-off, and Eq. S12a the repton's vertical impact. What is left are the two
fluxes, written as eps_s = tau_g^s(0)/tau and the repton's streamwise gain dvr = v_down_x^r - v_up_x^r; they solve

    F1 = [u_x(z*_s) - u_req^s] / u* = 0       salton closes its own hop (Eq. S12b, wind of Eq. S17)
    F2 = [dvr - c_r (u_x(z*_r) - v_up_x^r)] / u* = 0       repton hop in the same wind (Eq. S12b)

with eps_r = N_e eps_s dvr / dvs (tau_g^i(0) = phi^i dv^i, phi^r = N_e phi^s, Eq. S15). N_e = N_e_stat (static
splash) or N_e_stat phi(0)/phi_stat(0) with phi(0) from tau_g(0) (Eqs. M3-M4). The 2x2 system is solved by a
vectorised damped Newton iteration; R (Eq. S20) follows. Along the phase line R varies; R = 1 are the steady states.

All quantities in natural units. Arrays broadcast (e.g. w[None, :] against tau[:, None]).
"""

from __future__ import annotations

import numpy as np

from aeolian import paper

from . import branch as br
from . import trajectory as tr

# status codes of a phase-line point (non-zero: no state here, and why)
OK = 0
NO_EJECTION = 1  # salton impact speed <= 40: N_e_stat = 0 (Eq. S19a)
WIND_TOO_WEAK = 2  # even the undisturbed log-law wind cannot sustain this salton: phi_s would be < 0
NOT_CONVERGED = 3  # Newton iteration of the flux equations did not converge
REPTON_DECELERATED = 4  # self-consistent repton needs a wind slower than its lift-off speed (dvr < 0)
STATUS_TEXT = {
    OK: "ok",
    NO_EJECTION: "no ejection: salton impact speed <= 40 (Eq. S19a)",
    WIND_TOO_WEAK: "no phase-line point: log-law wind below the salton's required wind (phi_s < 0)",
    NOT_CONVERGED: "flux equations (Eqs. S12b, S17) did not converge",
    REPTON_DECELERATED: "no self-consistent repton: wind at its transport height below its lift-off speed",
}


def kinematics(w, v_s):
    """Salton and repton velocities, hop heights and transport heights for salton lift-off v_up_z^s = w (dict):
    the hop kinematics of :func:`branch.kinematics` (Eqs. S12a-S14, S18-S19) under this module's names. The repton
    impact of the phase line comes from the fluxes (R free), not from R = 1. Where the salton cannot eject, the
    repton is evaluated at a unit ejecta speed so the flux iteration stays finite (status NO_EJECTION there)."""
    with np.errstate(invalid="ignore"):  # the R = 1 repton impact (unused here) is inf - inf where no ejection
        b = br.kinematics(w, v_s, no_ejecta_speed=1.0)
    ejects = np.isfinite(b["v_up_r"])
    return {
        "w": b["w"], "vdz_s": b["v_down_s_z"], "vdx_s": b["v_down_s_x"], "vd_s": b["v_down_s"],
        "vux_s": b["v_up_s_x"], "vu_s": b["v_up_s"], "h_s": b["h_s"], "zb_s": b["zbar_s"],
        "vu_r": np.where(ejects, b["v_up_r"], np.nan), "vux_r": b["v_up_r_x"], "vuz_r": b["v_up_r_z"],
        "vdz_r": b["v_down_r_z"], "h_r": b["h_r"], "zb_r": b["zbar_r"],
        "c_r": paper.drag_factor(b["v_up_r_z"], b["v_down_r_z"], v_s), "ne_stat": b["N_e_stat"], "ejects": ejects,
        "dv_s": b["dv_s"],  # salton streamwise gain per hop (> 0)
        "u_req_s": b["U_s"],  # Eq. S12b inverted
    }


def _eps_r(eps_s, dvr, k, tau, splash, taug0, tau_excess):
    """eps_r = N_e eps_s dvr/dvs and N_e/N_e_stat; cooperative splash with the model's own tau_g(0) needs a root."""
    base = eps_s * k["ne_stat"] * dvr / k["dv_s"]  # eps_r / (N_e/N_e_stat)
    if splash == "static":
        return base, np.ones_like(base)
    if taug0 == "excess":  # tau_g(0) = tau - tau_t (main text, before Eq. M5)
        f = paper.cooperative_factor(np.asarray(tau_excess))
        return base * f, np.broadcast_to(f, np.shape(base)).astype(float)
    # model's own surface stress: eps_r = base * f(tau (eps_s + eps_r)); x - base f(tau(eps_s + x)) is convex and
    # increasing in x for base >= 0, so Newton from the upper bound x = base f_max descends monotonically to the root
    base = np.maximum(base, 0.0)
    x = base * paper.cooperative_factor(np.inf)
    for _ in range(60):
        f = paper.cooperative_factor(tau * (eps_s + x))  # Eqs. M3-M4
        df = paper.PHI_F / paper.PHI_STAT0 * np.exp(-tau * (eps_s + x) / paper.TAU_Y) * tau / paper.TAU_Y  # its slope
        g = x - base * f
        step = g / (1.0 - base * df)
        x = np.maximum(x - step, 0.0)
        if np.all(np.abs(step) <= 1e-14 * (1.0 + np.abs(x))):
            break
    f = paper.cooperative_factor(tau * (eps_s + x))
    return x, f


def _residuals(eps_s, dvr, k, u_star, tau, v_s, splash, taug0, tau_excess):
    eps_r, _ = _eps_r(eps_s, dvr, k, tau, splash, taug0, tau_excess)
    z = np.stack(np.broadcast_arrays(k["zb_s"], k["zb_r"]))
    u = paper.wind_profile(z, eps_s, eps_r, k["h_s"], k["h_r"], u_star)  # Eq. S17 at both transport heights
    f1 = (u[0] - k["u_req_s"]) / u_star
    f2 = (dvr - k["c_r"] * (u[1] - k["vux_r"])) / u_star
    return f1, f2, u


def _take(a, ii):
    """Restrict the argument tuple of :func:`_residuals` to the points ii."""
    k, u_star, tau, v_s, splash, taug0, tau_excess = a
    return ({key: val[ii] for key, val in k.items()}, u_star[ii], tau[ii], v_s, splash, taug0, tau_excess[ii])


def _eps_s_for(dvr, a, n_iter=50, xtol=1e-12):
    """eps_s solving F1 = 0 at fixed dvr (F1 decreases monotonically in eps_s: more stress, less wind).

    Safeguarded Newton: a bracket [lo, hi] is kept and any step leaving it is replaced by bisection; points drop
    out of the iteration once converged (|step| < xtol eps_s or bracket collapsed).
    """
    n = dvr.size
    lo = np.zeros(n)
    hi = np.ones(n)
    for _ in range(60):  # grow the bracket until F1(hi) < 0
        f1 = _residuals(hi, dvr, *a)[0]
        grow = f1 >= 0
        if not grow.any():
            break
        lo = np.where(grow, hi, lo)
        hi = np.where(grow, 2.0 * hi, hi)
    x = 0.5 * (lo + hi)
    live = np.arange(n)
    for _ in range(n_iter):
        if live.size == 0:
            break
        al = _take(a, live)
        xl, dl = x[live], dvr[live]
        f = _residuals(xl, dl, *al)[0]
        lo[live] = np.where(f > 0, xl, lo[live])
        hi[live] = np.where(f > 0, hi[live], xl)
        dx = 1e-8 * np.maximum(xl, 1e-8)
        df = (_residuals(xl + dx, dl, *al)[0] - f) / dx
        with np.errstate(all="ignore"):
            xn = xl - f / df
        bad = ~np.isfinite(xn) | (xn <= lo[live]) | (xn >= hi[live])
        xn = np.where(bad, 0.5 * (lo[live] + hi[live]), xn)
        x[live] = xn
        fin = (np.abs(xn - xl) <= xtol * np.maximum(xl, 1e-300)) | (hi[live] - lo[live] <= xtol * hi[live])
        fin |= f == 0
        live = live[~fin]
    return x


def _bracket_solve(a, tol, n_iter=30):
    """Nested solve for (eps_s, dvr): outer regula falsi on dvr in [0, dvr_max], inner on eps_s (:func:`_eps_s_for`).

    F2 at dvr = 0 decides existence: if the wind at the repton's transport height is already below its lift-off
    speed without any repton stress (F2(0) > 0), no self-consistent repton with dvr >= 0 exists (returned as gap).
    dvr_max = c_r (u_log(z*_r) - v_up_x^r) bounds the root, since the wind never exceeds the log law.
    Returns eps_s, dvr, converged mask, gap mask.
    """
    k, u_star = a[0], a[1]
    zero = np.zeros_like(u_star)
    e0 = _eps_s_for(zero, a)
    f2_0 = _residuals(e0, zero, *a)[1]
    gap = f2_0 > 0
    hi = np.maximum(k["c_r"] * (paper.law_of_the_wall(k["zb_r"], u_star) - k["vux_r"]), 0.0) * 1.001 + 1e-12
    lo = zero.copy()
    g_lo = f2_0.copy()
    g_hi = _residuals(_eps_s_for(hi, a), hi, *a)[1]
    side = np.zeros(lo.size, dtype=int)
    for _ in range(n_iter):  # Illinois regula falsi on G(dvr) = F2(eps_s(dvr), dvr), increasing in dvr
        with np.errstate(all="ignore"):
            mid = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
        mid = np.where(np.isfinite(mid) & (mid > lo) & (mid < hi), mid, 0.5 * (lo + hi))
        g = _residuals(_eps_s_for(mid, a), mid, *a)[1]
        left = g < 0
        lo, g_lo = np.where(left, mid, lo), np.where(left, g, g_lo)
        hi, g_hi = np.where(left, hi, mid), np.where(left, g_hi, g)
        g_hi = np.where(left & (side == 1), 0.5 * g_hi, g_hi)  # Illinois: halve the stale end
        g_lo = np.where(~left & (side == -1), 0.5 * g_lo, g_lo)
        side = np.where(left, 1, -1)
        if np.all((np.abs(g) < tol) | (hi - lo <= 1e-14 * hi) | gap):
            break
    d = np.where(np.abs(g_lo) < np.abs(g_hi), lo, hi)
    e = _eps_s_for(d, a)
    f1, f2, _ = _residuals(e, d, *a)
    ok = ~gap & (np.hypot(f1, f2) < 1e3 * tol) & (d > 0)
    return e, d, ok, gap


def solve_fluxes(k, s, v_s, tau, splash="static", taug0="model", tau_excess=0.0, tol=1e-11, maxiter=60):
    """Solve F1 = F2 = 0 for (eps_s, dvr) at every point; returns dict with eps_s, eps_r, dvr, Ne_ratio, status."""
    tau = np.asarray(tau, dtype=float)
    u_star = np.sqrt(s * tau)
    shape = np.broadcast_shapes(np.shape(k["w"]), np.shape(tau), np.shape(s))
    bc = lambda a: np.broadcast_to(np.asarray(a, dtype=float), shape).copy()  # noqa: E731
    kk = {key: np.broadcast_to(val, shape) for key, val in k.items()}
    tau_b, ustar_b = bc(tau), bc(u_star)
    # undisturbed-wind check: phi_s >= 0 needs u_log(z*_s) >= u_req (u_x decreases with every eps)
    u_log = paper.law_of_the_wall(kk["zb_s"], ustar_b)
    status = np.where(~kk["ejects"], NO_EJECTION, np.where(u_log < kk["u_req_s"], WIND_TOO_WEAK, OK))
    act = status == OK
    # start: repton gain in the undisturbed wind, eps_s from the log-law deficit
    u_log_r = paper.law_of_the_wall(kk["zb_r"], ustar_b)
    dvr = np.where(act, kk["c_r"] * np.maximum(u_log_r - kk["vux_r"], 0.0), 0.0)
    eps_s = np.where(act, 0.5 * (1.0 - kk["u_req_s"] / np.where(act, u_log, 1.0)), 0.0) * 0.5
    conv = np.zeros(shape, dtype=bool)
    idx = np.flatnonzero(act.ravel())
    es, dv = eps_s.ravel()[idx], dvr.ravel()[idx]
    flat = {key: val.ravel() for key, val in kk.items()}
    sub = lambda ii: ({key: val[ii] for key, val in flat.items()}, ustar_b.ravel()[ii], tau_b.ravel()[ii], v_s,  # noqa: E731
                      splash, taug0, np.broadcast_to(tau_excess, shape).ravel()[ii])
    done = np.zeros(idx.size, dtype=bool)
    gap = np.zeros(idx.size, dtype=bool)
    if idx.size:  # existence first: without repton stress, is the wind at z*_r already below v_up_x^r?
        a_all = sub(idx)
        zero = np.zeros(idx.size)
        e_0 = _eps_s_for(zero, a_all)
        gap = _residuals(e_0, zero, *a_all)[1] > 0
        es = e_0.copy()  # start at the dvr = 0 solution: close when the repton carries little stress
        dv = np.where(gap, 0.0, 0.05 * dv)
    live = np.flatnonzero(~gap)
    for _ in range(maxiter):
        if live.size == 0:
            break
        a = sub(idx[live])
        e0, d0 = es[live], dv[live]
        f1, f2, _ = _residuals(e0, d0, *a)
        norm0 = np.hypot(f1, f2)
        fin = norm0 < tol
        done[live[fin]] = True
        # finite-difference Jacobian
        he = 1e-7 * np.maximum(np.abs(e0), 1e-6)
        hd = 1e-7 * np.maximum(np.abs(d0), 1e-3)
        g1, g2, _ = _residuals(e0 + he, d0, *a)
        k1, k2, _ = _residuals(e0, d0 + hd, *a)
        j11, j21 = (g1 - f1) / he, (g2 - f2) / he
        j12, j22 = (k1 - f1) / hd, (k2 - f2) / hd
        det = j11 * j22 - j12 * j21
        with np.errstate(all="ignore"):
            de = -(f1 * j22 - f2 * j12) / det
            dd = -(j11 * f2 - j21 * f1) / det
        de = np.where(np.isfinite(de), de, 0.0)
        dd = np.where(np.isfinite(dd), dd, 0.0)
        # damping: keep eps_s > 0 and dvr >= 0 (halve towards the boundary), then backtrack on |F|
        lam = np.ones_like(e0)
        lam = np.where(e0 + de <= 0, np.minimum(lam, 0.9 * e0 / np.maximum(-de, 1e-300)), lam)
        lam = np.where(d0 + dd < 0, np.minimum(lam, np.where(d0 > 0, 0.9 * d0 / np.maximum(-dd, 1e-300), 1.0)), lam)
        for _bt in range(8):
            e1 = e0 + lam * de
            d1 = np.maximum(d0 + lam * dd, 0.0)
            n1 = np.hypot(*_residuals(e1, d1, *a)[:2])
            bad = ~(n1 < norm0) & ~fin
            if not bad.any():
                break
            lam = np.where(bad, 0.5 * lam, lam)
        es[live] = np.where(fin, e0, e1)
        dv[live] = np.where(fin, d0, d1)
        live = live[~fin]
    # points Newton did not settle: decide by bracketing (nested bisection), which also proves the repton gap
    fail = np.flatnonzero(~done & ~gap)
    if fail.size:
        e_b, d_b, ok_b, gap_b = _bracket_solve(sub(idx[fail]), tol)
        es[fail], dv[fail] = np.where(ok_b, e_b, es[fail]), np.where(ok_b, d_b, dv[fail])
        done[fail] = ok_b
        gap[fail] = gap_b
    conv.ravel()[idx[done]] = True
    eps_s = np.zeros(shape)
    dvr = np.zeros(shape)
    eps_s.ravel()[idx] = es
    dvr.ravel()[idx] = dv
    gap_full = np.zeros(shape, dtype=bool)
    gap_full.ravel()[idx[gap]] = True
    status = np.where(act & ~conv, np.where(gap_full, REPTON_DECELERATED, NOT_CONVERGED), status)
    eps_r, ne_ratio = _eps_r(eps_s, dvr, kk, tau_b, splash, taug0, np.broadcast_to(tau_excess, shape))
    return {"eps_s": eps_s, "eps_r": eps_r, "dvr": dvr, "Ne_ratio": ne_ratio, "status": status}


def phase_points(w, s, v_s, tau, splash="static", taug0="model", tau_excess=0.0):
    """Every quantity of the phase-line point(s) with salton lift-off w (arrays broadcast against tau), dict.

    Keys: kinematics (see :func:`kinematics`), eps_s, eps_r, Ne_ratio, N_e, phi_s, phi_r, vdx_r, vd_r, R (Eq. S20),
    taug0 (tau_g(0)), Q, M, status. Quantities at points with status != 0 are NaN.
    """
    k = kinematics(w, v_s)
    fl = solve_fluxes(k, s, v_s, tau, splash, taug0, tau_excess)
    shape = fl["eps_s"].shape
    out = {key: np.broadcast_to(val, shape).astype(float) for key, val in k.items()}
    out.update(fl)
    tau = np.broadcast_to(np.asarray(tau, dtype=float), shape)
    ok = fl["status"] == OK
    nan = lambda a: np.where(ok, a, np.nan)  # noqa: E731
    out["tau"] = tau
    out["u_star"] = np.sqrt(s * tau)
    out["N_e"] = nan(out["ne_stat"] * fl["Ne_ratio"])
    out["phi_s"] = nan(fl["eps_s"] * tau / out["dv_s"])  # tau_g^s(0) = phi^s dv^s (Eq. S15)
    out["phi_r"] = nan(out["N_e"] * out["phi_s"])  # phi^r = N_e phi^s
    out["vdx_r"] = nan(out["vux_r"] + fl["dvr"])
    out["vd_r"] = np.hypot(out["vdx_r"], out["vdz_r"])
    out["R"] = paper.rebound_ratio(out["vu_r"], out["vd_r"], out["vdz_r"])  # Eq. S20
    out["taug0"] = nan(tau * (fl["eps_s"] + fl["eps_r"]))
    L_s = tr.hop_length(out["vux_s"], out["vdx_s"], out["w"], out["vdz_s"])
    L_r = tr.hop_length(out["vux_r"], out["vdx_r"], out["vuz_r"], out["vdz_r"])
    out["L_s"], out["L_r"] = L_s, L_r
    out["Q"] = out["phi_s"] * L_s + out["phi_r"] * L_r  # Q = sum_i phi^i L_i (mass flux = vertical flux x hop length)
    out["M"] = out["phi_s"] * (out["w"] - out["vdz_s"]) + out["phi_r"] * (out["vuz_r"] - out["vdz_r"])  # phi^i T^i
    return out
