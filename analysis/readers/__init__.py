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

One job per module: :mod:`.index` (the frame index, the frame records, :class:`DumpError`), :mod:`.atoms` (the two
per-atom readers and :func:`open_dump`), :mod:`.contacts` (the ``dump local`` reader), :mod:`.matching` (contacts
matched to the atom heights of the same step). The names below are re-exported here. Synthetic dumps for tests and
benchmarks: ``benchmarks/synthetic.py``.
"""

from .atoms import FastDumpReader, MDADumpReader, atom_columns, open_dump
from .contacts import CONTACT_ALIASES, ContactReader, contact_forces, liggghts_contact_columns, parse_column_map
from .index import Batch, DumpError, DumpIndex, Frame, FrameInfo, batches_of, check_lines, expand_paths
from .matching import contact_heights

__all__ = ["Batch", "CONTACT_ALIASES", "ContactReader", "DumpError", "DumpIndex", "FastDumpReader", "Frame",
           "FrameInfo", "MDADumpReader", "atom_columns", "batches_of", "check_lines", "contact_forces",
           "contact_heights", "expand_paths", "liggghts_contact_columns", "open_dump", "parse_column_map"]
