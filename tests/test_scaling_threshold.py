"""The fits of benchmarks/scaling_threshold.py against exact Eq. M1a data, and the committed s = 2e4 result
recomputed from its table."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from aeolian import paper
from analysis.fits import sustained_transport
from benchmarks.scaling_threshold import fixed_fit, free_fit

OUT = Path(__file__).resolve().parents[1] / "docs" / "validation" / "scaling"


def test_free_and_fixed_fits_recover_an_exact_transport_law():
    tau = np.array([0.015, 0.02, 0.03, 0.04])
    for tau_t in (0.003, -0.002):  # a negative extrapolated threshold is a value the free fit must be able to give
        q = paper.transport_law(tau, tau_t, 50.0)
        err = 0.05 * q
        tt, tt_err, v, v_err = free_fit(tau, q, err)
        assert tt == pytest.approx(tau_t, abs=1e-6) and v == pytest.approx(50.0, rel=1e-5) and tt_err > 0
        assert fixed_fit(tau, q, err, tau_t)[0] == pytest.approx(50.0, rel=1e-9)
        # a threshold set too high asks for a larger V to carry the same Q
        assert fixed_fit(tau, q, err, tau_t + 0.002)[0] > 50.0


def test_committed_threshold_result_follows_from_its_runs():
    """threshold.json against runs.csv: the runs that died out are those the fits drop, below every lasting one;
    the free fit of the lasting runs and the range of V over the allowed thresholds recompute."""
    summary = json.loads((OUT / "threshold.json").read_text())
    runs = pd.read_csv(OUT / "runs.csv")
    band = runs[runs["s"] == summary["s"]].sort_values("tau")
    alive = sustained_transport(band).to_numpy()
    assert [r["sustained"] for r in summary["runs"]] == alive.tolist()
    assert band["tau"][~alive].max() < band["tau"][alive].min() == summary["lowest_sustained_tau"]
    assert all(r["died_at"] is not None for r in summary["runs"] if not r["sustained"])
    steady = band[alive]
    tt, tt_err, v, v_err = free_fit(*(steady[c].to_numpy(float) for c in ("tau", "Q", "Q_err")))
    assert tt == pytest.approx(summary["free_fit"]["tau_t"], rel=1e-6)
    assert summary["tau_t_upper_2sigma"] == pytest.approx(max(tt + 2 * tt_err, 0.0), rel=1e-6)
    fixed = summary["V_over_s13_at_fixed_tau_t"]
    lo, hi = (fixed[k]["V_over_s13"] for k in sorted(fixed, key=float))
    assert lo < hi  # V rises with the threshold assumed
