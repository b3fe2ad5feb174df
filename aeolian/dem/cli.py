"""``aeolian dem``: scenes, beds, decks and coupled transport runs.

    aeolian dem example smoke|quick|paper            print a ready, commented scene YAML
    aeolian dem scene --from NAME_OR_FILE [--set key=value ...] [--out scene.yaml]
    aeolian dem bed SCENE --engine lammps|liggghts --out BEDS_DIR
    aeolian dem deck SCENE --engine E --out DIR      render the bed and transport decks (to run by hand)
    aeolian dem run SCENE --engine E --out RUN_DIR [--beds BEDS_DIR] [--lammps-pair granular|legacy] [--ranks N]

Exit codes of `dem run` (aeolian.dem.record): 0 steady mean(s) with errors; 2 bad input; 3 blow-up (FAILED says
why); 4 complete, but a window is empty or has too few samples (the message says how long to run); 5 complete, but
Q is not steady at the end (raise time.max_duration); 6 another process writes RUN_DIR (nothing changed).
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

from aeolian import scene as scene_mod


def register(subparsers) -> None:
    p = subparsers.add_parser("dem", help="grain-scale (DEM) transport: scenes, beds, decks, coupled runs",
                              description=__doc__, formatter_class=_raw())
    sub = p.add_subparsers(dest="dem_command", metavar="SUBCOMMAND")

    ex = sub.add_parser("example", help="print a ready, commented scene YAML (smoke, quick, paper)")
    ex.add_argument("name", choices=scene_mod.EXAMPLES, help="scale: smoke (~1000 grains, CI), quick, paper")
    ex.set_defaults(func=_example)

    sc = sub.add_parser("scene", help="render a validated scene from an example or file, with overrides")
    sc.add_argument("--from", dest="source", required=True, metavar="NAME_OR_FILE",
                    help=f"an example name ({', '.join(scene_mod.EXAMPLES)}) or a scene YAML file")
    sc.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="override a dotted key, e.g. --set fluid.tau=0.06 --set domain.Lx=200 (repeatable)")
    sc.add_argument("--out", help="write the scene here (default: standard output)")
    sc.set_defaults(func=_scene)

    for name, helptext in (("bed", "prepare (or reuse) the settled bed of a scene"),
                           ("deck", "render the bed and transport decks of a scene into a directory"),
                           ("run", "run (or resume) a coupled transport run")):
        q = sub.add_parser(name, help=helptext)
        q.add_argument("scene", help="scene YAML file or example name")
        q.add_argument("--engine", choices=("lammps", "liggghts"), default="lammps", help="DEM engine (default lammps)")
        q.add_argument("--out", required=True, help={"bed": "directory that holds the beds (one subdirectory per "
                                                            "engine and bed hash)",
                                                     "deck": "directory for the rendered decks",
                                                     "run": "run directory (resumed if it holds a partial run)"}[name])
        q.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                       help="override a dotted scene key (repeatable)")
        if name in ("deck", "run"):
            q.add_argument("--lammps-pair", choices=("granular", "legacy"), default="granular",
                           help="LAMMPS contact style: pair granular (default; the contact lever r - delta/2 in "
                                "the torque, as LIGGGHTS) or legacy gran/<law>/history (faster; lever r, a higher Q: "
                                "docs/dem.md, 'LAMMPS against LIGGGHTS')")
        if name == "run":
            q.add_argument("--beds", help="directory of prepared beds (default: <out>/../beds)")
            q.add_argument("--no-progress", action="store_true", help="no progress bar")
            q.add_argument("--omp", type=int, default=0,
                           help="LAMMPS OpenMP threads (0: none); two were slower than one for both pair styles (BENCHMARKS.md)")
            q.add_argument("--ranks", type=int, default=1, metavar="N",
                           help="MPI ranks of the engine (LAMMPS only; default 1): N > 1 starts "
                                "the mpich wheel's mpiexec -n N and splits the box along the bed (docs/mpi.md); a "
                                "run resumes on any number of ranks")
            q.add_argument("--mpi-launcher", metavar="COMMAND",
                           help="with --ranks N > 1: what starts the ranks instead of the mpich wheel's mpiexec, "
                                "e.g. 'srun --mpi=pmi2' (-n N is appended unless COMMAND has {n}); the same as "
                                "the environment variable AEOLIAN_MPIEXEC")
            q.add_argument("--engine-command", dest="engine_commands", action="append", default=[], metavar="LINE",
                           help="an engine input line issued after the transport deck, NOT validated (expert use; "
                                "repeatable)")
        q.set_defaults(func={"bed": _bed, "deck": _deck, "run": _run}[name])
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _raw():
    import argparse
    return argparse.RawDescriptionHelpFormatter


def _load(args) -> scene_mod.Scene:
    sc = scene_mod.resolve(args.scene)
    return sc.with_overrides(args.sets) if args.sets else sc


def _example(args) -> int:
    sys.stdout.write(scene_mod.example_path(args.name).read_text())
    return 0


def _scene(args) -> int:
    sc = scene_mod.resolve(args.source)
    if args.sets:
        sc = sc.with_overrides(args.sets)
    if args.out:
        sc.save(args.out)
        print(f"wrote {args.out} (bed hash {sc.bed_hash()}, {sc.n_grains} grains)", file=sys.stderr)
    else:
        sys.stdout.write(sc.to_yaml())
    return 0


def _bed(args) -> int:
    from aeolian.dem.bed import prepare_bed

    path = prepare_bed(_load(args), args.engine, args.out)
    print(path)
    return 0


def _deck(args) -> int:
    from aeolian import decks

    sc = _load(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ext = decks.SUFFIX[args.engine]
    (out / "lattice.data").write_text(decks.lattice_data(sc, decks.ntypes(args.engine)))
    (out / f"bed.{ext}").write_text(decks.render_bed(sc, args.engine, "lattice.data", "bed.data"))
    (out / f"transport.{ext}").write_text(decks.render_transport(sc, args.engine, bed_data="bed.data", outdir=".",
                                                                 lammps_pair=args.lammps_pair)
                                          + f"\nrun             {int(round(sc.time.duration / sc.dt))}\n")
    print(f"wrote {out}/bed.{ext} and {out}/transport.{ext}; run `bed.{ext}` first (it writes bed.data)")
    return 0


def _run(args) -> int:
    from aeolian.coupling import BlowUp
    from aeolian.dem.runner import run

    from aeolian.dem import record

    if args.omp > 1 or (args.omp and args.engine != "lammps"):
        print(f"aeolian dem run: warning: --omp {args.omp} buys nothing here: "
              + ("LIGGGHTS runs one thread" if args.engine != "lammps" else
                 "two threads were slower than one for pair granular and for gran/hooke/history/omp, at 1e3 and 1e4 "
                 "grains")
              + "; run one thread per run (BENCHMARKS.md, OpenMP threads per coupled run)", file=sys.stderr)
    if args.mpi_launcher:
        os.environ["AEOLIAN_MPIEXEC"] = args.mpi_launcher  # read by aeolian.engines.ranks.launcher
    try:
        summary = run(_load(args), args.engine, args.out, beds=args.beds, progress=not args.no_progress,
                      engine_options={"omp_threads": args.omp} if args.omp and args.engine == "lammps" else None,
                      engine_commands=args.engine_commands, lammps_pair=args.lammps_pair, ranks=args.ranks)
    except BlowUp as exc:  # the message names the cause and the fix; FAILED holds it too, no summary is written
        print(f"aeolian dem run: {exc}\n(run directory {args.out}: see FAILED; no summary.json was written)",
              file=sys.stderr)
        return record.EXIT_BLOWUP
    status, message = record.run_status(summary)
    brief = {"engine": summary["engine"], "n_grains": summary["n_grains"], "t_end": summary["t_end"],
             "status": status, **{k: _brief(summary[k]) for k in ("Q", "moving")},
             **{k: _brief(summary["budget"][k]) for k in ("drag_fx", "glued_fx", "residual")},
             "window": [summary["window"]["t_start"], summary["window"]["t_end"]]}
    print(json.dumps(brief, indent=1))
    for line in summary.get("warnings", []):
        print(f"aeolian dem run: warning: {line}", file=sys.stderr)
    if status != record.OK:
        print(f"aeolian dem run: {args.out}: {status}: {message}", file=sys.stderr)
    return record.exit_code(summary)


def _brief(est: dict) -> str:
    """'mean +- err (status)' of an aeolian.dem.record.estimate dict."""
    if est.get("mean") is None or not math.isfinite(est["mean"]):
        return f"n/a ({est.get('status')})"
    err = est.get("err")
    err = f" +- {err:.2g}" if err is not None and math.isfinite(err) else ""
    return f"{est['mean']:.4g}{err} ({est.get('status')})"
