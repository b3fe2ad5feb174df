"""LAMMPS on MPI ranks (aeolian dem run --ranks N; docs/mpi.md).

Fast: the rank count's validation and the domain split. Slow: a coupled smoke run on 2 ranks (the mpich wheel's
mpiexec) closes its momentum budget and carries a flux in the band of the 1-rank runs, and a 2-rank run killed after
its first restart resumes on 1 rank without a gap or a duplicated row.

Why one 2-rank run and a band, not an ensemble: Q of one 120-unit smoke run has a ~10% error that is itself ~35%
uncertain, so "the same Q at 1 and 2 ranks within the ensemble error" needs several seeds per rank count (six runs of
240 time units, ~15 min on 2 cores): benchmarks/bench_mpi.py ensemble does that once and writes
benchmarks/results/mpi_ensemble.json (docs/mpi.md, "Same physics"). The test checks what one run can: the budget,
which closes in every run to its own accuracy, and Q within a loose band around the serial ensemble's mean.
"""

import json
import os
import signal
import time

import numpy as np
import pandas as pd
import pytest

from aeolian.dem import _mpi
from aeolian.dem.runner import check_ranks, run
from aeolian.scene import resolve
from dem_cli import dem, wait_for

# The serial smoke runs of benchmarks/results/mpi_ensemble.json (3 seeds, 240 time units, steady windows from t ~ 100):
# Q = 1.27 +- 0.07, single runs 1.17-1.41 (and 1.15-1.49 on 2 ranks). One 120-unit run, still near the end of the
# transport's growth, lies within 0.6-1.5 times that mean. The band is loose on purpose: the sharp check of the
# reductions is the budget (a wind that saw one rank's drag only, or every rank's twice, misses tau by ~50-100%)
Q_BAND = (0.75, 1.9)


def test_ranks_are_checked():
    assert check_ranks(1, "liggghts") == 1 and check_ranks(4, "lammps") == 4
    for bad in (0, -2, 1.5, "two"):
        with pytest.raises(ValueError, match="whole number"):
            check_ranks(bad, "lammps")
    with pytest.raises(ValueError, match="only the LAMMPS engine"):
        check_ranks(2, "liggghts")


def test_the_box_is_split_along_the_bed_only():
    assert "processors      * 1 1" in _mpi.processors_line(resolve("smoke"), 2)
    three_d = resolve("smoke").with_overrides(["domain.kind=3d", "domain.Ly=8"])
    assert "processors      * * 1" in _mpi.processors_line(three_d, 4)


def test_a_resumed_rank_adds_the_saved_profile_sums_once():
    from aeolian.profiles import ProfileAccumulator

    acc = ProfileAccumulator(np.linspace(0, 10, 11), 100.0, block_time=5.0, frame_dt=1.0)
    acc.add_frame(np.array([1.5, 2.5]), 0.5, np.ones((2, 3)), t=1.0)
    st = acc.state()
    other = ProfileAccumulator.from_state(_mpi.zero_profile_sums(st))
    assert other.nframes == acc.nframes and not other.sums.any() and sorted(other.blocks) == sorted(acc.blocks)
    assert all(not part[0].any() for part in other.blocks.values())



@pytest.fixture(scope="module")
def root(tmp_path_factory):
    pytest.importorskip("mpi4py")
    return tmp_path_factory.mktemp("mpi")


@pytest.mark.slow
@pytest.mark.engine("lammps")
def test_two_ranks_close_the_budget_with_the_serial_flux(root):
    out = root / "two"
    sc = resolve("smoke").with_overrides(["time.duration=120", "outputs.profiles.start=60"])
    summary = run(sc, "lammps", out, beds=root / "beds", progress=False, ranks=2)
    assert summary["mpi_last_start"]["ranks"] == 2 and summary["mpi_last_start"]["wind_reductions"] > 0
    assert "2 by 1 by 1 MPI processor grid" in (out / "engine.log").read_text()
    s = pd.read_csv(out / "series.csv")
    steps = s.step.to_numpy()
    assert np.all(np.diff(steps)[:-1] == steps[0]) and s.t.iloc[-1] == pytest.approx(120.0, abs=0.01)
    late = s[s.t >= 60.0]
    tau = summary["tau"]
    drag, wall = late.drag_fx.mean(), late.tau_f_wall.mean()
    # the wind gives the grains of both ranks exactly what it loses: drag + bottom stress = tau, as on one rank
    assert abs(drag + wall - tau) < 0.02 * tau, (drag / tau, wall / tau)
    assert drag <= 1.02 * tau
    res = summary["budget"]["residual"]
    assert abs(res["mean"]) < max(3 * res["err"], 0.02), res
    q = summary["Q"]["mean"]
    assert Q_BAND[0] < q < Q_BAND[1], summary["Q"]
    assert late.moving.mean() > 5 and late.top_hits.sum() == 0
    # the profiles are the whole bed's, each frame counted once: the volume fraction integrates to all grains' volume
    _profiles_hold_every_grain_once(out, summary, sc)


def _profiles_hold_every_grain_once(out, summary, sc):
    from aeolian import decks

    prof = pd.read_csv(out / "profiles.csv")
    atoms = decks.read_data_atoms(os.path.join(summary["paths"]["bed"], "bed.data"))
    volume = float(np.sum(np.pi / 6.0 * atoms["diameter"] ** 3)) / (sc.domain.Lx * sc.domain.Ly)
    assert float(np.sum(prof.phi * (prof.z_hi - prof.z_lo))) == pytest.approx(volume, rel=1e-6)


@pytest.mark.slow
@pytest.mark.engine("lammps")
def test_a_two_rank_run_killed_resumes_on_one_rank(root):
    out = root / "resume"
    sets = ["--set", "time.duration=24", "--set", "outputs.restart_every=8", "--set", "outputs.profiles.start=4"]
    common = ["run", "smoke", "--engine", "lammps", "--out", str(out), "--beds", str(root / "beds"), "--no-progress",
              *sets]
    p = dem(*common, "--ranks", "2", start_new_session=True)
    wait_for(out, 11.0, p)  # past the first restart (t = 8), then kill
    os.killpg(p.pid, signal.SIGKILL)  # the CLI; its launcher and ranks die with it (PR_SET_PDEATHSIG)
    p.wait()
    time.sleep(1.0)
    before = pd.read_csv(out / "series.csv.partial")
    n_before = len(before)
    time.sleep(1.0)
    assert len(pd.read_csv(out / "series.csv.partial")) == n_before, "ranks still write after their caller died"
    q = dem(*common, "--ranks", "1")
    _, err = q.communicate(timeout=600)
    assert (out / "DONE").exists(), err
    s = pd.read_csv(out / "series.csv")
    steps = s.step.to_numpy()
    total = round(24 / resolve("smoke").dt)
    assert np.all(np.diff(steps)[:-1] == steps[0]) and steps[-1] == total  # one row per chunk, none lost or twice
    (resume_deck,) = out.glob("transport-resume-*.lmp")
    step0 = int(resume_deck.stem.split("-")[-1])
    assert 0 < step0 <= 8 / resolve("smoke").dt + 1e-9
    assert "processors" not in resume_deck.read_text()  # the resumed start is the serial path
    kept = before[before.step <= step0]
    pd.testing.assert_frame_equal(s.iloc[: len(kept)].reset_index(drop=True), kept.reset_index(drop=True))
    assert s.Q.iloc[len(kept):].mean() > 0
    # the profiles from t = 4 span the kill: the frames of the 2-rank part counted once, with both ranks' grains
    summary = json.loads((out / "summary.json").read_text())
    _profiles_hold_every_grain_once(out, summary, resolve("smoke"))


@pytest.mark.slow
@pytest.mark.engine("lammps")
def test_a_blow_up_on_two_ranks_stops_with_the_serial_message(root):
    """The time step forced to 2/3 of the contact time (as tests/test_dem_coupled.py does on one rank): the ranks
    lose atoms together, the launcher ends, and the run stops with the blow-up's cause and fix (exit 3), FAILED and
    no complete output."""
    out = root / "blowup"
    p = dem("run", "smoke", "--engine", "lammps", "--out", str(out), "--beds", str(root / "beds"), "--no-progress",
             "--set", "time.duration=10", "--engine-command", "timestep 0.02", "--ranks", "2")
    _, err = p.communicate(timeout=600)
    assert p.returncode == 3, err
    assert "blow-up" in err and "time.dt" in err and "0.02" in err and "Traceback" not in err
    assert (out / "FAILED").exists() and not (out / "summary.json").exists() and not (out / "DONE").exists()
