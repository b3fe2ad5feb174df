"""Fits across runs: the creep rheology mu(Delta, I) (Fig. 3c), the splash-enhancement law (Eq. M4, Fig. 3d),
and the transport law (Eq. M1) with its collapse. Every fit is scipy ``curve_fit`` with 1-sigma parameter errors
from the covariance (scaled by the residuals unless absolute errors are given)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats
from scipy.optimize import curve_fit

from aeolian import paper

from .bed import bed_surface, with_bed_frame

# ---------------------------------------------------------------------- rheology
RHEOLOGY_FORM = "mu = A * I**alpha * Delta**(-beta)  (power-law fluctuation scaling, Kim & Kamrin 2020)"
PLAIN_FORM = "mu = A * I**alpha  (plain mu(I), the comparison)"


def rheology_points(prof: pd.DataFrame, z_bed: float | None = None, zmax: float = 0.0, pmin: float = 1e-3,
                    mu_max: float = paper.MU_SUBYIELD, zmin: float = -3.0) -> pd.DataFrame:
    """Local mu = tau_g^c / p_g^c, Delta = sqrt(T_xx / p_g^c), I = <dv_x/dz> / sqrt(p_g^c) in the bed (Fig. 3c
    caption; natural units rho_p = 1), for bins in [zmin, zmax) (bed coordinates) with p_g^c > pmin, I > 0 and
    0 < mu <= mu_max (subyield creep). Below zmin the creep of a short run is below the noise of <v_x>, and keeping
    only the bins where the noise made I > 0 would bias I. ``prof`` needs z, vx, pgk, pgc, tgc, Txx (a profile
    with contacts)."""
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
    ok = (out["z"] < zmax) & (out["z"] >= zmin) & (pc > pmin) & (out["I"] > 0) & (out["mu"] > 0) & (out["mu"] <= mu_max)
    ok &= np.isfinite(out[["mu", "Delta", "I"]]).all(axis=1) & (out["Delta"] > 0)
    return out[ok].reset_index(drop=True)


def _rheology_log(X, lnA, alpha, beta):
    lnI, lnD = X
    return lnA + alpha * lnI - beta * lnD


def fit_rheology(points: pd.DataFrame) -> dict:
    """Fit the creep rheology mu(Delta, I) of Fig. 3c to (mu, Delta, I) points of the bed, and plain mu(I) beside it.

    Form: mu = A I^alpha Delta^(-beta) (:data:`RHEOLOGY_FORM`), the power-law fluctuation scaling of Kim & Kamrin
    (PRL 125, 088002, 2020), which the paper cites for Fig. 3c: the stress ratio, rescaled by a power of the
    dimensionless granular temperature Theta = rho T / P (here Delta^2 = T_xx / p_g^c, rho_p = 1), collapses onto a
    power law of the inertial number across flow geometries, with no yield value mu_s, which creep below the yield
    point does not have (a Jop-type mu_s + ... law cannot give mu < mu_s at I > 0). Kinetic theory's mu ~ I /
    sqrt(Theta) is the case alpha = beta = 1; the exponents are fitted, not fixed (the published values were not
    at hand here). Fitted in logarithms by least squares (the points span decades of I).

    Returns
    -------
    dict
        A, alpha, beta and ``*_err`` (covariance scaled by the residuals); ``rms_ln_mu``, the rms of ln mu about
        the fit (the collapse measure); the plain mu = A I^alpha fit beside it (``A_plain``, ``alpha_plain``,
        ``rms_ln_mu_plain``), so that the gain of the fluctuation term is a number; ``npoints``.
    """
    if len(points) < 4:
        raise ValueError(f"rheology fit needs at least 4 bed points, got {len(points)}; use more runs or frames")
    X = (np.log(points["I"].to_numpy(float)), np.log(points["Delta"].to_numpy(float)))
    y = np.log(points["mu"].to_numpy(float))
    popt, pcov = curve_fit(_rheology_log, X, y, p0=(np.log(0.1), 0.1, 0.1))
    err = np.sqrt(np.diag(pcov))
    res = y - _rheology_log(X, *popt)
    (a1, a0), cov1 = np.polyfit(X[0], y, 1, cov=True)  # plain mu(I): ln mu = ln A + alpha ln I
    res1 = y - (a0 + a1 * X[0])
    return {"form": RHEOLOGY_FORM, "A": float(np.exp(popt[0])), "A_err": float(np.exp(popt[0]) * err[0]),
            "alpha": float(popt[1]), "alpha_err": float(err[1]), "beta": float(popt[2]), "beta_err": float(err[2]),
            "rms_ln_mu": float(np.sqrt(np.mean(res**2))), "plain_form": PLAIN_FORM,
            "A_plain": float(np.exp(a0)), "alpha_plain": float(a1), "alpha_plain_err": float(np.sqrt(cov1[0, 0])),
            "rms_ln_mu_plain": float(np.sqrt(np.mean(res1**2))), "npoints": int(len(points))}


def rheology_mu(I, Delta, A, alpha, beta):
    """mu(Delta, I) of :data:`RHEOLOGY_FORM`."""
    return A * np.asarray(I, float) ** alpha * np.asarray(Delta, float) ** (-beta)


# ---------------------------------------------------------------------- which runs count
#: the tail of a run's window (Q_tail) must keep this fraction of the run's Q: transport did not die out
TAIL_KEEP = 0.25


def sustained_transport(runs: pd.DataFrame) -> pd.Series:
    """The one rule for "sustained transport", used by every fit and figure: a run counts when its Q is
    significantly above zero by its own error (Q > 2 Q_err; a run without an error does not count) and its
    transport did not die out in the window (the mean over the window's tail, Q_tail, keeps at least TAIL_KEEP of
    Q; tables without Q_tail skip that test). A run whose transport died has no sheared bed (no Eq. S10 surface)
    and no point on the transport law."""
    q = pd.to_numeric(runs["Q"], errors="coerce")
    ok = q > 0
    if "Q_err" in runs.columns:
        e = pd.to_numeric(runs["Q_err"], errors="coerce")
        ok &= np.isfinite(e) & (q > 2 * e)
    if "Q_tail" in runs.columns:
        tail = pd.to_numeric(runs["Q_tail"], errors="coerce")
        ok &= ~(tail < TAIL_KEEP * q)  # NaN tail: not judged
    return ok.fillna(False).astype(bool)


def _spread(x: np.ndarray) -> float:
    """Half the 16-84 percentile range (the standard deviation of a normal spread, robust to a few outliers)."""
    x = x[np.isfinite(x)]
    if x.size < 10:
        return float("nan")
    lo, hi = np.percentile(x, [15.865, 84.135])
    return float(0.5 * (hi - lo))


def _constraint(names, values, errors, lower, upper) -> str:
    """'ok', or 'not constrained: ...' naming each parameter at a bound or with an error larger than its value."""
    bad = [f"{n} at its bound" for n, v, lo, hi in zip(names, values, lower, upper)
           if (np.isfinite(lo) and v <= lo + 1e-3 * max(abs(lo), 1e-9)) or
           (np.isfinite(hi) and v >= hi - 1e-3 * max(abs(hi), 1e-9))]
    bad += [f"{n} error > value" for n, v, e in zip(names, values, errors) if not (np.isfinite(e) and e < abs(v))]
    return "ok" if not bad else "not constrained: " + ", ".join(bad)


# ---------------------------------------------------------------------- splash enhancement, Eq. M4
_M4 = tuple(paper.SPLASH)  # (phi_stat, phi_f, tau_Y), the parameter order of paper.phi_surface
_M4_BOUNDS = ((0, 0, 1e-3), (1, 1, 10))  # lower, upper bounds of (phi_stat, phi_f, tau_Y) in the Eq. M4 fit


def fit_splash(taug0, phi0, phi0_err=None, taug0_err=None, p0=tuple(paper.SPLASH.values()), n_boot: int = 200,
               seed: int = 0) -> dict:
    """Fit Eq. M4 to phi(0) against tau_g(0) across runs, with bootstrap errors over the runs.

    Parameters
    ----------
    taug0, phi0 : arrays
        Per-run tau_g(0) and phi(0).
    phi0_err, taug0_err : arrays, optional
        Their errors (each run's block bootstrap). The central fit weighs phi(0) by phi0_err; each replicate
        redraws every run's phi(0) and tau_g(0) within their errors and draws the runs with replacement.

    Returns
    -------
    dict
        phi_stat, phi_f, tau_Y and ``*_err`` (half the 16-84 percentile range of the replicates), chi2_per_dof,
        nruns, ``status`` ("ok" or "not constrained: ..." when a parameter sits at a bound of the fit, its error
        exceeds its value, or tau_Y lies outside the range of tau_g(0) the runs span; then it is no measurement), converged (status ok), paper
        (:data:`aeolian.paper.SPLASH`).
    """
    x = np.asarray(taug0, float)
    y = np.asarray(phi0, float)
    sx = np.zeros_like(x) if taug0_err is None else np.nan_to_num(np.asarray(taug0_err, float))
    sy = None if phi0_err is None else np.asarray(phi0_err, float)
    ok = np.isfinite(x) & np.isfinite(y)
    if sy is not None:
        ok &= np.isfinite(sy) & (sy > 0)
    x, y, sx = x[ok], y[ok], sx[ok]
    sy = sy[ok] if sy is not None else None
    if x.size < 4:
        raise ValueError(f"Eq. M4 fit needs at least 4 runs with finite phi0 and taug0 (and phi0_err), got {x.size}")

    def fit(xx, yy, ss):
        return curve_fit(paper.phi_surface, xx, yy, p0=p0, sigma=ss, absolute_sigma=ss is not None, bounds=_M4_BOUNDS,
                         maxfev=20000)[0]

    popt = fit(x, y, sy)
    rng = np.random.default_rng(seed)
    reps = []
    for _ in range(int(n_boot)):
        i = rng.integers(0, x.size, x.size)
        xx = x[i] + rng.normal(0, 1, x.size) * sx[i]
        yy = y[i] + (rng.normal(0, 1, x.size) * sy[i] if sy is not None else 0.0)
        try:
            reps.append(fit(np.clip(xx, 0, None), yy, sy[i] if sy is not None else None))
        except (RuntimeError, ValueError):
            continue
    reps = np.array(reps).reshape(-1, 3)
    err = np.array([_spread(reps[:, j]) for j in range(3)])
    res = (y - paper.phi_surface(x, *popt)) / (sy if sy is not None else 1.0)
    status = _constraint(_M4, popt, err, *_M4_BOUNDS)
    if not x.min() <= popt[2] <= x.max():  # a step below the data or a saturation beyond them is not seen
        status = ("not constrained: " if status == "ok" else status + ", ") + "tau_Y outside the data's tau_g(0)"
    p_rise = _rise_significance(x, y, sy, popt)
    if p_rise > 0.05:  # phi(0) does not grow with tau_g(0) beyond its scatter: phi_f and tau_Y describe noise
        status = (("not constrained: " if status == "ok" else status + ", ")
                  + f"no significant rise of phi(0) over a constant (p = {p_rise:.2g})")
    if status != "ok":
        status += f" (tau_g(0) spans {x.min():.3g}..{x.max():.3g}; runs at higher tau are needed)"
    return {"equation": "M4", "phi_stat": float(popt[0]), "phi_stat_err": float(err[0]), "phi_f": float(popt[1]),
            "phi_f_err": float(err[1]), "tau_Y": float(popt[2]), "tau_Y_err": float(err[2]),
            "chi2_per_dof": float(np.sum(res**2) / max(x.size - 3, 1)), "nruns": int(x.size),
            "n_boot_ok": int(len(reps)), "p_rise": float(p_rise), "converged": status == "ok", "status": status,
            "paper": dict(paper.SPLASH)}


def _rise_significance(x, y, sy, popt) -> float:
    """p-value of Eq. M4 against a constant phi(0): chi-square difference with 2 degrees of freedom when phi(0) has
    errors, else the F-test of the residual sums of squares (nested least-squares models)."""
    res1 = y - paper.phi_surface(x, *popt)
    if sy is not None:
        w = 1.0 / sy**2
        c = np.sum(w * y) / np.sum(w)
        return float(stats.chi2.sf(np.sum(w * (y - c) ** 2) - np.sum(w * res1**2), 2))
    rss0, rss1, dof = np.sum((y - y.mean()) ** 2), np.sum(res1**2), max(x.size - 3, 1)
    if rss1 <= 0:
        return 0.0
    return float(stats.f.sf(((rss0 - rss1) / 2) / (rss1 / dof), 2, dof))


# ---------------------------------------------------------------------- transport law, Eq. M1
def fit_transport(runs: pd.DataFrame, group: tuple[str, ...] = ("s", "v_s"), n_boot: int = 200,
                  seed: int = 0) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per group of fixed (s, v_s, ...): tau_t and V of Eq. M1a from the Q(tau) of its sustained runs.

    Runs count by :func:`sustained_transport`. The fit weighs Q by Q_err (absolute); errors are half the 16-84
    percentile range of fits to replicates that redraw each run's Q within its error, times sqrt(chi2/dof) of the
    fit where that exceeds 1 (the runs scatter about Eq. M1a by more than their errors: single-run Q errors miss
    the part of Q that differs between seeds, docs/validation.md; ``chi2_dof`` is in the table). tau_t is bounded to
    [0, the group's smallest tau), V to > 0; a parameter at a bound or with an error above its value makes the
    group's ``status`` "not constrained: ...".

    Returns
    -------
    (fits, collapse)
        fits: one row per group with nruns, n_dropped (runs without sustained transport), tau_t, V and errors,
        chi2_dof (NaN without Q errors or with 2 runs or fewer), V_pred = 1.6 s^(1/3) (Eq. M1b), V_over_pred and its error, status. collapse: one row per counted run with
        x = 1.6 s^(1/3), y = Q / ((tau - tau_t)[1 + 7.6 (tau - tau_t)]) and y_err.
    """
    for c in ("tau", "Q", *group):
        if c not in runs.columns:
            raise ValueError(f"runs table lacks column {c!r} (has {list(runs.columns)}); collect runs with "
                             f"`aeolian analyze collect` from summaries that carry it")
    alive = sustained_transport(runs)
    fits, rows = [], []
    rng = np.random.default_rng(seed)
    for key, g_all in runs.groupby(list(group), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        g = g_all[alive.loc[g_all.index] & np.isfinite(g_all["tau"])]
        tau, Q = g["tau"].to_numpy(float), g["Q"].to_numpy(float)
        sig = g["Q_err"].to_numpy(float) if "Q_err" in g and len(g) and np.all(g["Q_err"] > 0) else None
        rec = dict(zip(group, key))
        rec.update(nruns=int(len(g)), n_dropped=int(len(g_all) - len(g)))
        if len(g) < 3:
            rec.update(tau_t=np.nan, tau_t_err=np.nan, V=np.nan, V_err=np.nan, chi2_dof=np.nan,
                       status=f"not fitted: {len(g)} runs with sustained transport (3 needed)")
        else:
            bounds = ([0.0, 0.0], [tau.min(), np.inf])

            def fit(q):
                slope, icpt = np.polyfit(tau, q, 1)
                t0 = min(max(-icpt / slope if slope > 0 else 0.5 * tau.min(), 0.01 * tau.min()), 0.99 * tau.min())
                return curve_fit(paper.transport_law, tau, q, p0=(t0, max(slope, 1e-3)), sigma=sig,
                                 absolute_sigma=sig is not None, bounds=bounds, maxfev=20000)[0]

            popt = fit(Q)
            reps = []
            for _ in range(int(n_boot) if sig is not None else 0):
                try:
                    reps.append(fit(Q + rng.normal(0, 1, Q.size) * sig))
                except (RuntimeError, ValueError):
                    continue
            reps = np.array(reps).reshape(-1, 2)
            chi2 = (float(np.sum(((Q - paper.transport_law(tau, *popt)) / sig) ** 2) / (len(g) - 2))
                    if sig is not None else np.nan)
            birge = np.sqrt(chi2) if chi2 > 1 else 1.0
            err = [birge * _spread(reps[:, 0]), birge * _spread(reps[:, 1])]
            rec.update(tau_t=float(popt[0]), tau_t_err=err[0], V=float(popt[1]), V_err=err[1], chi2_dof=chi2,
                       status=_constraint(("tau_t", "V"), popt, err, *bounds))
        s = float(rec.get("s", np.nan))
        rec["V_pred"] = float(paper.transport_velocity(s))  # Eq. M1b
        rec["V_over_pred"] = rec["V"] / rec["V_pred"]
        rec["V_over_pred_err"] = rec["V_err"] / rec["V_pred"]
        fits.append(rec)
        if np.isfinite(rec["tau_t"]):
            per_V = paper.transport_law(tau, rec["tau_t"], 1.0)  # Q / V of Eq. M1a
            y = Q / per_V
            for i, (_, r) in enumerate(g.iterrows()):
                row = {c: r[c] for c in g.columns if np.isscalar(r[c])}
                row.update(tau_t=rec["tau_t"], x=rec["V_pred"], y=float(y[i]),
                           y_err=float(sig[i] / per_V[i]) if sig is not None else np.nan)
                rows.append(row)
    return pd.DataFrame(fits), pd.DataFrame(rows)
