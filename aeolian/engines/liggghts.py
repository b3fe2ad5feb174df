"""LIGGGHTS 3.8 (Debian ``libliggghts.so.3``) behind the :class:`~aeolian.engines.base.Engine` face, via ctypes.

The C library (``/usr/include/liggghts/library.h``) has no error handling: an input error prints ``ERROR: ...`` and
calls exit() (or MPI_Abort), ending the process. Run LIGGGHTS through
:func:`aeolian.engines.run_in_process`, which reports the engine's ERROR text from the dead child. To keep that
text, C ``stdout`` is made unbuffered here (on MPI_Abort a buffered stdout would be lost). Commands whose style this
build lacks are refused in Python, before LIGGGHTS sees them.

Arrays are views of the local atoms in LIGGGHTS' local order, built from the row pointer of the first row of a
``double**`` (contiguity is checked); valid until the next command or run.

External forces: LIGGGHTS has no force callback in its C API, so a per-atom vector ``fix property/atom`` holds the
force, atom-style variables read it and ``fix addforce`` applies it to the group. :meth:`LiggghtsEngine.run` runs
in chunks of `every` steps (``run N pre no post no``) and calls the callback before each chunk (state x(t_n), v(t_n)).
A ``pre no`` run computes no forces before its first half-kick, which would therefore use the previous chunk's force;
the difference (F_new - F_old) is added to the stored total force so the kick uses the new one (exact velocity
Verlet with the force held over the chunk). Known LIGGGHTS 3.8 facts: the ``run 0`` after defining the
property/atom fix reallocates its storage (values written before are lost, so one is done at definition); there is
no ``fix wall/reflect``; random seeds must be primes > 10000; the property/atom syntax is
``fix ID group property/atom NAME vector no no no 0 0 0`` (one name for all components).
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Iterable

import numpy as np

from ._mpi import claim
from .base import EngineError, ForceCallback

LIBRARY = os.environ.get("AEOLIAN_LIGGGHTS_LIB", "libliggghts.so.3")
_FIX_INSTALL = ("install Debian's LIGGGHTS: `sudo apt-get install --no-install-recommends liggghts libliggghts3 "
                "libliggghts-dev` (environment/apt.txt)")

REQUIRED_STYLES: tuple[tuple[str, str], ...] = (
    ("atom", "granular"),
    ("pair", "gran"),
    ("gran_normal", "hooke"),
    ("gran_tangential", "history"),
    ("fix", "wall/gran"),
    ("fix", "freeze"),
    ("fix", "property/atom"),
    ("fix", "property/global"),
    ("fix", "addforce"),
    ("fix", "nve/sphere"),
    ("fix", "gravity"),
)
OPTIONAL_STYLES: tuple[tuple[str, str], ...] = (
    ("gran_normal", "hertz"),
    ("fix", "wall/reflect"),
)

# headings of `liggghts -h` -> style category
_CATEGORIES = {
    "atom styles": "atom", "integrate styles": "integrate", "minimize styles": "minimize", "pair styles": "pair",
    "bond styles": "bond", "angle styles": "angle", "dihedral styles": "dihedral", "improper styles": "improper",
    "kspace styles": "kspace", "fix styles": "fix", "compute styles": "compute", "region styles": "region",
    "dump styles": "dump", "command styles": "command",
    "normal models for pair gran": "gran_normal", "tangential models for pair gran": "gran_tangential",
    "cohesion models for pair gran": "gran_cohesion", "rolling models for pair gran": "gran_rolling",
    "surface models for pair gran": "gran_surface",
}
# input commands whose style word is checked before LIGGGHTS sees it: command -> (category, index of style word)
_STYLE_WORD = {"fix": ("fix", 3), "compute": ("compute", 3), "region": ("region", 2), "dump": ("dump", 3),
               "atom_style": ("atom", 1), "pair_style": ("pair", 1)}

_VECTORS = {"x", "v", "f", "omega", "torque", "angmom", "mu"}
_INTS = {"id", "type", "mask", "image", "molecule"}

_c_double_p = ctypes.POINTER(ctypes.c_double)


def load_library() -> ctypes.CDLL:
    """Load libliggghts.so.3 (RTLD_GLOBAL: its plugins resolve against it) with typed signatures from library.h."""
    claim("liggghts")
    try:
        lib = ctypes.CDLL(LIBRARY, mode=ctypes.RTLD_GLOBAL)
    except OSError as exc:
        raise EngineError(f"cannot load {LIBRARY} ({exc}); {_FIX_INSTALL}") from exc
    vp, cp, i = ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int
    sig = {
        "lammps_open_no_mpi": ([i, ctypes.POINTER(cp), ctypes.POINTER(vp)], None),
        "lammps_close": ([vp], None),
        "lammps_file": ([vp, cp], None),
        "lammps_command": ([vp, cp], cp),
        "lammps_free": ([vp], None),
        "lammps_extract_global": ([vp, cp], vp),
        "lammps_extract_atom": ([vp, cp], vp),
        "lammps_extract_fix": ([vp, cp, i, i, i, i], vp),
        "lammps_extract_variable": ([vp, cp, cp], vp),
        "lammps_get_natoms": ([vp], i),
        "lammps_gather_atoms": ([vp, cp, i, i, vp], None),
        "lammps_scatter_atoms": ([vp, cp, i, i, vp], None),
    }
    for fname, (argtypes, restype) in sig.items():
        try:
            f = getattr(lib, fname)
        except AttributeError:
            raise EngineError(f"{LIBRARY} lacks {fname}; {_FIX_INSTALL}") from None
        f.argtypes, f.restype = argtypes, restype
    return lib


def _unbuffer_stdout() -> None:
    """Make C stdout unbuffered so LIGGGHTS' ERROR line survives an MPI_Abort when stdout is a pipe or file."""
    libc = ctypes.CDLL(None)
    try:
        stdout = ctypes.c_void_p.in_dll(libc, "stdout")
        libc.setvbuf(stdout, None, 2, 0)  # _IONBF
    except (ValueError, AttributeError):
        pass


# -- styles: parsed from the engine's own help text, run in a subprocess (-h ends the process), cached on disk ---------
def _library_path() -> Path:
    for d in ("/usr/lib/x86_64-linux-gnu", "/usr/lib", "/usr/local/lib"):
        p = Path(d) / LIBRARY
        if p.exists():
            return p.resolve()
    return Path(LIBRARY)


def parse_help(text: str) -> dict[str, list[str]]:
    """Styles per category from the `-h` text of LIGGGHTS."""
    styles: dict[str, list[str]] = {}
    current = None
    for line in text.splitlines():
        m = re.match(r"\*\s*(.+?):?\s*$", line)
        if m:
            current = _CATEGORIES.get(m.group(1).strip().lower().rstrip(":"))
            if current:
                styles[current] = []
            continue
        if current and line.strip():
            styles[current].extend(line.split())
        elif current and styles[current]:  # a blank line ends a filled section (one follows each heading)
            current = None
    return styles


_HELP_SCRIPT = r"""
import ctypes, sys
lib = ctypes.CDLL(sys.argv[1], mode=ctypes.RTLD_GLOBAL)
args = [b"liggghts", b"-h"]
argv = (ctypes.c_char_p * 2)(*args)
ptr = ctypes.c_void_p()
lib.lammps_open_no_mpi.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_char_p), ctypes.POINTER(ctypes.c_void_p)]
lib.lammps_open_no_mpi(2, argv, ctypes.byref(ptr))
"""


def library_styles(refresh: bool = False) -> dict[str, list[str]]:
    """Styles compiled into the LIGGGHTS library (cached per library file in ~/.cache/aeolian)."""
    lib = _library_path()
    try:
        st = lib.stat()
        key = hashlib.sha1(f"{lib}:{st.st_size}:{st.st_mtime_ns}".encode()).hexdigest()[:16]
    except OSError:
        raise EngineError(f"{LIBRARY} not found; {_FIX_INSTALL}") from None
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "aeolian" / f"liggghts-styles-{key}.json"
    if cache.is_file() and not refresh:
        try:
            return json.loads(cache.read_text())
        except ValueError:
            pass
    out = subprocess.run([sys.executable, "-c", _HELP_SCRIPT, str(lib)], capture_output=True, text=True, timeout=60)
    styles = parse_help(out.stdout)
    if not styles.get("pair"):
        raise EngineError(f"could not list the styles of {lib} (its -h output had none; stderr: "
                          f"{out.stderr.strip()[-300:]}); {_FIX_INSTALL}")
    try:
        cache.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=cache.parent, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            json.dump(styles, fh)
        os.replace(tmp, cache)
    except OSError:
        pass  # a read-only home only costs the subprocess next time
    return styles


class LiggghtsEngine:
    """One LIGGGHTS instance (serial; OpenMPI singleton).

    Parameters
    ----------
    log : path of the LIGGGHTS log file (None: no log).
    screen : path for screen output (None: C stdout, made unbuffered; 'none': no screen output).
    check_styles : check the required styles at open and raise EngineError naming what is missing.
    required : the (category, style) pairs to check (default :data:`REQUIRED_STYLES`).
    extra_args : further LIGGGHTS command-line arguments.
    """

    name = "liggghts"

    def __init__(self, log: str | os.PathLike | None = None, screen: str | os.PathLike | None = None,
                 check_styles: bool = True, extra_args: Iterable[str] = (),
                 required: Iterable[tuple[str, str]] | None = None):
        self._styles = library_styles()
        if check_styles:
            missing = self.missing_styles(required)
            if missing:
                raise EngineError("LIGGGHTS lacks the styles " + ", ".join(f"{c} {s}" for c, s in missing)
                                  + "; " + _FIX_INSTALL)
        self._lib = load_library()
        if screen is None:
            _unbuffer_stdout()
        args = ["liggghts", "-log", str(log) if log else "none", "-nocite"]
        if screen is not None:
            args += ["-screen", str(screen)]
        args += list(extra_args)
        self._argv_keep = [a.encode() for a in args]
        argv = (ctypes.c_char_p * len(args))(*self._argv_keep)
        ptr = ctypes.c_void_p()
        self._lib.lammps_open_no_mpi(len(args), argv, ctypes.byref(ptr))
        if not ptr.value:
            raise EngineError(f"LIGGGHTS failed to open with {args}; {_FIX_INSTALL}")
        self._ptr = ptr
        self.log_path = str(log) if log else None
        self._dirty = True
        self._ext: dict[str, dict] = {}
        self.commands(["variable aeolian_step equal step", "variable aeolian_time equal time"])

    # -- information -------------------------------------------------------------------------------------------
    def version(self) -> str:
        """LIGGGHTS version line (from the library's strings) and the Debian library file."""
        return f"LIGGGHTS {_version_string()} ({_library_path()})"

    def has_style(self, category: str, style: str) -> bool:
        """True if this build has `style` in `category` ('pair', 'fix', 'atom', 'gran_normal', 'gran_tangential',
        'compute', 'region', 'dump', 'command', ...)."""
        return style in self._styles.get(category, ())

    def missing_styles(self, styles: Iterable[tuple[str, str]] | None = None) -> list[tuple[str, str]]:
        """The (category, style) pairs of `styles` (default :data:`REQUIRED_STYLES`) this build lacks."""
        return [(c, s) for c, s in (REQUIRED_STYLES if styles is None else styles) if not self.has_style(c, s)]

    def styles(self) -> dict[str, list[str]]:
        return {k: list(v) for k, v in self._styles.items()}

    # -- input ---------------------------------------------------------------------------------------------------
    def _check_line(self, line: str) -> None:
        """Refuse a command whose style LIGGGHTS lacks (LIGGGHTS itself would exit)."""
        words = line.split()
        if not words or words[0] not in _STYLE_WORD:
            return
        category, k = _STYLE_WORD[words[0]]
        wanted = [(category, words[k])] if len(words) > k else []
        for key, cat in (("model", "gran_normal"), ("tangential", "gran_tangential"), ("rolling_friction",
                                                                                        "gran_rolling")):
            if key in words[:-1] and (words[0] == "pair_style" or words[3:4] == ["wall/gran"]):
                wanted.append((cat, words[words.index(key) + 1]))
        for cat, style in wanted:
            if not self.has_style(cat, style):
                alt = " (use fix wall/gran or a region wall)" if style == "wall/reflect" else ""
                raise EngineError(f"LIGGGHTS {_version_string()} has no {cat} style {style!r}{alt}\n  in: {line}\n"
                                  f"  fix: use one it has (`aeolian doctor` lists them)")

    def command(self, line: str) -> None:
        """Execute one LIGGGHTS input line. An error in it ENDS THE PROCESS (LIGGGHTS calls exit)."""
        self._check_line(line)
        self._dirty = True
        self._lib.lammps_command(self._ptr, line.encode())

    def commands(self, lines: Iterable[str]) -> None:
        for line in lines:
            if line.strip() and not line.lstrip().startswith("#"):
                self.command(line)

    def file(self, path: str | os.PathLike) -> None:
        if not os.path.isfile(path):
            raise FileNotFoundError(f"LIGGGHTS input file {path} does not exist; give the path of an existing deck")
        self._dirty = True
        self._lib.lammps_file(self._ptr, str(path).encode())

    # -- globals -------------------------------------------------------------------------------------------------
    def _global(self, name: str, ctype):
        p = self._lib.lammps_extract_global(self._ptr, name.encode())
        if not p:
            raise EngineError(f"LIGGGHTS has no global {name!r}")
        return ctypes.cast(p, ctypes.POINTER(ctype))[0]

    def _equal_variable(self, name: str) -> float:
        p = self._lib.lammps_extract_variable(self._ptr, name.encode(), None)
        if not p:
            raise EngineError(f"LIGGGHTS has no equal-style variable {name!r}")
        value = ctypes.cast(p, _c_double_p)[0]
        self._lib.lammps_free(p)
        return float(value)

    def _atom_variable(self, name: str, group: str) -> np.ndarray:
        """An atom-style variable over the local atoms (0 outside `group`)."""
        p = self._lib.lammps_extract_variable(self._ptr, name.encode(), group.encode())
        if not p:
            raise EngineError(f"LIGGGHTS cannot evaluate atom variable {name!r} on group {group!r}; "
                              f"define the group first")
        n = self.nlocal()
        out = np.ctypeslib.as_array(ctypes.cast(p, _c_double_p), shape=(n,)).copy() if n else np.zeros(0)
        self._lib.lammps_free(p)
        return out

    def natoms(self) -> int:
        return int(self._lib.lammps_get_natoms(self._ptr))

    def nlocal(self) -> int:
        return int(self._global("nlocal", ctypes.c_int))

    def step(self) -> int:
        return int(round(self._equal_variable("aeolian_step")))

    def dt(self) -> float:
        return float(self._global("dt", ctypes.c_double))

    def time(self) -> float:
        """Simulated time (LIGGGHTS' thermo keyword `time`: accounts for changes of dt)."""
        return self._equal_variable("aeolian_time")

    # -- per-atom data -------------------------------------------------------------------------------------------
    def _atom_pointer(self, name: str) -> int:
        p = self._lib.lammps_extract_atom(self._ptr, name.encode())
        if not p:
            raise EngineError(f"LIGGGHTS has no per-atom array {name!r} in this atom style; use one of "
                              f"id, type, x, v, f, radius, mass, omega (atom_style granular)")
        return p

    def array(self, name: str) -> np.ndarray:
        """Per-atom array of the local atoms: 'x', 'v', 'f', 'omega', 'torque' (nlocal, 3); 'id', 'type', 'radius',
        'mass' (nlocal,); 'mass' is per-atom (rmass) where the atom style has it, else a copy of the per-type mass."""
        n = self.nlocal()
        if name == "mass":
            if self._lib.lammps_extract_atom(self._ptr, b"rmass"):
                name = "rmass"
            else:
                per_type = ctypes.cast(self._atom_pointer("mass"), _c_double_p)
                return np.array([per_type[t] for t in self.array("type")])
        p = self._atom_pointer(name)
        if name in _VECTORS:
            return _rows_view(p, n, 3, name)
        if n == 0:
            return np.zeros(0, dtype=np.int32 if name in _INTS else float)
        ctype = ctypes.c_int if name in _INTS else ctypes.c_double
        return np.ctypeslib.as_array(ctypes.cast(p, ctypes.POINTER(ctype)), shape=(n,))

    def gather(self, name: str, count: int) -> np.ndarray:
        """Per-atom doubles `name` of all atoms ordered by atom id (ids must be 1..N), shape (N, count)."""
        n = self.natoms()
        out = np.zeros((n, count))
        self._lib.lammps_gather_atoms(self._ptr, name.encode(), 1, count, out.ctypes.data_as(ctypes.c_void_p))
        return out

    def scatter(self, name: str, values: np.ndarray) -> None:
        """Set per-atom doubles `name` of all atoms from `values` ordered by atom id (needs atom_modify map)."""
        values = np.ascontiguousarray(values, dtype=float)
        count = 1 if values.ndim == 1 else values.shape[1]
        if values.shape[0] != self.natoms():
            raise ValueError(f"scatter({name!r}): {values.shape[0]} rows given for {self.natoms()} atoms")
        self._lib.lammps_scatter_atoms(self._ptr, name.encode(), 1, count, values.ctypes.data_as(ctypes.c_void_p))

    # -- external forces -----------------------------------------------------------------------------------------
    def set_external_force(self, group: str, callback: ForceCallback, every: int = 1) -> None:
        """Add ``callback(engine) -> (nlocal, 3)`` forces to the atoms of `group`.

        The callback is called between runs, at the steps n that are multiples of `every` (and at the start of the
        first run after this call), with the state x(t_n), v(t_n); its force acts over [t_n, t_n + every dt] (the
        half-kick correction makes the switch exact at t_n). Calling again for the same group replaces it. The
        property/atom fix is created with a `run 0`, so call this once the system is fully defined."""
        every = int(every)
        if every < 1:
            raise ValueError(f"every={every} must be >= 1 (steps between callback calls)")
        if not callable(callback):
            raise ValueError(f"callback {callback!r} is not callable; pass a function engine -> (nlocal, 3) array")
        tag = re.sub(r"\W", "_", group)
        fid, store = f"aeolian_ext_{tag}", f"aeolian_F_{tag}"
        if fid not in self._ext:
            self.commands([
                f"fix {store} all property/atom {store} vector no no no 0. 0. 0.",
                f"variable {store}_x atom f_{store}[1]",
                f"variable {store}_y atom f_{store}[2]",
                f"variable {store}_z atom f_{store}[3]",
                "variable aeolian_one atom 1",
                f"fix {fid} {group} addforce v_{store}_x v_{store}_y v_{store}_z",
                "run 0 post no",  # allocates the property/atom storage for good (values written before are lost)
            ])
        self._ext[fid] = {"callback": callback, "every": every, "store": store, "group": group, "called": False}

    def _store_view(self, store: str) -> np.ndarray:
        p = self._lib.lammps_extract_fix(self._ptr, store.encode(), 1, 2, 0, 0)
        if not p:
            raise EngineError(f"LIGGGHTS fix {store} has no per-atom array")
        return _rows_view(p, self.nlocal(), 3, f"fix {store}")

    def _apply(self, entry: dict) -> None:
        """Call the callback; store its forces (masked to the group) and correct the stored total force."""
        n = self.nlocal()
        try:
            out = np.asarray(entry["callback"](self), dtype=float)
        except EngineError:
            raise
        except Exception as exc:
            raise EngineError(f"the external-force callback raised {type(exc).__name__}: {exc} "
                              f"(at step {self.step()}); fix the callback") from exc
        if out.shape != (n, 3):
            raise EngineError(f"the external-force callback returned shape {out.shape}; it must return "
                              f"({n}, 3) forces for the local atoms in local order")
        new = out * self._in_group(entry)[:, None]
        stored = self._store_view(entry["store"])
        if not self._dirty:  # a `pre no` run kicks first with the stored f: give it the new external force
            self.array("f")[:] += new - stored
        stored[:] = new
        entry["called"] = True

    def _in_group(self, entry: dict) -> np.ndarray:
        """1.0 for the local atoms in the entry's group, else 0.0, from the per-atom group bitmask ('mask').

        The group's bit is found once, from one evaluation of an atom variable on the group (the C library has no
        group lookup); evaluating it on every call cost an allocation and a parse of the variable each time."""
        if "bit" not in entry:
            inside = self._atom_variable("aeolian_one", entry["group"])
            mask = self.array("mask")
            bits = [b for b in range(32) if np.array_equal((mask >> b) & 1, inside.astype(mask.dtype))]
            # ambiguous (e.g. an empty group, or one that is all atoms): None, the variable is evaluated every call
            entry["bit"] = np.int32(1 << bits[0]) if len(bits) == 1 else None
            return inside
        if entry["bit"] is None:
            return self._atom_variable("aeolian_one", entry["group"])
        return ((self.array("mask") & entry["bit"]) != 0).astype(float)

    def run(self, nsteps: int) -> None:
        """Advance `nsteps` steps, in chunks at the external-force call steps (full setup only after commands)."""
        nsteps = int(nsteps)
        if nsteps < 0:
            raise ValueError(f"nsteps={nsteps} must be >= 0")
        left, first = nsteps, True
        while first or left > 0:
            first = False
            step = self.step()
            chunk = left
            for entry in self._ext.values():
                if not entry["called"] or step % entry["every"] == 0:
                    self._apply(entry)
                chunk = min(chunk, entry["every"] - step % entry["every"])
            pre = "yes" if self._dirty else "no"
            self._lib.lammps_command(self._ptr, f"run {chunk} pre {pre} post no".encode())
            self._dirty = False
            left -= chunk

    def close(self) -> None:
        """Destroy the LIGGGHTS instance (idempotent). MPI stays initialised for the life of the process."""
        ptr = getattr(self, "_ptr", None)
        if ptr is not None:
            self._lib.lammps_close(ptr)
            self._ptr = None

    def __enter__(self) -> "LiggghtsEngine":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _rows_view(p: int, n: int, ncol: int, what: str) -> np.ndarray:
    """(n, ncol) view of a LAMMPS-style double** from its first row pointer, after checking the rows are contiguous."""
    if n == 0:
        return np.zeros((0, ncol))
    rows = ctypes.cast(p, ctypes.POINTER(_c_double_p))
    first = ctypes.cast(rows[0], ctypes.c_void_p).value
    last = ctypes.cast(rows[n - 1], ctypes.c_void_p).value
    if last - first != (n - 1) * ncol * ctypes.sizeof(ctypes.c_double):
        raise EngineError(f"LIGGGHTS {what} rows are not contiguous; cannot build a numpy view")
    return np.ctypeslib.as_array(rows[0], shape=(n, ncol))


_VERSION: str | None = None


def _version_string() -> str:
    """'Version LIGGGHTS-PUBLIC 3.8.0, compiled ...' read from the library's constant strings (cached)."""
    global _VERSION
    if _VERSION is None:
        _VERSION = "?"
        try:
            data = _library_path().read_bytes()
            m = re.search(rb"LIGGGHTS-PUBLIC \d+\.\d+\.\d+", data)
            if m:
                _VERSION = m.group(0).decode()
        except OSError:
            pass
    return _VERSION
