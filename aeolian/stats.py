"""Statistics of a correlated time series (a run's Q(t), Eq. S5, and its momentum-budget columns): the mean, its
standard error and integrated autocorrelation time, where the steady state starts (MSER-5) and whether the rest
still drifts. :mod:`aeolian.dem.record` combines them into the one steady-state rule of a run directory; the run
summary and `aeolian analyze run` both report through it.
"""

from __future__ import annotations

import numpy as np


def mean_error(x: np.ndarray, dt: float) -> tuple[float, float, float]:
    """Mean, its standard error and the integrated autocorrelation time of a series sampled every `dt`.

    Parameters
    ----------
    x : array_like
        The series, evenly sampled.
    dt : float
        Its sampling interval.

    Returns
    -------
    mean, err, tau_int : float
        ``err = std sqrt(2 tau_int / T)`` with ``T = n dt`` and ``tau_int = dt (1/2 + sum of the autocorrelation up
        to its first zero)``. Fewer than 4 samples or a non-finite value give ``err = tau_int = nan``; a constant
        series gives ``err = 0``.

    Notes
    -----
    Block means of a fixed count underestimate the error when the blocks are shorter than ~2 tau_int: smoke runs
    have tau_int(Q) = 12-16 time units, so 8 blocks of 15 gave errors 0.7x the autocorrelation estimate. In a
    window of only a few tau_int the estimate is itself biased low (the subtracted mean takes the slowest
    fluctuations with it): the record's steady-state rule asks for a window of at least 20 tau_int.
    """
    x = np.asarray(x, float)
    n = x.size
    if n < 4 or not np.isfinite(x).all():
        return (float(x.mean()) if n else float("nan")), float("nan"), float("nan")
    if np.ptp(x) == 0:  # constant (a mean of equal values may round off them)
        return float(x[0]), 0.0, 0.5 * dt
    d = x - x.mean()
    var = float(d @ d) / n
    spec = np.fft.rfft(d, 2 * n)  # autocorrelation by FFT (zero-padded: no wrap-around), O(n log n)
    acf = np.fft.irfft(spec * np.conj(spec), 2 * n)[:n] / (var * np.arange(n, 0, -1))
    tau = integrated_time(acf, dt)
    return float(x.mean()), float(np.sqrt(var * 2.0 * tau / (n * dt))), tau


def integrated_time(acf: np.ndarray, dt: float) -> float:
    """Integrated autocorrelation time ``dt (1/2 + sum of acf[1:] up to its first zero)`` of a normalised
    autocorrelation ``acf`` (acf[0] = 1) at lags 0, dt, 2 dt, ...; the whole sum when it never reaches zero."""
    acf = np.asarray(acf, float)
    neg = np.nonzero(acf[1:] <= 0)[0]
    stop = neg[0] + 1 if neg.size else acf.size
    return dt * (0.5 + float(acf[1:stop].sum()))


def mser_start(x: np.ndarray, batch: int = 5) -> int:
    """Index where the steady state of `x` begins, by the MSER-5 truncation rule (White 1997).

    Parameters
    ----------
    x : array_like
        The series from the start of the run.
    batch : int, optional
        Samples per batch mean (5: MSER-5).

    Returns
    -------
    int
        The number of leading samples to drop: the d (in whole batches, at most half of them) that minimises the
        squared standard error ``var / n`` of the batch means left. 0 when the series has fewer than 4 batches.
    """
    x = np.asarray(x, float)
    nb = x.size // batch
    if nb < 4:
        return 0
    m = x[: nb * batch].reshape(nb, batch).mean(axis=1)
    best, dbest = np.inf, 0
    for d in range(nb // 2):
        r = m[d:]
        val = r.var() / r.size
        if val < best:
            best, dbest = val, d
    return dbest * batch


def drift(t: np.ndarray, x: np.ndarray) -> tuple[float, float, float]:
    """Change of the least-squares line through (t, x) over the span of t, its standard error, and the integrated
    autocorrelation time of the residuals about the line.

    Parameters
    ----------
    t, x : array_like
        Times (evenly spaced) and values, at least 4 finite samples.

    Returns
    -------
    change, err, tau_res : float
        ``change = b (t_n - t_1)`` for the slope b; ``err = (t_n - t_1) sqrt(var_r 2 tau_res / (dt S_tt))``, the
        slope's standard error for residuals of variance var_r correlated over tau_res (:func:`mean_error` on the
        residuals), ``S_tt = sum (t - mean t)^2``. NaN for fewer than 4 samples; ``err = 0`` for an exact line.

    Notes
    -----
    The residuals' autocorrelation time is that of the noise about the line, so a drift does not inflate the error
    it is compared with. Like every error from the series itself it is biased low in a window of a few tau_res,
    so a chance drift of 3 err is more frequent there than for a Gaussian: tests/test_record.py bounds that rate on
    AR(1) series in windows of 20 tau_int and more, the shortest the record's steady-state rule accepts.
    """
    t, x = np.asarray(t, float), np.asarray(x, float)
    if t.size < 4 or not (np.isfinite(t).all() and np.isfinite(x).all()):
        return float("nan"), float("nan"), float("nan")
    if np.ptp(x) == 0:  # constant: no change, exactly
        return 0.0, 0.0, 0.5 * float(np.median(np.diff(t)))
    tc = t - t.mean()
    stt = float(tc @ tc)
    slope = float(tc @ (x - x.mean())) / stt
    r = x - x.mean() - slope * tc
    dt = float(np.median(np.diff(t)))
    _, _, tau = mean_error(r, dt)
    span = float(t[-1] - t[0])
    var = float(r @ r) / r.size
    return slope * span, span * float(np.sqrt(var * 2.0 * tau / (dt * stt))), tau
