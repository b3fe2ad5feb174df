"""Split-half check of single-run errors: do the two halves of a run's steady window differ by what their quoted
errors say?

    .venv/bin/python benchmarks/check_halves.py RUNDIR [RUNDIR ...] [--bed] [--n-boot 100] [--json OUT]

Per run: the steady window of the run record (MSER-5 on Q(t)) cut in two at its middle; per half, Q with the run
record's error (:func:`aeolian.dem.record.estimate`) and, with ``--bed``, the bed observables (z_bed, phi(0),
tau_g(0), lambda) with the block bootstrap the analysis uses (the same blocks per draw), each half on its own blocks.
The pull of an observable is the difference of the halves over their combined errors; over many runs its rms is 1
when the errors are true for the fluctuations within a run (a part that differs between seeds but not within a run
is invisible here: compare with benchmarks/calibrate_errors.py, which sees both).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from aeolian.dem import record as rec
from aeolian.dem.record import RunRecord
from analysis.observables import bed_statistics, block_length, read_blocks

BED = ("z_bed", "phi0", "taug0", "lambda")


def halves(rundir: Path, bed: bool, n_boot: int) -> dict:
    record = RunRecord(rundir)
    series = record.read_series()
    window = rec.steady_window(series)
    rows = window.select(series)
    t_mid = 0.5 * (window.t_start + window.t_end)
    out = {"run": rundir.name, "t_start": window.t_start, "t_end": window.t_end}
    parts = [rows[rows["t"] < t_mid], rows[rows["t"] >= t_mid]]
    est = [rec.estimate(p["t"], p["Q"]) for p in parts]
    out["Q"] = [e["mean"] for e in est]
    out["Q_err"] = [e["err"] for e in est]
    if bed:
        blocks = read_blocks(record.path / "profile_blocks.csv").since(window.t_start)
        tau_int = rec.estimate(rows["t"], rows["Q"])["tau_int"]
        L = block_length(tau_int, blocks.duration / len(blocks))
        mid = len(blocks) // 2
        for k in BED:
            out[k], out[f"{k}_err"] = [], []
        for sub in (blocks.take(range(mid)), blocks.take(range(mid, len(blocks)))):
            b = sub.bootstrap(bed_statistics, block_length=L, n_boot=n_boot)
            for k in BED:
                out[k].append(b[k])
                out[f"{k}_err"].append(b[f"{k}_err"])
    return out


def pulls(runs: list[dict], key: str) -> np.ndarray:
    p = [(r[key][0] - r[key][1]) / math.hypot(*r[f"{key}_err"]) for r in runs if key in r]
    p = np.array(p, float)
    return p[np.isfinite(p)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("rundirs", nargs="+")
    ap.add_argument("--bed", action="store_true", help="also the bed observables (block bootstrap per half; slower)")
    ap.add_argument("--n-boot", type=int, default=100)
    ap.add_argument("--json", help="write every run's halves and the rms pulls here")
    args = ap.parse_args(argv)
    runs = [halves(Path(d), args.bed, args.n_boot) for d in args.rundirs]
    keys = ("Q", *BED) if args.bed else ("Q",)
    table = {k: {"runs": int(pulls(runs, k).size), "rms_pull": float(np.sqrt(np.mean(pulls(runs, k) ** 2)))}
             for k in keys}
    print("| observable | runs | rms pull of the halves |\n|---|---|---|")
    for k, v in table.items():
        print(f"| {k} | {v['runs']} | {v['rms_pull']:.2f} |")
    if args.json:
        Path(args.json).write_text(json.dumps({"command": " ".join(["python", *sys.argv]), "runs": runs,
                                               "table": table}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
