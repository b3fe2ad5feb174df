"""The scene validator refuses the time steps that the stability map (benchmarks/bench_stability.py) found unstable,
before any engine starts, with a margin of at least 2 below the lowest measured limit."""

import subprocess
import sys
import warnings

import pytest

from aeolian.presets import MEASURED_UNSTABLE_DT_OVER_TC, MIN_STEPS_PER_CONTACT
from aeolian.scene import resolve

T_CS = (0.01, 0.03, 0.1)


def _scene(law, t_c, frac):
    # a wide averaging window so that only time.dt can be refused
    return resolve("smoke").with_overrides([f"contact.law={law}", f"contact.t_c={t_c}", f"time.dt={frac * t_c!r}",
                                            "coupling.window=100"])


@pytest.mark.parametrize("law", sorted(MEASURED_UNSTABLE_DT_OVER_TC))
@pytest.mark.parametrize("t_c", T_CS)
def test_unstable_region_is_refused(law, t_c):
    limit = MEASURED_UNSTABLE_DT_OVER_TC[law]
    for frac in (limit, 1.25 * limit, 0.5, 1.0, 3.0):
        with pytest.raises(ValueError, match=rf"time\.dt.*t_c/{MIN_STEPS_PER_CONTACT[law]}"):
            _scene(law, t_c, frac)


@pytest.mark.parametrize("law", sorted(MEASURED_UNSTABLE_DT_OVER_TC))
def test_refusal_keeps_a_margin_below_the_measured_limit(law):
    limit = MEASURED_UNSTABLE_DT_OVER_TC[law]
    for t_c in T_CS:
        with pytest.raises(ValueError):
            _scene(law, t_c, 0.5 * limit * 1.01)  # just above half the limit: refused
    # the largest accepted step (t_c/10, Hertz t_c/15) is at most half the measured limit, accepted with a warning
    largest = 1.0 / MIN_STEPS_PER_CONTACT[law]
    assert largest <= 0.5 * limit + 1e-12
    with pytest.warns(UserWarning, match="t_c/20"):
        _scene(law, 0.03, largest)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _scene(law, 0.03, 0.05)
        assert resolve("smoke").with_overrides([f"contact.law={law}", "time.dt=auto"]).dt == pytest.approx(0.03 / 20)


def test_cli_refuses_before_a_run_starts(tmp_path):
    out = tmp_path / "run"
    dt = MEASURED_UNSTABLE_DT_OVER_TC["hooke"] * 0.03
    proc = subprocess.run([sys.executable, "-m", "aeolian", "dem", "run", "smoke", "--engine", "lammps", "--out",
                           str(out), "--set", f"time.dt={dt}"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "time.dt" in proc.stderr and "t_c/10" in proc.stderr
    assert not out.exists() or not any(out.iterdir())  # nothing written: no bed, no deck, no engine


def test_the_default_step_is_the_coarsest_within_the_tolerance_of_the_accuracy_table():
    """`time.dt: auto` (and the warning above it) is where the measured step error of the restitution a run averages
    over many contacts (phase mean, normal and tangential, largest over t_c, engines) crosses the tolerance, for both
    laws: the committed accuracy table is the oracle, the constant must follow it."""
    import json
    from fractions import Fraction
    from pathlib import Path

    from aeolian.presets import DEFAULT_STEPS_PER_CONTACT, STEP_ERROR_TOLERANCE

    rows = json.loads((Path(__file__).resolve().parents[1] / "benchmarks/results/accuracy.json").read_text())
    worst: dict = {}
    for r in rows["collision_step_errors"]:
        key = (r["law"], r["frac"])
        worst[key] = max(worst.get(key, 0.0), r["e_n_phasemean_max"], r["e_t_phasemean_max"])
    for law in ("hooke", "hertz"):
        within = [Fraction(f) for (lw, f), e in worst.items() if lw == law and e <= STEP_ERROR_TOLERANCE]
        assert max(within) == Fraction(1, DEFAULT_STEPS_PER_CONTACT), (law, sorted(worst.items()))
