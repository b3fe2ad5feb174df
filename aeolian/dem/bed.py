"""Bed preparation: a step of its own, reused by every run on the same bed.

``prepare_bed(scene, engine, beds_root)`` renders the initial cloud of grains and the bed deck into ``beds_root/<engine>-<hash>/``
(the hash covers the bed-relevant scene keys, :meth:`Scene.bed_keys`), runs it on the engine in a child process and
leaves ``bed.data`` (the settled bed, glued layer = type 2) and ``bed.json`` (keys, hash, engine, grain counts, the
bed's layering number) only
when it succeeded. An existing complete bed directory is reused as it is. Runs started side by side on the same bed
take turns through a lock file next to it (``<engine>-<hash>.lock``, :class:`aeolian.dem.record.FileLock`): the
first makes the bed in ``<engine>-<hash>.<pid>.partial``, the others wait (saying who prepares it) and reuse it.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

from aeolian import decks
from aeolian.dem.record import FileLock, write_json
from aeolian.scene import Scene


def bed_dir(scene: Scene, engine: str, root: str | Path) -> Path:
    return Path(root) / f"{engine}-{scene.bed_hash()}"


def is_complete(path: Path) -> bool:
    return (path / "bed.json").exists() and (path / "bed.data").exists()


def prepare_bed(scene: Scene, engine: str, root: str | Path, *, force: bool = False, timeout: float | None = None) -> Path:
    """The directory of the settled bed for `scene` on `engine` under `root` (made if missing). Returns the path."""
    if engine not in decks.ENGINES:
        raise ValueError(f"engine {engine!r} is not known; use one of {list(decks.ENGINES)}")
    final = bed_dir(scene, engine, root)
    if is_complete(final) and not force:
        return final
    final.parent.mkdir(parents=True, exist_ok=True)
    lock = FileLock(final.with_name(final.name + ".lock"), f"bed {final}")
    lock.acquire(wait=True, on_wait=lambda msg: print(f"aeolian: {msg}", file=sys.stderr, flush=True))
    try:  # the lock ends with this process, also if it dies
        if is_complete(final) and not force:  # made by another run while this one waited
            return final
        return _make_bed(scene, engine, final, timeout)
    finally:
        lock.release()


def _make_bed(scene: Scene, engine: str, final: Path, timeout: float | None) -> Path:
    from aeolian.engines import run_in_process

    for stale in final.parent.glob(f"{final.name}.*partial"):  # of a preparer that died (this one holds the lock)
        shutil.rmtree(stale)
    tmp = final.with_name(f"{final.name}.{os.getpid()}.partial")
    tmp.mkdir(parents=True)
    (tmp / "lattice.data").write_text(decks.lattice_data(scene, decks.ntypes(engine)))
    deck = decks.render_bed(scene, engine, str(tmp / "lattice.data"), str(tmp / "bed.data"))
    deck_path = tmp / f"bed.{decks.SUFFIX[engine]}"
    deck_path.write_text(deck)
    try:
        info = run_in_process(engine, _run_bed, str(deck_path), timeout=timeout, log=str(tmp / "bed.log"))
    except Exception as exc:
        log = tmp / "bed.log"
        if log.exists() and "bed_not_at_rest_after" in log.read_text(errors="replace"):
            raise RuntimeError(f"bed for scene {scene.name!r} not at rest after settling (a grain still faster than "
                               f"{decks.SETTLE_SPEED:g} sqrt(g d)); lower time.dt or raise contact.t_c; the log: {log}"
                               ) from exc
        raise
    atoms = decks.read_data_atoms(tmp / "bed.data")
    glued = int((atoms["type"] == 2).sum())
    if glued == 0:
        raise RuntimeError(f"bed preparation for scene {scene.name!r} glued no grain (no centre below "
                           f"{decks.bed_cut(scene)['glue']:g} after settling); check the deck in " + str(tmp))
    meta = {"engine": engine, "hash": scene.bed_hash(), "keys": scene.bed_keys(), "n_grains": int(atoms["id"].size),
            "n_glued": glued, "bed_top": float(atoms["z"].max()), "steps": info["steps"], "settle_time": info["time"],
            **layering(atoms["z"])}
    write_json(tmp / "bed.json", meta)
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)  # complete beds appear atomically
    return final


def layering(z, depth=(2.0, 8.0), periods=(0.7, 1.1)) -> dict:
    """How layered (crystalline) a settled bed is: the layer order parameter |<exp(2 pi i z / a)>| of the grain
    centres between depth[1] and depth[0] below the bed's top (the mean of its highest 1% of centres; no lower than
    1.5 d above the floor, clear of the glued layer), at its largest over layer spacings a in `periods` (d): the
    peak of the centres' structure factor along z. 1 for centres in flat rows, ~1/sqrt(N) for a random packing of N
    centres in the window (its value returned as `layering_random`), whatever the resolution of a phi(z) profile."""
    import numpy as np

    z = np.asarray(z, float)
    top = float(np.sort(z)[-max(1, z.size // 100):].mean())
    lo, hi = max(1.5, top - depth[1]), top - depth[0]
    zz = z[(z >= lo) & (z <= hi)]
    if zz.size < 10:
        return {"layering": float("nan"), "layering_window": [lo, hi]}
    a = np.linspace(periods[0], periods[1], 401)
    order = np.abs(np.exp(2j * np.pi * zz[None, :] / a[:, None]).mean(axis=1))
    k = int(np.argmax(order))
    return {"layering": float(order[k]), "layering_period": float(a[k]), "layering_random": float(zz.size ** -0.5),
            "layering_window": [round(lo, 3), round(hi, 3)]}


def _run_bed(engine, deck_path: str) -> dict:
    engine.file(deck_path)
    return {"steps": engine.step(), "time": engine.time()}
