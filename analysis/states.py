"""The table of Figs. 1 and 4: DEM runs joined with the Eq. M1a threshold of their group, the runs whose transport was
sustained, and the steady state each is in (saturated, Eq. M5, or undersaturated, Eq. M6, with N_e/N_e_stat from
Eq. M4 at tau_g(0) = tau - tau_t as in the minimal model). The figures plot it and the report counts it; neither
computes it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from aeolian import paper
from analysis.fits import sustained_transport

#: the columns that name a group of runs with one Eq. M1a fit (fit_transport.csv)
GROUP = ["s", "v_s", "drag", "closure", "engine"]


def normalise_runs(runs: pd.DataFrame) -> pd.DataFrame:
    """runs.csv of `aeolian analyze collect` with the sweep table's column names (``init`` for the scene's
    ``initial``); the values are the scene's (closure mixing_length|fully_rough, init launch|rest)."""
    out = runs.copy()
    if "init" not in out and "initial" in out:
        out["init"] = out["initial"]
    return out


def with_threshold(runs: pd.DataFrame, fits: pd.DataFrame) -> pd.DataFrame:
    """runs joined with the fitted tau_t of their (s, v_s, drag, closure, engine) group; excess = tau - tau_t."""
    runs, fits = normalise_runs(runs), normalise_runs(fits)
    keys = [k for k in GROUP if k in runs.columns and k in fits.columns]
    fits = fits.rename(columns={"tau_t_fit": "tau_t"})
    merged = runs.merge(fits[keys + ["tau_t"]], on=keys, how="left", suffixes=("", "_fit"))
    merged["excess"] = merged["tau"] - merged["tau_t"]
    return merged


def transporting(runs: pd.DataFrame) -> pd.DataFrame:
    """Runs above their fitted threshold whose transport was sustained (Q > 2 Q_err; a run whose transport died
    carries no transport-law point)."""
    return runs[np.isfinite(runs["excess"]) & (runs["excess"] > 0) & sustained_transport(runs)].reset_index(drop=True)


def splash_fit_usable(fit: dict) -> bool:
    """False when the Eq. M4 fit (fit_splash.json) flags itself unconstrained (status written by analysis.fits)."""
    return fit.get("converged", True) is not False


def splash_parameters(path: str | None) -> dict[str, float]:
    """phi_stat(0), phi_f, tau_Y from the Eq. M4 fit (fit_splash.json); the paper's values if absent or if the
    fit is flagged unconstrained (its parameters would turn N_e/N_e_stat into noise)."""
    data = json.loads(Path(path).read_text()) if path else {}
    if not path or not splash_fit_usable(data):
        return dict(paper.SPLASH)
    out = {}
    for key, names in {"phi_stat": ("phi_stat", "phi_stat0"), "phi_f": ("phi_f",), "tau_Y": ("tau_Y", "tau_y")}.items():
        for name in names:
            if name in data:
                value = data[name]
                out[key] = float(value["value"] if isinstance(value, dict) else value)
                break
        else:
            raise ValueError(f"{path}: no {names[0]} in the splash fit (keys: {sorted(data)})")
    return out


#: Eqs. M5 and M6 name a run's state only where they differ by at least this factor: the DEM and laboratory points
#: of Fig. 4 scatter about their master curve by tens of percent, so closer laws cannot be told apart by one rate.
DISTINCT_FACTOR = 1.5


def classify_states(runs: pd.DataFrame, splash: dict[str, float]) -> pd.DataFrame:
    """Add u_star, Ne_ratio, V_M5, V_M6 and the steady state each DEM run is in.

    tau_g(0) = tau - tau_t as in the minimal model (main text, after Eq. M4). A run is 'undersaturated' when its
    transport rate is closer (in log) to Eq. M6 than to Eq. M5, 'saturated' when closer to Eq. M5, and 'either'
    where the two laws differ by less than :data:`DISTINCT_FACTOR` (near u*/(N_e/N_e_stat) = (19/13)^3 ~ 3, where
    they cross): there the rate cannot tell the states apart and the run falls on both master curves. A `state`
    column written by the analysis wins.
    """
    out = runs.copy()
    out["u_star"] = np.sqrt(out["s"] * out["tau"])  # u* = sqrt(s tau)
    out["Ne_ratio"] = paper.cooperative_factor(out["excess"], splash["phi_stat"], splash["phi_f"], splash["tau_Y"])
    out["V_M5"] = paper.saturated_velocity(out["u_star"], out["Ne_ratio"])
    out["V_M6"] = paper.undersaturated_velocity(out["u_star"], out["Ne_ratio"])
    if "state" not in out.columns:
        x = out["excess"].clip(lower=1e-12)
        q = out["Q"].clip(lower=1e-12)
        d5 = np.abs(np.log(q / paper.transport_law(x, 0.0, out["V_M5"])))  # Eq. M1a with Eq. M5
        d6 = np.abs(np.log(q / paper.transport_law(x, 0.0, out["V_M6"])))  # Eq. M1a with Eq. M6
        state = np.where(d6 < d5, "undersaturated", "saturated")
        apart = np.abs(np.log(out["V_M5"] / out["V_M6"])) >= np.log(DISTINCT_FACTOR)
        out["state"] = np.where(apart, state, "either")
    return out
