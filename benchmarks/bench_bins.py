"""Neighbour bins: LAMMPS' default bin size (half the neighbour cutoff, what the decks use) against the whole cutoff.

At every neighbour-list rebuild the engine bins the grains, and clearing the bins costs their number: the box's
volume over the bin size cubed, almost all of it empty air when the reflective top is thousands of d above a bed
of a few hundred grains (s = 2e5, wind.top 4000-10000), and the rebuilds come every few steps there (grains at
100-400 sqrt(g d) cross half the skin in 2-5 steps). Bins as wide as the cutoff are 8x fewer (3D; 4x quasi-2D, whose
box is one bin wide); in the dense bed each grain then checks more candidates, which this measures as well. The
forces at a step do not change (tests/test_dem_decks.py), but long runs' beds did (docs/validation.md, "Neighbour
bins and the bed"), so the decks keep the default (aeolian.decks.NEIGHBOR_BIN = 0) and this measures what the wide
bins would save.

Each case is a coupled run (aeolian.dem.runner, 40 time units from launched grains, no profiles) on its own bed,
once with the decks' default bins and once with bins of the cutoff (`neigh_modify binsize`, given as an engine command),
twice each, alternating; cost = CPU seconds of the engine process per simulated time unit, the lower of the two
(another job on the machine only adds). Cases: the smoke scene (quasi-2D, top 500), the quick
config's 3D box (30 x 6, top 500), and the quick config's s = 2e5 band (tau = 0.1, t_c = 0.007) at tops of 4000
and 10000.

    nice -n 10 .venv/bin/python benchmarks/bench_bins.py [--quick] [--out benchmarks/results]

Writes OUT/bench_bins.json (benchmarks/record.py).
"""

from __future__ import annotations

import argparse
import math
import resource
import tempfile
from pathlib import Path

from aeolian import decks
from aeolian.scene import resolve
from record import Record, add_out_option  # benchmarks/record.py: this script's folder is on sys.path

DURATION = 40.0
COMMON = [f"time.duration={DURATION}", f"time.max_duration={DURATION}", "outputs.restart_every=1000",
          "outputs.profiles.every=0"]
S2E5 = ["fluid.s=200000", "fluid.v_s=300", "fluid.tau=0.1", "domain.Lx=60.0", "domain.bed_depth=6.0",
        "initial.launch_speed=25.0", "contact.t_c=0.007"]
KAMATH3D = ["domain.kind=3d", "domain.Lx=30.0", "domain.Ly=6.0", "domain.bed_depth=6.0", "fluid.drag_law=kamath"]
CASES = {"smoke": ("quasi-2D smoke scene, top 500", "smoke", []),  # name: (label, base scene, overrides)
         "3d": ("3D box 30 x 6, top 500", "smoke", KAMATH3D),
         "s2e5_top4000": ("s = 2e5, tau = 0.1, top 4000", "quick", S2E5 + ["wind.top=4000.0"]),
         "s2e5_top10000": ("s = 2e5, tau = 0.1, top 10000", "quick", S2E5 + ["wind.top=10000.0"])}
WIDE = 1.0  # the wide bins' edge in units of the neighbour cutoff


def _child_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def bins(scene, size: float) -> int:
    """Bins of edge `size` in the box (Lx x box width x top), as the engines lay them out."""
    return math.prod(max(1, int(length / size)) for length in (scene.domain.Lx, scene.box_Ly, scene.wind.top))


def cost(scene, out: Path, beds: Path, commands: list[str] | None) -> float:
    """CPU seconds of the LAMMPS process per simulated time unit of one coupled run."""
    from aeolian.dem.runner import run

    cpu0 = _child_cpu()
    run(scene, "lammps", out, beds=beds, progress=False, engine_commands=commands)
    return (_child_cpu() - cpu0) / scene.time.duration


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="the smoke scene on LAMMPS only, one run each")
    add_out_option(ap)
    args = ap.parse_args()
    from aeolian.dem.bed import prepare_bed

    rec = Record("bench_bins", args.out)
    cases, repeats = (dict(list(CASES.items())[:1]), 1) if args.quick else (CASES, 2)
    table = rec.table("bins", f"Coupled LAMMPS runs of {DURATION:g} time units: CPU seconds of the engine per time "
                      "unit, default bins (half the cutoff, the decks') against wide ones (the cutoff)",
                      [("case", ""), ("grains", "d"), ("bins, default", ",d"), ("bins, wide", ",d"),
                       ("CPU s / t, default", ".3f"), ("CPU s / t, wide", ".3f"), ("default / wide", ".2f")])
    ratios = {}
    with tempfile.TemporaryDirectory(prefix="aeolian-bins-") as tmp:
        for name, (label, base, overrides) in cases.items():
            scene = resolve(base).with_overrides(overrides + COMMON)
            beds = Path(tmp) / "beds"
            prepare_bed(scene, "lammps", beds)  # outside the timing
            cutoff = decks.neighbor_cutoff(scene)
            best = {"default": math.inf, "wide": math.inf}
            wide = [f"neigh_modify binsize {WIDE * cutoff!r}"]
            for r in range(repeats):
                for kind, commands in (("wide", wide), ("default", None)):
                    best[kind] = min(best[kind], cost(scene, Path(tmp) / f"{name}-{kind}-{r}", beds, commands))
            ratios[name] = best["default"] / best["wide"]
            table.add(label, scene.n_grains, bins(scene, cutoff / 2.0), bins(scene, WIDE * cutoff),
                      best["default"], best["wide"], ratios[name])
    rec.values(ratios=ratios, bin_over_cutoff=WIDE, duration=DURATION, repeats=repeats)
    rec.save()


if __name__ == "__main__":
    main()
