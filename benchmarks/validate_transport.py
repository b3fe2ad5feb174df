"""The DEM transport rate at s ~ 2000 against the laboratory (Creyssels et al. 2009), for both drag laws (Eq. S1)
and both wind closures (Eq. S2 mixing length, fully rough), each point a seed ensemble; and the momentum budget of
every run.

    .venv/bin/python benchmarks/validate_transport.py [--seeds 5] [--taus 0.03,0.05,0.07,0.09] [--out DIR]
        [--set KEY=VALUE ...]

Each run: the smoke scene at s = 2021.8 (Creyssels' quartz in air) and v_s = 35 (242 um quartz settles at
1.6-1.9 m/s: 33-39 sqrt(g~ d)), Delta_x = 60, 300 time units; Q and the budget are the run record's steady-window
means (MSER-5, aeolian.dem.record) with each run's status (runs of 120 time units averaged from t = 60 were
transient-biased low by 20-30% against the long runs of the reference set: docs/validation.md); the seeds are
independent beds and launches; two runs at a time. Per (drag law, closure, tau): the mean Q of the seeds with its
standard error (the larger of their scatter / sqrt(n) and the runs' own errors combined), against Creyssels' Q interpolated in log-log at that tau; per closure
pair the ratio fully rough / mixing length; per (drag law, closure) the Eq. M1a fit of the seed means (tau_t and V
with errors, analysis.fits.fit_transport), since the paper's claim is one V for both closures, not one Q at a given
tau; and the grain-free wind of each closure at the same u* (Eq. S2 against the fully rough law of the wall), which
sets how far their thresholds differ. Writes DIR/validate_transport.json (every run and every table row,
with commit, machine, load and command) and prints the tables.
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
import pandas as pd

from aeolian.dem.runner import run
from aeolian.scene import resolve
from aeolian.wind import WindSolver
from analysis.fits import fit_transport
from analysis.lab import creyssels_at, read_lab
from record import commit  # benchmarks/record.py: this script's folder is on sys.path

LAB = Path(__file__).resolve().parents[2] / "shared" / "data" / "lab_transport.csv"
SEEDS = (10007, 10009, 10037, 10039, 10061, 10067, 10069, 10079, 10091, 10093)
S, V_S = 2021.8, 35.0  # Creyssels' quartz in air
BASE = [f"fluid.s={S}", f"fluid.v_s={V_S}", "domain.Lx=60.0", "time.duration=300.0", "outputs.profiles.start=60.0",
        "contact.t_c=0.03"]


def one(root: Path, drag: str, closure: str, tau: float, seed: int, extra: list[str]) -> dict:
    sets = [*BASE, f"fluid.drag_law={drag}", f"wind.closure={closure}", f"fluid.tau={tau}", f"seed={seed}", *extra]
    if tau >= 0.07:  # the fastest grains reach ~100 sqrt(g d): stiffer contacts keep them under the soft bound
        sets.append("contact.t_c=0.025")
    out = root / f"{drag}-{closure}-{tau}-{seed}"
    summary = run(resolve("smoke").with_overrides(sets), "lammps", out, beds=root / "beds", progress=False)
    s = pd.read_csv(out / "series.csv")
    b = summary["budget"]
    return {"drag": drag, "closure": closure, "tau": tau, "seed": seed, "Q": summary["Q"]["mean"],
            "Q_err": summary["Q"]["err"], "Q_status": summary["Q"]["status"], "t_start": summary["Q"]["t_start"],
            "drag_fx": b["drag_fx"]["mean"], "tau_f_wall": b["tau_f_wall"]["mean"], "glued_fx": b["glued_fx"]["mean"],
            "top_hits": int(s.top_hits.sum()), "head_on_overlap": summary.get("head_on_overlap"),
            "zmax": float(s.zmax.max())}


def grain_free_wind(taus, heights=(3.0, 10.0, 30.0)) -> list[dict]:
    """u_x of the two closures without grains at the same u*, the fully rough one over the mixing-length one
    (Eq. S2 with the scene's nu against u*/kappa ln(1 + z/z0)): the closures' own difference at these Re*."""
    scene = resolve("smoke").with_overrides(BASE)
    z = np.linspace(0.0, 100.0, 4001)
    out = []
    for tau in taus:
        ml = WindSolver(z, S, tau, nu=scene.nu, closure="mixing_length").profile(0.0).u
        fr = WindSolver(z, S, tau, closure="fully_rough").profile(0.0, z_s=0.0).u
        row = {"tau": tau, "Re_star": float(np.sqrt(S * tau) / scene.nu)}
        row.update({f"rough_over_ml_z{h:g}": float(np.interp(h, z, fr) / np.interp(h, z, ml)) for h in heights})
        out.append(row)
    return out


def tables(runs: pd.DataFrame) -> dict:
    g = runs.groupby(["drag", "closure", "tau"])
    q = g.Q.agg(["mean", "std", "count"]).reset_index()
    q["steady_ok"] = g.Q_status.agg(lambda x: int((x == "ok").sum())).to_numpy()
    # the larger of the seeds' scatter / sqrt(n) and the runs' own (record) errors combined: one seed has only the latter
    internal = g.Q_err.agg(lambda e: float(np.sqrt(np.nansum(np.asarray(e, float) ** 2)) / len(e))).to_numpy()
    q["err"] = np.fmax(q["std"].to_numpy() / np.sqrt(q["count"].to_numpy()), internal)
    q["creyssels"] = creyssels_at(read_lab(LAB), q.tau.to_numpy())
    q["ratio_lab"] = q["mean"] / q.creyssels
    q["ratio_lab_err"] = q.err / q.creyssels
    pairs = q.pivot_table(index=["drag", "tau"], columns="closure", values=["mean", "err"]).reset_index()
    pairs.columns = ["_".join(c).strip("_") for c in pairs.columns]
    if {"mean_fully_rough", "mean_mixing_length"} <= set(pairs.columns):
        r = pairs.mean_fully_rough / pairs.mean_mixing_length
        pairs["rough_over_ml"] = r
        pairs["rough_over_ml_err"] = r * np.hypot(pairs.err_fully_rough / pairs.mean_fully_rough,
                                                  pairs.err_mixing_length / pairs.mean_mixing_length)
    means = q.rename(columns={"mean": "Q", "err": "Q_err"}).assign(s=S, v_s=V_S)
    fits, _ = fit_transport(means, group=("s", "v_s", "drag", "closure"))
    fits = fits[["drag", "closure", "nruns", "tau_t", "tau_t_err", "V", "V_err", "V_over_pred", "V_over_pred_err",
                 "status"]]
    budget = runs.assign(budget=(runs.drag_fx + runs.tau_f_wall) / runs.tau, drag_over_tau=runs.drag_fx / runs.tau)
    return {"Q": q.to_dict("records"), "closures": pairs.to_dict("records"), "fits": fits.to_dict("records"),
            "grain_free_wind": grain_free_wind(sorted(set(runs.tau))),
            "budget": {"max_abs_residual": float((budget.budget - 1).abs().max()),
                       "max_drag_over_tau": float(budget.drag_over_tau.max()),
                       "runs_with_top_hits": int((runs.top_hits > 0).sum())}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=5, help="seeds per point (independent beds and launches)")
    ap.add_argument("--taus", default="0.03,0.05,0.07,0.09")
    ap.add_argument("--drags", default="duran,kamath")
    ap.add_argument("--closures", default="mixing_length,fully_rough")
    ap.add_argument("--out", default="results/validation/transport")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--jobs", type=int, default=2, help="runs at a time (each is one engine process on one core)")
    args = ap.parse_args(argv)
    root = Path(args.out)
    root.mkdir(parents=True, exist_ok=True)
    jobs = [(d, c, float(t), seed) for d in args.drags.split(",") for c in args.closures.split(",")
            for t in args.taus.split(",") for seed in SEEDS[:args.seeds]]
    t0, load0 = time.monotonic(), os.getloadavg()[0]
    code = commit()  # the code the runs start from, not the one at their end
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(lambda j: one(root, *j, args.set), jobs))
    runs = pd.DataFrame(rows)
    out = tables(runs)
    meta = {"commit": code, "command": " ".join([os.path.basename(sys.executable), *sys.argv]),
            "wall_seconds": round(time.monotonic() - t0, 1), "machine": platform.node(), "cores": os.cpu_count(),
            "load_start": load0, "load_end": os.getloadavg()[0], "runs": rows, **out}
    (root / "validate_transport.json").write_text(json.dumps(meta, indent=1))
    pd.set_option("display.width", 160)
    print(pd.DataFrame(out["Q"]).round(4).to_string(index=False))
    print(pd.DataFrame(out["closures"]).round(4).to_string(index=False))
    print(pd.DataFrame(out["fits"]).round(4).to_string(index=False))
    print(pd.DataFrame(out["grain_free_wind"]).round(4).to_string(index=False))
    print(out["budget"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
