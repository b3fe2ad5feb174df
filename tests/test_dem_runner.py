"""Run-summary statistics: the standard error of a correlated series against an AR(1) process of known
autocorrelation time; the soft-contact check of the summary."""

import re
import warnings

import numpy as np
import pytest
from scipy.signal import lfilter

from aeolian.dem.runner import _contact_softness
from aeolian.scene import SAFE_OVERLAP, SOFT_OVERLAP, resolve
from aeolian.stats import mean_error


@pytest.mark.parametrize("a", [0.0, 0.8, 0.95])
def test_mean_error_of_ar1_series(a):
    rng = np.random.default_rng(7)
    x = lfilter([1.0], [1.0, -a], rng.normal(size=100_000))  # x_k = a x_{k-1} + e_k
    dt = 0.5
    mean, err, tau = mean_error(x, dt)
    tau_exact = dt * (1 + a) / (2 * (1 - a))  # integrated autocorrelation time of AR(1)
    err_exact = np.sqrt(x.var() * 2 * tau_exact / (x.size * dt))
    assert tau == pytest.approx(tau_exact, rel=0.15)
    assert err == pytest.approx(err_exact, rel=0.1)
    assert abs(mean) < 4 * err_exact


@pytest.mark.parametrize("span, band", [(10, (0.65, 0.9)), (40, (0.85, 1.15))])
def test_mean_error_of_short_windows_is_low_by_the_known_bias(span, band):
    """The error quoted from a window of `span` autocorrelation times against the exact scatter of such windows'
    means (AR(1), 400 windows). The window's own mean takes the slowest fluctuations with it: its autocorrelation
    is lowered by about a = 2 tau / T, which crosses zero early (at tau ln(1/a)), so the sum stops short. For an
    exponential autocorrelation that predicts quoted / true = 0.73 at T = 10 tau and 0.91 at 40 tau; the noisy
    tail it still sums brings both up a little. This is why runs whose windows hold ~10 true autocorrelation times
    quote errors below their seed scatter (docs/validation.md, "LAMMPS against LIGGGHTS, long runs")."""
    rng = np.random.default_rng(3)
    dt, tau = 0.5, 25.0
    a = np.exp(-dt / tau)  # tau_int = dt (1 + a) / (2 (1 - a)) = 24.99
    n = int(span * tau / dt)
    x = lfilter([1.0], [1.0, -a], rng.normal(size=(400, n + 2000)) * np.sqrt(1 - a**2), axis=1)[:, 2000:]
    T = n * dt
    exact = np.sqrt(2 * tau / T * (1 - tau / T * (1 - np.exp(-T / tau))))  # std of a window mean, unit variance
    quoted = np.sqrt(np.mean([mean_error(w, dt)[1] ** 2 for w in x]))
    assert x.mean(axis=1).std() == pytest.approx(exact, rel=0.12)  # the exact scatter, as a check of the series
    assert band[0] < quoted / exact < band[1]


def test_mean_error_degenerate_inputs():
    assert np.isnan(mean_error(np.array([1.0, 2.0]), 0.5)[1])
    assert mean_error(np.full(10, 3.0), 0.5)[:2] == (3.0, 0.0)


@pytest.mark.engine("lammps")
def test_runs_started_together_share_one_bed(tmp_path):
    """Two runs asking for the same bed at once: one makes it, the other waits on the lock and reuses it (before the
    lock, the second removed the first's partial directory and both failed)."""
    import json
    from concurrent.futures import ThreadPoolExecutor

    from aeolian.dem.bed import prepare_bed
    from aeolian.scene import resolve

    scene = resolve("smoke").with_overrides({"domain.Lx": 20.0, "domain.bed_depth": 4.0})
    with ThreadPoolExecutor(2) as pool:
        beds = list(pool.map(lambda _: prepare_bed(scene, "lammps", tmp_path), range(2)))
    assert beds[0] == beds[1] and (beds[0] / "bed.data").exists()
    made = json.loads((beds[0] / "bed.json").read_text())
    assert made["n_glued"] > 0 and not beds[0].with_name(beds[0].name + ".partial").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([beds[0].name, beds[0].name + ".lock"])


def test_soft_contacts_warn_with_a_contact_time_that_fixes_them():
    """The summary's soft-contact check: quiet below SOFT_OVERLAP; above it a warning naming the speed and the
    overlap, whose suggested contact time gives SAFE_OVERLAP at that speed."""
    scene = resolve("smoke")
    slow = 0.5 * SOFT_OVERLAP / scene.head_on_overlap(1.0)  # the overlap is linear in the speed (Hooke)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quiet = _contact_softness(scene, slow)
    assert quiet["warnings"] == [] and quiet["head_on_overlap"] == pytest.approx(0.5 * SOFT_OVERLAP)
    with pytest.warns(UserWarning, match="soft contacts") as record:
        loud = _contact_softness(scene, 150.0)
    assert loud["head_on_overlap"] == pytest.approx(scene.head_on_overlap(150.0))
    assert loud["head_on_overlap"] > SOFT_OVERLAP and "150" in loud["warnings"][0]
    t_c = float(re.search(r"lower contact.t_c to ([0-9.e-]+)", str(record[0].message)).group(1))
    fixed = scene.with_overrides([f"contact.t_c={t_c}"])
    assert fixed.head_on_overlap(150.0) == pytest.approx(SAFE_OVERLAP, rel=0.05)


@pytest.mark.engine("lammps")
def test_restarts_leave_the_lammps_trajectory_untouched(tmp_path):
    """The engine writes its restarts inside the run (output `restart N`): a LAMMPS run writing one every chunk gives
    the series of a run writing none, to round-off. (A `write_restart` between chunks made the next chunk `pre yes`,
    and that setup moved Q here by 1.4e-3 within three time units. LIGGGHTS' own restart output still moves its run:
    docs/dem.md.) The last two restart/state pairs are kept, and no restart without a state."""
    import pandas as pd

    from aeolian.dem.runner import chunk_steps, run

    base = resolve("smoke").with_overrides({"domain.Lx": 20.0, "domain.bed_depth": 4.0, "time.duration": 3.0,
                                            "outputs.profiles.start": 1.0, "initial.launch_fraction": 0.2})
    series = {}
    for every in (0.5, 1000.0):
        out = tmp_path / f"every-{every}"
        run(base.with_overrides({"outputs.restart_every": every}), "lammps", out, beds=tmp_path / "beds",
            progress=False)
        series[every] = pd.read_csv(out / "series.csv")
    assert series[0.5].Q.iloc[-1] > 0
    # round-off only (the engine reneighbours at a restart step: 1e-10 in glued_fx); the setups moved Q by 1e-3
    pd.testing.assert_frame_equal(series[0.5], series[1000.0], check_exact=False, rtol=1e-6, atol=1e-8)
    chunk = chunk_steps(base)
    total = round(3.0 / base.dt)
    last = [s for s in range(chunk, total, chunk)][-2:]  # a restart at every chunk end before the last step
    assert sorted(p.name for p in (tmp_path / "every-0.5" / "restart").iterdir()) == sorted(
        [f"restart.{s}" for s in last] + [f"state.{s}.npz" for s in last])
    assert not any((tmp_path / "every-1000.0" / "restart").iterdir())


def test_a_run_directory_keeps_its_lammps_pair_form(tmp_path):
    """A LAMMPS run on pair granular is not resumed as a legacy one (the two forms differ in the contact lever and
    give different Q, docs/dem.md); an unknown form is refused before anything is written."""
    from aeolian.dem.record import RunRecord, run_identity
    from aeolian.dem.runner import run

    scene = resolve("smoke")
    with pytest.raises(ValueError, match="lammps_pair 'hertz'.*granular"):
        run(scene, "lammps", tmp_path / "bad", lammps_pair="hertz")
    assert not (tmp_path / "bad").exists()
    record = RunRecord(tmp_path)
    record.claim(scene, run_identity(scene, "lammps", "granular"))
    record.claim(scene, run_identity(scene, "lammps", "granular"))  # the same run again: accepted
    with pytest.raises(ValueError, match="LAMMPS pair form .*granular"):
        record.claim(scene, run_identity(scene, "lammps", "legacy"))


def test_lost_atoms_name_soft_contacts_when_the_fastest_grains_overlap_too_far():
    """A grain lost through the bed at a valid step: if the run's fastest grain (progress.json's v_max) would overlap
    a grain head on by more than SOFT_OVERLAP, the message names the soft contacts and the contact time that brings
    the overlap to SAFE_OVERLAP; slow grains keep the general message, and a step above t_c/10 names the step."""
    from aeolian.dem.runner import _blowup_message

    scene = resolve("smoke")
    lost = "LAMMPS error during `run 400`: ERROR: Lost atoms: original 374 current 373"
    fast = 2.0 * SOFT_OVERLAP / scene.head_on_overlap(1.0)  # overlap 2 SOFT_OVERLAP (Hooke: linear in the speed)
    soft = _blowup_message(lost, scene, scene.dt, fast)
    assert "too soft" in soft and "Lost atoms" in soft
    t_c = float(re.search(r"lower contact.t_c to ([0-9.e-]+)", soft).group(1))
    assert t_c == pytest.approx(scene.contact.t_c * SAFE_OVERLAP / (2.0 * SOFT_OVERLAP), rel=0.01)
    for general in (_blowup_message(lost, scene, scene.dt, 0.1 * fast), _blowup_message(lost, scene, scene.dt),
                    _blowup_message(lost, scene, 0.5 * scene.contact.t_c, fast)):
        assert "too soft" not in general and "lower time.dt" in general
