"""What OpenMP threads buy a coupled run, per engine, LAMMPS contact style and grain count: wall and CPU time.

    .venv/bin/python benchmarks/bench_omp.py [--sizes 100,1000] [--duration 10] [--out benchmarks/results/omp.json]

Each row: the smoke scene with Delta_x = SIZE (about 10.4 grains per unit length: ~1e3 and ~1e4 grains), a coupled
run of --duration time units (aeolian.dem.runner, drag every 10 steps), one run at a time, with 0 and 2 threads
(LAMMPS `-sf omp -pk omp N`, OMP_WAIT_POLICY=PASSIVE); LAMMPS on pair granular (the transport decks' form, no OpenMP
variant) and on the legacy gran/hooke/history (whose /omp variant exists), LIGGGHTS (one thread: its --omp is
refused by the CLI's warning and not measured twice). Wall time needs an idle machine: the load average at the
start and end of each row is printed and written with it. Writes every row to --out with commit, machine and
command.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

from record import commit, results_dir  # benchmarks/record.py: this script's folder is on sys.path

from aeolian.dem.runner import run
from aeolian.scene import resolve

CASES = (("lammps", "granular"), ("lammps", "legacy"), ("liggghts", "granular"))


def one(engine: str, pair: str, size: float, threads: int, duration: float, root: Path) -> dict:
    scene = resolve("smoke").with_overrides([f"domain.Lx={size}", f"time.duration={duration}",
                                             "outputs.profiles.every=0", f"outputs.restart_every={10 * duration}"])
    out = root / f"{engine}-{pair}-{size:g}-{threads}"
    options = {"omp_threads": threads} if threads and engine == "lammps" else None
    run(scene, engine, out, beds=root / "beds", progress=False, lammps_pair=pair)  # the bed, and warm caches
    load0, t0 = os.getloadavg()[0], time.monotonic()
    summary = run(scene.with_overrides([f"time.duration={2 * duration}"]), engine, root / f"t-{out.name}",
                  beds=root / "beds", progress=False, engine_options=options, lammps_pair=pair)
    wall = time.monotonic() - t0
    return {"engine": engine, "pair": pair if engine == "lammps" else "-", "grains": summary["n_grains"],
            "threads": threads, "wall_s": round(wall, 2), "loop_wall_s": round(summary["wall_seconds_last_start"], 2),
            "loop_cpu_s": round(summary["loop_cpu_seconds_last_start"], 2),
            "atom_steps_per_s": summary["atom_steps_per_second_last_start"],
            "load_start": load0, "load_end": os.getloadavg()[0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="100,1000", help="Delta_x of the smoke scene (10.4 grains per unit)")
    ap.add_argument("--duration", type=float, default=10.0, help="time units per measured run")
    ap.add_argument("--out", default=str(results_dir() / "omp.json"))
    args = ap.parse_args(argv)
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for size in (float(x) for x in args.sizes.split(",")):
            for engine, pair in CASES:
                for threads in ((0, 2) if engine == "lammps" else (0,)):
                    r = one(engine, pair, size, threads, args.duration, Path(tmp))
                    rows.append(r)
                    print(json.dumps(r), flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"commit": commit(), "machine": platform.node(), "cores": os.cpu_count(),
                               "command": " ".join(["python", *sys.argv]), "rows": rows}, indent=1))
    print("\n| engine | pair | grains | threads | wall (s) | CPU (s) | atom-steps/s | load |\n|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['engine']} | {r['pair']} | {r['grains']} | {r['threads']} | {r['loop_wall_s']} | {r['loop_cpu_s']} "
              f"| {r['atom_steps_per_s']:.3g} | {r['load_start']:.1f}-{r['load_end']:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
