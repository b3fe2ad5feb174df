"""Run every benchmark (benchmarks/bench_*.py) one after the other, then render BENCHMARKS.md from the result files
(benchmarks/render.py): ``make benchmarks``. ``--render``: render only.

Each script runs in its own process under ``nice -n 10`` (the machine is shared), its output goes to the console
and to ``benchmarks/results/logs/<name>.log``; a header names the machine (CPU model, cores), the commit and the
date, and a closing table gives each script's status and wall time.

``--quick``: a subset for a smoke check of the suite: the scripts in SLOW are skipped, scripts that take
``--quick`` get it, and those in QUICK_ARGS get smaller sizes.

    .venv/bin/python benchmarks/run_all.py [--quick] [--only NAME ...] [--skip NAME ...] [--list] [--render]
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import record
import render

HERE = Path(__file__).resolve().parent
SLOW = {"bench_accuracy", "bench_presets"}  # tens of DEM runs: skipped by --quick
QUICK_ARGS = {"bench_engines": ["--grains", "500", "--steps", "500"],
              "bench_analysis": ["--atoms", "1000", "--frames", "20", "--insitu", "1000"],
              "bench_dem": ["--grains", "1000", "--repeat", "1"]}  # default --time: it keys its warm-up run by size only


def scripts() -> list[Path]:
    return sorted(p for p in HERE.glob("bench_*.py") if p.is_file())


def arguments(path: Path, quick: bool) -> list[str] | None:
    """Command-line arguments of one script, or None to skip it."""
    name = path.stem
    if not quick:
        return []
    if name in SLOW:
        return None
    if name in QUICK_ARGS:
        return list(QUICK_ARGS[name])
    return ["--quick"] if '"--quick"' in path.read_text() else []


def run_one(path: Path, args: list[str], logdir: Path) -> tuple[int, float]:
    cmd = ["nice", "-n", "10", sys.executable, str(path), *args]
    print(f"\n===== {path.name} {' '.join(args)}\n$ {' '.join(cmd[3:])}", flush=True)
    logdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    with open(logdir / f"{path.stem}.log", "w") as log:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=HERE.parent,
                                env=env)
        for line in proc.stdout:
            sys.stdout.write(line)
            log.write(line)
        rc = proc.wait()
    return rc, time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help=f"skip {sorted(SLOW)}, smaller sizes elsewhere")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run only these (e.g. bench_wind)")
    ap.add_argument("--skip", nargs="+", metavar="NAME", default=[], help="leave these out")
    ap.add_argument("--list", action="store_true", help="list the scripts and exit")
    ap.add_argument("--logs", default=str(HERE / "results" / "logs"))
    ap.add_argument("--render", action="store_true", help="only render BENCHMARKS.md from the result files")
    a = ap.parse_args()
    if a.render:
        return render.main([])
    found = scripts()
    names = {p.stem for p in found}
    for n in (a.only or []) + a.skip:
        if n.removesuffix(".py") not in names:
            ap.error(f"no benchmark {n!r}; there are {sorted(names)}")
    if a.list:
        print("\n".join(p.name for p in found))
        return 0
    only = {n.removesuffix(".py") for n in a.only} if a.only else names
    skip = {n.removesuffix(".py") for n in a.skip}
    print(f"benchmarks on {record.machine()}, {platform.system()} {platform.release()}, Python "
          f"{platform.python_version()}\ncommit {record.commit()}, {record.utc_now()}"
          f"{', quick subset' if a.quick else ''}")
    if a.quick:  # quick-size results are a smoke check, not measurements: they stay out of benchmarks/results
        os.environ[record.QUICK_ENV] = tempfile.mkdtemp(prefix="aeolian-bench-quick-")
        print(f"quick subset: results go to {os.environ[record.QUICK_ENV]}; BENCHMARKS.md is not rendered")
    results = []
    for path in found:
        args = arguments(path, a.quick)
        if path.stem not in only or path.stem in skip or args is None:
            results.append((path.stem, "skipped", 0.0))
            continue
        rc, wall = run_one(path, args, Path(a.logs))
        results.append((path.stem, "ok" if rc == 0 else f"FAILED (exit {rc})", wall))
    print("\n===== summary")
    for name, status, wall in results:
        print(f"  {name:<20} {status:<18} {wall:8.1f} s")
    if not a.quick:
        render.main([])  # a failed script leaves its section's previous result (or its "not measured yet" line)
    return 0 if all(s in ("ok", "skipped") for _, s, _ in results) else 1


if __name__ == "__main__":
    sys.exit(main())
