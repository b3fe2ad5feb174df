"""Write results/report.md: every figure, each with its fitted numbers next to the paper's values.

Run by the `report` rule (Snakemake `script:`); reads the tables the analysis and the model wrote, and the DEM run
directories through their record (aeolian.dem.record): every run whose status is not ok is listed with what to do.
"""

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from aeolian.dem.record import OK, RunRecord, run_status, write_text
from aeolian.paper import REPORTED
from aeolian.scene import SOFT_OVERLAP
from analysis.observables import combine_runs

CAPTIONS = {
    "fig1": "Transport-rate collapse of the DEM runs with Eq. M1 (solid) and without midair collisions (dashed).",
    "fig2": "Minimal model, static-bed splash: collapse on V = 13 u*^(2/3).",
    "fig3": "DEM creep and dilatancy: (a) <v_x>(z) and skin depth, (b) phi(z) and focal point, (c) mu(Delta, I), "
    "(d) phi(0) against tau_g(0) with Eq. M4.",
    "fig4": "Saturated (a, Eq. M5) and undersaturated (b, Eq. M6) collapse: DEM main panels, model insets, a "
    "transition between the states (b, lower inset).",
    "figS1": "Minimal model: the two scenarios of emergence of the two steady states.",
    "figS2": "Minimal model: phase line R(phi_s).",
    "figS3": "Minimal model: stability of the salton trajectory.",
}


def fmt(value, err=None) -> str:
    if value is None or not math.isfinite(float(value)):
        return "n/a"
    text = f"{float(value):.3g}"
    if err is not None and math.isfinite(float(err)):
        text += f" ± {float(err):.2g}"
    return text


def paper(key: str) -> str:
    """The paper's reported value `key` (aeolian.paper.REPORTED) with where it stands."""
    r = REPORTED[key]
    return f"{r.value:g} ({r.where})"


def row(quantity, value, err, reference, source, note: str = "") -> str:
    """One number-table row; `note` follows the value (e.g. a fit's status)."""
    return f"| {quantity} | {fmt(value, err)}{note} | {reference} | {source} |"


def table(rows: list[str]) -> list[str]:
    return ["| quantity | this run | paper | source |", "|---|---|---|---|", *rows, ""]


def dem_numbers(files: dict[str, Path], creep_runs: list[str]) -> dict[str, list[str]]:
    """Rows of the number tables of the DEM figures, from the fits and tables of the analysis."""
    from analysis.states import (DISTINCT_FACTOR, classify_states, splash_fit_usable, splash_parameters,
                                 transporting, with_threshold)

    runs = pd.read_csv(files["runs"])
    fits = pd.read_csv(files["fit_transport"])
    splash = json.loads(files["fit_splash"].read_text())
    rheo = json.loads(files["fit_rheology"].read_text())
    focal = json.loads(files["focal"].read_text())
    out = {"fig1": [], "fig3": [], "fig4": []}
    out["fig1"] = fit_rows(fits, runs)
    creep = runs[runs["run"].isin(creep_runs)].sort_values("tau")
    if "lambda_err" not in creep:
        creep = creep.assign(lambda_err=np.nan)
    lam = combine_runs(pd.to_numeric(creep["lambda"], errors="coerce"), pd.to_numeric(creep["lambda_err"], errors="coerce"))
    if lam["consistent"]:
        lam_row = row("lambda (skin depth, weighted mean of the Fig. 3 runs)", lam["mean"], lam["err"],
                      paper("lambda"), f"runs.csv, {lam['n']} of {len(creep)} runs")
    else:  # the runs differ beyond their errors: each run's value, not a mean
        each = ", ".join(f"{fmt(v, e)} (tau = {t:g})" for t, v, e in zip(creep["tau"], creep["lambda"],
                                                                         creep["lambda_err"]))
        lam_row = (f"| lambda (skin depth; the runs differ beyond their errors, chi2/dof = {lam['chi2_dof']:.3g}) "
                   f"| {each} | {paper('lambda')} | runs.csv |")
    out["fig3"] += [
        lam_row,
        row("phi_f (focal point)", focal.get("phi_f"), focal.get("phi_f_err", focal.get("phi_f_spread")),
            paper("phi_f"), "focal.json"),
        row("z of the focal point", focal.get("z_f"), focal.get("z_f_err"), paper("z_f") + " (-lambda)",
            "focal.json"),
        row("mu(Delta, I) = A I^alpha Delta^-beta: A", rheo.get("A"), rheo.get("A_err"), "fitted (Fig. 3c)",
            "fit_rheology.json"),
        row("alpha", rheo.get("alpha"), rheo.get("alpha_err"), "fitted (Fig. 3c)", "fit_rheology.json"),
        row("beta", rheo.get("beta"), rheo.get("beta_err"), "fitted (Fig. 3c)", "fit_rheology.json"),
    ]
    for key in ("tau_Y", "phi_f", "phi_stat"):
        out["fig3"].append(row(f"{key} (Eq. M4, Fig. 3d)", splash.get(key), splash.get(f"{key}_err"), paper(key),
                               f"fit_splash.json, {splash.get('nruns', '?')} runs"))
    out["fig3"].append(f"| Eq. M4 fit status | {splash.get('status', 'ok')} | | fit_splash.json |")
    used = "fitted" if splash_fit_usable(splash) else "the paper's (fit unconstrained)"
    out["fig4"].append(f"| N_e/N_e_stat of the DEM runs | Eq. M4 with {used} parameters | | fit_splash.json |")
    states = classify_states(transporting(with_threshold(runs, fits)), splash_parameters(str(files["fit_splash"])))
    for state, where, how in (
            ("saturated", "all runs with s <~ 1e5", "Eq. M5 closer in log"),
            ("undersaturated", "some runs with s >~ 1e5", "Eq. M6 closer in log"),
            ("either", "", f"Eqs. M5 and M6 within a factor {DISTINCT_FACTOR:g}: in both panels")):
        part = states[states["state"] == state]
        out["fig4"].append(f"| DEM runs {state} | {len(part)} (s = {', '.join(f'{s:g}' for s in sorted(set(part['s'])))}) "
                           f"| {where} | runs.csv, {how} |")
    return out


def fit_rows(fits: pd.DataFrame, runs: pd.DataFrame) -> list[str]:
    """Fig. 1's rows: each Eq. M1a fit's V/s^(1/3) and tau_t, with its runs, how many of them have a steady Q, its
    chi2/dof and, when it is not ok (a parameter at its bound, an error larger than the value), its status."""
    out = []
    for _, g in fits.iterrows():
        label = (f"{g['engine']}, {g['closure']}, {g['drag']}, s={g['s']:g}, v_s={g['v_s']:g} ({int(g['nruns'])} "
                 f"runs, {_steady_runs(runs, g)} with a steady Q; chi2/dof {g.get('chi2_dof', np.nan):.3g})")
        ratio, err = g["V"] / g["s"] ** (1 / 3), g.get("V_err", np.nan) / g["s"] ** (1 / 3)
        status = str(g.get("status", OK))
        note = "" if status == OK else f" ({status})"  # a fit at a bound is no measurement: it says so
        out.append(row(f"V/s^(1/3), {label}", ratio, err, paper("V_over_s13"), "fit_transport.csv", note))
        out.append(row(f"tau_t, {label}", g["tau_t"], g.get("tau_t_err"), "fitted (Eq. M1a)", "fit_transport.csv",
                       note))
    return out


def _steady_runs(runs: pd.DataFrame, fit: pd.Series) -> int:
    """How many of the runs of one Eq. M1a fit (its s, v_s, drag law, closure, engine) have a steady Q (status ok)."""
    from analysis.states import GROUP

    keys = [k for k in GROUP if k in runs and k in fit]
    mine = runs[np.logical_and.reduce([runs[k] == fit[k] for k in keys])] if keys else runs.iloc[:0]
    return int((mine.get("Q_status", pd.Series(dtype=str)) == OK).sum())


def model_numbers(sweep_csv: Path) -> list[str]:
    """Fig. 2: V / u*^(2/3) of the static-splash saturated states against the 13 of Eq. M5's static limit."""
    model = pd.read_csv(sweep_csv)
    ok = model[(model["splash"] == "static") & (model["state"] == "saturated") & model["converged"].astype(bool)]
    ratio = (ok["V"] / ok["u_star"] ** (2 / 3)).replace([np.inf, -np.inf], np.nan).dropna()
    return [row("V/u*^(2/3), static splash, saturated", ratio.median() if len(ratio) else np.nan,
                ratio.std(ddof=1) if len(ratio) > 1 else np.nan, "13 (Fig. 2)",
                f"model/sweep.csv, median of {len(ratio)} states")]


def phase_line_numbers(csv: Path) -> list[str]:
    """Fig. S2: steady states are where the phase line R(phi_s) crosses R = 1 (two above tau_c in the paper)."""
    line = pd.read_csv(csv).sort_values("phi_s")
    r = line["R"].to_numpy(float)
    crossings = int(np.sum(np.diff(np.sign(r[np.isfinite(r)] - 1.0)) != 0))
    return [row("crossings of R = 1 (steady states)", crossings, None, "2 (Fig. S2)", "model/phase_line.csv"),
            row("max R along the line", np.nanmax(r) if len(r) else np.nan, None, "> 1 (Fig. S2)",
                "model/phase_line.csv")]


def lab_rows(runs: pd.DataFrame, lab_csv: Path) -> list[str]:
    """The DEM runs at s ~ 2000 (quartz in air) against Creyssels et al. 2009 at the same tau (their Q interpolated
    in log-log), one row per run in their tau range, with the status of the run's Q (a Q that is not steady is not
    the run's transport rate yet)."""
    from analysis.lab import creyssels_at, read_lab

    near = runs[(runs["s"] > 1500) & (runs["s"] < 2500)].copy()
    near["lab"] = creyssels_at(read_lab(lab_csv), near["tau"].to_numpy(float))
    near = near[np.isfinite(near["lab"])].sort_values(["closure", "drag", "tau"])
    lines = ["| run (closure, drag law, engine, domain) | tau | Q (DEM) | Q status | Q (Creyssels 2009) | DEM / lab |",
             "|---|---|---|---|---|---|"]
    for r in near.itertuples():
        err = getattr(r, "Q_err", float("nan"))
        lines.append(f"| {r.closure}, {r.drag}, {r.engine}, {getattr(r, 'domain', '')} | {r.tau:g} | {fmt(r.Q, err)} "
                     f"| {getattr(r, 'Q_status', '?')} | {r.lab:.3g} | {fmt(r.Q / r.lab, err / r.lab)} |")
    return lines + [""] if len(near) else []


def budget_lines(rundirs: list[str]) -> list[str]:
    """The momentum budget of the DEM runs (summary.json `budget`): drag on the grains plus the fluid stress left at
    the bottom of the wind against tau, and the drag alone, over each run's window."""
    rows = []
    for d in rundirs:
        b = RunRecord(d).read_summary().get("budget")
        if b and "residual" in b:
            rows.append((Path(d).name, b["residual"]["mean"], b["residual"]["err"], b["drag_fx"]["mean"] / b["tau"]))
    if not rows:
        return []
    worst = max(rows, key=lambda r: abs(r[1]))
    most = max(rows, key=lambda r: r[3])
    return ["", f"Momentum budget of the {len(rows)} DEM runs (drag + tau_f at the wind's bottom = tau in steady "
            f"state): the largest residual |drag + tau_f - tau|/tau is {abs(worst[1]):.3g} ± {worst[2]:.2g} "
            f"(`{worst[0]}`), the largest drag/tau {most[3]:.3g} (`{most[0]}`).", ""]


def run_status_lines(rundirs: list[str]) -> list[str]:
    """Lines of the report on the DEM runs' own statuses (aeolian.dem.record): every run whose status is not ok
    (window empty, too few samples, not steady) with its message, and every run's warnings (top contact, profile
    window before the steady state, a bed that moves over the window)."""
    bad, warned = [], []
    for d in rundirs:
        record = RunRecord(d)
        summary = record.read_summary()
        if not summary:
            bad.append(f"- `{record.path.name}`: no summary.json")
            continue
        status, message = run_status(summary)
        if status != OK:
            bad.append(f"- `{record.path.name}`: **{status}**: {message}")
        analysis = record.path / "analysis.json"
        ana = json.loads(analysis.read_text()) if analysis.exists() else {}
        source = ana.get("profile_source", "")
        if ana.get("bed_steady") is False:  # the analysis' drift test on the bed level (analysis.observables)
            warned.append(f"- `{record.path.name}`: bed not steady over the window: {ana.get('bed_drift', '')}")
        for w in summary.get("warnings", []):
            if w.startswith("profile window") and "steady window" in source:
                w += f" (the analysis used the {source.split(', ', 1)[-1]}: resolved)"
            warned.append(f"- `{record.path.name}`: {w}")
    lines = []
    if bad:
        lines += ["", f"DEM runs whose status is not ok ({len(bad)} of {len(rundirs)}): their means are reported with "
                  "that status, and should not be read as steady-state values.", "", *bad]
    else:
        lines += ["", f"Every DEM run ({len(rundirs)}) has a steady Q with its error (status ok)."]
    if warned:
        lines += ["", "Warnings of the DEM runs:", "", *warned]
    return [*lines, ""]


def calibration_lines(path: Path) -> list[str]:
    """How far single-run errors can be trusted: the quoted errors of one run against the scatter of the same
    observable over independent seeds (benchmarks/calibrate_errors.py, docs/validation.md), as measured."""
    if not path.exists():
        return []
    cal = json.loads(path.read_text())
    rows = [f"| {r['observable']} | {r['runs']} | {fmt(r['scatter'])} | {fmt(r['quoted_rms'])} | "
            f"{fmt(r.get('error_factor'))} |" for r in cal["table"]]
    runs, analysed = cal.get("runs_commit", cal.get("commit")), cal.get("analysis_commit", cal.get("commit"))
    how = cal.get("runs_command", cal["command"])
    if how != cal["command"]:
        how = f"{how}`, analysed again with `{cal['command']}"
    return ["", f"Errors of single runs (block bootstrap over time) against the scatter over {cal['table'][0]['runs']} "
            f"seeds of one scene (the smoke scene over 600 time units, runs at commit {runs}, analysed at {analysed}: "
            f"`{how}`; docs/validation.md, \"Error bars against seed scatter\"). The error factor, "
            "1/sqrt(chi2/dof) of the seeds about their weighted mean with their own errors, is 1 for true errors; "
            "below 1 a single run's error understates how much another seed differs, above 1 it overstates it "
            "(eight seeds: each factor uncertain by ~25%).", "",
            "| observable | seeds | seed scatter | quoted error (rms) | error factor |", "|---|---|---|---|---|",
            *rows, ""]


def main(sm) -> None:
    figures = sorted({Path(f).stem for f in sm.input.figures})
    numbers = {"fig2": model_numbers(Path(sm.input.model)), "figS2": phase_line_numbers(Path(sm.input.phase_line))}
    if sm.input.dem:
        files = {Path(f).stem: Path(f) for f in sm.input.dem}
        numbers.update(dem_numbers(files, list(sm.params.creep_runs)))
    lines = [f"# aeolian results: config `{sm.params.name}`", ""]
    for stem in figures:
        png = Path(f"figures/{stem}.png")
        lines += [f"## {stem}", "", CAPTIONS.get(stem, ""), "", f"![{stem}]({png}) ([pdf](figures/{stem}.pdf))", ""]
        if stem in numbers:
            lines += table(numbers[stem])
        if stem == "fig1" and sm.input.dem:
            rows = lab_rows(pd.read_csv([f for f in sm.input.dem if f.endswith("runs.csv")][0]), Path(sm.input.lab))
            if rows:
                lines += ["DEM at s ~ 2000 against the laboratory (Creyssels et al. 2009, s = 2022; each run one "
                          "seed, its Q over its steady window):", "", *rows]
    if sm.input.dem:
        runs = pd.read_csv([f for f in sm.input.dem if f.endswith("runs.csv")][0])
        lines += [f"DEM runs: {len(runs)} (table `dem/runs.csv`)."]
        lines += run_status_lines(list(sm.params.rundirs))
        lines += budget_lines(list(sm.params.rundirs))
        lines += calibration_lines(Path(sm.input.calibration))
        if "head_on_overlap" in runs:  # the runs' summaries warned: contacts too soft for their fastest grains
            soft = runs[runs["head_on_overlap"] > SOFT_OVERLAP]
            if len(soft):
                lines += ["", f"Soft contacts in {len(soft)} run(s): their fastest grains would overlap a grain met "
                          f"head on by more than {SOFT_OVERLAP} d, i.e. pass through it (lower contact.t_c for them): "
                          + ", ".join(f"{r.run} (v_max {r.v_max:.3g}, {r.head_on_overlap:.2g} d at t_c = {r.t_c:g})"
                                      for r in soft.itertuples()) + "."]
    else:
        lines += ["No DEM in this config (dem.enabled: false): Fig. 1, 3, 4 not drawn."]
    lines += [f"Minimal-model sweep: {len(pd.read_csv(sm.input.model))} rows (table `model/sweep.csv`).", ""]
    out = Path(sm.output[0])
    write_text(out, "\n".join(lines))
    Path(sm.log[0]).write_text(f"report written: {out}\n")


if __name__ == "__main__" and "snakemake" in globals():
    main(snakemake)  # noqa: F821
