"""Are the quoted errors true? Single-run errors of Q, z_bed, phi(0), tau_g(0) and lambda against the scatter of the
same observables over independent seeds.

    .venv/bin/python benchmarks/calibrate_errors.py [--seeds 8] [--set KEY=VALUE ...] [--engine liggghts] [--ranks N]
        [--out DIR]

Each seed: the smoke scene (s = 2000, tau = 0.05, Delta_x = 100, ~1,040 grains) run for 600 time units with in-situ
profiles in time blocks from t = 60, its own bed and launch; two runs at a time; each run analysed as the workflow
does (`aeolian analyze run`: the run record's steady window and Q error, the block bootstrap of the bed observables).
Per observable: the seeds' mean, their scatter (standard deviation), the root mean square of the quoted errors and
the ratio quoted / scatter; and, since the runs' errors differ (a run with a shorter steady window has a larger one,
which dominates an rms), the pulls: chi2/dof of the seeds about their weighted mean with their own errors, and
``error_factor`` = 1 / sqrt(chi2/dof), the factor by which the quoted errors would have to be divided to explain the
scatter. Both are 1 for true errors (within [1/1.5, 1.5] passes; with 8 seeds either is uncertain by ~25%). Writes
DIR/calibrate_errors.json with every run, the table and the provenance. With ``--ranks 2`` (and ``--jobs 1``) the
same seeds on two MPI ranks, from the same beds when DIR's ``beds`` holds them: Q and the profiles against the
one-rank ensemble (docs/mpi.md).

    .venv/bin/python benchmarks/calibrate_errors.py --table JSON    # the table of an existing JSON, no runs
    .venv/bin/python benchmarks/calibrate_errors.py --reanalyse --out DIR   # DIR's runs analysed again, no runs
    .venv/bin/python benchmarks/calibrate_errors.py --compare A.json B.json  # two ensembles (e.g. 1 and 2 ranks)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from aeolian.dem.runner import run
from aeolian.scene import resolve
from aeolian.stats import integrated_time
from analysis.run import summarize_run

SEEDS = (10007, 10009, 10037, 10039, 10061, 10067, 10069, 10079, 10091, 10093, 10099, 10103, 10111, 10133, 10139,
         10141)  # primes above 10000
BASE = ["time.duration=600", "outputs.profiles.start=60", "outputs.restart_every=1000"]
OBSERVABLES = ("Q", "z_bed", "phi0", "taug0", "lambda")


def value(out: dict, key: str) -> tuple[float, float]:
    v = out.get(key)
    if isinstance(v, dict):  # the run record's estimates
        return float(v.get("mean", np.nan)), float(v.get("err", np.nan))
    return float(v if v is not None else np.nan), float(out.get(f"{key}_err", np.nan) or np.nan)


def one(root: Path, seed: int, extra: list[str], analyse_only: bool = False, ranks: int = 1,
        engine: str = "lammps") -> dict:
    out = root / f"seed-{seed}"
    if not analyse_only:
        run(resolve("smoke").with_overrides([*BASE, f"seed={seed}", *extra]), engine, out, beds=root / "beds",
            progress=False, ranks=ranks)
    elif not (out / "DONE").exists():
        raise SystemExit(f"--reanalyse: {out} is not a finished run; run the seeds first (drop --reanalyse)")
    summary, _ = summarize_run(out)
    q = summary["Q"]
    # the window and the autocorrelation time Q's error rests on: a run whose tau_int comes out short by chance
    # gets a small error and the status ok (docs/validation.md, "LAMMPS against LIGGGHTS, long runs")
    return {"seed": seed, **{f"{k}{s}": x for k in OBSERVABLES for s, x in zip(("", "_err"), value(summary, k))},
            "Q_status": q["status"], "Q_tau_int": q.get("tau_int"), "Q_window": q["t_end"] - q["t_start"]}


def table(rows: list[dict]) -> list[dict]:
    out = []
    for k in OBSERVABLES:
        v = np.array([r[k] for r in rows], float)
        e = np.array([r[f"{k}_err"] for r in rows], float)
        ok = np.isfinite(v) & np.isfinite(e)
        scatter = float(v[ok].std(ddof=1)) if ok.sum() > 1 else float("nan")
        quoted = float(np.sqrt(np.mean(e[ok] ** 2))) if ok.any() else float("nan")
        w = 1.0 / e[ok] ** 2
        chi2 = float(np.sum(w * (v[ok] - np.sum(w * v[ok]) / np.sum(w)) ** 2) / (ok.sum() - 1)) if ok.sum() > 1 \
            else float("nan")
        out.append({"observable": k, "runs": int(ok.sum()), "mean": float(v[ok].mean()) if ok.any() else np.nan,
                    "scatter": scatter, "quoted_rms": quoted, "quoted_over_scatter": quoted / scatter
                    if scatter > 0 else float("nan"), "chi2_dof": chi2,
                    "error_factor": 1.0 / np.sqrt(chi2) if chi2 > 0 else float("nan")})
    return out


def by_status(rows: list[dict]) -> list[dict]:
    """Q's row of the table for the runs whose Q status is ok and for the others, with their mean tau_int and window:
    whether the runs that pass the record's window rule (>= 20 tau_int) carry true errors."""
    out = []
    for name, keep in (("ok", lambda s: s == "ok"), ("not ok", lambda s: s != "ok")):
        group = [r for r in rows if keep(r["Q_status"])]
        if len(group) < 2:
            continue
        tau = [r.get("Q_tau_int") for r in group if r.get("Q_tau_int") is not None]
        win = [r.get("Q_window") for r in group if r.get("Q_window") is not None]
        out.append({"Q_status": name, **table(group)[0], "tau_int_mean": float(np.mean(tau)) if tau else None,
                    "window_mean": float(np.mean(win)) if win else None})
    return out


def q_autocorrelation(root: Path, seeds) -> dict:
    """Q's autocorrelation time three ways, to tell a window too short for its own error from a wrong estimator:
    the runs' own (median of ``tau_int``, each about its window's mean; aeolian.stats.mean_error), the ensemble's
    (the autocovariance of every window about the ensemble's mean, pooled over seeds, summed to its first zero),
    and the one the seed scatter implies (scatter^2 = var 2 tau / T). A window of a few tau loses the slow
    fluctuations with its own mean, so the first is the shortest (tests/test_dem_runner.py, short windows)."""
    windows = []
    for seed in seeds:
        q = json.loads((root / f"seed-{seed}" / "summary.json").read_text())["Q"]
        series = np.genfromtxt(root / f"seed-{seed}" / "series.csv", delimiter=",", names=True)
        keep = (series["t"] >= q["t_start"] - 1e-9) & (series["t"] <= q["t_end"] + 1e-9)
        windows.append((series["Q"][keep], float(np.median(np.diff(series["t"][keep]))), q.get("tau_int")))
    dt = windows[0][1]
    mu = np.mean([x.mean() for x, _, _ in windows])
    lags = min(x.size for x, _, _ in windows) // 2
    cov, count = np.zeros(lags), np.zeros(lags)
    for x, _, _ in windows:
        d = x - mu
        cov += [d[: d.size - k] @ d[k:] for k in range(lags)]
        count += d.size - np.arange(lags)
    r = cov / count / (cov[0] / count[0])
    means = np.array([x.mean() for x, _, _ in windows])
    span = float(np.mean([x.size * dt for x, _, _ in windows]))
    var = float(np.mean([x.var() for x, _, _ in windows]))
    own = [t for _, _, t in windows if t is not None and np.isfinite(t)]
    return {"runs": len(windows), "window_mean": span, "tau_int_runs_median": float(np.median(own)),
            "tau_int_pooled": integrated_time(r, dt),
            "tau_from_scatter": float(means.std(ddof=1) ** 2 * span / (2 * var))}


def compare(a: dict, b: dict) -> list[dict]:
    """Per observable, the mean of each ensemble with its standard error (seed scatter / sqrt(runs)), B - A and
    that difference in combined standard errors; paired by seed where both hold it (same bed and launch), the mean
    paired difference, its standard error and A's mean over the paired seeds (``paired_A``, to scale it by) too."""
    out = []
    for k in OBSERVABLES:
        va = {r["seed"]: r[k] for r in a["runs"] if np.isfinite(r[k])}
        vb = {r["seed"]: r[k] for r in b["runs"] if np.isfinite(r[k])}
        xa, xb = np.array(list(va.values())), np.array(list(vb.values()))
        ma, mb = xa.mean(), xb.mean()
        ea, eb = xa.std(ddof=1) / np.sqrt(xa.size), xb.std(ddof=1) / np.sqrt(xb.size)
        d = np.array([vb[s] - va[s] for s in va if s in vb])
        out.append({"observable": k, "A": ma, "A_err": ea, "n_A": int(xa.size), "B": mb, "B_err": eb,
                    "n_B": int(xb.size), "B_minus_A": mb - ma, "pull": (mb - ma) / np.hypot(ea, eb),
                    "paired": int(d.size), "paired_mean": float(d.mean()) if d.size else np.nan,
                    "paired_A": float(np.mean([va[s] for s in va if s in vb])) if d.size else np.nan,
                    "paired_err": float(d.std(ddof=1) / np.sqrt(d.size)) if d.size > 1 else np.nan})
    return out


def print_compare(rows: list[dict], a: str, b: str) -> None:
    print(f"A = {a}, B = {b}\n\n| observable | A | B | B - A | (B - A) / combined error | paired B - A |\n"
          "|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['observable']} | {r['A']:.4g} +- {r['A_err']:.2g} ({r['n_A']}) | {r['B']:.4g} +- "
              f"{r['B_err']:.2g} ({r['n_B']}) | {r['B_minus_A']:+.3g} | {r['pull']:+.2f} | "
              f"{r['paired_mean']:+.3g} +- {r['paired_err']:.2g} ({r['paired']} seeds) |")


def print_table(tab: list[dict]) -> None:
    print("| observable | runs | mean | seed scatter | quoted error (rms) | quoted / scatter | chi2/dof | error factor |\n"
          "|---|---|---|---|---|---|---|---|")
    for r in tab:
        print(f"| {r['observable']} | {r['runs']} | {r['mean']:.4g} | {r['scatter']:.3g} | {r['quoted_rms']:.3g} | "
              f"{r['quoted_over_scatter']:.2f} | {r['chi2_dof']:.2f} | {r['error_factor']:.2f} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--out", default="results/validation/errors")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--jobs", type=int, default=2, help="runs at a time (each is one engine process on one core)")
    ap.add_argument("--engine", default="lammps", choices=("lammps", "liggghts"),
                    help="the DEM engine of every run (--compare two ensembles to set one engine against the other)")
    ap.add_argument("--ranks", type=int, default=1,
                    help="MPI ranks per run (docs/mpi.md); keep --jobs x --ranks within the machine's cores")
    ap.add_argument("--table", metavar="JSON", help="recompute the table of an existing calibrate_errors.json (no runs)")
    ap.add_argument("--reanalyse", action="store_true",
                    help="analyse the finished runs in --out again (no runs), keeping their provenance")
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"), help="compare two calibrate_errors.json ensembles")
    args = ap.parse_args(argv)
    if args.compare:
        a, b = (json.loads(Path(p).read_text()) for p in args.compare)
        print_compare(compare(a, b), *args.compare)
        return 0
    if args.table:
        meta = json.loads(Path(args.table).read_text())
        meta["table"], meta["Q_by_status"] = table(meta["runs"]), by_status(meta["runs"])
        Path(args.table).write_text(json.dumps(meta, indent=1))
        print_table(meta["table"])
        print_table([{**r, "observable": f"Q, status {r['Q_status']}"} for r in meta["Q_by_status"]])
        return 0
    root = Path(args.out)
    root.mkdir(parents=True, exist_ok=True)
    t0, load0 = time.monotonic(), os.getloadavg()[0]
    # the commit the runs start from (the code each engine child imports), not the one at their end
    from record import commit  # benchmarks/record.py (the script's folder is on sys.path; tests import the tables)

    code = commit()
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(lambda s: one(root, s, args.set, args.reanalyse, args.ranks, args.engine),
                             SEEDS[:args.seeds]))
    tab = table(rows)
    command, wall = " ".join(["python", *sys.argv]), round(time.monotonic() - t0)
    path = root / "calibrate_errors.json"
    before = json.loads(path.read_text()) if path.exists() else {}
    if args.reanalyse:  # the runs' provenance stays that of the runs
        runs = {k: before.get(k) for k in ("runs_commit", "runs_command", "runs_wall_seconds")}
        runs = {k: v for k, v in runs.items() if v is not None} or {
            "runs_commit": before.get("commit"), "runs_command": before.get("command"),
            "runs_wall_seconds": before.get("wall_seconds")}
    else:
        runs = {"runs_commit": code, "runs_command": command, "runs_wall_seconds": wall}
    meta = {"analysis_commit": code, "command": command, "wall_seconds": wall, **runs, "engine": args.engine,
            "ranks": args.ranks, "machine": platform.node(), "cores": os.cpu_count(), "load_start": load0, "load_end": os.getloadavg()[0],
            "runs": rows, "table": tab, "Q_by_status": by_status(rows),
            "Q_autocorrelation": q_autocorrelation(root, SEEDS[:args.seeds])}
    path.write_text(json.dumps(meta, indent=1))
    print_table(tab)
    print_table([{**r, "observable": f"Q, status {r['Q_status']}"} for r in meta["Q_by_status"]])
    print("Q's autocorrelation time:", ", ".join(f"{k} {v:.4g}" for k, v in meta["Q_autocorrelation"].items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
