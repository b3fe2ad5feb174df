"""`aeolian analyze` end to end on synthetic run directories: run -> collect -> fit-splash / fit-transport,
profiles -> fit-rheology, and bad input exiting with a message."""

import json

import numpy as np
import pandas as pd
import pytest

from aeolian.cli import main
from aeolian.paper import phi_surface, transport_law
from aeolian.profiles import ProfileAccumulator, uniform_edges
from benchmarks.synthetic import write_dump


def fake_run(d, s, tau, tau_t=0.01, lam=0.72, zb=6.05, seed=0):
    """A run directory as `aeolian dem run` writes it: summary.json, series.csv, profiles.csv (in-situ columns)."""
    rng = np.random.default_rng(seed)
    d.mkdir(parents=True)
    V = 1.6 * s ** (1 / 3)
    Q = transport_law(tau, tau_t, V)
    t = np.arange(0, 100, 0.5)
    series = pd.DataFrame({"t": t, "Q": Q * (1 + 0.05 * rng.normal(size=t.size)), "tau_f_surface": 0.0})
    series.to_csv(d / "series.csv", index=False)
    # profile: creep exp(z/lam) below zb, shear above, production peaked at zb (Eq. S10)
    acc = ProfileAccumulator(uniform_edges(0, 14, 0.1), area=100.0)
    z = np.arange(0.05, 14, 0.1)
    zeta = z - zb
    phi0 = phi_surface(tau - tau_t, 3e-3, 0.1, 0.17)
    phi = np.where(zeta < 0, 0.55 - (0.55 - phi0) * np.exp(zeta / 0.3), phi0 * np.exp(-zeta))  # phi(0) = Eq. M4
    vx = np.where(zeta < 0, 0.3 * np.exp(zeta / lam), 0.3 + 2 * np.tanh(zeta))
    dv = np.gradient(vx, z)
    prof = acc.profiles()
    prof["z"], prof["phi"], prof["vx"] = z, phi, vx
    prof["pgk"] = np.exp(-(zeta**2) / 0.3) / np.maximum(dv, 1e-9)
    prof["q"] = phi * vx
    prof.to_csv(d / "profiles.csv", index=False)
    summary = {"scene": {"fluid": {"s": s, "v_s": 30.0, "tau": tau, "drag_law": "duran"},
                         "wind": {"closure": "mixing_length"}, "initial": {"condition": "launch"}},
               "engine": "lammps", "tau": tau, "n_grains": 1000, "t_end": 100.0}
    (d / "summary.json").write_text(json.dumps(summary))
    (d / "DONE").write_text("complete\n")
    return Q, phi0


def test_run_collect_and_fits(tmp_path):
    summaries = []
    for i, (s, tau) in enumerate([(s, tau) for s in (100.0, 2000.0) for tau in (0.03, 0.06, 0.1, 0.2, 0.3)]):
        Q, _ = fake_run(tmp_path / f"r{i}", s, tau, seed=i)
        out = tmp_path / f"r{i}" / "analysis.json"
        assert main(["analyze", "run", str(tmp_path / f"r{i}"), "--start-fraction", "0.5", "--out", str(out)]) == 0
        d = json.loads(out.read_text())
        q = d["Q"]  # the run record's estimate over the window from half the run (--start-fraction)
        assert abs(q["mean"] - Q) < 4 * q["err"] and q["err"] > 0 and q["tau_int"] > 0
        assert q["t_start"] == pytest.approx(50.0, abs=0.5) and "--start-fraction" in d["window"]["rule"]
        # the production peak of this profile is put at zb by hand; the smoothed Eq. S10 estimator finds it within
        # one smoothing half-width of an asymmetric peak (its accuracy is tested in test_estimators.py)
        assert abs(d["z_bed"] - 6.05) < 0.15 and abs(d["lambda"] - 0.72) < 0.03
        assert d["s"] == s and d["v_s"] == 30.0 and d["closure"] == "mixing_length" and d["engine"] == "lammps"
        summaries.append(str(out))
    runs_csv = tmp_path / "runs.csv"
    assert main(["analyze", "collect", *summaries, "--out", str(runs_csv)]) == 0
    runs = pd.read_csv(runs_csv)
    assert len(runs) == 10 and {"Q", "Q_err", "phi0", "taug0", "lambda", "z_bed", "s", "v_s", "tau"} <= set(runs)
    fit_t = tmp_path / "fit_transport.csv"
    assert main(["analyze", "fit-transport", str(runs_csv), "--out", str(fit_t), "--collapse-out",
                 str(tmp_path / "collapse.csv")]) == 0
    fits = pd.read_csv(fit_t)
    assert len(fits) == 2 and np.allclose(fits["tau_t"], 0.01, atol=0.005)
    assert np.allclose(fits["V_over_pred"], 1, atol=0.1)
    # no contact stresses and no drag in these profiles: taug0 is the kinetic part only, and says so
    assert runs["taug0_source"].str.contains("lower bound").all()
    assert (runs.groupby("s")["phi0"].diff().dropna() > 0).all()  # phi(0) grows with tau, as Eq. M4 in the runs
    runs["taug0"] = runs["tau"] - 0.01  # the grain-borne stress of the synthetic runs, and their exact phi(0)
    runs["phi0"] = [phi_surface(t - 0.01, 3e-3, 0.1, 0.17) for t in runs["tau"]]
    runs.to_csv(runs_csv, index=False)
    fit_s = tmp_path / "fit_splash.json"
    assert main(["analyze", "fit-splash", str(runs_csv), "--out", str(fit_s)]) == 0
    sp = json.loads(fit_s.read_text())
    assert np.isclose(sp["tau_Y"], 0.17, rtol=1e-6) and np.isclose(sp["phi_f"], 0.1, rtol=1e-6)
    assert np.isclose(sp["phi_stat"], 3e-3, rtol=1e-5)


def test_profiles_command_and_rheology_from_dumps(tmp_path):
    # a sheared column: grains on a lattice in z with v_x = exp(z - 5) below z = 5; contacts with known forces
    rng = np.random.default_rng(3)
    n = 400
    z = rng.uniform(0.5, 8, n)
    frames = [{"step": 100 * k, "id": np.arange(1, n + 1), "type": np.ones(n), "radius": np.full(n, 0.5),
               "x": rng.uniform(0, 10, n), "y": rng.uniform(0, 1, n), "z": z,
               "vx": np.exp(np.minimum(z - 5, 0)) * (1 + 0.1 * rng.normal(size=n)), "vy": np.zeros(n),
               "vz": 0.05 * rng.normal(size=n)} for k in range(3)]
    write_dump(tmp_path / "a.dump", frames, ["id", "type", "radius", "x", "y", "z", "vx", "vy", "vz"])
    out = tmp_path / "prof.csv"
    assert main(["analyze", "profiles", "--atoms", str(tmp_path / "a.dump"), "--dz", "0.5", "--zmin", "0",
                 "--zmax", "10", "--out", str(out)]) == 0
    prof = pd.read_csv(out)
    for c in ("z", "phi", "vx", "pgk", "tgk", "pgc", "tgc", "Txx", "vz", "n"):
        assert c in prof
    assert np.isclose((prof["phi"] * 0.5).sum(), n * np.pi / 6 / 10.0)
    # no contacts given: contact stresses are NaN, never a silent zero
    assert prof["pgc"].isna().all()
    assert main(["analyze", "fit-rheology", str(out), "--out", str(tmp_path / "r.json")]) == 2
    # the same table as Parquet
    pq = tmp_path / "prof.parquet"
    assert main(["analyze", "profiles", "--atoms", str(tmp_path / "a.dump"), "--dz", "0.5", "--zmin", "0",
                 "--zmax", "10", "--out", str(pq)]) == 0
    pd.testing.assert_frame_equal(pd.read_parquet(pq), prof, check_exact=False, rtol=1e-12)
    assert not list(tmp_path.glob("*.tmp"))


@pytest.mark.parametrize("args, msg", [
    (["profiles", "--atoms", "MISSING.dump", "--dz", "0.1", "--out", "x.csv"], "does not exist"),
    (["profiles", "--atoms", "EMPTY", "--dz", "0.1", "--out", "x.csv"], "empty file"),
    (["profiles", "--atoms", "GOOD", "--dz", "0", "--out", "x.csv"], "bin width must be positive"),
    (["profiles", "--atoms", "GOOD", "--dz", "0.1", "--start", "99999", "--out", "x.csv"], "no frame"),
    (["profiles", "--atoms", "GOOD", "--contacts", "GOOD", "--dz", "0.1", "--out", "x.csv"], "per-atom dump file"),
    (["fit-splash", "RUNS", "--out", "x.json"], "lacks column"),
])
def test_bad_input_exits_2_with_a_message(tmp_path, capsys, args, msg):
    (tmp_path / "EMPTY").write_text("")
    write_dump(tmp_path / "GOOD", [{"step": 0, "rows": np.array([[1, 1, 0.5, 1, 0.5, 1, 0, 0, 0]])}],
               ["id", "type", "radius", "x", "y", "z", "vx", "vy", "vz"])
    pd.DataFrame({"a": [1]}).to_csv(tmp_path / "RUNS", index=False)
    args = [a if a not in ("EMPTY", "GOOD", "RUNS", "MISSING.dump", "x.csv", "x.json") else str(tmp_path / a) for a in args]
    assert main(["analyze", *args]) == 2
    assert msg in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists() and not (tmp_path / "x.json").exists()
