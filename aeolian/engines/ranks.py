"""Run a function on LAMMPS over N MPI ranks: :func:`run_in_ranks`, the MPI sibling of
:func:`aeolian.engines.run_in_process`.

The parent starts ``mpiexec -n N python -m aeolian.engines.ranks JOB`` (the mpich wheel's Hydra ``mpiexec``, found
through the wheel's file list, never a system one: Debian's ``mpiexec`` is OpenMPI's). Every rank preloads the
wheel's ``libmpi.so.12`` (:mod:`aeolian.engines._mpi`), imports mpi4py, opens LAMMPS on ``MPI.COMM_WORLD``
(:class:`~aeolian.engines.lammps.LammpsEngine` ``comm=``) and calls ``target(engine, *args, comm=comm, **kwargs)``:
the target makes the same engine calls on every rank and does its own reductions. Rank 0's result, or the first
failing rank's exception, comes back through a pickle file in a private temporary folder.

An exception that every rank raises together (a :class:`~aeolian.coupling.BlowUp` the coupler found collectively)
ends the ranks normally; any other exception on one rank aborts them all (``MPI_Abort``), since the others would
wait for it in their next collective. The ranks' screen output goes to ``<log>.screen``, LAMMPS' log (rank 0) to
`log`. ``AEOLIAN_MPIEXEC`` replaces the launcher (e.g. ``srun --mpi=pmi2``; ``-n N`` is appended unless the
text has ``{n}``). Under a SLURM allocation the wheel's Hydra launches its ranks through SLURM itself.
"""

from __future__ import annotations

import importlib.metadata
import os
import pickle
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

from .base import EngineError
from .process import RemoteTraceback, _hint, engine_errors

_OUTCOME = "outcome.{rank}.pkl"
# exceptions that the ranks raise together (their message is the same on all): the ranks end without MPI_Abort
COLLECTIVE = ("BlowUp",)


def mpiexec_path() -> Path:
    """The mpich wheel's ``mpiexec`` (Hydra). EngineError if the wheel has none."""
    try:
        dist = importlib.metadata.distribution("mpich")
    except importlib.metadata.PackageNotFoundError:
        raise EngineError("the `mpich` wheel is not installed, so LAMMPS cannot run on MPI ranks; install the pinned "
                          "wheels: `.venv/bin/pip install -r environment/requirements.txt`") from None
    hits = [f for f in (dist.files or []) if str(f).endswith("bin/mpiexec")]
    path = Path(dist.locate_file(hits[0])).resolve() if hits else None
    if path is None or not path.is_file():
        raise EngineError(f"the `mpich` wheel {dist.version} has no bin/mpiexec; reinstall it "
                          "(`.venv/bin/pip install --force-reinstall -r environment/requirements.txt`)")
    return path


def launcher(n: int) -> list[str]:
    """The command that starts `n` ranks (before the program): AEOLIAN_MPIEXEC, else the wheel's mpiexec -n n."""
    custom = os.environ.get("AEOLIAN_MPIEXEC", "").strip()
    if custom:
        return shlex.split(custom.format(n=n)) if "{n}" in custom else [*shlex.split(custom), "-n", str(n)]
    return [str(mpiexec_path()), "-n", str(n)]


def run_in_ranks(ranks: int, target: Callable[..., Any], *args: Any, timeout: float | None = None,
                 log: str | os.PathLike | None = None, engine_options: dict | None = None, **kwargs: Any) -> Any:
    """Run ``target(engine, *args, comm=COMM_WORLD, **kwargs)`` on `ranks` MPI ranks of LAMMPS; rank 0's result.

    Arguments as :func:`aeolian.engines.run_in_process` (target module-level, arguments and result picklable);
    `ranks` >= 2. The exception of the first failing rank is re-raised here with its traceback chained; a launch
    that dies (LAMMPS' own MPI_Abort, a crash) or times out raises EngineError with the engine's ERROR lines."""
    if int(ranks) < 2:
        raise ValueError(f"ranks={ranks}: run_in_ranks is for 2 or more ranks (one rank: run_in_process)")
    if timeout is not None and timeout <= 0:
        raise ValueError(f"timeout={timeout} must be > 0 seconds (or None)")
    name = getattr(target, "__name__", repr(target))
    with tempfile.TemporaryDirectory(prefix="aeolian-ranks-") as tmp:
        log = str(log) if log is not None else os.path.join(tmp, "engine.log")
        screen = log + ".screen"
        for p in (log, screen):
            if os.path.exists(p):
                os.remove(p)
        job = Path(tmp) / "job.pkl"
        try:
            job.write_bytes(pickle.dumps({"target": target, "args": args, "kwargs": kwargs,
                                          "opts": {"log": log, **(engine_options or {})}, "dir": tmp}))
        except (pickle.PicklingError, AttributeError, TypeError) as exc:
            raise ValueError(f"cannot send {name!r} and its arguments to the ranks ({exc}); use a module-level "
                             f"function and picklable arguments") from exc
        env = dict(os.environ)
        # the ranks import the same aeolian as this process (a work tree may shadow an installed copy)
        root = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
        env.setdefault("OMP_NUM_THREADS", "1")
        cmd = [*launcher(int(ranks)), sys.executable, "-m", "aeolian.engines.ranks", str(job)]
        with open(screen, "ab") as out:
            proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True,
                                    preexec_fn=_die_with_parent)  # a killed caller takes the launcher along
            try:
                rc = proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                _kill(proc)
                raise EngineError(f"lammps on {ranks} ranks timed out after {timeout} s (killed) while running {name}:"
                                  f"\n{engine_errors(log, screen)}\n  fix: raise `timeout` or shorten the run")
            except BaseException:
                _kill(proc)
                raise
        outcomes = sorted(Path(tmp).glob("outcome.*.pkl"), key=lambda p: int(p.name.split(".")[1]))
        ok = Path(tmp) / _OUTCOME.format(rank=0)
        failed = [p for p in outcomes if pickle.loads(p.read_bytes())[0] != "ok"]
        if failed:
            _, exc, tb = pickle.loads(failed[0].read_bytes())
            raise exc from RemoteTraceback(tb)
        if rc == 0 and ok.exists():
            return pickle.loads(ok.read_bytes())[1]
        text = engine_errors(log, screen)
        raise EngineError(f"lammps on {ranks} ranks died (exit code {rc}) while running {name}:\n{text}\n"
                          f"  fix: {_hint(text)}\n  command: {shlex.join(cmd)}\n  log: {log}")


def _kill(proc: subprocess.Popen) -> None:
    """End the launcher and its ranks (their own process group, started by this process)."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(5)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()


def _die_with_parent() -> None:
    """Linux: SIGKILL this process when its parent dies: the launcher when the caller dies, a rank when its Hydra
    proxy does (a killed workflow job must not leave ranks writing a run directory whose lock died with it)."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _rank_main(job_path: str) -> int:
    """One rank: open LAMMPS on COMM_WORLD, run the target, write the outcome (rank 0's result; any exception)."""
    import traceback

    from ._mpi import import_lammps, preload_mpich

    _die_with_parent()
    preload_mpich()
    from mpi4py import MPI  # after the preload: mpi4py finds the wheel's libmpi already loaded

    comm = MPI.COMM_WORLD
    rank = comm.Get_rank()
    job = pickle.loads(Path(job_path).read_bytes())
    outcome = Path(job["dir"]) / _OUTCOME.format(rank=rank)
    import_lammps()
    engine = None
    try:
        from .lammps import LammpsEngine

        engine = LammpsEngine(comm=comm, **job["opts"])
        result = job["target"](engine, *job["args"], comm=comm, **job["kwargs"])
    except BaseException as exc:
        tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        try:
            blob = pickle.dumps(("exc", exc, tb))
        except Exception:
            blob = pickle.dumps(("exc", EngineError(f"{type(exc).__name__}: {exc}"), tb))
        outcome.write_bytes(blob)
        sys.stderr.write(f"aeolian rank {rank}: {type(exc).__name__}: {exc}\n")
        sys.stderr.flush()
        if type(exc).__name__ not in COLLECTIVE:
            time.sleep(0.5)  # let the file reach the disk before the launcher kills the others
            comm.Abort(1)
        return 1
    finally:
        if engine is not None:
            try:
                engine.close()
            except Exception:
                pass
    if rank == 0:
        outcome.write_bytes(pickle.dumps(("ok", result)))
    return 0


if __name__ == "__main__":
    sys.exit(_rank_main(sys.argv[1]))
