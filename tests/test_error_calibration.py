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
    (error factor below the band), while the runs the rule calls too short quote true ones. From the committed runs;
    a more robust error estimate will move the first group into the band, and this test with it."""
    from benchmarks.calibrate_errors import by_status

    runs = json.loads((VALIDATION / "calibrate_errors_liggghts.json").read_text())["runs"]
    groups = {g["Q_status"]: g for g in by_status(runs)}
    assert groups["ok"]["runs"] >= 5 and groups["not ok"]["runs"] >= 5
    assert groups["ok"]["error_factor"] < BAND[0]
    assert BAND[0] <= groups["not ok"]["error_factor"] <= BAND[1]
    assert groups["ok"]["tau_int_mean"] < groups["not ok"]["tau_int_mean"]  # the short estimates
