"""One DEM run directory -> its observables (Q with error, bed surface, phi(0), tau_g(0), skin depth), and many
runs -> one table. Reads what ``aeolian dem run`` writes: summary.json, scene.yaml, series.csv, profiles.csv
(in-situ, :mod:`aeolian.profiles` columns) and, when there is no in-situ profile, dumps/atoms.*.dump (+ contacts)."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pandas as pd

from aeolian.stats import mean_error

from .bed import bed_surface, skin_depth, steady_state_start, value_at, with_bed_frame


def write_atomic(path: str | os.PathLike, text: str) -> None:
    """Write through a temporary name and rename, so a crash never leaves a complete-looking file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_table(df: pd.DataFrame, path: str | os.PathLike) -> None:
    """Write `df` as Parquet (suffix .parquet, through pyarrow) or CSV (any other suffix), through a temporary name:
    a crash leaves no partial file under the final name."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    if path.suffix == ".parquet":
        df.to_parquet(tmp, index=False)
    else:
        df.to_csv(tmp, index=False)
    os.replace(tmp, path)


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o)}")


def dumps_json(d: dict) -> str:
    """JSON with NaN written as null (strict JSON readers refuse NaN)."""
    def clean(x):
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if isinstance(x, (float, np.floating)) and not math.isfinite(float(x)):
            return None
        return x
    return json.dumps(clean(json.loads(json.dumps(d, default=_json_default))), indent=2)


def run_parameters(rundir: Path, summary: dict) -> dict:
    """s, v_s, tau, drag, closure, engine, initial, ... of a run (natural units), from its summary or scene.yaml."""
    scene = summary.get("scene")
    if scene is None and (rundir / "scene.yaml").exists():
        import yaml
        scene = yaml.safe_load((rundir / "scene.yaml").read_text())
    scene = scene or {}
    fluid = scene.get("fluid", {})
    drag = fluid.get("drag_law")
    out = {
        "run": rundir.name, "engine": summary.get("engine"), "s": fluid.get("s"), "v_s": fluid.get("v_s"),
        "tau": summary.get("tau", fluid.get("tau")),
        "drag": drag if isinstance(drag, str) or drag is None else "user" + json.dumps(drag),
        "closure": scene.get("wind", {}).get("closure"), "initial": scene.get("initial", {}).get("condition"),
        "domain": scene.get("domain", {}).get("kind"), "Lx": scene.get("domain", {}).get("Lx"),
        "Ly": scene.get("domain", {}).get("Ly"),
        "n_grains": summary.get("n_grains"), "t_end": summary.get("t_end"),
        "t_c": scene.get("contact", {}).get("t_c"), "v_max": summary.get("v_max"),
        "head_on_overlap": summary.get("head_on_overlap"),
        # LAMMPS' contact form (its lever moves Q by ~9%, docs/dem.md); runs from before the choice were legacy
        "lammps_pair": summary.get("lammps_pair", "legacy") if summary.get("engine") == "lammps" else None,
    }
    return out


def _series(rundir: Path) -> pd.DataFrame | None:
    for name in ("series.csv", "timeseries.csv"):
        if (rundir / name).exists():
            df = pd.read_csv(rundir / name)
            if "t" not in df or "Q" not in df:
                raise ValueError(f"{rundir / name}: needs columns t and Q (has {list(df.columns)})")
            return df
    return None


def summarize_run(rundir: str | os.PathLike, start_fraction: float | None = None, dz: float = 0.1,
                  skin_window: tuple[float, float] = (-3.0, -0.25)) -> tuple[dict, pd.DataFrame | None]:
    """Observables of one run directory and its profile in bed coordinates (z = 0 at the Eq. S10 surface).

    Steady state: from ``start_fraction`` of the run's duration if given, else by the MSER-5 rule on Q(t).
    Returns (summary dict, profile DataFrame or None).
    """
    rundir = Path(rundir)
    if not rundir.is_dir():
        raise FileNotFoundError(f"run directory {rundir} does not exist")
    if start_fraction is not None and not (0 <= start_fraction < 1):
        raise ValueError(f"--start-fraction {start_fraction}: give a fraction of the run in [0, 1), e.g. 0.5")
    summary = json.loads((rundir / "summary.json").read_text()) if (rundir / "summary.json").exists() else {}
    if not summary and not (rundir / "DONE").exists():
        report = ["run has no summary.json (not finished?): using what is there"]
    else:
        report = []
    out = run_parameters(rundir, summary)
    series = _series(rundir)
    t_start = None
    if series is not None and len(series):
        t = series["t"].to_numpy(float)
        if start_fraction is not None:
            t_start = t[0] + start_fraction * (t[-1] - t[0])
            i0 = int(np.searchsorted(t, t_start))
            out["steady_rule"] = f"t >= {start_fraction} of the run"
        else:
            i0 = steady_state_start(series["Q"].to_numpy(float))
            t_start = float(t[i0])
            out["steady_rule"] = "MSER-5"
        steady = series.iloc[i0:]
        q = steady["Q"].to_numpy(float)  # Eq. S5 time series; the run summary's estimator (aeolian.stats)
        q_mean, q_err, q_tau = mean_error(q, float(np.median(np.diff(t))) if t.size > 1 else float("nan"))
        out.update(t_start=float(t_start), Q=q_mean, Q_err=q_err, Q_tau=q_tau, Q_samples=int(q.size),
                   Q_source="series")
        if "tau_f_surface" in steady and out["tau"] is not None:
            out["taug_zb_series"] = float(out["tau"] - steady["tau_f_surface"].mean())
        if "z_b" in steady:
            out["z_b_series"] = float(steady["z_b"].mean())
    else:
        report.append("no series.csv: Q from the profile (no time-series error)")
    prof, src = _profile(rundir, dz, t_start, summary, report)
    bed = None
    if prof is not None:
        out["profile_source"] = src
        if "Q" not in out:
            out.update(Q=float((prof["q"] * (prof["z_hi"] - prof["z_lo"])).sum()), Q_err=float("nan"),
                       Q_source="profile")  # Eq. S5
        try:
            zb = bed_surface(prof)  # Eq. S10
        except ValueError as exc:
            report.append(f"no bed surface: {exc}")
            zb = float("nan")
        out["z_bed"] = out["z_surface"] = zb
        if math.isfinite(zb):
            bed = with_bed_frame(prof, zb)
            out["phi0"] = value_at(bed, "phi", 0.0)
            tg0 = value_at(bed, "tg", 0.0) if bed["tg"].notna().any() else float("nan")
            if math.isfinite(tg0):
                out["taug0"], out["taug0_source"] = tg0, "profile: tau_g^k + tau_g^c at z = 0 (Eqs. S6, S8)"
            elif "taug_zb_series" in out:
                out["taug0"], out["taug0_source"] = out["taug_zb_series"], "series: tau - tau_f at the runner's z_b"
            else:
                out["taug0"] = float("nan")
            out["vx0"] = value_at(bed, "vx", 0.0)
            try:
                sk = skin_depth(bed, *skin_window)
                out.update(**{"lambda": sk["lambda"], "lambda_err": sk["lambda_err"], "skin_points": sk["npoints"]})
                out["phi_at_minus_lambda"] = value_at(bed, "phi", -sk["lambda"])
            except (ValueError, RuntimeError) as exc:
                report.append(f"no skin depth: {exc}")
                out.update(**{"lambda": float("nan"), "lambda_err": float("nan")})
    else:
        report.append("no profile (neither profiles.csv nor dumps): no z_bed, phi0, lambda")
    for k in ("z_bed", "z_surface", "phi0", "taug0", "vx0", "lambda", "lambda_err", "phi_at_minus_lambda"):
        out.setdefault(k, float("nan"))  # every summary has the same keys: a table across runs has every column
    if not math.isfinite(out["taug0"]) and "taug_zb_series" in out:
        out["taug0"], out["taug0_source"] = out["taug_zb_series"], "series: tau - tau_f at the runner's z_b"
    out["report"] = report
    return out, bed


def _profile(rundir: Path, dz: float, t_start, summary: dict, report: list) -> tuple[pd.DataFrame | None, str]:
    if (rundir / "profiles.csv").exists():
        return pd.read_csv(rundir / "profiles.csv"), "in-situ profiles.csv"
    dumps = rundir / "dumps"
    atoms = sorted(dumps.glob("atoms.*")) if dumps.is_dir() else []
    if not atoms:
        return None, ""
    from .profiles import ProfileAnalysis
    from .readers import ContactReader, open_dump

    reader = open_dump([str(p) for p in atoms])
    contacts = sorted(dumps.glob("contacts.*"))
    creader = ContactReader([str(p) for p in contacts]) if contacts else None
    tmin = None
    if t_start is not None:
        scene = summary.get("scene", {})
        dt = scene.get("time", {}).get("dt")
        if dt == "auto":  # the scene's rule: t_c / 20
            dt = float(scene.get("contact", {}).get("t_c", float("nan"))) / 20.0
        if dt and math.isfinite(float(dt)):
            tmin = int(round(t_start / float(dt)))
    dom = summary.get("scene", {}).get("domain", {})
    area = float(dom["Lx"]) * float(dom["Ly"]) if "Lx" in dom and "Ly" in dom else None  # the runner's Delta_x Delta_y
    ana = ProfileAnalysis(reader, dz, contacts=creader, area=area).run(tmin=tmin)
    report.extend(ana.results.report)
    return ana.results.profiles, f"dumps ({ana.n_frames} frames)"


def collect(paths: list[str]) -> pd.DataFrame:
    """One row per run summary (scalar entries; nested and list entries dropped)."""
    rows = []
    for p in paths:
        d = json.loads(Path(p).read_text())
        rows.append({k: v for k, v in d.items() if v is None or isinstance(v, (int, float, str, bool))})
    if not rows:
        raise ValueError("collect: give at least one SUMMARY.json")
    return pd.DataFrame(rows)
