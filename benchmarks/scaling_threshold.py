"""Near threshold at s = 2e4: how long transport lasts below the steady runs, and what V the fit of Eq. M1a gives
for the thresholds the steady runs allow.

    .venv/bin/python benchmarks/scaling_threshold.py results/scaling [--out docs/validation/scaling]

RESULTS: a results folder of the scaling config (workflow/config/scaling.yaml) holding finished runs. Their rows
(analysis.json of each run, as `aeolian analyze collect` reads them) join those of OUT/runs.csv: a run in both is
taken from RESULTS, the others are kept, so runs made at other times keep their rows (their provenance is in
OUT/provenance.json). Writes:
- OUT/runs.csv and OUT/fit_transport.csv: the joined table and its Eq. M1a fits (`aeolian analyze fit-transport`,
  the workflow's fit_transport rule: sustained runs only);
- OUT/threshold.json: per s = 2e4 run, its Q, whether its transport lasted (:func:`analysis.fits.sustained_transport`)
  and, for a run in RESULTS whose transport died out, the last time a grain moved; the fit of the steady runs with
  tau_t free of its bound of 0 (the extrapolated threshold with its error, which may come out negative); and V/s^(1/3)
  with tau_t fixed at 0 and at the largest value the steady runs allow (2 sigma above the free fit);
- OUT/threshold.png: Q(t) of the s = 2e4 runs in RESULTS.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.optimize import curve_fit

from aeolian import paper
from aeolian.dem.record import RunRecord
from analysis.fits import sustained_transport
from analysis.run import collect, write_table

S = 20000.0


def died_at(rundir: Path) -> float | None:
    """The last time a grain was faster than 0.1 u* (series column `moving`), when none was in the run's last tenth;
    None while transport lasts to the end."""
    s = RunRecord(rundir).read_series()
    t, moving = s["t"].to_numpy(float), s["moving"].to_numpy(float)
    if np.any(moving[t >= t[-1] - 0.1 * t[-1]] > 0):
        return None
    alive = np.flatnonzero(moving > 0)
    return float(t[alive[-1]]) if alive.size else 0.0


def free_fit(tau, q, err) -> tuple[float, float, float, float]:
    """Eq. M1a fitted with tau_t unbounded: tau_t, its error, V, its error (errors scaled by sqrt(chi2/dof) > 1)."""
    p, c = curve_fit(paper.transport_law, tau, q, p0=(0.0, q.max() / tau.max()), sigma=err, absolute_sigma=True)
    chi2 = float(np.sum(((q - paper.transport_law(tau, *p)) / err) ** 2) / max(tau.size - 2, 1))
    e = np.sqrt(np.diag(c)) * max(1.0, np.sqrt(chi2))
    return float(p[0]), float(e[0]), float(p[1]), float(e[1])


def fixed_fit(tau, q, err, tau_t: float) -> tuple[float, float]:
    """V of Eq. M1a at a fixed tau_t, with its error (scaled by sqrt(chi2/dof) > 1)."""
    x = paper.transport_law(tau, tau_t, 1.0)
    w = 1.0 / err**2
    v = float(np.sum(w * x * q) / np.sum(w * x * x))
    chi2 = float(np.sum(w * (q - v * x) ** 2) / max(tau.size - 1, 1))
    return v, float(np.sqrt(1.0 / np.sum(w * x * x)) * max(1.0, np.sqrt(chi2)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("results", help="a scaling config's results folder (results/scaling)")
    ap.add_argument("--out", default="docs/validation/scaling")
    args = ap.parse_args(argv)
    out, results = Path(args.out), Path(args.results)
    found = sorted(results.glob("dem/runs/*/analysis.json"))
    if not found:
        raise SystemExit(f"{results}: no finished run (dem/runs/*/analysis.json); run the scaling config first")
    new = collect([str(p) for p in found])
    old = pd.read_csv(out / "runs.csv")
    runs = pd.concat([old[~old["run"].isin(new["run"])], new], ignore_index=True).sort_values(["s", "tau"])
    write_table(runs, out / "runs.csv")
    # the workflow's fit_transport rule on the joined table (its --min-runs: the config's fits.min_runs_per_group)
    subprocess.run([str(Path(sys.executable).parent / "aeolian"), "analyze", "fit-transport", str(out / "runs.csv"),
                    "--min-runs", "3", "--out", str(out / "fit_transport.csv")], check=True)

    band = runs[runs["s"] == S].copy()
    band["sustained"] = sustained_transport(band).to_numpy()
    dirs = {p.parent.name: p.parent for p in found}
    rows = [{"tau": float(r.tau), "Q": float(r.Q), "Q_err": float(r.Q_err), "sustained": bool(r.sustained),
             "died_at": died_at(dirs[r.run]) if r.run in dirs else None, "t_end": float(r.t_end)}
            for r in band.itertuples()]
    steady = band[band["sustained"]]
    tau, q, err = (steady[c].to_numpy(float) for c in ("tau", "Q", "Q_err"))
    tt, tt_err, v, v_err = free_fit(tau, q, err)
    upper = max(tt + 2 * tt_err, 0.0)
    s13 = S ** (1 / 3)
    fixed = {f"{x:.4g}": dict(zip(("V_over_s13", "err"), np.array(fixed_fit(tau, q, err, x)) / s13))
             for x in (0.0, upper)}
    summary = {"s": S, "runs": rows, "free_fit": {"tau_t": tt, "tau_t_err": tt_err, "V_over_s13": v / s13,
                                                 "V_over_s13_err": v_err / s13},
               "tau_t_upper_2sigma": upper, "V_over_s13_at_fixed_tau_t": fixed,
               "lowest_sustained_tau": float(tau.min()),
               "highest_died_tau": max((r["tau"] for r in rows if not r["sustained"]), default=None)}
    (out / "threshold.json").write_text(json.dumps(summary, indent=1))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.6))
    for r in sorted(band.itertuples(), key=lambda r: r.tau):
        if r.run not in dirs:
            continue
        s = RunRecord(dirs[r.run]).read_series()
        smooth = s["Q"].rolling(40, min_periods=1).mean()  # 20 time units
        line = ax.plot(s["t"], smooth, lw=1, label=f"tau = {r.tau:g}" + ("" if r.sustained else " (dies out)"))[0]
        # what the steady runs' fit (tau_t = 0) gives at this tau
        ax.axhline(fixed["0"]["V_over_s13"] * s13 * paper.transport_law(r.tau, 0.0, 1.0), color=line.get_color(),
                   lw=0.8, ls="--")
    ax.set_xlabel("t (sqrt(d/g))")
    ax.set_ylabel("Q, 20-time-unit mean")
    ax.set_title("s = 2e4, v_s = 100, Delta_x = 100: transport near threshold")
    ax.plot([], [], "k--", lw=0.8, label="Eq. M1a, fit of the steady runs (tau >= 0.015, tau_t = 0)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "threshold.png", dpi=120)

    print(f"s = 2e4: steady runs at tau >= {tau.min():g}; transport died out at "
          + ", ".join(f"tau = {r['tau']:g} (t = {r['died_at']:g})" for r in rows if r["died_at"] is not None))
    print(f"free fit: tau_t = {tt:.4f} +- {tt_err:.4f}, V/s^(1/3) = {v / s13:.3f} +- {v_err / s13:.3f}; "
          + "; ".join(f"tau_t = {k}: V/s^(1/3) = {d['V_over_s13']:.3f} +- {d['err']:.3f}" for k, d in fixed.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
