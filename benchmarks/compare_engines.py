"""LAMMPS against LIGGGHTS on the same physics: a seed ensemble of coupled smoke runs, or splashes on one shared bed.

    .venv/bin/python benchmarks/compare_engines.py ensemble --seeds 10007,10009,10037 [--set contact.friction=0]
        [--shared-bed] [--pair legacy]
    .venv/bin/python benchmarks/compare_engines.py splash [--impacts 31] [--set contact.friction=0] [--pair legacy]

`ensemble`: for each seed (a prime above 10000) and engine, the smoke scene run for --duration time units (240),
each seed its own bed and launch, two runs at a time; Q averaged over t >= --steady (120). Prints Q per run, each
engine's mean +- (scatter / sqrt n), the difference in combined errors, Welch's t-test and the Mann-Whitney test.
With --shared-bed LIGGGHTS starts from LAMMPS' bed of each seed (the bed then cannot make the difference). Twelve
seeds per engine take about 10 min on two cores (LAMMPS on pair granular, the transport decks' form; --pair
legacy runs its faster form, whose contact lever gives a higher Q: docs/dem.md). `splash`: one bed made by LAMMPS for
the smoke scene (Lx = 100) given to both engines, --impacts impacts of one grain at 15 sqrt(g d) and 15 degrees
along it; prints the impactor's mean rebound height and ejecta per engine and the paired differences
(docs/dem.md, "LAMMPS against LIGGGHTS, contact by contact", has the measured tables). Writes
RESULTS/compare_engines_ensemble.json or compare_engines_splash.json (benchmarks/record.py, --results DIR).
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from scipy import stats

from aeolian import decks
from aeolian.dem import probes
from aeolian.dem.bed import bed_dir, prepare_bed
from aeolian.dem.runner import run
from aeolian.engines import run_in_process
from aeolian.scene import resolve
from record import Record, add_out_option  # benchmarks/record.py: this script's folder is on sys.path

COMPARISON = [("measure", ""), ("LAMMPS", ".4f"), ("+-", ".4f"), ("LIGGGHTS", ".4f"), ("+-", ".4f"),
              ("difference", "+.4f"), ("combined errors", "+.2f"), ("Welch p", ".3g"), ("Mann-Whitney p", ".3g")]


def _mean_error(x: np.ndarray) -> tuple[float, float]:
    return float(x.mean()), float(x.std(ddof=1) / np.sqrt(x.size)) if x.size > 1 else float("nan")


def _compare(table, name: str, a: np.ndarray, b: np.ndarray) -> None:
    """One row of COMPARISON: each engine's mean +- error, the difference, Welch's and the Mann-Whitney test."""
    (ma, ea), (mb, eb) = _mean_error(a), _mean_error(b)
    welch, mw = stats.ttest_ind(a, b, equal_var=False).pvalue, stats.mannwhitneyu(a, b).pvalue
    table.add(name, ma, ea, mb, eb, ma - mb, (ma - mb) / np.hypot(ea, eb), welch, mw)


def _give_lammps_bed(scene, root: Path) -> None:
    """Place LAMMPS' settled bed of `scene` where LIGGGHTS looks for its own (the same grains and positions; the
    data file's header names LIGGGHTS' three atom types)."""
    src = prepare_bed(scene, "lammps", root)
    dst = bed_dir(scene, "liggghts", root)
    dst.mkdir(parents=True, exist_ok=True)
    text = (src / "bed.data").read_text().replace("\n2 atom types\n", "\n3 atom types\n")
    (dst / "bed.data").write_text(text.replace("Atoms # sphere", "Atoms").replace("Velocities # sphere", "Velocities"))
    shutil.copy(src / "bed.json", dst / "bed.json")


def ensemble(rec: Record, seeds: list[int], overrides: list[str], duration: float, steady: float, root: Path,
             shared_bed: bool, pair: str = decks.TRANSPORT_PAIR) -> None:
    def scene_of(seed):
        return resolve("smoke").with_overrides([f"time.duration={duration}", f"outputs.profiles.start={steady}",
                                                f"seed={seed}", *overrides])

    def one(engine, seed):
        return run(scene_of(seed), engine, root / f"{engine}-{seed}", beds=root / "beds", progress=False,
                   lammps_pair=pair)["Q"]["mean"]

    if shared_bed:
        with ThreadPoolExecutor(max_workers=2) as pool:
            list(pool.map(lambda seed: _give_lammps_bed(scene_of(seed), root / "beds"), seeds))
    jobs = [(e, s) for s in seeds for e in decks.ENGINES]
    with ThreadPoolExecutor(max_workers=2) as pool:
        q = dict(zip(jobs, pool.map(lambda job: one(*job), jobs)))
    table = rec.table("runs", f"Q per seed (smoke scene, {duration:g} time units, Q over t >= {steady:g})",
                      [("seed", "d")] + [(e, ".4f") for e in decks.ENGINES])
    for s in seeds:
        table.add(s, *(q[e, s] for e in decks.ENGINES))
    _compare(rec.table("comparison", "Mean +- scatter / sqrt(n)", COMPARISON), "Q",
             *(np.array([q[e, s] for s in seeds]) for e in decks.ENGINES))


def splash(rec: Record, impacts: int, overrides: list[str], pair: str, root: Path) -> None:
    scene = resolve("smoke").with_overrides(["initial.condition=rest", *overrides])
    bed = probes.read_bed(prepare_bed(resolve("smoke"), "lammps", root / "beds") / "bed.data")
    xs = np.linspace(3.0, scene.domain.Lx - 3.0, impacts)

    out = {e: [run_in_process(e, probes.splash, scene, bed, float(x), lammps_pair=pair, timeout=600) for x in xs]
           for e in decks.ENGINES}
    (ha, ea), (hb, eb) = (np.array(out[e], dtype=float).T for e in decks.ENGINES)
    table = rec.table("comparison", f"{impacts} impacts on one shared bed, mean +- scatter / sqrt(n)", COMPARISON)
    _compare(table, "rebound height", ha, hb)
    _compare(table, "ejecta", ea, eb)
    d = ha - hb
    err = d.std(ddof=1) / np.sqrt(d.size)
    print(f"paired rebound-height difference LAMMPS - LIGGGHTS: {d.mean():+.4g} +- {err:.2g}")
    rec.values(paired_rebound_height=[d.mean(), err])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    en = sub.add_parser("ensemble")
    en.add_argument("--seeds", default="10007,10009,10037", help="comma-separated primes above 10000")
    en.add_argument("--duration", type=float, default=240.0)
    en.add_argument("--steady", type=float, default=120.0)
    en.add_argument("--shared-bed", action="store_true", help="both engines start from LAMMPS' bed of each seed")
    sp = sub.add_parser("splash")
    sp.add_argument("--impacts", type=int, default=31)
    for p in (en, sp):
        p.add_argument("--pair", choices=decks.LAMMPS_PAIRS, default=decks.TRANSPORT_PAIR,
                       help=f"LAMMPS pair style (default {decks.TRANSPORT_PAIR}, the transport decks')")
        p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene override (repeatable)")
        p.add_argument("--out", default=None, help="keep the runs here (default: a temporary directory)")
        add_out_option(p, "--results")
    args = ap.parse_args()
    rec = Record(f"compare_engines_{args.what}", args.results)
    rec.values(pair=args.pair, overrides=args.set)
    with tempfile.TemporaryDirectory(prefix="aeolian-compare-") as tmp:
        root = Path(args.out or tmp)
        if args.what == "ensemble":
            ensemble(rec, [int(s) for s in args.seeds.split(",")], args.set, args.duration, args.steady, root,
                     args.shared_bed, args.pair)
        else:
            splash(rec, args.impacts, args.set, args.pair, root)
    rec.save()


if __name__ == "__main__":
    main()
