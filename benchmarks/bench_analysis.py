"""Throughput of the analysis: profiles from dumps (fast path against MDAnalysis' plain DumpReader) and the in-situ
cost of the binning kernel against a LAMMPS run step.

    .venv/bin/python benchmarks/bench_analysis.py [--atoms 2000] [--frames 100] [--insitu 1000,4000] [--out DIR]

Prints atom-frames per second and ratios, measured side by side in one process (the machine is shared: absolute
numbers move with the load, ratios much less). No assertion: numbers only. Writes OUT/bench_analysis.json
(benchmarks/record.py).
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from record import Record, add_out_option  # benchmarks/record.py: this script's folder is on sys.path


def make_dump(path: Path, natoms: int, nframes: int, seed: int = 0) -> None:
    from synthetic import write_dump  # benchmarks/synthetic.py: this script's folder is on sys.path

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


def bench_dumps(rec: Record, natoms: int, nframes: int, repeat: int) -> None:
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

        paths = [("MDAnalysis DumpReader, read only", mda_plain), ("MDAnalysis backend + profiles", mda_profiles),
                 ("fast path, read only", fast_read_only), ("fast path + profiles", fast_profiles),
                 ("fast path + profiles, 2 processes", fast_profiles_2)]
        # rounds of all paths, best of the rounds kept: a change of the machine's load (the host's steal time moved
        # MDAnalysis' time by 1.7x between runs) then affects every path alike instead of one
        res = {name: float("inf") for name, _ in paths}
        for _ in range(repeat):
            for name, fn in paths:
                res[name] = min(res[name], best_of(fn, 1))
        mb = path.stat().st_size / 1e6
        table = rec.table("dumps", f"dump: {natoms} atoms x {nframes} frames = {af:.3g} atom-frames, {mb:.1f} MB "
                          f"(best of {repeat} interleaved rounds)", [("path", ""), ("atom-frames/s", ".3g"), ("s", ".3f")])
        for name, t in res.items():
            table.add(name, af / t, t)
        base = res["MDAnalysis DumpReader, read only"]
        ratios = {"plain": base / res["fast path + profiles"],
                  "mdanalysis_profiles": res["MDAnalysis backend + profiles"] / res["fast path + profiles"],
                  "two_processes": base / res["fast path + profiles, 2 processes"]}
        print(f"  ratio fast path + profiles / MDAnalysis plain reader: {ratios['plain']:.1f}x")
        print(f"  ratio fast path + profiles / MDAnalysis + profiles:   {ratios['mdanalysis_profiles']:.1f}x")
        print(f"  ratio fast path + profiles on 2 processes / MDAnalysis plain reader (1 process): "
              f"{ratios['two_processes']:.1f}x")
        rec.values(atoms=natoms, frames=nframes, dump_mb=mb, repeat=repeat, fast_over=ratios)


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


def insitu_target(engine, n: int, chunks: int = 60, every: int = 100) -> dict:
    """Alternate chunks of `every` steps with and without a frame binned after them (what the coupling loop does
    at profile_every = every): the cost is the mean difference of paired chunks, against its standard error."""
    from aeolian.profiles import ProfileAccumulator, uniform_edges

    engine.commands(DECK.format(n=n, lx=max(20, n // 25)).splitlines())
    acc = ProfileAccumulator(uniform_edges(0, 60, 0.1), area=max(20, n // 25))
    engine.run(every)
    x, v, r = engine.array("x"), engine.array("v"), engine.array("radius")
    acc.add_frame(x[:, 2], r, v)  # compiles the kernel (once per machine) before the clock starts
    bare, sampled, frame = [], [], []
    for i in range(2 * chunks):
        with_frame = i % 2 == (i // 2) % 2  # ABBA order: a drift of the settling bed's step cost cancels
        t0 = time.perf_counter()
        engine.run(every)
        if with_frame:
            t1 = time.perf_counter()
            x, v, r = engine.array("x"), engine.array("v"), engine.array("radius")
            acc.add_frame(x[:, 2], r, v)
            frame.append(time.perf_counter() - t1)
        (sampled if with_frame else bare).append(time.perf_counter() - t0)
    bare, sampled = np.array(bare[1:]), np.array(sampled[1:])
    m = min(bare.size, sampled.size)
    diff = sampled[:m] - bare[:m]
    return {"n": n, "every": every, "chunk_s": float(np.median(bare)), "frame_s": float(np.median(frame[1:])),
            "diff_s": float(diff.mean()), "diff_err_s": float(diff.std(ddof=1) / np.sqrt(m))}


def bench_insitu(rec: Record, sizes: list[int]) -> None:
    from aeolian.engines import run_in_process

    table = rec.table("insitu", "in-situ: LAMMPS gran/hooke/history settling bed, one frame binned every 100 steps "
                      "(engine.array x3 + add_frame per frame)",
                      [("grains", "d"), ("steps", "d"), ("chunk ms", ".2f"), ("frame us", ".1f"),
                       ("frame / chunk", ".2%"), ("paired chunks, with - without a frame", "+.2%"), ("+-", ".2%")])
    for n in sizes:
        r = run_in_process("lammps", insitu_target, n, timeout=600)
        c = r["chunk_s"]
        table.add(n, r["every"], c * 1e3, r["frame_s"] * 1e6, r["frame_s"] / c, r["diff_s"] / c, r["diff_err_s"] / c)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--atoms", type=int, default=2000)
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--insitu", default="1000,4000", help="grain numbers for the in-situ test ('' to skip)")
    add_out_option(ap)
    a = ap.parse_args()
    rec = Record("bench_analysis", a.out)
    bench_dumps(rec, a.atoms, a.frames, a.repeat)
    if a.insitu:
        bench_insitu(rec, [int(x) for x in a.insitu.split(",")])
    rec.save()


if __name__ == "__main__":
    main()
