"""Rule dem_plan: the CPU and wall hours of every DEM run of a config, from its scene and the measured coupled cost
per step, t = a n + s (benchmarks/results/mpi_model.json; docs/mpi.md, "Scaling")."""

import json
from pathlib import Path

import pandas as pd


def plan(runs: list[dict]) -> pd.DataFrame:
    """One row per run: CPU hours for its duration and for the cap of its extension at its cost per step (the
    workflow's cost model, common.smk), wall hours on its ranks at perfect scaling."""
    table = pd.DataFrame(runs)
    for suffix, t in (("", "duration"), ("_cap", "duration_cap")):
        table[f"cpu_hours{suffix}"] = table[t] / table["dt"] * table["cpu_s_per_step"] / 3600.0
        table[f"wall_hours{suffix}"] = table[f"cpu_hours{suffix}"] / table["ranks"]
    return table


if __name__ == "__main__":
    sm = snakemake  # noqa: F821 (injected by Snakemake)
    model = json.loads(Path(sm.params.cost).read_text())
    a, s = model["a_cpu_s_per_grain_step"], model["s_per_step"]
    table = plan(sm.params.runs)
    table.to_csv(sm.output[0], index=False, float_format="%.6g")
    longest = table.loc[table["wall_hours_cap"].idxmax()]
    Path(sm.log[0]).write_text(
        f"{len(table)} runs: {table['cpu_hours'].sum():.4g} CPU hours ({table['cpu_hours_cap'].sum():.4g} if every "
        f"run is extended to its cap), at a = {a:.3g} CPU s per grain-step and s = {s:.3g} s per step "
        f"({sm.params.cost}); longest run {longest['wall_hours_cap']:.3g} h on {longest['ranks']} rank(s) "
        f"({longest['run']}); lower bounds for tall boxes (s >= 2e5) and for runs that dump contacts\n")
