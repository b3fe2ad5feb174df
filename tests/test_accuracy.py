"""The non-chaotic accuracy measures (aeolian.dem.accuracy, benchmarks/bench_accuracy.py): the collision batch
against the engines' own discretisation of the analytic Hooke collision, the layout's geometry, the paired
statistics, and the splash measure's reproducibility."""

import math

import numpy as np
import pytest

from aeolian.dem import accuracy as A
from aeolian.dem import probes
from aeolian.engines import run_in_process
from aeolian.scene import resolve

PHASES = 8


def test_layout_touches_at_t0():
    """Every pair's centres are 1 apart at its t0 (no earlier): the contact starts where the layout says."""
    atoms, meta = A.collision_layout(0.03, 0.0015)
    for p, m in enumerate(meta):
        a, b = atoms[2 * p], atoms[2 * p + 1]
        r0 = np.array([b[3] - a[3], b[4] - a[4]])
        w = np.array([b[5] - a[5], b[6] - a[6]])
        assert np.hypot(*(r0 + w * m["t0"])) == pytest.approx(1.0, abs=1e-12)
        assert np.hypot(*(r0 + w * 0.999 * m["t0"])) > 1.0
        assert np.hypot(*w) == pytest.approx(m["v"])


def test_verlet_converges_to_the_analytic_restitution():
    """The discrete model of the engines' step tends to e = 0.9 as dt -> 0: the largest error over the contact's
    phase on the step grid falls like dt/t_c (measured 0.17-0.21 dt/t_c from t_c/10 to t_c/640), while the mean
    over phases stays within 3e-4 of e, so it is the analytic solution plus the step's error."""
    c = A.numerics(resolve("smoke"), "hooke", 0.03).contact_coefficients()
    for frac in (1 / 10, 1 / 80, 1 / 640):
        dt = frac * 0.03
        e = np.array([A.verlet_head_on(c["kn"], c["m_eff"], c["gamma_n"], 1.0, dt, 0.015 + (k + 0.5) / 32 * dt)[0]
                      for k in range(32)]) - 0.9
        assert 0.15 * frac < np.abs(e).max() < 0.25 * frac
        assert abs(e.mean()) < 3e-4


def test_paired_statistics():
    ref = np.array([1.0, 2.0, 3.0, 4.0])
    p = A.paired(ref + np.array([0.1, 0.1, 0.12, 0.08]), ref)
    assert p["diff"] == pytest.approx(0.1) and p["rel"] == pytest.approx(0.04)
    assert p["sem"] == pytest.approx(np.std([0.0, 0.0, 0.02, -0.02], ddof=1) / 2)
    assert p["resolved"]
    q = A.paired(ref + np.array([1.0, -1.0, 1.0, -1.2]), ref)
    assert not q["resolved"]
    assert A.paired(ref, ref)["resolved"]  # identical everywhere: an exact zero
    assert A.paired(np.array([1.0, np.nan, 2.0]), np.array([1.0, 1.0, np.nan]))["n"] == 1


def _head_on(engine, law: str, t_c: float, frac: float, speeds) -> list:
    """Head-on pairs at PHASES phases through the real deck: collision_measures' rows."""
    dt = frac * t_c
    atoms, meta = A.collision_layout(t_c, dt, speeds=speeds, angles=(90.0,), phases=PHASES)
    scene = A.collision_scene(resolve("smoke"), law, t_c, len(meta))
    return A.collision_measures(probes.collide(engine, scene, atoms, A.collision_steps(t_c, dt), dt), meta)


@pytest.mark.engine
@pytest.mark.parametrize("engine", ["lammps", "liggghts"])
def test_default_numerics_restitution_is_the_analytic_within_its_step_error(engine):
    """The smoke scene's numerics (Hooke, t_c = 0.03, dt = t_c/20) head on at speeds 1-30: each engine's e_n is
    the velocity-Verlet map of the analytic law at that contact phase (A.verlet_head_on, to 1e-7), so it departs
    from the analytic e = 0.9 by no more than that map's largest error over a dense sweep of phases (measured
    ~1%: the contact falls anywhere on the step grid), and the contact lasts t_c within one step."""
    sc = resolve("smoke")
    frac = sc.dt / sc.contact.t_c
    c = sc.contact_coefficients()
    rows = run_in_process(engine, _head_on, "hooke", sc.contact.t_c, frac, (1.0, 10.0, 30.0), timeout=300)
    dt = sc.dt
    bound = max(abs(A.verlet_head_on(c["kn"], c["m_eff"], c["gamma_n"], 1.0, dt, 0.5 * sc.contact.t_c + k / 200 * dt)[0]
                    - sc.contact.restitution) for k in range(200))
    assert 0.002 < bound < 0.02  # the step's own error is not negligible at t_c/20
    for r in rows:
        assert r["clean"]
        e, steps = A.verlet_head_on(c["kn"], c["m_eff"], c["gamma_n"], r["v"], dt, r["t0"])
        assert r["e_n"] == pytest.approx(e, abs=1e-7), r
        assert r["steps"] == steps
        assert abs(r["e_n"] - sc.contact.restitution) <= bound + 1e-7
        assert r["duration"] == pytest.approx(sc.contact.t_c, abs=dt)


@pytest.mark.engine("lammps")
def test_hertz_head_on_tends_to_its_integrated_law():
    """Hertz at t_c/80, head on: e_n and the duration within 0.3% of the integration of the law's equation
    (aeolian.scene.hertz_collision) at each speed."""
    sc = A.numerics(resolve("smoke"), "hertz", 0.03)
    rows = run_in_process("lammps", _head_on, "hertz", 0.03, 1 / 80, (1.0, 10.0), timeout=300)
    for r in rows:
        e, t = A.analytic_head_on(sc, r["v"])
        assert r["e_n"] == pytest.approx(e, rel=3e-3)
        assert r["duration"] == pytest.approx(t, rel=3e-3)


@pytest.fixture(scope="module")
def bed(tmp_path_factory) -> list:
    from aeolian.dem.bed import prepare_bed

    where = prepare_bed(resolve("smoke").with_overrides({"domain.Lx": 20.0}), "lammps", tmp_path_factory.mktemp("b"))
    return probes.read_bed(where / "bed.data")


def _twice(engine, scene: dict, bed: list, points) -> tuple:
    return (A.splash_child(engine, scene, bed, points, None, 20.0, t_end=0.5),
            A.splash_child(engine, scene, bed, points[::-1], None, 20.0, t_end=0.5))


@pytest.mark.engine("lammps")
def test_splash_is_reproducible(bed):
    """The same bed and impact point give the same splash, in one engine process (in either order, the system
    cleared between impacts) and in another: the paired comparison between numerics rests on it."""
    scene = A.numerics(resolve("smoke").with_overrides({"domain.Lx": 20.0}), "hooke", 0.03).to_dict()
    points = [3.1, 12.7]
    first, reverse = run_in_process("lammps", _twice, scene, bed, points, timeout=300)
    again, _ = run_in_process("lammps", _twice, scene, bed, points, timeout=300)
    def plain(rows):  # NaN (no ejecta) compares unequal to itself
        return [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()} for r in rows]
    assert plain(first) == plain(reverse[::-1]) == plain(again)
    assert any(m["displaced"] > 0 for m in first)  # the impact moved the bed
