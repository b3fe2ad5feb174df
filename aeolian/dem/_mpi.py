"""The run loop's MPI pieces (aeolian.dem.runner with ranks > 1; docs/mpi.md): the domain split, the profiles of
all ranks as one, and the series stand-in of the ranks that write nothing."""

from __future__ import annotations

import numpy as np

from aeolian.scene import Scene

# per-rank sums in a ProfileAccumulator state (added across ranks); the frame counts are the same on every rank
_SUMMED = ("sums", "contact", "force", "outside", "block_sums", "block_contact", "block_force")


def processors_line(scene: Scene, ranks: int) -> str:
    """The LAMMPS `processors` command that splits the box only along the bed (x; 3D: x and y), never in height:
    the grains lie in the bottom few d of a box `wind.top` high, so a split in z would leave ranks empty."""
    grid = "* 1 1" if scene.domain.kind == "quasi2d" else "* * 1"
    return (f"# {ranks} MPI ranks: the box is split along the bed only (the grains fill its bottom)\n"
            f"processors      {grid}\n")


def merged_profiles(acc, comm):
    """Rank 0: the ProfileAccumulator of the whole run (every rank's sums added; the frames, the same frames on
    every rank, counted once). Other ranks: None. Collective."""
    from aeolian.profiles import ProfileAccumulator

    st = acc.state()
    mine = {k: np.asarray(st[k], float) for k in _SUMMED}
    total = {k: np.zeros_like(v) for k, v in mine.items()}
    from mpi4py import MPI

    for k in _SUMMED:
        if mine[k].ndim == 0:
            total[k] = np.asarray(comm.reduce(float(mine[k]), op=MPI.SUM, root=0) or 0.0)
        else:
            comm.Reduce(np.ascontiguousarray(mine[k]), total[k], op=MPI.SUM, root=0)
    if comm.Get_rank() != 0:
        return None
    merged = dict(st)
    merged.update(total)
    merged["outside"] = int(round(float(total["outside"])))
    return ProfileAccumulator.from_state(merged)


def zero_profile_sums(state: dict) -> dict:
    """A saved (whole-run) profile state with its sums zeroed, frame counts and blocks kept: what a rank other than
    0 resumes from, so that the next merge adds the saved sums once."""
    out = dict(state)
    for k in _SUMMED:
        if k in out:
            out[k] = np.zeros_like(np.asarray(out[k], float))
    return out


class NoSeries:
    """The series writer of a rank that writes nothing (rank 0 writes series.csv)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        return None

    def write(self, row: dict) -> None:
        return None
