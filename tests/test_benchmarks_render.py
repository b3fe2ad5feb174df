"""BENCHMARKS.md is generated: results written through benchmarks/record.py render into their sections with their
provenance, a missing result renders its "not measured yet" line, and the committed page is what the renderer makes
from the committed benchmarks/results/ (a hand edit of the page fails here). No engine, no network."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import record  # noqa: E402
import render  # noqa: E402


def _model_result(out: Path) -> None:
    rec = record.Record("bench_model", out, echo=False)
    t = rec.table("solve", "One solve", [("splash", ""), ("cold ms", ".1f"), ("warm ms", ".1f")])
    t.add("static", 280.04, 95.0)
    t.add("cooperative", 382.0, None)
    rec.values(sweep_n_tau=24, sweep_jobs=2, sweep_wall_s=8.6412, sweep_cpu_s=14.57, sweep_states=2856,
               sweep_without_state=0, sweep_load=0.7, s12_vx_error=0.0201, s12_vz_error=3e-15, s12_us=344.0,
               s12_ode_ms=311.0, s12_speedup=904.2, s17_errors=[-0.0033, -0.0043, float("nan")], s17_us=2416.0,
               s17_ode_ms=388.5)
    rec.save()


def test_synthetic_results_render_with_provenance(tmp_path):
    _model_result(tmp_path)
    saved = (tmp_path / "bench_model.json").read_text()
    assert "NaN" not in saved  # stored as null: the file is strict JSON
    page = render.render(tmp_path)
    section = page.split("## Minimal model")[1].split("\n## ")[0]
    assert "| splash | cold ms | warm ms |" in section and "| static | 280.0 | 95.0 |" in section
    assert "| cooperative | 382.0 | - |" in section
    assert "takes 8.64 s wall on 2 processes" in section and "904x faster" in section and "+2.0%" in section
    prov = record.Record("x", tmp_path, echo=False).provenance
    assert f"commit {prov['commit']}" in section and prov["machine"] in section and "1-minute load" in section
    assert "not measured yet" not in section


def test_missing_result_renders_its_command(tmp_path):
    page = render.render(tmp_path)  # no result at all
    section = page.split("## Minimal model")[1].split("\n## ")[0]
    assert "not measured yet: run `.venv/bin/python benchmarks/bench_model.py`" in section
    assert "Measured:" not in page and "| splash |" not in page
    assert page.count("\n## ") == render.render(ROOT / "benchmarks" / "results").count("\n## ")  # every section


def test_committed_page_is_the_rendered_one():
    committed = (ROOT / "BENCHMARKS.md").read_text()
    assert committed == render.render(), ("BENCHMARKS.md differs from what benchmarks/render.py makes of "
                                          "benchmarks/results/: edit the template or rerun the benchmark, then "
                                          "`.venv/bin/python benchmarks/run_all.py --render`")
