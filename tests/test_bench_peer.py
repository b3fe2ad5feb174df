"""The peer benchmark without its peer: it skips in one line and exit 0 when `yade` is absent, and its two rates are
the definitions its report states."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_peer  # noqa: E402


def test_skips_in_one_line_without_yade(tmp_path):
    env = {**os.environ, "PATH": str(tmp_path)}  # no yade on it
    p = subprocess.run([sys.executable, str(ROOT / "benchmarks/bench_peer.py"), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0 and p.stdout.strip().count("\n") == 0 and "skipped" in p.stdout, p.stdout + p.stderr
    assert not (tmp_path / "out").exists()


def test_rates():
    r = bench_peer.rates({"grains": 1000, "steps": 2000, "cpu": 4.0, "dt": 0.001, "t_c": 0.02, "sim_time": 2.0})
    assert r["grain_steps_per_cpu_s"] == pytest.approx(5e5)
    assert r["steps_per_contact"] == pytest.approx(20.0)
    assert r["contact_times_per_cpu_s"] == pytest.approx(2.0 / 0.02 / 4.0)
