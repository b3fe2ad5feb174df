"""Per-atom ``dump custom`` readers: which columns mean what (:func:`atom_columns`), the fast backend
(:class:`FastDumpReader`: pandas' C parser on batches of many frames, parsed on threads), the MDAnalysis backend
(:class:`MDADumpReader`, for cross-checks) and :func:`open_dump`, which picks one. Missing columns are an error naming
the column and the ``dump custom`` keyword that writes it.
"""

from __future__ import annotations

import io
import mmap
import warnings
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from typing import Iterable, Iterator, Sequence

import numpy as np
import pandas as pd

from .index import Batch, DumpError, DumpIndex, Frame, FrameInfo, batches_of, check_lines


# ---------------------------------------------------------------------- atoms: which columns mean what
_COORDS = (("x", "y", "z"), ("xs", "ys", "zs"), ("xu", "yu", "zu"), ("xsu", "ysu", "zsu"))  # MDAnalysis' order


def atom_columns(columns: Sequence[str], need: Iterable[str], path: str = "", radius: float | None = None) -> dict:
    """Map canonical names (id, type, radius, x, y, z, vx, vy, vz, ...) to the dump's columns; raise naming what
    is missing. Radius may come from ``radius``, ``diameter`` (halved) or the fallback value ``radius=``."""
    cols = list(columns)
    m: dict[str, tuple[str, str]] = {}  # canonical -> (column, how)
    for names in _COORDS:
        if all(c in cols for c in names):
            how = "scaled" if names[0].startswith("xs") else "plain"
            for canon, c in zip("xyz", names):
                m[canon] = (c, how)
            break
    for c in ("id", "type", "vx", "vy", "vz", "fx", "fy", "fz", "mass"):
        if c in cols:
            m[c] = (c, "plain")
    if "radius" in cols:
        m["radius"] = ("radius", "plain")
    elif "diameter" in cols:
        m["radius"] = ("diameter", "half")
    missing = []
    for c in need:
        if c == "radius" and "radius" not in m and radius is not None:
            continue
        if c not in m:
            missing.append(c)
    if missing:
        hint = {"radius": "add `radius` to `dump custom` (or pass a fixed radius for monodisperse grains)",
                "z": "add `x y z` (or xs ys zs / xu yu zu) to `dump custom`",
                "vx": "add `vx vy vz` to `dump custom`", "vz": "add `vx vy vz` to `dump custom`",
                "id": "add `id` to `dump custom`"}
        raise DumpError(f"{path}: dump lacks column(s) {missing} (has {cols}); "
                        + "; ".join(hint.get(c, f"add `{c}`") for c in missing))
    return m


def _sep_for(sample: bytes) -> str:
    """' ' for LAMMPS' single-space lines (fastest), a whitespace regex for padded or tab-separated files."""
    line = sample.split(b"\n", 1)[0]
    return r"\s+" if (b"  " in line.rstrip() or b"\t" in line or line.startswith(b" ")) else " "


def _parse_columns(buf: bytes, usecols: list[int], names: list[str], path, step) -> dict[str, np.ndarray]:
    """The columns `usecols` (named `names`) of the data lines in `buf`, as numpy arrays, through pandas' C parser
    (a single space for LAMMPS' own lines, a whitespace regex for padded or tab-separated files); a line with a value
    missing or one that is not a number is a DumpError. pyarrow's
    multi-threaded CSV reader was tried here: no faster inside the reader's two parser threads (61.5 against 64 ms
    for 2e5 lines)."""
    df = pd.read_csv(io.BytesIO(buf), sep=_sep_for(buf[:4096]), header=None, usecols=usecols, names=None, engine="c")
    df.columns = names
    text = [c for c in names if df[c].dtype.kind not in "iuf"]
    if text:  # a value that is not a number turns its column into text
        raise DumpError(f"{path}: short or unreadable data line in the batch starting at step {step}: column "
                        f"{text[0]} holds a value that is not a number")
    arrays = {c: df[c].to_numpy() for c in names}
    for c, a in arrays.items():  # a short line leaves its last columns empty: NaN
        if a.dtype.kind == "f" and np.isnan(a).any():
            bad = int(np.flatnonzero(np.isnan(a))[0])
            raise DumpError(f"{path}: short or unreadable data line ({c} missing) in the frame holding row {bad} of "
                            f"the batch starting at step {step}")
    return arrays


# ---------------------------------------------------------------------- fast backend
class FastDumpReader:
    """Per-atom frames through pandas' C parser. ``need``: canonical names required (error if absent); other
    available canonical columns are read only if listed in ``want``. ``dtype``: float type of the returned arrays
    (float32 reproduces MDAnalysis' arrays bit for bit)."""

    backend = "fast"

    def __init__(self, path, need=("z", "radius", "vx", "vz"), want=("id", "y", "vy"), radius: float | None = None,
                 dtype=np.float64, batch_lines: int = 100_000, threads: int = 2):
        self.index = DumpIndex(path, "atoms", defer_counts=True)  # counts checked in _parse, on the threads
        self.path = self.index.path
        self.need, self.want = tuple(need), tuple(want)
        self.radius = radius
        self.dtype = np.dtype(dtype)
        self.batch_lines = int(batch_lines)
        if not (isinstance(threads, int) and threads >= 1):
            raise ValueError(f"threads={threads!r}: give the number of parser threads, >= 1")
        self.threads = threads  # pandas' C parser releases the GIL for much of its work: batches parse side by side

    @property
    def report(self) -> list[str]:
        return self.index.report

    def batches(self, infos: Sequence[FrameInfo] | None = None) -> Iterator[Batch]:
        """The selected frames (default: all) in batches of at most ``batch_lines`` rows, rows in file order."""
        infos = self.index.frames if infos is None else list(infos)
        for path, group in _by_file(infos):
            with open(path, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
                if self.threads == 1:
                    for batch in _batches(group, self.batch_lines):
                        yield self._parse(mm, batch)
                    continue
                # at most `threads` batches parsed ahead of the consumer (memory stays bounded on large dumps)
                with ThreadPoolExecutor(self.threads) as pool:
                    ahead: deque = deque()
                    for batch in _batches(group, self.batch_lines):
                        ahead.append(pool.submit(self._parse, mm, batch))
                        if len(ahead) > self.threads:
                            yield ahead.popleft().result()
                    while ahead:
                        yield ahead.popleft().result()

    def frames(self, infos: Sequence[FrameInfo] | None = None) -> Iterator[Frame]:
        for b in self.batches(infos):
            for k, f in enumerate(b.frames):
                sl = b.rows(k)
                data = {name: a[sl] for name, a in b.data.items()}
                ids = data.get("id")
                if ids is not None and ids.size > 1 and not np.all(ids[1:] > ids[:-1]):
                    order = np.argsort(ids, kind="stable")
                    data = {name: a[order] for name, a in data.items()}
                yield Frame(f.index, f.step, f.box, data, f.time)

    def _parse(self, mm, batch: list[FrameInfo]) -> Batch:
        cols = batch[0].columns
        m = atom_columns(cols, self.need, self.path, self.radius)
        wanted = [c for c in dict.fromkeys((*self.need, *self.want)) if c in m]
        src = sorted({m[c][0] for c in wanted}, key=cols.index)
        for f in batch:
            check_lines(mm, f)
        buf = b"".join(mm[f.start:f.end] for f in batch)
        arrays = _parse_columns(buf, [cols.index(c) for c in src], src, self.path, batch[0].step)
        counts = [f.n for f in batch]
        offsets = np.cumsum([0] + counts)
        conv: dict[str, np.ndarray] = {}
        for canon in wanted:  # whole batch at once: one conversion per column
            c, how = m[canon]
            a = arrays[c]
            if canon in ("id", "type"):
                conv[canon] = a.astype(np.int64, copy=False)
                continue
            a = a.astype(self.dtype, copy=False)
            if how == "scaled":  # fractional coordinates -> lengths, with each frame's own box
                ax = "xyz".index(canon)
                lo = np.repeat([f.box[ax, 0] for f in batch], counts)
                hi = np.repeat([f.box[ax, 1] for f in batch], counts)
                a = (lo + a * (hi - lo)).astype(self.dtype)
            conv[canon] = a / 2 if how == "half" else a
        if "radius" in self.need and "radius" not in conv:
            conv["radius"] = np.full(int(offsets[-1]), self.radius, dtype=self.dtype)
        return Batch(list(batch), conv, offsets)


def _by_file(infos: Sequence[FrameInfo]) -> Iterator[tuple[str, list[FrameInfo]]]:
    """Runs of consecutive frames from the same file."""
    run: list[FrameInfo] = []
    for f in infos:
        if run and f.path != run[-1].path:
            yield run[0].path, run
            run = []
        run.append(f)
    if run:
        yield run[0].path, run


def _batches(infos: Sequence[FrameInfo], max_lines: int) -> Iterator[list[FrameInfo]]:
    """Runs of consecutive frames with the same columns and at most ``max_lines`` lines (at least one frame)."""
    batch: list[FrameInfo] = []
    lines = 0
    for f in infos:
        contiguous = not batch or (f.columns == batch[-1].columns and f.path == batch[-1].path)
        if batch and (not contiguous or lines + f.n > max_lines):
            yield batch
            batch, lines = [], 0
        batch.append(f)
        lines += f.n
    if batch:
        yield batch


# ---------------------------------------------------------------------- MDAnalysis backend
class MDADumpReader:
    """Per-atom frames through MDAnalysis' ``DumpReader`` (``additional_columns=['radius']``). Positions and
    velocities come as MDAnalysis stores them (float32, positions shifted so the box starts at 0: shifted back here).
    Refuses dumps whose atom count changes, which MDAnalysis would silently misread."""

    backend = "mdanalysis"

    def __init__(self, path, need=("z", "radius", "vx", "vz"), want=("id", "y", "vy"), radius: float | None = None,
                 dtype=np.float32):
        self.index = DumpIndex(path, "atoms")
        self.path = self.index.path
        self.need, self.want, self.radius = tuple(need), tuple(want), radius
        if not self.index.natoms_constant:
            counts = sorted({f.n for f in self.index.frames})
            first = next(f for f in self.index.frames if f.n != self.index.frames[0].n)
            raise DumpError(f"{self.path}: atom count changes (first at step {first.step}; counts {counts[:5]}); "
                            f"MDAnalysis cannot read such a dump and would misalign frames: use backend='fast'")
        if self.index.report and any("repeated" in r for r in self.index.report):
            raise DumpError(f"{self.path}: repeated time steps ({self.index.report}); MDAnalysis would read both "
                            f"copies: use backend='fast', which keeps the last copy")
        cols = self.index.frames[0].columns
        self.map = atom_columns(cols, self.need, self.path, radius)
        self._extra = [c for c in ("radius", "diameter", "type") if c in cols]
        self._universes: dict = {}
        self.dtype = np.dtype(dtype)

    def _universe(self, path: str):
        """One MDAnalysis Universe per file, checked against the header scan of that file."""
        if path not in self._universes:
            import MDAnalysis as mda

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # MDAnalysis warns about missing masses and guessed attributes
                u = mda.Universe(path, format="LAMMPSDUMP", additional_columns=self._extra, dt=1.0)
            n_mda = u.trajectory.n_frames
            n_ok = sum(1 for f in self.index.frames if f.path == path)
            if n_mda < n_ok or n_mda > n_ok + 1:
                raise DumpError(f"{path}: MDAnalysis sees {n_mda} frames, the header scan {n_ok}: the file layout "
                                f"is irregular; use backend='fast'")
            self._universes[path] = u
        return self._universes[path]

    @property
    def report(self) -> list[str]:
        return self.index.report

    def frames(self, infos: Sequence[FrameInfo] | None = None) -> Iterator[Frame]:
        infos = self.index.frames if infos is None else list(infos)
        for f in infos:
            u = self._universe(f.path)
            ids = u.atoms.ids.astype(np.int64)
            ts = u.trajectory[f.findex]  # complete frames come first, so indices agree (a truncated tail is never touched)
            if int(ts.data["step"]) != f.step:
                raise DumpError(f"{self.path}: MDAnalysis frame {f.index} is step {ts.data['step']}, expected "
                                f"{f.step}; use backend='fast'")
            data: dict[str, np.ndarray] = {}
            lo = f.box[:, 0]
            pos = ts.positions
            for ax, canon in enumerate("xyz"):
                if canon in self.map:
                    data[canon] = (pos[:, ax].astype(np.float64) + lo[ax]).astype(self.dtype)
            if ts.has_velocities:
                for ax, canon in enumerate(("vx", "vy", "vz")):
                    data[canon] = ts.velocities[:, ax].astype(self.dtype)
            if "radius" in ts.data:
                data["radius"] = np.asarray(ts.data["radius"]).astype(self.dtype)
            elif "diameter" in ts.data:
                data["radius"] = (np.asarray(ts.data["diameter"]) / 2).astype(self.dtype)
            elif self.radius is not None:
                data["radius"] = np.full(len(ids), self.radius, dtype=self.dtype)
            data["id"] = np.sort(ids)
            if "type" in ts.data:
                data["type"] = np.asarray(ts.data["type"]).astype(np.int64)
            missing = [c for c in self.need if c not in data]
            if missing:
                raise DumpError(f"{self.path}: MDAnalysis returned no {missing}")
            yield Frame(f.index, f.step, f.box, data, f.time)

    def batches(self, infos: Sequence[FrameInfo] | None = None, max_lines: int = 500_000) -> Iterator[Batch]:
        """The selected frames grouped into batches (rows sorted by id within each frame, as MDAnalysis reads them)."""
        infos = self.index.frames if infos is None else list(infos)
        return batches_of(self.frames(infos), infos, max_lines)


def open_dump(path, backend: str = "fast", **kw):
    """Reader for a per-atom dump: ``backend='fast'`` (pandas) or ``'mdanalysis'``."""
    if backend == "fast":
        return FastDumpReader(path, **kw)
    if backend in ("mdanalysis", "mda"):
        return MDADumpReader(path, **kw)
    raise ValueError(f"backend={backend!r}: use 'fast' or 'mdanalysis'")
