"""The frame index of LAMMPS/LIGGGHTS text dumps: :class:`DumpIndex` (frame headers found with ``mmap``, the newline
and offset helpers, the line-count checks, file expansion, the orthogonal box of triclinic bounds), the per-frame and
batched data records (:class:`FrameInfo`, :class:`Frame`, :class:`Batch`, :func:`batches_of`) and :class:`DumpError`.

Guards (all through :class:`DumpIndex`): empty file, text that is not a dump, a frame whose number of atom lines
differs from its header (error), a truncated last frame (skipped and reported in ``report``), repeated time steps
(a resumed run that rewrote frames: the later copy wins, reported). Frames carry coordinates in the dump's own length
unit (d).
"""

from __future__ import annotations

import mmap
import os
import re
from dataclasses import dataclass
from typing import Iterable, Iterator, Sequence

import numpy as np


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
