"""The errors the runs quote agree with the scatter of independent seeds (docs/validation.md, "Error bars against seed
scatter"). The runs are too long for a test (sixteen seeds of 600 time units: their cost is on that page); the test reads
their committed record, `docs/validation/calibrate_errors.json`, and recomputes the check from the per-run values
with the benchmark's own table (`benchmarks/calibrate_errors.py`), so a re-analysis that makes any error untrue fails
here."""

import json
from pathlib import Path

import numpy as np
import pytest

from benchmarks.calibrate_errors import OBSERVABLES, table

RECORD = Path(__file__).resolve().parents[1] / "docs" / "validation" / "calibrate_errors.json"
BAND = (1 / 1.5, 1.5)  # how far a quoted error may be off the seed scatter (each factor is uncertain by ~18% at 16 seeds)


@pytest.fixture(scope="module")
def runs():
    record = json.loads(RECORD.read_text())
    assert record.get("runs_commit") and record.get("analysis_commit"), "the record names the commits of its runs"
    return record["runs"]


@pytest.mark.parametrize("key", OBSERVABLES)
def test_quoted_errors_explain_the_seed_scatter(runs, key):
    v = np.array([r[key] for r in runs], float)
    e = np.array([r[f"{key}_err"] for r in runs], float)
    assert v.size >= 8 and np.all(np.isfinite(v)) and np.all(e > 0), "at least eight seeds, each with a value and an error"
    row = next(r for r in table(runs) if r["observable"] == key)
    factor = row["error_factor"]  # 1 / sqrt(chi2/dof); > 1: the quoted errors are too large by this factor
    assert BAND[0] <= factor <= BAND[1], f"{key}: quoted errors off by a factor {factor:.2f}"


VALIDATION = RECORD.parent


@pytest.mark.parametrize("other,keys", [
    ("calibrate_errors_liggghts.json", OBSERVABLES),  # the other engine: every observable
    ("calibrate_errors_glued_row.json", ("Q", "phi0", "taug0", "lambda")),  # a glued row: the surface moves, not these
])
def test_another_engine_or_floor_gives_the_same_transport(other, keys):
    """LIGGGHTS against LAMMPS, and beds on a regular glued row against the random glued layer (docs/validation.md,
    "LAMMPS against LIGGGHTS, long runs" and "The bed"): each ensemble's mean within 3 combined standard errors (seed
    scatter / sqrt(runs)) of the LAMMPS random-bed ensemble's, from the committed runs."""
    from benchmarks.calibrate_errors import compare

    a, b = (json.loads((VALIDATION / f).read_text()) for f in ("calibrate_errors.json", other))
    assert len(b["runs"]) >= 8 and b.get("runs_commit")
    for row in compare(a, b):
        if row["observable"] in keys:
            assert abs(row["pull"]) < 3.0, row


def test_liggghts_q_errors_are_true_only_where_the_run_calls_its_window_short():
    """The measured gap (docs/validation.md, "LAMMPS against LIGGGHTS, long runs"): Q(t) correlates over
    14-62 time units, so the runs whose tau_int comes out short pass the window rule and quote errors too small
    (error factor below the band), while the runs the rule calls too short quote true ones. From the committed runs.
    No other single-window estimator does better on them (docs/validation.md); longer windows are the remedy."""
    from benchmarks.calibrate_errors import by_status

    runs = json.loads((VALIDATION / "calibrate_errors_liggghts.json").read_text())["runs"]
    groups = {g["Q_status"]: g for g in by_status(runs)}
    assert groups["ok"]["runs"] >= 5 and groups["not ok"]["runs"] >= 5
    assert groups["ok"]["error_factor"] < BAND[0]
    assert BAND[0] <= groups["not ok"]["error_factor"] <= BAND[1]
    assert groups["ok"]["tau_int_mean"] < groups["not ok"]["tau_int_mean"]  # the short estimates


def test_pooled_autocorrelation_time_recovers_what_short_windows_lose(tmp_path):
    """calibrate_errors' three autocorrelation times on an ensemble of AR(1) windows of 10 tau (tau = 25, written as
    run folders): the ensemble's pooled one and the one the scatter of the means implies find the exact tau, the
    runs' own (each about its window's mean) come out short, as on the smoke ensembles."""
    from scipy.signal import lfilter

    from aeolian.stats import mean_error
    from benchmarks.calibrate_errors import q_autocorrelation

    rng, dt, tau = np.random.default_rng(5), 0.5, 25.0
    a, n = np.exp(-dt / tau), 500
    seeds = range(64)
    for seed in seeds:
        x = 1.0 + lfilter([1.0], [1.0, -a], rng.normal(size=n + 2000) * np.sqrt(1 - a**2))[2000:]
        t = dt * np.arange(1, n + 1)
        run = tmp_path / f"seed-{seed}"
        run.mkdir()
        np.savetxt(run / "series.csv", np.column_stack([t, x]), delimiter=",", header="t,Q", comments="")
        q = {"t_start": t[0], "t_end": t[-1], "tau_int": mean_error(x, dt)[2]}
        (run / "summary.json").write_text(json.dumps({"Q": q}))
    out = q_autocorrelation(tmp_path, seeds)
    assert out["runs"] == 64 and out["window_mean"] == pytest.approx(n * dt)
    # bands: the pooled sum over ~3 tau of lags from 32,000 samples is uncertain by ~15% and biased up by its noisy
    # tail; the variance of 64 means by 18%, and a window's own variance is low by 2 tau / T
    span = n * dt
    assert out["tau_int_pooled"] == pytest.approx(tau, rel=0.4)
    assert out["tau_from_scatter"] == pytest.approx(tau * (1 - tau / span) / (1 - 2 * tau / span), rel=0.6)
    assert out["tau_int_runs_median"] < 0.75 * tau < out["tau_int_pooled"]  # exact: 0.6 tau (tests/test_dem_runner.py)
