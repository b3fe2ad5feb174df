"""LAMMPS behind the :class:`~aeolian.engines.base.Engine` face, on the PyPI ``lammps`` wheel.

Units are whatever the input says (the project uses ``units lj`` with d = 1, rho_p = 1, g~ = 1, so lengths in d,
times in sqrt(d/g~), forces in rho_p g~ d^3). Arrays are views of the atoms owned by this process in LAMMPS' local
order (``array("id")`` gives their ids); a view is valid until the next command or run (LAMMPS may reallocate or
sort its per-atom storage then), so take a fresh one after each.

External forces (drag): ``fix <id> <group> external pf/callback <every> 1`` with a Python callback
(:mod:`aeolian.engines.external`, registered through the C library with a ctypes function of its own). LAMMPS calls
it from ``post_force`` of the steps that are multiples of ``every`` (x = x(t_n), v = half-kicked v(t_n - dt/2)
there); the force it writes into the fix is added at every step until the next call. Two LAMMPS behaviours are
handled here: a run with ``pre no`` right after a fix was defined never calls the callback (the fix is not in the
integrator's lists until the next setup), so any command marks the engine for a full setup on the next run; and an
exception raised in a ctypes callback is printed and ignored by Python, so it is stored, the run is stopped
(``force_timeout``) and the exception is re-raised from :meth:`LammpsEngine.run`.
"""

from __future__ import annotations

import ctypes
import os
import re
from typing import Iterable

import numpy as np

from ._mpi import import_lammps
from .base import EngineError, ForceCallback
from .external import ArrayViews, ExternalForce, reused_view

# styles the project's scenes need (category, style); checked at open
REQUIRED_STYLES: tuple[tuple[str, str], ...] = (
    ("atom", "sphere"),
    ("pair", "gran/hooke/history"),
    ("pair", "granular"),
    ("fix", "wall/gran"),
    ("fix", "freeze"),
    ("fix", "external"),
    ("fix", "nve/sphere"),
    ("fix", "gravity"),
)
OPTIONAL_STYLES: tuple[tuple[str, str], ...] = (
    ("pair", "gran/hertz/history"),
    ("fix", "wall/reflect"),
    ("pair", "gran/hooke/history/omp"),
)
_FIX_BUILD = ("install the pinned LAMMPS wheel with the GRANULAR and OPENMP packages: "
              "`.venv/bin/pip install -r environment/requirements.txt` (lammps[mpi]==2025.7.22.4.0)")

_VECTORS = {"x", "v", "f", "omega", "torque", "angmom", "mu"}  # (nlocal, 3) per-atom arrays


def _message(exc: Exception) -> str:
    """LAMMPS' error text without the echoed input line (the engine adds its own)."""
    return str(exc).split("\nLast input line")[0].strip()


def _last_line(exc: Exception) -> str:
    """The input line LAMMPS names in its error text ('' if none)."""
    parts = str(exc).split("Last input line:")
    return parts[1].strip() if len(parts) > 1 else ""


def _hint(message: str, line: str) -> str:
    """The fix to suggest for a LAMMPS error message raised by input `line`."""
    if re.search(r"Unrecognized .* style|Unknown .* style|style .* is part of .* package", message, re.I):
        return "check the style name (`aeolian doctor` lists the styles); if it is right, this LAMMPS build lacks it: " + _FIX_BUILD
    if "Unknown command" in message:
        return "check the command's spelling against https://docs.lammps.org/Commands_all.html"
    words = line.split()
    page = words[0] if words else "Commands_all"
    if page in ("fix", "compute", "dump") and len(words) > 3:
        page = f"{page}_{words[3].replace('/', '_')}"
    return f"correct the input line (LAMMPS manual: https://docs.lammps.org/{page}.html)"


class LammpsEngine:
    """One LAMMPS instance: serial (MPI_COMM_WORLD of this process, one rank), or on the ranks of `comm`.

    Parameters
    ----------
    log : path of the LAMMPS log file (None: no log).
    screen : path for screen output (None: none).
    omp_threads : if > 0, run the OPENMP variants of the styles (``-sf omp -pk omp N``).
    check_styles : check the required styles at open and raise EngineError naming what is missing.
    required : the (category, style) pairs to check (default :data:`REQUIRED_STYLES`).
    extra_args : further LAMMPS command-line arguments.
    comm : an mpi4py communicator (the ranks of an ``mpiexec`` start, aeolian.engines.ranks): LAMMPS decomposes the
        box over them; every rank makes the same calls, and the arrays are each rank's own atoms. None: serial.
    """

    name = "lammps"

    def __init__(self, log: str | os.PathLike | None = None, screen: str | os.PathLike | None = None,
                 omp_threads: int = 0, check_styles: bool = True, extra_args: Iterable[str] = (),
                 required: Iterable[tuple[str, str]] | None = None, comm=None):
        if int(omp_threads) < 0:
            raise ValueError(f"omp_threads={omp_threads} must be >= 0 (0 = no OpenMP)")
        lammps = import_lammps()
        args = ["-screen", str(screen) if screen else "none", "-log", str(log) if log else "none", "-nocite"]
        if omp_threads:
            os.environ["OMP_NUM_THREADS"] = str(int(omp_threads))
            args += ["-sf", "omp", "-pk", "omp", str(int(omp_threads))]
        args += list(extra_args)
        try:
            self._lmp = lammps.lammps(cmdargs=args) if comm is None else lammps.lammps(comm=comm, cmdargs=args)
        except Exception as exc:  # the wheel raises a bare Exception with LAMMPS' message
            raise EngineError(f"LAMMPS failed to open with {args}: {exc}; {_FIX_BUILD}") from exc
        self.log_path = str(log) if log else None
        self.comm = comm
        self._dirty = True            # next run needs a full setup (pre yes)
        self._ext: dict[str, ExternalForce] = {}  # fix id -> its callback
        self._known_arrays: set[str] = set()  # per-atom names that this atom style has
        self._views: dict[str, tuple[int, int, np.ndarray]] = {}  # name -> (data address, nlocal, numpy view)
        self._counts: tuple | None = None  # c_int views of atom->nlocal, atom->nmax
        self._arrays = ArrayViews(self._atom_counts, self._view, self.nlocal)
        # private prototypes of library calls (the lammps module re-types its shared ones on every call, and wraps
        # the external-force callback in one that builds three numpy arrays per call)
        self._c_set_callback = self._lmp.lib["lammps_set_fix_external_callback"]
        self._c_set_callback.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p, ctypes.c_void_p]
        self._c_set_callback.restype = None
        self._c_atom = self._lmp.lib["lammps_extract_atom"]
        self._c_atom.argtypes, self._c_atom.restype = [ctypes.c_void_p, ctypes.c_char_p], ctypes.c_void_p
        self._c_global = self._lmp.lib["lammps_extract_global"]
        self._c_global.argtypes, self._c_global.restype = [ctypes.c_void_p, ctypes.c_char_p], ctypes.c_void_p
        if check_styles:
            missing = self.missing_styles(required)
            if missing:
                self.close()
                raise EngineError("LAMMPS lacks the styles " + ", ".join(f"{c} {s}" for c, s in missing)
                                  + "; " + _FIX_BUILD)

    # -- information -------------------------------------------------------------------------------------------
    def version(self) -> str:
        """LAMMPS version date (YYYYMMDD) and the wheel version."""
        import importlib.metadata
        try:
            wheel = importlib.metadata.version("lammps")
        except importlib.metadata.PackageNotFoundError:
            wheel = "?"
        return f"LAMMPS {self._lmp.version()} (PyPI lammps {wheel})"

    def has_style(self, category: str, style: str) -> bool:
        """True if this build has `style` in `category` ('pair', 'fix', 'atom', 'compute', 'region', ...)."""
        return bool(self._lmp.has_style(category, style))

    def missing_styles(self, styles: Iterable[tuple[str, str]] | None = None) -> list[tuple[str, str]]:
        """The (category, style) pairs of `styles` (default :data:`REQUIRED_STYLES`) this build lacks."""
        return [(c, s) for c, s in (REQUIRED_STYLES if styles is None else styles) if not self.has_style(c, s)]

    def packages(self) -> list[str]:
        return list(self._lmp.installed_packages)

    # -- input ---------------------------------------------------------------------------------------------------
    def command(self, line: str) -> None:
        """Execute one LAMMPS input line; EngineError with LAMMPS' message and the fix on failure."""
        self._dirty = True
        self._counts = None
        self._arrays.drop()
        try:
            self._lmp.command(line)
        except Exception as exc:
            msg = _message(exc)
            raise EngineError(f"LAMMPS error: {msg}\n  in: {line}\n  fix: {_hint(msg, line)}") from None

    def commands(self, lines: Iterable[str]) -> None:
        for line in lines:
            if line.strip() and not line.lstrip().startswith("#"):
                self.command(line)

    def file(self, path: str | os.PathLike) -> None:
        """Execute a LAMMPS input file."""
        if not os.path.isfile(path):
            raise FileNotFoundError(f"LAMMPS input file {path} does not exist; give the path of an existing deck")
        self._dirty = True
        self._counts = None
        self._arrays.drop()
        try:
            self._lmp.file(str(path))
        except Exception as exc:
            msg, line = _message(exc), _last_line(exc)
            raise EngineError(f"LAMMPS error in {path}: {msg}\n  in: {line}\n  fix: {_hint(msg, line)}") from None

    # -- time stepping -------------------------------------------------------------------------------------------
    def run(self, nsteps: int) -> None:
        """Advance `nsteps` time steps (full setup only when a command changed the system since the last run)."""
        nsteps = int(nsteps)
        if nsteps < 0:
            raise ValueError(f"nsteps={nsteps} must be >= 0")
        self._prime_callbacks()
        self._arrays.drop()
        pre = "yes" if self._dirty else "no"
        try:
            self._lmp.command(f"run {nsteps} pre {pre} post no")
        except Exception as exc:
            msg = _message(exc)
            raise EngineError(f"LAMMPS error during `run {nsteps}`: {msg}\n  fix: {_hint(msg, 'run')}") from None
        finally:
            self._dirty = False
        for entry in self._ext.values():
            if entry.error is not None:
                self._lmp.command("timer timeout off")  # undo force_timeout; the cut run needs a fresh setup
                self._dirty = True
                entry.raise_error(self.step())

    def natoms(self) -> int:
        return int(self._lmp.get_natoms())

    def nlocal(self) -> int:
        p = self._c_global(self._lmp.lmp, b"nlocal")
        return ctypes.c_int.from_address(p).value if p else 0

    def step(self) -> int:
        return int(self._lmp.extract_global("ntimestep"))

    def dt(self) -> float:
        return float(self._lmp.extract_global("dt"))

    def time(self) -> float:
        """Simulated time: LAMMPS accumulates dt changes in atime since step atimestep."""
        atime, atimestep = self._lmp.extract_global("atime"), self._lmp.extract_global("atimestep")
        return float(atime) + (self.step() - int(atimestep)) * self.dt()

    # -- per-atom data -------------------------------------------------------------------------------------------
    def array(self, name: str) -> np.ndarray:
        """Per-atom array of the local atoms: 'x', 'v', 'f', 'omega', 'torque' (nlocal, 3); 'id', 'type', 'radius',
        'mass' (nlocal,); any other LAMMPS per-atom name. 'mass' is per-atom (rmass) for atom_style sphere, else a
        copy of the per-type mass."""
        return self._view(name, self.nlocal())

    def arrays(self, *names: str) -> tuple[np.ndarray, ...]:
        """Several per-atom arrays at once, as :meth:`array`; within a run, the same views while atom->nlocal and
        atom->nmax stay the same (the coupling callback's fetch: two integer reads instead of a library call per
        array). LAMMPS (re)allocates every per-atom array in AtomVec::grow, which always sets a new nmax; sorting
        permutes in place (growing first if no row is spare). Commands and runs drop the cached views."""
        return self._arrays(names)

    def _atom_counts(self) -> tuple[int, int] | tuple[()]:
        """(nlocal, nmax) through c_int views of the Atom object's members, () before there is one (valid as long as
        the Atom object: a command such as `clear` replaces it, so commands drop the views)."""
        if self._counts is None:
            p = [self._c_global(self._lmp.lmp, k) for k in (b"nlocal", b"nmax")]
            if not all(p):
                return ()
            self._counts = tuple(ctypes.c_int.from_address(a) for a in p)
        return self._counts[0].value, self._counts[1].value

    def _view(self, name: str, n: int) -> np.ndarray:
        if name == "mass":
            if self._lmp.extract_atom("rmass") is not None:
                name = "rmass"
            else:
                per_type = self._lmp.numpy.extract_atom("mass", nelem=self._lmp.extract_global("ntypes") + 1, dim=1)
                return np.asarray(per_type)[self.array("type")].copy()
        if name not in self._known_arrays:  # checked once per name: the callback asks for the same ones every call
            if self._lmp.extract_atom(name) is None:
                raise EngineError(f"LAMMPS has no per-atom array {name!r} in this atom style; "
                                  f"use one of id, type, x, v, f, radius, mass, omega (atom_style sphere)")
            self._known_arrays.add(name)
        if n == 0:
            return np.zeros((0, 3) if name in _VECTORS else (0,))
        p = self._c_atom(self._lmp.lmp, name.encode())
        vector = name in _VECTORS
        data = ctypes.c_void_p.from_address(p).value if vector else p  # rows of a 2-D array are contiguous
        return reused_view(self._views, name, data, n, lambda: self._lmp.numpy.extract_atom(
            name, nelem=n, **({"dim": 3} if vector else {})))

    # -- external forces -----------------------------------------------------------------------------------------
    def set_external_force(self, group: str, callback: ForceCallback, every: int = 1) -> None:
        """Add the forces of `callback` to the atoms of `group`: ``callback(engine) -> (nlocal, 3)``, or
        ``callback(engine, out)`` writing into fix external's own array (see :mod:`aeolian.engines.external`).

        The callback is called once at each step that is a multiple of `every` (and at the start of the first run
        after this call); its forces act at every step until the next call. Calling again for the same group
        replaces the callback. Timing: the call at step n runs inside step n's force computation, so its force
        enters both half-kicks around t_n (f_n ... f_{n+every-1})."""
        entry = ExternalForce(self, callback, every, stop=self._lmp.force_timeout)
        fid = "aeolian_ext_" + re.sub(r"\W", "_", group)
        if fid in self._ext:
            self.command(f"unfix {fid}")
        self.command(f"fix {fid} {group} external pf/callback {entry.every} 1")
        self._ext[fid] = entry
        # the caller pointer is unused but must not be NULL (fix external's init takes NULL for "no callback set")
        self._c_set_callback(self._lmp.lmp, fid.encode(), entry.address, entry.address)

    def _prime_callbacks(self) -> None:
        """First run after set_external_force at a step not a multiple of `every`: call the callback now so the
        forces act from the first step (LAMMPS itself would wait for the next multiple)."""
        step = self.step()
        for fid, entry in self._ext.items():
            if entry.needs_prime(step, self._dirty):
                entry.prime(np.asarray(self._lmp.numpy.fix_external_get_force(fid)), step)  # view of fexternal

    def close(self) -> None:
        """Destroy the LAMMPS instance (idempotent)."""
        lmp = getattr(self, "_lmp", None)
        if lmp is not None:
            lmp.close()
            self._lmp = None

    def __enter__(self) -> "LammpsEngine":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
