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


def test_mean_error_degenerate_inputs():
    assert np.isnan(mean_error(np.array([1.0, 2.0]), 0.5)[1])
    assert mean_error(np.full(10, 3.0), 0.5)[:2] == (3.0, 0.0)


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
