"""aeolian against a peer code, side by side: Yade's two-way 1D RANS sediment transport example (HydroForceEngine,
Maurin et al., shipped with Yade as examples/FluidCouplingVANS1D/twoWayCoupling/sedimentTransportExample_1DRANSCoupling.py:
a 10 x 10 d periodic cell, 1,165 mobile grains on 100 fixed ones, ViscElMat contacts, its own GlobalStiffnessTimeStepper)
against the closest aeolian scene (3D, 10 x 10 d, a 10 d bed: ~1,150 grains, the smoke scene's wind), one core each,
one job at a time.

    nice -n 5 .venv/bin/python benchmarks/bench_peer.py [--steps 5000] [--time 10] [--out benchmarks/results]

Per code: grain-steps per CPU second (every grain the engine integrates or holds: Yade's spheres, aeolian's grains with
the glued layer) and simulated contact times per CPU second (simulated time / t_c / CPU s): the second is what a run
that must resolve contacts buys per second. Yade's t_c is that of its own contacts (pi / sqrt(k_n/m* - (c_n/2m*)^2)
from an interaction's k_n, c_n, m* = m/2); its step is what its time stepper chose. Yade runs its example unchanged
but for two switches set at load time (no data files, no plot window), past its gravity deposition and as long again
with the fluid on, then --steps steps are timed. aeolian: a coupled run of --time time units per numerics (the
default and the `fast` preset), both engines. Skips (exit 0, one line) when `yade` is not installed; its Debian
package is `yade`. Writes OUT/peer.json and OUT/peer.md with the commit, machine and load.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

from record import commit, results_dir  # benchmarks/record.py: this script's folder is on sys.path

EXAMPLE = Path("/usr/share/doc/yade/examples/FluidCouplingVANS1D/twoWayCoupling/"
               "sedimentTransportExample_1DRANSCoupling.py")
SCENE = {"domain.kind": "3d", "domain.Lx": 10.0, "domain.Ly": 10.0, "domain.bed_depth": 10.0}
# the default numerics and the `fast` preset: the default contacts at half the steps per contact (dt = t_c/10, which
# the validator accepts with its warning; its error: docs/presets.md)
NUMERICS = {"default": [], "fast": ["preset=fast"]}

# Run inside `yade -j1 -n -x`: the example, then a timed window of STEPS steps after its deposition.
YADE_DRIVER = r'''
import json, math, os, resource, sys, time
EXAMPLE, STEPS, OUT = sys.argv[-3], int(sys.argv[-2]), sys.argv[-1]
src = open(EXAMPLE).read().replace("saveData = 1", "saveData = 0", 1).replace("plot.plot()", "pass", 1)
exec(compile(src, EXAMPLE, "exec"), globals())
while O.time < 2.0 * depoTime:
    time.sleep(0.05)
O.pause(); O.wait()
def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime
t0, c0, it0, sim0 = time.perf_counter(), cpu(), O.iter, O.time
O.run(STEPS, True)
wall, used, steps, sim = time.perf_counter() - t0, cpu() - c0, O.iter - it0, O.time - sim0
spheres = [b for b in O.bodies if isinstance(b.shape, Sphere)]
pair = next(i for i in O.interactions if i.isReal and all(isinstance(O.bodies[j].shape, Sphere) and O.bodies[j].dynamic
                                                          for j in (i.id1, i.id2)))
m_eff = O.bodies[pair.id1].state.mass / 2.0
t_c = math.pi / math.sqrt(pair.phys.kn / m_eff - (pair.phys.cn / (2.0 * m_eff)) ** 2)
json.dump({"steps": steps, "sim_time": sim, "wall": wall, "cpu": used, "dt": O.dt, "t_c": t_c,
           "grains": len(spheres), "mobile": sum(b.dynamic for b in spheres), "threads": O.numThreads}, open(OUT, "w"))
os._exit(0)
'''


def run_yade(steps: int) -> dict:
    with tempfile.TemporaryDirectory() as d:
        driver, out = Path(d) / "driver.py", Path(d) / "yade.json"
        driver.write_text(YADE_DRIVER)
        proc = subprocess.run(["yade", "-j1", "-n", "-x", str(driver), str(EXAMPLE), str(steps), str(out)], cwd=d,
                              capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"}, timeout=3600)
        if not out.exists():
            raise RuntimeError(f"yade ended without a result (exit {proc.returncode}): {proc.stderr.strip()[-500:]}")
        return json.loads(out.read_text())


def run_aeolian(engine: str, numerics: str, duration: float, root: Path) -> dict:
    from aeolian.dem.runner import run
    from aeolian.scene import resolve

    base = resolve("smoke").with_overrides([f"{k}={v}" for k, v in SCENE.items()])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # fast's dt = t_c/10 is above the step the validator recommends, on purpose
        scene = base.with_overrides([*NUMERICS[numerics], f"time.duration={duration}",
                                     f"outputs.restart_every={10 * duration}"])
        s = run(scene, engine, root / f"{engine}-{numerics}", beds=root / "beds", progress=False)
    cpu, dt = s["loop_cpu_seconds_last_start"], scene.dt
    return {"steps": s["steps"], "sim_time": s["steps"] * dt, "wall": s["wall_seconds_last_start"], "cpu": cpu,
            "dt": dt, "t_c": scene.contact.t_c, "grains": s["n_grains"], "threads": 1}


def rates(r: dict) -> dict:
    return {**r, "grain_steps_per_cpu_s": r["grains"] * r["steps"] / r["cpu"], "steps_per_contact": r["t_c"] / r["dt"],
            "contact_times_per_cpu_s": r["sim_time"] / r["t_c"] / r["cpu"]}


def table(rows: list[dict]) -> list[str]:
    peer = next(r for r in rows if r["code"] == "yade")
    lines = ["| code | numerics | grains | steps per contact | grain-steps per CPU s | contact times per CPU s | "
             "against Yade (contact times) | CPU s timed |", "|---" * 8 + "|"]
    for r in rows:
        lines.append(f"| {r['code']} | {r['numerics']} | {r['grains']} | {r['steps_per_contact']:.1f} | "
                     f"{r['grain_steps_per_cpu_s']:.3g} | {r['contact_times_per_cpu_s']:.3g} | "
                     f"{r['contact_times_per_cpu_s'] / peer['contact_times_per_cpu_s']:.2f}x | {r['cpu']:.1f} |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=5000, help="Yade steps timed after its deposition")
    ap.add_argument("--time", type=float, default=10.0, help="aeolian time units per run")
    ap.add_argument("--engines", default="lammps,liggghts")
    ap.add_argument("--out", type=Path, default=results_dir())
    args = ap.parse_args()
    if shutil.which("yade") is None or not EXAMPLE.exists():
        print("bench_peer: skipped, yade is not installed (Debian package `yade`)")
        return
    t0, load0 = time.time(), os.getloadavg()[0]
    rows = [{"code": "yade", "numerics": "its example", **rates(run_yade(args.steps))}]
    print(f"yade: {rows[-1]['contact_times_per_cpu_s']:.3g} contact times per CPU s", flush=True)
    with tempfile.TemporaryDirectory() as d:
        for engine in args.engines.split(","):
            for numerics in NUMERICS:
                rows.append({"code": f"aeolian {engine}", "numerics": numerics,
                             **rates(run_aeolian(engine, numerics, args.time, Path(d)))})
                print(f"{rows[-1]['code']} {numerics}: {rows[-1]['contact_times_per_cpu_s']:.3g}", flush=True)
    meta = {"commit": commit(), "command": "python benchmarks/bench_peer.py " + " ".join(sys.argv[1:]),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(t0)), "wall_seconds": round(time.time() - t0),
            "machine": platform.node(), "cores": os.cpu_count(), "load_start": load0, "load_end": os.getloadavg()[0]}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "peer.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    text = ["# aeolian against Yade (generated by `benchmarks/bench_peer.py`)", "",
            f"Command: `{meta['command']}`, commit {meta['commit']}, {meta['date']}, machine {meta['machine']} "
            f"({meta['cores']} cores; 1-minute load {load0:.1f} at the start, {meta['load_end']:.1f} at the end). "
            "One core per code, one job at a time. Method: the script's docstring.", "", *table(rows), ""]
    (args.out / "peer.md").write_text("\n".join(text))
    print("\n".join(text))


if __name__ == "__main__":
    main()
