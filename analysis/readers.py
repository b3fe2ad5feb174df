"""Readers for LAMMPS/LIGGGHTS text dumps: per-atom ``dump custom`` and per-contact ``dump local``.

Two backends give the same per-frame arrays:

* ``fast``: an index of frame headers built with ``mmap`` (C-speed search), atom blocks parsed in batches of many
  frames by pandas' C parser (``usecols`` = only the needed columns).
* ``mdanalysis``: MDAnalysis' ``DumpReader`` (``additional_columns`` for the radius), for cross-checks and for users
  who already work with MDAnalysis. It needs a constant atom count: checked beforehand, because the reader counts
  lines to find frames and silently misaligns them when the count changes.

Guards (all through :class:`DumpIndex`): empty file, text that is not a dump, a frame whose number of atom lines
differs from its header (error), a truncated last frame (skipped and reported in ``report``), repeated time steps
(a resumed run that rewrote frames: the later copy wins, reported), missing columns (error naming the column and
the ``dump custom`` keyword that writes it). Frames carry coordinates in the dump's own length unit (d).
"""

from __future__ import annotations

import io
import mmap
import os
import re
import warnings
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Iterable, Iterator, Sequence

import numpy as np
import pandas as pd


class DumpError(ValueError):
    """A dump file that cannot be read as asked; the message names the file, the frame and the fix."""


@dataclass
class FrameInfo:
    """Header of one frame and where its data block lies in the file."""

    index: int  # position in DumpIndex.frames
    step: int
    n: int  # atoms (or entries) according to the header
    box: np.ndarray  # (3, 2) [[xlo, xhi], [ylo, yhi], [zlo, zhi]] of the orthogonal cell
    columns: tuple[str, ...]
    start: int  # byte offset of the first data line
    end: int  # byte offset after the last data line
    time: float | None = None
    tilt: tuple[float, float, float] | None = None
    path: str = ""  # file holding the frame
    findex: int = 0  # position of the frame within its file
    checked: bool = True  # its line count was checked against n (else: check_lines before use)

    @property
    def area(self) -> float:
        """Horizontal area Delta_x Delta_y of the cell (d^2)."""
        return float((self.box[0, 1] - self.box[0, 0]) * (self.box[1, 1] - self.box[1, 0]))


@dataclass
class Frame:
    """Data of one frame: ``data`` maps canonical names to arrays (sorted by atom id when ids are present)."""

    index: int
    step: int
    box: np.ndarray
    data: dict[str, np.ndarray]
    time: float | None = None

    @property
    def area(self) -> float:
        return float((self.box[0, 1] - self.box[0, 0]) * (self.box[1, 1] - self.box[1, 0]))

    def __len__(self) -> int:
        return len(next(iter(self.data.values()))) if self.data else 0


@dataclass
class Batch:
    """Consecutive frames in one set of arrays, for analyses that bin many frames at once: ``data`` maps canonical
    names to the frames' rows one after another, in file order (not sorted by id); frame k holds the rows
    ``offsets[k]:offsets[k + 1]``."""

    frames: list[FrameInfo]
    data: dict[str, np.ndarray]
    offsets: np.ndarray

    def __len__(self) -> int:
        return len(self.frames)

    def rows(self, k: int) -> slice:
        return slice(int(self.offsets[k]), int(self.offsets[k + 1]))


def batches_of(frames: Iterable[Frame], infos: Sequence[FrameInfo], max_lines: int = 500_000) -> Iterator[Batch]:
    """Group per-frame arrays into :class:`Batch` es of at most ``max_lines`` rows (at least one frame each)."""
    info = {f.index: f for f in infos}
    group: list[Frame] = []
    rows = 0

    def emit():
        keys = [k for k in group[0].data if all(k in g.data for g in group)]
        data = {k: np.concatenate([g.data[k] for g in group]) for k in keys}
        return Batch([info[g.index] for g in group], data, np.cumsum([0] + [len(g) for g in group]))

    for fr in frames:
        if group and rows + len(fr) > max_lines:
            yield emit()
            group, rows = [], 0
        group.append(fr)
        rows += len(fr)
    if group:
        yield emit()


_ITEM = b"ITEM:"
_FRAME_START = b"ITEM: TIMESTEP"  # LAMMPS and LIGGGHTS begin every frame with it


def _newline_offsets(mm, chunk: int = 1 << 26) -> np.ndarray:
    """Byte offsets of every newline of a mapped file (int64), found in 64 MB pieces by numpy."""
    view = np.frombuffer(mm, dtype=np.uint8)
    try:
        parts = [np.flatnonzero(view[a:a + chunk] == 10) + a for a in range(0, view.size, chunk)]
    finally:
        del view  # the mmap cannot close while a view exports its buffer
    return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)


def _next_item(mm, pos: int) -> int:
    """Offset of the next ``ITEM:`` at or after ``pos``, -1 if none: a one-byte search (memchr) for 'I', which data
    lines do not hold, then a comparison; several times faster than searching the five bytes."""
    while True:
        q = mm.find(b"I", pos)
        if q < 0 or mm[q:q + len(_ITEM)] == _ITEM:
            return q
        pos = q + 1


def _end_by_count(newlines: np.ndarray | None, start: int, n: int) -> int:
    """Offset after the n-th line from ``start`` by the newline index, -1 if the file has fewer lines (or no index)."""
    if newlines is None:
        return -1
    if n == 0:
        return start
    k = int(np.searchsorted(newlines, start)) + n - 1
    return int(newlines[k]) + 1 if k < newlines.size else -1


def check_lines(mm, f: "FrameInfo") -> None:
    """The check a deferred index left to the parser: the frame's data block holds exactly its header's count."""
    if f.checked:
        return
    block = np.frombuffer(mm, dtype=np.uint8, count=f.end - f.start, offset=f.start)
    nlines = int(np.count_nonzero(block == 10))
    del block
    if nlines != f.n:
        raise _count_error(f.path, f.step, nlines, f.n)


def _count_error(path: str, step: int, nlines: int, n: int) -> DumpError:
    return DumpError(f"{path}: frame at step {step} has {nlines} data lines but its header says {n}: the file is "
                     f"corrupt (interrupted write in the middle, or files concatenated); cut it before this frame")


class DumpIndex:
    """Index of the frames of a LAMMPS/LIGGGHTS text dump (``kind='atoms'`` for dump custom/atom, ``'entries'`` for
    dump local). ``frames`` lists complete frames; ``report`` lists what was skipped or repaired, in words.

    ``defer_counts``: the line count of each frame but the last of a file is checked by whoever parses the frame
    (:func:`check_lines`, done by the fast reader in its parser threads) instead of here: the index then touches
    only the headers (a frame's end is the next ``ITEM:``), and the one pass over the data happens in parallel."""

    def __init__(self, path, kind: str = "atoms", defer_counts: bool = False):
        if kind not in ("atoms", "entries"):
            raise ValueError(f"kind={kind!r}: use 'atoms' (dump custom) or 'entries' (dump local)")
        self.defer_counts = bool(defer_counts)
        self.paths = expand_paths(path)
        self.path = self.paths[0] if len(self.paths) == 1 else f"{self.paths[0]} (+{len(self.paths) - 1} files)"
        self.kind = kind
        self.report: list[str] = []
        self.frames: list[FrameInfo] = []
        for p in self.paths:
            if os.path.getsize(p) == 0:
                if len(self.paths) == 1:
                    raise DumpError(f"{p}: empty file (the run wrote no frame yet; check the dump interval)")
                self.report.append(f"skipped empty file {p}")
                continue
            with open(p, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
                self._scan(mm, p)
        self._dedupe()
        if not self.frames:
            raise DumpError(f"{self.path}: no complete frame ({'; '.join(self.report) or 'nothing readable'})")

    # ------------------------------------------------------------------ scanning
    def _scan(self, mm: mmap.mmap, path: str) -> None:
        size = len(mm)
        pos = 0
        nfile = 0
        count_item = b"NUMBER OF ATOMS" if self.kind == "atoms" else b"NUMBER OF ENTRIES"
        data_item = b"ATOMS" if self.kind == "atoms" else b"ENTRIES"
        other = b"NUMBER OF ENTRIES" if self.kind == "atoms" else b"NUMBER OF ATOMS"

        def line_at(p):
            q = mm.find(b"\n", p)
            if q < 0:
                return None, size  # unterminated: a truncated write
            return mm[p:q], q + 1

        newlines = None if self.defer_counts else _newline_offsets(mm)

        while pos < size:
            head: dict = {}
            frame_start = pos
            ok = True
            while True:
                line, nxt = line_at(pos)
                if line is None:
                    ok = False
                    break
                if not line.startswith(_ITEM):
                    if frame_start == 0 and not head:
                        raise DumpError(f"{path}: not a LAMMPS/LIGGGHTS text dump (first line {line[:60]!r}); "
                                        f"give a file written by `dump custom` or `dump local`")
                    raise DumpError(f"{path}: unexpected line {line[:60]!r} at byte {pos}: the file is corrupt")
                item = line[len(_ITEM):].strip()
                pos = nxt
                if item.startswith(data_item):
                    head["columns"] = tuple(c.decode() for c in item.split()[1:])
                    break
                if item.startswith(b"BOX BOUNDS"):
                    rows = []
                    for _ in range(3):
                        ln, pos = line_at(pos)
                        if ln is None:
                            ok = False
                            break
                        rows.append([float(t) for t in ln.split()])
                    if not ok:
                        break
                    head["bounds"] = rows
                    continue
                ln, pos = line_at(pos)
                if ln is None:
                    ok = False
                    break
                if item == b"TIMESTEP":
                    head["step"] = int(ln)
                elif item == b"TIME":
                    head["time"] = float(ln)
                elif item.startswith(count_item):
                    head["n"] = int(ln)
                elif item.startswith(other):
                    raise DumpError(f"{path}: this is a {'dump local' if self.kind == 'atoms' else 'per-atom dump'}"
                                    f" file; read it with the {'contacts' if self.kind == 'atoms' else 'atoms'} reader")
                # other items (UNITS, ...) carry one line that is not needed
            if not ok or "columns" not in head:
                self.report.append(f"skipped a truncated last frame at byte {frame_start} (header incomplete)")
                return
            start = pos
            missing = [k for k in ("step", "n", "bounds") if k not in head]
            if missing:
                raise DumpError(f"{path}: frame at byte {frame_start} lacks {missing} in its header")
            n = head["n"]
            # Deferred counts: a frame ends at the next ITEM: and the parser counts its lines. Otherwise: the
            # header's count of lines ends at the next frame's first line or at the end of the file, then the frame
            # is complete (one lookup in the newline index); if not, search and count, for the message.
            checked = True
            nxt_item = _next_item(mm, start) if newlines is None else None
            end = _end_by_count(newlines, start, n)
            if nxt_item is not None and nxt_item >= 0:  # deferred: not the file's last frame, counted when parsed
                end, nlines, unterminated, checked = nxt_item, n, False, False
            elif end >= 0 and (end == size or mm[end:end + len(_FRAME_START)] == _FRAME_START):
                nlines, unterminated = n, False
            else:
                if nxt_item is None:
                    nxt_item = _next_item(mm, start)
                end = size if nxt_item < 0 else nxt_item
                nlines = mm[start:end].count(b"\n")
                unterminated = end == size and end > start and mm[end - 1:end] != b"\n"
            if unterminated or nlines != n:
                if end == size and (unterminated or nlines < n):
                    self.report.append(f"skipped truncated last frame (step {head['step']}: "
                                       f"{nlines} of {n} lines)")
                    return
                raise _count_error(path, head["step"], nlines, n)
            box, tilt = _orthogonal_box(head["bounds"])
            self.frames.append(FrameInfo(len(self.frames), head["step"], n, box, head["columns"], start, end,
                                         head.get("time"), tilt, path, nfile, checked))
            nfile += 1
            pos = end

    def _dedupe(self) -> None:
        steps = [f.step for f in self.frames]
        if len(set(steps)) == len(steps) and all(a < b for a, b in zip(steps, steps[1:])):
            return
        last = {}
        for f in self.frames:
            last[f.step] = f  # a later copy of a step (resumed run) replaces the earlier one
        kept = sorted(last.values(), key=lambda f: f.step)
        self.report.append(f"{len(self.frames) - len(kept)} repeated or out-of-order time steps: kept the last "
                           f"copy of each step, sorted by step")
        for i, f in enumerate(kept):
            f.index = i
        self.frames = kept

    # ------------------------------------------------------------------ queries
    def __len__(self) -> int:
        return len(self.frames)

    @property
    def steps(self) -> np.ndarray:
        return np.array([f.step for f in self.frames], dtype=np.int64)

    @property
    def natoms_constant(self) -> bool:
        return len({f.n for f in self.frames}) == 1

    def select(self, start: int | None = None, stop: int | None = None, step: int | None = None,
               tmin: int | None = None) -> list[FrameInfo]:
        """Frames ``frames[start:stop:step]`` whose time step is >= ``tmin`` (steady state)."""
        fr = self.frames if tmin is None else [f for f in self.frames if f.step >= tmin]
        return fr[slice(start, stop, step)]


def expand_paths(path) -> list[str]:
    """A file, a directory (all ``*.dump``/``*.local`` files in it), a glob pattern, or a list of these -> the
    files, in natural order (``atoms.1000.dump`` before ``atoms.10000.dump``)."""
    import glob

    items = [path] if isinstance(path, (str, os.PathLike)) else list(path)
    out: list[str] = []
    for it in items:
        it = os.fspath(it)
        if os.path.isdir(it):
            found = [os.path.join(it, f) for f in os.listdir(it) if f.endswith((".dump", ".local", ".lammpstrj"))]
            if not found:
                raise FileNotFoundError(f"directory {it} holds no *.dump / *.local files")
            out.extend(found)
        elif os.path.exists(it):
            out.append(it)
        elif any(ch in it for ch in "*?["):
            found = glob.glob(it)
            if not found:
                raise FileNotFoundError(f"no file matches {it}")
            out.extend(found)
        else:
            raise FileNotFoundError(f"dump file {it} does not exist")
    key = lambda p: [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", os.path.basename(p))]
    return sorted(dict.fromkeys(out), key=key)


def _orthogonal_box(rows: list[list[float]]) -> tuple[np.ndarray, tuple | None]:
    """[[lo, hi]] x 3 of the cell from the BOX BOUNDS lines (triclinic bounding boxes converted as in LAMMPS)."""
    if all(len(r) == 2 for r in rows):
        return np.array(rows, dtype=float), None
    (xlo_b, xhi_b, xy), (ylo_b, yhi_b, xz), (zlo, zhi, yz) = rows
    xlo = xlo_b - min(0.0, xy, xz, xy + xz)
    xhi = xhi_b - max(0.0, xy, xz, xy + xz)
    ylo = ylo_b - min(0.0, yz)
    yhi = yhi_b - max(0.0, yz)
    return np.array([[xlo, xhi], [ylo, yhi], [zlo, zhi]]), (xy, xz, yz)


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


# ---------------------------------------------------------------------- per-contact dump local
#: header names understood without a mapping (write them with `dump_modify ID colname ...` in LAMMPS)
CONTACT_ALIASES = {
    "id1": ("id1", "patom1", "i"), "id2": ("id2", "patom2", "j"),
    "fx": ("fx",), "fy": ("fy",), "fz": ("fz",),
    "fnx": ("fnx",), "fny": ("fny",), "fnz": ("fnz",), "ftx": ("ftx",), "fty": ("fty",), "ftz": ("ftz",),
    "dx": ("dx", "delx", "bx"), "dy": ("dy", "dely", "by"), "dz": ("dz", "delz", "bz"),
    "x1": ("x1",), "y1": ("y1",), "z1": ("z1",), "x2": ("x2",), "y2": ("y2",), "z2": ("z2",),
}

# LIGGGHTS `compute pair/gran/local` keyword widths, in the order the compute writes them
_LIGGGHTS_WIDTHS = {"pos": ("x1", "y1", "z1", "x2", "y2", "z2"), "vel": ("vx1", "vy1", "vz1", "vx2", "vy2", "vz2"),
                    "id": ("id1", "id2", "periodic"), "force": ("fx", "fy", "fz"),
                    "force_normal": ("fnx", "fny", "fnz"), "force_tangential": ("ftx", "fty", "ftz"),
                    "torque": ("tqx", "tqy", "tqz"), "contactArea": ("area",), "contactPoint": ("cpx", "cpy", "cpz"),
                    "delta": ("delta",)}


def liggghts_contact_columns(compute_id: str, keywords: Sequence[str] = ("pos", "id", "force")) -> dict[str, str]:
    """Mapping ``{"c_ID[k]": canonical}`` for a LIGGGHTS ``compute ID all pair/gran/local <keywords>`` dumped with
    ``dump local ... c_ID[1] c_ID[2] ...`` (all columns in order)."""
    names: list[str] = []
    for k in keywords:
        if k not in _LIGGGHTS_WIDTHS:
            raise ValueError(f"LIGGGHTS pair/gran/local keyword {k!r} unknown; known: {sorted(_LIGGGHTS_WIDTHS)}")
        names.extend(_LIGGGHTS_WIDTHS[k])
    return {f"c_{compute_id}[{i + 1}]": n for i, n in enumerate(names)}


def parse_column_map(text: str | None) -> dict[str, str]:
    """'c_p[1]=id1,c_p[2]=id2,...' -> dict (CLI syntax)."""
    if not text:
        return {}
    out = {}
    for item in text.split(","):
        if "=" not in item:
            raise ValueError(f"column mapping item {item!r} must be COLUMN=NAME, e.g. c_pl[1]=id1")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


class ContactReader:
    """Per-contact frames of ``dump local`` files. Each frame's ``data`` holds id1, id2 (int) and fx, fy, fz: the
    total contact force on grain 1 by grain 2 (normal + tangential when given separately), plus the branch vector
    dx, dy, dz = x1 - x2 and/or positions z1, z2 when present.

    Columns are recognised by name (:data:`CONTACT_ALIASES`; LAMMPS: name them with ``dump_modify ID colname``),
    through ``columns`` (header name -> canonical name), or by position with ``preset='liggghts'`` (LIGGGHTS
    ``compute pair/gran/local pos id force_normal force_tangential``) or ``preset='liggghts:pos,id,force'``.
    A LIGGGHTS-style header (only ``c_ID[k]`` names) with the 15 fields of the default preset is read with it and
    the choice is reported.
    """

    def __init__(self, path, columns: dict[str, str] | None = None, preset: str | None = None,
                 batch_lines: int = 1_000_000):
        self.index = DumpIndex(path, "entries")
        self.path = self.index.path
        self.user_map = dict(columns or {})
        self.preset = preset
        self.batch_lines = batch_lines

    @property
    def report(self) -> list[str]:
        return self.index.report

    def _positional(self, preset: str, nfields: int) -> list[str]:
        kw = preset.split(":", 1)[1].split(",") if ":" in preset else ["pos", "id", "force_normal", "force_tangential"]
        names = list(liggghts_contact_columns("x", kw).values())
        if len(names) != nfields:
            raise DumpError(f"{self.path}: preset {preset!r} expects {len(names)} fields per contact line, the file "
                            f"has {nfields}; give the keywords of the compute, e.g. 'liggghts:pos,id,force'")
        return names

    def _map(self, cols: tuple[str, ...], nfields: int) -> tuple[dict[str, int], str | None]:
        """canonical -> field index; plus a note when a layout was inferred."""
        note = None
        if self.preset and self.preset.startswith("liggghts"):
            return {n: i for i, n in enumerate(self._positional(self.preset, nfields))}, None
        m: dict[str, int] = {}
        for i, c in enumerate(cols):
            if c in self.user_map:
                m[self.user_map[c]] = i
        for canon, names in CONTACT_ALIASES.items():
            if canon not in m:
                for n in names:
                    if n in cols:
                        m[canon] = cols.index(n)
                        break
        has_f = all(k in m for k in ("fx", "fz")) or all(k in m for k in ("fnx", "fnz", "ftx", "ftz"))
        if not self.user_map and not ("id1" in m) and all(re.fullmatch(r"c_\w+\[(\d+|\*)\]", c) for c in cols) \
                and nfields == 15:
            note = "contact columns read as LIGGGHTS pair/gran/local pos id force_normal force_tangential"
            return {n: i for i, n in enumerate(self._positional("liggghts", nfields))}, note
        missing = [k for k in ("id1", "id2") if k not in m] + ([] if has_f else ["fx/fz (or fnx,fnz,ftx,ftz)"])
        if missing:
            raise DumpError(f"{self.path}: contact dump columns {list(cols)} do not say which is {missing}; name them "
                            f"in LAMMPS with `dump_modify ID colname 1 id1 colname 2 id2 ...`, or pass a mapping "
                            f"(CLI: --contact-columns 'c_pl[1]=id1,c_pl[2]=id2,...') or --contact-preset "
                            f"'liggghts[:keywords]'")
        return m, note

    def frames(self, infos: Sequence[FrameInfo] | None = None) -> Iterator[Frame]:
        infos = self.index.frames if infos is None else list(infos)
        for path, group in _by_file(infos):
            with open(path, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
                yield from self._file_frames(mm, group)

    def _file_frames(self, mm, infos):
        for batch in _batches(infos, self.batch_lines):
            nonempty = [f for f in batch if f.n > 0]
            arrays: dict[str, np.ndarray] = {}
            m: dict[str, int] = {}
            if nonempty:
                buf = b"".join(mm[f.start:f.end] for f in nonempty)
                first = buf.split(b"\n", 1)[0].split()
                m, note = self._map(batch[0].columns, len(first))
                if note and note not in self.report:
                    self.report.append(note)
                idx = sorted(set(m.values()))
                df = pd.read_csv(io.BytesIO(buf), sep=_sep_for(buf[:4096]), header=None, usecols=idx, engine="c")
                cols = dict(zip(idx, df.columns))
                arrays = {k: df[cols[i]].to_numpy() for k, i in m.items()}
                for k, a in arrays.items():
                    if a.dtype.kind == "f" and np.isnan(a).any():
                        raise DumpError(f"{batch[0].path}: short contact line ({k} missing) in the frames from step "
                                        f"{batch[0].step}")
            off = 0
            for f in batch:
                sl = slice(off, off + f.n)
                if f.n:
                    off += f.n
                    d = {k: a[sl] for k, a in arrays.items()}
                    data = _canonical_contacts(d)
                else:
                    data = {k: np.empty(0, dtype=np.int64 if k.startswith("id") else float)
                            for k in ("id1", "id2", "fx", "fy", "fz")}
                yield Frame(f.index, f.step, f.box, data, f.time)


def _canonical_contacts(d: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = {"id1": np.asarray(d["id1"]).astype(np.int64), "id2": np.asarray(d["id2"]).astype(np.int64)}
    for ax in "xyz":
        if f"f{ax}" in d:
            out[f"f{ax}"] = np.asarray(d[f"f{ax}"], float)
        elif f"fn{ax}" in d and f"ft{ax}" in d:
            out[f"f{ax}"] = np.asarray(d[f"fn{ax}"], float) + np.asarray(d[f"ft{ax}"], float)
    for k in ("dx", "dy", "dz", "x1", "y1", "z1", "x2", "y2", "z2"):
        if k in d:
            out[k] = np.asarray(d[k], float)
    return out


def contact_heights(contacts: Frame, atoms: Frame | None, *, tol: float = 1e-3,
                    path: str = "") -> tuple[np.ndarray, np.ndarray]:
    """Centre heights (z1, z2) of the two grains of each contact.

    From the atoms frame of the same step (z of id1; z2 = z1 - dz when the branch vector is given, else z of
    id2), or from z1, z2 in the contact dump. Raises :class:`DumpError` when the files do not belong together:
    other step, unknown ids, or branch vectors that disagree with the atom positions by more than ``tol`` (d).
    """
    c = contacts.data
    if atoms is None:
        if "z1" in c and "z2" in c:
            return c["z1"], c["z2"]
        raise DumpError(f"{path}: contact dump has no positions (z1, z2); give the atoms dump of the same run")
    if atoms.step != contacts.step:
        raise DumpError(f"{path}: contacts at step {contacts.step} but atoms at step {atoms.step}: dump both with "
                        f"the same interval")
    ids = atoms.data.get("id")
    if ids is None:
        raise DumpError(f"{path}: atoms dump has no `id` column, so contacts cannot be matched to grains")
    z = np.asarray(atoms.data["z"], float)
    i1 = np.searchsorted(ids, c["id1"])
    i2 = np.searchsorted(ids, c["id2"])
    n = ids.size
    bad = (i1 >= n) | (i2 >= n)
    bad |= ids[np.minimum(i1, n - 1)] != c["id1"]
    bad |= ids[np.minimum(i2, n - 1)] != c["id2"]
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise DumpError(f"{path}: step {contacts.step}: contact between ids {c['id1'][k]} and {c['id2'][k]} names "
                        f"grain(s) absent from the atoms dump ({int(bad.sum())} such contacts): the contacts file "
                        f"does not belong to this atoms file")
    z1 = z[i1]
    if "dz" in c:
        z2 = z1 - c["dz"]
        # non-periodic z: the branch vector must join the two dumped centres
        dev = np.abs(z[i2] - z2)
        if dev.size and dev.max() > tol:
            k = int(np.argmax(dev))
            raise DumpError(f"{path}: step {contacts.step}: branch vector of contact {c['id1'][k]}-{c['id2'][k]} "
                            f"differs from the atom positions by {dev[k]:.3g} d: the contacts file does not belong "
                            f"to this atoms file (or z is periodic)")
        return z1, z2
    z2 = z[i2]
    if "z1" in c:
        dev = np.abs(c["z1"] - z1)
        if dev.size and dev.max() > tol:
            raise DumpError(f"{path}: step {contacts.step}: contact positions differ from the atoms dump by up to "
                            f"{dev.max():.3g} d: the contacts file does not belong to this atoms file")
    return z1, z2


def contact_forces(contacts: Frame) -> np.ndarray:
    """(M, 3) total force on grain 1 by grain 2 (fy = 0 when absent)."""
    c = contacts.data
    fy = c.get("fy", np.zeros_like(c["fx"]))
    return np.column_stack([c["fx"], fy, c["fz"]])


def write_dump(path, frames: Sequence[dict], columns: Sequence[str], box=((0, 10), (0, 1), (0, 10)),
               kind: str = "atoms", fmt: str = "%.10g", trailing_space: bool = True) -> None:
    """Write frames in LAMMPS text dump format (for tests and synthetic data). Each frame is a dict with 'step'
    and one array per column (or 'rows', an (N, ncol) array). ``kind='entries'`` writes a dump local file."""
    count, item = ("NUMBER OF ATOMS", "ATOMS") if kind == "atoms" else ("NUMBER OF ENTRIES", "ENTRIES")
    with open(path, "w") as fh:
        for fr in frames:
            rows = np.asarray(fr["rows"]) if "rows" in fr else np.column_stack([fr[c] for c in columns])
            b = fr.get("box", box)
            fh.write(f"ITEM: TIMESTEP\n{int(fr['step'])}\nITEM: {count}\n{len(rows)}\nITEM: BOX BOUNDS pp pp ff\n")
            fh.write("".join(f"{lo} {hi}\n" for lo, hi in b))
            fh.write(f"ITEM: {item} {' '.join(columns)}\n")
            end = " \n" if trailing_space else "\n"
            fh.write("".join(" ".join(fmt % v for v in row) + end for row in rows))
