"""Bed observables from profiles: bed surface (Eq. S10), values at z = 0 (phi, tau_g), skin depth of creep, focal
point (Fig. 3a, b), and time-series statistics (block averaging, the steady-state start). Each function is one
estimator on one profile; their errors come from the time blocks (:mod:`analysis.observables`)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.ndimage import uniform_filter1d
from scipy.optimize import curve_fit
from scipy.signal import savgol_filter

from aeolian import paper
from aeolian.stats import mser_start


#: Eq. S10 estimator defaults (d): smoothing window of the derivative, search range above the dense-bed top
SMOOTH = 2.0
COARSE = 3.0  # window (d) of the first, coarse location of the Eq. S10 maximum
SEARCH_BELOW, SEARCH_ABOVE = 1.0, 5.0
DENSE_FRACTION = 0.5  # the dense-bed top: where phi, averaged over 1 d, falls below this fraction of the bed's


def _uniform(prof: pd.DataFrame) -> tuple[np.ndarray, float]:
    z = prof["z"].to_numpy(float)
    dz = np.diff(z)
    if z.size < 5 or not np.allclose(dz, dz[0], rtol=1e-6):
        raise ValueError("the bed-surface estimators need a profile on uniform bins (at least 5)")
    return z, float(dz[0])


def _odd_bins(width: float, dz: float, least: int = 3) -> int:
    n = max(least, int(round(width / dz)))
    return n + 1 - n % 2


def _filled(z: np.ndarray, y: np.ndarray) -> np.ndarray:
    """y with NaN bins (no grain visited) filled by linear interpolation (constant beyond the visited range)."""
    ok = np.isfinite(y)
    if ok.sum() < 2:
        raise ValueError("profile has fewer than 2 bins holding grains")
    return np.interp(z, z[ok], y[ok])


def production_factors(prof: pd.DataFrame, smooth: float = SMOOTH) -> tuple[np.ndarray, np.ndarray]:
    """The two factors of the production rate of kinetic fluctuation energy, p_g^k and d<v_x>/dz, on the profile's
    bins (Eqs. S10, S11).

    Both are taken on the full profile, before any selection of heights: d<v_x>/dz is the Savitzky-Golay
    derivative (quadratic, window ``smooth`` d, at least 5 bins) and p_g^k the same filter's smoothed value, so
    their product is a smooth estimate of the production rate whose bin-to-bin noise is averaged over the window.
    A derivative taken after masking bins would be one-sided at the mask's edge.
    """
    z, dz = _uniform(prof)
    n = _odd_bins(smooth, dz, least=5)
    vx = _filled(z, prof["vx"].to_numpy(float))
    pgk = np.nan_to_num(prof["pgk"].to_numpy(float))
    dvx = savgol_filter(vx, n, 2, deriv=1, delta=dz, mode="interp")
    return savgol_filter(pgk, n, 2, mode="interp"), dvx


def production_rate(prof: pd.DataFrame, smooth: float = SMOOTH) -> np.ndarray:
    """Production rate p_g^k d<v_x>/dz on the profile's bins, the product of :func:`production_factors`."""
    pgk, dvx = production_factors(prof, smooth)
    return pgk * dvx


def _bed_crossing(prof: pd.DataFrame, fraction: float) -> tuple[np.ndarray, float, np.ndarray, float, int]:
    """(z, dz, phi averaged over 1 d, fraction of its largest value, the highest bin at or above it)."""
    z, dz = _uniform(prof)
    phi = uniform_filter1d(np.nan_to_num(prof["phi"].to_numpy(float)), _odd_bins(1.0, dz), mode="nearest")
    level = fraction * float(np.max(phi))
    if not level > 0:
        raise ValueError("profile holds no grains")
    return z, dz, phi, level, int(np.nonzero(phi >= level)[0].max())


def dense_bed_top(prof: pd.DataFrame, fraction: float = DENSE_FRACTION) -> float:
    """Height (d) of the top of the dense bed: the highest bin whose phi, averaged over 1 d (the layering of a
    packed bed averages out), is at least ``fraction`` of the bed's volume fraction (the largest value of that
    average: the profile's grid reaches far above the bed, so a percentile of it would be the empty air's)."""
    z, _, _, _, k = _bed_crossing(prof, fraction)
    return float(z[k])


def bed_level(prof: pd.DataFrame, fraction: float = DENSE_FRACTION) -> float:
    """Height (d) of the bed level: where phi, averaged over 1 d, last falls through ``fraction`` of its largest
    value, interpolated linearly between the bins (so it moves smoothly with the bed, unlike :func:`dense_bed_top`,
    a bin, or the maximum of Eq. S10)."""
    z, dz, phi, level, k = _bed_crossing(prof, fraction)
    if k + 1 >= z.size:
        return float(z[k])
    return float(z[k] + dz * (phi[k] - level) / (phi[k] - phi[k + 1]))


def bed_surface_region(prof: pd.DataFrame, below: float = SEARCH_BELOW, above: float = SEARCH_ABOVE) -> tuple:
    """Heights (lo, hi) in which Eq. S10 is searched: from ``below`` d under to ``above`` d over the dense-bed top
    (:func:`dense_bed_top`). The rebound height lies where the packed bed gives way to the saltation layer; higher
    up the production rate of the sparse hop layer is noise (estimates of a few grain visits per bin)."""
    top = dense_bed_top(prof)
    return top - below, top + above


def bed_surface(prof: pd.DataFrame, smooth: float = SMOOTH, region: tuple | None = None,
                coarse: float = COARSE) -> float:
    """Height z (d) where p_g^k d<v_x>/dz is maximal (Eq. S10): the rebound height, z = 0 of the bed frame.

    Parameters
    ----------
    prof : DataFrame
        A profile on uniform bins (columns z, phi, vx, pgk; :meth:`aeolian.profiles.ProfileAccumulator.profiles`).
    smooth : float
        Window (d) of the smoothed production rate (:func:`production_factors`).
    region : (lo, hi), optional
        Heights searched; default :func:`bed_surface_region`.
    coarse : float
        Window (d) of the first pass.

    Returns
    -------
    float
        Two passes: the maximum of the production rate smoothed over ``coarse`` d in the region (a spike of a few
        noisy bins in the sparse hop layer is averaged away, the broad production peak of the surface layer is
        not), then the maximum of the production rate smoothed over ``smooth`` d within ``coarse``/2 of it,
        refined by the vertex of the parabola through its three bins (:func:`aeolian.paper.rebound_height`). Its
        error comes from the time blocks (:mod:`analysis.observables`).
    """
    z, _ = _uniform(prof)
    lo, hi = bed_surface_region(prof) if region is None else region
    rough = production_rate(prof, coarse)
    k0 = int(np.argmax(np.where((z >= lo) & (z <= hi), rough, -np.inf)))
    inside = (z >= max(lo, z[k0] - coarse / 2)) & (z <= min(hi, z[k0] + coarse / 2))
    if inside.sum() < 3:
        raise ValueError(f"bed surface: fewer than 3 bins in the search range [{lo:.3g}, {hi:.3g}]")
    return paper.rebound_height(z, *production_factors(prof, smooth), where=inside)  # Eq. S10


def value_at(prof: pd.DataFrame, column: str, z0: float) -> float:
    """Linear interpolation of ``column`` at height z0 (d), ignoring NaN bins."""
    z = prof["z"].to_numpy(float)
    y = prof[column].to_numpy(float)
    ok = np.isfinite(y)
    return float(np.interp(z0, z[ok], y[ok])) if ok.any() else float("nan")


def drag_stress(prof: pd.DataFrame) -> np.ndarray:
    """Grain-borne shear stress tau_g(z) on the bin centres from the drag density f_x (column ``fx``):
    in steady state d tau_g/dz = -f_x, so tau_g(z) = integral of f_x from z to the top (the streamwise momentum the
    grains above z take from the wind per unit bed area, handed down through collisions and contacts)."""
    fx = prof["fx"].to_numpy(float) if "fx" in prof else np.full(len(prof), np.nan)
    if not np.isfinite(fx).any():
        raise ValueError("profile has no drag density (column fx): the run was not given per-grain forces")
    w = np.nan_to_num(fx) * (prof["z_hi"] - prof["z_lo"]).to_numpy(float)
    above = np.cumsum(w[::-1])[::-1] - w  # bins wholly above each bin
    return above + 0.5 * w  # the upper half of the bin itself


def surface_stress(prof: pd.DataFrame, z0: float) -> tuple[float, str]:
    """tau_g at height z0 (d) and where it comes from: the drag integral above z0 (:func:`drag_stress`) when the
    profile has forces; else tau_g^k + tau_g^c (Eqs. S6, S8) when it has contact stresses; else the kinetic part
    tau_g^k alone, a lower bound (named so in the source)."""
    if "fx" in prof and np.isfinite(prof["fx"]).any():
        z = prof["z"].to_numpy(float)
        return float(np.interp(z0, z, drag_stress(prof))), "drag above z = 0 (d tau_g/dz = -f_x)"
    if "tg" in prof and np.isfinite(prof["tg"]).any():
        return value_at(prof, "tg", z0), "tau_g^k + tau_g^c at z = 0 (Eqs. S6, S8)"
    return value_at(prof, "tgk", z0), "tau_g^k at z = 0 only (no contacts, no drag): a lower bound"


def with_bed_frame(prof: pd.DataFrame, z_bed: float, smooth: float = SMOOTH) -> pd.DataFrame:
    """Copy of ``prof`` with heights (z, z_lo, z_hi) measured from the bed surface (z - z_bed), z_abs the absolute
    height, and dvxdz = d<v_x>/dz (the Savitzky-Golay derivative of :func:`production_rate`, window ``smooth`` d;
    NaN in bins no grain visited)."""
    out = prof.copy()
    out["z_abs"] = out["z"]
    for c in ("z", "z_lo", "z_hi"):
        if c in out:
            out[c] = out[c] - z_bed
    vx = out["vx"].to_numpy(float)
    z, dz = _uniform(prof)
    d = savgol_filter(_filled(z, vx), _odd_bins(smooth, dz, least=5), 2, deriv=1, delta=dz, mode="interp")
    out["dvxdz"] = np.where(np.isfinite(vx), d, np.nan)
    return out


SKIN_WINDOW = (-2.5, -0.5)  # bed heights (z = 0 at the Eq. S10 surface) of the skin-depth fit


def skin_depth(prof: pd.DataFrame, zlo: float = SKIN_WINDOW[0], zhi: float = SKIN_WINDOW[1],
               vmin: float = 0.0) -> dict:
    """Skin depth lambda (d) of the creep profile <v_x>(z) = v_0 exp(z/lambda) below the surface (Fig. 3a).

    ``prof`` in bed coordinates (z = 0 at the surface). Fitted by least squares of ln<v_x> against z over bins in
    [zlo, zhi] with <v_x> > vmin (scipy curve_fit). The default window stays 0.5 d below z = 0, where <v_x> turns
    over into the saltation layer, and above z = -2.5, where the creep of a short run sinks into the noise of
    <v_x>. Returns lambda, v0, npoints, the window (skin_zlo, skin_zhi) and lambda_fit_err (the covariance error,
    which ignores the correlation of neighbouring bins; the run's error is the bootstrap over time blocks).
    """
    z = prof["z"].to_numpy(float)
    vx = prof["vx"].to_numpy(float)
    sel = (z >= zlo) & (z <= zhi) & np.isfinite(vx) & (vx > max(vmin, 0.0))
    if sel.sum() < 3:
        raise ValueError(f"skin depth: fewer than 3 bins with <v_x> > 0 in z in [{zlo}, {zhi}]; widen the window or "
                         f"average more frames")
    zz, ly = z[sel], np.log(vx[sel])
    (a, b), cov = curve_fit(lambda x, a, b: a + b * x, zz, ly, p0=(ly.max(), 1.0))
    lam = 1.0 / b
    lam_err = float(np.sqrt(cov[1, 1]) / b**2) if np.all(np.isfinite(cov)) else float("nan")
    return {"lambda": float(lam), "lambda_fit_err": lam_err, "v0": float(np.exp(a)), "npoints": int(sel.sum()),
            "skin_zlo": float(zlo), "skin_zhi": float(zhi)}


FOCAL_WINDOW = (-3.0, 0.0)  # bed heights searched for the focal point of Fig. 3b


def smoothed_phi(prof: pd.DataFrame, grid: np.ndarray, smooth: float = 1.0) -> np.ndarray:
    """phi(z) averaged over ``smooth`` d (the layering of a packed bed averages out), at heights ``grid``."""
    z, dz = _uniform(prof)
    phi = uniform_filter1d(np.nan_to_num(prof["phi"].to_numpy(float)), _odd_bins(smooth, dz), mode="nearest")
    return np.interp(grid, z, phi)


def focal_point(profiles: list[pd.DataFrame], zlo: float = FOCAL_WINDOW[0], zhi: float = FOCAL_WINDOW[1],
                dz: float = 0.05) -> dict:
    """Focal point of the phi(z) profiles of runs at different tau (Fig. 3b): their common crossing.

    Parameters
    ----------
    profiles : list of DataFrame
        Profiles in bed coordinates (z = 0 at each run's Eq. S10 surface), at least 2 runs.
    zlo, zhi : float
        Bed heights searched.
    dz : float
        Grid step (d) of the search.

    Returns
    -------
    dict
        ``z_f``, the median height of the pairwise crossings of the runs' :func:`smoothed_phi` in the window
        (``n_cross`` of them); ``phi_f``, the mean phi there; ``cv_f``, the spread of phi across runs relative to
        its mean there; ``z_cv``, the height of the smallest relative spread (a second reading, which in a packed
        bed where every run has phi_b sinks to the window's bottom); ``focal_at_edge`` when no pair crosses in
        the window (z_f is then z_cv); ``nruns``.
    """
    if len(profiles) < 2:
        raise ValueError("a focal point needs phi(z) profiles of at least 2 runs")
    grid = np.arange(zlo, zhi + 1e-12, dz)
    phis = np.array([smoothed_phi(p, grid) for p in profiles])
    mean = phis.mean(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        cv = phis.std(axis=0, ddof=1) / mean
    cv = np.where(mean > 0, cv, np.inf)
    k = int(np.argmin(cv))
    cross = []
    for i in range(len(phis)):
        for j in range(i + 1, len(phis)):
            d = phis[i] - phis[j]
            for m in np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0)[0]:
                cross.append(grid[m] + dz * d[m] / (d[m] - d[m + 1]))
    if cross:  # the common crossing: the median of the pairwise crossings
        zc = float(np.median(cross))
        kc = int(np.argmin(np.abs(grid - zc)))
        return {"z_f": zc, "phi_f": float(mean[kc]), "cv_f": float(cv[kc]), "z_cv": float(grid[k]),
                "n_cross": len(cross), "focal_at_edge": False, "nruns": len(profiles),
                "focal_zlo": float(zlo), "focal_zhi": float(zhi)}
    return {"z_f": float(grid[k]), "phi_f": float(mean[k]), "cv_f": float(cv[k]), "z_cv": float(grid[k]),
            "n_cross": 0, "focal_at_edge": True, "nruns": len(profiles), "focal_zlo": float(zlo),
            "focal_zhi": float(zhi)}


# ---------------------------------------------------------------------- time series statistics
def block_average(x, min_blocks: int = 8) -> dict:
    """Mean of a correlated time series and its standard error by block averaging (Flyvbjerg & Petersen 1989):
    the error of block means for block lengths 1, 2, 4, ...; the estimate is the largest error among block lengths
    that leave at least ``min_blocks`` blocks (the plateau, conservatively)."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    n = x.size
    if n < 2:
        raise ValueError(f"block average needs at least 2 samples of the time series, got {n}")
    mean = float(x.mean())
    errs = []
    b = 1
    while n // b >= min_blocks or b == 1:
        nb = n // b
        if nb < 2:
            break
        m = x[: nb * b].reshape(nb, b).mean(axis=1)
        errs.append((b, float(m.std(ddof=1) / np.sqrt(nb))))
        b *= 2
    err = max(e for _, e in errs)
    return {"mean": mean, "err": err, "n": int(n), "block_lengths": [b for b, _ in errs],
            "block_errors": [e for _, e in errs]}


# The MSER-5 truncation rule (White 1997): one implementation, in aeolian.stats, which the run record's
# steady-state rule uses too.
steady_state_start = mser_start
