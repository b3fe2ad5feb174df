"""Coupled LAMMPS runs on MPI ranks (docs/mpi.md): the same physics at 1 and 2 ranks, strong scaling, and the cost of
the coupling's reduction.

    .venv/bin/python benchmarks/bench_mpi.py ensemble [--seeds 10007,10009,10037] [--duration 240] [--lx 100] [--ranks 1,2]
    .venv/bin/python benchmarks/bench_mpi.py scaling [--sizes 960] [--duration 4] [--ranks 1,2] [--tile]
    .venv/bin/python benchmarks/bench_mpi.py reduce [--ranks 2] [--calls 20000]
    .venv/bin/python benchmarks/bench_mpi.py model      # the scaling model of docs/mpi.md from the measured parts
    .venv/bin/python benchmarks/bench_mpi.py table [--docs docs/mpi.md]   # the tables of docs/mpi.md

ensemble: the smoke scene (Delta_x = --lx), one run per seed and rank count (each seed its own bed, shared by its
rank counts), the momentum budget and Q over each run's steady window, z_bed, phi(0) and lambda of its in-situ
profiles (from half the run); the 1-rank runs two at a time, the 2-rank runs one at a time
(never more ranks than the machine's 2 cores). -> benchmarks/results/mpi_ensemble.json
scaling: the smoke scene with Delta_x = SIZE (~10.4 grains per unit length), a warm-up run (bed, caches), then the
timed run of --duration at each rank count, one at a time: the loop's wall time and the CPU time of all ranks, the
wind-solve reductions (count and wall time, the wait for the slowest rank included) and the load average at the
start and end of each row; with --tile the larger sizes run on the first size's bed repeated along x (settling a
1e5-grain bed of its own is slow: docs/mpi.md, "Scaling"). -> benchmarks/results/mpi_scaling.json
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

from record import commit  # benchmarks/record.py: this script's folder is on sys.path

RESULTS = Path(__file__).resolve().parent / "results"
# observables of the in-situ profiles compared between rank counts (analysis.run.summarize_run)
PROFILE_OBSERVABLES = ("z_bed", "phi0", "lambda")
PROFILE_LABELS = {"z_bed": "z_bed", "phi0": "phi(0)", "lambda": "lambda"}
PROFILE_DIGITS = {"z_bed": "4g", "phi0": "3g", "lambda": "3g"}


def _meta(argv) -> dict:
    return {"commit": commit(), "machine": platform.machine(), "cpus": os.cpu_count(), "node": platform.node(),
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

    base = resolve("smoke").with_overrides([f"domain.Lx={args.lx}"] if args.lx else [])

    def one(seed: int, n: int) -> dict:
        from analysis.run import summarize_run

        sc = base.with_overrides([f"time.duration={args.duration}", f"seed={seed}",
                                  f"outputs.profiles.start={args.duration / 2}"])
        load0, t0 = os.getloadavg()[0], time.monotonic()
        s = run(sc, "lammps", root / f"r{n}-{seed}", beds=root / "beds", progress=False, ranks=n)
        b = s["budget"]
        bed, _ = summarize_run(root / f"r{n}-{seed}")  # the profiles' observables, as the workflow takes them
        return {"seed": seed, "ranks": n, "n_grains": s["n_grains"], "t_end": s["t_end"], "tau": s["tau"],
                "window": [s["window"]["t_start"], s["window"]["t_end"]], "Q": _est(s["Q"]),
                "drag_fx": _est(b["drag_fx"]), "tau_f_wall": _est(b["tau_f_wall"]), "residual": _est(b["residual"]),
                "glued_fx": _est(b["glued_fx"]), "wall_s": time.monotonic() - t0,
                **{k: [bed.get(k), bed.get(f"{k}_err"), None] for k in PROFILE_OBSERVABLES},
                "loop_cpu_s": s["loop_cpu_seconds_last_start"], "load": [load0, os.getloadavg()[0]]}

    for seed in seeds:  # the beds first, one at a time (the settling runs are serial)
        from aeolian.dem.bed import prepare_bed
        prepare_bed(base.with_overrides([f"seed={seed}"]), "lammps", root / "beds")
    for n in ranks:
        with ThreadPoolExecutor(max_workers=max(1, (os.cpu_count() or 1) // n)) as pool:
            rows += list(pool.map(lambda seed: one(seed, n), seeds))
    import numpy as np

    summary = {}
    for n in ranks:
        mine = [r for r in rows if r["ranks"] == n]
        out = {}
        for key in ("Q", "residual", "drag_fx", *PROFILE_OBSERVABLES):
            m = np.array([r[key][0] for r in mine], float)
            e = np.array([r[key][1] for r in mine], float)
            internal = float(np.sqrt((e ** 2).sum())) / m.size
            external = float(m.std(ddof=1)) / np.sqrt(m.size) if m.size > 1 else float("nan")
            out[key] = {"mean": float(m.mean()), "err": float(np.nanmax([internal, external])),
                        "internal": internal, "scatter": external}
        summary[str(n)] = out
    return {**_meta(sys.argv[1:]), "scene": "smoke", "Lx": base.domain.Lx, "duration": args.duration, "runs": rows,
            "ensemble": summary,
            "root": str(root)}


def scaling(args) -> dict:
    from aeolian.dem.runner import run
    from aeolian.scene import resolve

    root = Path(args.root or tempfile.mkdtemp(prefix="bench-mpi-scal-"))
    rows = []
    sizes = [float(s) for s in args.sizes.split(",")]
    durations = [float(d) for d in str(args.duration).split(",")]
    durations += durations[-1:] * (len(sizes) - len(durations))
    for size, duration in zip(sizes, durations):
        base = resolve("smoke").with_overrides([f"domain.Lx={size}", "outputs.profiles.every=0",
                                                f"outputs.restart_every={100 * duration}"])
        if args.tile and size > sizes[0]:  # the first size's settled bed repeated along x (it is periodic there)
            from aeolian.dem.bed import bed_dir, prepare_bed

            first = resolve("smoke").with_overrides([f"domain.Lx={sizes[0]}"])
            tile_bed(prepare_bed(first, "lammps", root / "beds"), bed_dir(base, "lammps", root / "beds"),
                     size / sizes[0])
        run(base.with_overrides([f"time.duration={duration / 4}"]), "lammps", root / f"warm-{size:g}",
            beds=root / "beds", progress=False)  # the bed and warm caches
        for n in (int(r) for r in args.ranks.split(",")):
            sc = base.with_overrides([f"time.duration={duration}"])
            load0, t0 = os.getloadavg(), time.monotonic()
            s = run(sc, "lammps", root / f"t-{size:g}-{n}", beds=root / "beds", progress=False, ranks=n)
            wall, load1 = time.monotonic() - t0, os.getloadavg()
            steps = s["steps"]
            rows.append({"Lx": size, "n_grains": s["n_grains"], "ranks": n, "duration": duration,
                         "steps": steps, "wall_run_s": wall, "wall_loop_s": s["wall_seconds_last_start"],
                         "loop_cpu_s": s["loop_cpu_seconds_last_start"],
                         "atom_steps_per_s": s["atom_steps_per_second_last_start"],
                         "load_start": list(load0), "load_end": list(load1),
                         "wall_loop_from_rate_s": s["n_grains"] * steps / s["atom_steps_per_second_last_start"],
                         **s.get("mpi_last_start", {}), **_lammps_times(root / f"t-{size:g}-{n}")})
            print(json.dumps(rows[-1]), flush=True)
    return {**_meta(sys.argv[1:]), "scene": "smoke", "rows": rows, "root": str(root)}


def tile_bed(src: Path, dst: Path, copies: float) -> None:
    """A settled bed `copies` times as long: the bed of `src` (bed.data, bed.json) repeated along x, where it is
    periodic, so the copies join as the bed joins itself; written to `dst` as a bed of its own (bed.json says
    `tiled_from`). For timing only, where settling a large bed of its own would cost more than the timed runs."""
    import re

    k = int(round(copies))
    if k < 1 or abs(k - copies) > 1e-9:
        raise SystemExit(f"--tile: {copies:g} copies of the first size's bed; give sizes that are whole multiples")
    if (dst / "bed.json").exists():
        return
    lines = (src / "bed.data").read_text().splitlines()
    n = int(next(ln.split()[0] for ln in lines if ln.endswith(" atoms")))
    lo, hi = (float(x) for x in next(ln for ln in lines if ln.endswith("xlo xhi")).split()[:2])
    at = lines.index(next(ln for ln in lines if ln.startswith("Atoms"))) + 2
    vel = lines.index("Velocities") + 2
    atoms, velocities = lines[at:at + n], lines[vel:vel + n]
    out = [lines[0], "", f"{k * n} atoms", *[ln for ln in lines[3:at - 2] if not ln.endswith(" atoms")
                                            and not ln.endswith("xlo xhi")], f"{lo} {lo + k * (hi - lo)} xlo xhi",
           "", lines[at - 2], ""]
    for c in range(k):
        for ln in atoms:
            f = ln.split()
            f[0] = str(int(f[0]) + c * n)
            f[4] = repr(float(f[4]) + c * (hi - lo))
            out.append(" ".join(f))
    out += ["", "Velocities", ""]
    for c in range(k):
        out += [re.sub(r"^\d+", lambda m: str(int(m.group(0)) + c * n), ln) for ln in velocities]
    tmp = dst.with_name(dst.name + ".tiling")
    tmp.mkdir(parents=True, exist_ok=True)
    (tmp / "bed.data").write_text("\n".join(out) + "\n")
    meta = json.loads((src / "bed.json").read_text())
    meta["keys"]["domain"]["Lx"] = k * meta["keys"]["domain"]["Lx"]
    meta.update(hash=dst.name.split("-", 1)[1], n_grains=k * meta["n_grains"], n_glued=k * meta["n_glued"],
                tiled_from={"bed": src.name, "copies": k})
    (tmp / "bed.json").write_text(json.dumps(meta, indent=2))
    tmp.rename(dst)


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
    return {**_meta(sys.argv[1:]), "rows": rows, "serial_parts": serial_parts(sc)}


def serial_parts(sc) -> dict:
    """What every rank pays whatever its grain count (Amdahl's serial part): one wind solve (each rank solves the
    same wind) and one coupling call's fixed cost (the kernel on no grains: the call, the guards, the sums). CPU time (this
    process's), so that the other users' load drops out."""
    import numpy as np

    from aeolian.coupling import Coupler

    c = Coupler(sc)

    class Empty:  # an engine with no local grains
        def arrays(self, *names):
            return tuple(np.zeros((0, 3)) if n in ("x", "v", "f") else np.zeros(0, dtype=np.int64 if n == "type"
                                                                                    else float) for n in names)

        def step(self):
            return 0

    e, out = Empty(), np.zeros((0, 3))
    c.wind_calls = 10 ** 9  # calls only, no wind step inside
    for _ in range(100):
        c(e, out)
    t0 = time.process_time()
    for _ in range(5000):
        c(e, out)
    call = (time.process_time() - t0) / 5000
    t0 = time.process_time()
    for _ in range(200):
        c.update_wind()
    solve = (time.process_time() - t0) / 200
    return {"coupling_call_fixed_s": call, "wind_solve_s": solve, "every": sc.coupling.every,
            "wind_every": sc.coupling.wind_every, "wind_edges": int(c.edges.size), "load": list(os.getloadavg())}


def model(args) -> dict:
    """The scaling model of docs/mpi.md from the measured parts (mpi_scaling.json, mpi_reduce.json).

    Per time step, each of N ranks of a run of n grains costs
        t(N) = a n / N  +  s  +  h(N)
    a: CPU seconds per grain-step of the coupled run on one rank (the 1-rank scaling rows: CPU, not wall, so that
    the other users' load drops out); s: what every rank pays whatever its grains (the wind solve, which every rank
    repeats, per wind_every steps, and one coupling call's fixed cost plus the engine's entry into it per `every`
    steps: serial_parts, and --entry-us from docs/dem.md); h(N): communication, 2 messages of latency l per step
    (LAMMPS' forward exchange with the two neighbours of a split along the bed; the ghosts, ~30 grains per face,
    add no bandwidth worth counting) plus one wind-solve Allreduce per wind_every steps, log2(N) rounds of l and the
    array's transfer; and the ghosts' pairs, computed on both ranks (`newton off`): half of the ghost grains' cost,
    g = 2 (d_max + skin) lambda ghosts per rank, lambda the grains per unit bed length. Efficiency E(N) = a n / (N t(N)); a rank stops paying where E = 1/2, i.e. below
    G* = (s + h) / a grains per rank. l: measured here (the 2-rank small Allreduce, on a loaded machine: an upper
    bound) and --latency-us (a dedicated node's shared-memory latency: an assumption, stated as such)."""
    import math

    scal = json.loads((RESULTS / "mpi_scaling.json").read_text())
    red = json.loads((RESULTS / "mpi_reduce.json").read_text())
    ones = [r for r in scal["rows"] if r["ranks"] == 1]
    a = sum(r["loop_cpu_s"] for r in ones) / sum(r["n_grains"] * r["steps"] for r in ones)
    parts = red["serial_parts"]
    every, wind_every = parts["every"], parts["wind_every"]
    s = parts["wind_solve_s"] / wind_every + (parts["coupling_call_fixed_s"] + args.entry_us * 1e-6) / every
    from aeolian import decks
    from aeolian.scene import resolve

    smoke = resolve("smoke")
    lam = smoke.n_grains / (smoke.domain.Lx * (smoke.domain.Ly if smoke.domain.kind == "3d" else 1.0))
    ghosts = 2 * (1.0 + decks.NEIGHBOR_SKIN) * smoke.grains.d_max * lam  # per rank, quasi-2D split along x
    r2 = red["rows"][0]
    latencies = {"measured_here": r2["small_seconds_per_call"], "assumed_dedicated": args.latency_us * 1e-6}
    big = r2["seconds_per_call"]  # the wind array's Allreduce on 2 ranks (one round, loaded)
    out = {"a_cpu_s_per_grain_step": a, "s_per_step": s, "every": every, "wind_every": wind_every,
           "wind_allreduce_2ranks_s": big, "latency": latencies, "ghosts_per_rank": ghosts,
           "grains_per_length": lam, "cases": []}
    for name, lat in latencies.items():
        h1 = 2 * lat  # the halo exchange per step
        transfer = max(big - r2["small_seconds_per_call"], 0.0)  # the array's share of the measured Allreduce
        for n_grains in (15700, 100000):
            for n in (1, 2, 16, 32, 64):
                h = 0.0 if n == 1 else h1 + math.log2(n) * (lat + transfer) / wind_every + a * ghosts / 2
                t = a * n_grains / n + s + h
                out["cases"].append({"latency": name, "n_grains": n_grains, "ranks": n, "grains_per_rank":
                                     n_grains / n, "step_s": t, "efficiency": a * n_grains / (n * t),
                                     "speedup": (a * n_grains + s) / t})
        h64 = h1 + math.log2(64) * (lat + transfer) / wind_every + a * ghosts / 2
        out[f"grains_per_rank_half_efficiency_{name}"] = (s + h64) / a
        out[f"grains_per_rank_80pct_efficiency_{name}"] = 4 * (s + h64) / a
    two = [r for r in scal["rows"] if r["ranks"] == 2]
    out["measured_2rank_cpu_overhead"] = [
        {"n_grains": r["n_grains"], "cpu_2ranks_over_1": r["loop_cpu_s"] / next(
            o["loop_cpu_s"] for o in ones if o["n_grains"] == r["n_grains"]),
         "wall_speedup": next(o["wall_loop_from_rate_s"] for o in ones if o["n_grains"] == r["n_grains"])
            / r["wall_loop_from_rate_s"],
         "wind_reduction_s_each": max(r["wind_reduction_seconds_per_rank"]) / r["wind_reductions"],
         "step_s_2ranks": r["wall_loop_from_rate_s"] / r["steps"]} for r in two]
    return {**_meta(sys.argv[1:]), **out}


def table(args) -> str:
    """The tables of docs/mpi.md from the JSON files of the other subcommands."""
    ens = json.loads((RESULTS / "mpi_ensemble.json").read_text())
    scal = json.loads((RESULTS / "mpi_scaling.json").read_text())
    red = json.loads((RESULTS / "mpi_reduce.json").read_text())
    mod = json.loads((RESULTS / "mpi_model.json").read_text())
    prof = [k for k in PROFILE_OBSERVABLES if k in next(iter(ens["ensemble"].values()))]
    out = ["| ranks | runs | Q | residual (drag + tau_f_wall - tau)/tau | drag / tau | "
           + "".join(f"{PROFILE_LABELS[k]} | " for k in prof) + "load (1 min) |",
           "|---" * (6 + len(prof)) + "|"]
    tau = ens["runs"][0]["tau"]
    for n, e in ens["ensemble"].items():
        mine = [r for r in ens["runs"] if str(r["ranks"]) == n]
        loads = [x for r in mine for x in r["load"]]
        out.append(f"| {n} | {len(mine)} | {e['Q']['mean']:.3f} +- {e['Q']['err']:.3f} | {e['residual']['mean']:+.4f} +- "
                   f"{e['residual']['err']:.4f} | {e['drag_fx']['mean'] / tau:.4f} +- {e['drag_fx']['err'] / tau:.4f} | "
                   + "".join(f"{e[k]['mean']:.{PROFILE_DIGITS[k]}} +- {e[k]['err']:.2g} | " for k in prof)
                   + f"{min(loads):.1f}-{max(loads):.1f} |")
    out += ["", "| grains | ranks | steps | loop wall s | CPU s (all ranks) | wall speed-up | wind reductions | "
            "per reduction ms | engine step ms | load (1 min) |", "|---|---|---|---|---|---|---|---|---|---|"]
    base = {r["n_grains"]: r["wall_loop_from_rate_s"] for r in scal["rows"] if r["ranks"] == 1}
    for r in scal["rows"]:
        red_s = r.get("wind_reduction_seconds_per_rank")
        per = f"{1e3 * max(red_s) / r['wind_reductions']:.2f}" if red_s else "-"
        out.append(f"| {r['n_grains']} | {r['ranks']} | {r['steps']} | {r['wall_loop_from_rate_s']:.1f} | "
                   f"{r['loop_cpu_s']:.1f} | {base[r['n_grains']] / r['wall_loop_from_rate_s']:.2f} | "
                   f"{r.get('wind_reductions', '-')} | {per} | {1e3 * r['wall_loop_from_rate_s'] / r['steps']:.2f} | "
                   f"{r['load_start'][0]:.1f}-{r['load_end'][0]:.1f} |")
    r2 = red["rows"][0]
    sp = red["serial_parts"]
    out += ["", f"Alone (`reduce`, 2 ranks, load {r2['load_start'][0]:.1f}): the wind-solve Allreduce of "
            f"{r2['doubles']} doubles {1e6 * r2['seconds_per_call']:.0f} us, a 3-double Allreduce "
            f"{1e6 * r2['small_seconds_per_call']:.0f} us; one wind solve {1e6 * sp['wind_solve_s']:.0f} us, one "
            f"coupling call's fixed cost {1e6 * sp['coupling_call_fixed_s']:.0f} us.", "",
            "| latency l | grains | ranks | grains per rank | efficiency | speed-up |", "|---|---|---|---|---|---|"]
    for c in mod["cases"]:
        if c["ranks"] in (16, 32, 64):
            lat = mod["latency"][c["latency"]]
            out.append(f"| {1e6 * lat:.0f} us ({c['latency'].replace('_', ' ')}) | {c['n_grains']} | {c['ranks']} | "
                       f"{c['grains_per_rank']:.0f} | {c['efficiency']:.2f} | {c['speedup']:.1f} |")
    out += ["", f"a = {1e6 * mod['a_cpu_s_per_grain_step']:.3f} us per grain-step (CPU), s = "
            f"{1e6 * mod['s_per_step']:.1f} us per step, ghosts {mod['ghosts_per_rank']:.0f} per rank; half "
            f"efficiency below {mod['grains_per_rank_half_efficiency_measured_here']:.0f} grains per rank "
            f"({mod['grains_per_rank_half_efficiency_assumed_dedicated']:.0f} at l = "
            f"{1e6 * mod['latency']['assumed_dedicated']:.0f} us), 80% below "
            f"{mod['grains_per_rank_80pct_efficiency_measured_here']:.0f} "
            f"({mod['grains_per_rank_80pct_efficiency_assumed_dedicated']:.0f})."]
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="what", required=True)
    e = sub.add_parser("ensemble")
    e.add_argument("--seeds", default="10007,10009,10037")
    e.add_argument("--duration", type=float, default=240.0)
    e.add_argument("--lx", type=float, help="domain.Lx of the smoke scene (default: the scene's 100)")
    e.add_argument("--ranks", default="1,2")
    e.add_argument("--root")
    s = sub.add_parser("scaling")
    s.add_argument("--sizes", default="960")
    s.add_argument("--duration", default="4", help="time units per size (a comma list, one per size)")
    s.add_argument("--ranks", default="1,2")
    s.add_argument("--root")
    s.add_argument("--tile", action="store_true",
                   help="larger sizes on the first size's bed repeated along x (whole multiples), not settled anew")
    r = sub.add_parser("reduce")
    r.add_argument("--ranks", default="2")
    r.add_argument("--calls", type=int, default=20000)
    m = sub.add_parser("model")
    m.add_argument("--latency-us", type=float, default=2.0,
                   help="MPI latency of a dedicated node (an assumption; the loaded machine's is measured)")
    m.add_argument("--entry-us", type=float, default=25.0,
                   help="the engine's entry into the coupling callback per call (docs/dem.md: ~25 us)")
    t = sub.add_parser("table")
    t.add_argument("--docs", help="write the tables into this page's <!-- mpi:NAME --> blocks (docs/mpi.md)")
    args = ap.parse_args(argv)
    if args.what == "table":
        text = table(args)
        if args.docs:  # the blocks between <!-- mpi:NAME --> and <!-- /mpi:NAME --> of the page
            import re

            page = Path(args.docs).read_text()
            parts = dict(zip(("ensemble", "scaling", "model"), text.split("\n\n| ")))
            for name, body in parts.items():
                body = body if body.startswith("|") else "| " + body
                page = re.sub(rf"(<!-- mpi:{name} -->\n).*?(\n<!-- /mpi:{name} -->)",
                              lambda m: m.group(1) + body + m.group(2), page, flags=re.S)
            Path(args.docs).write_text(page)
        print(text)
        return 0
    result = {"ensemble": ensemble, "scaling": scaling, "reduce": reduce, "model": model}[args.what](args)
    RESULTS.mkdir(parents=True, exist_ok=True)
    lx = getattr(args, "lx", None)
    path = RESULTS / f"mpi_{args.what}{f'_lx{lx:g}' if lx else ''}.json"
    path.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
