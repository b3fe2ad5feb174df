"""`aeolian analyze ...`: profiles from dumps, per-run observables, tables across runs and the fits (Eqs. M1, M4,
mu(Delta, I)). Natural units throughout (d = 1, rho_p = 1, buoyancy-reduced g = 1)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd


def register(subparsers) -> None:
    p = subparsers.add_parser("analyze", help="profiles, stresses, bed surface, transport rate and fits from DEM output",
                              description=__doc__)
    sub = p.add_subparsers(dest="analyze_command", metavar="SUBCOMMAND")

    q = sub.add_parser("profiles", help="height profiles (Eqs. S3-S9) from per-atom (+ per-contact) dumps",
                       description="Frame-averaged height profiles: z, z_lo, z_hi, n, phi, vx, vy, vz, Txx, Tyy, Tzz, "
                                   "Txz, pgk, tgk, pgc, tgc, pg, tg, q (see docs/analysis.md).")
    q.add_argument("--atoms", nargs="+", required=True, metavar="DUMP",
                   help="per-atom dump(s) (dump custom with id radius|diameter x|xs|xu.. vx vy vz): files, a directory "
                        "or a glob")
    q.add_argument("--contacts", nargs="+", metavar="LOCALDUMP", help="per-contact dump local file(s) of the same run")
    q.add_argument("--dz", type=float, required=True, help="bin width (grain diameters), e.g. 0.1")
    q.add_argument("--start", type=int, default=None, metavar="STEP", help="first time step to average (steady state)")
    q.add_argument("--start-fraction", type=float, default=None, metavar="F",
                   help="average only frames after this fraction of the dumped step range (e.g. 0.5)")
    q.add_argument("--zmin", type=float, default=None, help="lowest bin edge (default: box bottom)")
    q.add_argument("--zmax", type=float, default=None, help="highest bin edge (default: box top)")
    q.add_argument("--area", type=float, default=None,
                   help="bed area Delta_x Delta_y (d^2) for phi and stresses (default: the dump's box; quasi-2D dumps "
                        "with all grains in one y plane use Delta_y = 1)")
    q.add_argument("--backend", choices=("fast", "mdanalysis"), default="fast", help="dump reader (default fast)")
    q.add_argument("--radius", type=float, default=None, help="grain radius if the dump has no radius column")
    q.add_argument("--contact-columns", default=None, metavar="MAP",
                   help="names of contact columns, e.g. 'c_pl[1]=id1,c_pl[2]=id2,c_pf[1]=fx,c_pf[2]=fy,c_pf[3]=fz'")
    q.add_argument("--contact-preset", default=None, metavar="NAME",
                   help="'liggghts' (pair/gran/local pos id force_normal force_tangential) or 'liggghts:KW,KW,...'")
    q.add_argument("--timeseries-out", default=None, metavar="CSV", help="also write Q per frame (step, time, Q)")
    q.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="processes sharing the frames (default 1; not with --contacts, which go frame by frame)")
    q.add_argument("--out", required=True,
                   help="output table: FILE.csv, or FILE.parquet for Parquet (written through a temporary name)")
    q.set_defaults(func=_profiles)

    r = sub.add_parser("run", help="observables of one DEM run directory -> SUMMARY.json",
                       description="Reads RUNDIR/summary.json, series.csv, profiles.csv (or dumps/) through the run "
                                   "record and writes Q (mean, err, tau_int, t_start, t_end, n, status), z_bed "
                                   "(= z_surface), phi0, taug0, vx0, lambda, lambda_err, ... as JSON.")
    r.add_argument("rundir")
    r.add_argument("--start-fraction", type=float, default=None,
                   help="steady state from this fraction of the run (default: the run record's rule, MSER-5 on "
                        "Q(t), the window of the run's summary.json); the window's rule says which")
    r.add_argument("--dz", type=float, default=0.1, help="bin width when profiles come from dumps (default 0.1)")
    r.add_argument("--skin-window", type=float, nargs=2, default=(-3.0, -0.25), metavar=("ZLO", "ZHI"),
                   help="bed heights (z = 0 at the surface) of the skin-depth fit (default -3 -0.25)")
    r.add_argument("--profiles-out", default=None, help="also write the profile in bed coordinates (CSV)")
    r.add_argument("--out", required=True, help="SUMMARY.json")
    r.set_defaults(func=_run)

    c = sub.add_parser("collect", help="SUMMARY.json files -> one CSV row per run")
    c.add_argument("summaries", nargs="+")
    c.add_argument("--out", required=True)
    c.set_defaults(func=_collect)

    s = sub.add_parser("fit-splash", help="Eq. M4 fit of phi(0) against tau_g(0) across runs",
                       description="Fits phi(0) = phi_stat + phi_f [1 - exp(-tau_g(0)/tau_Y)] (Eq. M4) to the columns "
                                   "phi0, taug0 (optional phi0_err) of runs.csv.")
    s.add_argument("runs")
    s.add_argument("--out", required=True, help="fit JSON: phi_stat, phi_f, tau_Y and *_err")
    s.set_defaults(func=_fit_splash)

    h = sub.add_parser("fit-rheology", help="mu(Delta, I) master relation in the bed from contact profiles",
                       description="Fits mu = A I^alpha Delta^-beta (Kim & Kamrin 2020 power-law fluctuation scaling) "
                                   "to the bed bins of profiles with contact stresses (from `analyze profiles "
                                   "--contacts`).")
    h.add_argument("profiles", nargs="+")
    h.add_argument("--mu-max", type=float, default=0.3, help="subyield bins only: mu <= this (default 0.3)")
    h.add_argument("--pmin", type=float, default=1e-3, help="bins with p_g^c above this only (default 1e-3)")
    h.add_argument("--points-out", default=None, help="also write the points (CSV)")
    h.add_argument("--out", required=True)
    h.set_defaults(func=_fit_rheology)

    t = sub.add_parser("fit-transport", help="Eq. M1 fit of Q(tau) per (s, v_s, ...): tau_t and V, and the collapse",
                       description="Per group of runs fits Q = (tau - tau_t)[1 + 7.6 (tau - tau_t)] V (Eq. M1a) and "
                                   "compares V with 1.6 s^(1/3) (Eq. M1b).")
    t.add_argument("runs")
    t.add_argument("--group", default=None,
                   help="comma-separated group columns (default: those of s,v_s,drag,closure,engine present)")
    t.add_argument("--min-runs", type=int, default=3, help="groups with fewer runs get no fit (default 3)")
    t.add_argument("--collapse-out", default=None, help="also write the per-run collapse table (CSV)")
    t.add_argument("--out", required=True, help="CSV (or .json) with one row per group")
    t.set_defaults(func=_fit_transport)

    f = sub.add_parser("focal", help="focal point phi_f of phi(z) profiles of several runs (Fig. 3b)")
    f.add_argument("profiles", nargs="+", help="profile CSVs (absolute z; the bed surface is found by Eq. S10); "
                   "a profile_blocks.csv beside each gives the errors")
    f.add_argument("--out", required=True)
    f.set_defaults(func=_focal)
    for parser in sub.choices.values():  # every command that writes into a run directory takes its lock
        parser.set_defaults(func=_in_run_directories(parser.get_default("func")))
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])


OUTPUTS = ("out", "profiles_out", "timeseries_out", "points_out", "collapse_out")  # the commands' output options


def _in_run_directories(handler):
    """`handler` run with a shared lock on every run directory its outputs go into (aeolian.dem.record): it fails
    fast (Locked, exit 6) while a run writes the directory; analyses share a directory with each other."""
    from contextlib import ExitStack

    from aeolian.dem.record import RunRecord, run_directory_of

    def locked(args) -> int:
        dirs = {run_directory_of(getattr(args, k)) for k in OUTPUTS if getattr(args, k, None)}
        with ExitStack() as stack:
            for d in sorted(x for x in dirs if x is not None):
                stack.enter_context(RunRecord(d).lock(shared=True))
            return handler(args)
    locked.__wrapped__ = handler
    return locked


# ------------------------------------------------------------------------------------------------ handlers
def _profiles(args) -> int:
    from .profiles import ProfileAnalysis
    from .readers import ContactReader, open_dump, parse_column_map
    from .run import write_table

    if args.start is not None and args.start_fraction is not None:
        raise ValueError("give either --start STEP or --start-fraction F, not both")
    reader = open_dump(args.atoms, backend=args.backend, radius=args.radius)
    contacts = None
    if args.contacts:
        contacts = ContactReader(args.contacts, columns=parse_column_map(args.contact_columns),
                                 preset=args.contact_preset)
    tmin = args.start
    if args.start_fraction is not None:
        if not 0 <= args.start_fraction < 1:
            raise ValueError(f"--start-fraction {args.start_fraction}: give a fraction in [0, 1)")
        st = reader.index.steps
        tmin = int(st[0] + args.start_fraction * (st[-1] - st[0]))
    ana = ProfileAnalysis(reader, args.dz, contacts=contacts, zmin=args.zmin, zmax=args.zmax,
                          area=args.area).run(tmin=tmin, n_workers=args.jobs)
    write_table(ana.results.profiles, args.out)
    if args.timeseries_out:
        write_table(ana.results.timeseries, args.timeseries_out)
    for line in ana.results.report:
        print(f"note: {line}", file=sys.stderr)
    print(f"{args.out}: {len(ana.results.profiles)} bins, {ana.results.n_frames} frames"
          f"{f', {ana.results.n_contact_frames} contact frames' if contacts else ''}")
    return 0


def _run(args) -> int:
    from .run import dumps_json, summarize_run, write_atomic, write_table

    summary, bed = summarize_run(args.rundir, args.start_fraction, args.dz, tuple(args.skin_window))
    write_atomic(args.out, dumps_json(summary))
    if args.profiles_out and bed is not None:
        write_table(bed, args.profiles_out)
    q = summary.get("Q") or {}
    nan = float("nan")
    print(f"{args.out}: Q = {_num(q.get('mean')):.4g} +- {_num(q.get('err')):.2g} ({q.get('status', 'no Q')}, "
          f"{summary.get('steady_rule', 'no series')}), z_bed = {summary.get('z_bed', nan):.3g}, "
          f"lambda = {summary.get('lambda', nan):.3g}")
    return 0


def _num(x) -> float:
    return float("nan") if x is None else float(x)


def _collect(args) -> int:
    from .run import collect, write_table

    df = collect(args.summaries)
    write_table(df, args.out)
    print(f"{args.out}: {len(df)} runs")
    return 0


def _need(df: pd.DataFrame, cols, path) -> None:
    missing = [c for c in cols if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: lacks column(s) {missing} (has {list(df.columns)}); make it with "
                         f"`aeolian analyze collect`")


def _fit_splash(args) -> int:
    from .fits import fit_splash, sustained_transport
    from .run import dumps_json, write_atomic

    runs = pd.read_csv(args.runs)
    _need(runs, ["phi0", "taug0"], args.runs)
    if "Q" in runs:  # Eq. M4 holds for sheared beds: a run whose transport died has no Eq. S10 surface
        alive = sustained_transport(runs)
        if (~alive).any():
            print(f"{args.runs}: {int((~alive).sum())} run(s) without sustained transport left out "
              f"(analysis.fits.sustained_transport)")
        runs = runs[alive].reset_index(drop=True)
    def errors(col):
        return runs[col] if col in runs and np.isfinite(runs[col]).any() else None

    fit = fit_splash(runs["taug0"], runs["phi0"], errors("phi0_err"), errors("taug0_err"))
    write_atomic(args.out, dumps_json(fit))
    print(f"{args.out}: phi_stat = {fit['phi_stat']:.3g} +- {fit['phi_stat_err']:.2g}, phi_f = {fit['phi_f']:.3g} +- "
          f"{fit['phi_f_err']:.2g}, tau_Y = {fit['tau_Y']:.3g} +- {fit['tau_Y_err']:.2g} (paper "
          + ", ".join(f"{v:g}" for v in fit["paper"].values()) + ")")
    return 0


def _sibling(path: Path, key: str):
    """Entry `key` of the run's analysis.json (or summary.json) beside `path`, None if there is none."""
    for name in ("analysis.json", "summary.json"):
        f = path.parent / name
        if f.exists():
            try:
                return json.loads(f.read_text()).get(key)
            except ValueError:
                return None
    return None


def _fit_rheology(args) -> int:
    from .fits import fit_rheology, rheology_mu, rheology_points
    from .run import dumps_json, write_atomic, write_table

    pts = []
    for p in args.profiles:
        prof = pd.read_csv(p)
        _need(prof, ["z", "vx", "pgk", "pgc", "tgc", "Txx"], p)
        # the run's one bed surface (analysis.json, from its in-situ profile and time blocks), not one of its own
        z_bed = _sibling(Path(p), "z_bed")
        one = rheology_points(prof, z_bed=z_bed if z_bed is not None and math.isfinite(z_bed) else None,
                              pmin=args.pmin, mu_max=args.mu_max)
        one["source"] = p
        one["tau"] = _sibling(Path(p), "tau")
        pts.append(one)
    points = pd.concat(pts, ignore_index=True)
    fit = fit_rheology(points)
    points["mu_fit"] = rheology_mu(points["I"], points["Delta"], fit["A"], fit["alpha"], fit["beta"])
    fit["points"] = points.drop(columns=["source"]).to_dict(orient="records")
    write_atomic(args.out, dumps_json(fit))
    if args.points_out:
        write_table(points, args.points_out)
    print(f"{args.out}: {fit['form']}: A = {fit['A']:.3g}, alpha = {fit['alpha']:.3g} +- {fit['alpha_err']:.2g}, "
          f"beta = {fit['beta']:.3g} +- {fit['beta_err']:.2g} ({fit['npoints']} points)")
    return 0


def _fit_transport(args) -> int:
    from .fits import fit_transport
    from .states import GROUP
    from .run import dumps_json, write_atomic, write_table

    runs = pd.read_csv(args.runs)
    if args.group:
        group = tuple(g.strip() for g in args.group.split(","))
    else:
        group = tuple(c for c in GROUP if c in runs.columns)
    if "s" not in group:
        raise ValueError(f"{args.runs}: no column s; fit-transport needs s (and v_s) to group runs")
    fits, collapse = fit_transport(runs, group)
    few = fits["nruns"] < args.min_runs
    fits.loc[few, ["tau_t", "tau_t_err", "V", "V_err", "V_over_pred"]] = np.nan
    if len(collapse) and few.any():
        bad = fits.loc[few, list(group)]
        collapse = collapse.merge(bad.assign(_drop=1), on=list(group), how="left")
        collapse = collapse[collapse["_drop"].isna()].drop(columns="_drop")
    if str(args.out).endswith(".json"):
        write_atomic(args.out, dumps_json({"equation": "M1", "groups": fits.to_dict(orient="records")}))
    else:
        write_table(fits, args.out)
    if args.collapse_out:
        write_table(collapse, args.collapse_out)
    print(f"{args.out}: {int((~few).sum())} of {len(fits)} groups fitted")
    return 0


def _focal(args) -> int:
    from pathlib import Path

    from .observables import focal_observables, read_blocks
    from .run import dumps_json, write_atomic

    profs = [pd.read_csv(p) for p in args.profiles]
    # the time blocks beside each profile (profile_blocks.csv of its run) give the errors
    blocks = [read_blocks(Path(p).with_name("profile_blocks.csv")) for p in args.profiles]
    fp = focal_observables(profs, blocks if all(b is not None for b in blocks) else None)
    write_atomic(args.out, dumps_json(fp))
    print(f"{args.out}: phi_f = {fp['phi_f']:.3g} at z = {fp['z_f']:.3g} ({fp['nruns']} runs)")
    return 0
