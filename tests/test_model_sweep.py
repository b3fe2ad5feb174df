"""Minimal model over the paper's Fig. 2 grid and far beyond it (slow: whole-grid sweeps)."""

import math

import numpy as np
import pytest

from aeolian.model import phase_line, solve, sweep, thresholds
from aeolian.model.steady import FIELDS

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def grid():
    """Fig. 2 grid: v_s in {10^1.5, 10^2, 10^2.5, 10^3}, s = 4^k v_s^2/10 (k = 0..6), tau_c .. 10 tau_t."""
    return sweep(n_tau=12, tau_max_factor=10.0, jobs=2)


def _ratio(df, splash, state, prefactor, power):
    d = df[(df.splash == splash) & (df.state == state) & df.converged]
    return d.V / (prefactor * (d.u_star / d.Ne_ratio) ** power), d


def test_every_point_has_a_status_and_no_silent_nan(grid):
    ok = grid[grid.converged]
    assert len(ok) > 1000
    assert (ok.status == "ok").all() and (grid.curve_status == "ok").all()
    assert np.isfinite(ok[list(FIELDS) + ["V", "tau_t", "R"]].to_numpy(float)).all()
    bad = grid[~grid.converged]
    assert (bad.status != "ok").all() and bad.status.str.len().gt(10).all()


def test_R_is_one_at_every_state(grid):
    ok = grid[grid.converged]
    assert np.abs(ok.R - 1).max() < 1e-9
    assert np.abs(ok.R_phase - 1).max() < 1e-8  # independent flux solve at fixed u* (phase.py)


def test_saturated_has_the_smaller_phi_s(grid):
    ok = grid[grid.converged]
    ok = ok[ok.tau > ok.tau_c * (1 + 1e-6)]  # at the fold itself both states coincide
    both = ok.pivot_table(index=["splash", "s", "v_s", "tau"], columns="state", values="phi_s").dropna()
    assert len(both) > 500
    assert (both.saturated < both.undersaturated).all()


#: the paper's collapse band of Eqs. M5 and M6 (Fig. 2: the model's states within 0.8-1.25 of the laws)
PAPER_BAND = (0.8, 1.25)


def test_static_collapse_holds_the_paper_band_except_at_the_fold(grid):
    """Eq. M5 with static splash (X = 1) over the whole Fig. 2 grid: within the paper's band except (i) at the fold
    tau_c of v_s = 10^2, where Q jumps and V = Q/(tau - tau_t) with the extrapolated saturated branch's tau_t is
    large (above the band, the gap this model has from the paper there), and (ii) at v_s = 10^1.5, tau = 10 tau_t,
    where V/(13 u*^(2/3)) = 0.798, within 1% below the band's edge (tolerance 1%)."""
    r, d = _ratio(grid, "static", "saturated", 13.0, 2 / 3)
    fold = d.tau < 1.1 * d.tau_c
    assert r[~fold].between(PAPER_BAND[0] * 0.99, PAPER_BAND[1]).all()
    outside = ~r.between(*PAPER_BAND)
    assert (r[fold & outside] > PAPER_BAND[1]).all() and set(d.v_s[fold & outside].round()) == {100.0}
    assert (r[outside & ~fold] >= PAPER_BAND[0] * 0.99).all()


def test_cooperative_collapse_leaves_the_paper_band_only_where_the_model_provably_differs(grid):
    """Where this model differs from the paper's Fig. 2 collapse (the model is verified against the Supplement's
    equations; the paper's band is not reached everywhere): Eq. M5 (saturated) rises above the band only at
    v_s <= 10^2, where Q jumps at tau_c and X = N_e/N_e_stat -> 1 + phi_f/phi_stat(0) ~ 34 at small s; Eq. M6
    (undersaturated) falls below it only at v_s >= 10^2.5, where the salton impacts just above the ejection
    limit and its V hardly follows u* (test_undersaturated_speed_does_not_follow_u_star). Both gaps exist."""
    r, d = _ratio(grid, "cooperative", "saturated", 13.0, 2 / 3)
    out = ~r.between(*PAPER_BAND)
    assert out.any() and (d.v_s[out] < 101).all() and (r[out] > PAPER_BAND[1]).all()
    r, d = _ratio(grid, "cooperative", "undersaturated", 19.0, 1 / 3)
    out = ~r.between(*PAPER_BAND)
    assert out.any() and (d.v_s[out] > 300).all() and (r[out] < PAPER_BAND[0]).all()


def test_cooperative_eq_m6_for_small_settling_velocity(grid):
    """Where Eq. M6 holds in this model: measured 0.82-1.20 for v_s <= 10^2."""
    r, d = _ratio(grid, "cooperative", "undersaturated", 19.0, 1 / 3)
    assert r[d.v_s <= 100.5].between(*PAPER_BAND).all()


def test_cooperative_eq_m5_where_transport_starts_from_zero(grid):
    """Where Eq. M5 holds over the whole tau range: v_s >= 10^2.5, the no-jump regime (Q -> 0 at tau_c = tau_t),
    measured 0.830-1.203. Its failures sit at v_s <= 10^2, where Q jumps at tau_c."""
    r, d = _ratio(grid, "cooperative", "saturated", 13.0, 2 / 3)
    assert r[d.v_s > 300].between(*PAPER_BAND).all()


def test_cooperative_threshold_is_the_static_one_only_without_jump(grid):
    """'tau_t is not affected by this upgrade' holds exactly where Q starts from zero (tau_g(0) = 0 there, so
    N_e = N_e_stat): cooperative tau_c = static tau_c for v_s >= 10^2.5. With a jump (v_s <= 10^2) the cooperative
    fold comes earlier (measured ratio 0.57-0.98 at v_s = 10^1.5, 0.86-1.00 at 10^2): V = Q/(tau - tau_t) with the
    static tau_t then counts a cooperative jump in Q over a small tau - tau_t."""
    tc = grid.groupby(["splash", "v_s", "s"]).tau_c.first().unstack(0)
    ratio = tc.cooperative / tc.static
    vs = ratio.index.get_level_values("v_s")
    assert np.allclose(ratio[vs > 300], 1.0, rtol=1e-9, atol=0)
    assert (ratio[vs < 300] < 1.0).all() and ratio[vs < 50].min() < 0.7


def test_undersaturated_speed_does_not_follow_u_star(grid):
    """Why Eq. M6 fails at large v_s: the undersaturated salton impacts just above the ejection limit 40
    (Eq. S19a), so its hop, and with it V = Q/(tau - tau_t), hardly changes with the wind. Static splash (X = 1,
    the large-s limit of the cooperative model): measured V = 43.2-47.6 over the whole grid while u* = 7.4-131;
    V/(19 u*^(1/3)) can stay within 0.8-1.25 only over a u* range below (1.25/0.8)^3 = 3.8."""
    d = grid[(grid.splash == "static") & (grid.state == "undersaturated") & grid.converged]
    assert d.v_down_s.between(40.117, 65.0).all()
    assert d.V.max() / d.V.min() < 1.12
    assert d.u_star.max() / d.u_star.min() > 3 * (1.25 / 0.8) ** 3


def test_numerical_stability_far_outside_the_grid():
    """s from 10 to 1e9, v_s from 10 to 10^3.5: no NaN without a failure status, every failure says why."""
    df = sweep(v_s=10 ** np.arange(1.0, 3.51, 0.5), s=[10.0, 1e3, 1e5, 1e7, 1e9], n_tau=3, tau_max_factor=5,
               jobs=2)
    ok = df[df.converged]
    assert np.isfinite(ok[list(FIELDS) + ["V", "R"]].to_numpy(float)).all()
    assert (np.abs(ok.R - 1) < 1e-9).all()
    bad = df[~df.converged]
    assert (bad.status != "ok").all()
    assert set(df.groupby(["splash", "v_s", "s"]).groups) == {(sp, v, s) for sp in ("static", "cooperative")
                                                            for v in df.v_s.unique() for s in df.s.unique()}


def test_phase_line_crosses_one_at_the_states_and_sign_of_dR_dphi():
    """Independent route (Fig. S2, s = 4^6 10^2, v_s^2 = 10^3): R(phi_s) at fixed tau with R free crosses 1 at the
    phi_s of both returned states. Measured sign: dR/dphi_s > 0 at the saturated state and < 0 at the
    undersaturated one, opposite to the Fig. S2 caption (R rises with |v_down^s| through the undersaturated state
    and falls through the saturated one, while phi_s falls with |v_down^s|). R of Eq. S20 < 1 means the repton's
    rebound would outrun its ejection (promotion), so the caption's signs are those of 1/R; either way the
    saturated state is the stable one."""
    s, v_s = 4**6 * 100.0, math.sqrt(1e3)
    tau = 3 * thresholds(s, v_s)["tau_t_sat"]
    states = {x.state: x for x in solve(s, v_s, tau)}
    pl = phase_line(s, v_s, tau, n=400)
    pl = pl[pl.status == "ok"].sort_values("v_down_s")
    f = pl.R.to_numpy() - 1
    j = np.flatnonzero(np.sign(f[:-1]) != np.sign(f[1:]))
    assert len(j) == 2
    for jj, label in zip(j, ("undersaturated", "saturated")):
        phi = np.interp(0, [f[jj], f[jj + 1]] if f[jj] < f[jj + 1] else [f[jj + 1], f[jj]],
                        pl.phi_s.to_numpy()[[jj, jj + 1]] if f[jj] < f[jj + 1] else pl.phi_s.to_numpy()[[jj + 1, jj]])
        assert phi == pytest.approx(states[label].phi_s, rel=0.02)
        dR = (f[jj + 1] - f[jj]) / (pl.phi_s.to_numpy()[jj + 1] - pl.phi_s.to_numpy()[jj])
        assert (dR > 0) == (label == "saturated")


def test_eq_m5_factor_is_not_the_model_s_at_saturated_dilation(monkeypatch):
    """Why Eq. M5 fails at small s whatever tau_g(0) and tau_t are: there tau >> tau_Y and X = N_e/N_e_stat sits at
    its maximum 34 (Eq. M4). Freezing X (N_e = X N_e_stat, ejecta speed unchanged) at v_s = 10^3, s = 4^3 v_s^2/10
    (no jump, so tau_t is the exact Q = 0 point for every X): X = 1 follows Eq. M5 (measured 0.95-1.11 at 2, 5,
    10 tau_t), X = 34 lies 1.22-1.49 above it: the model's V falls more slowly than X^(-2/3)."""
    from aeolian import paper
    from aeolian.model import curve as cv
    v_s = 1000.0
    s = 4**3 * v_s**2 / 10

    def ratios(X):
        monkeypatch.setattr(paper, "cooperative_factor", lambda taug0: np.full(np.shape(taug0), X))
        c = cv.build(s, v_s, "cooperative", "excess", 1.0)
        taus = np.array([2.0, 5.0, 10.0]) * c.tau_t_sat
        out = []
        for t, lst in zip(taus, cv.states_many([c], [taus])[0]):
            d = next(x for x in lst if x["state"] == "saturated" and x["converged"])
            out.append(d["Q"] / (t - c.tau_t_sat) / (13.0 * (d["u_star"] / X) ** (2 / 3)))
        return np.array(out), c.tau_t_sat

    r1, tt1 = ratios(1.0)
    r34, tt34 = ratios(34.0)
    assert tt34 == pytest.approx(tt1, rel=1e-9)  # Q -> 0 where phi_s -> 0: the threshold does not see N_e
    assert np.all((r1 > 0.9) & (r1 < 1.15))
    assert np.all(r34 > 1.2)
