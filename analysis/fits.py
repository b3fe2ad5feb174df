"""Fits across runs: the creep rheology mu(Delta, I) (Fig. 3c), the splash-enhancement law (Eq. M4, Fig. 3d),
and the transport law (Eq. M1) with its collapse. Every fit is scipy ``curve_fit`` with 1-sigma parameter errors
from the covariance (scaled by the residuals unless absolute errors are given)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.optimize import curve_fit

from .bed import bed_surface, with_bed_frame

# ---------------------------------------------------------------------- rheology
RHEOLOGY_FORM = "mu = A * I**alpha * Delta**(-beta)  (power-law fluctuation scaling, Kim & Kamrin 2020)"


def rheology_points(prof: pd.DataFrame, z_bed: float | None = None, zmax: float = 0.0, pmin: float = 1e-3,
                    mu_max: float = 0.3) -> pd.DataFrame:
    """Local mu = tau_g^c / p_g^c, Delta = sqrt(T_xx / p_g^c), I = <dv_x/dz> / sqrt(p_g^c) in the bed (Fig. 3c
    caption; natural units rho_p = 1), for bins below ``zmax`` (bed coordinates) with p_g^c > pmin, I > 0 and
    0 < mu <= mu_max (subyield creep). ``prof`` needs z, vx, pgk, pgc, tgc, Txx (a profile with contacts)."""
    if prof["pgc"].isna().all():
        raise ValueError("rheology needs contact stresses: compute the profile with a contacts dump (--contacts)")
    zb = bed_surface(prof) if z_bed is None else z_bed
    p = with_bed_frame(prof, zb)
    pc = p["pgc"].to_numpy(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = pd.DataFrame({
            "z": p["z"], "mu": p["tgc"] / p["pgc"],
            "Delta": np.sqrt(p["Txx"] / p["pgc"]), "I": p["dvxdz"] / np.sqrt(p["pgc"]), "pgc": pc,
        })
    ok = (out["z"] < zmax) & (pc > pmin) & (out["I"] > 0) & (out["mu"] > 0) & (out["mu"] <= mu_max)
    ok &= np.isfinite(out[["mu", "Delta", "I"]]).all(axis=1) & (out["Delta"] > 0)
    return out[ok].reset_index(drop=True)


def _rheology_log(X, lnA, alpha, beta):
    lnI, lnD = X
    return lnA + alpha * lnI - beta * lnD


def fit_rheology(points: pd.DataFrame) -> dict:
    """Fit :data:`RHEOLOGY_FORM` to (mu, Delta, I) points, in logarithms (the points span decades of I).
    Returns A, alpha, beta with errors, the rms residual of ln mu and the number of points."""
    if len(points) < 4:
        raise ValueError(f"rheology fit needs at least 4 bed points, got {len(points)}; use more runs or frames")
    X = (np.log(points["I"].to_numpy(float)), np.log(points["Delta"].to_numpy(float)))
    y = np.log(points["mu"].to_numpy(float))
    popt, pcov = curve_fit(_rheology_log, X, y, p0=(np.log(0.1), 0.1, 0.1))
    err = np.sqrt(np.diag(pcov))
    res = y - _rheology_log(X, *popt)
    return {"form": RHEOLOGY_FORM, "A": float(np.exp(popt[0])), "A_err": float(np.exp(popt[0]) * err[0]),
            "alpha": float(popt[1]), "alpha_err": float(err[1]), "beta": float(popt[2]), "beta_err": float(err[2]),
            "rms_ln_mu": float(np.sqrt(np.mean(res**2))), "npoints": int(len(points))}


def rheology_mu(I, Delta, A, alpha, beta):
    """mu(Delta, I) of :data:`RHEOLOGY_FORM`."""
    return A * np.asarray(I, float) ** alpha * np.asarray(Delta, float) ** (-beta)


# ---------------------------------------------------------------------- splash enhancement, Eq. M4
def sustained_transport(runs: pd.DataFrame) -> pd.Series:
    """Runs whose transport was sustained: Q > 0 and, with a Q_err column, Q > 2 Q_err. A run whose transport died
    has no sheared bed (no Eq. S10 surface) and no transport-law point; the fits and figures leave it out."""
    q = runs["Q"]
    return (q > 0) & (q > 2 * runs["Q_err"]) if "Q_err" in runs.columns else q > 0


def splash_law(taug0, phi_stat, phi_f, tau_Y):
    """phi(0) = phi_stat(0) + phi_f [1 - exp(-tau_g(0)/tau_Y)]  (Eq. M4)."""
    return phi_stat + phi_f * (1.0 - np.exp(-np.asarray(taug0, float) / tau_Y))


def fit_splash(taug0, phi0, phi0_err=None, p0=(3e-3, 0.1, 0.17)) -> dict:
    """Fit Eq. M4 to phi(0) against tau_g(0) across runs: phi_stat, phi_f, tau_Y with 1-sigma errors
    (absolute if ``phi0_err`` is given, else scaled by the scatter). Paper: 3e-3, 0.1, 0.17."""
    x = np.asarray(taug0, float)
    y = np.asarray(phi0, float)
    ok = np.isfinite(x) & np.isfinite(y)
    sig = None
    if phi0_err is not None:
        sig = np.asarray(phi0_err, float)
        ok &= np.isfinite(sig) & (sig > 0)
        sig = sig[ok]
    x, y = x[ok], y[ok]
    if x.size < 4:
        raise ValueError(f"Eq. M4 fit needs at least 4 runs with finite phi0 and taug0, got {x.size}")
    popt, pcov = curve_fit(splash_law, x, y, p0=p0, sigma=sig, absolute_sigma=sig is not None,
                           bounds=_M4_BOUNDS, maxfev=20000)
    err = np.sqrt(np.diag(pcov))
    res = (y - splash_law(x, *popt)) / (sig if sig is not None else 1.0)
    # The data constrain Eq. M4 only if tau_g(0) spans tau_Y: otherwise phi_f and tau_Y trade off (the fit runs to
    # a bound with errors larger than the values). Such a fit is returned, but flagged, so nobody draws it as a law.
    at_bound = [n for n, v, lo, hi in zip(_M4, popt, *_M4_BOUNDS) if v <= lo * 1.001 or v >= hi * 0.999]
    loose = [n for n, v, e in zip(_M4, popt, err) if not (np.isfinite(e) and e < abs(v))]
    status = "ok" if not (at_bound or loose) else (
        "unconstrained: " + ", ".join(f"{n} at its bound" for n in at_bound)
        + ("; " if at_bound and loose else "") + ", ".join(f"{n} error > value" for n in loose)
        + f" (tau_g(0) spans {x.min():.3g}..{x.max():.3g}; runs at higher tau are needed)")
    return {"equation": "M4", "phi_stat": float(popt[0]), "phi_stat_err": float(err[0]), "phi_f": float(popt[1]),
            "phi_f_err": float(err[1]), "tau_Y": float(popt[2]), "tau_Y_err": float(err[2]),
            "chi2_per_dof": float(np.sum(res**2) / max(x.size - 3, 1)), "nruns": int(x.size),
            "converged": status == "ok", "status": status,
            "paper": {"phi_stat": 3e-3, "phi_f": 0.1, "tau_Y": 0.17}}


_M4 = ("phi_stat", "phi_f", "tau_Y")
_M4_BOUNDS = ((0, 0, 1e-6), (1, 1, 10))  # lower, upper bounds of (phi_stat, phi_f, tau_Y) in the Eq. M4 fit


# ---------------------------------------------------------------------- transport law, Eq. M1
def transport_law(tau, tau_t, V):
    """Q = (tau - tau_t)[1 + 7.6 (tau - tau_t)] V  (Eq. M1a)."""
    e = np.asarray(tau, float) - tau_t
    return e * (1.0 + 7.6 * e) * V


def fit_transport(runs: pd.DataFrame, group: tuple[str, ...] = ("s", "vs")) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per group of fixed (s, v_s): fit tau_t and V of Eq. M1a to Q(tau) (errors Q_err if present).
    Returns (fits: one row per group with tau_t, V, errors, V_pred = 1.6 s^(1/3) (Eq. M1b), ratio V/V_pred;
    collapse: one row per run with x = 1.6 s^(1/3) and y = Q / ((tau - tau_t)[1 + 7.6 (tau - tau_t)]))."""
    for c in ("tau", "Q", *group):
        if c not in runs.columns:
            raise ValueError(f"runs table lacks column {c!r} (has {list(runs.columns)}); collect runs with "
                             f"`aeolian analyze collect` from summaries that carry it")
    fits, rows = [], []
    for key, g in runs.groupby(list(group), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        g = g[np.isfinite(g["tau"]) & np.isfinite(g["Q"]) & (g["Q"] > 0)]
        tau, Q = g["tau"].to_numpy(float), g["Q"].to_numpy(float)
        sig = g["Q_err"].to_numpy(float) if "Q_err" in g and np.all(g["Q_err"] > 0) else None
        rec = dict(zip(group, key))
        rec["nruns"] = int(len(g))
        if len(g) < 3:
            rec.update(tau_t=np.nan, tau_t_err=np.nan, V=np.nan, V_err=np.nan)
        else:
            slope, icpt = np.polyfit(tau, Q, 1)
            p0 = (min(-icpt / slope if slope > 0 else 0.5 * tau.min(), 0.99 * tau.min()), max(slope, 1e-3))
            popt, pcov = curve_fit(transport_law, tau, Q, p0=p0, sigma=sig, absolute_sigma=sig is not None,
                                   bounds=([-np.inf, 0], [tau.min(), np.inf]), maxfev=20000)
            err = np.sqrt(np.diag(pcov))
            rec.update(tau_t=float(popt[0]), tau_t_err=float(err[0]), V=float(popt[1]), V_err=float(err[1]))
        s = float(rec.get("s", np.nan))
        rec["V_pred"] = 1.6 * s ** (1 / 3)  # Eq. M1b
        rec["V_over_pred"] = rec["V"] / rec["V_pred"]
        fits.append(rec)
        if np.isfinite(rec["tau_t"]):
            e = tau - rec["tau_t"]
            y = Q / (e * (1 + 7.6 * e))
            for i, (_, r) in enumerate(g.iterrows()):
                row = {c: r[c] for c in g.columns if np.isscalar(r[c])}
                row.update(tau_t=rec["tau_t"], x=rec["V_pred"], y=float(y[i]),
                           y_err=float(sig[i] / (e[i] * (1 + 7.6 * e[i]))) if sig is not None else np.nan)
                rows.append(row)
    return pd.DataFrame(fits), pd.DataFrame(rows)
