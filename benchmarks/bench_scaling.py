"""Scaling of the bare engine with the grain count and with OpenMP threads, and coupled against bare throughput.

The settled bed of the smoke scene (quasi-2D, Lx = 100, ~1040 grains, Hooke, t_c = 0.03, dt = t_c/20) is replicated
along x (LAMMPS `replicate K 1 1`) to K = 1, 10, 100 copies (~1e3, 1e4, 1e5 grains) and run with the project's
transport deck (gravity, contacts, walls; no wind, bed at rest after the launched grains of copy 1 land). Printed:
atom-steps per second of wall time and per CPU second of the engine loop (all threads), for omp_threads = 0 (plain styles),
1 and 2 (LAMMPS OPENMP package, `-sf omp`, OMP_WAIT_POLICY=PASSIVE unless set; 2 threads run a tenth of the steps),
each size and thread count measured in one run of this script.
Then the coupled smoke run (aeolian.dem.runner, wind drag every 10 steps) against the same bed run bare, over the
same number of steps. MPI ranks are not measured: the engines run in one process each (aeolian.engines).

    nice -n 10 .venv/bin/python benchmarks/bench_scaling.py [--quick] [--out benchmarks/results]

Writes OUT/bench_scaling.json (benchmarks/record.py).
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

from aeolian import decks
from aeolian.engines import run_in_process
from aeolian.scene import resolve
from record import Record, add_out_option  # benchmarks/record.py: this script's folder is on sys.path

ATOM_STEPS = 2e7  # work per measurement (atom-steps), so that every size takes a few seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="1e3 and 1e4 grains, fewer steps")
    add_out_option(ap)
    args = ap.parse_args()
    rec = Record("bench_scaling", args.out)
    from aeolian.dem.bed import prepare_bed

    # idle OpenMP threads sleep instead of spinning: on a shared machine a spinning thread steals the other's core
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

    scene = resolve("smoke").with_overrides(["outputs.profiles.every=0", "outputs.restart_every=1000"])
    copies = (1, 10) if args.quick else (1, 10, 100)
    work = ATOM_STEPS / (4 if args.quick else 1)
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="aeolian-scaling-") as tmp:
        bed = prepare_bed(scene, "lammps", Path(tmp) / "beds") / "bed.data"
        table = rec.table("bare", "Bare engine (LAMMPS), settled smoke bed replicated K times along x; rates in "
                          "atom-steps per second (wall) and per CPU second of the engine process",
                          [("K", "d"), ("grains", "d"), ("steps", "d"), ("OpenMP threads (0: plain styles)", "d"),
                           ("wall rate", ".3g"), ("CPU rate", ".3g"), ("CPU/wall", ".2f"), ("wall / plain", ".2f")])
        n_bed = int(decks.read_data_atoms(bed)["id"].size)
        for k in copies:
            full, base = int(max(200, min(5000, work / (k * n_bed)))), None
            for omp in (0, 1, 2):
                steps = full if omp < 2 else max(100, full // 10)  # 2 threads on a busy 2-core machine crawl
                res = run_in_process("lammps", _bare, scene.to_dict(), str(bed), tmp, k, steps, timeout=900,
                                     engine_options={"omp_threads": omp})
                cpu = res["cpu"]
                rate = res["natoms"] * res["steps"] / res["wall"]
                base = base or rate
                table.add(k, res["natoms"], res["steps"], omp, rate, res["natoms"] * res["steps"] / max(cpu, 1e-9),
                          cpu / res["wall"], rate / base)
        coupled_vs_bare(rec, scene, Path(tmp), bed, 6.0 if args.quick else 15.0)
    print(f"\nbench_scaling total wall time {time.perf_counter() - t_start:.1f} s")
    rec.save()


def _timed(fn):
    """Result of fn() and the CPU seconds of the child processes it waited for (engine, its threads)."""
    def cpu():
        ru = resource.getrusage(resource.RUSAGE_CHILDREN)
        return ru.ru_utime + ru.ru_stime
    c0 = cpu()
    res = fn()
    return res, cpu() - c0


def _deck(scene, bed_data: str, tmp: str, copies: int, launch: bool = True) -> list[str]:
    atoms = decks.read_data_atoms(bed_data)
    ids = decks.launch_selection(scene, atoms["id"], atoms["z"], atoms["type"]) if launch else None
    lines = decks.render_transport(scene, "lammps", bed_data=bed_data, outdir=tmp, launch_ids=ids,
                                   with_dumps=False).splitlines()
    i = next(n for n, line in enumerate(lines) if line.startswith("read_data"))
    return lines[:i + 1] + ([f"replicate {copies} 1 1"] if copies > 1 else []) + lines[i + 1:] + ["thermo 0"]


def _bare(engine, scene_dict: dict, bed_data: str, tmp: str, copies: int, steps: int) -> dict:
    from aeolian.scene import Scene

    engine.commands(_deck(Scene.from_dict(scene_dict), bed_data, tmp, copies))
    engine.run(0)
    t0, c0 = time.perf_counter(), time.process_time()  # process_time: all threads of the engine process
    engine.run(steps)
    return {"natoms": engine.natoms(), "steps": steps, "wall": time.perf_counter() - t0, "cpu": time.process_time() - c0}


def coupled_vs_bare(rec: Record, scene, tmp: Path, bed: Path, duration: float) -> None:
    from aeolian.dem.runner import run

    sc = scene.with_overrides([f"time.duration={duration}"])
    (res, cpu_bare) = _timed(lambda: run_in_process("lammps", _bare, sc.to_dict(), str(bed), str(tmp), 1,
                                                    int(round(duration / sc.dt)), timeout=900))
    summary, cpu_coupled = _timed(lambda: run(sc, "lammps", tmp / "coupled", beds=tmp / "beds", progress=False))
    n, steps = summary["n_grains"], summary["steps"]
    table = rec.table("coupled", f"Coupled (wind drag every {sc.coupling.every} steps, wind solve every "
                      f"{sc.coupling.wind_every}) against bare, smoke scene, {n} grains, {steps} steps ({duration:g} "
                      "time units, same bed and launch)",
                      [("run", ""), ("atom-steps/s (wall; engine loop, runner loop)", ".4g"),
                       ("core-s per time unit (whole process)", ".3g")])
    table.add("bare", n * res["steps"] / res["wall"], cpu_bare / duration)
    table.add("coupled", summary["atom_steps_per_second_last_start"], cpu_coupled / duration)
    print(f"  coupled / bare cost ratio (CPU): {cpu_coupled / cpu_bare:.2f}")
    rec.values(coupled_over_bare_cpu=cpu_coupled / cpu_bare)


if __name__ == "__main__":
    main()
