"""The run record (aeolian.dem.record): the steady-state rule and the errors on constructed series with exact
answers, the lock (one writer per directory, no stale lock after kill -9, not held by exec'd children), atomic
writes, the series file across a resume, the identity check, the summary statistics and statuses, and the readers
(analysis, report, clear_stale_run) that go through it. Engine-driven checks are at the end (slow)."""

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.signal import lfilter

from aeolian.dem import record as rec
from aeolian.dem.record import FileLock, Locked, RunRecord
from aeolian.scene import resolve
from aeolian.stats import drift, mean_error
from dem_cli import dem, wait_for

ROOT = Path(__file__).resolve().parent.parent


def ar1(rho: float, n: int, seed: int, sigma_e: float = 1.0) -> np.ndarray:
    """x_k = rho x_{k-1} + e_k, started in its stationary distribution (variance sigma_e^2 / (1 - rho^2))."""
    rng = np.random.default_rng(seed)
    e = sigma_e * rng.normal(size=n)
    e[0] /= np.sqrt(1 - rho**2)
    return lfilter([1.0], [1.0, -rho], e)


def series_frame(q: np.ndarray, dt: float = 0.5, **cols) -> pd.DataFrame:
    t = dt * np.arange(1, q.size + 1)
    return pd.DataFrame({"t": t, "step": np.arange(1, q.size + 1) * 330, "Q": q, **cols})


# ------------------------------------------------------------------------------------------ the steady-state rule
def test_ramp_then_plateau_starts_at_the_change_point():
    """Q rising linearly to a plateau at row 300 of 2000 (noise AR(1), rho = 0.8, stationary std sigma): the window
    starts between the row where the ramp comes within 3 sigma of the plateau (MSER keeps a transient tail lost in
    the noise) and 3 MSER batches after the change point; the window is steady, its mean the plateau's within 4
    errors."""
    n, change, plateau, rho, sigma_e = 2000, 300, 1.0, 0.8, 0.05
    noise = ar1(rho, n, seed=11, sigma_e=sigma_e)
    q = np.minimum(np.arange(n) / change, 1.0) * plateau + noise
    s = series_frame(q)
    w = rec.steady_window(s)
    i0 = int(np.searchsorted(s.t, w.t_start))
    sigma = sigma_e / np.sqrt(1 - rho**2)
    assert change * (1 - 3 * sigma / plateau) <= i0 <= change + 15, i0
    est = rec.estimate(w.select(s).t, w.select(s).Q)
    assert w.status == est["status"] == rec.OK
    assert abs(est["mean"] - plateau) < 4 * est["err"]


def test_linear_drift_throughout_is_not_steady():
    """Q drifting by 20% over the run, noise 5% of Q (AR(1), rho = 0.8): not steady, whatever MSER keeps."""
    n = 2000
    q = 1.0 + 0.2 * np.arange(n) / n + ar1(0.8, n, seed=12, sigma_e=0.05 * np.sqrt(1 - 0.8**2))
    w = rec.steady_window(series_frame(q))
    assert w.status == rec.NOT_STEADY
    est = rec.estimate(w.select(series_frame(q)).t, w.select(series_frame(q)).Q)
    span = w.t_end - w.t_start
    assert est["drift"] == pytest.approx(0.2 * span / (0.5 * n), rel=0.2)  # the trend's change over the window


@pytest.mark.parametrize("rho, seed", [(0.5, 21), (0.9, 22), (0.95, 23)])
def test_stationary_ar1_is_ok_with_the_exact_error(rho, seed):
    """A stationary AR(1) series: status ok, and the error of the mean within 30% of the exact one,
    var/n (1 + rho)/(1 - rho) with var = sigma_e^2/(1 - rho^2) (large n; the window's n rows)."""
    x = 3.0 + ar1(rho, 20000, seed)
    s = series_frame(x)
    w = rec.steady_window(s)
    rows = w.select(s)
    est = rec.estimate(rows.t, rows.Q)
    var = 1.0 / (1 - rho**2)
    exact = np.sqrt(var / est["n"] * (1 + rho) / (1 - rho))
    assert w.status == est["status"] == rec.OK
    assert est["err"] == pytest.approx(exact, rel=0.3)
    assert abs(est["mean"] - 3.0) < 4 * exact
    assert est["tau_int"] == pytest.approx(0.5 * (1 + rho) / (2 * (1 - rho)), rel=0.3)  # dt = 0.5


def test_drift_error_is_the_exact_slope_error_of_ar1_noise():
    """The drift's error against the exact standard error of the least-squares change over the window for AR(1)
    noise, T sqrt(w^T C w) with w = (t - <t>)/S_tt and C_ij = var rho^|i-j|: within 30%; and a drift added to the
    noise is recovered within 3 errors."""
    rho, n = 0.9, 20000
    x = ar1(rho, n, seed=31)
    t = 0.5 * np.arange(n)
    k = np.arange(n)
    w = (t - t.mean()) / ((t - t.mean()) @ (t - t.mean()))
    acov = (1 / (1 - rho**2)) * rho**k  # C(|i - j|)
    # w^T C w = sum_k C(k) [2 - delta_k0] sum_i w_i w_{i+k}, the lag sums by FFT
    spec = np.fft.rfft(w, 2 * n)
    lagsum = np.fft.irfft(spec * np.conj(spec), 2 * n)[:n]
    exact = (t[-1] - t[0]) * np.sqrt(acov[0] * lagsum[0] + 2 * (acov[1:] @ lagsum[1:]))
    change, err, _ = drift(t, x)
    assert err == pytest.approx(exact, rel=0.3)
    change2, err2, _ = drift(t, x + 0.5 * t / t[-1])
    assert abs(change2 - change - 0.5) < 1e-9 and abs(change2 - 0.5) < 3 * err2


def test_stationary_windows_are_rarely_called_not_steady():
    """Stationary AR(1) windows of 40 autocorrelation times (the record asks for >= 20): fewer than 1 in 20 is
    called not steady, 'ok' in most of the rest (a chance drift of 3 errors, nominally 0.3% for exact errors, is
    more frequent where the errors come from the window itself)."""
    rho = 0.9
    tau_rows = (1 + rho) / (2 * (1 - rho))
    n = int(40 * tau_rows)
    statuses = [rec.estimate(np.arange(n, dtype=float), ar1(rho, n, seed=1000 + i))["status"] for i in range(400)]
    assert statuses.count(rec.NOT_STEADY) < 0.05 * len(statuses)
    assert statuses.count(rec.OK) > 0.8 * len(statuses)


def test_short_and_empty_windows_say_so():
    assert rec.steady_window(None).status == rec.WINDOW_EMPTY
    assert rec.steady_window(series_frame(np.array([]))).status == rec.WINDOW_EMPTY
    few = series_frame(1 + ar1(0.5, 15, seed=3))
    assert rec.steady_window(few).status == rec.TOO_FEW
    est = rec.estimate(few.t, few.Q)
    assert est["status"] == rec.TOO_FEW and np.isfinite(est["mean"]) and np.isfinite(est["err"])  # numbers kept
    # a sinusoid of period P: autocorrelation cos(2 pi t/P), summed to its first zero tau_int = P/(2 pi); two
    # periods are 4 pi tau_int < 20 tau_int, twenty periods 40 pi tau_int
    period = 20.0
    for periods, status in ((2, rec.TOO_FEW), (20, rec.OK)):
        t = 0.5 * np.arange(int(periods * period / 0.5))
        est = rec.estimate(t, 1 + 0.3 * np.sin(2 * np.pi * t / period))
        assert est["tau_int"] == pytest.approx(period / (2 * np.pi), rel=0.1)
        assert est["status"] == status, (periods, est)
    # a fixed start after the end: empty
    w = rec.steady_window(series_frame(1 + ar1(0.5, 100, seed=5)), t_start=80.0, rule="t >= 80")
    assert w.status == rec.WINDOW_EMPTY and w.n == 0 and w.rule == "t >= 80"
    assert rec.estimate([], [])["status"] == rec.WINDOW_EMPTY
    const = rec.estimate(np.arange(50.0), np.full(50, 2.0))
    assert const["status"] == rec.OK and const["mean"] == 2.0 and const["err"] == 0.0


def test_mean_error_is_the_one_estimator():
    """The record's error is aeolian.stats.mean_error on the window's rows."""
    x = 1 + ar1(0.7, 500, seed=6)
    s = series_frame(x)
    est = rec.estimate(s.t, s.Q)
    assert (est["mean"], est["err"], est["tau_int"]) == mean_error(x, 0.5)


# ------------------------------------------------------------------------------------------ summary statistics
def test_series_statistics_measure_the_momentum_budget_and_the_top():
    """drag_fx = tau - tau_f_wall + noise: the residual (drag_fx + tau_f_wall - tau)/tau is 0 within 4 errors and
    its error is the noise's (white: sigma/tau/sqrt(n)); a row with top hits is counted and warned about."""
    n, tau, sigma = 1000, 0.05, 0.005
    rng = np.random.default_rng(8)
    wall = 0.002 + 0.0002 * rng.normal(size=n)
    drag = tau - wall + sigma * rng.normal(size=n)
    hits = np.zeros(n, int)
    hits[[100, 500, 501]] = [2, 1, 4]
    s = series_frame(1 + 0.05 * rng.normal(size=n), drag_fx=drag, tau_f_wall=wall, glued_fx=drag,
                     tau_f_surface=wall, moving=10.0 + rng.normal(size=n), zmax=50.0, top_hits=hits)
    st = rec.series_statistics(s, tau)
    res = st["budget"]["residual"]
    assert res["status"] == rec.OK and abs(res["mean"]) < 4 * res["err"]
    assert res["err"] == pytest.approx(sigma / tau / np.sqrt(res["n"]), rel=0.3)
    for k in rec.BUDGET_COLUMNS:
        assert st["budget"][k]["t_start"] == st["window"]["t_start"] and st["budget"][k]["n"] == st["window"]["n"]
    assert st["budget"]["drag_fx"]["mean"] == pytest.approx(tau - 0.002, abs=4 * st["budget"]["drag_fx"]["err"])
    assert st["top"] == {"hits": 7, "rows_with_hits": 3, "fraction_of_rows": 3 / n}
    assert len(st["warnings"]) == 1 and "3 of 1000 rows" in st["warnings"][0] and "wind.top" in st["warnings"][0]
    quiet = rec.series_statistics(s.assign(top_hits=0), tau)
    assert quiet["warnings"] == [] and quiet["top"]["hits"] == 0


def summary_of(series: pd.DataFrame, tau: float = 0.05, profiles=(0.15, 10.0), t_end=None) -> dict:
    st = rec.series_statistics(series, tau)
    w = rec.Window(**st["window"])
    t_end = float(series.t.iloc[-1]) if t_end is None else t_end
    summary = {"scene": resolve("smoke").to_dict(), **st, "profiles": rec.profile_window(*profiles, t_end, w)}
    summary["status"], summary["message"] = rec.run_status(summary)
    return summary


def test_statuses_give_distinct_exit_codes_and_a_message_saying_how_long_to_run():
    ok = summary_of(series_frame(1 + ar1(0.5, 2000, seed=9)))
    assert rec.run_status(ok) == (rec.OK, "") and rec.exit_code(ok) == rec.EXIT_OK == 0
    short = summary_of(series_frame(1 + ar1(0.95, 60, seed=10)))
    status, msg = rec.run_status(short)
    assert status == rec.TOO_FEW and rec.exit_code(short) == rec.EXIT_TOO_SHORT == 4
    need = float(msg.split("run to t >= ")[1].split()[0])
    assert need > short["Q"]["t_end"] and "\n" not in msg and "time.max_duration" in msg
    drifting = summary_of(series_frame(1 + 0.5 * np.arange(2000) / 2000 + 0.02 * ar1(0.5, 2000, seed=11)))
    assert rec.run_status(drifting)[0] == rec.NOT_STEADY and rec.exit_code(drifting) == rec.EXIT_NOT_STEADY == 5
    # the profile window: empty when it starts after the end; the run's status is the worse of the two
    late = summary_of(series_frame(1 + ar1(0.5, 2000, seed=9)), profiles=(0.15, 5000.0))
    assert late["profiles"]["status"] == rec.WINDOW_EMPTY and rec.run_status(late)[0] == rec.WINDOW_EMPTY
    assert "outputs.profiles.start" in rec.run_status(late)[1] and rec.exit_code(late) == rec.EXIT_TOO_SHORT
    assert len({rec.EXIT_OK, rec.EXIT_BLOWUP, rec.EXIT_TOO_SHORT, rec.EXIT_NOT_STEADY, rec.EXIT_LOCKED, 2}) == 6


def test_profile_window_says_where_it_differs_from_the_steady_window():
    s = series_frame(np.minimum(np.arange(1000) / 200, 1.0) + 0.02 * ar1(0.5, 1000, seed=12))
    w = rec.steady_window(s)
    before = rec.profile_window(0.15, 10.0, float(s.t.iloc[-1]), w)
    assert before["differs"] and before["status"] == rec.OK and "transient" in before["note"]
    assert f"{w.t_start:g}" in before["note"]
    after = rec.profile_window(0.15, w.t_start + 50, float(s.t.iloc[-1]), w)
    assert after["differs"] and "transient" not in after["note"]
    assert rec.profile_window(0.0, 10.0, 500.0, w) is None


# ------------------------------------------------------------------------------------------ atomic writes
def test_atomic_writes_use_a_temporary_name_of_this_process_and_leave_none(tmp_path):
    target = tmp_path / "sub" / "a.json"
    with rec.atomic_path(target) as tmp:
        assert tmp.name == f"a.json.{os.getpid()}.tmp" and tmp.parent == target.parent
        tmp.write_text("{}")
        assert not target.exists()
    assert target.read_text() == "{}"
    with pytest.raises(RuntimeError), rec.atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash")
    assert target.read_text() == "{}" and sorted(p.name for p in target.parent.iterdir()) == ["a.json"]
    rec.write_json(target, {"x": float("nan"), "y": np.float32(1.5), "z": np.arange(2)})
    assert json.loads(target.read_text()) == {"x": None, "y": 1.5, "z": [0, 1]}  # strict JSON
    rec.write_table(pd.DataFrame({"a": [1]}), tmp_path / "t.parquet")
    assert pd.read_parquet(tmp_path / "t.parquet").a.tolist() == [1]
    resolve("smoke").save(tmp_path / "scene.yaml")
    assert not list(tmp_path.rglob("*.tmp*"))


# ------------------------------------------------------------------------------------------ the lock
HOLD = """
import sys, time
from aeolian.dem.record import FileLock
lock = FileLock(sys.argv[1], "run directory X", shared=sys.argv[2] == "shared").acquire()
print("held", flush=True)
time.sleep(600)
"""


def hold(path: Path, shared: bool = False) -> subprocess.Popen:
    """A process holding the lock at `path` (it says 'held' when it has it)."""
    p = subprocess.Popen([sys.executable, "-c", HOLD, str(path), "shared" if shared else "exclusive"],
                         stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.stdout.readline().strip() == "held"
    return p


def test_a_second_writer_stops_at_once_naming_the_holder_and_kill_9_leaves_no_stale_lock(tmp_path):
    path = tmp_path / "run.lock"
    holder = hold(path)
    try:
        info = json.loads(path.read_text())
        assert info["pid"] == holder.pid and info["host"] and info["started"]
        t0 = time.monotonic()
        with pytest.raises(Locked, match=f"run directory X is in use by pid {holder.pid} on ") as exc:
            FileLock(path, "run directory X").acquire()
        assert time.monotonic() - t0 < 1.0 and "\n" not in str(exc.value)
        assert exc.value.holder["pid"] == holder.pid
        assert json.loads(path.read_text()) == info  # the failed attempt changed nothing
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    with FileLock(path, "run directory X") as lock:  # flock died with the holder
        assert lock.held and json.loads(path.read_text())["pid"] == os.getpid()
    assert path.read_text() == "" and not lock.held  # released: emptied, the file stays


def test_shared_holders_share_and_exclude_a_writer(tmp_path):
    path = tmp_path / "run.lock"
    reader = hold(path, shared=True)
    try:
        with FileLock(path, "d", shared=True):  # a second reader
            pass
        with pytest.raises(Locked, match=f"pid {reader.pid}"):  # named from the kernel's lock table
            FileLock(path, "d").acquire()
    finally:
        reader.kill()
        reader.wait()


def test_waiting_for_a_lock_says_who_holds_it(tmp_path):
    path = tmp_path / "bed.lock"
    holder = hold(path)
    said = []
    try:
        import threading
        threading.Timer(1.0, holder.kill).start()
        with FileLock(path, "bed B").acquire(wait=True, on_wait=said.append):
            pass
    finally:
        holder.wait()
    assert len(said) == 1 and f"bed B is in use by pid {holder.pid}" in said[0] and "waiting" in said[0]


def test_the_lock_is_not_held_by_a_child_started_with_exec(tmp_path):
    """multiprocessing "spawn" (the engine's child) and subprocess exec a new program: the lock file is opened
    close-on-exec, so the child neither holds the lock nor outlives the parent's hold on it."""
    path = tmp_path / "run.lock"
    with FileLock(path, "d"):
        child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
        try:
            time.sleep(0.3)
            fds = [os.readlink(f) for f in Path(f"/proc/{child.pid}/fd").iterdir()]
            assert str(path) not in fds
        finally:
            child.kill()
            child.wait()


def test_run_and_analysis_refuse_a_locked_directory_and_change_nothing(tmp_path, capsys):
    """`aeolian dem run` into a directory another process writes: exit 6 at once, one line naming the directory and
    the holder, no file changed; `aeolian analyze run` writing into it: the same (its shared lock)."""
    from aeolian.cli import main

    d = tmp_path / "run"
    scene = resolve("smoke")
    RunRecord(d).claim(scene, rec.run_identity(scene, "lammps"))
    series_frame(1 + ar1(0.5, 100, seed=1)).to_csv(d / "series.csv", index=False)
    holder = hold(RunRecord(d).lock_path)
    try:
        before = {p: hashlib.sha1(p.read_bytes()).hexdigest() for p in d.rglob("*") if p.is_file()}
        assert main(["dem", "run", "smoke", "--out", str(d), "--no-progress"]) == rec.EXIT_LOCKED
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and str(d) in err and f"pid {holder.pid}" in err
        assert main(["analyze", "run", str(d), "--out", str(d / "analysis.json")]) == rec.EXIT_LOCKED
        assert f"pid {holder.pid}" in capsys.readouterr().err
        after = {p: hashlib.sha1(p.read_bytes()).hexdigest() for p in d.rglob("*") if p.is_file()}
        assert after == before
        # written elsewhere, the analysis does not need the run's lock
        assert main(["analyze", "run", str(d), "--out", str(tmp_path / "analysis.json")]) == 0
    finally:
        holder.kill()
        holder.wait()


def workflow_script(name: str):
    """The module of workflow/scripts/<name>.py."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "workflow" / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_clear_stale_run_leaves_a_directory_being_written(tmp_path):
    main = workflow_script("clear_stale_run").main
    scene = resolve("smoke")
    scene_file = tmp_path / "scene.yaml"
    scene.save(scene_file)
    d = tmp_path / "run"
    other = scene.with_overrides(["fluid.tau=0.06"])
    RunRecord(d).claim(other, rec.run_identity(other, "lammps"))
    holder = hold(RunRecord(d).lock_path)
    try:
        assert main(str(scene_file), "lammps", str(d)) == rec.EXIT_LOCKED and d.exists()
    finally:
        holder.kill()
        holder.wait()
    assert main(str(scene_file), "lammps", str(d)) == 0 and not d.exists()  # another scene: removed


# ------------------------------------------------------------------------------------------ the directory
def test_identity_accepts_the_same_run_written_before_a_scene_key_was_added(tmp_path):
    scene = resolve("smoke")
    mine = rec.run_identity(scene, "lammps")
    old = json.loads(json.dumps(mine))
    del old["scene"]["time"]["max_duration"]  # run.json of a run from before time.max_duration
    (tmp_path / "run.json").write_text(json.dumps(old))
    r = RunRecord(tmp_path)
    assert r.holds(mine)
    r.claim(scene, mine)  # accepted
    assert not r.holds(rec.run_identity(scene.with_overrides(["time.max_duration=200"]), "lammps"))
    with pytest.raises(ValueError, match="another scene"):
        r.claim(scene, rec.run_identity(scene, "liggghts"))


def test_series_file_resumes_at_the_restart_step_in_the_current_columns(tmp_path):
    r = RunRecord(tmp_path)
    row = {c: 0 for c in rec.SERIES_COLUMNS}
    with r.open_series() as w:
        for k in range(1, 6):
            w.write({**row, "t": 0.5 * k, "step": 330 * k, "Q": 0.1 * k})
    with pytest.raises(ValueError, match="lacks column"):
        with r.open_series(990) as w:
            w.write({"t": 1.0})
    with r.open_series(990) as w:  # resumed from the restart at step 990: rows 4 and 5 are run again
        for k in (4, 5, 6):
            w.write({**row, "t": 0.5 * k, "step": 330 * k, "Q": 0.1 * k})
    s = r.read_series(partial=True)
    assert s.step.tolist() == [330 * k for k in range(1, 7)] and list(s.columns) == list(rec.SERIES_COLUMNS)
    # a partial series of an older column set (no top_hits) keeps its rows, the new column empty
    old = s.drop(columns="top_hits")
    old.to_csv(r.partial_series_path, index=False)
    with r.open_series(1320):
        pass
    s = r.read_series(partial=True)
    assert s.step.tolist() == [330 * k for k in range(1, 5)] and s.top_hits.isna().all()
    r.finish_series()
    assert r.read_series().equals(s) and r.read_series(partial=True) is None


def test_profile_blocks_are_written_when_the_accumulator_has_them(tmp_path):
    from aeolian.profiles import ProfileAccumulator, uniform_edges

    frame = (np.array([0.5, 1.2]), np.array([0.5, 0.5]), np.array([[1.0, 0, 0], [2.0, 0, 0]]))
    acc = ProfileAccumulator(uniform_edges(0, 4, 0.5), area=10.0)
    acc.add_frame(*frame)
    r = RunRecord(tmp_path)
    r.write_profiles(acc)
    assert r.read_profiles() is not None and r.read_profiles(blocks=True) is None  # no time blocks kept
    blocked = ProfileAccumulator(uniform_edges(0, 4, 0.5), area=10.0, block_time=1.0, frame_dt=0.5)
    for _ in range(4):  # frames at t = 0, 0.5, 1, 1.5: two blocks
        blocked.add_frame(*frame)
    r.write_profiles(blocked)
    blocks = r.read_profiles(blocks=True)
    assert sorted(set(blocks.block)) == [0, 1] and set(acc.profiles().columns) < set(blocks.columns)


def test_run_directory_of_finds_the_enclosing_run(tmp_path):
    scene = resolve("smoke")
    RunRecord(tmp_path / "run").claim(scene, rec.run_identity(scene, "lammps"))
    assert rec.run_directory_of(tmp_path / "run" / "analysis.json") == (tmp_path / "run").resolve()
    assert rec.run_directory_of(tmp_path / "run" / "dumps" / "x.csv") == (tmp_path / "run").resolve()
    assert rec.run_directory_of(tmp_path / "elsewhere.json") is None


# ------------------------------------------------------------------------------------------ readers
def fake_run_directory(d: Path, q: np.ndarray) -> dict:
    """A finished run directory as the runner writes it (summary through the record), without an engine."""
    scene = resolve("smoke")
    r = RunRecord(d)
    r.claim(scene, rec.run_identity(scene, "lammps"))
    n = q.size
    series_frame(q, tau_f_surface=0.001, z_b=9.5, drag_fx=0.049, tau_f_wall=0.001, glued_fx=0.049,
                 moving=10.0, zmax=40.0, top_hits=0).to_csv(r.series_path, index=False)
    s = r.read_series()  # as the runner reads it
    st = rec.series_statistics(s, scene.fluid.tau)
    summary = {"scene": scene.to_dict(), "engine": "lammps", "tau": scene.fluid.tau, "n_grains": 1040,
               "t_end": float(s.t.iloc[-1]), **st,
               "profiles": rec.profile_window(0.0, 0.0, float(s.t.iloc[-1]), rec.Window(**st["window"]))}
    summary["status"], summary["message"] = rec.run_status(summary)
    r.write_summary(summary)
    assert n == len(s)
    return json.loads(r.summary_path.read_text())


def test_analysis_takes_the_summary_window_and_its_q(tmp_path):
    """`aeolian analyze run` takes the record's window: its Q is the summary's Q, number for number; with
    --start-fraction the window's rule says so."""
    from aeolian.cli import main

    n = 1200
    q = np.minimum(np.arange(n) / 150, 1.0) + 0.05 * ar1(0.8, n, seed=14)
    summary = fake_run_directory(tmp_path / "run", q)
    out = tmp_path / "run" / "analysis.json"
    assert main(["analyze", "run", str(tmp_path / "run"), "--out", str(out)]) == 0
    a = json.loads(out.read_text())
    assert a["Q"] == summary["Q"] and a["window"] == summary["window"] and a["steady_rule"] == rec.MSER_RULE
    assert a["taug_zb_series"]["mean"] == pytest.approx(0.049) and a["taug_zb_series"]["status"] == rec.OK
    assert main(["analyze", "run", str(tmp_path / "run"), "--start-fraction", "0.5", "--out", str(out)]) == 0
    b = json.loads(out.read_text())
    assert "--start-fraction" in b["window"]["rule"] and b["Q"]["t_start"] == pytest.approx(300.0, abs=1.0)
    runs = tmp_path / "runs.csv"
    assert main(["analyze", "collect", str(out), "--out", str(runs)]) == 0
    row = pd.read_csv(runs).iloc[0]
    assert row["Q"] == pytest.approx(b["Q"]["mean"]) and row["Q_err"] == pytest.approx(b["Q"]["err"])
    assert row["Q_status"] == b["Q"]["status"]


def test_report_lists_every_run_whose_status_is_not_ok(tmp_path):
    run_status_lines = workflow_script("report").run_status_lines
    fake_run_directory(tmp_path / "steady", 1 + 0.05 * ar1(0.5, 2000, seed=15))
    fake_run_directory(tmp_path / "short", 1 + 0.05 * ar1(0.95, 60, seed=16))
    fake_run_directory(tmp_path / "drifting", 1 + 0.5 * np.arange(2000) / 2000 + 0.02 * ar1(0.5, 2000, seed=17))
    text = "\n".join(run_status_lines([str(tmp_path / k) for k in ("steady", "short", "drifting", "missing")]))
    assert "(3 of 4)" in text and "`steady`" not in text
    assert "`short`: **too few samples**" in text and "`drifting`: **not steady**" in text
    assert "`missing`: no summary.json" in text
    assert "Every DEM run (1)" in "\n".join(run_status_lines([str(tmp_path / "steady")]))


def test_scene_caps_the_extension_at_max_duration():
    smoke = resolve("smoke")
    assert smoke.time.max_duration is None and smoke.duration_cap == smoke.time.duration
    assert smoke.with_overrides(["time.max_duration=300"]).duration_cap == 300.0
    with pytest.raises(ValueError, match=r"time.max_duration' = 60.*>= time.duration = 120"):
        smoke.with_overrides(["time.max_duration=60"])
    with pytest.raises(ValueError, match="time.max_duration"):
        smoke.with_overrides(["time.max_duration=long"])
    from aeolian.dem.runner import EXTEND_FRACTION, chunk_steps, segment_ends

    sc = smoke.with_overrides(["time.duration=20", "time.max_duration=31"])
    ends = segment_ends(sc)
    chunk = chunk_steps(sc)
    ext = chunk * round(EXTEND_FRACTION * 20 / (sc.dt * chunk))
    assert ends[0] == round(20 / sc.dt) and ends[-1] == round(31 / sc.dt) and len(ends) == 4
    assert 0 <= ends[1] - ends[0] - ext < chunk and ends[2] - ends[1] == ext  # extensions end on whole chunks
    assert all(e % chunk == 0 for e in ends[1:-1])
    assert segment_ends(smoke) == [round(120 / smoke.dt)]


def test_transport_that_died_out_is_final_and_one_moving_grain_is_not():
    """at_rest: true only when no grain moved in any measured row of the last span; a row with a moving grain in
    the span, a series shorter than the span or one without the column keeps the run going; rows of no callback
    (samples 0) are not measurements."""
    n = 400  # 200 time units of rows every 0.5
    moving = np.r_[np.full(100, 30.0), np.zeros(n - 100)]  # the launch dies out at t = 50
    noise = 1e-6 * ar1(0.5, n, seed=3)  # the creep of a bed at rest: never exactly zero
    s = series_frame(np.where(moving > 0, 1.0, 0.0) + noise, moving=moving, samples=33)
    assert rec.at_rest(s, 50.0) and rec.at_rest(s, 149.0)
    assert not rec.at_rest(s, 151.0)  # the span reaches back into the launch
    one = s.copy()
    one.loc[n - 20, "moving"] = 1.0  # a single grain set going 10 time units before the end
    assert not rec.at_rest(one, 50.0) and rec.at_rest(one, 9.0)
    assert not rec.at_rest(s.iloc[-20:], 50.0)  # 10 time units of rows cannot show 50 at rest
    assert not rec.at_rest(s.drop(columns="moving"), 50.0)
    gap = one.copy()
    gap.loc[n - 20, "samples"] = 0  # that row measured nothing
    assert rec.at_rest(gap, 50.0)


# ------------------------------------------------------------------------------------------ engine-driven (slow)
def _checksums(d: Path) -> dict:
    return {str(p.relative_to(d)): hashlib.sha1(p.read_bytes()).hexdigest() for p in sorted(d.rglob("*"))
            if p.is_file()}


@pytest.mark.engine("lammps")
@pytest.mark.slow
def test_one_writer_per_directory_and_a_killed_holder_resumes(tmp_path):
    """A run extending itself (time.duration 8, max_duration 40: too short to be steady at t = 13, so it goes on).
    Stopped (SIGSTOP) while it holds the lock, a second `dem run` into its directory fails at once with one line
    naming the directory and the holder, and no file of the first changes. The engine's child process does not hold
    the lock. kill -9 of the holder (the parent only) ends the child too and leaves no lock; the rerun resumes from
    the last restart inside the extension, and the series has every row once."""
    out, beds = tmp_path / "run", tmp_path / "beds"
    sets = ["--set", "domain.Lx=30", "--set", "time.duration=8", "--set", "time.max_duration=40",
            "--set", "outputs.restart_every=4"]
    args = ["run", "smoke", "--engine", "lammps", "--out", str(out), "--beds", str(beds), "--no-progress", *sets]
    first = dem(*args, start_new_session=True)
    wait_for(out, 5.0, first)
    os.killpg(first.pid, signal.SIGSTOP)
    try:
        before = _checksums(out)
        assert json.loads((out / "run.lock").read_text())["pid"] == first.pid
        t0 = time.monotonic()
        second = dem(*args)
        _, err = second.communicate(timeout=120)
        assert second.returncode == rec.EXIT_LOCKED, err
        assert time.monotonic() - t0 < 30  # at once (an interpreter start), not after the first run
        line = err.strip()
        assert "\n" not in line and str(out) in line and f"pid {first.pid}" in line and "Traceback" not in line
        assert _checksums(out) == before
        children = Path(f"/proc/{first.pid}/task/{first.pid}/children").read_text().split()
        assert children, "the engine's child process"
        for c in children:
            assert str(out / "run.lock") not in [os.readlink(f) for f in Path(f"/proc/{c}/fd").iterdir()]
    finally:
        os.killpg(first.pid, signal.SIGCONT)
    # past the restart at t ~ 11.9, inside the extension (segments end 8, 10, 12, ...); 300 grains cover a time
    # unit in a fraction of a second, so stop the run where it is seen, then kill the holder
    wait_for(out, 13.0, first, poll=0.01)
    os.killpg(first.pid, signal.SIGSTOP)
    assert (out / "series.csv.partial").exists() and RunRecord(out).read_progress()["t"] < 15.9, \
        "the run got past the next restart before it could be stopped"
    os.kill(first.pid, signal.SIGKILL)  # the holder only
    first.wait()
    try:
        os.killpg(first.pid, signal.SIGCONT)  # the engine child, stopped with it, must now see its parent gone
    except ProcessLookupError:
        pass
    deadline = time.monotonic() + 10
    while any(Path(f"/proc/{c}").exists() for c in children) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(Path(f"/proc/{c}").exists() and "zombie" not in Path(f"/proc/{c}/status").read_text()
                   for c in children), "the engine outlived its parent"
    with FileLock(out / "run.lock", "run"):  # no stale lock
        pass
    partial = pd.read_csv(out / "series.csv.partial")
    assert not (out / "DONE").exists() and partial.t.max() >= 12.5
    again = dem(*args)
    _, err = again.communicate(timeout=600)
    summary = json.loads((out / "summary.json").read_text())
    assert again.returncode == rec.exit_code(summary) != rec.EXIT_LOCKED, err
    scene = resolve("smoke").with_overrides({"domain.Lx": 30.0, "time.duration": 8.0, "time.max_duration": 40.0,
                                              "outputs.restart_every": 4.0})
    from aeolian.dem.runner import chunk_steps, segment_ends

    ends, chunk = segment_ends(scene), chunk_steps(scene)
    (deck,) = out.glob("transport-resume-*.lmp")
    step0 = int(deck.stem.split("-")[-1])
    assert ends[1] < step0 < ends[3]  # resumed inside the extension
    s = pd.read_csv(out / "series.csv")
    steps = s.step.to_numpy()
    # rows end on whole chunks and at the segment ends reached (less the steps after their last callback, which
    # measure nothing): each once, none lost
    last = ends[summary["duration"]["extensions"]]
    every = scene.coupling.every
    expected = sorted(set(range(chunk, last + 1, chunk)) | {e - e % every for e in ends if e <= last})
    assert steps.tolist() == expected and summary["steps"] == last
    kept = partial[partial.step <= step0].reset_index(drop=True)
    pd.testing.assert_frame_equal(s.iloc[: len(kept)].reset_index(drop=True), kept)
    assert summary["t_end"] == pytest.approx(last * scene.dt)
    assert summary["Q"]["status"] != rec.OK or summary["duration"]["extensions"] < len(ends) - 1


@pytest.mark.engine("lammps")
@pytest.mark.slow
def test_a_bed_left_at_rest_is_not_extended(tmp_path):
    """A bed at rest under a wind below threshold (s = 2000, tau = 0.004; its threshold ~0.01): no grain moves, Q is
    not steady at t = 6 (12 rows, too few for the rule), and the run stops there instead of going on to its cap."""
    out = tmp_path / "rest"
    p = dem("run", "smoke", "--engine", "lammps", "--out", str(out), "--beds", str(tmp_path / "beds"),
            "--no-progress", "--set", "domain.Lx=30", "--set", "initial.condition=rest", "--set", "fluid.tau=0.004",
            "--set", "time.duration=6", "--set", "time.max_duration=30")
    stdout, err = p.communicate(timeout=600)
    summary = json.loads((out / "summary.json").read_text())
    assert p.returncode == rec.exit_code(summary), err
    assert summary["Q"]["status"] != rec.OK and summary["duration"]["extensions"] == 0
    assert summary["t_end"] == pytest.approx(6.0, abs=0.01)
    assert "transport has died out" in (out / "engine.log.screen").read_text()  # the engine child's output
    assert (pd.read_csv(out / "series.csv")["moving"] == 0).all()


@pytest.mark.engine("lammps")
@pytest.mark.slow
def test_a_too_short_run_exits_4_with_its_status_and_numbers(tmp_path):
    """`dem run smoke --set time.duration=10` (the in-situ profiles start at 60): exit 4, the message says how long
    to run; every mean has its window and status, and Q is a number, not NaN."""
    out = tmp_path / "short"
    p = dem("run", "smoke", "--engine", "lammps", "--out", str(out), "--beds", str(tmp_path / "beds"),
             "--no-progress", "--set", "domain.Lx=30", "--set", "time.duration=10")
    stdout, err = p.communicate(timeout=600)
    assert p.returncode == rec.EXIT_TOO_SHORT, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == rec.WINDOW_EMPTY and summary["profiles"]["status"] == rec.WINDOW_EMPTY
    assert summary["Q"]["status"] in (rec.TOO_FEW, rec.NOT_STEADY)
    assert "run to t >= " in err or "run longer" in err
    assert "outputs.profiles.start" in err
    q = summary["Q"]
    assert q["mean"] > 0 and q["err"] > 0 and q["n"] == summary["window"]["n"] > 0
    assert q["t_start"] == summary["window"]["t_start"] and q["t_end"] == pytest.approx(10.0, abs=0.01)
    for k in (*rec.BUDGET_COLUMNS, "residual"):
        assert summary["budget"][k]["status"] in (rec.OK, rec.TOO_FEW, rec.NOT_STEADY) and summary["budget"][k]["n"]
    assert summary["top"]["hits"] == 0 and summary["duration"]["extensions"] == 0
    assert json.loads(stdout)["status"] == summary["status"]
    assert (out / "run.lock").read_text() == ""  # released


def test_a_finished_run_with_a_summary_of_before_the_record_gets_its_statuses(tmp_path):
    """`run` on a finished directory returns its summary; one written before the record's statistics (flat
    Q_mean, no status) is rewritten from its series, under the lock, without the engine."""
    from aeolian.dem.runner import run

    scene = resolve("smoke")
    d = tmp_path / "old"
    r = RunRecord(d)
    r.claim(scene, rec.run_identity(scene, "lammps"))
    series_frame(1 + 0.05 * ar1(0.5, 400, seed=18), drag_fx=0.05, tau_f_wall=0.0, glued_fx=0.05, tau_f_surface=0.0,
                 moving=10.0, zmax=40.0, samples=33, top_hits=0).to_csv(r.series_path, index=False)
    old = {"scene": scene.to_dict(), "engine": "lammps", "n_grains": 1040, "steps": 400 * 330, "t_end": 200.0,
           "steady_from": 60.0, "Q_mean": 1.0, "Q_err": 0.01, "v_max": 20.0, "wall_seconds_last_start": 1.0,
           "atom_steps_per_second_last_start": 1e6, "paths": {"bed": str(tmp_path / "beds" / "b")}}
    rec.write_json(r.summary_path, old)
    rec.write_text(d / "DONE", "complete\n")
    summary = run(scene, "lammps", d, progress=False)
    assert summary["status"] == rec.run_status(summary)[0] and summary["Q"]["n"] > 0
    assert summary["Q"] == rec.series_statistics(r.read_series(), scene.fluid.tau)["Q"]
    assert json.loads(r.summary_path.read_text())["status"] == summary["status"]
    assert run(scene, "lammps", d, progress=False) == json.loads(r.summary_path.read_text())  # as it is now
