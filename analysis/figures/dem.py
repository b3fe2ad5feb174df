"""DEM figures of the paper: Fig. 1 (transport-rate collapse, Eq. M1), Fig. 3 (creep, dilatancy, mu(Delta, I),
Eq. M4) and Fig. 4 (saturated and undersaturated collapse, Eqs. M5 and M6, with the minimal-model insets).

Every number drawn comes from a table the analysis or the model wrote (runs.csv, fit_*.csv/json, profile CSVs, the
model sweep), joined into the figure's table by :mod:`analysis.states` (thresholds, sustained transport, the state
of each run); only the paper's lines (Eqs. M1, M4-M6, with the paper's constants and reported values,
aeolian.paper) are computed here.

    python -m analysis.figures.dem fig1 --runs runs.csv --fits fit_transport.csv --out results/figures/fig1
writes fig1.png and fig1.pdf (STEM.png, STEM.pdf), each through a temporary name renamed at the end.
Natural units throughout (grain diameter, grain density, buoyancy-reduced gravity).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import NullFormatter  # noqa: E402

from aeolian import paper  # noqa: E402
from analysis.figures.model import save  # noqa: E402
from analysis.fits import sustained_transport  # noqa: E402
from analysis.observables import combine_runs  # noqa: E402
from analysis.states import (classify_states, normalise_runs, splash_fit_usable, splash_parameters,  # noqa: E402
                             transporting, with_threshold)

# Symbols: closure -> marker (Fig. 1: dots/circles for the mixing-length closure, squares for fully rough);
# engine -> edge colour (Fig. 4b: black for LAMMPS runs, green for LIGGGHTS runs); fill colour -> s.
MARKERS = {"mixing_length": "o", "fully_rough": "s"}
EDGES = {"lammps": "black", "liggghts": "tab:green"}
CLOSURE_LABEL = {"mixing_length": "mixing length (Eq. S2)", "fully_rough": "fully rough (Eq. M2c)"}


# ---------------------------------------------------------------- tables


def column(table: pd.DataFrame, *names: str) -> pd.Series:
    """The first of `names` present in `table` (tables from different writers spell some columns differently)."""
    for name in names:
        if name in table.columns:
            return pd.to_numeric(table[name], errors="coerce")
    raise ValueError(f"table has none of the columns {names}; it has {list(table.columns)}")


# ---------------------------------------------------------------- drawing helpers


def paper_lines(ax, x_range, label_suffix="") -> None:
    """Eq. M1a in collapsed form: y = x (1 + 7.6 x) (solid) and y = x without midair collisions (dashed)."""
    x = np.logspace(np.log10(x_range[0]), np.log10(x_range[1]), 200)
    ax.plot(x, paper.transport_law(x, 0.0, 1.0), "k-", lw=1.2, label=f"Eq. M1 {label_suffix}".strip(), zorder=1)
    ax.plot(x, x, "k--", lw=1.0, label="no midair collisions", zorder=1)


def dem_scatter(ax, table: pd.DataFrame, x, y, norm, cmap="viridis", open_symbols=False) -> None:
    """DEM points: marker = closure, edge = engine, fill = s (open symbols: no fill)."""
    for (closure, engine), part in table.groupby(["closure", "engine"]):
        colors = cmap_colors(part["s"], norm, cmap)
        ax.scatter(x[part.index], y[part.index], marker=MARKERS.get(closure, "^"),
                   facecolors="none" if open_symbols else colors, edgecolors=EDGES.get(engine, "gray"),
                   s=42, lw=1.2, zorder=3)


def cmap_colors(values, norm, cmap):
    return plt.get_cmap(cmap)(norm(np.asarray(values, float)))


def dem_legend_handles(table: pd.DataFrame, open_symbols=False) -> list[Line2D]:
    handles = []
    for (closure, engine), _ in table.groupby(["closure", "engine"]):
        handles.append(Line2D([], [], ls="none", marker=MARKERS.get(closure, "^"), mec=EDGES.get(engine, "gray"),
                              mfc="none" if open_symbols else "0.7", ms=7,
                              label=f"DEM {engine}, {CLOSURE_LABEL.get(closure, closure)}"))
    return handles


def s_norm(*tables) -> LogNorm:
    s = np.concatenate([np.asarray(t["s"], float) for t in tables if len(t)])
    lo, hi = float(np.nanmin(s)), float(np.nanmax(s))
    return LogNorm(vmin=lo / 1.5, vmax=hi * 1.5)


def colorbar(fig, ax, norm, cmap="viridis", label="$s$") -> None:
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax, label=label, pad=0.01)


def positive_range(*arrays, pad=1.5) -> tuple[float, float]:
    values = np.concatenate([np.asarray(a, float) for a in arrays])
    values = values[np.isfinite(values) & (values > 0)]
    if not len(values):
        return 1e-3, 1.0
    return float(values.min()) / pad, float(values.max()) * pad


# ---------------------------------------------------------------- Fig. 1


def lab_scatter(ax, lab: pd.DataFrame, y) -> list[Line2D]:
    """The laboratory points (analysis.lab), one grey marker per source, and their legend handles."""
    from analysis.lab import MARKERS as LAB_MARKERS

    handles = []
    for source, part in lab.groupby("source", sort=False):
        marker = LAB_MARKERS.get(source, "P")
        ax.scatter(part["excess"], y[part.index], marker=marker, facecolors="0.35", edgecolors="k", s=28, lw=0.6,
                   zorder=2.5)
        handles.append(Line2D([], [], ls="none", marker=marker, mfc="0.35", mec="k", ms=6,
                              label=f"lab: {part['label'].iloc[0]}"))
    return handles


def fig1(runs_csv: str, fits_csv: str, stem: str, lab_csv: str | None = None) -> list[Path]:
    """Q / (1.6 s^(1/3)) against tau - tau_t for every DEM run with a fitted tau_t and, from `lab_csv`, the
    laboratory points (each source's own Eq. M1a threshold, analysis.lab); Eq. M1 solid, no midair dashed."""
    runs = with_threshold(pd.read_csv(runs_csv), pd.read_csv(fits_csv))
    runs = transporting(runs)
    if runs.empty:
        raise ValueError(f"{runs_csv}: no run with a fitted tau_t and tau > tau_t; Fig. 1 needs >= 2 tau per group")
    x = runs["excess"]
    V = paper.transport_velocity(runs["s"])  # Eq. M1b
    y = runs["Q"] / V
    fig, ax = plt.subplots(figsize=(5.6, 4.4), layout="constrained")
    norm = s_norm(runs)
    if "Q_err" in runs.columns:
        ax.errorbar(x, y, yerr=runs["Q_err"] / V, fmt="none", ecolor="0.6", lw=0.8,
                    zorder=2)
    dem_scatter(ax, runs, x, y, norm)
    lab_handles, xs = [], [x]
    if lab_csv:
        from analysis.lab import read_lab, with_lab_thresholds

        lab = with_lab_thresholds(read_lab(lab_csv))
        lab_handles = lab_scatter(ax, lab, lab["Q"] / paper.transport_velocity(lab["s"]))  # Eq. M1b
        xs.append(lab["excess"])
    paper_lines(ax, positive_range(*xs))
    ax.set(xscale="log", yscale="log", xlabel=r"$\tau-\tau_t$", ylabel=rf"$Q/({paper.V_COEF:g}\,s^{{1/3}})$",
           title="Fig. 1: DEM and laboratory transport rates, Eq. M1")
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + dem_legend_handles(runs) + lab_handles, fontsize=7, loc="upper left")
    colorbar(fig, ax, norm)
    return save(fig, stem)


# ---------------------------------------------------------------- Fig. 3


def fig3(runs_csv: str, analyses: list[str], profiles: list[str], splash_json: str, rheology_json: str,
         focal_json: str, stem: str) -> list[Path]:
    """(a) <v_x>(z < 0) with exp(z/lambda); (b) phi(z) with the focal point; (c) mu(Delta, I); (d) Eq. M4.

    analyses/profiles: analysis.json and profile_bed.csv (z = 0 at the Eq. S10 surface) of the Fig. 3 runs.
    """
    splash = json.loads(Path(splash_json).read_text())  # drawn as fitted, flagged when unconstrained
    rheo = json.loads(Path(rheology_json).read_text())
    focal = json.loads(Path(focal_json).read_text())
    creep = sorted((_creep_run(a, p) for a, p in zip(analyses, profiles)), key=lambda r: r["tau"])
    norm = LogNorm(vmin=min(r["tau"] for r in creep) / 1.3, vmax=max(r["tau"] for r in creep) * 1.3)
    cmap = "plasma"
    fig, axes = plt.subplots(2, 2, figsize=(10, 8), layout="constrained")
    ax_a, ax_b, ax_c, ax_d = axes.ravel()
    for run in creep:
        color = cmap_colors([run["tau"]], norm, cmap)[0]
        prof = run["profile"]
        bed = prof[(prof["z"] < 0) & (prof["z"] > -6) & (prof["vx"] > 0)]
        ax_a.plot(bed["z"], bed["vx"], "-", color=color, label=rf"$\tau={run['tau']:.3g}$")
        if np.isfinite(run["lambda"]) and np.isfinite(run["vx0"]):
            z = np.linspace(max(bed["z"].min(), -4), 0, 50)
            ax_a.plot(z, run["vx0"] * np.exp(z / run["lambda"]), "--", color=color, lw=0.9)  # creep: exp(z/lambda)
        ax_b.plot(prof["phi"], prof["z"], "-", color=color)
        above = prof[(prof["z"] > 0.5) & (prof["z"] < 4) & (prof["phi"] > 0)]
        if len(above) >= 3:  # exponential extrapolation of phi(z > 0) towards the bed (dashed, as in the caption)
            slope, icpt = np.polyfit(above["z"], np.log(above["phi"]), 1)
            z = np.linspace(-2, above["z"].max(), 50)
            ax_b.plot(np.minimum(np.exp(icpt + slope * z), paper.PHI_BED), z, "--", color=color, lw=0.9)
    lam = combine_runs([r["lambda"] for r in creep], [r["lambda_err"] for r in creep])
    if lam["consistent"]:
        lam_text = rf"$\lambda$ = {lam['mean']:.2f} $\pm$ {lam['err']:.2f}"
    else:  # the runs' skin depths differ beyond their errors: a mean would hide how lambda moves with tau
        lam_text = rf"$\lambda$ = {lam['lo']:.2f}-{lam['hi']:.2f}"
    ax_a.set(yscale="log", xlabel="$z$ (bed surface $z=0$, Eq. S10)", ylabel=r"$\langle v_x\rangle$",
             title=rf"(a) creep: {lam_text} (paper {paper.REPORTED['lambda'].value:g})")
    ax_a.legend(fontsize=7, title="DEM (lammps, mixing length)", title_fontsize=7)
    ax_b.errorbar([focal["phi_f"]], [focal["z_f"]], xerr=[focal.get("phi_f_err") or 0], yerr=[focal.get("z_f_err") or 0],
                  fmt="k*", ms=12, label=rf"focal point $\varphi_f$={focal['phi_f']:.3g} at $z$={focal['z_f']:.2f} "
                  rf"(paper {paper.REPORTED['phi_f'].value:g}, $-\lambda$)")
    ax_b.axhline(0, color="0.5", lw=0.6)
    ax_b.set(xscale="log", xlim=(1e-4, 1), ylim=(-4, 6), xlabel=r"$\varphi$", ylabel="$z$",
             title=r"(b) dilatancy: $\varphi(z)$, focal point")
    ax_b.legend(fontsize=7, loc="upper right")
    _rheology_panel(ax_c, rheo, norm, cmap)
    _splash_panel(ax_d, normalise_runs(pd.read_csv(runs_csv)), splash)
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=[ax_a, ax_b, ax_c], label=r"$\tau$ (panels a-c)")
    fig.suptitle("Fig. 3: creep and dilatancy (quasi-2D DEM)")
    return save(fig, stem)


def _creep_run(analysis_json: str, profile_csv: str) -> dict:
    """One Fig. 3 run: its analysis summary and its profile in bed coordinates."""
    data = json.loads(Path(analysis_json).read_text())
    prof = pd.read_csv(profile_csv)
    def num(key):
        v = data.get(key)
        return float(v) if v is not None else np.nan

    return {"tau": float(data["tau"]), "lambda": num("lambda"), "lambda_err": num("lambda_err"),
            "vx0": num("v0"), "profile": prof}


def _rheology_panel(ax, rheo: dict, norm, cmap) -> None:
    """Collapse of the bed bins on the fitted mu = A I^alpha Delta^-beta: mu Delta^beta against I, line A I^alpha."""
    pts = pd.DataFrame(rheo.get("points", []))
    if pts.empty or not {"mu", "I", "Delta"} <= set(pts.columns):
        ax.text(0.5, 0.5, "no rheology points", ha="center", transform=ax.transAxes)
        return
    beta, alpha, A = rheo["beta"], rheo["alpha"], rheo["A"]
    y = pts["mu"] * pts["Delta"] ** beta
    colors = cmap_colors(pts["tau"], norm, cmap) if "tau" in pts and pts["tau"].notna().all() else "k"
    ax.scatter(pts["I"], y, c=colors, s=12, label=f"DEM bed bins ({len(pts)}), $\\mu\\leq0.3$")
    ii = np.logspace(np.log10(pts["I"].min()), np.log10(pts["I"].max()), 50)
    ax.plot(ii, A * ii**alpha, "k-", lw=1.2,
            label=rf"fit $\mu=A I^{{\alpha}}\Delta^{{-\beta}}$: A={A:.3g}, $\alpha$={alpha:.2f}, $\beta$={beta:.2f}")
    ax.set(xscale="log", yscale="log", xlabel=r"$I=\langle dv_x/dz\rangle/\sqrt{p_g^c}$",
           ylabel=r"$\mu\,\Delta^{\beta}$", title=r"(c) $\mu(\Delta, I)$ (Kim & Kamrin 2020 form)")
    ax.legend(fontsize=7, loc="upper left")


def _splash_panel(ax, runs: pd.DataFrame, splash: dict[str, float]) -> None:
    """phi(0) against tau_g(0) across runs; Eq. M4 with the fitted (solid) and the paper's (dashed) parameters."""
    alive = sustained_transport(runs) if {"Q", "Q_err"} <= set(runs.columns) else True  # as the Eq. M4 fit
    runs = runs[alive & np.isfinite(column(runs, "phi0")) & np.isfinite(column(runs, "taug0"))].reset_index(drop=True)
    phi0 = column(runs, "phi0", "phi_0", "phi_surface")
    taug0 = column(runs, "taug0", "tau_g0", "tau_g_surface")
    norm = s_norm(runs)
    xerr = column(runs, "taug0_err") if "taug0_err" in runs else None  # block-bootstrap errors of each run
    yerr = column(runs, "phi0_err") if "phi0_err" in runs else None
    if xerr is not None or yerr is not None:
        ax.errorbar(taug0, phi0, xerr=xerr, yerr=yerr, fmt="none", ecolor="0.6", lw=0.8, zorder=1)
    for (closure, engine), part in runs.groupby(["closure", "engine"]):
        ax.scatter(taug0[part.index], phi0[part.index], marker=MARKERS.get(closure, "^"),
                   c=cmap_colors(part["s"], norm, "viridis"), edgecolors=EDGES.get(engine, "gray"), s=36,
                   label=f"DEM {engine}, {CLOSURE_LABEL.get(closure, closure)}")
    t = np.linspace(0, max(0.6, float(np.nanmax(taug0)) * 1.1), 200)
    fit = paper.phi_surface(t, splash["phi_stat"], splash["phi_f"], splash["tau_Y"])  # Eq. M4, fitted
    ref = paper.phi_surface(t)  # Eq. M4, the paper's
    ok = splash_fit_usable(splash)
    ax.plot(t, fit, "k-" if ok else "k:", label=rf"Eq. M4 fit: $\tau_Y$={splash['tau_Y']:.3g}, "
            rf"$\varphi_f$={splash['phi_f']:.3g}" + ("" if ok else " (unconstrained)"))
    ax.plot(t, ref, "k--", lw=0.9, label=rf"Eq. M4 paper: $\tau_Y$={paper.TAU_Y:g}, $\varphi_f$={paper.PHI_F:g}")
    ax.set(xlabel=r"$\tau_g(0)$", ylabel=r"$\varphi(0)$", title=r"(d) splash enhancement, Eq. M4")
    ax.legend(fontsize=7, loc="lower right")


# ---------------------------------------------------------------- Fig. 4


def fig4(runs_csv: str, fits_csv: str, splash_json: str, model_csv: str, rundir: str, stem: str,
         lab_csv: str | None = None) -> list[Path]:
    """(a) saturated collapse on Eq. M5, (b) undersaturated collapse on Eq. M6; DEM main panels (and in (a) the
    laboratory points of `lab_csv`, saturated transport, N_e/N_e_stat from Eq. M4 at tau_g(0) = tau - tau_t as for
    the DEM), model insets, lower inset of (b): Q(t) of the DEM run closest to a transition between the states."""
    splash = splash_parameters(splash_json)
    fitted = bool(splash_json) and splash_fit_usable(json.loads(Path(splash_json).read_text()))
    runs = with_threshold(pd.read_csv(runs_csv), pd.read_csv(fits_csv))
    runs = transporting(runs)
    runs = classify_states(runs, splash)
    model = pd.read_csv(model_csv)
    model = model[(model.get("splash", "cooperative") == "cooperative") & model["converged"].astype(bool)]
    fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(11.5, 4.8), layout="constrained")
    norm = s_norm(runs, model)
    for ax, state, vcol, eq in ((ax_a, "saturated", "V_M5", "M5"), (ax_b, "undersaturated", "V_M6", "M6")):
        part = runs[runs["state"].isin((state, "either"))]
        x, y = part["excess"], part["Q"] / part[vcol]
        dem_scatter(ax, part, x, y, norm, open_symbols=(state == "undersaturated"))
        lab_handles = []
        if lab_csv and state == "saturated":
            from analysis.lab import read_lab, with_lab_thresholds

            lab = classify_states(with_lab_thresholds(read_lab(lab_csv)).drop(columns=["V"]), splash)
            lab_handles = lab_scatter(ax, lab, lab["Q"] / lab["V_M5"])
        mstate = model[model["state"] == state]
        mx = mstate["tau"] - mstate["tau_t"]
        # both main panels span the DEM points of both states (the model's range is that of its insets)
        paper_lines(ax, positive_range(runs["excess"]) if len(runs) else positive_range(mx[mx > 0]),
                    label_suffix=f"+ Eq. {eq}")
        ax.set(xscale="log", yscale="log", xlabel=r"$\tau-\tau_t$")
        handles, _ = ax.get_legend_handles_labels()
        ax.legend(handles=handles + dem_legend_handles(part, open_symbols=(state == "undersaturated")) + lab_handles,
                  fontsize=6.5, loc="upper left")
        _model_inset(ax, mstate, vcol, eq, norm, loc=[0.62, 0.08, 0.35, 0.35] if state == "saturated"
                     else [0.62, 0.6, 0.35, 0.35])
        if part.empty:
            ax.text(0.5, 0.5, f"no DEM run in the {state} state", transform=ax.transAxes, ha="center", fontsize=8)
    ax_a.set(ylabel=rf"$Q/[{paper.M5_COEF:g}\,(u_\ast/(N_e/N_e^{{\rm stat}}))^{{2/3}}]$", title="(a) saturated, Eq. M5")
    ax_b.set(ylabel=rf"$Q/[{paper.M6_COEF:g}\,(u_\ast/(N_e/N_e^{{\rm stat}}))^{{1/3}}]$",
             title="(b) undersaturated, Eq. M6")
    _transition_inset(ax_b, runs, rundir, splash)
    colorbar(fig, [ax_a, ax_b], norm)
    source = "the fitted parameters" if fitted else "the paper's parameters (fit unconstrained)"
    fig.suptitle(rf"Fig. 4: DEM (main panels, $N_e/N_e^{{\rm stat}}$ from Eq. M4 with {source}) "
                 "and minimal model with cooperative splash (insets)", fontsize=9)
    return save(fig, stem)


def _model_inset(ax, model: pd.DataFrame, vcol: str, eq: str, norm, loc) -> None:
    ins = ax.inset_axes(loc)
    if model.empty:
        ins.text(0.5, 0.5, "no model state", ha="center", va="center", fontsize=7, transform=ins.transAxes)
        return
    ratio = column(model, "Ne_ratio")
    u_star = column(model, "u_star")
    v = paper.saturated_velocity(u_star, ratio) if vcol == "V_M5" else paper.undersaturated_velocity(u_star, ratio)
    x = model["tau"] - model["tau_t"]
    y = model["Q"] / v
    ok = (x > 0) & (y > 0)
    ins.scatter(x[ok], y[ok], c=cmap_colors(model.loc[ok, "s"], norm, "viridis"), s=5, marker=".")
    xx = np.logspace(np.log10(x[ok].min()), np.log10(x[ok].max()), 50) if ok.any() else np.array([1e-3, 1])
    ins.plot(xx, xx, "k-", lw=0.8)  # model neglects midair collisions: Q = (tau - tau_t) V
    ins.set(xscale="log", yscale="log")
    for axis in (ins.xaxis, ins.yaxis):
        axis.set_minor_formatter(NullFormatter())
    ins.set_title(f"model, cooperative splash, Eq. {eq}", fontsize=6.5)
    ins.tick_params(labelsize=6)


def _transition_inset(ax, runs: pd.DataFrame, rundir: str, splash) -> None:
    """Q(t) of the highest-s run that started from rest (or the highest-s run), with both predicted levels."""
    if runs.empty:
        return
    cand = runs.sort_values(["s", "init"], ascending=[False, False]).iloc[0]
    from aeolian.dem.record import RunRecord

    run_id = cand.get("run")
    ts = RunRecord(Path(rundir) / str(run_id)).read_series(partial=False) if run_id is not None else None
    if ts is None:  # t, Q of aeolian dem run
        return
    ins = ax.inset_axes([0.08, 0.08, 0.35, 0.3])
    ins.plot(ts["t"], ts["Q"], "k-", lw=0.6)
    x = cand["excess"]
    for vcol, style, label in (("V_M5", "b--", "saturated"), ("V_M6", "r--", "undersaturated")):
        ins.axhline(x * cand[vcol], ls="--", color=style[0], lw=0.8, label=label)  # model-neglect: Q = x V
    ins.set_title(f"DEM Q(t), s={cand['s']:.3g}, {cand['init']}", fontsize=6.5)
    ins.tick_params(labelsize=6)
    ins.legend(fontsize=5)


# ---------------------------------------------------------------- CLI


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m analysis.figures.dem", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="figure", required=True)
    p1 = sub.add_parser("fig1", help="Fig. 1: transport-rate collapse with Eq. M1")
    p1.add_argument("--runs", required=True, help="runs.csv (one row per DEM run)")
    p1.add_argument("--fits", required=True, help="fit_transport.csv (tau_t per group)")
    p3 = sub.add_parser("fig3", help="Fig. 3: creep, dilatancy, mu(Delta, I), Eq. M4")
    p3.add_argument("--runs", required=True)
    p3.add_argument("--analyses", nargs="+", required=True, help="analysis.json of the Fig. 3 runs")
    p3.add_argument("--profiles", nargs="+", required=True, help="profile_bed.csv of the same runs")
    p3.add_argument("--splash", required=True, help="fit_splash.json")
    p3.add_argument("--rheology", required=True, help="fit_rheology.json")
    p3.add_argument("--focal", required=True, help="focal.json (aeolian analyze focal)")
    p4 = sub.add_parser("fig4", help="Fig. 4: saturated / undersaturated collapse with model insets")
    p4.add_argument("--runs", required=True)
    p4.add_argument("--fits", required=True)
    p4.add_argument("--splash", required=True)
    p4.add_argument("--model", required=True, help="model sweep table (cooperative splash rows)")
    p4.add_argument("--rundir", required=True, help="folder of the run folders (for the Q(t) inset)")
    for p in (p1, p4):
        p.add_argument("--lab", help="laboratory transport rates (lab_transport.csv) drawn beside the DEM")
    for p in (p1, p3, p4):
        p.add_argument("--out", required=True, help="output stem: writes STEM.png and STEM.pdf")
    args = parser.parse_args(argv)
    if args.figure == "fig1":
        written = fig1(args.runs, args.fits, args.out, args.lab)
    elif args.figure == "fig3":
        if len(args.analyses) != len(args.profiles):
            parser.error("--analyses and --profiles need one file per run, in the same order")
        written = fig3(args.runs, args.analyses, args.profiles, args.splash, args.rheology, args.focal, args.out)
    else:
        written = fig4(args.runs, args.fits, args.splash, args.model, args.rundir, args.out, args.lab)
    print("\n".join(str(w) for w in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
