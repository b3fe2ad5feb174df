"""DEM accuracy against cost with non-chaotic measures: binary collisions and a paired splash test (issue 20).

For both engines (LAMMPS on the transport form `pair granular`, LIGGGHTS) and both contact laws (Hooke, Hertz),
t_c in T_CS and dt / t_c in FRACTIONS plus the fine reference 1/80 (aeolian.dem.accuracy):

1. binary collisions of two mean grains, 6 relative speeds (1-300 sqrt(g d)) x 5 impact angles (10-90 deg) x 4
   contact phases on the step grid, one engine run per (engine, law, t_c) holding every dt (120 pairs per batch):
   e_n, e_t, rebound angle, contact duration. Errors are exact differences against the same engine and law at
   dt = t_c/80 (the step's error), head on also against the law's analytic solution, and the t_c/80 runs of each
   t_c against the stiffest (t_c = 0.01: the contact's softness). Pairs whose contact is too soft for their normal
   speed (aeolian.scene SOFT_OVERLAP: grains pass through each other) are left out;
2. a splash: one grain at SPLASH_SPEED sqrt(g d), SPLASH_ANGLE deg below the horizontal into the smoke scene's
   settled bed (aeolian.dem.bed, Lx = 20: 209 grains, made by LAMMPS and settled SETTLE time units more, the same
   bed for both engines), at --impacts points (24), the same bed and points for every numerics: rebound speed and angle,
   ejecta (faster than sqrt(2 g d)), their mean speed, bed grains displaced; each entry the mean paired
   difference over the impact points with its standard error, against the stiff fine reference (t_c = 0.01, dt =
   t_c/80) and against the same t_c at t_c/80; "not resolved" where the standard error exceeds a third of it;
3. cost: bare particle-steps per CPU second on the smoke bed (Lx = 100, ~1,040 grains, launch start, no wind) at a
   few (law, t_c, dt) (COST_POINTS), hence the CPU seconds per simulated time unit and simulated contact times per
   CPU second (steps per second x dt / t_c); a step costs more at a larger dt (more neighbour-list rebuilds), the
   table states the measured ratio.

Raw results are cached per batch under OUT/accuracy/ (re-running only adds what is missing; --tabulate only
writes the tables); the summary goes to OUT/accuracy.json and the generated report to OUT/accuracy.md.

    PYTHONPATH=. nice -n 10 .venv/bin/python benchmarks/bench_accuracy.py [--out benchmarks/results]
        [--engines lammps,liggghts] [--laws hooke,hertz] [--impacts 24] [--splash-t-c 0.01,0.02,0.03,0.05]
        [--parts collisions,splash,cost] [--tabulate] [--presets]

The committed table was made with the default run plus `--parts splash --laws hooke --engines lammps --impacts 72`
(its extra sections) and `--parts cost --cost-repeat 3`; --tabulate after them with the default --impacts 24 writes
every section. After a change of aeolian.presets, `--presets --impacts 72` measures only the batches the presets' rows
need (on the cached bed and points) and rewrites that section in place.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from aeolian.dem import accuracy as A
from aeolian.dem import probes
from aeolian.engines import EngineError, run_in_process
from aeolian.presets import DEFAULT_STEPS_PER_CONTACT, PRESETS
from record import commit  # benchmarks/record.py: this script's folder is on sys.path
from aeolian.scene import resolve

ROOT = Path(__file__).resolve().parent
FRACTIONS = (1 / 6, 1 / 8, 1 / 10, 1 / 15, 1 / 20, 1 / 30)
REF_FRAC = 1 / 80
T_CS = (0.01, 0.02, 0.03, 0.05)
STIFF = T_CS[0]
SPLASH_SPEED, SPLASH_ANGLE, SPLASH_LX, SETTLE = 30.0, 12.0, 20.0, 12.0
TOL_RESTITUTION, TOL_SPLASH = 0.01, 0.05  # the tolerances the tables state what each measure allows for
COST_POINTS = [("hooke", 0.03, 1 / 20), ("hooke", 0.03, 1 / 10), ("hooke", 0.01, 1 / 20), ("hertz", 0.03, 1 / 20)]
COLL = ("e_n", "e_t", "angle", "duration")
SLOW_SPEED = 30.0  # collision errors also over v <= this (saltation at s = 2000 hits at ~30 sqrt(g d))


def frac_label(f: float) -> str:
    return f"1/{round(1 / f)}"


def _key(engine: str, law: str, t_c: float, frac: float | None = None) -> str:
    """File-name part of a batch: engine-law-t_c[-1_N] (dt = t_c/N)."""
    return f"{engine}-{law}-{t_c:g}" + ("" if frac is None else "-" + frac_label(frac).replace("/", "_"))


# ------------------------------------------------------------------------------------------------ runs
def run_collisions(raw: Path, engines, laws) -> None:
    base = resolve("smoke").to_dict()
    for engine in engines:
        for law in laws:
            for t_c in T_CS:
                f = raw / f"collisions-{_key(engine, law, t_c)}.json"
                if f.exists():
                    continue
                t0 = time.perf_counter()
                try:
                    res = run_in_process(engine, A.collision_child, base, law, t_c, (*FRACTIONS, REF_FRAC),
                                         timeout=1800)
                    data = {frac_label(k): v for k, v in res.items()}
                except EngineError as exc:  # a batch that blows up: each dt on its own, the failing ones marked
                    data = {}
                    for frac in (*FRACTIONS, REF_FRAC):
                        try:
                            data.update({frac_label(frac): run_in_process(
                                engine, A.collision_child, base, law, t_c, (frac,), timeout=600)[frac]})
                        except EngineError as e:
                            data[frac_label(frac)] = {"failed": str(e).splitlines()[0]}
                    print(f"  {engine} {law} t_c={t_c}: batch failed ({str(exc).splitlines()[0]}), per dt", flush=True)
                f.write_text(json.dumps(data))
                print(f"collisions {engine} {law} t_c={t_c}: {time.perf_counter() - t0:.1f} s", flush=True)


def splash_bed(raw: Path) -> list:
    f = raw / "splash-bed.json"
    if f.exists():
        return [tuple(b) for b in json.loads(f.read_text())["bed"]]
    from aeolian.dem.bed import prepare_bed

    scene = resolve("smoke").with_overrides({"domain.Lx": SPLASH_LX})
    where = prepare_bed(scene, "lammps", raw / "beds")
    bed, speeds = run_in_process("lammps", A.settle_child, A.numerics(scene, "hooke", scene.contact.t_c).to_dict(),
                                 probes.read_bed(where / "bed.data"), SETTLE, timeout=1200)
    old = probes.read_bed(where / "bed.data")
    f.write_text(json.dumps({"bed": bed, "source": str(where), "settle": SETTLE, "max_speed_per_time_unit": speeds,
                             "top_before": max(b[4] for b in old), "top_after": max(b[4] for b in bed)}))
    return bed


def run_splash(raw: Path, engines, laws, impacts: int, t_cs=T_CS, batches=None) -> None:
    """Each (engine, law, t_c, dt/t_c) batch of impacts not cached yet; `batches`: only these (t_c, dt/t_c)."""
    bed = splash_bed(raw)
    points = A.impact_points(impacts, SPLASH_LX).tolist()
    base = resolve("smoke").with_overrides({"domain.Lx": SPLASH_LX})
    for engine in engines:
        for law in laws:
            for t_c in t_cs:
                scene = A.numerics(base, law, t_c).to_dict()
                for frac in (REF_FRAC, *FRACTIONS):
                    f = raw / f"splash-{_key(engine, law, t_c, frac)}-n{impacts}.json"
                    if f.exists() or (batches is not None and (t_c, frac) not in batches):
                        continue
                    t0 = time.perf_counter()
                    try:
                        rows = run_in_process(engine, A.splash_child, scene, bed, points, frac * t_c, SPLASH_LX,
                                              speed=SPLASH_SPEED, angle=SPLASH_ANGLE, timeout=3600)
                        data = {"rows": rows}
                    except EngineError as exc:
                        data = {"failed": str(exc).splitlines()[0]}
                    data["wall"] = time.perf_counter() - t0
                    f.write_text(json.dumps(data))
                    print(f"splash {engine} {law} t_c={t_c} dt=t_c/{round(1 / frac)}: {data['wall']:.1f} s"
                          + (" FAILED" if "failed" in data else ""), flush=True)


def run_cost(raw: Path, engines, repeat: int = 1) -> None:
    """Each point of COST_POINTS measured until it has `repeat` runs (the table takes their median)."""
    f = raw / "cost.json"
    rows = json.loads(f.read_text()) if f.exists() else []
    runs: dict = {}
    for r in rows:
        k = (r["engine"], r["law"], r["t_c"], r["frac"])
        runs[k] = runs.get(k, 0) + 1
    from aeolian.dem.bed import prepare_bed

    scene = resolve("smoke")
    bed = probes.read_bed(prepare_bed(scene, "lammps", raw / "beds") / "bed.data")
    # one round over every point after another: a changing load then spreads over all points alike
    for _, engine, (law, t_c, frac) in itertools.product(range(repeat), engines, COST_POINTS):
        if runs.get((engine, law, t_c, frac), 0) >= repeat:
            continue
        runs[(engine, law, t_c, frac)] = runs.get((engine, law, t_c, frac), 0) + 1
        dt = frac * t_c
        nsteps = int(round(3.0 / dt))  # 3 time units: the launched grains hop, land and splash
        r = run_in_process(engine, A.cost_child, A.numerics(scene, law, t_c).with_overrides(
            ["initial.condition=launch"]).to_dict(), bed, dt, nsteps, timeout=1800)
        r.update(engine=engine, law=law, t_c=t_c, frac=frac, dt=dt,
                 load=float(open("/proc/loadavg").read().split()[0]))
        rows.append(r)
        print(f"cost {engine} {law} t_c={t_c} dt=t_c/{round(1 / frac)}: "
              f"{r['natoms'] * r['steps'] / r['cpu']:.3g} particle-steps/s", flush=True)
        f.write_text(json.dumps(rows, indent=1))


# ------------------------------------------------------------------------------------------------ tables
def collision_frame(raw: Path) -> pd.DataFrame:
    rows = []
    for f in sorted(raw.glob("collisions-*.json")):
        _, engine, law, t_c = f.stem.split("-")
        for frac, batch in json.loads(f.read_text()).items():
            if "failed" in batch:
                rows.append({"engine": engine, "law": law, "t_c": float(t_c), "frac": frac, "failed": True})
                continue
            for r in batch["rows"]:
                rows.append({"engine": engine, "law": law, "t_c": float(t_c), "frac": frac, "failed": False, **r})
    return pd.DataFrame(rows)


def _error(g: pd.DataFrame, r: pd.DataFrame, m: str) -> pd.Series:
    """Error of collision measure `m` of rows `g` against the reference rows `r` (same index): e_n and e_t as the
    error of the rebound's normal and tangential relative velocity in units of the impact speed (delta e_n sin
    theta, delta e_t cos theta: head on, delta e_n itself; these stay finite where a grazing rebound's e_n or e_t
    is near 0), the angle in degrees, the duration relative."""
    th = np.radians(g.index.get_level_values("theta").to_numpy())
    if m == "e_n":
        return (g[m] - r[m]) * np.sin(th)
    if m == "e_t":
        return (g[m] - r[m]) * np.cos(th)
    if m == "angle":
        return g[m] - r[m]
    return (g[m] - r[m]) / r[m].abs()


def collision_errors(df: pd.DataFrame, stiff: bool = False) -> pd.DataFrame:
    """Per (engine, law, t_c, frac): the largest |error| (:func:`_error`) of each measure against the same engine,
    law and t_c at t_c/80 (`stiff`: against t_c = STIFF at t_c/80, the step's and the softness' error together),
    over all speeds and over v <= SLOW_SPEED; pairs that are soft or not one clean contact in either run left
    out; and the phase-mean error."""
    key = ["engine", "law", "t_c", "v", "theta", "phase"]
    ok = df[~df.failed]
    ref = ok[ok.frac == frac_label(REF_FRAC)]
    if stiff:
        ref = ref[ref.t_c == STIFF]
        key = key[:2] + key[3:]
    ref = ref.set_index(key)
    out = []
    for (engine, law, t_c, frac), g in ok.groupby(["engine", "law", "t_c", "frac"]):
        g = g.set_index(key)
        r = ref.loc[g.index.intersection(ref.index)]
        g = g.loc[r.index]
        good = g.clean & r.clean & ~g.soft
        row = {"engine": engine, "law": law, "t_c": t_c, "frac": frac, "pairs": int(good.sum())}
        for m in COLL:
            err = _error(g, r, m)[good]
            slow = err[err.index.get_level_values("v") <= SLOW_SPEED]
            row[f"{m}_max"] = float(err.abs().max()) if err.notna().any() else math.nan
            row[f"{m}_max_slow"] = float(slow.abs().max()) if slow.notna().any() else math.nan
            # phase mean: the error a run averaging over many contacts sees
            pm = slow.groupby(level=["v", "theta"]).mean()
            row[f"{m}_phasemean_max"] = float(pm.abs().max()) if pm.notna().any() else math.nan
        out.append(row)
    failed = df[df.failed][["engine", "law", "t_c", "frac"]].assign(failed=True)
    res = pd.DataFrame(out)
    return pd.concat([res, failed], ignore_index=True) if len(failed) else res


def analytic_errors(df: pd.DataFrame) -> pd.DataFrame:
    """Head-on pairs against the law's analytic solution: largest |e_n - e|/e and |duration - t|/t over speeds
    and phases (soft pairs left out)."""
    from aeolian.scene import resolve as _r

    base = _r("smoke")
    h = df[(~df.failed) & (df.theta == 90.0)]
    h = h[h.clean & ~h.soft]
    out = []
    for (engine, law, t_c, frac), g in h.groupby(["engine", "law", "t_c", "frac"]):
        sc = A.numerics(base, law, t_c)
        ref = np.array([A.analytic_head_on(sc, v) for v in g.v])
        out.append({"engine": engine, "law": law, "t_c": t_c, "frac": frac,
                    "e_n_max": float(np.abs(g.e_n.to_numpy() / ref[:, 0] - 1).max()),
                    "e_n_mean": float((g.e_n.to_numpy() / ref[:, 0] - 1).mean()),
                    "duration_max": float(np.abs(g.duration.to_numpy() / ref[:, 1] - 1).max())})
    return pd.DataFrame(out)


def stiffness_errors(df: pd.DataFrame) -> pd.DataFrame:
    """The t_c/80 runs of each t_c against the stiffest (t_c = STIFF) at t_c/80: the contact's softness."""
    key = ["engine", "law", "v", "theta", "phase"]
    fine = df[(~df.failed) & (df.frac == frac_label(REF_FRAC))]
    ref = fine[fine.t_c == STIFF].set_index(key)
    out = []
    for (engine, law, t_c), g in fine.groupby(["engine", "law", "t_c"]):
        g = g.set_index(key)
        r = ref.loc[g.index.intersection(ref.index)]
        g = g.loc[r.index]
        good = g.clean & r.clean & ~g.soft
        row = {"engine": engine, "law": law, "t_c": t_c}
        for m in COLL:
            err = _error(g, r, m)
            if m == "duration":  # durations scale with t_c: compare them in units of each run's t_c
                err = (g[m] / t_c - r[m] / STIFF) / (r[m] / STIFF)
            err = err[good]
            slow = err[err.index.get_level_values("v") <= SLOW_SPEED]
            row[f"{m}_max"] = float(err.abs().max()) if err.notna().any() else math.nan
            row[f"{m}_max_slow"] = float(slow.abs().max()) if slow.notna().any() else math.nan
        out.append(row)
    return pd.DataFrame(out)


def verlet_range(frac: str, t_c: float = 0.03, phases: int = 64) -> str:
    """Range over contact phases of e_n/e - 1 of the discrete head-on Hooke collision at dt/t_c = `frac`."""
    sc = A.numerics(resolve("smoke"), "hooke", t_c)
    c, e0 = sc.contact_coefficients(), sc.contact.restitution
    dt = eval(frac.replace("1/", "1.0/")) * t_c
    e = np.array([A.verlet_head_on(c["kn"], c["m_eff"], c["gamma_n"], 1.0, dt, A.LEAD * t_c + (k + 0.5) / phases * dt)[0]
                  for k in range(phases)]) / e0 - 1
    return f"{100 * e.min():+.2f}% .. {100 * e.max():+.2f}% (mean {100 * e.mean():+.3f}%)"


def splash_table(raw: Path, impacts: int) -> pd.DataFrame:
    data = {}
    for f in raw.glob(f"splash-*-n{impacts}.json"):
        _, engine, law, t_c, frac, _n = f.stem.split("-")
        data[(engine, law, float(t_c), frac.replace("_", "/"))] = json.loads(f.read_text())
    out = []
    ref_label = frac_label(REF_FRAC)
    for (engine, law, t_c, frac), d in sorted(data.items()):
        row = {"engine": engine, "law": law, "t_c": t_c, "frac": frac, "wall": d.get("wall")}
        if "failed" in d:
            out.append({**row, "failed": d["failed"]})
            continue
        vals = pd.DataFrame(d["rows"])
        for ref_name, rkey in (("stiff", (engine, law, STIFF, ref_label)), ("own", (engine, law, t_c, ref_label))):
            if rkey not in data or "failed" in data[rkey]:
                continue
            ref = pd.DataFrame(data[rkey]["rows"])
            for m in A.SPLASH_MEASURES:
                p = A.paired(vals[m].to_numpy(), ref[m].to_numpy())
                for k, v in p.items():
                    row[f"{ref_name}_{m}_{k}"] = v
        for m in A.SPLASH_MEASURES:
            row[f"mean_{m}"] = float(np.nanmean(vals[m].to_numpy(float))) if vals[m].notna().any() else math.nan
        out.append(row)
    return pd.DataFrame(out)


def cost_frame(raw: Path) -> pd.DataFrame:
    f = raw / "cost.json"
    if not f.exists():
        return pd.DataFrame()
    c = pd.DataFrame(json.loads(f.read_text()))
    c["ps_per_s"] = c.natoms * c.steps / c.cpu
    c = c.groupby(["engine", "law", "t_c", "frac"], sort=False).agg(
        natoms=("natoms", "first"), dt=("dt", "first"), runs=("ps_per_s", "size"), spread=("ps_per_s", lambda x: x.max() / x.min() - 1),
        load=("load", "mean"), ps_per_s=("ps_per_s", "median")).reset_index()
    c["cpu_per_time_unit"] = c.natoms / (c.dt * c.ps_per_s)
    c["contact_times_per_s"] = c.ps_per_s / c.natoms * c.dt / c.t_c
    return c


def _pct(x, digits=2) -> str:
    return "n/a" if x is None or not np.isfinite(x) else f"{100 * x:.{digits}f}%"


def _pm(row, prefix, m, rel=True) -> str:
    d, s, ok = row.get(f"{prefix}_{m}_{'rel' if rel else 'diff'}"), row.get(f"{prefix}_{m}_{'rel_sem' if rel else 'sem'}"), \
        row.get(f"{prefix}_{m}_resolved")
    if d is None or not np.isfinite(d):
        return "n/a"
    txt = f"{100 * d:+.1f}% ± {100 * s:.1f}%" if rel else f"{d:+.2f} ± {s:.2f}"
    return txt if ok else f"{txt} (not resolved)"


def verdict(diff: float, sem: float, tol: float) -> str:
    """A difference within `tol` (|diff| + 2 sem <= tol): 'yes'; beyond it (|diff| - 2 sem > tol): 'no'; else
    'undecided'."""
    return "yes" if abs(diff) + 2 * sem <= tol else ("no" if abs(diff) - 2 * sem > tol else "undecided")


def _allows(row, prefix, m, tol) -> str:
    """The verdict on measure `m` of a table row against reference `prefix` ('n/a' where it is not measured)."""
    d, s = row.get(f"{prefix}_{m}_rel"), row.get(f"{prefix}_{m}_rel_sem")
    if d is None or not np.isfinite(d):
        return "n/a"
    return verdict(d, s, tol)


def preset_numerics() -> dict[str, tuple[float, str]]:
    """(t_c, dt/t_c label) of the default numerics (the smoke scene's t_c at time.dt auto) and of each preset."""
    out = {"default": (resolve("smoke").contact.t_c, frac_label(1 / DEFAULT_STEPS_PER_CONTACT))}
    for name, items in PRESETS.items():
        keys = dict(item.split("=", 1) for item in items)
        t_c = float(keys["contact.t_c"])
        dt = keys.get("time.dt", "auto")
        out[name] = (t_c, frac_label(1 / DEFAULT_STEPS_PER_CONTACT if dt == "auto" else float(dt) / t_c))
    return out


def preset_batches() -> set[tuple[float, float]]:
    """The splash batches (t_c, dt/t_c) the presets' rows need: each preset's own numerics, its t_c at the fine
    step, and the stiff fine reference."""
    out = {(STIFF, REF_FRAC)}
    for t_c, frac in preset_numerics().values():
        out |= {(t_c, next(f for f in FRACTIONS if frac_label(f) == frac)), (t_c, REF_FRAC)}
    return out


def rewrite_preset_section(out: Path, raw: Path, impacts: int, note: str) -> None:
    """Replace the presets' section of OUT/accuracy.md by rows measured now (the other sections stay as written)."""
    md = out / "accuracy.md"
    text = md.read_text()
    head, end = "\n## The presets: splash error and cost", "\nThe bed as `aeolian dem bed`"
    if head not in text or end not in text:
        raise SystemExit(f"{md}: no presets' section to replace; run the whole study (without --presets) first")
    rows = preset_rows(raw, splash_table(raw, impacts), impacts)
    if not rows:
        raise SystemExit(f"{raw}: no LAMMPS Hooke splash batches of {impacts} impacts; nothing to tabulate")
    i, j = text.index(head), text.index(end)
    md.write_text(text[:i] + "\n".join(rows + ["", note]) + "\n" + text[j:])
    print(f"rewrote the presets' section of {md}")


def preset_rows(raw: Path, sp: pd.DataFrame, impacts: int) -> list[str]:
    """The splash error of the default numerics and of each preset (LAMMPS, Hooke: what the configs run), from the
    batch with the most impact points: the step's error alone and the step's with the softness', and the cost."""
    counts = sorted({int(f.stem.rsplit("-n", 1)[1]) for f in raw.glob("splash-lammps-hooke-*-n*.json")})
    if not counts:
        return []
    n = counts[-1]
    tab = sp if n == impacts else splash_table(raw, n)
    tab = tab[(tab.engine == "lammps") & (tab.law == "hooke")]
    L = ["", f"## The presets: splash error and cost (LAMMPS, Hooke, {n} impact points)", "",
         "What docs/presets.md quotes: for the default numerics and each preset of `aeolian.presets`, the step's error "
         "alone (against the same t_c at t_c/80) and the step's with the softness' (against t_c = 0.01 at t_c/80), "
         f"mean paired difference ± its standard error; `within {100 * TOL_SPLASH:g}%`: every measure of the row "
         f"within the tolerance (|mean| + 2 s.e. <= {100 * TOL_SPLASH:g}%), `no` if one is beyond it "
         "(|mean| - 2 s.e. > the tolerance), else `undecided`. Cost: 1/dt relative to the default.", "",
         "| numerics | t_c | dt/t_c | against | " + " | ".join(m.replace("_", " ") for m in A.SPLASH_MEASURES)
         + f" | within {100 * TOL_SPLASH:g}% | rel. cost |", "|---|---|---|---|" + "---|" * len(A.SPLASH_MEASURES)
         + "---|---|"]
    numerics = preset_numerics()
    step = {name: eval(frac.replace("1/", "1.0/")) * t_c for name, (t_c, frac) in numerics.items()}
    for name, (t_c, frac) in numerics.items():
        r = tab[(tab.t_c == t_c) & (tab.frac == frac)]
        if r.empty:
            L.append(f"| {name} | {t_c:g} | {frac} | not measured | " + " | " * (len(A.SPLASH_MEASURES) + 1) + " |")
            continue
        r = r.iloc[0].to_dict()
        for ref_name, against in (("own", "step"), ("stiff", "step + softness")):
            verdicts = [_allows(r, ref_name, m, TOL_SPLASH) for m in A.SPLASH_MEASURES]
            verdict = "no" if "no" in verdicts else ("yes" if all(v == "yes" for v in verdicts) else "undecided")
            L.append(f"| {name} | {t_c:g} | {frac} | {against} | "
                     + " | ".join(_pm(r, ref_name, m) for m in A.SPLASH_MEASURES)
                     + f" | {verdict} | {step['default'] / step[name]:.2g} |")
    return L


def pareto(points: list[tuple[float, float, str]]) -> list[str]:
    """Labels of the (cost, error) points no other point beats in both (lower cost and lower or equal error)."""
    front = []
    for c, e, lab in sorted(points):
        if not np.isfinite(e):
            continue
        if not front or e < front[-1][1]:
            front.append((c, e, lab))
    return [lab for _, _, lab in front]


def tabulate(out: Path, raw: Path, impacts: int, meta: dict) -> None:
    df = collision_frame(raw)
    errs = collision_errors(df) if len(df) else pd.DataFrame()
    ana = analytic_errors(df) if len(df) else pd.DataFrame()
    stiff = stiffness_errors(df) if len(df) else pd.DataFrame()
    sp = splash_table(raw, impacts)
    cost = cost_frame(raw)
    fr_order = [frac_label(f) for f in (*FRACTIONS, REF_FRAC)]
    L = ["# DEM accuracy against cost (generated by `benchmarks/bench_accuracy.py`)", "",
         f"Command: `PYTHONPATH=. nice -n 10 .venv/bin/python benchmarks/bench_accuracy.py --impacts {impacts}`; "
         f"(plus the runs of the docstring for the extra splash sections); tables written at commit {meta['commit']}, "
         f"{meta['date']}, machine {meta['machine']} (costs are CPU seconds of the engine process, which the "
         "machine's load inflates less than wall time; the load of each cost run is in the cost table). Method: the docstring of the script and "
         "of `aeolian/dem/accuracy.py`. Errors are exact differences (collisions) or mean paired differences over "
         "the impact points with their standard error (splash); an entry whose standard error exceeds a third of "
         "its value says \"not resolved\". Natural units: d = 1, grain density 1, g = 1.", ""]
    # -- cost
    L += ["## Cost", "",
          "Bare engine on the smoke bed (1,040 grains, launch start, no wind, 3 time units), CPU seconds of the "
          "engine process, on a machine shared with other jobs (the load: the 1-minute load average at the end of "
          "each run); the runs of all points alternate, the table gives their median.", "",
          "| engine | law | t_c | dt/t_c | particle-steps/s (median) | runs | max/min - 1 | CPU s per time unit | "
          "contact times per CPU s | mean load |", "|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in cost.iterrows():
        L.append(f"| {r.engine} | {r.law} | {r.t_c:g} | {frac_label(r.frac)} | {r.ps_per_s:.3g} | {r.runs} | "
                 f"{_pct(r.spread, 0)} | {r.cpu_per_time_unit:.3g} | {r.contact_times_per_s:.3g} | {r.load:.1f} |")
    if len(cost):
        L += ["", "A step is not equally expensive at every dt: the grains move further per step, so the neighbour "
              "lists are rebuilt more often. Measured cost per simulated time unit of dt = t_c/10 against t_c/20 "
              "(t_c = 0.03, Hooke): " + ", ".join(
                  f"{e} {g[g.frac == 1 / 10].cpu_per_time_unit.iloc[0] / g[g.frac == 1 / 20].cpu_per_time_unit.iloc[0]:.2f}x"
                  for e, g in cost[(cost.law == "hooke") & (cost.t_c == 0.03)].groupby("engine")
                  if (g.frac == 1 / 10).any() and (g.frac == 1 / 20).any())
              + " (1/dt alone would give 0.5x). The `rel. cost` columns below are 1/dt relative to the default "
              "numerics (t_c = 0.03, dt = t_c/20): they overstate what a coarser step saves by that much."]
    # -- collisions
    if len(errs):
        ok = errs[errs.get("failed", pd.Series(False, index=errs.index)).fillna(False) != True]  # noqa: E712
        L += ["", "## Binary collisions: the step's error", "",
              "Largest |error| over the pairs (6 speeds 1-300 x 5 angles 10-90 deg x 4 contact phases on the step "
              "grid; soft pairs left out) against the same engine, law and t_c at dt = t_c/80. dv_n, dv_t: error of "
              "the rebound's normal and tangential relative velocity in units of the impact speed (head on dv_n is "
              "the error of e_n); angle in degrees; duration relative. Each cell `v <= 30 / all speeds`; columns "
              "without a t_c give the largest over the four t_c. `phase mean`: the largest error of the mean over "
              "the 4 phases (what a run averaging many contacts sees), v <= 30."]
        for (engine, law), g in ok.groupby(["engine", "law"]):
            L += ["", f"### {engine}, {law}", "",
                  "| dt/t_c | " + " | ".join(f"dv_n t_c={t:g}" for t in T_CS)
                  + " | dv_n phase mean | dv_t | dv_t phase mean | angle (deg) | duration |", "|---" * 10 + "|"]
            for frac in fr_order[:-1]:
                h = g[g.frac == frac]
                cells = []
                for t in T_CS:
                    r = h[h.t_c == t]
                    cells.append(f"{_pct(r.iloc[0].e_n_max_slow)} / {_pct(r.iloc[0].e_n_max)}" if len(r) else "failed")
                cells += [_pct(h.e_n_phasemean_max.max()),
                          f"{_pct(h.e_t_max_slow.max())} / {_pct(h.e_t_max.max())}", _pct(h.e_t_phasemean_max.max()),
                          f"{h.angle_max_slow.max():.2f} / {h.angle_max.max():.2f}",
                          f"{_pct(h.duration_max_slow.max())} / {_pct(h.duration_max.max())}"]
                L.append(f"| {frac} | " + " | ".join(cells) + " |")
        L += ["", f"**What a {100 * TOL_RESTITUTION:g}% tolerance in restitution allows**: the coarsest dt/t_c whose "
              f"largest |dv_n| and |dv_t| at v <= 30 stay within it, at every contact phase (`each contact`) and for "
              "the phase mean (`on average`).", "",
              "| engine | law | " + " | ".join(f"t_c={t:g} each contact / on average" for t in T_CS) + " |",
              "|---|---|" + "---|" * len(T_CS)]
        for (engine, law), g in ok.groupby(["engine", "law"]):
            cells = []
            for t in T_CS:
                two = []
                for cols in (["e_n_max_slow", "e_t_max_slow"], ["e_n_phasemean_max", "e_t_phasemean_max"]):
                    fit = [f for f in fr_order[:-1] if len(g[(g.t_c == t) & (g.frac == f)]) and
                           g[(g.t_c == t) & (g.frac == f)].iloc[0][cols].fillna(9).max() <= TOL_RESTITUTION]
                    two.append(fit[0] if fit else "none")
                cells.append(" / ".join(two))
            L.append(f"| {engine} | {law} | " + " | ".join(cells) + " |")
        sc = A.numerics(resolve("smoke"), "hooke", 0.03)
        c, e0 = sc.contact_coefficients(), sc.contact.restitution
        def verlet(f):
            return np.array([A.verlet_head_on(c["kn"], c["m_eff"], c["gamma_n"], 1.0, f * 0.03,
                                              A.LEAD * 0.03 + (k + 0.5) / 64 * f * 0.03)[0] for k in range(64)]) / e0 - 1
        maps = {f: verlet(f) for f in (*FRACTIONS, REF_FRAC)}
        head = [f for f, e in maps.items() if np.abs(e).max() <= TOL_RESTITUTION]
        L += ["", f"Head on alone (Hooke, the Verlet map over 64 phases, any t_c): e_n within "
              f"{100 * TOL_RESTITUTION:g}% at every phase from dt = t_c/{round(1 / head[0])} on; its phase mean is "
              f"within {100 * max(abs(e.mean()) for e in maps.values()):.2f}% at every dt of the table."]
    if len(ana):
        L += ["", "## Binary collisions head on against the analytic solution", "",
              "Hooke: e = 0.9 and t_c by construction of k_n, gamma_n; Hertz: the integration of its equation "
              "(aeolian.scene.hertz_collision) at each speed. Largest |e_n/e - 1|, the mean of e_n/e - 1 over "
              "speeds and phases, and the largest |duration/t - 1|, over speeds 1-300 (soft ones left out) and the "
              "4 phases, t_c = 0.03. `Verlet map`: the engines' own discretisation of the Hooke collision "
              "(aeolian.dem.accuracy.verlet_head_on, equal to both engines to 1e-10) over 64 phases: the range of "
              "e_n/e - 1, the analytic discretisation error of the step.", "",
              "| engine | law | dt/t_c | e_n max | e_n mean | duration max | Verlet map (Hooke) |",
              "|---|---|---|---|---|---|---|"]
        for (engine, law), g in ana[ana.t_c == 0.03].groupby(["engine", "law"]):
            for frac in fr_order:
                r = g[g.frac == frac]
                if len(r):
                    r = r.iloc[0]
                    L.append(f"| {engine} | {law} | {frac} | {_pct(r.e_n_max)} | {_pct(r.e_n_mean)} | "
                             f"{_pct(r.duration_max)} | {verlet_range(frac)} |")
    if len(stiff):
        L += ["", "## Binary collisions: the contact's softness (t_c against t_c = 0.01, both at t_c/80)", "",
              "Largest |difference| over the pairs soft in neither, `v <= 30 / all speeds` (dv_n, dv_t as above; "
              "duration in units of each run's t_c). Head on the linear law does not depend on t_c at all; oblique "
              "contacts do, as the grains slide past each other during a contact (a geometric effect of the "
              "overlap, not a numerical error).", "", "| engine | law | t_c | dv_n | dv_t | angle (deg) | duration/t_c |",
              "|---|---|---|---|---|---|---|"]
        for _, r in stiff.iterrows():
            L.append(f"| {r.engine} | {r.law} | {r.t_c:g} | {_pct(r.e_n_max_slow)} / {_pct(r.e_n_max)} | "
                     f"{_pct(r.e_t_max_slow)} / {_pct(r.e_t_max)} | {r.angle_max_slow:.2f} / {r.angle_max:.2f} | "
                     f"{_pct(r.duration_max_slow)} / {_pct(r.duration_max)} |")
    # -- splash
    if len(sp):
        L += ["", "## Splash", "",
              f"One grain at {SPLASH_SPEED:g} sqrt(g d), {SPLASH_ANGLE:g} deg below the horizontal, into the settled "
              f"smoke bed (Lx = {SPLASH_LX:g}, the same bed and {impacts} impact points for every numerics). "
              f"Ejecta: bed grains rising {A.EJECT_RISE} d above the bed's highest centre faster than "
              f"sqrt(2 g d); displaced: bed grains {A.DISPLACED} d or more from their start after 1 time unit. "
              "Each cell: mean paired difference relative to the reference's mean ± its standard error."]
        def splash_rows(g, ref_name):
            rows = []
            for t in T_CS:
                for frac in fr_order:
                    r = g[(g.t_c == t) & (g.frac == frac)]
                    if r.empty:
                        continue
                    r = r.iloc[0].to_dict()
                    cost_rel = (0.03 / 20) / (eval(frac.replace("1/", "1.0/")) * t)
                    if isinstance(r.get("failed"), str):
                        rows.append(f"| {t:g} | {frac} | {cost_rel:.2g} | failed: {r['failed'][:60]} | | | | | |")
                        continue
                    rows.append(f"| {t:g} | {frac} | {cost_rel:.2g} | " + " | ".join(
                        _pm(r, ref_name, m) for m in A.SPLASH_MEASURES)
                        + f" | {_allows(r, ref_name, 'ejecta', TOL_SPLASH)} |")
            return rows
        head = ["| t_c | dt/t_c | rel. cost | rebound speed | rebound angle | ejecta | ejecta speed | displaced | "
                f"ejecta within {100 * TOL_SPLASH:g}% |", "|---|---|---|---|---|---|---|---|---|"]
        for ref_name, title in (("stiff", "against the stiff fine reference (t_c = 0.01, dt = t_c/80)"),
                                ("own", "against the same t_c at dt = t_c/80 (the step's error alone)")):
            for (engine, law), g in sp.groupby(["engine", "law"]):
                L += ["", f"### {engine}, {law}: {title}", "", *head, *splash_rows(g, ref_name)]
        others = sorted({int(f.stem.rsplit("-n", 1)[1]) for f in raw.glob("splash-*-n*.json")} - {impacts})
        for n in others:
            spn = splash_table(raw, n)
            for ref_name, title in (("stiff", "against t_c = 0.01 at t_c/80"), ("own", "against the same t_c at t_c/80")):
                for (engine, law), g in spn.groupby(["engine", "law"]):
                    if f"{ref_name}_ejecta_diff" in g and g[f"{ref_name}_ejecta_diff"].notna().any():
                        L += ["", f"### {engine}, {law}, {n} impact points: {title}", "", *head,
                              *splash_rows(g, ref_name)]
        L += preset_rows(raw, sp, impacts)
        bedinfo = json.loads((raw / "splash-bed.json").read_text())
        before, after = sorted(probes.read_bed(Path(bedinfo["source"]) / "bed.data")), bedinfo["bed"]
        z0, z1 = np.sort([b[4] for b in before]), np.sort([b[4] for b in after])
        moved = np.array([math.hypot((n[3] - o[3] + SPLASH_LX / 2) % SPLASH_LX - SPLASH_LX / 2, n[4] - o[4])
                          for o, n in zip(before, after)])
        L += ["", f"The bed as `aeolian dem bed` writes it, settled {bedinfo['settle']:g} time units more before the "
              f"splashes (no wind, the scene's numerics): the mean of its 20 highest centres went from "
              f"{z0[-20:].mean():.3f} to {z1[-20:].mean():.3f} d, {int((moved > A.DISPLACED).sum())} of {len(moved)} "
              f"grains moved {A.DISPLACED} d or more; the largest grain speed at the end of each time unit: "
              + ", ".join(f"{v:.2g}" for v in bedinfo["max_speed_per_time_unit"]) + "."]
        ref_rows = sp[(sp.t_c == STIFF) & (sp.frac == frac_label(REF_FRAC))]
        if len(ref_rows):
            L += ["", "Reference means (t_c = 0.01, dt = t_c/80): " + "; ".join(
                f"{r.engine} {r.law}: " + ", ".join(f"{m} {r['mean_' + m]:.3g}" for m in A.SPLASH_MEASURES)
                for _, r in ref_rows.iterrows())]
        # Pareto front of cost against the splash's ejecta error and the collisions' e_n error
        L += ["", "## Pareto front (cost against error)", "",
              "Cost relative to the default numerics (1/dt); error against the stiff fine reference (t_c = 0.01, "
              "dt = t_c/80), the step's and the softness' together: |mean paired ejecta difference| + 2 standard "
              "errors (splash), the largest |dv_n|, |dv_t| at v <= 30 (collisions). Points on the front, cheapest "
              "first (a point is on it when every cheaper point has a larger error):", ""]
        for (engine, law), g in sp.groupby(["engine", "law"]):
            pts = []
            for _, r in g.iterrows():
                if isinstance(r.get("failed"), str) or r.frac == frac_label(REF_FRAC):
                    continue
                f = eval(r.frac.replace("1/", "1.0/"))
                e = abs(r.get("stiff_ejecta_rel", np.nan)) + 2 * r.get("stiff_ejecta_rel_sem", np.nan)
                pts.append(((0.03 / 20) / (f * r.t_c), e, f"t_c={r.t_c:g} {r.frac} ({(0.03 / 20) / (f * r.t_c):.2g}x, "
                                                          f"{100 * e:.0f}%)"))
            L.append(f"- splash ejecta, {engine} {law}: " + ", ".join(pareto(pts)))
    if len(errs):
        total = collision_errors(df, stiff=True)
        for (engine, law), g in total.groupby(["engine", "law"]):
            pts = []
            for _, r in g.iterrows():
                if r.t_c == STIFF and r.frac == frac_label(REF_FRAC):
                    continue
                f = eval(r.frac.replace("1/", "1.0/"))
                e = max(r.e_n_max_slow, r.e_t_max_slow)
                pts.append(((0.03 / 20) / (f * r.t_c), e, f"t_c={r.t_c:g} {r.frac} ({(0.03 / 20) / (f * r.t_c):.2g}x, "
                                                          f"{100 * e:.1f}%)"))
            L.append(f"- collisions, {engine} {law}: " + ", ".join(pareto(pts)))
    (out / "accuracy.md").write_text("\n".join(L) + "\n")
    summary = {"meta": meta, "collision_step_errors": errs.to_dict("records"),
               "collision_total_errors": collision_errors(df, stiff=True).to_dict("records") if len(df) else [],
               "collision_analytic": ana.to_dict("records"), "collision_softness": stiff.to_dict("records"),
               "splash": sp.to_dict("records"), "cost": cost.to_dict("records")}
    (out / "accuracy.json").write_text(json.dumps(summary, indent=1, default=float))
    print(f"wrote {out / 'accuracy.md'} and {out / 'accuracy.json'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "results"))
    ap.add_argument("--engines", default="lammps,liggghts")
    ap.add_argument("--laws", default="hooke,hertz")
    ap.add_argument("--impacts", type=int, default=24)
    ap.add_argument("--parts", default="collisions,splash,cost")
    ap.add_argument("--splash-t-c", default=",".join(f"{t:g}" for t in T_CS), help="t_c values of the splash runs")
    ap.add_argument("--cost-repeat", type=int, default=1, help="runs per cost point (the table: their median)")
    ap.add_argument("--tabulate", action="store_true", help="only write the tables from the cached results")
    ap.add_argument("--presets", action="store_true",
                    help="only the presets' splash rows (LAMMPS, Hooke, --impacts points), measured and written in place "
                         "into OUT/accuracy.md's presets' section; after a change of aeolian.presets")
    args = ap.parse_args()
    out = Path(args.out)
    raw = out / "accuracy"
    raw.mkdir(parents=True, exist_ok=True)
    engines, laws, parts = args.engines.split(","), args.laws.split(","), args.parts.split(",")
    t0 = time.perf_counter()
    if args.presets:
        batches = preset_batches()
        run_splash(raw, ["lammps"], ["hooke"], args.impacts, sorted({t for t, _ in batches}), batches=batches)
        top = np.sort([b[4] for b in splash_bed(raw)])[-20:].mean()
        rewrite_preset_section(out, raw, args.impacts, (
            f"These rows: commit {commit()}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, machine "
            f"{platform.node()}, `PYTHONPATH=. nice -n 10 .venv/bin/python benchmarks/bench_accuracy.py --presets "
            f"--impacts {args.impacts}`, {time.perf_counter() - t0:.0f} s; on the cached bed, the mean of its 20 "
            f"highest centres {top:.3f} d (the study's bed: below)."))
        return
    if not args.tabulate:
        if "collisions" in parts:
            run_collisions(raw, engines, laws)
        if "splash" in parts:
            run_splash(raw, engines, laws, args.impacts, [float(t) for t in args.splash_t_c.split(",")])
        if "cost" in parts:
            run_cost(raw, engines, args.cost_repeat)
    meta = {"commit": commit(), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "machine": platform.node(),
            "impacts": args.impacts, "wall": time.perf_counter() - t0}
    tabulate(out, raw, args.impacts, meta)


if __name__ == "__main__":
    sys.exit(main())
