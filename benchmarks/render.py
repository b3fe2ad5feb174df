"""Write BENCHMARKS.md from its template (benchmarks/BENCHMARKS.md.j2) and the result files of benchmarks/results/.

    .venv/bin/python benchmarks/render.py [--results DIR] [--out FILE]     # also: run_all.py --render

The files of record.py (<script>.json: provenance, tables, values) are read as they are; the four written before it
(accuracy.json, peer.json, omp.json, mpi_*.json) are read by the adapters below into the same shape, so the
template sees one kind of result. A section whose file is missing renders "not measured yet: run `<command>`".
"""

from __future__ import annotations

import argparse
import importlib
import json
import re
import sys
from pathlib import Path

import jinja2

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # record.py, bench_peer.py beside this file
import record  # noqa: E402

TEMPLATE = HERE / "BENCHMARKS.md.j2"
OUTPUT = HERE.parent / "BENCHMARKS.md"


def _read(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.exists() else None


def _loads(rows: list[dict], key: str) -> float | None:
    found = [r[key] for r in rows if r.get(key) is not None]
    return (min(found) if key == "load_start" else max(found)) if found else None


def accuracy(d: dict) -> dict:
    """bench_accuracy.py's summary: the largest restitution error a run averages over (phase mean, normal or
    tangential) at a step, and per softer contact the largest resolved change of a splash measure."""
    from aeolian.dem.accuracy import SPLASH_MEASURES
    from aeolian.presets import DEFAULT_STEPS_PER_CONTACT

    def step_error(frac: str, law: str | None = None) -> float:
        return max(max(r["e_n_phasemean_max"], r["e_t_phasemean_max"]) for r in d["collision_step_errors"]
                   if r["frac"] == frac and law in (None, r["law"]))

    stiff = min(r["t_c"] for r in d["splash"])
    fine = max((r["frac"] for r in d["splash"]), key=lambda f: int(f.split("/")[1]))  # the fine reference step
    softness = []  # per softer t_c: the largest resolved change of any splash measure (engines, laws), or None
    for t_c in sorted({r["t_c"] for r in d["splash"]} - {stiff}):
        found = [(abs(r[f"stiff_{m}_rel"]), m.replace("_", " ")) for r in d["splash"]
                 if r["t_c"] == t_c and r["frac"] == fine for m in SPLASH_MEASURES if r.get(f"stiff_{m}_resolved")]
        softness.append({"t_c": t_c, "largest": max(found) if found else None})
    m = d["meta"]
    return {"provenance": {"commit": m["commit"], "date": m["date"], "machine": m["machine"]},
            "tables": {}, "values": {"step_error_default": step_error(f"1/{DEFAULT_STEPS_PER_CONTACT}"),
                                     "step_error_t_c_over_10": step_error("1/10", "hooke"),
                                     "stiff_t_c": stiff, "softness": softness}}


def peer(d: dict) -> dict:
    """bench_peer.py: its table, and each aeolian row against Yade per grain-step and per contact time."""
    import bench_peer

    rows = d["rows"]
    yade = next(r for r in rows if r["code"] == "yade")
    against = {f"{r['code'].removeprefix('aeolian ')} {r['numerics']}":
               {"grain_steps": r["grain_steps_per_cpu_s"] / yade["grain_steps_per_cpu_s"],
                "contact_times": r["contact_times_per_cpu_s"] / yade["contact_times_per_cpu_s"],
                "steps_per_contact": r["steps_per_contact"]} for r in rows if r is not yade}
    m = d["meta"]
    return {"provenance": {**m, "machine": f"{m['machine']}, {m['cores']} cores"},
            "tables": {"peer": {"title": "", "markdown": "\n".join(bench_peer.table(rows))}},
            "values": {"against_yade": against, "yade_steps_per_contact": yade["steps_per_contact"]}}


OMP_COLUMNS = [("engine", ""), ("pair style", ""), ("grains", ","), ("OpenMP threads", ""), ("wall (s)", ".2f"),
               ("CPU (s)", ".2f"), ("atom-steps per wall s", ".3g")]


def omp(d: dict) -> dict:
    """bench_omp.py: one row per run, and what two threads cost against none (same engine, pair style, size)."""
    rows = d["rows"]
    growth = {"wall": [], "cpu": []}
    for r in rows:
        if r["threads"]:
            one = next(o for o in rows if not o["threads"] and (o["engine"], o["pair"], o["grains"]) ==
                       (r["engine"], r["pair"], r["grains"]))
            growth["wall"].append(r["loop_wall_s"] / one["loop_wall_s"] - 1)
            growth["cpu"].append(r["loop_cpu_s"] / one["loop_cpu_s"] - 1)
    table = {"title": "", "columns": [c for c, _ in OMP_COLUMNS], "formats": [f for _, f in OMP_COLUMNS],
             "rows": [[r["engine"], r["pair"], r["grains"], r["threads"] or "-", r["loop_wall_s"], r["loop_cpu_s"],
                       r["atom_steps_per_s"]] for r in rows]}
    return {"provenance": {"commit": d["commit"], "date": None, "machine": f"{d['machine']}, {d['cores']} cores",
                           "load_start": _loads(rows, "load_start"), "load_end": _loads(rows, "load_end"),
                           "command": d["command"]},
            "tables": {"omp": table},
            "values": {k: [min(v), max(v)] for k, v in growth.items()}}


def mpi(scaling: dict, model: dict) -> dict:
    """bench_mpi.py: the measured 2-rank speed-ups (its model's record of them); the tables are docs/mpi.md's."""
    rows = scaling["rows"]
    return {"provenance": {"commit": scaling["commit"][:7],
                           "date": scaling["date"].replace("T", " ")[:16] + " UTC",  # bench_mpi's ISO form
                           "machine": f"{scaling['node']}, {scaling['cpus']} cores",
                           "load_start": min(r["load_start"][0] for r in rows),
                           "load_end": max(r["load_end"][0] for r in rows), "command": scaling["command"]},
            "tables": {}, "values": {"speedup": {r["n_grains"]: r["wall_speedup"]
                                                 for r in model["measured_2rank_cpu_overhead"]}}}


def load(results: Path) -> dict[str, dict]:
    """Every result of `results`, by name (record.py's by its script's name, the older ones by the names above)."""
    out = {}
    for path in sorted(results.glob("*.json")):
        data = json.loads(path.read_text())
        if "provenance" in data:
            out[path.stem] = data
    for name, adapt in (("accuracy", accuracy), ("peer", peer), ("omp", omp)):
        data = _read(results / f"{name}.json")
        if data:
            out[name] = adapt(data)
    scaling, model = _read(results / "mpi_scaling.json"), _read(results / "mpi_model.json")
    if scaling and model:
        out["mpi"] = mpi(scaling, model)
    return out


def provenance(res: dict) -> str:
    p = res["provenance"]

    def known(key, text="{}", label=""):
        return text.format(p[key]) if p.get(key) is not None else f"{label or key} not recorded"

    wall = f", {p['wall_seconds']:.0f} s" if p.get("wall_seconds") is not None else ""
    load = (f"1-minute load {known('load_start', '{:.1f}', 'start')} at the start and "
            f"{known('load_end', '{:.1f}', 'end')} at the end"
            if p.get("load_start") is not None or p.get("load_end") is not None else "load not recorded")
    return (f"commit {known('commit')}, {known('date')}, machine {known('machine')}, {load}; "
            f"{known('command', '`{}`')}{wall}")


def table(t: dict) -> str:
    return t["markdown"] if "markdown" in t else record.markdown(t)


def render(results: Path = record.RESULTS, template: Path = TEMPLATE) -> str:
    from aeolian import presets

    found = load(results)
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(template.parent)), undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)
    env.filters.update(table=table, provenance=provenance, fmt=lambda x, spec: record.cell(x, spec),
                       apply=lambda x, fn: fn(x))
    # the scripts' own constants describe their methods: the template quotes them instead of a second copy
    text = env.get_template(template.name).render(result=found.get, presets=presets, script=importlib.import_module)
    return re.sub(r"\n{3,}", "\n\n", text)  # the template's blocks leave blank lines where a part is left out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=record.RESULTS)
    ap.add_argument("--out", type=Path, default=OUTPUT)
    a = ap.parse_args(argv)
    a.out.write_text(render(a.results))
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
