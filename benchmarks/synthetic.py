"""Synthetic LAMMPS text dumps for the tests and the benchmarks (:func:`write_dump`); not production code, so it
lives here rather than in :mod:`analysis.readers`. The tests import it as ``benchmarks.synthetic`` (``python -m
pytest`` from the repository root), the benchmark scripts as ``synthetic`` (their own folder is on ``sys.path``).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np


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
