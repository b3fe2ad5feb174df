"""Per-run observables with errors, for ``analysis.run.summarize_run``: each function takes a run's profile (and its
time blocks) and returns a flat dict of values and ``*_err`` (block bootstrap over time, :mod:`analysis.bootstrap`).
Without time blocks the values come without errors (NaN), and ``errors`` says why. Q(t) and its error are the run
record's (:func:`aeolian.dem.record.series_statistics`)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from aeolian import paper

from .bed import (COARSE, SKIN_WINDOW, bed_level, bed_surface, bed_surface_region, skin_depth, surface_stress,
                  value_at, with_bed_frame)
from .bootstrap import N_BOOT, TimeBlocks, moving_block_weights

#: the tail of the steady window whose mean transport rate tells whether transport died out
TAIL_FRACTION = 0.2
#: the drift (in errors) of the bed level between the halves of a window above which the bed is not steady
DRIFT_PULL = 3.0


def block_length(tau_int: float, block_time: float) -> int:
    """Consecutive blocks per bootstrap draw: enough to span two integrated autocorrelation times of Q."""
    if not (math.isfinite(tau_int) and block_time > 0):
        return 1
    return max(1, int(math.ceil(2.0 * tau_int / block_time - 1e-9)))


def bed_statistics(prof: pd.DataFrame, skin_window: tuple = SKIN_WINDOW, region: tuple | None = None) -> dict:
    """The bed observables of one profile (absolute heights), as plain numbers.

    z_bed (Eq. S10, :func:`analysis.bed.bed_surface`, searched in ``region``, default
    :func:`analysis.bed.bed_surface_region`), phi0 = phi(0) (Eq. S4), taug0 = tau_g(0)
    (:func:`analysis.bed.surface_stress`), vx0 = <v_x>(0), lambda and v0 of the creep profile (Fig. 3a,
    :func:`analysis.bed.skin_depth`; NaN if that fit fails) and Q_profile = sum phi <v_x> dz (Eq. S5).
    Raises ValueError if the profile has no Eq. S10 surface.
    """
    zb = bed_surface(prof, region=region)
    bed = with_bed_frame(prof, zb)
    tg0, _ = surface_stress(bed, 0.0)
    out = {"z_bed": zb, "phi0": value_at(bed, "phi", 0.0), "taug0": tg0, "vx0": value_at(bed, "vx", 0.0)}
    try:
        sk = skin_depth(bed, *skin_window)
        out.update({"lambda": sk["lambda"], "v0": sk["v0"]})
    except (ValueError, RuntimeError):
        out.update({"lambda": float("nan"), "v0": float("nan")})
    out["Q_profile"] = paper.transport_rate(prof["q"], prof["z_hi"] - prof["z_lo"])  # Eq. S5
    return out


def bed_observables(prof: pd.DataFrame, blocks: TimeBlocks | None = None, *, skin_window: tuple = SKIN_WINDOW,
                    tau_int: float = float("nan"), n_boot: int = N_BOOT, seed: int = 0) -> dict:
    """:func:`bed_statistics` of the run's profile with block-bootstrap errors over its time blocks.

    Returns z_bed, phi0, taug0, vx0, lambda, v0, Q_profile and their ``*_err``; the Eq. S10 search range
    (z_bed_lo, z_bed_hi) and ``z_bed_at_edge`` (the maximum sits within one bin of it: the range, not the
    profile, fixed it); taug0_source; the skin-depth window (skin_zlo, skin_zhi); the bootstrap's n_blocks,
    block_length, boot_ok; ``errors``, how the errors were had. Raises ValueError without an Eq. S10 surface.
    """
    central = bed_statistics(prof, skin_window)
    out = dict(central)
    lo, hi = bed_surface_region(prof)
    dz = float(prof["z"].diff().iloc[1])
    out.update(z_bed_lo=lo, z_bed_hi=hi, z_bed_at_edge=bool(central["z_bed"] < lo + dz or central["z_bed"] > hi - dz),
               taug0_source=surface_stress(with_bed_frame(prof, central["z_bed"]), 0.0)[1],
               skin_zlo=float(skin_window[0]), skin_zhi=float(skin_window[1]))
    if blocks is None or len(blocks) < 2:
        out.update({f"{k}_err": float("nan") for k in central})
        out["errors"] = "none: the run has no time blocks (profile_blocks.csv)"
        return out
    L = block_length(tau_int, blocks.duration / len(blocks))
    # A replicate searches Eq. S10 within COARSE/2 of the run's maximum: its error is how far that maximum moves.
    # Searched over the whole range, a replicate that repeats a few noisy blocks finds the hop layer's production
    # at the range's top instead, which the seeds' own surfaces never do (docs/validation.md, error bars).
    local = (max(lo, central["z_bed"] - COARSE / 2), min(hi, central["z_bed"] + COARSE / 2))
    # lambda's error from the core of its replicates: a replicate's surface one bin off slides the fit window into
    # the turnover to saltation and 1/slope into a tail the seeds do not show (docs/validation.md, error bars)
    boot = blocks.bootstrap(lambda p: bed_statistics(p, skin_window, local), block_length=L, n_boot=n_boot,
                            seed=seed, robust=("lambda",))
    out.update({f"{k}_err": boot[f"{k}_err"] for k in central})
    out.update(n_blocks=boot["n_blocks"], block_length=boot["block_length"], boot_ok=boot["boot_ok"],
               errors=f"block bootstrap over {boot['n_blocks']} time blocks, {L} per draw, {n_boot} replicates")
    out.update(bed_drift(blocks, L))
    return out


def bed_drift(blocks: TimeBlocks, block_length: int = 1) -> dict:
    """Does the bed move over the window? A drift test on the bed level of each time block.

    The record finds the steady state on Q(t) (MSER-5); the bed can still move after Q has settled (it dilates
    near the threshold and erodes in a strong wind, slower than Q relaxes). The bed level of a block is
    :func:`analysis.bed.bed_level` (smooth in the data, unlike the maximum of Eq. S10, so one block gives it); the
    drift is the mean level of the second half of the blocks minus that of the first, its error from the scatter
    of the levels within each half (the drift itself does not enter it), times sqrt(block_length) for the
    correlation of neighbouring blocks. Returns ``bed_level_drift``, ``bed_level_drift_err``,
    ``bed_level_drift_pull``, ``bed_steady`` (|pull| <= :data:`DRIFT_PULL`) and ``bed_drift`` (what moved, or
    ""); empty with fewer than 6 blocks.
    """
    n = len(blocks)
    if n < 6:
        return {}
    levels = np.array([bed_level(blocks.take([i]).profile()) for i in range(n)])
    first, second = levels[: n // 2], levels[n // 2:]
    drift = float(second.mean() - first.mean())
    err = float(np.sqrt(max(block_length, 1) * (first.var(ddof=1) / first.size + second.var(ddof=1) / second.size)))
    pull = drift / err if err > 0 else float("nan")
    steady = not abs(pull) > DRIFT_PULL
    return {"bed_level_drift": drift, "bed_level_drift_err": err, "bed_level_drift_pull": pull,
            "bed_steady": steady,
            "bed_drift": "" if steady else (f"the bed level moved by {drift:+.3g} ± {err:.2g} d between the halves "
                                            f"of the window ({pull:+.1f} errors)")}


def read_blocks(path) -> TimeBlocks | None:
    """The time blocks of ``profile_blocks.csv`` (None if the file does not exist)."""
    from pathlib import Path

    path = Path(path)
    return TimeBlocks(pd.read_csv(path)) if path.exists() else None


def focal_observables(profiles: list[pd.DataFrame], blocks: list[TimeBlocks | None] | None = None, *,
                      n_boot: int = N_BOOT, seed: int = 0) -> dict:
    """Focal point of Fig. 3b (:func:`analysis.bed.focal_point`) of runs at different tau, with errors.

    ``profiles``: the runs' profiles in absolute heights (each is put in its bed frame by Eq. S10 here).
    ``blocks``: their time blocks; each bootstrap replicate resamples every run's blocks independently and
    recomputes the bed surfaces and the focal point. Returns z_f, phi_f, cv_f, z_cv and ``*_err``,
    focal_at_edge, nruns, errors; z_f is compared with -lambda by the caller (the paper: z_f ~ -lambda, phi_f ~
    0.1)."""
    from .bed import focal_point

    def stat(profs):
        fp = focal_point([with_bed_frame(p, bed_surface(p)) for p in profs])
        return {k: fp[k] for k in ("z_f", "phi_f", "cv_f", "z_cv")}, fp

    central, fp = stat(profiles)
    out = dict(central, focal_at_edge=fp["focal_at_edge"], n_cross=fp["n_cross"], nruns=fp["nruns"],
               focal_zlo=fp["focal_zlo"], focal_zhi=fp["focal_zhi"])
    if not blocks or any(b is None or len(b) < 2 for b in blocks):
        out.update({f"{k}_err": float("nan") for k in central})
        out["errors"] = "none: not every run has time blocks"
        return out
    rng = np.random.default_rng(seed)
    reps = []
    for _ in range(int(n_boot)):
        try:
            reps.append(stat([b.profile(moving_block_weights(len(b), 1, rng)) for b in blocks])[0])
        except ValueError:
            continue
    for k in central:
        x = np.array([r[k] for r in reps], float)
        x = x[np.isfinite(x)]
        lo, hi = np.percentile(x, [15.865, 84.135]) if x.size >= 10 else (np.nan, np.nan)
        out[f"{k}_err"] = float(0.5 * (hi - lo))
    out["errors"] = f"bootstrap over each run's time blocks, {len(reps)} of {n_boot} replicates"
    return out


def combine_runs(values, errors, max_chi2: float = 2.0) -> dict:
    """One number for an observable measured in several runs (e.g. lambda of the Fig. 3 runs).

    The error-weighted mean and its error when the runs agree within their errors (chi^2 per degree of freedom
    at most ``max_chi2``); when they do not (the observable depends on the runs' tau), the mean has no meaning and
    ``consistent`` is False: quote the range (lo, hi) instead. Runs without a finite positive error are left out.
    Returns mean, err, chi2_dof, consistent, lo, hi, n.
    """
    v, e = np.asarray(values, float), np.asarray(errors, float)
    ok = np.isfinite(v) & np.isfinite(e) & (e > 0)
    v, e = v[ok], e[ok]
    if v.size == 0:
        nan = float("nan")
        return {"mean": nan, "err": nan, "chi2_dof": nan, "consistent": False, "lo": nan, "hi": nan, "n": 0}
    w = 1.0 / e**2
    mean = float(np.sum(w * v) / np.sum(w))
    chi2 = float(np.sum(w * (v - mean) ** 2) / (v.size - 1)) if v.size > 1 else 0.0
    return {"mean": mean, "err": float(1.0 / np.sqrt(np.sum(w))), "chi2_dof": chi2, "consistent": chi2 <= max_chi2,
            "lo": float(v.min()), "hi": float(v.max()), "n": int(v.size)}
