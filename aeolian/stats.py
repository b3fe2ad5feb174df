"""Statistics of a correlated time series (a run's Q(t), Eq. S5): the mean, its standard error and the integrated
autocorrelation time. The run summary and `aeolian analyze run` both report Q +- this error."""

from __future__ import annotations

import numpy as np


def mean_error(x: np.ndarray, dt: float) -> tuple[float, float, float]:
    """Mean, its standard error and the integrated autocorrelation time of a series sampled every `dt`.

    err = std sqrt(2 tau_int / T), tau_int = dt (1/2 + sum of the autocorrelation up to its first zero). Block means
    of a fixed count underestimate the error when the blocks are shorter than ~2 tau_int: smoke runs have
    tau_int(Q) = 12-16 time units, so 8 blocks of 15 gave errors 0.7x the autocorrelation estimate."""
    x = np.asarray(x, float)
    n = x.size
    if n < 4 or not np.isfinite(x).all():
        return (float(x.mean()) if n else float("nan")), float("nan"), float("nan")
    d = x - x.mean()
    var = float(d @ d) / n
    if var == 0:
        return float(x.mean()), 0.0, 0.5 * dt
    spec = np.fft.rfft(d, 2 * n)  # autocorrelation by FFT (zero-padded: no wrap-around), O(n log n)
    acf = np.fft.irfft(spec * np.conj(spec), 2 * n)[:n] / (var * np.arange(n, 0, -1))
    neg = np.nonzero(acf[1:] <= 0)[0]
    stop = neg[0] + 1 if neg.size else n
    tau = dt * (0.5 + float(acf[1:stop].sum()))
    return float(x.mean()), float(np.sqrt(var * 2.0 * tau / (n * dt))), tau
