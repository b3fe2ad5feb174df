"""What the glued layer does to the bed and the transport: the random glued layer (the default) against a regular
glued row on the floor (``domain.glued_layer: row``), each a seed ensemble of long smoke runs.

    .venv/bin/python benchmarks/calibrate_errors.py --seeds 16 --out RANDOM
    .venv/bin/python benchmarks/calibrate_errors.py --seeds 8 --out ROW --set domain.glued_layer=row
    .venv/bin/python benchmarks/bed_effect.py --random RANDOM --row ROW [--out docs/validation]

Per ensemble: the layering number of its beds (``bed.json``, :func:`aeolian.dem.bed.layering`) against that of
random heights; Q, z_bed, phi(0), tau_g(0) and lambda of its runs (as ``calibrate_errors.py`` analyses them), each
ensemble's mean with its standard error (seed scatter / sqrt(runs)), row - random in combined standard errors and,
over the seeds both hold (the same cloud and launch on another floor), the mean paired difference; and the mean
phi(z) about the bed surface (z = 0 at Eq. S10's surface) with its seed scatter, drawn in OUT/bed_effect.png.
Writes OUT/bed_effect.json (tables and provenance).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from analysis.run import summarize_run
from calibrate_errors import compare  # benchmarks/: this script's folder is on sys.path
from record import commit, machine, utc_now

Z = np.arange(-8.0, 4.0 + 1e-9, 0.1)  # bed coordinates of the mean profile (d)


def layering(root: Path) -> dict:
    """Mean and range of the layering number of the ensemble's beds, over that of random heights."""
    metas = [json.loads(p.read_text()) for p in sorted((root / "beds").glob("*/bed.json"))]
    ratio = np.array([m["layering"] / m["layering_random"] for m in metas])
    return {"beds": len(metas), "layering": float(np.mean([m["layering"] for m in metas])),
            "ratio_mean": float(ratio.mean()), "ratio_min": float(ratio.min()), "ratio_max": float(ratio.max())}


def profiles(root: Path) -> np.ndarray:
    """phi(z) of each finished run of the ensemble on the grid Z (bed coordinates), one row per run."""
    out = []
    for run in sorted(root.glob("seed-*")):
        if not (run / "DONE").exists():
            continue
        _, prof = summarize_run(run)
        if prof is not None:
            out.append(np.interp(Z, prof["z"].to_numpy(float), prof["phi"].to_numpy(float), left=np.nan,
                                 right=0.0))
    return np.array(out)


def figure(curves: dict[str, np.ndarray], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.2, 4.6))
    for (label, phi), color in zip(curves.items(), ("C0", "C3")):
        mean, se = np.nanmean(phi, axis=0), np.nanstd(phi, axis=0, ddof=1) / np.sqrt(len(phi))
        ax.plot(mean, Z, color=color, label=f"{label} ({len(phi)} seeds)")
        ax.fill_betweenx(Z, mean - se, mean + se, color=color, alpha=0.25, lw=0)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel(r"$\varphi$ (mean over seeds, $\pm$ standard error)")
    ax.set_ylabel(r"$z - z_{\rm bed}$ ($d$; Eq. S10 surface at 0)")
    ax.set_title("smoke scene, s = 2000, tau = 0.05, 600 time units", fontsize=8)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--random", required=True, type=Path, help="calibrate_errors.py --out of the default beds")
    ap.add_argument("--row", required=True, type=Path, help="... of --set domain.glued_layer=row")
    ap.add_argument("--out", type=Path, default=Path("docs/validation"))
    args = ap.parse_args(argv)
    for root in (args.random, args.row):
        if not (root / "calibrate_errors.json").exists():
            raise SystemExit(f"{root}: no calibrate_errors.json; run benchmarks/calibrate_errors.py --out {root} first")
    ens = {k: json.loads((root / "calibrate_errors.json").read_text()) for k, root in
           (("random", args.random), ("row", args.row))}
    rows = compare(ens["random"], ens["row"])
    beds = {"random": layering(args.random), "row": layering(args.row)}
    curves = {"random glued layer": profiles(args.random), "regular glued row": profiles(args.row)}
    args.out.mkdir(parents=True, exist_ok=True)
    figure(curves, args.out / "bed_effect.png")
    print("| beds | count | layering | / random heights (mean, range) |\n|---|---|---|---|")
    for k, b in beds.items():
        print(f"| {k} | {b['beds']} | {b['layering']:.3f} | {b['ratio_mean']:.2f} ({b['ratio_min']:.2f}-"
              f"{b['ratio_max']:.2f}) |")
    print("\n| observable | random | row | row - random | / combined error | paired row - random |\n"
          "|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['observable']} | {r['A']:.4g} ± {r['A_err']:.2g} ({r['n_A']}) | {r['B']:.4g} ± {r['B_err']:.2g} "
              f"({r['n_B']}) | {r['B_minus_A']:+.3g} | {r['pull']:+.2f} | {r['paired_mean']:+.3g} ± "
              f"{r['paired_err']:.2g} ({r['paired']} seeds) |")
    phi = {k: {"mean": np.nanmean(v, axis=0).round(5).tolist(),
               "se": (np.nanstd(v, axis=0, ddof=1) / np.sqrt(len(v))).round(5).tolist(), "runs": len(v)}
           for k, v in curves.items()}
    meta = {"commit": commit(), "date": utc_now(), "machine": machine(),
            "command": " ".join(["python", *sys.argv]),
            "runs_commits": {k: e.get("runs_commit") for k, e in ens.items()},
            "beds": beds, "observables": rows, "z": Z.round(3).tolist(), "phi": phi}
    (args.out / "bed_effect.json").write_text(json.dumps(meta, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
