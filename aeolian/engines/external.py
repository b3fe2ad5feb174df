"""``fix external pf/callback`` as both engines have it: the Python side of one external-force fix.

LAMMPS and LIGGGHTS 3.8 call the same C function type from ``FixExternal::post_force`` at the steps that are
multiples of the fix's ``Ncall`` (x = x(t_n), v = half-kicked v(t_n - dt/2) there), and add the force array it fills
(``fexternal``, rows contiguous) to the group's atoms at every step until the next call. :class:`ExternalForce`
holds the user's callback, turns the C call into a numpy view of that array, and keeps what the engines need
around it: the calls' stamp (a run's setup calls ``post_force`` again at the step the last run ended on), and the
exception of a failing callback (a ctypes callback cannot raise into C: Python prints and drops it).

A callback is ``callback(engine) -> (nlocal, 3) array``, or, if it has a parameter named ``out``,
``callback(engine, out)`` that writes the forces of every local atom into ``out`` (the engine's own array: no
allocation, copy or shape check per call).
"""

from __future__ import annotations

import ctypes
import inspect
from typing import Callable

import numpy as np

from .base import EngineError, ForceCallback

# void (*)(void *caller, bigint ntimestep, int nlocal, tagint *tag, double **x, double **fexternal); pointers as plain
# addresses: ctypes builds no pointer objects per call
CALLBACK = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int64, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p,
                            ctypes.c_void_p)


def writes_into(callback: ForceCallback) -> bool:
    """True if `callback` takes the engine's force array as a parameter named ``out``."""
    try:
        return "out" in inspect.signature(callback).parameters
    except (TypeError, ValueError):  # no signature (a builtin): the plain form
        return False


def reused_view(cache: dict, key: str, data: int, n: int, make: Callable[[], np.ndarray]) -> np.ndarray:
    """The numpy view `cache[key]` if it was made for the same data address and row count, else `make()` (stored):
    the engines keep a per-atom array in place until they reallocate it or the count changes (sorting permutes in
    place)."""
    hit = cache.get(key)
    if hit is not None and hit[0] == data and hit[1] == n:
        return hit[2]
    view = make()
    cache[key] = (data, n, view)
    return view


def rows(rows_address: int | None, n: int, cache: dict, key: str = "fext") -> np.ndarray:
    """(n, 3) view of a ``double **`` (per-atom vectors, fix external's force), given the address of its
    row-pointer array; cached in `cache` per first-row address and n. A new view is checked for contiguous rows
    (LAMMPS' memory->create layout), the numpy view's premise."""
    if not n or not rows_address:
        return np.zeros((0, 3))
    data = ctypes.c_void_p.from_address(rows_address).value

    def make() -> np.ndarray:
        last = ctypes.c_void_p.from_address(rows_address + (n - 1) * ctypes.sizeof(ctypes.c_void_p)).value
        if last - data != (n - 1) * 3 * ctypes.sizeof(ctypes.c_double):
            raise EngineError(f"the rows of {key!r} are not contiguous; cannot build a numpy view")
        return np.frombuffer((ctypes.c_double * (3 * n)).from_address(data), dtype=float).reshape(n, 3)

    return reused_view(cache, key, data, n, make)


class ArrayViews:
    """An engine's ``arrays(*names)``: the views of the last call, reused while the names and the Atom object's
    (nlocal, nmax) stay the same (both engines reallocate every per-atom array only with a new nmax, and sort in
    place). `counts()` gives (nlocal, nmax), or () when they cannot be read (then no reuse); `view(name, n)` makes
    one view. The engine calls :meth:`drop` when a command or a run may have changed the storage."""

    def __init__(self, counts: Callable[[], tuple], view: Callable[[str, int], np.ndarray], nlocal: Callable[[], int]):
        self._counts, self._view, self._nlocal = counts, view, nlocal
        self._hit: tuple | None = None  # ((names, nlocal, nmax), views)

    def __call__(self, names: tuple[str, ...]) -> tuple[np.ndarray, ...]:
        counts = self._counts()
        key = (names, *counts)
        if counts and self._hit is not None and self._hit[0] == key:
            return self._hit[1]
        n = counts[0] if counts else self._nlocal()
        views = tuple([self._view(name, n) for name in names])
        self._hit = (key, views) if counts else None
        return views

    def drop(self) -> None:
        self._hit = None


class ExternalForce:
    """One external-force fix's Python side: `callback` every `every` steps on `engine`'s local atoms.

    ``cfunc`` is the C entry point to register with the engine (kept alive here). ``stop`` is called when the
    callback raises (LAMMPS: end the run now); the exception is kept in ``error`` for the engine to re-raise once
    the run returns, and the force is zero from then on."""

    def __init__(self, engine, callback: ForceCallback, every: int, stop: Callable[[], None] | None = None):
        every = int(every)
        if every < 1:
            raise ValueError(f"every={every} must be >= 1 (steps between callback calls)")
        if not callable(callback):
            raise ValueError(f"callback {callback!r} is not callable; pass a function engine -> (nlocal, 3) array "
                             "(or engine, out -> None, writing into out)")
        self.engine, self.callback, self.every, self._stop = engine, callback, every, stop
        self.in_place = writes_into(callback)
        self.called = False
        self.stamp: tuple[int, int] | None = None
        self.error: BaseException | None = None
        self._views: dict = {}
        self.fexternal: int | None = None  # address of the fix's double **fexternal, where the engine finds it
        self.cfunc = CALLBACK(self._entry)

    @property
    def address(self) -> int:
        return ctypes.cast(self.cfunc, ctypes.c_void_p).value

    def needs_prime(self, step: int, dirty: bool) -> bool:
        """True before the first run after registration at a step that is no multiple of `every` (the engine would
        first call the callback at the next multiple; a full setup, `dirty`, calls it at a multiple itself)."""
        return not (self.called or (dirty and step % self.every == 0))

    def _entry(self, _caller, ntimestep, nlocal, _tag, _x, fext_rows) -> None:
        self.called = True
        fext = rows(fext_rows, nlocal, self._views)
        if self.error is not None:
            fext[:] = 0.0
            return
        # the setup of a run after commands calls post_force again at the step the last run ended on: keep the
        # forces of that call (fext persists) unless atoms came or went since
        stamp = (ntimestep, nlocal)
        if self.stamp == stamp:
            return
        self.stamp = stamp
        try:
            self.fill(fext)
        except BaseException as exc:  # the engine would print and drop it: keep it, zero the force, stop
            fext[:] = 0.0
            self.error = exc
            if self._stop is not None:
                self._stop()

    def fill(self, fext: np.ndarray) -> None:
        """The callback's forces for the local atoms, into `fext` ((nlocal, 3))."""
        if self.in_place:
            self.callback(self.engine, fext)
            return
        out = np.asarray(self.callback(self.engine), dtype=float)
        if out.shape != fext.shape:
            raise EngineError(f"the external-force callback returned shape {out.shape}; it must return "
                              f"{fext.shape} forces for the local atoms in local order")
        fext[:] = out

    def prime(self, fext: np.ndarray, step: int) -> None:
        """Call the callback now, outside a run, into `fext` (a run starting at a step that is no multiple of
        `every` would otherwise have no force until the next one)."""
        self.stamp = (step, fext.shape[0])
        try:
            self.fill(fext)
        except EngineError:
            raise
        except Exception as exc:
            raise _callback_error(exc, f"before step {step}") from exc
        self.called = True

    def raise_error(self, step: int) -> None:
        """Re-raise the exception the callback raised inside the last run (as EngineError), and forget it."""
        exc, self.error = self.error, None
        if exc is None:
            return
        if isinstance(exc, EngineError):
            raise exc
        raise _callback_error(exc, f"run stopped at step {step}") from exc


def _callback_error(exc: BaseException, where: str) -> EngineError:
    return EngineError(f"the external-force callback raised {type(exc).__name__}: {exc} ({where}); fix the callback")
