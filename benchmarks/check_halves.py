"""Split-half check of single-run errors: do the two halves of a run's steady window differ by what the quoted
errors say?

    .venv/bin/python benchmarks/check_halves.py RUNDIR [RUNDIR ...] [--bed] [--json OUT]

Per run, the steady window of the run record (MSER-5 on Q(t)) cut in two:
- Q: each half's mean with the run record's error (:func:`aeolian.dem.record.estimate`), pull = difference over
  the halves' combined errors;
- with ``--bed``, the bed level of the analysis (:func:`analysis.run.summarize_run`): its drift between the
  halves of the steady time blocks over its error from the scatter within the halves
  (:func:`analysis.observables.bed_drift`), and whether the analysis calls the bed steady.
Over many runs the rms pull is 1 when the errors are true for the fluctuations within a run and the run is steady
(a part that differs between seeds but not within a run is invisible here: benchmarks/calibrate_errors.py sees
both); a bed that moves over the window has a large bed-level pull.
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


def halves(rundir: Path, bed: bool) -> dict:
    record = RunRecord(rundir)
    series = record.read_series()
    window = rec.steady_window(series)
    rows = window.select(series)
    t_mid = 0.5 * (window.t_start + window.t_end)
    est = [rec.estimate(p["t"], p["Q"]) for p in (rows[rows["t"] < t_mid], rows[rows["t"] >= t_mid])]
    out = {"run": rundir.name, "t_start": window.t_start, "t_end": window.t_end,
           "Q": [e["mean"] for e in est], "Q_err": [e["err"] for e in est],
           "Q_pull": (est[1]["mean"] - est[0]["mean"]) / math.hypot(est[0]["err"], est[1]["err"])}
    if bed:
        from analysis.run import summarize_run

        summary, _ = summarize_run(rundir)
        out.update({"bed_level_drift": summary.get("bed_level_drift"),
                    "bed_level_drift_err": summary.get("bed_level_drift_err"),
                    "bed_level_pull": summary.get("bed_level_drift_pull"), "bed_steady": summary.get("bed_steady"),
                    "z_bed": summary.get("z_bed"), "z_bed_err": summary.get("z_bed_err")})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("rundirs", nargs="+")
    ap.add_argument("--bed", action="store_true", help="also the bed observables (the analysis of each run; slower)")
    ap.add_argument("--json", help="write every run's halves and the rms pulls here")
    args = ap.parse_args(argv)
    runs = [halves(Path(d), args.bed) for d in args.rundirs]
    table = {}
    for k in ("Q", "bed_level") if args.bed else ("Q",):
        p = np.array([r.get(f"{k}_pull") for r in runs], float)
        p = p[np.isfinite(p)]
        table[k] = {"runs": int(p.size), "rms_pull": float(np.sqrt(np.mean(p**2))) if p.size else float("nan"),
                    "beyond_3": int(np.sum(np.abs(p) > 3))}
    print("| observable | runs | rms pull of the halves | runs beyond 3 |\n|---|---|---|---|")
    for k, v in table.items():
        print(f"| {k} | {v['runs']} | {v['rms_pull']:.2f} | {v['beyond_3']} |")
    if args.json:
        Path(args.json).write_text(json.dumps({"command": " ".join(["python", *sys.argv]), "runs": runs,
                                               "table": table}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
