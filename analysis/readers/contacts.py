"""The per-contact ``dump local`` reader: :class:`ContactReader` (columns by name, by a mapping or by the LIGGGHTS
``compute pair/gran/local`` layout), the LIGGGHTS column helpers, the CLI column-map syntax and the force rows of a
contact frame (:func:`contact_forces`).
"""

from __future__ import annotations

import io
import mmap
import re
from typing import Iterator, Sequence

import numpy as np
import pandas as pd

from .atoms import _batches, _by_file, _sep_for
from .index import DumpError, DumpIndex, Frame, FrameInfo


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


def contact_forces(contacts: Frame) -> np.ndarray:
    """(M, 3) total force on grain 1 by grain 2 (fy = 0 when absent)."""
    c = contacts.data
    fy = c.get("fy", np.zeros_like(c["fx"]))
    return np.column_stack([c["fx"], fy, c["fz"]])
