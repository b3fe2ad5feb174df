"""The presets' error on Q and on the bed observables of long runs, against a fine reference, with the cost.

Each ensemble is the smoke scene (s = 2000, tau = 0.05, Delta_x = 100, ~1,040 grains, LAMMPS, Hooke) run for 600
time units on its seeds (the first of calibrate_errors.SEEDS; each seed its own bed and launch), each run analysed
as the workflow does (benchmarks/calibrate_errors.py: the run record's steady window and Q, the block bootstrap of
z_bed, phi(0), tau_g(0) and lambda). The ensembles (ENSEMBLES):

  accurate   the reference: stiff contacts (t_c = 0.01, the splash study's stiffest) at dt = t_c/20, whose step
             error on every splash measure against t_c/80 is within the splash tolerance (accuracy.md)
  default    the smoke scene as shipped (t_c = 0.03, dt = t_c/20)
  fast       the default contacts at dt = t_c/10 (aeolian.presets)

Per ensemble and observable: the mean with its standard error (seed scatter / sqrt(seeds)) and the difference to
the reference's mean with the combined standard error, relative to the reference (z_bed: in d). Verdict on Q
against TOL_Q: `yes` if |difference| + 2 s.e. <= TOL_Q, `no` if |difference| - 2 s.e. > TOL_Q, else `undecided`.
Cost: the engine loop's CPU seconds per time unit (the runs' own record), mean over the seeds, and relative to
the default; runs that shared the machine two at a time.

Finished runs are analysed, not run again (their directories: RUNS/<ensemble>/seed-<seed>), so a second call
only adds missing seeds or ensembles; an ensemble takes the first --seeds seeds and any later seed already finished.

    nice -n 10 .venv/bin/python benchmarks/bench_presets.py [--runs DIR] [--seeds 12] [--jobs 2] [--only NAME ...]
        [--out benchmarks/results]

Writes OUT/bench_presets.json (benchmarks/record.py).
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from bench_accuracy import verdict
from calibrate_errors import OBSERVABLES, SEEDS, one
from record import Record, add_out_option  # benchmarks/record.py: this script's folder is on sys.path

TOL_Q = 0.10  # issue target: a preset's Q within 10% of the fine reference
ENSEMBLES = {"accurate": ["preset=accurate"], "default": [], "fast": ["preset=fast"]}
REFERENCE = "accurate"
ABSOLUTE = {"z_bed"}  # differences in d; the others relative to the reference's mean


def ensemble(root: Path, seeds: tuple[int, ...], extra: list[str], jobs: int) -> list[dict]:
    """One row per seed (calibrate_errors.one) plus its cost; finished runs are only analysed."""
    def row(seed: int) -> dict:
        done = (root / f"seed-{seed}" / "DONE").exists()
        r = one(root, seed, extra, analyse_only=done)
        summary = json.loads((root / f"seed-{seed}" / "summary.json").read_text())
        return {**r, "cpu_per_t": summary["loop_cpu_seconds_last_start"] / summary["t_end"],  # runs not resumed
                "steps": summary["steps"]}

    root.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(row, seeds))


def seeds(root: Path, n: int) -> tuple[int, ...]:
    """The first `n` of calibrate_errors.SEEDS, and any later one already finished in `root` (it costs nothing)."""
    return SEEDS[:n] + tuple(s for s in SEEDS[n:] if (root / f"seed-{s}" / "DONE").exists())


def mean_se(values) -> tuple[float, float]:
    """Mean and standard error of the finite values."""
    v = np.array([x for x in values if x is not None and np.isfinite(x)], float)
    return float(v.mean()), float(v.std(ddof=1) / np.sqrt(v.size)) if v.size > 1 else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", default="results/validation/presets", help="run directories, one folder per ensemble")
    ap.add_argument("--seeds", type=int, default=12,
                    help="seeds per ensemble (the first of calibrate_errors.SEEDS; later ones already run are added)")
    ap.add_argument("--jobs", type=int, default=2, help="runs at a time (one engine process on one core each)")
    ap.add_argument("--only", nargs="+", choices=list(ENSEMBLES), help="these ensembles (the reference always)")
    ap.add_argument("--runs-note", default="", help="where and at which commits the runs were made, if not here")
    add_out_option(ap)
    args = ap.parse_args()
    names = [REFERENCE] + [n for n in ENSEMBLES if n != REFERENCE and (not args.only or n in args.only)]
    rec = Record("bench_presets", args.out)
    runs = {n: ensemble(Path(args.runs) / n, seeds(Path(args.runs) / n, args.seeds), ENSEMBLES[n], args.jobs)
            for n in names}

    ref = {k: mean_se(r[k] for r in runs[REFERENCE]) for k in OBSERVABLES}
    cost_default = mean_se(r["cpu_per_t"] for r in runs["default"])[0] if "default" in runs else float("nan")
    cols = [("numerics", ""), ("seeds", "d")]
    for k in OBSERVABLES:
        cols += [(k, ""), (f"{k} - ref" + (" (d)" if k in ABSOLUTE else ""), "")]
    table = rec.table("presets", "Mean ± standard error over the seeds; difference to the reference ± combined "
                      "standard error (relative, z_bed in d)",
                      cols + [(f"Q within {TOL_Q:.0%}", ""), ("CPU s / t", ".3f"), ("cost / default", ".2f")])
    values = {}
    for n in names:
        cells, diffs = [n, len(runs[n])], {}
        for k in OBSERVABLES:
            m, se = mean_se(r[k] for r in runs[n])
            cells.append(f"{m:.4g} ± {se:.2g}")
            if n == REFERENCE:
                cells.append("")
                continue
            d, e = m - ref[k][0], float(np.hypot(se, ref[k][1]))
            if k not in ABSOLUTE:
                d, e = d / ref[k][0], e / ref[k][0]
            diffs[k] = (d, e)
            cells.append(f"{d:+.3f} ± {e:.3f}" if k in ABSOLUTE else f"{d:+.1%} ± {e:.1%}")
        cost = mean_se(r["cpu_per_t"] for r in runs[n])[0]
        q = verdict(*diffs["Q"], TOL_Q) if "Q" in diffs else "reference"
        table.add(*cells, q, cost, cost / cost_default)
        values[n] = {"diff": diffs, "Q_within": q, "cpu_per_t": cost, "cost_over_default": cost / cost_default,
                     "seeds": len(runs[n])}
    rec.values(ensembles=values, reference=REFERENCE, tol_q=TOL_Q, duration=600.0, runs=runs, runs_note=args.runs_note)
    rec.save()


if __name__ == "__main__":
    main()
