"""Coupled LAMMPS runs on MPI ranks (docs/mpi.md): the same physics at 1 and 2 ranks, strong scaling, and the cost of
the coupling's reduction.

    .venv/bin/python benchmarks/bench_mpi.py ensemble [--seeds 10007,10009,10037] [--duration 240] [--ranks 1,2]
    .venv/bin/python benchmarks/bench_mpi.py scaling [--sizes 960] [--duration 4] [--ranks 1,2]
    .venv/bin/python benchmarks/bench_mpi.py reduce [--ranks 2] [--calls 20000]
    .venv/bin/python benchmarks/bench_mpi.py table      # the table of docs/mpi.md from the three JSON files

ensemble: the smoke scene, one run per seed and rank count (each seed its own bed, shared by its rank counts), the
momentum budget and Q over each run's steady window; the 1-rank runs two at a time, the 2-rank runs one at a time
(never more ranks than the machine's 2 cores). -> benchmarks/results/mpi_ensemble.json
scaling: the smoke scene with Delta_x = SIZE (~10.4 grains per unit length), a warm-up run (bed, caches), then the
timed run of --duration at each rank count, one at a time: the loop's wall time and the CPU time of all ranks, the
wind-solve reductions (count and wall time, the wait for the slowest rank included) and the load average at the
start and end of each row. -> benchmarks/results/mpi_scaling.json
reduce: the coupling's wind-solve Allreduce alone (the scene's array: 3 (n+1) + n doubles, n wind cells) repeated
--calls times on --ranks ranks of the mpich wheel's mpiexec: the communication cost per call without the engine.
-> benchmarks/results/mpi_reduce.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def _meta(argv) -> dict:
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                                cwd=Path(__file__).parent).stdout.strip()
    except OSError:
        commit = None
    return {"commit": commit, "machine": platform.machine(), "cpus": os.cpu_count(), "node": platform.node(),
            "command": " ".join([Path(sys.argv[0]).name, *argv]), "date": time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                                                                       time.gmtime())}


def _est(e: dict) -> list:
    return [e.get("mean"), e.get("err"), e.get("status")]


def ensemble(args) -> dict:
    from aeolian.dem.runner import run
    from aeolian.scene import resolve

    root = Path(args.root or tempfile.mkdtemp(prefix="bench-mpi-ens-"))
    seeds = [int(s) for s in args.seeds.split(",")]
    ranks = [int(r) for r in args.ranks.split(",")]
    rows = []

    def one(seed: int, n: int) -> dict:
        sc = resolve("smoke").with_overrides([f"time.duration={args.duration}", f"seed={seed}",
                                              f"outputs.profiles.start={args.duration / 2}"])
        load0, t0 = os.getloadavg()[0], time.monotonic()
        s = run(sc, "lammps", root / f"r{n}-{seed}", beds=root / "beds", progress=False, ranks=n)
        b = s["budget"]
        return {"seed": seed, "ranks": n, "n_grains": s["n_grains"], "t_end": s["t_end"], "tau": s["tau"],
                "window": [s["window"]["t_start"], s["window"]["t_end"]], "Q": _est(s["Q"]),
                "drag_fx": _est(b["drag_fx"]), "tau_f_wall": _est(b["tau_f_wall"]), "residual": _est(b["residual"]),
                "glued_fx": _est(b["glued_fx"]), "wall_s": time.monotonic() - t0,
                "loop_cpu_s": s["loop_cpu_seconds_last_start"], "load": [load0, os.getloadavg()[0]]}

    for seed in seeds:  # the beds first, one at a time (the settling runs are serial)
        from aeolian.dem.bed import prepare_bed
        prepare_bed(resolve("smoke").with_overrides([f"seed={seed}"]), "lammps", root / "beds")
    for n in ranks:
        with ThreadPoolExecutor(max_workers=max(1, (os.cpu_count() or 1) // n)) as pool:
            rows += list(pool.map(lambda seed: one(seed, n), seeds))
    import numpy as np

    summary = {}
    for n in ranks:
        mine = [r for r in rows if r["ranks"] == n]
        out = {}
        for key in ("Q", "residual", "drag_fx"):
            m = np.array([r[key][0] for r in mine])
            e = np.array([r[key][1] for r in mine])
            internal = float(np.sqrt((e ** 2).sum())) / m.size
            external = float(m.std(ddof=1)) / np.sqrt(m.size) if m.size > 1 else float("nan")
            out[key] = {"mean": float(m.mean()), "err": float(np.nanmax([internal, external])),
                        "internal": internal, "scatter": external}
        summary[str(n)] = out
    return {**_meta(sys.argv[1:]), "scene": "smoke", "duration": args.duration, "runs": rows, "ensemble": summary,
            "root": str(root)}


def scaling(args) -> dict:
    from aeolian.dem.runner import run
    from aeolian.scene import resolve

    root = Path(args.root or tempfile.mkdtemp(prefix="bench-mpi-scal-"))
    rows = []
    for size in (float(s) for s in args.sizes.split(",")):
        base = resolve("smoke").with_overrides([f"domain.Lx={size}", "outputs.profiles.every=0",
                                                f"outputs.restart_every={100 * args.duration}"])
        run(base.with_overrides([f"time.duration={args.duration / 4}"]), "lammps", root / f"warm-{size:g}",
            beds=root / "beds", progress=False)  # the bed and warm caches
        for n in (int(r) for r in args.ranks.split(",")):
            sc = base.with_overrides([f"time.duration={args.duration}"])
            load0, t0 = os.getloadavg(), time.monotonic()
            s = run(sc, "lammps", root / f"t-{size:g}-{n}", beds=root / "beds", progress=False, ranks=n)
            wall, load1 = time.monotonic() - t0, os.getloadavg()
            steps = s["steps"]
            rows.append({"Lx": size, "n_grains": s["n_grains"], "ranks": n, "duration": args.duration,
                         "steps": steps, "wall_run_s": wall, "wall_loop_s": s["wall_seconds_last_start"],
                         "loop_cpu_s": s["loop_cpu_seconds_last_start"],
                         "atom_steps_per_s": s["atom_steps_per_second_last_start"],
                         "load_start": list(load0), "load_end": list(load1),
                         "wall_loop_from_rate_s": s["n_grains"] * steps / s["atom_steps_per_second_last_start"],
                         **s.get("mpi_last_start", {}), **_lammps_times(root / f"t-{size:g}-{n}")})
            print(json.dumps(rows[-1]), flush=True)
    return {**_meta(sys.argv[1:]), "scene": "smoke", "rows": rows, "root": str(root)}


def _lammps_times(rundir: Path) -> dict:
    """LAMMPS' own loop time summed over the run's chunks (engine.log, rank 0; the runs are `post no`, so LAMMPS
    prints no breakdown into pair, communication and fixes)."""
    import re

    text = (rundir / "engine.log").read_text(errors="replace")
    return {"lammps_loop_s": sum(float(x) for x in re.findall(r"Loop time of ([0-9.eE+-]+) on", text))}


REDUCE_CHILD = r"""
import sys, time, json
sys.path.insert(0, sys.argv[3])
from aeolian.engines._mpi import preload_mpich
preload_mpich()
from mpi4py import MPI
import numpy as np
comm = MPI.COMM_WORLD
n, calls = int(sys.argv[1]), int(sys.argv[2])
buf = np.random.default_rng(comm.rank).random(n)
for _ in range(200):
    comm.Allreduce(MPI.IN_PLACE, buf, op=MPI.SUM)
comm.Barrier()
t0 = time.perf_counter()
for _ in range(calls):
    comm.Allreduce(MPI.IN_PLACE, buf, op=MPI.SUM)
dt = (time.perf_counter() - t0) / calls
small = np.zeros(3)
t0 = time.perf_counter()
for _ in range(calls):
    comm.Allreduce(MPI.IN_PLACE, small, op=MPI.MAX)
ds = (time.perf_counter() - t0) / calls
all_dt = comm.gather(dt, root=0); all_ds = comm.gather(ds, root=0)
if comm.rank == 0:
    print(json.dumps({"doubles": n, "calls": calls, "seconds_per_call": max(all_dt), "small_seconds_per_call": max(all_ds)}))
"""


def reduce(args) -> dict:
    import math

    from aeolian.engines.ranks import launcher
    from aeolian.scene import resolve

    sc = resolve("smoke")
    nb = int(math.ceil(sc.wind.top / sc.wind.dz - 1e-9))
    n = 3 * (nb + 1) + nb
    rows = []
    root = str(Path(__file__).resolve().parents[1])
    for r in (int(x) for x in args.ranks.split(",")):
        load0 = os.getloadavg()
        out = subprocess.run([*launcher(r), sys.executable, "-c", REDUCE_CHILD, str(n), str(args.calls), root],
                             capture_output=True, text=True, check=True)
        rows.append({"ranks": r, **json.loads(out.stdout.strip().splitlines()[-1]), "load_start": list(load0),
                     "load_end": list(os.getloadavg())})
        print(json.dumps(rows[-1]), flush=True)
    return {**_meta(sys.argv[1:]), "rows": rows}


def table(args) -> str:
    ens = json.loads((RESULTS / "mpi_ensemble.json").read_text())
    scal = json.loads((RESULTS / "mpi_scaling.json").read_text())
    lines = ["| ranks | grains | loop wall s | CPU s (all ranks) | speed-up | wind reductions | reduction s | load (1 min) |",
             "|---|---|---|---|---|---|---|---|"]
    base = {}
    for r in scal["rows"]:
        base.setdefault(r["n_grains"], r["wall_loop_s"]) if r["ranks"] == 1 else None
        red = r.get("wind_reduction_seconds_per_rank")
        lines.append(f"| {r['ranks']} | {r['n_grains']} | {r['wall_loop_s']:.1f} | {r['loop_cpu_s']:.1f} | "
                     f"{base.get(r['n_grains'], float('nan')) / r['wall_loop_s']:.2f} | {r.get('wind_reductions', 0)} | "
                     f"{max(red) if red else 0:.3f} | {r['load_start'][0]:.1f}-{r['load_end'][0]:.1f} |")
    lines += ["", "| ranks | runs | Q | residual (drag + tau_f_wall - tau)/tau | drag/tau |", "|---|---|---|---|---|"]
    for n, e in ens["ensemble"].items():
        k = sum(1 for r in ens["runs"] if str(r["ranks"]) == n)
        tau = ens["runs"][0]["tau"]
        lines.append(f"| {n} | {k} | {e['Q']['mean']:.3f} +- {e['Q']['err']:.3f} | {e['residual']['mean']:+.4f} +- "
                     f"{e['residual']['err']:.4f} | {e['drag_fx']['mean'] / tau:.3f} +- {e['drag_fx']['err'] / tau:.3f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="what", required=True)
    e = sub.add_parser("ensemble")
    e.add_argument("--seeds", default="10007,10009,10037")
    e.add_argument("--duration", type=float, default=240.0)
    e.add_argument("--ranks", default="1,2")
    e.add_argument("--root")
    s = sub.add_parser("scaling")
    s.add_argument("--sizes", default="960")
    s.add_argument("--duration", type=float, default=4.0)
    s.add_argument("--ranks", default="1,2")
    s.add_argument("--root")
    r = sub.add_parser("reduce")
    r.add_argument("--ranks", default="2")
    r.add_argument("--calls", type=int, default=20000)
    sub.add_parser("table")
    args = ap.parse_args(argv)
    if args.what == "table":
        print(table(args))
        return 0
    result = {"ensemble": ensemble, "scaling": scaling, "reduce": reduce}[args.what](args)
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"mpi_{args.what}.json"
    path.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
