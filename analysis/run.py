"""One DEM run directory -> its observables (Q with error, bed surface, phi(0), tau_g(0), skin depth), and many
runs -> one table. Reads a run directory only through :mod:`aeolian.dem.record` (summary.json, scene.yaml,
series.csv, profiles.csv) and, when there is no in-situ profile, dumps/atoms.*.dump (+ contacts). The series means
take the record's steady window and statistics, so Q here is the run summary's Q."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pandas as pd

from aeolian import paper
from aeolian.dem import record as rec
from aeolian.dem.record import RunRecord, to_json, write_table
from aeolian.dem.record import write_text as write_atomic

from .bed import SKIN_WINDOW, with_bed_frame
from .observables import TAIL_FRACTION, bed_observables, read_blocks

#: time blocks a steady window must hold for the bed observables to be taken over it alone (a block bootstrap
#: over fewer resamples too few independent pieces to give an error)
MIN_STEADY_BLOCKS = 6

__all__ = ["collect", "dumps_json", "run_parameters", "summarize_run", "write_atomic", "write_table"]


def dumps_json(d: dict) -> str:
    """Strict JSON with NaN written as null (:func:`aeolian.dem.record.to_json`)."""
    return to_json(d)


def run_parameters(rundir: Path, summary: dict) -> dict:
    """s, v_s, tau, drag, closure, engine, initial, ... of a run (natural units), from its summary or scene.yaml."""
    scene = RunRecord(rundir).read_scene()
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


def summarize_run(rundir: str | os.PathLike, start_fraction: float | None = None, dz: float = 0.1,
                  skin_window: tuple[float, float] = SKIN_WINDOW) -> tuple[dict, pd.DataFrame | None]:
    """Observables of one run directory and its profile in bed coordinates (z = 0 at the Eq. S10 surface).

    Steady state: the record's rule (:func:`aeolian.dem.record.steady_window`, MSER-5 on Q(t)), or from
    ``start_fraction`` of the run's duration if given (the window's ``rule`` says so). The series means (``Q``,
    ``taug_zb_series``, ``z_b_series``) are :func:`aeolian.dem.record.estimate` dicts: mean, err, tau_int, t_start,
    t_end, n, status. Returns (summary dict, profile DataFrame or None).
    """
    record = RunRecord(rundir)
    rundir = record.path
    if not rundir.is_dir():
        raise FileNotFoundError(f"run directory {rundir} does not exist")
    if start_fraction is not None and not (0 <= start_fraction < 1):
        raise ValueError(f"--start-fraction {start_fraction}: give a fraction of the run in [0, 1), e.g. 0.5")
    summary = record.read_summary()
    report = [] if summary or record.is_complete() else ["run has no summary.json (not finished?): using what is there"]
    out = run_parameters(rundir, summary)
    series = record.read_series()
    t_start = None
    if series is not None and len(series):
        if start_fraction is not None:
            t = series["t"].to_numpy(float)
            window = rec.steady_window(series, t[0] + start_fraction * (t[-1] - t[0]),
                                       f"t >= {start_fraction:g} of the run (--start-fraction, not the record's "
                                       "steady-state rule)")
        else:
            window = rec.steady_window(series)
        stats = rec.series_statistics(series, out["tau"] or float("nan"), window)
        t_start = window.t_start
        out.update(window=stats["window"], Q=stats["Q"], Q_source="series", steady_rule=window.rule)
        rows = window.select(series)
        if "tau_f_surface" in rows and out["tau"] is not None:
            out["taug_zb_series"] = rec.estimate(rows["t"], out["tau"] - rows["tau_f_surface"].to_numpy(float))
        if "z_b" in rows:
            out["z_b_series"] = rec.estimate(rows["t"], rows["z_b"])
        tail = rows[rows["t"] >= window.t_end - TAIL_FRACTION * (window.t_end - window.t_start)]
        out["Q_tail"] = rec.estimate(tail["t"], tail["Q"])  # did the transport die out in the window?
        if stats["Q"]["status"] != rec.OK:
            report.append(f"Q: {stats['Q']['status']} over {window.rule}")
    else:
        report.append("no series.csv: Q from the profile (no time-series error)")
    if summary.get("profiles"):
        out["profile_window"] = summary["profiles"]
    prof, src = _profile(rundir, dz, t_start, summary, report)
    bed = None
    if prof is not None:
        if "Q" not in out:
            nan = float("nan")
            out.update(Q={"mean": paper.transport_rate(prof["q"], prof["z_hi"] - prof["z_lo"]), "err": nan,  # Eq. S5
                          "tau_int": nan, "t_start": nan, "t_end": nan, "n": 0, "status": rec.WINDOW_EMPTY},
                       Q_source="profile")
        blocks = read_blocks(rundir / "profile_blocks.csv")
        if blocks is not None and t_start is not None and math.isfinite(t_start):
            # Bed observables over the record's steady window only: blocks of the spin-up (an eroding or still
            # packing bed) would shift the values and inflate their bootstrap errors.
            steady = blocks.since(t_start) if blocks.t_lo[-1] >= t_start else None
            if steady is not None and len(steady) >= MIN_STEADY_BLOCKS:
                if len(steady) < len(blocks):
                    prof = steady.profile()
                    src += f", {len(steady)} of {len(blocks)} time blocks (t >= {steady.t_lo[0]:g}, steady window)"
                blocks = steady
            else:
                report.append(f"fewer than {MIN_STEADY_BLOCKS} profile time blocks in the steady window (t >= "
                              f"{t_start:g}): bed observables over all {len(blocks)} blocks, spin-up included")
        try:
            out.update(bed_observables(prof, blocks, skin_window=skin_window,
                                       tau_int=out.get("Q", {}).get("tau_int", math.nan)))
            bed = with_bed_frame(prof, out["z_bed"])
            if out.get("bed_steady") is False:
                report.append(f"bed not steady: {out['bed_drift']}; the bed observables are means over a moving "
                              f"bed (a longer run, or a later outputs.profiles.start)")
        except ValueError as exc:
            report.append(f"no bed surface: {exc}")
        out["profile_source"] = src
        out["z_surface"] = out.get("z_bed", float("nan"))
    else:
        report.append("no profile (neither profiles.csv nor dumps): no z_bed, phi0, lambda")
    for k in ("z_bed", "z_bed_err", "z_surface", "phi0", "phi0_err", "taug0", "taug0_err", "vx0", "lambda",
              "lambda_err"):
        out.setdefault(k, float("nan"))  # every summary has the same keys: a table across runs has every column
    out["report"] = report
    return out, bed


def _profile(rundir: Path, dz: float, t_start, summary: dict, report: list) -> tuple[pd.DataFrame | None, str]:
    record = RunRecord(rundir)
    prof = record.read_profiles()
    if prof is not None:
        return prof, "in-situ profiles.csv"
    dumps = record.dumps_dir
    atoms = sorted(dumps.glob("atoms.*")) if dumps.is_dir() else []
    if not atoms:
        return None, ""
    from .profiles import ProfileAnalysis
    from .readers import ContactReader, open_dump

    reader = open_dump([str(p) for p in atoms])
    contacts = sorted(dumps.glob("contacts.*"))
    creader = ContactReader([str(p) for p in contacts]) if contacts else None
    tmin = None
    if t_start is not None and math.isfinite(t_start):
        scene = record.read_scene()
        dt = scene.get("time", {}).get("dt")
        if dt == "auto":  # the scene's rule: t_c / 20
            dt = float(scene.get("contact", {}).get("t_c", float("nan"))) / 20.0
        if dt and math.isfinite(float(dt)):
            tmin = int(round(t_start / float(dt)))
    dom = record.read_scene().get("domain", {})
    area = float(dom["Lx"]) * float(dom["Ly"]) if "Lx" in dom and "Ly" in dom else None  # the runner's Delta_x Delta_y
    ana = ProfileAnalysis(reader, dz, contacts=creader, area=area).run(tmin=tmin)
    report.extend(ana.results.report)
    return ana.results.profiles, f"dumps ({ana.n_frames} frames)"


def collect(paths: list[str]) -> pd.DataFrame:
    """One row per run summary: its scalar entries, and of each series mean (an :func:`aeolian.dem.record.estimate`
    dict under key K) the columns K (the mean), K_err, K_tau_int, K_t_start, K_t_end, K_n and K_status; other
    nested and list entries are dropped."""
    rows = []
    for p in paths:
        d = json.loads(Path(p).read_text())
        row = {}
        for k, v in d.items():
            if isinstance(v, dict) and "mean" in v and "status" in v:
                row[k] = v["mean"]
                row.update({f"{k}_{f}": v.get(f) for f in ("err", "tau_int", "t_start", "t_end", "n", "status")})
            elif v is None or isinstance(v, (int, float, str, bool)):
                row[k] = v
        rows.append(row)
    if not rows:
        raise ValueError("collect: give at least one SUMMARY.json")
    return pd.DataFrame(rows)
