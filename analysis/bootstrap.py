"""Block bootstrap over time: errors of per-run observables that honour the time correlation of a run.

A run's steady window is cut into time blocks (``profile_blocks.csv`` of the runner, or
:meth:`aeolian.profiles.ProfileAccumulator.block_profiles`, or blocks of the Q(t) series). A bootstrap replicate
resamples the blocks with replacement, as runs of ``block_length`` consecutive blocks (the moving-block bootstrap,
Kuensch 1989, so correlations shorter than a run of blocks are kept), merges the drawn blocks into one profile and
recomputes the estimator on it. The error is the spread of the replicates.

:func:`block_bootstrap` knows nothing about profiles (a statistic of block weights), so it can move to
``aeolian.stats`` as it is.
"""

from __future__ import annotations

import copy
from typing import Callable

import numpy as np
import pandas as pd

from aeolian.profiles import BLOCK_COLUMNS, ProfileAccumulator

#: replicates of every bootstrap unless told otherwise
N_BOOT = 200


def moving_block_weights(n: int, block_length: int, rng: np.random.Generator) -> np.ndarray:
    """Weights (how often each of ``n`` blocks is drawn) of one moving-block bootstrap replicate.

    Runs of ``block_length`` consecutive blocks start at uniform positions in [0, n - block_length]; runs are
    drawn until n blocks are taken (the last run cut to fit).
    """
    L = int(min(max(block_length, 1), n))
    w = np.zeros(n)
    taken = 0
    while taken < n:
        s = int(rng.integers(0, n - L + 1))
        m = min(L, n - taken)
        w[s:s + m] += 1.0
        taken += m
    return w


def block_bootstrap(statistic: Callable[[np.ndarray], dict], n_blocks: int, *, block_length: int = 1,
                    n_boot: int = N_BOOT, seed: int | None = 0, min_ok: float = 0.8, robust: tuple = ()) -> dict:
    """Values and bootstrap errors of a dict-valued statistic of ``n_blocks`` time blocks.

    Parameters
    ----------
    statistic : callable
        ``statistic(weights)`` -> dict of floats, weights (n_blocks,) the number of times each block is drawn; it
        may raise ValueError when the estimator fails on a replicate (counted, not fatal).
    n_blocks : int
        Number of time blocks.
    block_length : int
        Consecutive blocks per draw (>= the blocks one correlation time spans).
    n_boot : int
        Replicates.
    seed : int or None
        Seed of the random generator (reproducible errors).
    min_ok : float
        Fraction of replicates that must succeed for an error to be given (else NaN).
    robust : tuple of str
        Keys whose error is the replicates' median absolute deviation times 1.4826 (the standard deviation of a
        normal core) instead of their standard deviation: for a statistic whose replicate tails are an artefact of
        the estimator, not of the data (the skin depth: a ratio, 1/slope, fitted in a window that moves with each
        replicate's surface).

    Returns
    -------
    dict
        For every key k of the statistic: ``k`` (its value on all blocks, weights 1) and ``k_err`` (the bootstrap
        standard error: the standard deviation of the replicates times sqrt(n/(n-1)), the small-sample factor of
        the bootstrap variance; not a percentile range, because the heavy tails are real: phi(0) and tau_g(0)
        follow the replicate's Eq. S10 surface when it jumps by a bin, and a percentile range then understates
        their error on the synthetic runs of tests/test_estimators.py); ``boot_ok``, the fraction of
        replicates that succeeded; ``n_blocks``, ``block_length``.
    """
    if n_blocks < 2:
        raise ValueError(f"a block bootstrap needs at least 2 time blocks, got {n_blocks}")
    full = statistic(np.ones(n_blocks))
    rng = np.random.default_rng(seed)
    reps = {k: [] for k in full}
    ok = 0
    for _ in range(int(n_boot)):
        try:
            r = statistic(moving_block_weights(n_blocks, block_length, rng))
        except (ValueError, RuntimeError, np.linalg.LinAlgError):
            continue
        ok += 1
        for k in full:
            reps[k].append(r.get(k, np.nan))
    frac = ok / max(int(n_boot), 1)
    out = {}
    nb_eff = n_blocks / max(block_length, 1)
    corr = np.sqrt(nb_eff / (nb_eff - 1)) if nb_eff > 1 else np.nan
    for k, v in full.items():
        out[k] = v
        x = np.asarray(reps[k], float)
        x = x[np.isfinite(x)]
        if frac < min_ok or x.size < 10 or not np.isscalar(v):
            out[f"{k}_err"] = float("nan")
        elif k in robust:
            out[f"{k}_err"] = float(1.4826 * np.median(np.abs(x - np.median(x))) * corr)
        else:
            out[f"{k}_err"] = float(np.std(x, ddof=1) * corr)
    out.update(boot_ok=float(frac), n_blocks=int(n_blocks), block_length=int(block_length))
    return out


class TimeBlocks:
    """The time blocks of one run's profile, to be merged with any weights.

    Parameters
    ----------
    blocks : DataFrame
        Long table of :meth:`aeolian.profiles.ProfileAccumulator.block_profiles` (``profile_blocks.csv``): columns
        :data:`aeolian.profiles.BLOCK_COLUMNS` + the profile columns.
    """

    def __init__(self, blocks: pd.DataFrame):
        missing = [c for c in ("block", "nframes", "z_lo", "z_hi", "phi", "vx") if c not in blocks.columns]
        if missing:
            raise ValueError(f"block profiles lack columns {missing}; write them with ProfileAccumulator."
                             f"block_profiles()")
        self.index, self.t_lo, self.t_hi, accs = [], [], [], []
        for k, g in blocks.groupby("block", sort=True):
            g = g.reset_index(drop=True)
            nf = int(g["nframes"].iloc[0])
            if nf <= 0:
                continue
            prof = g.drop(columns=[c for c in BLOCK_COLUMNS if c in g.columns])
            accs.append(ProfileAccumulator.from_profiles(
                prof, nf, int(g["ncontact_frames"].iloc[0]) if "ncontact_frames" in g else 0,
                int(g["nforce_frames"].iloc[0]) if "nforce_frames" in g else 0))
            self.index.append(int(k))
            self.t_lo.append(float(g["t_lo"].iloc[0]) if "t_lo" in g else np.nan)
            self.t_hi.append(float(g["t_hi"].iloc[0]) if "t_hi" in g else np.nan)
        if not accs:
            raise ValueError("block profiles hold no block with frames")
        self._edges = accs[0].z_edges
        self._sums = np.stack([a.sums for a in accs])
        self._contact = np.stack([a.contact for a in accs])
        self._force = np.stack([a.force for a in accs])
        self._counts = np.array([[a.nframes, a.ncontact_frames, a.nforce_frames] for a in accs], float)

    def __len__(self) -> int:
        return len(self.index)

    @property
    def duration(self) -> float:
        """Time spanned by the blocks (t_hi of the last - t_lo of the first)."""
        return float(self.t_hi[-1] - self.t_lo[0])

    def take(self, positions) -> "TimeBlocks":
        """The blocks at ``positions`` (0 .. len - 1, in time order), as TimeBlocks."""
        keep = np.asarray(positions, int)
        if keep.size == 0:
            raise ValueError("take: no block selected")
        sub = copy.copy(self)  # shares the edges; the per-block arrays below are new
        sub.index = [self.index[i] for i in keep]
        sub.t_lo = [self.t_lo[i] for i in keep]
        sub.t_hi = [self.t_hi[i] for i in keep]
        sub._sums, sub._contact, sub._force = self._sums[keep], self._contact[keep], self._force[keep]
        sub._counts = self._counts[keep]
        return sub

    def since(self, t_start: float) -> "TimeBlocks":
        """The blocks that begin at or after ``t_start`` (the steady window of the run record), as TimeBlocks."""
        keep = np.nonzero(np.asarray(self.t_lo, float) >= t_start - 1e-9)[0]
        if keep.size == 0:
            raise ValueError(f"no time block begins at or after t = {t_start:g} (blocks begin at "
                             f"{self.t_lo[0]:g}..{self.t_lo[-1]:g})")
        return self.take(keep)

    def profile(self, weights=None) -> pd.DataFrame:
        """The profile of the blocks merged with ``weights`` (default: all once), as
        :meth:`aeolian.profiles.ProfileAccumulator.profiles` of their summed sums."""
        w = np.ones(len(self)) if weights is None else np.asarray(weights, float)
        counts = np.rint(w @ self._counts).astype(int)
        acc = ProfileAccumulator(self._edges, 1.0, np.tensordot(w, self._sums, 1), np.tensordot(w, self._contact, 1),
                                 int(counts[0]), int(counts[1]), 0, np.tensordot(w, self._force, 1), int(counts[2]))
        return acc.profiles()

    def bootstrap(self, estimator: Callable[[pd.DataFrame], dict], *, block_length: int = 1, n_boot: int = N_BOOT,
                  seed: int | None = 0, robust: tuple = ()) -> dict:
        """:func:`block_bootstrap` of ``estimator(profile)`` (a dict of floats) over these blocks."""
        return block_bootstrap(lambda w: estimator(self.profile(w)), len(self), block_length=block_length,
                               n_boot=n_boot, seed=seed, robust=robust)


def series_blocks(t, x, block_time: float, t_start: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Means and sample counts of a time series over consecutive blocks of ``block_time`` from ``t_start``."""
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    t0 = t[0] if t_start is None else t_start
    sel = (t >= t0) & np.isfinite(x)
    k = np.floor((t[sel] - t0) / block_time + 1e-9).astype(int)
    n = np.bincount(k).astype(float)
    s = np.bincount(k, weights=x[sel])
    keep = n > 0
    return s[keep] / n[keep], n[keep]


def weighted_mean_bootstrap(means, counts, *, block_length: int = 1, n_boot: int = N_BOOT,
                            seed: int | None = 0) -> dict:
    """Block-bootstrap mean of block means (weighted by their sample counts) and its error: keys ``mean``,
    ``mean_err`` (see :func:`block_bootstrap`)."""
    m, c = np.asarray(means, float), np.asarray(counts, float)
    return block_bootstrap(lambda w: {"mean": float(np.sum(w * c * m) / np.sum(w * c))}, m.size,
                           block_length=block_length, n_boot=n_boot, seed=seed)
