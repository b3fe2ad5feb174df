"""Bed observables and fits recover the parameters of synthetic data (Eq. S10, Fig. 3, Eqs. M1, M4)."""

import numpy as np
import pandas as pd
import pytest

from aeolian.paper import phi_surface, transport_law
from analysis.bed import bed_surface, block_average, focal_point, skin_depth, steady_state_start, with_bed_frame
from analysis.fits import fit_rheology, fit_splash, fit_transport, rheology_mu, rheology_points


def synthetic_profile(lam=0.72, zb=5.0, dz=0.05):
    """Creep <v_x> = v0 exp((z - zb)/lam) below zb, a shear layer above (the skin-depth and rheology tests; Eq. S10
    is tested in test_estimators.py on profiles whose production maximum comes from their physics)."""
    z = np.arange(0, 12, dz) + dz / 2
    zeta = z - zb
    vx = np.where(zeta < 0, 0.5 * np.exp(zeta / lam), 0.5 + 3.0 * np.tanh(zeta))
    dv = np.gradient(vx, z)
    pgk = np.exp(-((zeta) ** 2) / 0.5) / np.maximum(dv, 1e-9)  # production p_g^k dv/dz = Gaussian centred on zb
    phi = np.where(zeta < 0, 0.55, 0.55 * np.exp(-zeta))
    return pd.DataFrame({"z": z, "z_lo": z - dz / 2, "z_hi": z + dz / 2, "vx": vx, "pgk": pgk, "phi": phi})


def test_skin_depth_of_exponential_creep():
    prof = synthetic_profile(lam=0.72, zb=5.0)
    sk = skin_depth(with_bed_frame(prof, 5.0), -3.0, -0.25)
    assert np.isclose(sk["lambda"], 0.72, rtol=1e-6) and np.isclose(sk["v0"], 0.5, rtol=1e-6)
    # with multiplicative noise the fit still returns lambda within its error
    rng = np.random.default_rng(2)
    noisy = prof.copy()
    noisy["vx"] = noisy["vx"] * np.exp(rng.normal(0, 0.05, len(noisy)))
    sk2 = skin_depth(with_bed_frame(noisy, 5.0), -3.0, -0.25)
    assert abs(sk2["lambda"] - 0.72) < 4 * sk2["lambda_fit_err"] and sk2["lambda_fit_err"] < 0.05


def test_bed_at_rest_has_no_surface():
    prof = synthetic_profile()
    prof["pgk"] = 0.0
    with pytest.raises(ValueError, match="nowhere positive"):
        bed_surface(prof)


def test_focal_point_of_profiles_crossing_at_minus_lambda():
    # phi(z) = phi_f + a (z + lam) with run-dependent slopes: all cross at z = -lam, phi_f
    z = np.arange(-4, 4, 0.05)
    profs = [pd.DataFrame({"z": z, "phi": np.clip(0.1 + a * (z + 0.72), 0, 0.6)}) for a in (-0.05, -0.1, -0.2)]
    fp = focal_point(profs)
    assert abs(fp["z_f"] + 0.72) < 0.051 and abs(fp["phi_f"] - 0.1) < 0.003
    assert fp["n_cross"] == 3 and not fp["focal_at_edge"] and abs(fp["z_cv"] + 0.72) < 0.051


def test_block_average_error_of_correlated_series():
    # AR(1) with correlation time tau_c: the standard error of the mean is sigma sqrt((1+a)/(1-a)/n)
    rng = np.random.default_rng(4)
    a, n = 0.9, 2**16
    x = np.empty(n)
    x[0] = 0
    e = rng.normal(size=n)
    for i in range(1, n):
        x[i] = a * x[i - 1] + e[i]
    sigma = 1 / np.sqrt(1 - a**2)
    exact = sigma * np.sqrt((1 + a) / (1 - a) / n)
    ba = block_average(x)
    assert 0.7 * exact < ba["err"] < 1.4 * exact
    naive = x.std() / np.sqrt(n)
    assert ba["err"] > 3 * naive  # correlation is accounted for


def test_steady_state_start_skips_the_transient():
    rng = np.random.default_rng(5)
    x = np.concatenate([np.linspace(0, 1, 200), 1 + 0.05 * rng.normal(size=800)])
    i0 = steady_state_start(x)
    assert 150 <= i0 <= 300


def test_eq_m4_parameters_are_recovered_within_errors():
    rng = np.random.default_rng(6)
    truth = dict(phi_stat=3e-3, phi_f=0.1, tau_Y=0.17)
    taug0 = np.linspace(0.01, 0.8, 25)
    err = 0.003 * np.ones_like(taug0)
    phi0 = phi_surface(taug0, **truth) + rng.normal(0, 1, taug0.size) * err
    fit = fit_splash(taug0, phi0, err)
    for k, v in truth.items():
        assert abs(fit[k] - v) < 3 * fit[f"{k}_err"], (k, fit[k], fit[f"{k}_err"])
    assert 0.3 < fit["chi2_per_dof"] < 2.5
    assert fit["converged"] and fit["status"] == "ok"
    with pytest.raises(ValueError, match="at least 4 runs"):
        fit_splash(taug0[:3], phi0[:3])


def test_eq_m4_fit_on_flat_data_is_flagged_unconstrained():
    # phi(0) flat in tau_g(0) << tau_Y: phi_f and tau_Y are not determined and the fit must say so. A single noise
    # draw can show a rise by chance; the flag (chi-square / F test at p = 0.05, bounds, errors) may pass such
    # draws at about the test's 5% rate, not more
    taug0 = np.linspace(0.01, 0.12, 20)
    passed = 0
    for seed in range(40):
        rng = np.random.default_rng(seed)
        fit = fit_splash(taug0, 0.02 + rng.normal(0, 0.005, taug0.size), n_boot=20)
        passed += fit["converged"]
        assert fit["converged"] or fit["status"].startswith("not constrained")
    assert passed <= 4


def test_eq_m1_transport_law_recovered_and_collapsed():
    rng = np.random.default_rng(7)
    rows = []
    for s, tau_t in ((100.0, 0.01), (2000.0, 0.005)):
        V = 1.6 * s ** (1 / 3)
        for tau in np.linspace(2 * tau_t, 10 * tau_t, 6):
            Q = transport_law(tau, tau_t, V)
            rows.append(dict(s=s, v_s=30.0, tau=tau, Q=Q * (1 + 0.01 * rng.normal()), Q_err=0.01 * Q))
    fits, collapse = fit_transport(pd.DataFrame(rows), ("s", "v_s"))
    assert len(fits) == 2
    for _, f in fits.iterrows():
        truth_t = 0.01 if f["s"] == 100 else 0.005
        assert abs(f["tau_t"] - truth_t) < 3 * f["tau_t_err"] + 1e-12
        assert abs(f["V_over_pred"] - 1) < 3 * f["V_err"] / f["V_pred"]
    assert np.allclose(collapse["y"] / collapse["x"], 1, atol=0.05)  # Q/((tau-tau_t)[1+7.6(tau-tau_t)]) = 1.6 s^1/3


def test_eq_m1_errors_grow_when_the_runs_scatter_more_than_their_errors():
    """Q scattered by 5% about Eq. M1a but quoting 1% (a between-seed part the runs cannot see): chi2/dof ~ 25,
    and the errors, scaled by sqrt(chi2/dof), cover the truth as a standard error should (|pull| < 2 in about 95%
    of the realisations)."""
    tau_t, s = 0.005, 2000.0
    V = 1.6 * s ** (1 / 3)
    tau = np.linspace(2 * tau_t, 10 * tau_t, 8)
    pulls, chi2 = [], []
    for seed in range(40):
        rng = np.random.default_rng(100 + seed)
        Q = transport_law(tau, tau_t, V) * (1 + 0.05 * rng.normal(size=tau.size))
        fits, _ = fit_transport(pd.DataFrame(dict(s=s, v_s=30.0, tau=tau, Q=Q, Q_err=0.01 * Q)), ("s", "v_s"),
                                n_boot=100, seed=seed)
        f = fits.iloc[0]
        pulls.append((f["V"] - V) / f["V_err"])
        chi2.append(f["chi2_dof"])
    assert 10 < np.median(chi2) < 60
    assert np.mean(np.abs(pulls) < 2) >= 0.85


def test_rheology_fit_recovers_a_power_law_and_reads_profiles():
    rng = np.random.default_rng(8)
    A, alpha, beta = 0.25, 0.12, 0.3
    I = 10 ** rng.uniform(-5, -1, 60)
    D = 10 ** rng.uniform(-2, 0, 60)
    mu = rheology_mu(I, D, A, alpha, beta) * np.exp(rng.normal(0, 0.02, 60))
    fit = fit_rheology(pd.DataFrame({"mu": mu, "I": I, "Delta": D}))
    assert abs(fit["alpha"] - alpha) < 3 * fit["alpha_err"] and abs(fit["beta"] - beta) < 3 * fit["beta_err"]
    assert abs(fit["A"] - A) < 3 * fit["A_err"]
    # points from a profile: mu = tgc/pgc, Delta = sqrt(Txx/pgc), I = dvx/dz / sqrt(pgc) in the bed only
    prof = synthetic_profile()
    zeta = prof["z"] - 5.0
    prof["pgc"] = np.where(zeta < 0, 0.55 * (-zeta) + 0.05, 0.0)
    prof["tgc"] = 0.2 * prof["pgc"]
    prof["Txx"] = 1e-3 * np.exp(zeta)
    pts = rheology_points(prof, z_bed=5.0)
    assert len(pts) > 10 and (pts["z"] < 0).all()
    assert np.allclose(pts["mu"], 0.2)
    row = pts.iloc[5]
    k = int(np.argmin(np.abs(zeta - row["z"])))
    dv = 0.5 / 0.72 * np.exp(zeta[k] / 0.72)  # exact d<v_x>/dz of the creep profile
    # the smoothed derivative (quadratic Savitzky-Golay over 2 d) overestimates that of an exponential by
    # ~0.1 (h / lambda)^2 with h = 1 d its half width: ~20% here (a shift of 0.2 in ln I over decades of I)
    assert np.isclose(row["I"], dv / np.sqrt(prof["pgc"][k]), rtol=0.25)
    assert np.isclose(row["Delta"], np.sqrt(prof["Txx"][k] / prof["pgc"][k]))
