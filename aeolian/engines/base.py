"""The one face every DEM engine shows to the rest of aeolian.

Scenes, decks and the wind-coupling loop talk to an engine only through :class:`Engine`, so they are written once for
LAMMPS and LIGGGHTS. An engine instance lives in the process that opened it; because the LAMMPS wheel links MPICH and
Debian's LIGGGHTS links OpenMPI, each engine runs in a process of its own (see :mod:`aeolian.engines.process`).

Per-atom arrays are those of the atoms owned by this process (serial runs: all atoms), in the engine's local order;
``ids`` gives the atom ids in that order.
"""

from __future__ import annotations

from typing import Callable, Iterable, Protocol, runtime_checkable

import numpy as np


class EngineError(RuntimeError):
    """An engine failed: missing library or style, an input error, or a run that died. The message says the fix."""


# callback(engine) -> (nlocal, 3) force array in local order, or callback(engine, out) writing into the engine's own
# (nlocal, 3) array `out`; called every `every` steps, the forces act at every step until the next call.
ForceCallback = Callable[..., "np.ndarray | None"]


@runtime_checkable
class Engine(Protocol):
    name: str  # "lammps" | "liggghts"

    def version(self) -> str: ...
    def command(self, line: str) -> None: ...
    def commands(self, lines: Iterable[str]) -> None: ...
    def file(self, path: str) -> None: ...
    def run(self, nsteps: int) -> None: ...
    def natoms(self) -> int: ...
    def nlocal(self) -> int: ...
    def step(self) -> int: ...
    def dt(self) -> float: ...
    def time(self) -> float: ...  # simulated time, accounting for changes of dt
    def array(self, name: str) -> np.ndarray: ...  # "id", "type", "x", "v", "f", "radius", "mass", "omega"
    def arrays(self, *names: str) -> tuple[np.ndarray, ...]: ...  # several at once (one atom count)
    def set_external_force(self, group: str, callback: ForceCallback, every: int) -> None: ...
    def has_style(self, category: str, style: str) -> bool: ...
    def close(self) -> None: ...
