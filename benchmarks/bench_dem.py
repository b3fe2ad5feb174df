"""Coupled DEM throughput: the wind-coupling loop against the bare engine on the same scene, LAMMPS against LIGGGHTS,
LAMMPS `pair granular` (the transport decks' form) against the legacy `gran/hooke/history`, at about 1,000 and 4,000
grains.

Scene: the packaged smoke scene (quasi-2D, s = 2000, tau = 0.05, launch start) with domain.Lx scaled to the grain
count (bed_depth 10: ~10.4 grains per unit length). A coupled warm-up run writes a restart at t = --warmup (grains in
saltation: the cost of the contacts and neighbour lists depends on how the grains move, so both sides must start from
the same moving state). From that restart, in fresh engine children:
  * bare:    the rendered transport deck (resume form), run --time in the runner's chunks (outputs.series_every),
             no wind;
  * coupled: aeolian.dem.runner's own child loop resumed from the restart (drag every coupling.every steps, wind
             solve every wind_every, a series row per chunk, in-situ profiles every 100 steps), its measured
             atom-steps per second, and two CPU shares of it: the Coupler call (drag, binning, wind solves) and all
             Python work per call (the Coupler plus the engine's entry around it: aeolian.engines.external's side of
             fix external pf/callback, the same on both engines).
Without wind the bare run's grains stop saltating, so part of coupled/bare is the engine's own extra work on a
livelier system. On the same dynamics the coupled/bare ratio is 1 - Python share: column "same dynamics". The
in-situ profiles' share of the coupled run is printed below the table.
Each configuration is measured --repeat times interleaved (bare, coupled, bare, ...) and the best is kept. Rates are
atom-steps per CPU second of the engine child (its Python coupling included), which the load of a shared machine
inflates much less than wall time (--clock wall for wall time); compare the ratios printed in one run.

    nice -n 5 .venv/bin/python benchmarks/bench_dem.py [--grains 1000,4000] [--time 4] [--warmup 10] [--repeat 2]
        [--out benchmarks/results]

Writes OUT/bench_dem.json (benchmarks/record.py).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import tempfile
import time
from pathlib import Path

from aeolian import decks
from aeolian.dem.runner import run
from aeolian.engines import run_in_process
from aeolian.scene import Scene, resolve
from record import Record, add_out_option  # benchmarks/record.py: this script's folder is on sys.path

GRAINS_PER_LENGTH = 10.4  # smoke scene: 1040 grains for Lx = 100
OLD_SKIN = 0.1  # the neighbour skin (units of d_max) before decks.NEIGHBOR_SKIN = 0.5
RATE = "cpu_rate"  # atom-steps per CPU second of the engine process (set by --clock)
LAMMPS_STYLES = {"granular": "pair granular", "legacy": "gran/hooke/history"}  # decks.LAMMPS_PAIRS -> table label


def scene_for(n: int, warmup: float) -> Scene:
    lx = round(n / GRAINS_PER_LENGTH)
    return resolve("smoke").with_overrides({"domain.Lx": float(lx), "outputs.restart_every": float(warmup),
                                            "time.duration": warmup + 0.5})


def _bare(engine, scene_dict: dict, restart: str, nsteps: int, lammps_pair: str, skin: float | None = None) -> dict:
    """The transport deck resumed from `restart` with no wind, run in the runner's chunk length (`skin`: another
    neighbour skin in units of d_max than the deck's)."""
    from aeolian.dem.runner import chunk_steps

    sc = Scene.from_dict(scene_dict)
    with tempfile.TemporaryDirectory() as out:
        deck = decks.render_transport(sc, engine.name, restart=restart, outdir=out, with_dumps=False,
                                      lammps_pair=lammps_pair)
        engine.commands(deck.splitlines())
        if skin is not None:
            engine.command(f"neighbor {skin * sc.grains.d_max} bin")
        end, chunk = engine.step() + nsteps, chunk_steps(sc)
        t0, cpu0 = time.monotonic(), time.process_time()
        while engine.step() < end:
            engine.run(min(chunk, end - engine.step()))
        elapsed, cpu = time.monotonic() - t0, time.process_time() - cpu0
    return {"rate": engine.natoms() * nsteps / elapsed, "cpu_rate": engine.natoms() * nsteps / cpu,
            "natoms": engine.natoms()}


def _coupled(engine, scene_dict: dict, restart_dir: str, bed_data: str, lammps_pair: str) -> dict:
    """The runner's loop resumed from the restart; also the CPU shares of the coupling in it: the Coupler call
    (drag, binning, wind solves) and all Python work per call (the engine's own callback entry around it:
    the ctypes side of fix external, aeolian.engines.external)."""
    from aeolian import coupling
    from aeolian.dem.runner import _transport
    from aeolian.engines.external import ExternalForce
    from aeolian.profiles import ProfileAccumulator

    spent = {"callback": 0.0, "python": 0.0, "profiles": 0.0}
    frames = [0]

    def timer(fn, key):
        def timed(*args, **kw):
            t = time.process_time()
            try:
                return fn(*args, **kw)
            finally:
                spent[key] += time.process_time() - t
        return timed

    coupling.Coupler.__call__ = timer(coupling.Coupler.__call__, "callback")
    add_frame = timer(ProfileAccumulator.add_frame, "profiles")

    def counted(self, *args, **kw):
        frames[0] += 1
        return add_frame(self, *args, **kw)

    ProfileAccumulator.add_frame = counted  # the in-situ profiles, sampled inside the callback
    ExternalForce._entry = timer(ExternalForce._entry, "python")  # before the run binds it to its C entry point
    with tempfile.TemporaryDirectory() as out:
        shutil.copytree(restart_dir, Path(out) / "restart")
        r = _transport(engine, scene_dict, out, bed_data, (), lammps_pair)
    cpu = max(r["loop_cpu_seconds"], 1e-9)
    return {"rate": r["atom_steps_per_s"], "cpu_rate": r["atom_steps_per_cpu_s"], "natoms": r["natoms"],
            "callback_share": spent["callback"] / cpu, "python_share": spent["python"] / cpu,
            "profile_share": spent["profiles"] / cpu, "profile_frames": frames[0]}


def measure(n: int, duration: float, warmup: float, repeat: int, work: Path, everies: list[int]) -> list[dict]:
    sc = scene_for(n, warmup)
    rows = []
    for engine in decks.ENGINES:
        key = hashlib.sha1(json.dumps(sc.to_dict(), sort_keys=True).encode()).hexdigest()[:10]  # scene changes: new dir
        warm = run(sc, engine, work / f"warm-{engine}-{n}-{key}", beds=work / "beds", progress=False, timeout=3600)
        rdir = Path(warm["paths"]["restart"])
        step0 = max(int(p.name.split(".")[1]) for p in rdir.glob("state.*.npz"))
        restart, bed_data = str(rdir / f"restart.{step0}"), str(Path(warm["paths"]["bed"]) / "bed.data")
        nsteps = int(round(duration / sc.dt))
        # in-situ profiles from the start of the measurement, at the scene's interval (0.15 = 100 steps)
        cont = sc.with_overrides({"time.duration": step0 * sc.dt + duration, "outputs.restart_every": 1e6,
                                  "outputs.profiles.start": 0.0})
        pair = decks.TRANSPORT_PAIR
        other = next(p for p in decks.LAMMPS_PAIRS if p != pair)
        configs = [("bare", pair), ("bare-skin", OLD_SKIN)] + [("coupled", e) for e in everies] + \
            ([("bare", other)] if engine == "lammps" else [])
        best: dict = {}
        share: dict = {}
        for _ in range(repeat):
            for kind, opt in configs:
                if kind == "bare":
                    r = run_in_process(engine, _bare, sc.to_dict(), restart, nsteps, opt, timeout=1800)
                elif kind == "bare-skin":
                    r = run_in_process(engine, _bare, sc.to_dict(), restart, nsteps, pair, opt, timeout=1800)
                else:
                    every = cont.with_overrides({"coupling.every": opt, "coupling.wind_every": max(100, opt)})
                    r = run_in_process(engine, _coupled, every.to_dict(), str(rdir), bed_data, pair, timeout=1800)
                if r[RATE] > best.get((kind, opt), 0.0):
                    best[(kind, opt)] = r[RATE]
                    share[(kind, opt)] = (r.get("callback_share", float("nan")), r.get("python_share", float("nan")),
                                          r.get("profile_share", float("nan")), r.get("profile_frames", 0))
                natoms = r["natoms"]
        style = {"lammps": LAMMPS_STYLES[pair], "liggghts": "gran model hooke/stiffness"}[engine]
        for e in everies:
            rows.append({"grains": natoms, "engine": engine, "style": style, "every": e,
                         "bare": best[("bare", pair)], "coupled": best[("coupled", e)],
                         "share": share[("coupled", e)][0], "python": share[("coupled", e)][1],
                         "profiles": share[("coupled", e)][2], "profile_frames": share[("coupled", e)][3]})
        rows.append({"grains": natoms, "engine": engine, "style": f"{style.split()[-1]}, skin {OLD_SKIN:g}", "every": 0,
                     "bare": best[("bare-skin", OLD_SKIN)], "coupled": float("nan"), "share": float("nan")})
        if engine == "lammps":
            rows.append({"grains": natoms, "engine": engine, "style": LAMMPS_STYLES[other], "every": 0,
                         "bare": best[("bare", other)], "coupled": float("nan"), "share": float("nan")})
    return rows


def cont_every() -> float:
    return resolve("smoke").outputs.profiles.every


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grains", default="1000,4000", help="comma-separated grain counts (default 1000,4000)")
    ap.add_argument("--time", type=float, default=4.0, help="simulated time per measurement (default 4)")
    ap.add_argument("--warmup", type=float, default=10.0, help="coupled time before the restart (default 10)")
    ap.add_argument("--repeat", type=int, default=2, help="interleaved repeats, best kept (default 2)")
    ap.add_argument("--work", default=str(Path(tempfile.gettempdir()) / "aeolian-bench-dem"),
                    help="directory of beds and warm-up runs (reused between runs)")
    ap.add_argument("--every", default="10", help="coupling.every values of the coupled runs (default 10; the "
                    "scene's value; e.g. 10,50)")
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                    help="cpu: atom-steps per CPU second of the engine process (load-robust, default); wall: per second")
    add_out_option(ap)
    a = ap.parse_args()
    rec = Record("bench_dem", a.out)
    global RATE
    RATE = "cpu_rate" if a.clock == "cpu" else "rate"
    rows = []
    everies = [int(v) for v in a.every.split(",")]
    for n in (int(v) for v in a.grains.split(",")):
        # "n": the grain count asked for; the engines settle slightly different numbers of grains for it
        rows += [{**r, "n": n} for r in measure(n, a.time, a.warmup, a.repeat, Path(a.work), everies)]
    table = rec.table("throughput", f"Smoke scene scaled, from a restart at t = {a.warmup:g}, {a.time:g} time units "
                      f"per measurement, best of {a.repeat}; atom-steps per {a.clock} second; same dynamics = 1 - "
                      "Python share", [("grains", "d"), ("engine", ""), ("contact style", ""), ("every", "d"),
                                       ("bare", ".3g"), ("coupled", ".3g"), ("coupled/bare", ".3f"),
                                       ("Coupler share", ".3f"), ("Python share", ".3f"), ("same dynamics", ".3f")])
    for r in rows:
        py = r.get("python", float("nan"))
        table.add(r["grains"], r["engine"], r["style"], r["every"] or None, r["bare"], r["coupled"],
                  r["coupled"] / r["bare"], r["share"], py, 1 - py)
    coupled = [r for r in rows if r["every"] == everies[0]]
    rec.values(python_share={f"{r['engine']} {r['grains']}": r["python"] for r in coupled},
               profiles_share=[min(r["profiles"] for r in coupled), max(r["profiles"] for r in coupled)])
    table = rec.table("profiles", f"In-situ profiles (one frame every {cont_every():g} time units = 100 steps, binned "
                      "inside the callback): CPU share of the coupled run",
                      [("grains", "d"), ("engine", ""), ("every", "d"), ("frames", "d"),
                       ("share of the run's CPU", ".2%")])
    for r in rows:
        if r.get("profile_frames"):
            table.add(r["grains"], r["engine"], r["every"], r["profile_frames"], r["profiles"])
    table = rec.table("ratios", "Ratios side by side (same grains, same run)",
                      [("grains asked", "d"), ("LIGGGHTS/LAMMPS bare", ".3f"), ("LIGGGHTS/LAMMPS coupled", ".3f"),
                       ("pair granular/legacy (LAMMPS bare)", ".3f"),
                       (f"skin {decks.NEIGHBOR_SKIN:g}/{OLD_SKIN:g} LAMMPS (bare)", ".3f"),
                       (f"skin {decks.NEIGHBOR_SKIN:g}/{OLD_SKIN:g} LIGGGHTS (bare)", ".3f")])
    ratios = {}
    for n in sorted({r["n"] for r in rows}):
        by = {(r["engine"], r["style"]): r for r in rows if r["n"] == n and r["every"] in (0, everies[0])}
        gra, leg = (by[("lammps", LAMMPS_STYLES[p])] for p in ("granular", "legacy"))
        lmp, lig = by[("lammps", LAMMPS_STYLES[decks.TRANSPORT_PAIR])], by[("liggghts", "gran model hooke/stiffness")]
        lmp_skin = by[("lammps", f"{lmp['style'].split()[-1]}, skin {OLD_SKIN:g}")]
        lig_skin = by[("liggghts", f"hooke/stiffness, skin {OLD_SKIN:g}")]
        table.add(n, lig["bare"] / lmp["bare"], lig["coupled"] / lmp["coupled"], gra["bare"] / leg["bare"],
                  lmp["bare"] / lmp_skin["bare"], lig["bare"] / lig_skin["bare"])
        ratios[n] = {"liggghts_over_lammps_bare": lig["bare"] / lmp["bare"],
                     "granular_over_legacy": gra["bare"] / leg["bare"]}
    rec.values(ratios=ratios)
    rec.save()


if __name__ == "__main__":
    main()
