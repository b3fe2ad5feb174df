"""Throughput of the analysis: profiles from dumps (fast path against MDAnalysis' plain DumpReader) and the in-situ
cost of the binning kernel against a LAMMPS run step.

    .venv/bin/python benchmarks/bench_analysis.py [--atoms 2000] [--frames 100] [--insitu 1000,4000]

Prints atom-frames per second and ratios, measured side by side in one process (the machine is shared: absolute
numbers move with the load, ratios much less). No assertion: numbers only.
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np


def make_dump(path: Path, natoms: int, nframes: int, seed: int = 0) -> None:
    from analysis.readers import write_dump

    rng = np.random.default_rng(seed)
    fr = []
    for k in range(nframes):
        fr.append({"step": 100 * k, "id": rng.permutation(natoms) + 1, "type": np.ones(natoms),
                   "radius": rng.uniform(0.45, 0.55, natoms), "x": rng.uniform(0, 100, natoms),
                   "y": rng.uniform(0, 1, natoms), "z": rng.exponential(3, natoms),
                   "vx": rng.normal(1, 1, natoms), "vy": rng.normal(0, 0.1, natoms), "vz": rng.normal(0, 1, natoms)})
    write_dump(path, fr, ["id", "type", "radius", "x", "y", "z", "vx", "vy", "vz"], box=((0, 100), (0, 1), (0, 60)),
               fmt="%g")


def best_of(fn, repeat: int) -> float:
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return min(t)


def bench_dumps(natoms: int, nframes: int, repeat: int) -> None:
    import MDAnalysis as mda

    from analysis.profiles import ProfileAnalysis
    from analysis.readers import open_dump

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "bench.dump"
        make_dump(path, natoms, nframes)
        af = natoms * nframes

        def mda_plain():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                u = mda.Universe(str(path), format="LAMMPSDUMP", additional_columns=["radius"])
            for ts in u.trajectory:
                ts.positions, ts.velocities, ts.data["radius"]

        def mda_profiles():
            ProfileAnalysis(open_dump(path, backend="mdanalysis"), 0.1).run()

        def fast_profiles():
            ProfileAnalysis(open_dump(path, backend="fast"), 0.1).run()

        def fast_profiles_2():
            ProfileAnalysis(open_dump(path, backend="fast"), 0.1).run(n_workers=2)

        def fast_read_only():
            for _ in open_dump(path).frames():
                pass

        res = {name: best_of(fn, repeat) for name, fn in
               [("MDAnalysis DumpReader, read only", mda_plain), ("MDAnalysis backend + profiles", mda_profiles),
                ("fast path, read only", fast_read_only), ("fast path + profiles", fast_profiles),
                ("fast path + profiles, 2 processes", fast_profiles_2)]}
        print(f"dump: {natoms} atoms x {nframes} frames = {af:.3g} atom-frames, {path.stat().st_size / 1e6:.1f} MB"
              f" (best of {repeat})")
        for name, t in res.items():
            print(f"  {name:36s} {af / t:12.3e} atom-frames/s  ({t:.3f} s)")
        base = res["MDAnalysis DumpReader, read only"]
        print(f"  ratio fast path + profiles / MDAnalysis plain reader: {base / res['fast path + profiles']:.1f}x")
        print(f"  ratio fast path + profiles / MDAnalysis + profiles:   "
              f"{res['MDAnalysis backend + profiles'] / res['fast path + profiles']:.1f}x")
        print(f"  ratio fast path + profiles on 2 processes / MDAnalysis plain reader (1 process): "
              f"{base / res['fast path + profiles, 2 processes']:.1f}x")


# ---------------------------------------------------------------- in-situ: kernel per frame vs engine steps
DECK = """
units lj
atom_style sphere
boundary p p f
newton on
comm_modify vel yes
region box block 0 {lx} 0 1.32 0 60
create_box 1 box
region ins block 0 {lx} 0 1.32 0.6 55
create_atoms 1 random {n} 12345 ins overlap 1.05 maxtry 200
variable dd atom 0.9+0.2*random(0,1,4321)
set group all diameter v_dd
set group all density 1.0
pair_style gran/hooke/history 3000 857 50 25 0.5 1
pair_coeff * *
fix wall all wall/gran hooke/history 3000 857 50 25 0.5 1 zplane 0 NULL
fix g all gravity 1.0 vector 0 0 -1
fix nve all nve/sphere
timestep 0.0005
neighbor 0.2 bin
thermo 0
run 2000
"""


def insitu_target(engine, n: int, chunks: int = 40, every: int = 100) -> dict:
    from aeolian.profiles import ProfileAccumulator, uniform_edges

    engine.commands(DECK.format(n=n, lx=max(20, n // 25)).splitlines())
    direct = ProfileAccumulator(uniform_edges(0, 60, 0.1), area=max(20, n // 25))
    staged = ProfileAccumulator(uniform_edges(0, 60, 0.1), area=max(20, n // 25))
    t_run, t_arrays, t_direct, t_staged = [], [], [], []
    for _ in range(chunks):
        t0 = time.perf_counter()
        engine.run(every)
        t1 = time.perf_counter()
        x, v, r = engine.array("x"), engine.array("v"), engine.array("radius")
        t2 = time.perf_counter()
        direct.add_frame(x[:, 2], r, v)
        t3 = time.perf_counter()
        staged.stage_frame(x[:, 2], r, v)  # what the coupling loop calls: copies, bins in groups of stage_rows
        t4 = time.perf_counter()
        t_run.append(t1 - t0)
        t_arrays.append(t2 - t1)
        t_direct.append(t3 - t2)
        t_staged.append(t4 - t3)
    t0 = time.perf_counter()
    staged.flush()
    t_staged[-1] += time.perf_counter() - t0
    med = lambda t: float(np.median(t[1:]))  # first chunk warms up; medians resist the shared machine's spikes
    return {"n": n, "step_s": med(t_run) / every, "arrays_s": med(t_arrays), "frame_s": med(t_direct),
            "staged_s": float(np.mean(t_staged[1:])), "every": every}  # staged: mean, the flushes included


def bench_insitu(sizes: list[int]) -> None:
    from aeolian.engines import run_in_process

    print("in-situ: LAMMPS gran/hooke/history settling bed, one frame binned every 100 steps")
    for n in sizes:
        r = run_in_process("lammps", insitu_target, n, timeout=600)
        run = r["every"] * r["step_s"]
        print(f"  {n:6d} grains: step {r['step_s'] * 1e6:8.1f} us, engine.array x3 {r['arrays_s'] * 1e6:6.1f} us; "
              f"add_frame per frame {r['frame_s'] * 1e6:7.1f} us ({100 * r['frame_s'] / run:.2f} % of "
              f"{r['every']} steps), stage_frame (flushes included) {r['staged_s'] * 1e6:7.1f} us "
              f"({100 * r['staged_s'] / run:.2f} %, with the arrays {100 * (r['staged_s'] + r['arrays_s']) / run:.2f} %)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--atoms", type=int, default=2000)
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--insitu", default="1000,4000", help="grain numbers for the in-situ test ('' to skip)")
    a = ap.parse_args()
    bench_dumps(a.atoms, a.frames, a.repeat)
    if a.insitu:
        bench_insitu([int(x) for x in a.insitu.split(",")])


if __name__ == "__main__":
    main()
