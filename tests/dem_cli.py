"""`aeolian dem` as a child process, for the tests that stop, kill or lock a run from outside: start it, and wait
until its run record says it got to a simulated time."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from aeolian.dem.record import RunRecord

ROOT = Path(__file__).resolve().parents[1]


def dem(*args: str, **popen) -> subprocess.Popen:
    """`python -m aeolian.cli dem ARGS` with this checkout first on the path; text pipes for its output."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return subprocess.Popen([sys.executable, "-m", "aeolian.cli", "dem", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, **popen)


def wait_for(out: Path, t: float, p: subprocess.Popen, limit: float = 400.0, poll: float = 0.2) -> None:
    """Return once the run writing `out` reports simulated time >= `t` (its progress.json); fail if the process
    ends or `limit` seconds pass first."""
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline and p.poll() is None:
        if RunRecord(out).read_progress().get("t", 0.0) >= t:
            return
        time.sleep(poll)
    raise AssertionError(f"the run ended or stalled before t = {t}: exit {p.poll()}")
