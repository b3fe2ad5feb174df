"""The report's tables (workflow/scripts/report.py): a real Eq. M1a fit of runs generated from Eq. M1a is reported as
it is, a fit whose tau_t runs to its bound says it is not constrained, with how many of its runs have a steady Q, and
the laboratory table gives each run's Q status."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from aeolian import paper
from analysis.fits import fit_transport

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow" / "scripts"))
import report  # noqa: E402


def runs(q_of_tau, status="ok"):
    taus = np.array([0.02, 0.03, 0.045, 0.065])
    q = np.array([q_of_tau(t) for t in taus])
    return pd.DataFrame({"s": 2000.0, "v_s": 30.0, "drag": "duran", "closure": "mixing_length", "engine": "lammps",
                         "tau": taus, "Q": q, "Q_err": 0.02 * q, "Q_status": [status, "ok", "ok", "ok"]})


def test_a_fit_of_eq_m1a_points_reports_v_and_its_steady_runs():
    v = paper.REPORTED["V_over_s13"].value * 2000 ** (1 / 3)
    r = runs(lambda t: (t - 0.01) * (1 + 7.6 * (t - 0.01)) * v, status="not steady")  # Eq. M1a, tau_t = 0.01
    fits, _ = fit_transport(r, group=("s", "v_s", "drag", "closure", "engine"))
    (v_row, t_row) = report.fit_rows(fits, r)
    assert "4 runs, 3 with a steady Q" in v_row and "not constrained" not in v_row
    assert v_row.split(" | ")[1].startswith("1.6 ")  # V/s^(1/3) = 1.6 recovered from the points
    assert t_row.split(" | ")[1].startswith("0.01 ")


def test_a_fit_at_its_bound_says_it_is_not_constrained():
    r = runs(lambda t: 20.0 * t ** 0.5)  # concave: the best tau_t is below 0, at the fit's bound
    fits, _ = fit_transport(r, group=("s", "v_s", "drag", "closure", "engine"))
    assert fits["status"].iloc[0] != "ok", fits
    for row in report.fit_rows(fits, r):
        assert "not constrained" in row and "4 runs, 4 with a steady Q" in row


def test_the_laboratory_table_carries_each_run_s_q_status(tmp_path):
    lab = tmp_path / "lab.csv"  # Creyssels-like points spanning the runs' tau
    lab.write_text("source,s,tau,Q_nat\n" + "".join(f"creyssels2009,2022,{t},{20 * t}\n" for t in (0.01, 0.1)))
    r = runs(lambda t: 20.0 * t, status="not steady").assign(domain="quasi2d")
    rows = report.lab_rows(r, lab)
    assert "Q status" in rows[0]
    body = [x for x in rows[2:] if x]
    assert len(body) == len(r) and "not steady" in body[0] and all("| ok |" in x for x in body[1:])
