# Configuration, validation and the DEM parameter space. Everything here runs when the workflow is parsed, so a bad
# config or sweep table stops the workflow before any job starts, with a message naming the key.
import hashlib
import json
import os
import sys
from pathlib import Path

import pandas as pd
from snakemake.utils import Paramspace, validate

BASE = Path(workflow.basedir)
CONFIG_DIR = BASE / "workflow" / "config"
SWEEP_COLUMNS = ["s", "v_s", "tau", "drag", "closure", "engine", "init", "domain"]
OPTIONAL_COLUMNS = {"domain": "quasi2d"}  # a table without the column runs every row on the base scene's domain
# optional columns that are not parameters of the run (not in its folder name): ranks, the run's MPI ranks
EXECUTION_COLUMNS = ["ranks"]

# Jobs call `aeolian` and `python` of the interpreter that runs Snakemake (the project's venv), wherever it is started.
shell.prefix(f'export PATH="{Path(sys.executable).parent}:$PATH"; ')

if not config:  # no --configfile: the quick config (the default of `make run`)
    import yaml

    config.update(yaml.safe_load((CONFIG_DIR / "quick.yaml").read_text()))


def check(data, schema_file, where):
    """Validate `data` against a JSON schema; raise one ValueError naming every bad key (before any job runs)."""
    import jsonschema
    import yaml

    schema = yaml.safe_load(Path(schema_file).read_text())
    errors = sorted(jsonschema.Draft202012Validator(schema).iter_errors(data), key=lambda e: list(e.absolute_path))
    if errors:
        lines = [f"{where} '{'.'.join(map(str, e.absolute_path)) or '(top level)'}': {e.message}" for e in errors]
        raise ValueError("invalid configuration:\n  " + "\n  ".join(lines))


check(config, CONFIG_DIR / "schema.yaml", "config key")
validate(config, str(CONFIG_DIR / "schema.yaml"))  # fills in the schema's defaults
RESULTS = config["results"]

# Per-rule resources (threads, mem_mb, runtime in minutes); a config's `resources` section overrides them per rule.
DEFAULT_RESOURCES = {
    "model_sweep": dict(threads=2, mem_mb=2000, runtime=20),
    "model_curve": dict(threads=1, mem_mb=1000, runtime=10),
    "dem_bed": dict(threads=config["dem"]["engine_threads"], mem_mb=2000, runtime=60),
    "dem_run": dict(threads=config["dem"]["engine_threads"], mem_mb=2000, runtime=120),
    "analyze_run": dict(threads=1, mem_mb=2000, runtime=20),
    "analyze_contacts": dict(threads=1, mem_mb=4000, runtime=60),
    "collect": dict(threads=1, mem_mb=1000, runtime=10),
    "fit": dict(threads=1, mem_mb=1000, runtime=10),
    "figure": dict(threads=1, mem_mb=2000, runtime=10),
}


def res(rule_name, key):
    """Resource `key` of `rule_name`: the config's override or the default above."""
    override = config["resources"].get(rule_name, {})
    return override.get(key, DEFAULT_RESOURCES[rule_name][key])


def find_file(path):
    """A config path as given if it exists from the working directory, else relative to the workflow root."""
    p = Path(path)
    return p if p.is_absolute() or p.exists() else BASE / p


def load_sweep(path):
    """Read and validate a DEM sweep table (TSV, one run per row)."""
    path = find_file(path)
    if not path.exists():
        raise ValueError(f"config key dem.sweep: sweep table {path} does not exist; give a TSV with columns {SWEEP_COLUMNS}")
    table = pd.read_csv(path, sep="\t", comment="#")
    for col, default in OPTIONAL_COLUMNS.items():
        if col not in table.columns:
            table[col] = default
    missing = [c for c in SWEEP_COLUMNS if c not in table.columns]
    extra = [c for c in table.columns if c not in SWEEP_COLUMNS + EXECUTION_COLUMNS]
    if missing or extra:
        raise ValueError(
            f"sweep table {path}: missing column(s) {missing}, unknown column(s) {extra}; "
            f"the columns must be exactly {SWEEP_COLUMNS}"
        )
    if table.empty:
        raise ValueError(f"sweep table {path} has no rows; add one run per row or set dem.enabled: false")
    for i, row in enumerate(table.to_dict("records")):
        row = {k: v for k, v in row.items() if not (k in EXECUTION_COLUMNS and pd.isna(v))}  # empty: the rule
        if isinstance(row.get("ranks"), float) and float(row["ranks"]).is_integer():
            row["ranks"] = int(row["ranks"])
        check(row, CONFIG_DIR / "sweep.schema.yaml", f"sweep table {path}, line {i + 2}, column")
    dups = table[table[SWEEP_COLUMNS].duplicated(keep=False)]
    if not dups.empty:
        raise ValueError(f"sweep table {path}: duplicated runs\n{dups}")
    return table[[c for c in SWEEP_COLUMNS + EXECUTION_COLUMNS if c in table.columns]]


# the laboratory transport rates Figs. 1 and 4 draw beside the DEM (config key lab_data; relative to the project)
LAB_DATA = str(find_file(config["lab_data"]))
# quoted single-run errors against seed scatter (benchmarks/calibrate_errors.py), shown beside the DEM numbers
ERROR_CALIBRATION = str(BASE / "docs" / "validation" / "calibrate_errors.json")
if config["dem"]["enabled"] and not Path(LAB_DATA).exists():
    raise ValueError(f"config key lab_data: {LAB_DATA} does not exist; give the path of lab_transport.csv "
                     "(shared/data/ beside the project)")

DEM = config["dem"]["enabled"]
if DEM:
    SWEEP_TABLE = load_sweep(config["dem"]["sweep"])
    SWEEP = SWEEP_TABLE[SWEEP_COLUMNS]
    # One folder per run, its name made of all parameters: s~2000_v_s~30_tau~0.03_drag~duran_..._init~launch
    RUNS = Paramspace(SWEEP, filename_params="*", single_wildcard="run")
    RUN_IDS = list(RUNS.instance_patterns)
else:
    SWEEP_TABLE, SWEEP, RUNS, RUN_IDS = None, None, None, []


def run_params(wildcards):
    """The sweep-table row of a run folder, as a dict."""
    return dict(RUNS.instance(wildcards))


def wants_contacts(row):
    """Only the Fig. 3 runs (config dem.creep: s, engine, closure, domain) write per-atom and per-contact dumps."""
    creep = config["dem"]["creep"]
    return (
        float(row["s"]) in [float(x) for x in creep["s"]]
        and row["engine"] in creep["engine"]
        and row["closure"] in creep["closure"]
        and row["domain"] in creep["domain"]
    )


CREEP_IDS = [rid for rid, row in zip(RUN_IDS, SWEEP.to_dict("records") if DEM else []) if wants_contacts(row)]
if DEM and not CREEP_IDS:
    raise ValueError(
        "config key dem.creep selects no run of the sweep table: Fig. 3c needs contact dumps from at least one run; "
        f"set dem.creep.s/engine/closure to match rows of {config['dem']['sweep']}"
    )
ENGINES = sorted(set(SWEEP["engine"])) if DEM else []


def run_dir(run_id):
    return f"{RESULTS}/dem/runs/{run_id}"


DEMCFG = config["dem"]
# the base scene: an example name, or a scene file (as given, or relative to the workflow root)
BASE_SCENE = str(find_file(DEMCFG["scene"])) if Path(DEMCFG["scene"]).suffix else DEMCFG["scene"]


# Sweep-table columns -> scene keys (aeolian/scene.py); the table's values are the scene's values.
SCENE_KEYS = {"s": "fluid.s", "v_s": "fluid.v_s", "tau": "fluid.tau", "drag": "fluid.drag_law",
              "closure": "wind.closure", "init": "initial.condition"}


def scene_overrides(row):
    """Scene keys of one sweep row: global `dem.set`, the `dem.overrides` matching its s and tau, the row, the
    outputs."""
    sets = dict(DEMCFG["set"])
    for band in DEMCFG["overrides"]:
        if band["s_min"] <= float(row["s"]) <= band["s_max"] and band["tau_min"] <= float(row["tau"]) <= band["tau_max"]:
            sets.update(band["set"])
    domains = {"quasi2d": {}, **DEMCFG["domains"]}
    if row["domain"] not in domains:
        raise ValueError(f"sweep table {DEMCFG['sweep']}: domain {row['domain']!r} is not one of config key "
                         f"dem.domains ({sorted(domains)}); add it there or use one of those")
    sets.update(domains[row["domain"]])
    for col, key in SCENE_KEYS.items():
        sets[key] = row[col]
    return sets


def run_sets(row):
    """All `--set` keys of one run (scene overrides + outputs; only the Fig. 3c runs dump atoms and contacts) and
    its validated scene (parsed here, so a bad override stops the workflow before any job)."""
    from aeolian.scene import resolve

    sets = scene_overrides(row)
    scene = resolve(BASE_SCENE).with_overrides(sets)
    start = DEMCFG["start"] * scene.time.duration  # averaging starts here (profiles, dumps)
    outputs = {"outputs.profiles.every": DEMCFG["profile_every"], "outputs.profiles.start": start,
               "outputs.profile_dz": DEMCFG["dz"], "outputs.atoms.every": 0.0, "outputs.contacts.every": 0.0}
    if wants_contacts(row):
        every = DEMCFG["creep"]["dump_every"]
        outputs.update({"outputs.atoms.every": every, "outputs.atoms.start": start,
                        "outputs.contacts.every": every, "outputs.contacts.start": start})
    sets.update(outputs)
    return sets, scene.with_overrides(outputs)


# Per run, resolved once at parse time: its scene overrides and the shared bed it starts from
# (aeolian.dem.bed keeps beds under <engine>-<hash of the bed keys>, so runs with the same bed keys share one).
def run_ranks(row, scene):
    """MPI ranks of one run: the sweep row's `ranks`, else ceil(grains / dem.ranks.grains_per_rank) capped at
    dem.ranks.max, except the runs that dump contacts (dem.creep: 1); LIGGGHTS runs take 1 (docs/mpi.md)."""
    import math

    if row["engine"] != "lammps":
        if not pd.isna(row.get("ranks", float("nan"))) and int(row["ranks"]) > 1:
            raise ValueError(f"sweep table {DEMCFG['sweep']}: ranks = {int(row['ranks'])} on a {row['engine']} run; "
                             "only LAMMPS runs on MPI ranks (docs/mpi.md): leave the cell empty or 1")
        return 1
    if not pd.isna(row.get("ranks", float("nan"))):
        return int(row["ranks"])
    if wants_contacts(row):  # the Fig. 3c runs' per-contact dumps are verified on one rank only (docs/mpi.md)
        return 1
    thumb = DEMCFG["ranks"]
    return max(1, min(thumb["max"], math.ceil(scene.n_grains / thumb["grains_per_rank"])))


# the measured coupled cost of one step, a n + s CPU seconds for n grains (benchmarks/results/mpi_model.json;
# docs/mpi.md, "Scaling"): the dem_plan job's prices and the order in which ready runs start
COST_MODEL = BASE / "benchmarks" / "results" / "mpi_model.json"
_COST = json.loads(COST_MODEL.read_text())
RUN_INFO = {}
for _rid, _row in zip(RUN_IDS, SWEEP_TABLE.to_dict("records") if DEM else []):
    _sets, _scene = run_sets(_row)
    RUN_INFO[_rid] = {"sets": " ".join(f"--set {k}={v}" for k, v in _sets.items()),
                      "bed": f"{_row['engine']}-{_scene.bed_hash()}", "engine": _row["engine"],
                      "ranks": run_ranks(_row, _scene), "n_grains": _scene.n_grains,
                      # what the run costs (the dem_plan job), from its step, duration and the cap of its extension
                      "dt": _scene.dt, "duration": _scene.time.duration, "duration_cap": _scene.duration_cap,
                      "cpu_s_per_step": _COST["a_cpu_s_per_grain_step"] * _scene.n_grains + _COST["s_per_step"],
                      # digest of the whole resolved scene: a changed base scene reruns the run (params trigger)
                      "digest": hashlib.sha1(_scene.to_yaml().encode()).hexdigest()[:12]}
BEDS = sorted({info["bed"] for info in RUN_INFO.values()})
# the run whose scene keys a bed is made from: the first run on it
BED_SCENE = {bed: next(rid for rid, info in RUN_INFO.items() if info["bed"] == bed) for bed in BEDS}


def plan_rows():
    """Per run, what the dem_plan job prices: its engine, grains, step, duration, cap, ranks, cost per step and
    whether it dumps."""
    keys = ("engine", "n_grains", "dt", "duration", "duration_cap", "ranks", "cpu_s_per_step")
    return [{"run": rid, "dumps": rid in CREEP_IDS, **{k: info[k] for k in keys}} for rid, info in RUN_INFO.items()]


def predicted_cpu_seconds(run):
    """A run's steps at the measured cost per step (a lower bound for tall boxes; the dem_plan rule)."""
    info = RUN_INFO[run]
    return info["duration"] / info["dt"] * info["cpu_s_per_step"]


def dem_run_priority(wc):
    """Snakemake starts the ready jobs of highest priority first: with a run's predicted CPU seconds on its scene
    and run jobs, the longest runs start first on a few cores and the short ones fill in after them, instead of a
    long run starting last and setting the wall time alone (a priority does not rerun a finished job)."""
    return predicted_cpu_seconds(wc.run)


def dem_bed_priority(wc):
    """A bed's priority: that of the runs waiting for it, so that the bed of the longest runs settles first."""
    return sum(predicted_cpu_seconds(run) for run, info in RUN_INFO.items() if info["bed"] == wc.bed)


def dem_run_ranks(run, threads):
    """The ranks a dem_run job starts: its RUN_INFO ranks, but no more than fit, engine_threads each, in the threads
    the scheduler gave it. Snakemake caps a job's threads at --cores: on a workstation, the machine's cores (no
    oversubscription); in a SLURM job, --cores all of its node (the SLURM profile's `cores` sets the same cap for
    the submitting side)."""
    return max(1, min(RUN_INFO[run]["ranks"], threads // res("dem_run", "threads")))


def dem_run_options(run, threads):
    """The engine options of a dem_run job: `--omp N` for more than one thread per rank (LAMMPS), `--ranks N` for
    more than one rank, with `--mpi-launcher` when config dem.ranks.launcher is not the wheel's mpiexec."""
    import shlex

    ranks = dem_run_ranks(run, threads)
    per = min(res("dem_run", "threads"), threads // ranks)
    opts = [f"--omp {per}"] if per > 1 and RUN_INFO[run]["engine"] == "lammps" else []
    if ranks > 1:
        opts.append(f"--ranks {ranks}")
        launcher = DEMCFG["ranks"]["launcher"]
        if launcher != "mpiexec":
            opts.append(f"--mpi-launcher {shlex.quote(launcher)}")
    return " ".join(opts)


def figure_outputs(name):
    return multiext(f"{FIG}/{name}", ".png", ".pdf")
