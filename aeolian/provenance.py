"""The code a result was made with: aeolian's version and, in a git checkout, its commit.

    >>> from aeolian.provenance import software
    >>> sorted(software())
    ['aeolian', 'commit', 'lammps', 'modified', 'numpy', 'python']

A run directory keeps one such record per start (:meth:`aeolian.dem.record.RunRecord.log_start`), so a run that
was resumed by other code says so.
"""

from __future__ import annotations

import importlib.metadata
import platform
import subprocess
from functools import lru_cache
from pathlib import Path

from aeolian import __version__

PACKAGE = Path(__file__).resolve().parent


def _git(*args: str) -> str | None:
    try:
        return subprocess.run(["git", "-C", str(PACKAGE), *args], capture_output=True, text=True, check=True,
                              timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None


def _version(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


@lru_cache(maxsize=1)
def software() -> dict:
    """aeolian's version; the commit of the checkout it is imported from (None outside git) and whether tracked
    files differ from it (``modified``: None outside git); the versions of Python, numpy and the LAMMPS wheel.
    Cached: the code of a running process does not change."""
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    return {"aeolian": __version__, "commit": commit, "modified": bool(status) if status is not None else None,
            "python": platform.python_version(), "numpy": _version("numpy"), "lammps": _version("lammps")}
