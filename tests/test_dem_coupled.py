"""Coupled smoke runs on both engines (slow stage): sustained transport, the momentum path wind -> grains -> glued
layer, the same Q on LAMMPS and LIGGGHTS, resume after a kill, and a blow-up that
stops with a clear message.

Coupled smoke runs (~1040 grains, 240 time units: the smoke example's 120 still end in the growth of the transport
after the launch; the tests average over t >= 120, the summaries over the run record's steady window) for three
seeds per engine, i.e. three independent beds and launches, two
runs at a time (each run is its own engine process). The first seed's run serves every single-run test of that
engine. The smoke scene's contact law (friction 0.5, no tangential dashpot) is the same on both engines, LAMMPS on
pair granular (the transport decks' form: LIGGGHTS' contact lever in the torque); with a tangential dashpot
(contact.tangential_damping > 0) their Coulomb caps differ, and so does their Q. Three seeds resolve a ~30%
difference; the 36-seed ensembles that resolve the contact lever's effect are in docs/dem.md ("LAMMPS against
LIGGGHTS, contact by contact"). The wind solver alone (law of the wall to 1e-6, smooth-wall viscous
sublayer + log law, prescribed tau_g against solve_ivp) is tested in tests/test_wind.py; one grain in a prescribed
wind in tests/test_coupling.py.
"""

import json
import os
import signal
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pandas as pd
import pytest

from aeolian.dem import record
from aeolian.dem.runner import run
from aeolian.provenance import software
from aeolian.scene import resolve
from dem_cli import dem, wait_for

pytestmark = [pytest.mark.slow, pytest.mark.engine("lammps", "liggghts")]

ENGINES = ("lammps", "liggghts")
SEEDS = (10007, 10009, 10037)  # primes above 10000 (LIGGGHTS); each seed makes its own bed and launch
DURATION, STEADY_FROM = 240.0, 120.0
SMOKE = [f"time.duration={DURATION}", f"outputs.profiles.start={STEADY_FROM}"]  # profiles from STEADY_FROM


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return tmp_path_factory.mktemp("dem")


@pytest.fixture(scope="module")
def ensemble(root):
    """{engine: [(summary, series) per seed]} of coupled smoke runs, two at a time."""
    def one(engine, seed):
        out = root / f"smoke-{engine}-{seed}"
        summary = run(resolve("smoke").with_overrides([*SMOKE, f"seed={seed}"]), engine, out,
                      beds=root / "beds", progress=False)
        return summary, pd.read_csv(out / "series.csv")

    jobs = [(e, s) for s in SEEDS for e in ENGINES]
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda job: one(*job), jobs))
    return {e: [r for (je, _), r in zip(jobs, results) if je == e] for e in ENGINES}


@pytest.fixture(scope="module")
def smoke(ensemble):
    """{engine: (summary, series)} of the first seed's run."""
    return {e: runs[0] for e, runs in ensemble.items()}


@pytest.mark.parametrize("engine", ENGINES)
def test_transport_is_sustained(smoke, engine):
    summary, s = smoke[engine]
    q = summary["Q"]  # over the run record's steady window (MSER-5 on Q(t): at most the second half)
    assert summary["t_end"] == pytest.approx(DURATION) and q["t_start"] <= STEADY_FROM + 1.0
    assert q["t_start"] == summary["window"]["t_start"] and q["t_end"] == pytest.approx(DURATION, abs=0.01)
    late = s[s.t >= STEADY_FROM]
    blocks = [late[(late.t >= a) & (late.t < a + 10)] for a in np.arange(STEADY_FROM, DURATION, 10.0)]
    # every 10-time-unit block of the steady half still has grains in flight and a flux of the steady size
    for b in blocks:
        assert b.moving.mean() > 5, (engine, b.t.iloc[0], b.moving.mean())
        assert b.Q.mean() > 0.5 * q["mean"], (engine, b.t.iloc[0], b.Q.mean())
    assert q["mean"] > 10 * q["err"] > 0  # a flux well resolved above its noise
    # the wind stays bounded: never above the clean wind over the bare floor (the most a wind without grains gets),
    # never stalled
    from aeolian.coupling import Coupler

    clean = Coupler(resolve("smoke")).u[-1]
    assert s.u_top.max() < clean and late.u_top.min() > 0.3 * clean, (s.u_top.max(), late.u_top.min(), clean)


@pytest.mark.parametrize("engine", ENGINES)
def test_glued_layer_takes_the_total_drag(smoke, engine):
    """Steady state: the wind's momentum tau - tau_f(bottom of the wind) goes into the grains as drag and through the
    contacts into the glued layer (mean streamwise force on it per bed area), each within 5%.

    The window of a CI-length run may still drift: the glued force is compared after adding the momentum the grains
    gained in the window, dQ/T (Q of Eq. S5 is the grains' streamwise momentum per bed area), zero on average in
    steady state; it is reported next to the raw force."""
    summary, s = smoke[engine]
    late = s[s.t >= STEADY_FROM]
    tau = summary["tau"]
    supplied = tau - late.tau_f_wall.mean()  # tau times the bed area, less the fluid stress left at the bottom
    assert supplied > 0.9 * tau  # the grains take nearly all of it (tau_f at the wall is small)
    assert late.drag_fx.mean() == pytest.approx(supplied, rel=0.05), (engine, late.drag_fx.mean(), supplied)
    ends = late.Q.iloc[:4].mean(), late.Q.iloc[-4:].mean()  # Q at the window's ends (2 time units each)
    gained = (ends[1] - ends[0]) / (late.t.iloc[-4:].mean() - late.t.iloc[:4].mean())
    glued = late.glued_fx.mean() + gained
    assert glued == pytest.approx(supplied, rel=0.05), (engine, late.glued_fx.mean(), gained, supplied)
    # the summary's budget: the same means over its own window, the residual (drag + tau_f_wall - tau)/tau with it
    budget, window = summary["budget"], s[s.t >= summary["window"]["t_start"]]
    assert budget["drag_fx"]["mean"] == pytest.approx(window.drag_fx.mean(), rel=1e-9)
    res = (window.drag_fx + window.tau_f_wall - tau) / tau
    assert budget["residual"]["mean"] == pytest.approx(res.mean(), rel=1e-9) and budget["residual"]["err"] > 0


@pytest.fixture(scope="module")
def hard_cases(root):
    """The two runs the momentum fix is checked on, side by side: a strong wind (tau = 0.1, 10 tau_t) with the
    mixing-length closure, and the fully rough closure near threshold (tau = 0.025)."""
    cases = {"strong": ["fluid.tau=0.1"], "rough": ["fluid.tau=0.025", "wind.closure=fully_rough"]}

    def one(name):
        out = root / f"case-{name}"
        sc = resolve("smoke").with_overrides(["time.duration=120", "outputs.profiles.start=60", *cases[name]])
        return run(sc, "lammps", out, beds=root / "beds", progress=False), pd.read_csv(out / "series.csv")

    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(zip(cases, pool.map(one, cases)))


@pytest.mark.parametrize("case", ["strong", "rough"])
def test_momentum_budget_closes(hard_cases, case):
    """Steady state: the grains take no more than the wind supplies. The time-mean drag on all grains plus the fluid
    stress left at the bottom of the wind is tau within 2%, and the drag alone is at most 1.02 tau (the quasi-steady
    wind with a clipped tau_g gave 1.17 tau at s = 2000, tau = 0.1)."""
    summary, s = hard_cases[case]
    late = s[s.t >= 60.0]
    tau = summary["tau"]
    drag, wall = late.drag_fx.mean(), late.tau_f_wall.mean()
    assert abs(drag + wall - tau) < 0.02 * tau, (case, drag / tau, wall / tau)
    assert drag <= 1.02 * tau, (case, drag / tau)


def test_fully_rough_closure_transports_near_threshold(hard_cases):
    """tau = 0.025 (~2.5 tau_t): the fully rough closure sustains transport through the second half of the run."""
    summary, s = hard_cases["rough"]
    late = s[s.t >= 60.0]
    for a in (60.0, 80.0, 100.0):  # every 20-unit block still has a flux
        block = late[(late.t >= a) & (late.t < a + 20)]
        assert block.Q.mean() > 0.05 and block.moving.mean() > 0.5, (a, block.Q.mean(), block.moving.mean())


def test_settled_beds_are_random(ensemble, root):
    """The beds the runs start from are random packings, not crystals: the layer order parameter of their centres
    (aeolian.dem.bed.layering) is below 4 times that of random heights, i.e. a structure factor S(k) < 16 at the
    layer spacing, where a dense random packing has S ~ 2-5 and rows on a plane have order ~1 (S ~ N)."""
    beds = list((root / "beds").glob("*/bed.json"))
    assert len(beds) >= 2 * len(SEEDS)
    for meta in (json.loads(b.read_text()) for b in beds):
        assert meta["layering"] < 4 * meta["layering_random"], meta
        assert meta["n_glued"] > 0.5 * meta["keys"]["domain"]["Lx"]  # a whole bottom layer is glued


def _engine_flux(runs) -> tuple[float, float]:
    """Mean Q of independent runs and its error: the larger of the runs' own (autocorrelation) errors combined and
    the scatter of the run means (a 120-unit window holds only ~4 autocorrelation times, so one run's error bar is
    itself uncertain by ~35%; the seed scatter checks it)."""
    q = np.array([r["Q"]["mean"] for r, _ in runs])
    e = np.array([r["Q"]["err"] for r, _ in runs])
    internal = float(np.sqrt((e**2).sum())) / q.size
    external = float(q.std(ddof=1)) / np.sqrt(q.size)
    return float(q.mean()), max(internal, external)


def test_engines_give_the_same_flux(ensemble):
    """LAMMPS and LIGGGHTS on the smoke scene: the same mean Q over three seeds each, within two combined standard
    errors. Three seeds resolve a ~30% difference only: this checks that both engines run the same coupled scene.
    The contact detail that moved Q by 8-10% between the engines (the lever in the torque) is resolved where it
    can be, contact by contact (test_contacts.py: test_impacts_follow_the_contact_law,
    test_legacy_pair_takes_the_radius_as_lever, test_engines_splash_alike_on_one_bed), and over 36 seeds in
    BENCHMARKS.md, "Engine agreement"."""
    (qa, ea), (qb, eb) = (_engine_flux(ensemble[e]) for e in ENGINES)
    per_run = {e: [(round(r["Q"]["mean"], 4), round(r["Q"]["err"], 4), r["Q"]["status"]) for r, _ in ensemble[e]]
               for e in ENGINES}
    print(f"Q per run (mean, error): {per_run}; engines {qa:.4f} +- {ea:.4f}, {qb:.4f} +- {eb:.4f}")  # pytest -rP
    assert abs(qa - qb) < 2.0 * float(np.hypot(ea, eb)), (qa, ea, qb, eb, per_run)
    # the comparison resolves a ~30% difference between the engines (three seeds: each error is itself ~40% uncertain)
    assert max(ea / qa, eb / qb) < 0.15, per_run


def test_killed_run_resumes_without_gap_or_duplicate(root):
    out = root / "resume"
    sets = ["--set", "time.duration=24", "--set", "outputs.restart_every=8", "--set", "outputs.profiles.start=12"]
    p = dem("run", "smoke", "--engine", "lammps", "--out", str(out), "--beds", str(root / "beds"), "--no-progress",
             *sets, start_new_session=True)
    wait_for(out, 11.0, p)  # past the first restart (t = 8), then kill
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    assert not (out / "DONE").exists() and not (out / "summary.json").exists() and not (out / "series.csv").exists()
    before = pd.read_csv(out / "series.csv.partial")
    assert before.t.max() >= 10.5
    q = dem("run", "smoke", "--engine", "lammps", "--out", str(out), "--beds", str(root / "beds"), "--no-progress",
             *sets)
    _, err = q.communicate(timeout=600)
    assert (out / "DONE").exists(), err
    # 24 time units hold no steady mean of Q with its error: the summary says so, and the exit code with it
    assert q.returncode == record.exit_code(json.loads((out / "summary.json").read_text())) != 0, err
    s = pd.read_csv(out / "series.csv")
    steps = s.step.to_numpy()
    total = round(24 / resolve("smoke").dt)
    assert np.all(np.diff(steps)[:-1] == steps[0]) and steps[-1] == total  # one row per chunk, none lost or twice
    assert 0 < steps[-1] - steps[-2] <= steps[0]
    assert s.t.iloc[-1] == pytest.approx(24.0)
    # the rows kept from before the kill are those up to the restart, unchanged
    (resume_deck,) = out.glob("transport-resume-*.lmp")
    step0 = int(resume_deck.stem.split("-")[-1])
    assert 0 < step0 <= 8 / resolve("smoke").dt + 1e-9  # resumed from the restart written at t ~ 8
    kept = before[before.step <= step0]
    pd.testing.assert_frame_equal(s.iloc[: len(kept)].reset_index(drop=True), kept.reset_index(drop=True))
    assert s.Q.iloc[len(kept):].mean() > 0  # transport goes on after the resume
    summary = json.loads((out / "summary.json").read_text())
    assert summary["t_end"] == pytest.approx(24.0)
    # both starts are on record, the resume with the time the killed start had reached, and the code of each
    first, second = record.RunRecord(out).read_starts()
    assert first["t_before"] == 0.0 and second["t_before"] >= 10.5
    assert summary["software"]["starts"] == 2 and summary["software"]["commits"] == [software()["commit"]]


def test_blow_up_stops_with_cause_and_fix_and_no_complete_output(root):
    """The time step forced to 2/3 of the contact time behind the validator's back (an unvalidated engine command):
    the contact integration diverges within the first chunks."""
    out = root / "blowup"
    p = dem("run", "smoke", "--engine", "lammps", "--out", str(out), "--beds", str(root / "beds"), "--no-progress",
             "--set", "time.duration=10", "--engine-command", "timestep 0.02")
    _, err = p.communicate(timeout=600)
    assert p.returncode == 3, err
    assert "blow-up" in err and "time.dt" in err and "contact.t_c" in err and "0.02" in err
    assert "Traceback" not in err
    assert (out / "FAILED").exists() and "time.dt" in (out / "FAILED").read_text()
    for complete in ("summary.json", "DONE", "series.csv"):
        assert not (out / complete).exists(), complete
