"""Coupled DEM transport runs: ``run(scene, engine, out)`` (CLI ``aeolian dem run``).

The run directory, its files, the columns of series.csv, the entries of summary.json, the lock and the steady-state
rule are those of :mod:`aeolian.dem.record`; the runner writes through it. One process writes a directory at a
time: the runner holds its lock (``run.lock``) from the first check to ``DONE``, and a second ``aeolian dem run``
into it stops at once (exit 6) with a message naming the holder.

A run goes to ``time.duration``; if Q's status is not ok there (not steady, or too few samples: the record's rule)
and ``time.max_duration`` allows, it goes on in steps of :data:`EXTEND_FRACTION` of the duration until it is ok or
reaches the cap; a run whose transport has died out (no grain moving over the last such step,
:func:`aeolian.dem.record.at_rest`) is not extended. A killed run
started again with the same arguments resumes from its last restart (also within an extension: the segment ends are
a function of the step). A blow-up (lost atoms, NaN, runaway grain speeds) stops the run with
:class:`~aeolian.coupling.BlowUp`, writes FAILED and no summary.

``ranks`` > 1 (LAMMPS only) runs the engine on that many MPI ranks (:func:`aeolian.engines.ranks.run_in_ranks`,
docs/mpi.md): the same child-side loop on every rank, each rank's coupler on its own grains with the wind's sums
reduced across them, and only rank 0 writing the run directory. The restart files and coupling states are the
whole run's, so a run resumes on any number of ranks; ``ranks=1`` is the serial path, unchanged.
"""

from __future__ import annotations

import math
import re
import threading
import time
import warnings
from pathlib import Path

import numpy as np

from aeolian import decks
from aeolian.coupling import BlowUp, Coupler, ProfileSampler
from aeolian.dem import _mpi
from aeolian.dem import record as rec
from aeolian.dem.bed import prepare_bed
from aeolian.dem.record import RunRecord, run_identity
from aeolian.provenance import software
from aeolian.scene import SAFE_OVERLAP, SOFT_OVERLAP, Scene

EXTEND_FRACTION = 0.25  # a run not steady at time.duration goes on by this fraction of it at a time


# ---------------------------------------------------------------------------------------------------- parent side
def run(scene: Scene, engine: str, out: str | Path, *, beds: str | Path | None = None, progress: bool = True,
        timeout: float | None = None, engine_options: dict | None = None,
        engine_commands: list[str] | None = None, lammps_pair: str = decks.TRANSPORT_PAIR, ranks: int = 1) -> dict:
    """Run (or resume, or return the summary of a finished) coupled transport run of `scene` on `engine` in `out`.

    The process holds the directory's lock for the whole run (:meth:`~aeolian.dem.record.RunRecord.lock`):
    :class:`~aeolian.dem.record.Locked` if another process holds it, before anything is written. The summary
    (:func:`_finish`) gives every mean with its window, error and status; :func:`aeolian.dem.record.exit_code`
    turns it into the CLI's exit code.

    `lammps_pair` (LAMMPS only): 'granular' (pair granular, the default: the contact lever r - delta/2 in the
    torque, as LIGGGHTS), or 'legacy' gran/<law>/history (faster, the lever r, a higher Q: docs/dem.md, "LAMMPS
    against LIGGGHTS").

    `engine_commands`: engine input lines issued after the transport deck at every start, NOT validated against the
    scene (expert diagnostics, e.g. an extra compute); they are written into the deck file of the start.

    `ranks`: MPI ranks of the engine (LAMMPS only; 1: one process, as always). Not part of the run's identity: a
    run started on some number of ranks resumes on any other."""
    ranks = check_ranks(ranks, engine)
    if engine not in decks.ENGINES:
        raise ValueError(f"engine {engine!r} is not known; use one of {list(decks.ENGINES)}")
    if lammps_pair not in decks.LAMMPS_PAIRS:
        raise ValueError(f"lammps_pair {lammps_pair!r}: use one of {list(decks.LAMMPS_PAIRS)}")
    record = RunRecord(out)
    record.path.mkdir(parents=True, exist_ok=True)
    with record.lock():
        record.claim(scene, run_identity(scene, engine, lammps_pair))
        if record.is_complete():
            summary = record.read_summary()
            if "status" not in summary:  # written before the record's statistics: recomputed from the series
                result = {"natoms": summary["n_grains"], "step": summary["steps"], "t": summary["t_end"],
                          "extensions": 0, "v_max": summary["v_max"],
                          "atom_steps_per_s": summary.get("atom_steps_per_second_last_start")}
                summary = _finish(scene, engine, record, Path(summary["paths"]["bed"]), result,
                                  summary.get("wall_seconds_last_start"), lammps_pair)
            return summary
        record.clear_outcome()
        return _run_locked(scene, engine, record, beds, progress, timeout, engine_options, engine_commands,
                           lammps_pair, ranks)


def check_ranks(ranks, engine: str) -> int:
    """`ranks` as an int >= 1; ValueError naming the fix for a bad value, or for ranks > 1 on LIGGGHTS."""
    try:
        n = int(ranks)
    except (TypeError, ValueError):
        raise ValueError(f"ranks={ranks!r} must be a whole number >= 1 (MPI ranks of the engine)") from None
    if n < 1 or n != ranks:
        raise ValueError(f"ranks={ranks!r} must be a whole number >= 1 (MPI ranks of the engine)")
    if n > 1 and engine != "lammps":
        raise ValueError(f"ranks={n}: only the LAMMPS engine runs on MPI ranks; run {engine} with ranks=1 "
                         "(docs/mpi.md, \"LIGGGHTS\", says why and what it would take)")
    return n


def _run_locked(scene: Scene, engine: str, record: RunRecord, beds, progress: bool, timeout, engine_options,
                engine_commands, lammps_pair: str, ranks: int = 1) -> dict:
    """The run, its directory locked: bed, engine child process, summary."""
    from aeolian.engines import EngineError, run_in_process

    out = record.path
    bed = prepare_bed(scene, engine, Path(beds) if beds else out.parent / "beds", timeout=timeout)
    record.log_start({"utc": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
                      "t_before": float(record.read_progress().get("t", 0.0)), "ranks": ranks, **software()})
    wall0 = time.monotonic()
    stop = threading.Event()
    bar = threading.Thread(target=_progress, args=(record, scene.time.duration, stop), daemon=True) \
        if progress else None
    if bar:
        bar.start()
    try:
        if ranks > 1:
            from aeolian.engines.ranks import run_in_ranks
            result = run_in_ranks(ranks, _transport, scene.to_dict(), str(out), str(bed / "bed.data"),
                                  list(engine_commands or []), lammps_pair, timeout=timeout,
                                  log=str(record.engine_log), engine_options=engine_options)
        else:
            result = run_in_process(engine, _transport, scene.to_dict(), str(out), str(bed / "bed.data"),
                                    list(engine_commands or []), lammps_pair,  # LIGGGHTS has one form
                                    timeout=timeout, log=str(record.engine_log), engine_options=engine_options)
    except BlowUp as exc:
        record.write_failure(str(exc))
        raise
    except EngineError as exc:
        last = record.read_progress()
        msg = _blowup_message(str(exc), scene, float(last.get("dt", scene.dt)), last.get("v_max"))
        record.write_failure(msg)
        if msg != str(exc):
            raise BlowUp(msg) from exc
        raise
    finally:
        stop.set()
        if bar:
            bar.join(2)
    return _finish(scene, engine, record, bed, result, time.monotonic() - wall0, lammps_pair)


def _blowup_message(text: str, scene: Scene, dt: float, v_max: float | None = None) -> str:
    """The engine's error with its likely cause and fix: a step too long for the contact time, contacts too soft
    for the fastest grains (their head-on overlap, Scene.head_on_overlap, above SOFT_OVERLAP), or else both and
    the wind's strength."""
    if "Lost atoms" in text or "lost atoms" in text:
        overlap = scene.head_on_overlap(v_max) if v_max and math.isfinite(v_max) else 0.0
        if dt <= scene.contact.t_c / 10 * (1 + 1e-9) and overlap > SOFT_OVERLAP:
            return (f"blow-up: the engine lost atoms (grains passed through the bed and left the box). The contacts "
                    f"are too soft for this wind: the fastest grain had reached {v_max:.3g} sqrt(g d), and a grain "
                    f"that fast meeting another head on would overlap it by {overlap:.2g} d at contact.t_c = "
                    f"{scene.contact.t_c:g}; lower contact.t_c to {_safe_t_c(scene, overlap):.2g} or "
                    f"below (with time.dt: auto the step follows; the bed is re-made), or lower fluid.tau (now "
                    f"{scene.fluid.tau:.4g}, u* = {scene.u_star:.4g}).\nengine said: {text}")
        return (f"blow-up: the engine lost atoms (grains left the box through a fixed boundary). The contacts are "
                f"under-resolved or the bed overlaps: lower time.dt (the engine ran with {dt:.4g}; t_c/20 = "
                f"{scene.contact.t_c / 20:.4g}) or raise contact.t_c, and re-make the bed; or the wind is too strong for "
                f"these contacts: lower fluid.tau (now {scene.fluid.tau:.4g}, u* = {scene.u_star:.4g}).\n"
                f"engine said: {text}")
    return text


def _progress(record: RunRecord, total: float, stop: threading.Event) -> None:
    """A tqdm bar following progress.json (its total grows when the run extends itself)."""
    from tqdm import tqdm

    with tqdm(total=round(total, 3), unit="t", desc="transport", dynamic_ncols=True) as bar:
        while not stop.wait(0.5):
            p = record.read_progress()
            if "t" not in p:
                continue
            bar.total = max(bar.total, round(p.get("t_target", total), 3))
            bar.n = min(round(p["t"], 3), bar.total)
            bar.refresh()


def _finish(scene: Scene, engine: str, record: RunRecord, bed: Path, result: dict, wall: float,
            lammps_pair: str = decks.TRANSPORT_PAIR) -> dict:
    """Write summary.json (then DONE) from the finished series: the record's statistics over its steady window."""
    series = record.read_series(partial=False)
    stats = rec.series_statistics(series, scene.fluid.tau)
    window = rec.Window(**stats["window"])
    profiles = rec.profile_window(scene.outputs.profiles.every, scene.outputs.profiles.start, result["t"], window)
    soft = _contact_softness(scene, result["v_max"])
    warn = [*soft.pop("warnings"), *stats.pop("warnings")]
    if profiles and profiles["differs"] and profiles["t_start"] < window.t_start:
        warn.append(f"profile window: {profiles['note']}")
    out = record.path
    summary = {
        "scene": scene.to_dict(), "engine": engine, **({"lammps_pair": lammps_pair} if engine == "lammps" else {}),
        "status": None, "message": None,
        "n_grains": result["natoms"], "steps": result["step"], "t_end": result["t"], "tau": scene.fluid.tau,
        "duration": {"planned": scene.time.duration, "cap": scene.duration_cap, "t_end": result["t"],
                     "extensions": result["extensions"]},
        **stats, "profiles": profiles, **soft, "warnings": warn,
        "wall_seconds_last_start": wall, "atom_steps_per_second_last_start": result["atom_steps_per_s"],
        "loop_cpu_seconds_last_start": result.get("loop_cpu_seconds"),
        "software": _software(record),
        **({"mpi_last_start": {k: result[k] for k in ("ranks", "loop_wall_seconds", "loop_cpu_seconds_per_rank",
                                                       "wind_reductions", "wind_reduction_seconds_per_rank")}}
           if result.get("ranks", 1) > 1 else {}),
        "paths": {"bed": str(bed), "series": str(record.series_path), "scene": str(record.scene_path),
                  "profiles": str(record.profiles_path) if record.profiles_path.exists() else None,
                  "profile_blocks": str(record.profile_blocks_path) if record.profile_blocks_path.exists() else None,
                  "dumps": str(record.dumps_dir) if record.dumps_dir.exists() else None,
                  "restart": str(out / record.RESTART)},
    }
    summary["status"], summary["message"] = rec.run_status(summary)
    record.write_summary(summary)
    return summary


def _software(record: RunRecord) -> dict:
    """The code of the run: that of its last start, the number of starts and every commit they ran (more than
    one: a run resumed by other code)."""
    starts = record.read_starts()
    commits = list(dict.fromkeys(s.get("commit") for s in starts))
    return {**software(), "starts": len(starts), "commits": commits,
            "modified_at_a_start": any(bool(s.get("modified")) for s in starts)}


def _contact_softness(scene: Scene, v_max: float) -> dict:
    """The fastest grain speed of the run, the head-on overlap at that speed (Scene.head_on_overlap) and, above
    SOFT_OVERLAP, a warning (also on stderr) with the contact time that brings it to SAFE_OVERLAP."""
    overlap = scene.head_on_overlap(v_max)
    out = {"v_max": v_max, "head_on_overlap": overlap, "warnings": []}
    if overlap > SOFT_OVERLAP:
        out["warnings"].append(
            f"soft contacts: the fastest grain moved at {v_max:.3g} sqrt(g d); a grain that fast meeting another head "
            f"on would overlap it by {overlap:.2g} d (contact.t_c = {scene.contact.t_c:g}), more than {SOFT_OVERLAP} d: "
            f"the fastest impacts can pass through the bed; lower contact.t_c to "
            f"{_safe_t_c(scene, overlap):.2g} or below (with time.dt: auto the step follows)")
        warnings.warn(out["warnings"][-1], stacklevel=3)
    return out


def _safe_t_c(scene: Scene, overlap: float) -> float:
    """The contact time at which `overlap` (the head-on overlap at the scene's t_c) becomes SAFE_OVERLAP: at a given
    speed the overlap grows as t_c for both laws."""
    return scene.contact.t_c * SAFE_OVERLAP / overlap


# ---------------------------------------------------------------------------------------------------- child side
def _transport(engine, scene_dict: dict, out: str, bed_data: str, engine_commands: list[str] = (),
               lammps_pair: str = decks.TRANSPORT_PAIR, comm=None) -> dict:
    """Runs next to the engine (child process): deck, coupling, chunked run loop, extension until steady, outputs.

    `comm` (MPI ranks, aeolian.engines.ranks): every rank runs this loop with the same engine calls; rank 0 alone
    reads and writes the run directory and sends its decisions (which restart, whether Q is steady) to the others."""
    scene = Scene.from_dict(scene_dict)
    par = comm is not None and comm.Get_size() > 1
    root = not par or comm.Get_rank() == 0
    record = RunRecord(out)
    out = record.path
    ext = decks.SUFFIX[engine.name]
    rdir = record.restart_dir
    if root:
        rdir.mkdir(exist_ok=True)
    last = _last_restart(rdir) if root else None
    if par:
        last = comm.bcast(last, root=0)
    profiles = _make_profiles(scene)
    coupler = Coupler(scene, comm=comm if par else None)
    dt = scene.dt
    every = scene.coupling.every
    sampler = None  # the in-situ profiles' observer; its accumulator is the run's profiles from here on
    if profiles is not None:
        sampler = ProfileSampler(profiles, coupler.edges, int(round(scene.outputs.profiles.every / (dt * every))),
                                 int(round(scene.outputs.profiles.start / dt)))
        coupler.observers.append(sampler)
    if last is None:
        atoms = decks.read_data_atoms(bed_data)
        ids = decks.launch_selection(scene, atoms["id"], atoms["z"], atoms["type"])
        coupler.initialise(atoms["z"], atoms["diameter"] / 2.0)
        deck = decks.render_transport(scene, engine.name, bed_data=bed_data, outdir=out, launch_ids=ids,
                                      with_dumps=False, lammps_pair=lammps_pair)
        deck_path = out / f"transport.{ext}"
        step0 = None
    else:
        step0, restart_file, state_file = last
        deck = decks.render_transport(scene, engine.name, restart=str(restart_file), outdir=out, with_dumps=False,
                                      lammps_pair=lammps_pair)
        deck_path = out / f"transport-resume-{step0}.{ext}"
        with np.load(state_file, allow_pickle=False) as st:
            state = {k: st[k] for k in st.files}
        coupler.load_state({k[2:]: v for k, v in state.items() if k.startswith("c_")})
        if sampler is not None and "p_sums" in state:
            from aeolian.profiles import ProfileAccumulator
            pst = {k[2:]: v for k, v in state.items() if k.startswith("p_")}
            if not root:  # the saved sums are the whole run's: rank 0 takes them (_mpi.merged_profiles)
                pst = _mpi.zero_profile_sums(pst)
            sampler.accumulator = ProfileAccumulator.from_state(pst)
    chunk = chunk_steps(scene)
    restart_every = max(chunk, chunk * int(round(scene.outputs.restart_every / (dt * chunk))))
    # The engine writes its restarts inside the run (output `restart N`): a `write_restart` between chunks would
    # make the next chunk `pre yes`, and that setup perturbs the trajectory (docs/dem.md, "Not the restarts either").
    deck += (f"\n# restart files, written by the engine inside the run\n"
             f"restart         {restart_every} {rdir / 'restart.*'}\n")
    if engine_commands:
        deck += "\n# unvalidated engine commands given to the run\n" + "\n".join(engine_commands) + "\n"
    if par:
        deck = _mpi.processors_line(scene, comm.Get_size()) + deck
    if root:
        deck_path.write_text(_hand_deck(deck, scene, engine.name, out))
    engine.commands(deck.splitlines())
    engine.set_external_force("mobile", coupler, every)
    ends = segment_ends(scene)
    k = next((i for i, e in enumerate(ends) if e >= engine.step()), len(ends) - 1)  # the segment this start is in
    if root:
        record.write_progress({"t": engine.step() * dt, "step": engine.step(), "dt": engine.dt(),
                               "t_target": ends[k] * dt})
    dumps_on = False
    t0, cpu0, s0 = time.monotonic(), time.process_time(), engine.step()
    with (record.open_series(step0) if root else _mpi.NoSeries()) as series:
        while True:
            while engine.step() < ends[k]:
                step = engine.step()
                if not dumps_on and _wants_dumps(scene) and step * dt >= _dump_start(scene) - 1e-9:
                    if root:
                        record.dumps_dir.mkdir(exist_ok=True)
                    engine.commands(decks.render_dumps(scene, engine.name, out).splitlines())
                    dumps_on = True
                n = min((step // chunk + 1) * chunk, ends[k]) - step  # rows end on whole chunks or at a segment end
                n -= n % every if n > every and step + n == ends[k] else 0  # the last callback interval, then the rest
                engine.run(n)
                if coupler.sync_failure():
                    raise BlowUp(coupler.failure)
                row = _series_row(engine, coupler, scene)
                if row["samples"] and root:  # the steps after the last callback of a segment measured nothing
                    series.write(row)
                if root:
                    record.write_progress({"t": engine.step() * dt, "step": engine.step(), "dt": engine.dt(),
                                           "v_max": math.sqrt(coupler.v2max), "t_target": ends[k] * dt})
                if engine.step() % restart_every == 0 and engine.step() < ends[k]:
                    _save_state(engine.step(), coupler, sampler, rdir, comm if par else None)
            if k == len(ends) - 1:
                break
            window, rest, span = None, None, EXTEND_FRACTION * scene.time.duration
            if root:
                so_far = record.read_series(partial=True)
                window, rest = rec.steady_window(so_far), rec.at_rest(so_far, span)
                if rest and window.status != rec.OK:
                    print(f"aeolian: Q(t) at t = {engine.step() * dt:g}: no grain has moved since t = "
                          f"{engine.step() * dt - span:g}: transport has died out; the run is not extended", flush=True)
            if par:
                window, rest = comm.bcast((window, rest), root=0)
            if window.status == rec.OK or rest:
                break
            k += 1
            if root:
                print(f"aeolian: Q(t) at t = {engine.step() * dt:g}: {window.status} (window t >= "
                      f"{window.t_start:g}); the run goes on to t = {ends[k] * dt:g} (time.max_duration = "
                      f"{scene.duration_cap:g})", flush=True)
            if engine.step() % restart_every == 0:  # the engine wrote this step's restart: pair it
                _save_state(engine.step(), coupler, sampler, rdir, comm if par else None)
    if root:
        kept = {f"restart.{step}" for step in _restarts(rdir)}
        for p in rdir.glob("restart.*"):  # the engine's restart at the last step, which no state file pairs
            if p.name not in kept:
                p.unlink()
        record.finish_series()
    if sampler is not None:
        merged = _mpi.merged_profiles(sampler.accumulator, comm) if par else sampler.accumulator
        if root:
            record.write_profiles(merged, sampler.wind_profile(scene.fluid.tau))
    elapsed, cpu = time.monotonic() - t0, time.process_time() - cpu0
    work = engine.natoms() * (engine.step() - s0)
    result = {"natoms": engine.natoms(), "step": engine.step(), "t": engine.step() * dt, "extensions": k,
              "atom_steps_per_s": work / max(elapsed, 1e-9), "atom_steps_per_cpu_s": work / max(cpu, 1e-9),
              "loop_cpu_seconds": cpu, "v_max": math.sqrt(coupler.v2max)}
    if par:  # the CPU time of all ranks; the wind reductions' count and time (the wait for the slowest included)
        cpus = comm.gather(cpu, root=0)
        red = comm.gather(coupler.reduction_seconds, root=0)
        if root:
            result.update(ranks=comm.Get_size(), loop_cpu_seconds=float(sum(cpus)), loop_cpu_seconds_per_rank=cpus,
                          atom_steps_per_cpu_s=work / max(sum(cpus), 1e-9), loop_wall_seconds=elapsed,
                          wind_reductions=coupler.reductions, wind_reduction_seconds_per_rank=red)
    return result


def segment_ends(scene: Scene) -> list[int]:
    """Steps at which a run ends unless Q(t) is not steady there: time.duration, then every EXTEND_FRACTION of it
    (whole series rows, ending on whole chunks, so the restarts inside the extension pair with a coupling state) up
    to time.max_duration. A function of the scene only, so a resumed run knows its segment from its step."""
    dt, chunk = scene.dt, chunk_steps(scene)
    base = int(round(scene.time.duration / dt))
    cap = max(base, int(round(scene.duration_cap / dt)))
    step = max(chunk, chunk * int(round(EXTEND_FRACTION * scene.time.duration / (dt * chunk))))
    ends = [base]
    while ends[-1] < cap:
        ends.append(min(-(-ends[-1] // chunk) * chunk + step, cap))
    return ends


def chunk_steps(scene: Scene) -> int:
    """Steps per run chunk: one series row (outputs.series_every), a whole number of coupling intervals."""
    every = scene.coupling.every
    return max(every, every * int(round(scene.outputs.series_every / (scene.dt * every))))


def _hand_deck(deck: str, scene: Scene, engine: str, out: Path) -> str:
    """The deck as a user would run it: with the dump commands, and the run length."""
    dumps = decks.render_dumps(scene, engine, out)
    return (deck + "\n" + dumps + f"\n# aeolian adds the wind drag and runs in chunks; by hand:\n"
            f"run             {int(round(scene.time.duration / scene.dt))}\n")


def _wants_dumps(scene: Scene) -> bool:
    return scene.outputs.atoms.every > 0 or scene.outputs.contacts.every > 0


def _dump_start(scene: Scene) -> float:
    starts = [d.start for d in (scene.outputs.atoms, scene.outputs.contacts) if d.every > 0]
    return min(starts) if starts else math.inf


PROFILE_BLOCKS = 16


def _make_profiles(scene: Scene):
    if scene.outputs.profiles.every <= 0:
        return None
    from aeolian.profiles import ProfileAccumulator, uniform_edges

    o = scene.outputs.profiles
    # PROFILE_BLOCKS time blocks over the planned profile window: the errors of the bed observables resample them
    block = max(o.every, (scene.time.duration - o.start) / PROFILE_BLOCKS)
    return ProfileAccumulator(uniform_edges(0.0, scene.wind.top, scene.outputs.profile_dz),
                              scene.domain.Lx * scene.domain.Ly, block_time=block, frame_dt=o.every, t0=o.start)


def _series_row(engine, coupler: Coupler, scene: Scene) -> dict:
    """The series row (aeolian.dem.record.SERIES_COLUMNS) at the end of a chunk."""
    x = engine.array("x")
    r = engine.array("radius")
    coupler.bed_surface(np.asarray(x)[:, 2], np.asarray(r))  # under MPI over all ranks' grains
    z_b, tau_f = coupler.surface_fluid_stress()
    z_w, tau_w = coupler.wall_fluid_stress()
    m = coupler.pop_sample()
    return {"t": engine.step() * scene.dt, "step": engine.step(), "Q": m["Q"], "moving": m["moving"],
            "glued_fx": m["glued_fx"], "drag_fx": m["drag_fx"], "tau_f_surface": tau_f, "z_b": z_b,
            "z_s": coupler.z_s, "u_top": coupler.u[-1], "zmax": m["zmax"], "samples": int(m["samples"]),
            "tau_f_wall": tau_w, "z_w": z_w, "top_hits": int(m["top_hits"])}


def _save_state(step: int, coupler: Coupler, sampler: ProfileSampler | None, rdir: Path, comm=None) -> None:
    """The coupling state (its observers' included) and the profiles' sums next to the engine's restart of `step`;
    the pair counts only once the state file exists. Under MPI (`comm`) collective: the whole run's state (the same
    on every rank), written by rank 0."""
    state = {f"c_{k}": np.asarray(v) for k, v in coupler.state().items()}
    profiles = sampler.accumulator if sampler is not None else None
    if comm is not None and profiles is not None:
        profiles = _mpi.merged_profiles(profiles, comm)
    if comm is not None and comm.Get_rank() != 0:
        return
    if not (rdir / f"restart.{step}").exists():
        raise RuntimeError(f"the engine wrote no restart file {rdir / f'restart.{step}'} at step {step}; "
                           "check engine.log (disk full? the restart command overridden by engine_commands?)")
    if profiles is not None:
        state.update({f"p_{k}": np.asarray(v) for k, v in profiles.state().items()})
    with rec.atomic_path(rdir / f"state.{step}.npz", suffix=".npz") as tmp:
        np.savez(tmp, **state)
    for old in sorted(_restarts(rdir))[:-2]:
        for p in (rdir / f"restart.{old}", rdir / f"state.{old}.npz"):
            if p.exists():
                p.unlink()


def _restarts(rdir: Path) -> list[int]:
    steps = []
    for p in rdir.glob("state.*.npz"):
        m = re.fullmatch(r"state\.(\d+)\.npz", p.name)  # not the temporary files of a write
        if m and (rdir / f"restart.{m.group(1)}").exists():
            steps.append(int(m.group(1)))
    return steps


def _last_restart(rdir: Path):
    steps = _restarts(rdir)
    if not steps:
        return None
    s = max(steps)
    return s, rdir / f"restart.{s}", rdir / f"state.{s}.npz"
