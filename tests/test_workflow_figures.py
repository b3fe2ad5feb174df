"""DEM figure code (analysis/states.py, analysis/figures/dem.py) on synthetic tables with known answers: the
collapse variables put points generated from the paper's laws on the paper's lines, the state classification finds
the state the points were generated in, and every figure writes its PNG and PDF."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from aeolian import paper
from analysis import states
from analysis.figures import dem

SPLASH = {"phi_stat": 3e-3, "phi_f": 0.1, "tau_Y": 0.17}


def synthetic_runs(state="saturated", rng=None):
    """Runs whose Q follows Eq. M1a with V of Eq. M5 (saturated) or M6 (undersaturated), tau_t known per group."""
    rng = rng or np.random.default_rng(1)
    rows = []
    for s, v_s, tau_t in ((200, 10, 0.03), (2000, 30, 0.01), (2e5, 300, 0.004)):
        for f in (1.5, 3, 6):
            tau = f * tau_t
            x = tau - tau_t
            u = np.sqrt(s * tau)
            ratio = paper.cooperative_factor(x, **SPLASH)
            v = paper.saturated_velocity(u, ratio) if state == "saturated" else paper.undersaturated_velocity(u, ratio)
            q = x * (1 + 7.6 * x) * v * np.exp(rng.normal(0, 0.05))
            rows.append(dict(s=s, v_s=v_s, tau=tau, drag="duran", closure="mixing_length", engine="lammps", init="launch",
                             Q=q, Q_err=0.05 * q, phi0=SPLASH["phi_stat"] + 0.1 * (1 - np.exp(-x / 0.17)),
                             taug0=x, tau_t_true=tau_t))
    return pd.DataFrame(rows)


def fits_of(runs):
    return runs.groupby(states.GROUP, as_index=False)["tau_t_true"].first().rename(columns={"tau_t_true": "tau_t"})


@pytest.mark.parametrize("state", ["saturated", "undersaturated"])
def test_classification_finds_the_generating_state(state):
    runs = states.with_threshold(synthetic_runs(state), fits_of(synthetic_runs(state)))
    out = states.classify_states(runs, SPLASH)
    # the two laws cross at u*/(N_e/N_e_stat) = (19/13)^3: only where they differ by the factor is the state decidable
    distinct = np.abs(np.log(out["V_M5"] / out["V_M6"])) >= np.log(states.DISTINCT_FACTOR)
    assert distinct.sum() >= 5
    assert (out.loc[distinct, "state"] == state).all(), out[["s", "tau", "state"]]
    assert (out.loc[~distinct, "state"] == "either").all()
    vcol = "V_M5" if state == "saturated" else "V_M6"
    # collapse: Q / V over (tau - tau_t)(1 + 7.6 (tau - tau_t)) is 1 up to the 5% noise
    y = out["Q"] / out[vcol] / (out["excess"] * (1 + 7.6 * out["excess"]))
    assert np.allclose(y, 1, atol=0.2)


def test_ne_ratio_limits():
    # Eq. M4: 1 at tau_g(0) = 0, (phi_stat + phi_f)/phi_stat for tau_g(0) >> tau_Y (about 35 in the paper)
    assert paper.cooperative_factor(0.0, **SPLASH) == pytest.approx(1.0)
    assert paper.cooperative_factor(10.0, **SPLASH) == pytest.approx((3e-3 + 0.1) / 3e-3, rel=1e-6)


def test_dem_figures_are_written(tmp_path):
    runs = synthetic_runs("saturated")
    und = synthetic_runs("undersaturated")
    und["init"] = "rest"
    und["closure"] = "fully_rough"
    allruns = pd.concat([runs, und], ignore_index=True)
    allruns["run"] = [f"r{i}" for i in range(len(allruns))]
    allruns.drop(columns="tau_t_true").to_csv(tmp_path / "runs.csv", index=False)
    fits_of(allruns).to_csv(tmp_path / "fit_transport.csv", index=False)
    (tmp_path / "splash.json").write_text(json.dumps(SPLASH))
    # a creep profile with known skin depth 0.72 and the two-species model table of the insets
    z = np.arange(-6, 8, 0.25)
    analyses, profiles, points = [], [], []
    rng = np.random.default_rng(2)
    for i, tau in enumerate((0.02, 0.04, 0.08)):
        prof = pd.DataFrame({"z": z, "phi": np.where(z < 0, 0.58 - 0.48 * np.exp(z / 0.72), 0.1 * np.exp(-z)),
                             "vx": tau * 10 * np.exp(np.minimum(z, 0) / 0.72) + np.maximum(z, 0)})
        prof.to_csv(tmp_path / f"p{i}.csv", index=False)
        (tmp_path / f"a{i}.json").write_text(json.dumps({"tau": tau, "lambda": 0.72, "vx0": tau * 10}))
        analyses.append(str(tmp_path / f"a{i}.json"))
        profiles.append(str(tmp_path / f"p{i}.csv"))
        inertial = 10 ** rng.uniform(-4, -1, 10)
        delta = 10 ** rng.uniform(-1, 0, 10)
        points.append(pd.DataFrame({"I": inertial, "Delta": delta, "mu": 0.5 * inertial**0.2 * delta**-0.3, "tau": tau}))
    pts = pd.concat(points)
    (tmp_path / "rheo.json").write_text(json.dumps({"form": "test", "A": 0.5, "alpha": 0.2, "beta": 0.3,
                                                    "points": pts.to_dict(orient="records")}))
    (tmp_path / "focal.json").write_text(json.dumps({"phi_f": 0.1, "z_f": -0.7}))
    model = pd.DataFrame({"s": [2000, 2000], "tau": [0.02, 0.04], "tau_t": [0.01, 0.01], "Q": [0.1, 0.3],
                          "u_star": np.sqrt([40, 80]), "Ne_ratio": [5, 10], "state": ["saturated", "undersaturated"],
                          "splash": "cooperative", "converged": True})
    model.to_csv(tmp_path / "model.csv", index=False)
    (tmp_path / "runs").mkdir()
    out = []
    out += dem.fig1(str(tmp_path / "runs.csv"), str(tmp_path / "fit_transport.csv"), str(tmp_path / "fig1"))
    out += dem.fig3(str(tmp_path / "runs.csv"), analyses, profiles, str(tmp_path / "splash.json"),
                    str(tmp_path / "rheo.json"), str(tmp_path / "focal.json"), str(tmp_path / "fig3"))
    out += dem.fig4(str(tmp_path / "runs.csv"), str(tmp_path / "fit_transport.csv"), str(tmp_path / "splash.json"),
                    str(tmp_path / "model.csv"), str(tmp_path / "runs"), str(tmp_path / "fig4"))
    for f in out:
        assert f.exists() and f.stat().st_size > 5000
    assert sorted(p.name for p in tmp_path.glob("fig*")) == sorted(
        f"fig{n}.{e}" for n in (1, 3, 4) for e in ("png", "pdf"))
