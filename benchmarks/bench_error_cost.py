"""DEM error against cost: a converged reference, one knob at a time, the presets, and the Pareto front.

Reference scene: the `smoke` scene (quasi-2D, Lx = 100, bed_depth 10: ~1040 grains, s = 2000, tau = 0.05 ~ 5 tau_t)
with fine numerics (REFERENCE below), run with 4 seeds (SEEDS). Durations are short because the machine is small
(2 shared cores): DURATION time units, averages over t >= STEADY_FROM. Each case changes one knob of the reference
(KNOBS), or is a whole preset (aeolian.presets, 3 seeds) or the smoke scene as shipped.

Observables per run (natural units):
  Q       transport rate, mean of series.csv (Eq. S5) over the steady window, block-averaging error
          (analysis.bed.block_average: the largest error over block lengths leaving >= 8 blocks);
  phi0    volume fraction at the bed surface (in-situ profile, Eq. S4 at z = z_bed);
  z_bed   bed-surface height (Eq. S10, analysis.bed.bed_surface, on the bins with phi > 0.01);
  h_hop   mean hop height: flux-weighted mean height above the surface, int_0 z q dz / int_0 q dz.
Errors are against the mean of the reference replicas (seeds: bed and launch differ). Statistical error of one run:
the standard deviation of the replicas (runs that start alike drift apart), for Q the block error if larger; the
error of a difference combines run and reference-mean errors in quadrature. Cost: CPU seconds of the engine
process per simulated time unit (children's rusage, one core; another user's job still slows it by sharing the
cores' caches: about +-30% between runs), bed preparation excluded (a bed is reused by every run on it).
`--costs T` runs reference, shipped numerics and presets one after the other for a clean cost ratio.

Finished runs are reused (the runner returns a DONE run's summary), so re-running only adds new cases.

    nice -n 10 .venv/bin/python benchmarks/bench_error_cost.py [--out DIR] [--quick] [--no-new] [--costs T]
        [--results benchmarks/results]

Writes RESULTS/bench_error_cost.json (--costs: bench_error_cost_costs.json) through benchmarks/record.py; --out
keeps the run directories.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import resource
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from record import Record, add_out_option  # benchmarks/record.py: this script's folder is on sys.path

ROOT = Path(__file__).resolve().parent
DURATION, STEADY_FROM = 70.0, 20.0
COMMON = [f"time.duration={DURATION}", f"outputs.profiles.start={STEADY_FROM}", "outputs.profiles.every=0.15",
          "outputs.restart_every=1000"]
T_C_REF, FRAC_REF = 0.02, 1.0 / 30.0
REFERENCE = [f"contact.t_c={T_C_REF}", f"time.dt={T_C_REF * FRAC_REF!r}", "coupling.every=1", "coupling.wind_every=50",
             "coupling.window=1.5", "wind.dz=0.25"]


def _dt(t_c: float, frac: float) -> str:
    return f"time.dt={t_c * frac!r}"


# knob -> [(label, overrides on top of the reference)]
KNOBS = {
    "dt/t_c": [("dt=t_c/20", [_dt(T_C_REF, 1 / 20)]), ("dt=t_c/10", [_dt(T_C_REF, 1 / 10)])],
    "t_c": [("t_c=0.03", ["contact.t_c=0.03", _dt(0.03, FRAC_REF)]), ("t_c=0.05", ["contact.t_c=0.05", _dt(0.05, FRAC_REF)])],
    "coupling.every": [("every=10", ["coupling.every=10"]), ("every=50", ["coupling.every=50", "coupling.wind_every=50"])],
    "coupling.window": [("window=0.5", ["coupling.window=0.5"]), ("window=5", ["coupling.window=5.0"])],
    "domain.Lx": [("Lx=50", ["domain.Lx=50"])],
    "domain.bed_depth": [("bed_depth=6", ["domain.bed_depth=6"])],
    "wind.dz": [("dz=0.5", ["wind.dz=0.5"]), ("dz=1", ["wind.dz=1.0"])],
    "contact.law": [("hertz", ["contact.law=hertz"])],
}
QUICK_KNOBS = ("dt/t_c",)
SEEDS = (10009, 10037, 10039)  # further replicas of the reference (primes > 10000): its run-to-run scatter
OBS = ("Q", "phi0", "z_bed", "h_hop")
PHI_DENSE = 0.01


def cases(quick: bool) -> list[tuple[str, str, list[str]]]:
    """(case name, knob, overrides of the smoke scene) in run order: references first."""
    from aeolian.presets import PRESETS

    refs = [("reference", "reference", COMMON + REFERENCE)]
    refs += [(f"reference-seed{i + 2}", "reference", COMMON + REFERENCE + [f"seed={p}"]) for i, p in enumerate(SEEDS)]
    out = refs[:2]
    if not quick:
        out.append(("smoke as shipped", "scene", list(COMMON)))
        for name in PRESETS:  # replicas too: a preset's error is its main number
            out += [(f"preset {name}", "preset", COMMON + [f"preset={name}"])]
            out += [(f"preset {name}-seed{i + 2}", "preset", COMMON + [f"preset={name}", f"seed={p}"])
                    for i, p in enumerate(SEEDS[:2])]
    for knob, variants in KNOBS.items():
        if quick and knob not in QUICK_KNOBS:
            continue
        out += [(label, knob, COMMON + REFERENCE + ov) for label, ov in variants]
    return out + refs[2:]


def run_case(name: str, overrides: list[str], out: Path, duration: float, no_new: bool = False,
             observe: bool = True) -> dict:
    from aeolian.dem.bed import prepare_bed
    from aeolian.dem.runner import run
    from aeolian.scene import resolve

    scene = resolve("smoke").with_overrides(overrides + [f"time.duration={duration}"])
    key = hashlib.sha1(json.dumps(scene.to_dict(), sort_keys=True).encode()).hexdigest()[:8]
    rundir = out / f"{_slug(name)}-{key}"  # a changed preset or knob gets a new directory
    if no_new and not (rundir / "DONE").exists():
        raise FileNotFoundError(f"not run (--no-new): {rundir}")
    prepare_bed(scene, "lammps", out / "beds")
    cpu0 = _child_cpu()
    fresh = not (rundir / "DONE").exists()
    summary = run(scene, "lammps", rundir, beds=out / "beds", progress=False)
    cost_file = rundir / "cost.json"
    if fresh:
        cost = {"cpu_s": _child_cpu() - cpu0, "wall_s": summary["wall_seconds_last_start"]}
        cost_file.write_text(json.dumps(cost))
    cost = json.loads(cost_file.read_text())
    obs = observables(rundir, STEADY_FROM) if observe else {}
    return {"case": name, "n_grains": summary["n_grains"], "steps": summary["steps"], "dt": scene.dt,
            "cost": cost["cpu_s"] / scene.time.duration, "wall_s": cost["wall_s"], **obs}


def observables(rundir: Path, t0: float) -> dict:
    from analysis.bed import block_average, bed_surface, value_at, with_bed_frame

    series = pd.read_csv(rundir / "series.csv")
    ba = block_average(series.Q[series.t >= t0].to_numpy())  # Flyvbjerg-Petersen plateau, >= 8 blocks
    q, q_err = ba["mean"], ba["err"]
    prof = pd.read_csv(rundir / "profiles.csv")
    # Eq. S10 searched in the dense part (phi > PHI_DENSE): in runs this short <v_x> of the sparse hop layer is
    # too noisy for its derivative, and the maximum of p_g^k d<v_x>/dz lands there (tens of d above the bed)
    zb = bed_surface(prof[prof.phi > PHI_DENSE])
    bed = with_bed_frame(prof, zb)
    phi0 = value_at(bed, "phi", 0.0)
    above = bed[(bed.z > 0) & np.isfinite(bed.q)]
    w = above.q * (above.z_hi - above.z_lo)
    h = float((above.z * w).sum() / w.sum()) if w.sum() > 0 else float("nan")
    return {"Q": q, "Q_err": q_err, "phi0": phi0, "z_bed": zb, "h_hop": h}


def _child_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _slug(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-=." else "_" for ch in name).replace("/", "_")


def errors(df: pd.DataFrame) -> pd.DataFrame:
    """Error of each observable against the mean of the reference replicas, with its statistical error.

    Runs that start alike drift apart (granular chaos), so the run-to-run scatter of the replicas (their standard
    deviation) is the error of one run; for Q the block-averaging error of the run if larger. The reference mean
    has the scatter / sqrt(n); a difference has both in quadrature."""
    ref = df[df.case.str.startswith("reference")]
    n = len(ref)
    out = df.copy()
    for k in OBS:
        mean = float(ref[k].mean())
        scatter = float(ref[k].std(ddof=1)) if n > 1 else float("nan")
        run_err = np.maximum(df["Q_err"].to_numpy(float), scatter) if k == "Q" else np.full(len(df), scatter)
        out[f"d{k}"] = df[k] - mean
        out[f"d{k}_err"] = np.sqrt(run_err**2 + scatter**2 / n)
        out[f"{k}_scatter"] = scatter
        if k in ("Q", "phi0", "h_hop"):
            out[f"d{k}_rel"] = out[f"d{k}"] / mean
            out[f"d{k}_rel_err"] = out[f"d{k}_err"] / abs(mean)
    return out


def replica_means(df: pd.DataFrame) -> pd.DataFrame:
    """Cases run with several seeds ("name", "name-seedN"): mean error over their replicas, error of that mean
    (reference scatter / sqrt(replicas), and the reference mean's), and mean cost."""
    ref = df[df.knob == "reference"]
    n_ref = len(ref)
    rows = []
    for base, g in df.assign(base=df.case.str.replace(r"-seed\d+$", "", regex=True)).groupby("base", sort=False):
        if len(g) < 2:
            continue
        row = {"case": base, "replicas": len(g), "cost": g.cost.mean(), "cost_ratio": g.cost.mean() / ref.cost.mean()}
        for k in OBS:
            col = f"d{k}_rel" if k != "z_bed" else "dz_bed"
            scatter = float(g[f"{k}_scatter"].iloc[0]) / (abs(float(ref[k].mean())) if k != "z_bed" else 1.0)
            row[col] = g[col].mean()
            row[f"{col}_err"] = scatter * math.sqrt(1.0 / len(g) + (1.0 / n_ref if base != "reference" else 0.0))
        rows.append(row)
    return pd.DataFrame(rows)


def pareto(df: pd.DataFrame, col: str) -> list[str]:
    """Cases not beaten in both cost and |error| by another case."""
    pts = df[["case", "cost", col]].dropna()
    keep = []
    for _, a in pts.iterrows():
        if not any((b.cost <= a.cost and abs(b[col]) < abs(a[col])) or (b.cost < a.cost and abs(b[col]) <= abs(a[col]))
                   for _, b in pts.iterrows() if b.case != a.case):
            keep.append(a.case)
    return keep


def figure(df: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    labels = {"Q": "|Q error| / Q_ref", "phi0": "|phi(0) error| / phi_ref", "z_bed": "|z_bed error| (d)",
              "h_hop": "|hop height error| / h_ref"}
    for ax, k in zip(axes.flat, OBS):
        col = f"d{k}_rel" if k != "z_bed" else "dz_bed"
        for sel, style in ((df.knob == "reference", dict(fmt="s", color="0.5", label="reference replicas")),
                           (df.knob != "reference", dict(fmt="o", color="C0", label="one knob / preset / shipped"))):
            y, e = df[sel][col].abs(), df[sel][f"{col}_err"]
            ax.errorbar(df[sel].cost, y, yerr=[np.minimum(y, e), e], ms=4, capsize=2, **style)
        for _, r in df.iterrows():
            ax.annotate(r.case, (r.cost, abs(r[col])), fontsize=6, xytext=(3, 3), textcoords="offset points")
        others = df[df.knob != "reference"]
        front = others[others.case.isin(pareto(others, col))].sort_values("cost")
        ax.step(front.cost, front[col].abs(), where="post", color="C3", lw=1, label="Pareto front")
        ax.set_xscale("log")
        ax.set_xlabel("cost (core-seconds per simulated time unit)")
        ax.set_ylabel(labels[k])
        ax.legend(fontsize=7)
    fig.suptitle(f"DEM error against cost, smoke scene (~1040 grains), {DURATION:g} time units per run")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=120)
    tmp.replace(path)


def costs_side_by_side(rec: Record, out: Path, duration: float) -> None:
    """Cost of the reference, the shipped smoke numerics and the presets, run one after the other with the same
    code (the error study's runs span several code versions, e.g. a neighbour-list change that cut the cost)."""
    from aeolian.presets import PRESETS

    todo = [("reference", COMMON + REFERENCE), ("smoke as shipped", list(COMMON))]
    todo += [(f"preset {name}", COMMON + [f"preset={name}"]) for name in PRESETS]
    rows = [run_case(name, ov + ["outputs.profiles.start=0"], out, duration, observe=False) for name, ov in todo]
    ref = rows[0]["cost"]
    table = rec.table("costs", f"Cost side by side ({duration:g} time units each, one run of this script, same code)",
                      [("case", ""), ("core-s per time unit", ".3g"), ("x reference", ".3f"), ("steps", "d")])
    for r in rows:
        table.add(r["case"], r["cost"], r["cost"] / ref, r["steps"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "results" / "error_cost"), help="run directories and table")
    ap.add_argument("--quick", action="store_true", help="references and the dt knob only, 30 time units")
    ap.add_argument("--figure", default=str(ROOT / "figures" / "error_cost.png"))
    ap.add_argument("--no-new", action="store_true", help="tabulate the finished runs only, start none")
    ap.add_argument("--costs", type=float, metavar="T", help="only the cost of reference, shipped and presets, "
                    "side by side over T time units (new run directories under <out>/costs-<T>)")
    add_out_option(ap, "--results")  # --out is the run directories'
    args = ap.parse_args()
    if args.costs:
        rec = Record("bench_error_cost_costs", args.results)
        costs_side_by_side(rec, Path(args.out) / f"costs-{args.costs:g}", args.costs)
        rec.save()
        return 0
    rec = Record("bench_error_cost", args.results)
    out = Path(args.out) / ("quick" if args.quick else "full")
    duration = 30.0 if args.quick else DURATION
    rows = []
    t0 = time.perf_counter()
    for name, knob, overrides in cases(args.quick):
        try:
            row = run_case(name, overrides, out, duration, args.no_new)
        except Exception as exc:  # a failed case is reported, the study goes on
            print(f"  {name}: FAILED {type(exc).__name__}: {str(exc).splitlines()[0]}", flush=True)
            continue
        row["knob"] = knob
        rows.append(row)
        print(f"  {name:<20} Q={row['Q']:.4g}+-{row['Q_err']:.2g} phi0={row['phi0']:.3f} z_bed={row['z_bed']:.2f} "
              f"h_hop={row['h_hop']:.2f} cost={row['cost']:.3g} core-s/t  ({time.perf_counter() - t0:.0f} s)", flush=True)
    df = errors(pd.DataFrame(rows))
    df.to_csv(out / "error_cost.csv", index=False)
    ref_cost = float(df[df.knob == "reference"].cost.mean())  # CPU cost scatters by ~25% between replicas
    df["cost_ratio"] = df.cost / ref_cost
    cols = ["case", "cost", "cost_ratio", "dQ_rel", "dQ_rel_err", "dphi0_rel", "dphi0_rel_err", "dz_bed", "dz_bed_err",
            "dh_hop_rel", "dh_hop_rel_err"]
    rec.frame("errors", f"DEM error against cost (smoke scene, {duration:g} time units, steady from t = "
              f"{STEADY_FROM:g}; errors against the mean of the reference replicas, +- statistical error)", df[cols])
    rec.frame("absolute", "Absolute values",
              df[["case", "n_grains", "dt", "Q", "Q_err", "phi0", "z_bed", "h_hop", "wall_s"]])
    means = replica_means(df)
    if len(means):
        rec.frame("replicas", "Cases with seed replicas: mean over the replicas (errors relative, z_bed in d)", means)
        rec.values(replica_means=means.set_index("case").to_dict("index"))
    others = df[df.knob != "reference"]
    front = pareto(others, "dQ_rel")
    print("\nPareto front of |Q error| against cost (references left out):", ", ".join(front))
    ref = df[df.knob == "reference"]
    rec.values(duration=duration, steady_from=STEADY_FROM, pareto_Q=front, reference_Q=list(ref.Q),
               reference_Q_scatter=float(ref.Q_scatter.iloc[0]), reference_cost=ref_cost)
    if not args.quick:
        figure(df, Path(args.figure))
        print(f"figure: {args.figure}")
    print(f"bench_error_cost wall time {time.perf_counter() - t0:.0f} s")
    rec.save()
    return 0


if __name__ == "__main__":
    sys.exit(main())
