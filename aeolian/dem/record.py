"""The run record: the one owner of a DEM run directory.

Every process that writes a run directory, and every reader of one, goes through this module: the runner
(:mod:`aeolian.dem.runner`) writes through it, ``aeolian analyze run`` (:mod:`analysis.run`), the workflow's
``clear_stale_run.py`` and report read through it. It holds

* the layout: the names of the files (:class:`RunRecord`);
* the schemas: the columns of ``series.csv`` (:data:`SERIES_COLUMNS`), the entries of ``summary.json``;
* atomic writes (:func:`atomic_path`, :func:`write_text`, :func:`write_json`, :func:`write_table`): a temporary
  file ``<name>.<pid>.tmp`` renamed over the final name, so a crash never leaves a complete-looking file and two
  processes never share a temporary file;
* the lock (:class:`FileLock`): one writer per directory;
* the steady-state rule (:func:`steady_window`) and the statistics of the summary (:func:`estimate`,
  :func:`series_statistics`).

Layout
------
A run directory holds (complete only when ``DONE`` exists; ``summary.json`` and ``DONE`` are written last)::

    run.lock                 the lock: held (flock) by the process writing the directory; it names that process
    run.json                 the run's identity: engine, scene, LAMMPS pair form (run_identity)
    scene.yaml               the validated scene
    transport.<lmp|lig>      the rendered deck of the first start (transport-resume-<step>.* for resumed starts)
    series.csv               time series, one row per outputs.series_every (series.csv.partial while running)
    profiles.csv             in-situ height profiles (aeolian.profiles columns), if outputs.profiles.every > 0
    profile_blocks.csv       the same resolved in time blocks (column `block`), when the accumulator provides them
    wind_profile.csv         the mean wind over the profile window on the wind grid: z, u, tau_f, tau_g
                             (ProfileSampler.wind_profile; tau_g = tau - tau_f, in steady state the drag above z)
    dumps/atoms.<step>.dump  per-atom dumps (id type radius x y z vx vy vz), if outputs.atoms.every > 0
    dumps/contacts.<step>.local  per-contact dumps, if outputs.contacts.every > 0
    restart/                 engine restart + coupling state (restart.<step>, state.<step>.npz; the last two kept)
    engine.log, progress.json, FAILED (only after a failure: the cause and the fix)
    starts.jsonl             one line per start or resume: UTC time, t reached before it, ranks, the code (software)
    summary.json, DONE

Columns of series.csv (:data:`SERIES_COLUMNS`): t, step, Q (Eq. S5, sum of grain momenta per bed area), moving
(grains faster than 0.1 u*), glued_fx (streamwise force per bed area taken by the glued layer), drag_fx (total drag
per bed area = tau_g(0)), tau_f_surface (fluid shear stress tau - tau_g at the bed surface z_b), z_b, z_s (fully
rough surface height), u_top (wind at the top), zmax (highest grain centre), samples (callback calls averaged into
the row), tau_f_wall (fluid stress left at the bottom of the wind, taken by no grain), z_w (that height), top_hits
(grain-calls with a centre within coupling.TOP_BAND d_max of the reflective top). Q, moving, glued_fx, drag_fx and
zmax are means over the row's callback calls, top_hits their sum; the wind quantities (tau_f_surface, z_b, z_s,
u_top, tau_f_wall, z_w) are the values at the row's end (they follow a moving average of time constant
coupling.window, longer than a row). Natural units.

Steady state
------------
One rule, for the runner and the analysis alike (:func:`steady_window`): the MSER-5 truncation on Q(t)
(:func:`aeolian.stats.mser_start`) picks the first row of the average; the rows from there to the end are the
window. Each series mean over the window (:func:`estimate`) carries its standard error and integrated
autocorrelation time (:func:`aeolian.stats.mean_error`) and a status:

``ok``
    steady, and enough of it;
``window empty``
    no row to average;
``too few samples``
    fewer than :data:`MIN_ROWS` rows, or a window shorter than :data:`MIN_TAU_SPAN` integrated autocorrelation
    times (an error from fewer than 10 independent samples is itself unreliable and biased low);
``not steady``
    the least-squares line through the window changes by more than :data:`DRIFT_SIGMAS` standard errors over it
    (:func:`aeolian.stats.drift`; tested before the length, so that a drifting window says so).

The run's status is the worst of Q's status and, with in-situ profiles, that of the profile window
(``outputs.profiles.start`` to the end; ``window empty`` if it starts after the end).

Exit codes of ``aeolian dem run``
---------------------------------
0 (:data:`EXIT_OK`) the run's status is ok; 2 bad input (a scene key, an argument); 3 (:data:`EXIT_BLOWUP`) the
run blew up (``FAILED`` says why; no summary); 4 (:data:`EXIT_TOO_SHORT`) complete, but a window is empty or has
too few samples (the message says how long to run); 5 (:data:`EXIT_NOT_STEADY`) complete, but Q is not steady at
the end; 6 (:data:`EXIT_LOCKED`) another process holds the directory's lock (nothing was changed). With 4 and 5 the
summary is written, with every number and its status.
"""

from __future__ import annotations

import csv
import errno
import fcntl
import json
import math
import os
import socket
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from aeolian import decks
from aeolian.scene import Scene, read_yaml
from aeolian.stats import drift, mean_error, mser_start

__all__ = ["SERIES_COLUMNS", "BUDGET_COLUMNS", "OK", "WINDOW_EMPTY", "TOO_FEW", "NOT_STEADY", "MIN_ROWS",
           "MIN_TAU_SPAN", "DRIFT_SIGMAS", "MSER_RULE", "EXIT_OK", "EXIT_BLOWUP", "EXIT_TOO_SHORT", "EXIT_NOT_STEADY",
           "EXIT_LOCKED", "temporary_path", "atomic_path", "write_text", "to_json", "write_json", "write_table",
           "Locked", "FileLock", "run_identity", "RunRecord", "SeriesWriter", "run_directory_of", "Window",
           "measured", "steady_window", "estimate", "series_statistics", "profile_window", "run_status", "exit_code"]

SERIES_COLUMNS = ("t", "step", "Q", "moving", "glued_fx", "drag_fx", "tau_f_surface", "z_b", "z_s", "u_top", "zmax",
                  "samples", "tau_f_wall", "z_w", "top_hits")
_SERIES_FORMAT = {"t": "{:.6g}", "step": "{:d}", "Q": "{:.8g}", "moving": "{:.6g}", "glued_fx": "{:.8g}",
                  "drag_fx": "{:.8g}", "tau_f_surface": "{:.8g}", "z_b": "{:.4g}", "z_s": "{:.4g}", "u_top": "{:.6g}",
                  "zmax": "{:.4g}", "samples": "{:d}", "tau_f_wall": "{:.8g}", "z_w": "{:.4g}", "top_hits": "{:d}"}
BUDGET_COLUMNS = ("drag_fx", "glued_fx", "tau_f_wall", "tau_f_surface")

OK, WINDOW_EMPTY, TOO_FEW, NOT_STEADY = "ok", "window empty", "too few samples", "not steady"
_SEVERITY = {OK: 0, NOT_STEADY: 1, TOO_FEW: 2, WINDOW_EMPTY: 3}
MIN_ROWS = 20  # MSER-5 needs 4 batches of 5; mean_error needs 4 samples
MIN_TAU_SPAN = 20.0  # a window of >= 20 tau_int holds >= 10 independent samples
DRIFT_SIGMAS = 3.0
MSER_RULE = "MSER-5 on Q(t)"

EXIT_OK, EXIT_BLOWUP, EXIT_TOO_SHORT, EXIT_NOT_STEADY, EXIT_LOCKED = 0, 3, 4, 5, 6
_EXIT = {OK: EXIT_OK, NOT_STEADY: EXIT_NOT_STEADY, TOO_FEW: EXIT_TOO_SHORT, WINDOW_EMPTY: EXIT_TOO_SHORT}


# ------------------------------------------------------------------------------------------------ atomic writes
def temporary_path(path: str | os.PathLike, suffix: str = "") -> Path:
    """The temporary name of an atomic write of `path` by this process: ``<name>.<pid>.tmp<suffix>``."""
    path = Path(path)
    return path.with_name(f"{path.name}.{os.getpid()}.tmp{suffix}")


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = "") -> Iterator[Path]:
    """Context manager yielding a temporary path to write; on success it is renamed over `path`.

    Parameters
    ----------
    path : path-like
        The final file; its directory is made if missing.
    suffix : str, optional
        Ending of the temporary name, for writers that insist on one (``np.savez``: ".npz").

    Yields
    ------
    pathlib.Path
        ``<name>.<pid>.tmp<suffix>`` next to `path`; removed if the block raises.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(path, suffix)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write `text` to `path` atomically (:func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def to_json(data, indent: int | None = 2) -> str:
    """Strict JSON of `data`: numpy scalars and arrays as numbers and lists, NaN and infinities as null."""
    def clean(x):
        if isinstance(x, Mapping):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple, np.ndarray)):
            return [clean(v) for v in x]
        if isinstance(x, (np.integer, np.bool_)):
            return x.item()
        if isinstance(x, (float, np.floating)):
            return float(x) if math.isfinite(float(x)) else None
        return x
    return json.dumps(clean(data), indent=indent, allow_nan=False)


def write_json(path: str | os.PathLike, data, indent: int | None = 2) -> None:
    """Write `data` as strict JSON (:func:`to_json`) to `path` atomically."""
    write_text(path, to_json(data, indent))


def write_table(df, path: str | os.PathLike) -> None:
    """Write the DataFrame `df` atomically: Parquet for the suffix .parquet (pyarrow), CSV otherwise."""
    path = Path(path)
    with atomic_path(path) as tmp:
        if path.suffix == ".parquet":
            df.to_parquet(tmp, index=False)
        else:
            df.to_csv(tmp, index=False)


# ------------------------------------------------------------------------------------------------ the lock
class Locked(RuntimeError):
    """Another process holds the lock. ``holder`` is what it wrote into the lock file (pid, host, started,
    command), or ``{"pid": ...}`` from the kernel's lock table, or {}."""

    def __init__(self, message: str, holder: dict):
        super().__init__(message)
        self.holder = holder


class FileLock:
    """An advisory lock (``fcntl.flock``) on a lock file, held for as long as the object is.

    Parameters
    ----------
    path : path-like
        The lock file; made if missing, never removed (removing a lock file lets two processes lock two files).
    what : str
        What the lock guards, for messages: "run directory /x", "bed /y".
    shared : bool, optional
        A shared lock (readers that write files of their own: ``aeolian analyze``) instead of an exclusive one.
        Shared holders exclude an exclusive holder and share with each other.

    Notes
    -----
    The exclusive holder writes its pid, host, start time and command line into the file and empties it when it
    releases the lock. The lock belongs to the open file: it ends when the holder closes it or dies (also by
    ``kill -9``), so a killed holder leaves no stale lock. The file is opened close-on-exec: a child process
    started with exec (multiprocessing "spawn", subprocess) does not hold it.
    """

    def __init__(self, path: str | os.PathLike, what: str, *, shared: bool = False):
        self.path, self.what, self.shared = Path(path), what, shared
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        """True while this object holds the lock."""
        return self._fd is not None

    def acquire(self, *, wait: bool = False, on_wait: Callable[[str], None] | None = None) -> "FileLock":
        """Take the lock.

        Parameters
        ----------
        wait : bool, optional
            Wait for the holder to release it (False: raise :class:`Locked` at once).
        on_wait : callable, optional
            With `wait`, called once with a one-line message naming the holder before waiting.

        Returns
        -------
        FileLock
            self.

        Raises
        ------
        Locked
            If another process holds the lock and `wait` is False.
        """
        if self._fd is not None:
            raise RuntimeError(f"{self.what}: lock {self.path} is already held by this object")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        op = fcntl.LOCK_SH if self.shared else fcntl.LOCK_EX
        try:
            try:
                fcntl.flock(fd, op | fcntl.LOCK_NB)
            except OSError as exc:
                if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN):
                    raise
                holder = _holder(fd)
                if not wait:
                    raise Locked(f"{self.what} is in use by {_describe(holder)}; wait for it to end, or stop it, "
                                 f"or use another directory", holder) from None
                if on_wait is not None:
                    on_wait(f"{self.what} is in use by {_describe(holder)}: waiting for it")
                fcntl.flock(fd, op)
            if not self.shared:
                info = {"pid": os.getpid(), "host": socket.gethostname(),
                        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command": " ".join(sys.argv)}
                os.ftruncate(fd, 0)
                os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        except BaseException:
            os.close(fd)
            raise
        self._fd = fd
        return self

    def release(self) -> None:
        """Release the lock (the exclusive holder empties the file first). A no-op if not held."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            if not self.shared:
                os.ftruncate(fd, 0)
        finally:
            os.close(fd)

    def __enter__(self) -> "FileLock":
        return self if self.held else self.acquire()  # also `with lock.acquire(wait=True): ...`

    def __exit__(self, *exc) -> None:
        self.release()


def _holder(fd: int) -> dict:
    """Who holds the lock on the open file `fd`: the exclusive holder's own record (pid, host, started, command)
    when the kernel's lock table (Linux /proc/locks) confirms its pid or cannot be read, else the pids of that
    table, else {}."""
    try:
        info = json.loads(os.pread(fd, 4096, 0).decode() or "{}")
    except (OSError, ValueError, UnicodeDecodeError):
        info = {}
    info = info if isinstance(info, dict) else {}
    pids = _flock_pids(fd)
    if pids is None:
        return info
    if info.get("pid") in pids or (info.get("host") not in (None, socket.gethostname())):
        return info
    return {"pid": pids[0] if len(pids) == 1 else pids} if pids else {}


def _flock_pids(fd: int) -> list[int] | None:
    """The pids holding flock locks on the file open as `fd`, from /proc/locks (None where it cannot be read)."""
    st = os.fstat(fd)
    key = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    try:
        lines = Path("/proc/locks").read_text().splitlines()
    except OSError:
        return None
    return sorted({int(f[4]) for f in (line.split() for line in lines)
                   if len(f) > 5 and f[1] == "FLOCK" and f[5] == key and f[4].isdigit()})


def _describe(holder: dict) -> str:
    if not holder:
        return "another process"
    pid = holder.get("pid")
    text = f"pid {', '.join(map(str, pid))}" if isinstance(pid, list) else f"pid {pid}"
    if holder.get("host"):
        text += f" on {holder['host']}"
    if holder.get("started"):
        text += f" since {holder['started']}"
    if holder.get("command"):
        text += f" (`{holder['command']}`)"
    return text


# ------------------------------------------------------------------------------------------------ identity
def run_identity(scene: Scene, engine: str, lammps_pair: str = decks.TRANSPORT_PAIR) -> dict:
    """What a run directory's run.json holds: the engine, the scene and (LAMMPS) the pair form, as JSON data."""
    mine = {"engine": engine, "scene": scene.to_dict()}
    if engine == "lammps" and lammps_pair != "legacy":  # run directories from before the pair choice are legacy
        mine["lammps_pair"] = lammps_pair
    return json.loads(json.dumps(mine))


def _normalised(identity: dict) -> dict:
    """`identity` with its scene passed through the current Scene (keys added since it was written take their
    defaults); as it is when that scene no longer validates."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            scene = Scene.from_dict(identity["scene"]).to_dict()
    except (ValueError, TypeError, KeyError):
        return identity
    return {**identity, "scene": json.loads(json.dumps(scene))}


# ------------------------------------------------------------------------------------------------ the directory
class RunRecord:
    """A run directory: its files, its lock, and how to read and write them.

    Parameters
    ----------
    path : path-like
        The run directory (need not exist yet).

    Examples
    --------
    >>> rec = RunRecord("runs/a")
    >>> rec.series_path.name
    'series.csv'
    """

    LOCK, IDENTITY, SCENE = "run.lock", "run.json", "scene.yaml"
    SERIES, SERIES_PARTIAL = "series.csv", "series.csv.partial"
    PROFILES, PROFILE_BLOCKS, WIND_PROFILE = "profiles.csv", "profile_blocks.csv", "wind_profile.csv"
    SUMMARY, DONE, FAILED, PROGRESS, ENGINE_LOG = "summary.json", "DONE", "FAILED", "progress.json", "engine.log"
    RESTART, DUMPS, STARTS = "restart", "dumps", "starts.jsonl"

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)

    def __repr__(self) -> str:
        return f"RunRecord({str(self.path)!r})"

    def file(self, name: str) -> Path:
        """The path of file `name` in the directory."""
        return self.path / name

    lock_path = property(lambda self: self.path / self.LOCK, doc="run.lock")
    identity_path = property(lambda self: self.path / self.IDENTITY, doc="run.json")
    scene_path = property(lambda self: self.path / self.SCENE, doc="scene.yaml")
    series_path = property(lambda self: self.path / self.SERIES, doc="series.csv")
    partial_series_path = property(lambda self: self.path / self.SERIES_PARTIAL, doc="series.csv.partial")
    profiles_path = property(lambda self: self.path / self.PROFILES, doc="profiles.csv")
    profile_blocks_path = property(lambda self: self.path / self.PROFILE_BLOCKS, doc="profile_blocks.csv")
    wind_profile_path = property(lambda self: self.path / self.WIND_PROFILE, doc="wind_profile.csv")
    summary_path = property(lambda self: self.path / self.SUMMARY, doc="summary.json")
    progress_path = property(lambda self: self.path / self.PROGRESS, doc="progress.json")
    engine_log = property(lambda self: self.path / self.ENGINE_LOG, doc="engine.log")
    restart_dir = property(lambda self: self.path / self.RESTART, doc="restart/")
    dumps_dir = property(lambda self: self.path / self.DUMPS, doc="dumps/")
    starts_path = property(lambda self: self.path / self.STARTS, doc="starts.jsonl")

    # ---------------------------------------------------------------- lock
    def lock(self, *, shared: bool = False) -> FileLock:
        """The directory's lock (not yet taken): exclusive for the run's writer, `shared` for processes that only
        add files of their own (``aeolian analyze``). Use as ``with record.lock(): ...``."""
        return FileLock(self.lock_path, f"run directory {self.path}", shared=shared)

    # ---------------------------------------------------------------- identity
    def identity(self) -> dict | None:
        """The contents of run.json, or None if there is none."""
        try:
            return json.loads(self.identity_path.read_text())
        except FileNotFoundError:
            return None

    def holds(self, identity: dict) -> bool:
        """True if run.json exists and names the run `identity` (:func:`run_identity`). Scenes are compared with
        the defaults of keys added since run.json was written filled in."""
        theirs = self.identity()
        return theirs is not None and _normalised(theirs) == _normalised(identity)

    def claim(self, scene: Scene, identity: dict) -> None:
        """Make the directory the run `identity` of `scene`: write scene.yaml and run.json if there is no run.json,
        accept the same run, refuse another.

        Raises
        ------
        ValueError
            If the directory holds a run of another scene, engine or LAMMPS pair form.
        """
        theirs = self.identity()
        if theirs is None:
            self.path.mkdir(parents=True, exist_ok=True)
            scene.save(self.scene_path)
            write_json(self.identity_path, identity, indent=1)
        elif not self.holds(identity):
            raise ValueError(f"run directory {self.path} holds a run of another scene, engine or LAMMPS pair form "
                             f"({theirs.get('engine')}, {theirs.get('lammps_pair', 'legacy')}); "
                             "give a new --out directory or delete this one")

    # ---------------------------------------------------------------- outcome
    def is_complete(self) -> bool:
        """True once the run finished (DONE exists)."""
        return self.file(self.DONE).exists()

    def read_summary(self) -> dict:
        """summary.json as a dict ({} if there is none)."""
        try:
            return json.loads(self.summary_path.read_text())
        except FileNotFoundError:
            return {}

    def write_summary(self, summary: dict) -> None:
        """Write summary.json and then DONE: the run is complete."""
        write_json(self.summary_path, summary)
        write_text(self.file(self.DONE), "complete\n")

    def write_failure(self, message: str) -> None:
        """Write FAILED with the cause and the fix."""
        write_text(self.file(self.FAILED), message + "\n")

    def clear_outcome(self) -> None:
        """Remove FAILED and summary.json of an earlier start (the run is going to be continued)."""
        for name in (self.FAILED, self.SUMMARY):
            self.file(name).unlink(missing_ok=True)

    def log_start(self, entry: dict) -> None:
        """Append one line to starts.jsonl: a start (or resume) of the run, the time the run had reached before it
        (``t_before``; 0 for a new run, a resume goes on from the last restart at or below it) and the code it runs
        (:func:`aeolian.provenance.software`)."""
        with open(self.starts_path, "a") as f:
            f.write(json.dumps(entry) + "\n")

    def read_starts(self) -> list[dict]:
        """The starts logged in starts.jsonl, first first ([] for a directory written before the log existed)."""
        try:
            return [json.loads(line) for line in self.starts_path.read_text().splitlines() if line.strip()]
        except FileNotFoundError:
            return []

    def read_progress(self) -> dict:
        """progress.json (t, step, dt, v_max, t_target), {} if none or unreadable."""
        try:
            return json.loads(self.progress_path.read_text())
        except (OSError, ValueError):
            return {}

    def write_progress(self, progress: dict) -> None:
        write_json(self.progress_path, progress, indent=None)

    # ---------------------------------------------------------------- scene
    def read_scene(self) -> dict:
        """The scene as a dict: from summary.json, else scene.yaml, else {}."""
        scene = self.read_summary().get("scene")
        if scene is None and self.scene_path.exists():
            scene = read_yaml(self.scene_path, "scene file")
        return scene or {}

    # ---------------------------------------------------------------- series
    def read_series(self, partial: bool | None = None):
        """The time series as a DataFrame, or None if there is none.

        Parameters
        ----------
        partial : bool or None, optional
            True: series.csv.partial (the run's rows so far); False: series.csv only; None: series.csv, else the
            partial one.

        Raises
        ------
        ValueError
            If the file lacks the columns t and Q.
        """
        import pandas as pd

        names = {True: [self.SERIES_PARTIAL], False: [self.SERIES], None: [self.SERIES, self.SERIES_PARTIAL]}[partial]
        for name in names:
            path = self.file(name)
            if path.exists():
                df = pd.read_csv(path)
                if "t" not in df or "Q" not in df:
                    raise ValueError(f"{path}: needs columns t and Q (has {list(df.columns)}); write it with "
                                     "`aeolian dem run`")
                return df
        return None

    @contextmanager
    def open_series(self, resume_step: int | None = None) -> Iterator["SeriesWriter"]:
        """Start the partial series and yield a :class:`SeriesWriter` appending to it.

        Parameters
        ----------
        resume_step : int or None
            None: a fresh series (header only). A step: the run resumes from its restart at that step, so the rows
            up to it are kept and later ones dropped (they are run again); rows of an older column set are carried
            into the current columns (missing values empty).
        """
        part = self.partial_series_path
        rows = []
        if resume_step is not None and part.exists():
            with open(part, newline="") as fh:
                rows = [[r.get(c) or "" for c in SERIES_COLUMNS] for r in csv.DictReader(fh)
                        if r.get("step") and int(r["step"]) <= resume_step]
        with atomic_path(part) as tmp, open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(SERIES_COLUMNS)
            w.writerows(rows)
        writer = SeriesWriter(part)
        try:
            yield writer
        finally:
            writer.close()

    def finish_series(self) -> None:
        """Rename the partial series to series.csv (the run's last row is written)."""
        os.replace(self.partial_series_path, self.series_path)

    # ---------------------------------------------------------------- profiles
    def read_profiles(self, blocks: bool = False):
        """profiles.csv as a DataFrame, or None; `blocks`: profile_blocks.csv (a `block` column + the profile
        columns)."""
        import pandas as pd

        path = self.profile_blocks_path if blocks else self.profiles_path
        return pd.read_csv(path) if path.exists() else None

    def write_profiles(self, accumulator, wind=None) -> None:
        """Write profiles.csv from a :class:`~aeolian.profiles.ProfileAccumulator`, profile_blocks.csv when it
        resolves its profiles in time blocks (``block_time`` > 0), and wind_profile.csv from `wind`
        (the DataFrame of :meth:`aeolian.coupling.ProfileSampler.wind_profile`, if not None)."""
        write_table(accumulator.profiles(), self.profiles_path)
        if getattr(accumulator, "block_time", 0.0) > 0:
            write_table(accumulator.block_profiles(), self.profile_blocks_path)
        if wind is not None:
            write_table(wind, self.wind_profile_path)

    def read_wind_profile(self):
        """wind_profile.csv as a DataFrame, or None."""
        import pandas as pd

        return pd.read_csv(self.wind_profile_path) if self.wind_profile_path.exists() else None


class SeriesWriter:
    """Appends rows to a series file in the columns and number formats of :data:`SERIES_COLUMNS`, each row flushed
    (a killed run keeps every row it wrote)."""

    def __init__(self, path: str | os.PathLike):
        self._fh = open(path, "a", newline="")
        self._csv = csv.writer(self._fh)

    def write(self, row: Mapping) -> None:
        """Append one row: a mapping with every column of :data:`SERIES_COLUMNS`."""
        missing = [c for c in SERIES_COLUMNS if c not in row]
        if missing:
            raise ValueError(f"series row lacks column(s) {missing}; give all of {list(SERIES_COLUMNS)}")
        self._csv.writerow([_SERIES_FORMAT[c].format(row[c]) for c in SERIES_COLUMNS])
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


def run_directory_of(path: str | os.PathLike) -> Path | None:
    """The run directory that holds `path` (its nearest ancestor with a run.json), or None."""
    p = Path(path).resolve()
    for d in (p, *p.parents) if p.is_dir() else p.parents:
        if (d / RunRecord.IDENTITY).exists():
            return d
    return None


# ------------------------------------------------------------------------------------------------ steady state
@dataclass(frozen=True)
class Window:
    """The rows of a series that its means are taken over: t_start <= t <= t_end (row times), n rows.

    ``rule`` says how t_start was chosen (:data:`MSER_RULE`, or a fixed start); ``status`` is that of Q over the
    window (:func:`estimate`).
    """

    t_start: float
    t_end: float
    n: int
    rule: str
    status: str

    def select(self, series):
        """The rows of `series` (a DataFrame with column t) in the window."""
        if self.n == 0:
            return series.iloc[0:0]
        t = series["t"].to_numpy(float)
        return series[(t >= self.t_start) & (t <= self.t_end)]

    def to_dict(self) -> dict:
        return asdict(self)


def measured(series):
    """The rows of `series` that hold a measurement: a row of no callback call (``samples`` 0) has none."""
    if series is None or "samples" not in series:
        return series
    return series[series["samples"].fillna(1).to_numpy() != 0]


def steady_window(series, t_start: float | None = None, rule: str | None = None) -> Window:
    """The steady-state window of a run's series: the record's one rule.

    Parameters
    ----------
    series : pandas.DataFrame or None
        The run's rows (columns t and Q).
    t_start : float, optional
        A fixed start instead of the rule (``aeolian analyze run --start-fraction``): rows with t >= t_start.
    rule : str, optional
        How the fixed start was chosen, for the window's ``rule``.

    Returns
    -------
    Window
        Without `t_start`: from the MSER-5 truncation point of Q(t) (:func:`aeolian.stats.mser_start`) to the last
        row. Its status is Q's (:func:`estimate`).
    """
    series = measured(series)
    if series is None or len(series) == 0:
        return Window(float("nan") if t_start is None else float(t_start), float("nan"), 0,
                      rule or (MSER_RULE if t_start is None else f"t >= {t_start:g}"), WINDOW_EMPTY)
    t = series["t"].to_numpy(float)
    q = series["Q"].to_numpy(float)
    if t_start is None:
        i0, rule = mser_start(q), MSER_RULE
    else:
        i0, rule = int(np.searchsorted(t, t_start - 1e-9 * max(1.0, abs(t_start)))), rule or f"t >= {t_start:g}"
    if i0 >= t.size:
        return Window(float(t_start), float(t[-1]), 0, rule, WINDOW_EMPTY)
    status = estimate(t[i0:], q[i0:])["status"]
    return Window(float(t[i0]), float(t[-1]), int(t.size - i0), rule, status)


def at_rest(series, span: float) -> bool:
    """Whether transport has died out: no grain faster than 0.1 u* (series column ``moving``) in any measured row
    of the last `span` time units. Final: the wind of Eq. M2c is steady, with no fluctuation to lift a grain of a
    bed at rest, so going on would only add rows of zero (a run at rest is not extended; :mod:`aeolian.dem.runner`)."""
    series = measured(series)
    if series is None or len(series) == 0 or "moving" not in series:
        return False
    t = series["t"].to_numpy(float)
    if t[-1] - t[0] < span:
        return False
    return bool(np.all(series["moving"].to_numpy(float)[t >= t[-1] - span] == 0.0))


def estimate(t, x) -> dict:
    """Mean of a series over its rows (t, x), with its error and status.

    Parameters
    ----------
    t, x : array_like
        Row times (evenly spaced) and values, e.g. a window's rows (:meth:`Window.select`).

    Returns
    -------
    dict
        ``mean``, ``err`` (standard error), ``tau_int`` (integrated autocorrelation time; both
        :func:`aeolian.stats.mean_error`), ``t_start``, ``t_end``, ``n`` (rows), ``drift`` and ``drift_err`` (change
        of the least-squares line over the rows and its error, :func:`aeolian.stats.drift`), ``tau_res`` (the
        autocorrelation time of the fluctuations about that line) and ``status``, the first that applies of:
        ``window empty`` (no row), ``too few samples`` (fewer than MIN_ROWS rows), ``not steady`` (|drift| >
        DRIFT_SIGMAS drift_err), ``too few samples`` (n dt < MIN_TAU_SPAN tau_int), ``ok``.

    Notes
    -----
    The drift is tested against the fluctuations about the line (tau_res), so that a trend does not hide itself by
    lengthening the autocorrelation time; the length of the window is measured in the autocorrelation time of the
    series itself (tau_int), the one its error is computed with. Both come from the window, and in a window of a
    few tau_int both are biased low (:func:`aeolian.stats.mean_error`): a window of fewer than ~10 true tau_int
    can pass for 20.
    """
    t, x = np.asarray(t, float), np.asarray(x, float)
    ok = np.isfinite(x)
    t, x = t[ok], x[ok]
    n = int(x.size)
    nan = float("nan")
    out = {"mean": nan, "err": nan, "tau_int": nan, "t_start": float(t[0]) if n else nan,
           "t_end": float(t[-1]) if n else nan, "n": n, "drift": nan, "drift_err": nan, "tau_res": nan}
    if n == 0:
        return {**out, "status": WINDOW_EMPTY}
    dt = float(np.median(np.diff(t))) if n > 1 else nan
    out["mean"], out["err"], out["tau_int"] = mean_error(x, dt)
    if n < MIN_ROWS:
        return {**out, "status": TOO_FEW}
    out["drift"], out["drift_err"], out["tau_res"] = drift(t, x)
    if not (math.isfinite(out["err"]) and math.isfinite(out["drift_err"])):
        return {**out, "status": TOO_FEW}
    if abs(out["drift"]) > DRIFT_SIGMAS * out["drift_err"]:
        return {**out, "status": NOT_STEADY}
    if n * dt < MIN_TAU_SPAN * out["tau_int"]:
        return {**out, "status": TOO_FEW}
    return {**out, "status": OK}


def series_statistics(series, tau: float, window: Window | None = None) -> dict:
    """The statistics of a run's series for its summary.

    Parameters
    ----------
    series : pandas.DataFrame or None
        The run's rows (:data:`SERIES_COLUMNS`; columns other than t and Q may be missing).
    tau : float
        The wind shear stress of the scene (the momentum the wind supplies per bed area and time).
    window : Window, optional
        The window of the means (default :func:`steady_window` of `series`).

    Returns
    -------
    dict
        ``window`` (:meth:`Window.to_dict`); :func:`estimate` dicts ``Q``, ``moving``, ``zmax``; ``budget``: estimates
        of drag_fx, glued_fx, tau_f_wall, tau_f_surface and ``residual`` = (drag_fx + tau_f_wall - tau)/tau, the
        part of the wind's momentum neither the grains nor the bottom of the wind take; ``top``: ``hits`` (grain-calls
        at the reflective top, whole run), ``rows_with_hits`` and ``fraction_of_rows``; ``warnings`` (a list).
    """
    series = measured(series)
    window = window or steady_window(series)
    rows = window.select(series) if series is not None else None
    t = rows["t"].to_numpy(float) if rows is not None else np.array([])

    def est(col):
        return estimate(t, rows[col].to_numpy(float)) if rows is not None and col in rows else estimate([], [])

    out = {"window": window.to_dict(), "Q": est("Q"), "moving": est("moving"), "zmax": est("zmax")}
    budget = {k: est(k) for k in BUDGET_COLUMNS}
    if rows is not None and {"drag_fx", "tau_f_wall"} <= set(rows) and tau:
        budget["residual"] = estimate(t, (rows["drag_fx"].to_numpy(float) + rows["tau_f_wall"].to_numpy(float)
                                          - tau) / tau)
    else:
        budget["residual"] = estimate([], [])
    budget["tau"] = tau
    budget["residual_definition"] = "(drag_fx + tau_f_wall - tau) / tau"
    out["budget"] = budget
    warn = []
    if series is not None and "top_hits" in series:
        hits = series["top_hits"].fillna(0).to_numpy(float)
        out["top"] = {"hits": int(hits.sum()), "rows_with_hits": int((hits > 0).sum()),
                      "fraction_of_rows": float((hits > 0).mean()) if hits.size else float("nan")}
        if hits.sum() > 0:
            warn.append(f"top contact: grains reached the reflective top in {int((hits > 0).sum())} of {hits.size} "
                        f"rows ({int(hits.sum())} grain-calls): the top bounds the hops; raise wind.top")
    else:
        out["top"] = {"hits": None, "rows_with_hits": None, "fraction_of_rows": None}
    out["warnings"] = warn
    return out


def profile_window(profiles_every: float, profiles_start: float, t_end: float, window: Window) -> dict | None:
    """The window of the in-situ profiles (``outputs.profiles``) against the steady window of the series.

    Returns
    -------
    dict or None
        None without profiles; else ``t_start``, ``t_end``, ``status`` (``window empty`` if the profiles start at
        or after the end of the run, else ``ok``), ``differs`` (True when its start is not the steady window's) and
        a ``note`` saying how they differ.
    """
    if profiles_every <= 0:
        return None
    out = {"t_start": float(profiles_start), "t_end": float(t_end),
           "status": WINDOW_EMPTY if profiles_start >= t_end else OK, "differs": False, "note": ""}
    s = window.t_start
    if out["status"] == WINDOW_EMPTY:
        out["note"] = (f"the profiles start at outputs.profiles.start = {profiles_start:g}, at or after the end of the "
                       f"run (t = {t_end:g}): no profile; lower outputs.profiles.start or run longer")
    elif math.isfinite(s) and abs(s - profiles_start) > 1e-9:
        out["differs"] = True
        if profiles_start < s:
            out["note"] = (f"the profiles average t in [{profiles_start:g}, {t_end:g}], from before the steady state "
                           f"found in Q(t) (t >= {s:g}): they include part of the transient (`aeolian analyze run` keeps "
                           f"the time blocks inside the steady window); or set outputs.profiles.start >= {s:g}")
        else:
            out["note"] = (f"the profiles average t in [{profiles_start:g}, {t_end:g}], the series means t in "
                           f"[{s:g}, {t_end:g}]")
    return out


def run_status(summary: dict) -> tuple[str, str]:
    """The run's status and a one-line message saying what to do (empty when ok): the worst of Q's status and that
    of the profile window (``summary["profiles"]``)."""
    q = summary.get("Q") or {}
    parts = [(q.get("status", WINDOW_EMPTY), _q_message(summary))]
    prof = summary.get("profiles") or {}
    if prof.get("status", OK) != OK:
        parts.append((prof["status"], prof.get("note", "")))
    status = max((s for s, _ in parts), key=_SEVERITY.__getitem__)
    return status, "; ".join(m for s, m in parts if s != OK and m)


def exit_code(summary: dict) -> int:
    """The exit code of ``aeolian dem run`` for a finished run's summary (:data:`EXIT_OK`, :data:`EXIT_TOO_SHORT`,
    :data:`EXIT_NOT_STEADY`)."""
    return _EXIT[run_status(summary)[0]]


def _q_message(summary: dict) -> str:
    q = summary.get("Q") or {}
    status = q.get("status", WINDOW_EMPTY)
    every = (summary.get("scene") or {}).get("outputs", {}).get("series_every")
    dur = summary.get("duration") or {}
    if dur.get("cap") is not None and dur.get("planned") is not None and dur["cap"] > dur["planned"]:
        cap = f"; or raise time.max_duration (now {dur['cap']:g}, reached)"
    else:
        cap = "; or set time.max_duration to let the run extend itself until it is steady"
    if status == WINDOW_EMPTY:
        rows = f" = {MIN_ROWS * every:g} time units" if every else ""
        return f"Q has no row to average: run longer (at least {MIN_ROWS} series rows{rows})"
    a, b, n = q.get("t_start"), q.get("t_end"), q.get("n")
    if status == TOO_FEW:
        dt = (b - a) / max(n - 1, 1) if n > 1 else (every or 0.0)
        tau = q.get("tau_int")
        tau = tau if isinstance(tau, (int, float)) and math.isfinite(tau) else None
        need = max(MIN_ROWS * dt, MIN_TAU_SPAN * tau if tau else 0.0)
        times = f" and >= {MIN_TAU_SPAN:g} autocorrelation times (tau = {tau:.3g})" if tau else ""
        return (f"Q has too few samples: its steady window t in [{a:g}, {b:g}] holds {n} rows, and a steady mean "
                f"needs >= {MIN_ROWS} rows{times}: {need:.4g} time units; run to t >= {a + need:.4g} at least "
                f"(--set time.duration=...){cap}")
    if status == NOT_STEADY:
        return (f"Q is not steady: its trend changes it by {q['drift']:.3g} +- {q['drift_err']:.2g} over t in "
                f"[{a:g}, {b:g}] (more than {DRIFT_SIGMAS:g} standard errors); run longer{cap}")
    return ""
