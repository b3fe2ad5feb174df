"""A run's MPI ranks in the workflow (docs/mpi.md): the rule of thumb by grain count (config dem.ranks), the sweep
table's per-row override, the SLURM profile's tasks of one job, the workstation never oversubscribed, and the quick
config's commands as before ranks existed (dry runs only)."""

from __future__ import annotations

import math
import re

import pandas as pd
import pytest

from test_workflow import CONFIGS, ROOT, SMOKE_SWEEP, snakemake

PROFILES = ROOT / "workflow" / "profiles"


def _dem_runs(out: str) -> list[dict]:
    """rule dem_run blocks of `snakemake -n -p`: wildcards, resources and the shell command of each job."""
    jobs = []
    for block in re.split(r"\n(?=\[.*\]\nrule |rule )", out):
        if not block.lstrip("\n").split("\n", 2)[-1:] or "rule dem_run:" not in block:
            continue
        res = re.search(r"resources: (.*)", block)
        cmd = re.search(r"aeolian dem run .*", block)
        run = re.search(r"wildcards: run=(\S+)", block)
        if res and cmd and run:
            jobs.append({"run": run.group(1), "resources": dict(kv.split("=", 1) for kv in res.group(1).split(", ")),
                         "cmd": cmd.group(0)})
    return jobs


def _ranks(cmd: str) -> int:
    m = re.search(r"--ranks (\d+)", cmd)
    return int(m.group(1)) if m else 1


def test_slurm_profile_gives_the_paper_runs_ranks_by_size_as_tasks_of_one_job(tmp_path):
    from aeolian.scene import resolve

    proc = snakemake(tmp_path, "-n", "-p", "--profile", str(PROFILES / "slurm"), "--configfile",
                     str(CONFIGS / "paper.yaml"), "--default-resources", "slurm_account=A", "slurm_partition=P",
                     timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    jobs = _dem_runs(proc.stdout)
    assert len(jobs) == len(pd.read_csv(CONFIGS / "sweeps" / "paper.tsv", sep="\t"))
    import yaml

    thumb = yaml.safe_load((CONFIGS / "paper.yaml").read_text())["dem"]["ranks"]
    base = resolve("paper").n_grains
    many = [j for j in jobs if _ranks(j["cmd"]) > 1]
    assert many, "no paper run takes more than one rank"
    for j in jobs:
        n, r = _ranks(j["cmd"]), j["resources"]
        assert int(r["tasks"]) == n and int(r["cpus_per_task"]) == 1
        if "engine~liggghts" in j["run"]:
            assert n == 1 and r["mpi"] == ""
        elif n > 1:
            assert r["mpi"] == "mpiexec" and n <= thumb["max"]
    quasi2d = [j for j in many if "domain~quasi2d" in j["run"]]
    assert quasi2d and all(_ranks(j["cmd"]) == min(thumb["max"], math.ceil(base / thumb["grains_per_rank"]))
                           for j in quasi2d)


def test_workstation_never_oversubscribes_and_quick_is_unchanged(tmp_path):
    proc = snakemake(tmp_path, "-n", "-p", "--profile", str(PROFILES / "default"), "--cores", "2", "--configfile",
                     str(CONFIGS / "paper.yaml"), timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    ranks = [_ranks(j["cmd"]) for j in _dem_runs(proc.stdout)]
    assert max(ranks) == 2  # the paper's 16-rank runs fit in 2 cores: 2 ranks
    proc = snakemake(tmp_path, "-n", "-p", "--profile", str(PROFILES / "default"), "--configfile",
                     str(CONFIGS / "quick.yaml"), timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    jobs = _dem_runs(proc.stdout)
    # one rank per run, and the command of before ranks existed (its text is a rerun trigger)
    assert jobs and all("--ranks" not in j["cmd"] and "--no-progress  >>" in j["cmd"] for j in jobs)


def _sweep(tmp_path, ranks) -> str:
    table = pd.read_csv(SMOKE_SWEEP, sep="\t")
    table["ranks"] = ranks
    path = tmp_path / "sweep.tsv"
    table.to_csv(path, sep="\t", index=False)
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(f"name: mpi\ndem:\n  sweep: {path}\n  scene: smoke\n")
    return str(cfg)


def test_a_sweep_row_overrides_the_ranks_without_renaming_the_run(tmp_path):
    n = len(pd.read_csv(SMOKE_SWEEP, sep="\t"))
    cfg = _sweep(tmp_path, [2] + [None] * (n - 1))
    proc = snakemake(tmp_path, "-n", "-p", "--cores", "4", "--configfile", cfg)
    assert proc.returncode == 0, proc.stderr[-3000:]
    jobs = _dem_runs(proc.stdout)
    assert sorted(_ranks(j["cmd"]) for j in jobs) == [1] * (n - 1) + [2]
    assert all("ranks" not in j["run"] for j in jobs)  # the folder names are the parameters only


@pytest.mark.parametrize("ranks, key", [(0, "'ranks'"), (1.5, "'ranks'")])
def test_a_bad_ranks_cell_stops_before_any_job(tmp_path, ranks, key):
    n = len(pd.read_csv(SMOKE_SWEEP, sep="\t"))
    cfg = _sweep(tmp_path, [ranks] + [None] * (n - 1))
    proc = snakemake(tmp_path, "--cores", "1", "--configfile", cfg)
    assert proc.returncode != 0 and key in proc.stderr and "sweep table" in proc.stderr, proc.stderr[-2000:]
    assert not (tmp_path / "results").exists()
