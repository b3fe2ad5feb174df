"""The Snakemake workflow: dry-runs of the three configs, lint, bad configs stopped before any job, and (slow) the
smoke config end to end from an empty results directory."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")
CONFIGS = ROOT / "workflow" / "config"
SMOKE_SWEEP = CONFIGS / "sweeps" / "smoke.tsv"
FIGURES = ["fig1", "fig2", "fig3", "fig4", "figS1", "figS2", "figS3"]
# shared beds per config (see test_dry_run): one per engine, domain, contact time and top; quick: LAMMPS at t_c =
# 0.03, 0.025 (s = 2000, tau >= 0.06), 0.02 (s = 2e4), 0.01, 0.007 and 0.005 (s = 2e5, 6 d bed), the 20 d bed, the
# 3D box; LIGGGHTS at t_c = 0.03 and 0.025 (tau = 0.08)
BEDS = {"smoke": 1, "quick": 10, "paper": 16}


def snakemake(workdir: Path, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """Run snakemake on the project's Snakefile with `workdir` as working directory (keeps the checkout clean)."""
    cmd = [SNAKEMAKE, "-s", str(ROOT / "Snakefile"), "-d", str(workdir), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def dry_run_jobs(out: str) -> dict[str, int]:
    """Job counts per rule from the table snakemake -n prints."""
    counts, started = {}, False
    for line in out.splitlines():
        parts = line.split()
        if parts[:2] == ["job", "count"]:
            started = True
        elif started and not parts:
            break  # end of the table
        elif started and len(parts) == 2 and parts[1].isdigit() and parts[0] != "total":
            counts[parts[0]] = int(parts[1])
    return counts


@pytest.mark.parametrize("name", ["smoke", "quick", "paper"])
def test_dry_run(tmp_path, name):
    proc = snakemake(tmp_path, "-n", "--configfile", str(CONFIGS / f"{name}.yaml"))
    assert proc.returncode == 0, proc.stderr + proc.stdout
    jobs = dry_run_jobs(proc.stdout + proc.stderr)
    sweep = pd.read_csv(CONFIGS / "sweeps" / f"{name}.tsv", sep="\t")
    # one run and one analysis per row; one job per figure
    assert jobs["dem_run"] == len(sweep) and jobs["analyze_run"] == len(sweep)
    # beds are shared: one per engine and set of bed keys (quick: LAMMPS, LIGGGHTS, the s >= 1e5 band of
    # dem.overrides with its own box top and bed depth, and the deep bed of its strong-wind band), never one per run
    assert jobs["dem_bed"] == BEDS[name]
    for fig in FIGURES:
        assert jobs[fig] == 1
    # contact dumps only for the Fig. 3c runs, never for all of a larger sweep
    assert 1 <= jobs["analyze_contacts"] <= len(sweep)
    if name != "smoke":
        assert jobs["analyze_contacts"] < len(sweep)


def test_model_only_config_runs_no_dem(tmp_path):
    cfg = tmp_path / "model_only.yaml"
    cfg.write_text("name: model-only\ndem:\n  enabled: false\n")
    proc = snakemake(tmp_path, "-n", "--configfile", str(cfg))
    assert proc.returncode == 0, proc.stderr + proc.stdout
    jobs = dry_run_jobs(proc.stdout + proc.stderr)
    assert not any(rule.startswith(("dem_", "analyze_", "fit_")) for rule in jobs)
    assert {"fig2", "figS1", "figS2", "figS3", "report"} <= set(jobs)


def test_only_the_figure_asked_for_runs(tmp_path):
    """A model figure runs no DEM; Fig. 1 and 4 need no contact stresses and never ask for contact dumps."""
    quick = str(CONFIGS / "quick.yaml")
    proc = snakemake(tmp_path, "results/figures/fig2.png", "results/figures/figS3.png", "-n", "--configfile", quick)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    jobs = dry_run_jobs(proc.stdout + proc.stderr)
    assert set(jobs) == {"model_sweep", "model_stability", "fig2", "figS3"}, jobs
    proc = snakemake(tmp_path, "results/figures/fig1.png", "results/figures/fig4.png", "-n", "--configfile", quick)
    jobs = dry_run_jobs(proc.stdout + proc.stderr)
    n_runs = len(pd.read_csv(CONFIGS / "sweeps" / "quick.tsv", sep="\t"))
    assert jobs["dem_run"] == n_runs and "analyze_contacts" not in jobs and "fit_rheology" not in jobs, jobs


def test_dumps_only_for_the_creep_runs(tmp_path):
    """Only the dem.creep runs (s = 2000, LAMMPS, mixing length, quasi-2D in quick) write per-atom and per-contact
    dumps."""
    proc = snakemake(tmp_path, "-n", "-p", "--configfile", str(CONFIGS / "quick.yaml"))
    scenes = [line for line in proc.stdout.splitlines() if "aeolian dem scene" in line]
    assert len(scenes) == len(pd.read_csv(CONFIGS / "sweeps" / "quick.tsv", sep="\t"))
    dumping = [c for c in scenes if "outputs.contacts.every=0.0" not in c]
    assert len(dumping) == 4
    for cmd in dumping:
        assert "fluid.s=2000 " in cmd and "wind.closure=mixing_length" in cmd and "_engine~lammps_" in cmd
        assert "_domain~quasi2d" in cmd
    for cmd in scenes:
        assert ("outputs.atoms.every=0.0" in cmd) == ("outputs.contacts.every=0.0" in cmd)


def test_override_bands_select_by_s_and_tau(tmp_path):
    """quick's strong-wind band (s = 200, tau >= 0.2) deepens the bed of that run only, the s >= 1e5 band thins its
    runs' beds, every other run keeps the base scene's."""
    proc = snakemake(tmp_path, "-n", "-p", "--configfile", str(CONFIGS / "quick.yaml"))
    scenes = [line for line in proc.stdout.splitlines() if "aeolian dem scene" in line]
    deep = [c for c in scenes if "domain.bed_depth=20.0" in c]
    assert len(deep) == 1 and "fluid.s=200 " in deep[0] and "fluid.tau=0.25 " in deep[0]
    thin = [c for c in scenes if "domain.bed_depth=6.0" in c and "domain.kind=3d" not in c]
    assert len(thin) == 4 and all("fluid.s=200000 " in c for c in thin)
    assert sum("domain.bed_depth" in c for c in scenes) == 6  # and the small 3D box's 6 d bed


def test_plan_prices_every_run_without_running_one(tmp_path):
    """The plan of the quick config: one row per sweep row, no DEM job; each run's grains and step are its scene's
    (a band's t_c and grains show through), its CPU hours the measured cost per step times its steps."""
    import yaml

    from aeolian.scene import resolve

    proc = snakemake(tmp_path, "results/dem/plan.csv", "--cores", "1", "--configfile", str(CONFIGS / "quick.yaml"))
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert not (tmp_path / "results" / "dem" / "runs").exists() and not (tmp_path / "results" / "dem" / "beds").exists()
    plan = pd.read_csv(tmp_path / "results" / "dem" / "plan.csv")
    sweep = pd.read_csv(CONFIGS / "sweeps" / "quick.tsv", sep="\t")
    assert len(plan) == len(sweep) and plan["run"].is_unique
    # the s >= 1e5 band's stiffer contacts and thinner bed reach the plan: a smaller step, fewer grains
    quasi2d = plan[plan["run"].str.endswith("domain~quasi2d")]
    fast = quasi2d[quasi2d["run"].str.startswith("s~200000_")]
    slow = quasi2d[quasi2d["run"].str.startswith("s~2000_")]
    assert fast["dt"].max() < slow["dt"].min() and fast["n_grains"].max() < slow["n_grains"].min()
    sets = yaml.safe_load((CONFIGS / "quick.yaml").read_text())["dem"]["set"]
    assert slow["n_grains"].iloc[0] == resolve("quick").with_overrides(sets).n_grains and plan["dumps"].sum() >= 1
    model = json.loads((ROOT / "benchmarks" / "results" / "mpi_model.json").read_text())
    per_step = model["a_cpu_s_per_grain_step"] * plan["n_grains"] + model["s_per_step"]
    np.testing.assert_allclose(plan["cpu_hours"], plan["duration"] / plan["dt"] * per_step / 3600, rtol=1e-4)
    np.testing.assert_allclose(plan["wall_hours"] * plan["ranks"], plan["cpu_hours"], rtol=1e-4)
    assert "CPU hours" in (tmp_path / "results" / "logs" / "dem_plan.log").read_text()


def test_longest_runs_and_their_beds_start_first(tmp_path):
    """On a few cores the order of the ready jobs sets the wall time: the quick config's dem_scene and dem_run jobs
    carry the run's planned CPU seconds as priority (the s = 2e5 band's, the longest, highest), and each bed the sum
    of its runs'."""
    import re

    proc = snakemake(tmp_path, "-n", "--configfile", str(CONFIGS / "quick.yaml"))
    assert proc.returncode == 0, proc.stderr + proc.stdout
    prio = {}
    for block in re.split(r"\n(?=(?:local)?rule )", proc.stdout + proc.stderr):
        rule = re.match(r"(?:local)?rule (\w+):", block)
        wc, p = re.search(r"wildcards: \w+=(\S+)", block), re.search(r"priority: ([\d.eE+-]+)", block)
        if rule and rule.group(1) in ("dem_scene", "dem_run", "dem_bed") and wc:
            prio[(rule.group(1), wc.group(1))] = float(p.group(1)) if p else 0.0
    runs = {k[1]: v for k, v in prio.items() if k[0] == "dem_run"}
    beds = {k[1]: v for k, v in prio.items() if k[0] == "dem_bed"}
    assert {k[1]: v for k, v in prio.items() if k[0] == "dem_scene"} == runs  # a run's scene is made when it can run
    assert len(runs) == len(pd.read_csv(CONFIGS / "sweeps" / "quick.tsv", sep="\t")) and len(beds) == BEDS["quick"]
    proc = snakemake(tmp_path, "results/dem/plan.csv", "--cores", "1", "--configfile", str(CONFIGS / "quick.yaml"))
    assert proc.returncode == 0, proc.stderr + proc.stdout
    plan = pd.read_csv(tmp_path / "results" / "dem" / "plan.csv").set_index("run")
    np.testing.assert_allclose([runs[r] for r in plan.index], plan["cpu_hours"] * 3600, rtol=1e-4)
    longest = max(runs, key=runs.get)
    assert longest.startswith("s~200000_") and min(runs.values()) > 0
    # the beds' priorities add up to the runs' (every run waits on exactly one bed); the first bed is that of the
    # longest run (at s = 2e5, tau = 0.1 launched and from rest share one)
    assert sum(beds.values()) == pytest.approx(sum(runs.values()), rel=1e-6)
    assert max(beds.values()) == pytest.approx(2 * runs[longest], rel=1e-6)


def test_every_rule_declares_threads_memory_runtime():
    """So that a scheduler (workflow/profiles/slurm) can pack the jobs."""
    import re

    text = "\n".join(p.read_text() for p in sorted((ROOT / "workflow" / "rules").glob("*.smk")))
    blocks = re.split(r"^rule ", text, flags=re.M)[1:]
    assert len(blocks) >= 20
    for block in blocks:
        name = block.split(":")[0]
        for key in ("threads:", "mem_mb", "runtime"):
            assert key in block, f"rule {name} declares no {key}"


def test_run_folder_names_say_parameters(tmp_path):
    proc = snakemake(tmp_path, "-n", "--configfile", str(CONFIGS / "smoke.yaml"))
    row = pd.read_csv(SMOKE_SWEEP, sep="\t").iloc[0]
    name = "_".join(f"{k}~{row[k]}" for k in row.index) + "_domain~quasi2d"  # the optional column's default
    assert f"dem/runs/{name}/summary.json" in proc.stdout


def test_lint_clean(tmp_path):
    proc = snakemake(tmp_path, "--lint", "--configfile", str(CONFIGS / "smoke.yaml"))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Congratulations" in proc.stdout + proc.stderr, proc.stdout + proc.stderr


def _bad_sweep(tmp_path: Path, edit) -> Path:
    table = pd.read_csv(SMOKE_SWEEP, sep="\t")
    table = edit(table)
    path = tmp_path / "sweep.tsv"
    table.to_csv(path, sep="\t", index=False)
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(f"name: bad\ndem:\n  sweep: {path}\n  scene: smoke\n")
    return cfg


def _set(col, value):
    def edit(t):
        t[col] = t[col].astype(object)
        t.loc[1, col] = value
        return t

    return edit


@pytest.mark.parametrize(
    "edit, key",
    [
        (_set("tau", -0.04), "'tau'"),
        (_set("engine", "lamps"), "'engine'"),
        (_set("s", 1.0), "'s'"),
        (_set("s", 0.5), "'s'"),
        (_set("closure", "smooth"), "'closure'"),
        (lambda t: t.drop(columns=["tau"]), "['tau']"),
        (lambda t: t.drop(columns=["init"]), "['init']"),
    ],
    ids=["negative-tau", "unknown-engine", "s-equal-1", "s-below-1", "unknown-closure", "missing-tau", "missing-init"],
)
def test_bad_sweep_stops_before_any_job(tmp_path, edit, key):
    cfg = _bad_sweep(tmp_path, edit)
    proc = snakemake(tmp_path, "--cores", "1", "--configfile", str(cfg))
    assert proc.returncode != 0
    assert key in proc.stderr, proc.stderr
    assert "sweep table" in proc.stderr
    assert not (tmp_path / "results").exists()  # nothing ran


@pytest.mark.parametrize(
    "text, key",
    [
        ("name: bad\ndem:\n  engine_threads: 0\n", "'dem.engine_threads'"),
        ("name: bad\ndem:\n  creep:\n    engine: [gromacs]\n", "'dem.creep.engine.0'"),
        ("name: bad\nmodel:\n  vs: [-10]\n", "'model.vs.0'"),
        ("name: bad\nmodel:\n  phase_line: {s: 1}\n", "'model.phase_line.s'"),
        ("name: bad\ndme: {}\n", "dme"),
        ("dem: {}\n", "'name' is a required property"),
    ],
    ids=["threads", "creep-engine", "negative-vs", "phase-line-s", "typo-key", "no-name"],
)
def test_bad_config_stops_before_any_job(tmp_path, text, key):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(text)
    proc = snakemake(tmp_path, "--cores", "1", "--configfile", str(cfg))
    assert proc.returncode != 0
    assert key in proc.stderr, proc.stderr
    assert not (tmp_path / "results").exists()


def test_creep_selection_must_match_a_run(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(f"name: bad\ndem:\n  sweep: {SMOKE_SWEEP}\n  creep:\n    s: [5000]\n")
    proc = snakemake(tmp_path, "-n", "--configfile", str(cfg))
    assert proc.returncode != 0 and "dem.creep" in proc.stdout + proc.stderr


# ---------------------------------------------------------------- smoke config end to end (slow)


def _finite(table: pd.DataFrame, cols) -> None:
    for col in cols:
        assert col in table.columns, f"column {col} missing: {list(table.columns)}"
        values = pd.to_numeric(table[col], errors="coerce").to_numpy(float)
        assert np.isfinite(values).all(), f"{col}: {values}"


@pytest.mark.engine("lammps")
@pytest.mark.slow
def test_smoke_end_to_end(tmp_path):
    """The smoke config from an empty results directory: every figure, tables with finite numbers in the expected
    ranges, the report, and a second run that does nothing (about 3.5 min on 2 shared cores)."""
    work = tmp_path / "wf"
    work.mkdir()
    args = ("--profile", str(ROOT / "workflow/profiles/default"), "--cores", "2",
            "--configfile", str(CONFIGS / "smoke.yaml"))
    proc = snakemake(work, *args, timeout=900)
    assert proc.returncode == 0, proc.stderr[-5000:]
    results = work / "results"
    for fig in FIGURES:
        for ext in ("png", "pdf"):
            f = results / "figures" / f"{fig}.{ext}"
            assert f.exists() and f.stat().st_size > 1000, f

    # minimal model: converged states have finite, positive Q and V; static splash collapses near V = 13 u*^(2/3)
    model = pd.read_csv(results / "model" / "sweep.csv")
    ok = model[model["converged"].astype(bool)]
    _finite(ok, ["s", "tau", "tau_t", "Q", "V", "u_star"])
    assert (ok["Q"] > 0).all() and (ok["s"] > 1).all() and (ok["tau"] > ok["tau_t"] * 0.999).all()
    static = ok[(ok["splash"] == "static") & (ok["state"] == "saturated")]
    assert len(static) >= 10
    # Eq. M5 with static splash in the paper's band 0.8-1.25 away from the fold (Fig. 2; within 1% below the band at
    # v_s = 10^1.5, 10 tau_t, and above it at the fold: tests/test_model_sweep.py)
    far = static[static["tau"] >= 1.1 * static["tau_c"]]
    assert len(far) >= 5 and (far["V"] / (13 * far["u_star"] ** (2 / 3))).between(0.8 * 0.99, 1.25).all()
    for name in ("phase_line", "stability", "scenarios"):
        table = pd.read_csv(results / "model" / f"{name}.csv")
        assert len(table) >= 10, name
    line = pd.read_csv(results / "model" / "phase_line.csv")
    line = line[line["status"] == "ok"]
    assert len(line) >= 10
    _finite(line, ["phi_s", "R"])

    # DEM, wiring only (one seed per row, 60-120 time units: no run is a measurement; the DEM physics is checked by
    # the budget, closure and bed tests of test_dem_coupled.py and on the validation page): one row per sweep row,
    # sustained transport, finite fits of the right sign and order
    runs = pd.read_csv(results / "dem" / "runs.csv")
    sweep = pd.read_csv(SMOKE_SWEEP, sep="\t")
    assert len(runs) == len(sweep)
    _finite(runs, ["s", "tau", "Q", "Q_err", "phi0", "taug0"])
    assert (runs["Q"] > 0).all(), runs["Q"]
    upper = runs["tau"] * (1 + 7.6 * runs["tau"]) * 1.6 * runs["s"] ** (1 / 3)  # Eq. M1 with tau_t = 0
    assert (runs["Q"] < 10 * upper).all()
    assert ((runs["phi0"] > 0) & (runs["phi0"] < 0.7)).all()
    fits = pd.read_csv(results / "dem" / "fit_transport.csv")
    _finite(fits, ["tau_t", "V"])
    assert ((fits["tau_t"] > 0) & (fits["tau_t"] < sweep["tau"].min())).all(), fits
    assert ((fits["V"] / fits["s"] ** (1 / 3) > 0.5) & (fits["V"] / fits["s"] ** (1 / 3) < 5)).all(), fits  # 1.6
    splash = json.loads((results / "dem" / "fit_splash.json").read_text())
    for key in ("phi_stat", "phi_f", "tau_Y"):
        assert math.isfinite(float(splash[key])) and float(splash[key]) >= 0, splash
    rheo = json.loads((results / "dem" / "fit_rheology.json").read_text())
    assert all(math.isfinite(float(rheo[k])) for k in ("A", "alpha", "beta")) and rheo["npoints"] >= 5
    focal = json.loads((results / "dem" / "focal.json").read_text())
    assert 0 < focal["phi_f"] < 0.7 and math.isfinite(focal["z_f"])

    report = (results / "report.md").read_text()
    for fig in FIGURES:
        assert f"figures/{fig}.png" in report
    assert "1.6 (Eq. M1b)" in report and "0.72 (Fig. 3a)" in report and "13 (Fig. 2)" in report

    # a second run has nothing to do, says so, and touches no file
    stamps = {p: p.stat().st_mtime for p in results.rglob("*") if p.is_file()}
    again = snakemake(work, *args)
    assert again.returncode == 0 and "Nothing to be done" in again.stdout + again.stderr
    assert {p: p.stat().st_mtime for p in results.rglob("*") if p.is_file()} == stamps


def test_stale_run_check_keeps_an_interrupted_run_of_the_same_scene(tmp_path):
    """workflow/scripts/clear_stale_run.py, run before every DEM job: an interrupted run of the job's scene, engine and
    LAMMPS pair form stays (it resumes); one of another scene, or a LAMMPS run from before the transport decks took
    pair granular (no pair form in run.json: legacy), is emptied."""
    sys.path.insert(0, str(ROOT / "workflow" / "scripts"))
    try:
        from clear_stale_run import main
    finally:
        sys.path.pop(0)
    from aeolian.dem.record import run_identity
    from aeolian.scene import resolve

    scene = resolve("smoke")
    scene_file = tmp_path / "scene.yaml"
    scene.save(scene_file)
    for engine, identity, kept in (("lammps", run_identity(scene, "lammps"), True),
                                   ("liggghts", run_identity(scene, "liggghts"), True),
                                   ("lammps", run_identity(scene, "lammps", "legacy"), False),
                                   ("lammps", run_identity(scene.with_overrides(["fluid.tau=0.06"]), "lammps"), False)):
        rundir = tmp_path / "run"
        (rundir / "restart").mkdir(parents=True)
        (rundir / "run.json").write_text(json.dumps(identity))
        assert main(str(scene_file), engine, str(rundir)) == 0
        assert rundir.exists() == kept, (engine, identity.get("lammps_pair"))
        shutil.rmtree(rundir, ignore_errors=True)
