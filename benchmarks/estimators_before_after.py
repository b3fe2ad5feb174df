"""Old against new estimators of the Fig. 3 / Eq. M4 observables on the same run directories.

    PYTHONPATH=. python benchmarks/estimators_before_after.py /tmp/base/main/results/dem/runs [--block-time 6]

Old: the estimators of commit f0dc05a (Eq. S10 gradient after masking phi <= 0.01; tau_g(0) = tau - tau_f at the
runner's z_b; focal point at the smallest absolute spread; Q(tau) fits over every run with Q > 0), re-implemented
here in a few lines for the comparison only. New: analysis.bed / observables / fits. Errors of the new per-run
values come from time blocks: runs with per-atom dumps (the s = 2000 creep runs) get them from their dump frames
(with contact stresses, so tau_g(0) includes the contact part); runs without dumps or profile_blocks.csv have
values without errors. Prints markdown tables.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.bed import with_bed_frame
from analysis.fits import fit_rheology, fit_splash, fit_transport, rheology_points, sustained_transport
from aeolian.dem import record as rec
from aeolian.paper import REPORTED
from analysis.observables import bed_observables, focal_observables


def old_bed_surface(prof):
    """The estimator of f0dc05a: np.gradient after dropping phi <= 0.01, parabola refinement."""
    prof = prof[prof["phi"] > 0.01]
    z, vx = prof["z"].to_numpy(float), prof["vx"].to_numpy(float)
    ok = np.isfinite(vx)
    d = np.full_like(vx, np.nan)
    d[ok] = np.gradient(vx[ok], z[ok])
    prod = prof["pgk"].to_numpy(float) * d
    prod[~np.isfinite(prod)] = -np.inf
    k = int(np.argmax(prod))
    if 0 < k < len(z) - 1:
        y0, y1, y2 = prod[k - 1:k + 2]
        den = y0 - 2 * y1 + y2
        if den < 0:
            return float(z[k] + np.clip(0.5 * (y0 - y2) / den, -0.5, 0.5) * (z[k + 1] - z[k]))
    return float(z[k])


def old_skin(bed):
    z, vx = bed["z"].to_numpy(float), bed["vx"].to_numpy(float)
    sel = (z >= -3) & (z <= -0.25) & (vx > 0)
    b, a = np.polyfit(z[sel], np.log(vx[sel]), 1)
    return 1 / b


def old_focal(beds):
    grid = np.arange(-2.5, 1e-12, 0.05)
    phis = np.array([np.interp(grid, p["z"], p["phi"]) for p in beds])
    k = int(np.argmin(phis.std(axis=0, ddof=1)))
    return grid[k], phis[:, k].mean()


def fmt(v, e=None, p=3):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    s = f"{v:.{p}g}"
    return s + (f" ± {e:.2g}" if e is not None and math.isfinite(e) else "")


def dump_blocks(rundir: Path, block_time: float):
    """Profile and time blocks from the run's dumps (atoms + contacts), or (None, None)."""
    dumps = rundir / "dumps"
    if not dumps.is_dir():
        return None, None
    from analysis.bootstrap import TimeBlocks
    from analysis.profiles import ProfileAnalysis
    from analysis.readers import ContactReader, open_dump

    summ = json.loads((rundir / "summary.json").read_text())
    sc = summ["scene"]
    dt = sc["contact"]["t_c"] / 20.0 if sc["time"]["dt"] == "auto" else float(sc["time"]["dt"])
    reader = open_dump([str(p) for p in sorted(dumps.glob("atoms.*"))])
    contacts = sorted(dumps.glob("contacts.*"))
    cr = ContactReader([str(p) for p in contacts]) if contacts else None
    area = float(sc["domain"]["Lx"]) * float(sc["domain"]["Ly"])
    ana = ProfileAnalysis(reader, float(sc["outputs"]["profile_dz"]), contacts=cr, area=area, zmin=0.0,
                          zmax=float(sc["wind"]["top"]), block_time=block_time, dt=dt).run()
    return ana.results.profiles, TimeBlocks(ana.results.block_profiles)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", help="folder of run folders (results/dem/runs)")
    ap.add_argument("--block-time", type=float, default=6.0, help="time blocks of the dump profiles")
    ap.add_argument("--n-boot", type=int, default=100)
    a = ap.parse_args(argv)
    rows, creep = [], []
    for d in sorted(Path(a.runs).iterdir()):
        if not (d / "profiles.csv").exists() or not (d / "summary.json").exists():
            continue
        summ = json.loads((d / "summary.json").read_text())
        sc = summ["scene"]
        prof = pd.read_csv(d / "profiles.csv")
        ser = pd.read_csv(d / "series.csv")
        t = ser["t"].to_numpy(float)
        t0 = t[0] + 0.5 * (t[-1] - t[0])
        r = {"run": d.name, "s": sc["fluid"]["s"], "v_s": sc["fluid"]["v_s"], "tau": sc["fluid"]["tau"],
             "drag": sc["fluid"]["drag_law"], "closure": sc["wind"]["closure"], "engine": summ["engine"],
             "init": sc["initial"]["condition"]}
        old = json.loads((d / "analysis.json").read_text()) if (d / "analysis.json").exists() else {}
        r.update(old_z=old.get("z_bed"), old_phi0=old.get("phi0"), old_taug0=old.get("taug0"),
                 old_lambda=old.get("lambda"), old_Q=old.get("Q"), old_Q_err=old.get("Q_err"))
        q = rec.series_statistics(ser, float(sc["fluid"]["tau"]), rec.steady_window(ser, t0, "t >= half the run"))["Q"]
        late = ser[ser["t"] >= t[-1] - 0.2 * (t[-1] - t0)]
        r.update(Q=q["mean"], Q_err=q["err"], Q_tau=q["tau_int"], Q_tail=float(late["Q"].mean()))
        try:
            obs = bed_observables(prof, None, tau_int=r["Q_tau"])
            r.update({f"new_{k}": obs[k] for k in ("z_bed", "phi0", "taug0", "lambda", "z_bed_at_edge")})
            r["new_taug0_source"] = obs["taug0_source"]
        except ValueError as exc:
            r["new_note"] = str(exc)
        dprof, blocks = dump_blocks(d, a.block_time)
        if dprof is not None:
            try:
                ob = bed_observables(dprof, blocks, tau_int=r["Q_tau"], n_boot=a.n_boot)
                r.update({f"dump_{k}": ob[k] for k in ob if not isinstance(ob[k], str)})
                r["dump_taug0_source"] = ob["taug0_source"]
                creep.append((r, prof, dprof, blocks, ob))
            except ValueError as exc:
                r["dump_note"] = str(exc)
        rows.append(r)
    runs = pd.DataFrame(rows)
    print("## Per run: old against new (in-situ profile; dumps ± bootstrap error where the run has dumps)\n")
    print("| run | old z=0 | new z=0 (in-situ) | new z=0 (dumps) | old phi(0) | new phi(0) | new phi(0) (dumps) | "
          "old tau_g(0) | new tau_g(0) | new tau_g(0) (dumps) | old lambda | new lambda (dumps) | Q ± err (old) | "
          "Q ± err (block bootstrap) | tau_int |")
    print("|" + "---|" * 15)
    for _, r in runs.iterrows():
        name = f"s={r['s']:g} tau={r['tau']:g} {r['closure'][:5]} {r['engine'][:3]} {r['init'][:3]}"
        print(f"| {name} | {fmt(r.old_z)} | {fmt(r.get('new_z_bed'))}{' (edge)' if r.get('new_z_bed_at_edge') is True else ''} | "
              f"{fmt(r.get('dump_z_bed'), r.get('dump_z_bed_err'))} | {fmt(r.old_phi0)} | {fmt(r.get('new_phi0'))} | "
              f"{fmt(r.get('dump_phi0'), r.get('dump_phi0_err'))} | {fmt(r.old_taug0)} | {fmt(r.get('new_taug0'))} | "
              f"{fmt(r.get('dump_taug0'), r.get('dump_taug0_err'))} | {fmt(r.old_lambda)} | "
              f"{fmt(r.get('dump_lambda'), r.get('dump_lambda_err'))} | {fmt(r.old_Q, r.old_Q_err)} | "
              f"{fmt(r.Q, r.Q_err)} | {fmt(r.Q_tau, p=2)} |")
    print("\nnew tau_g(0) (in-situ) is the kinetic part only (these runs pass no drag): a lower bound; "
          "(dumps) is tau_g^k + tau_g^c.\n")
    # focal point and rheology on the creep runs
    if len(creep) >= 2:
        beds_old = [with_bed_frame(c[1], old_bed_surface(c[1])) for c in creep]
        zf_old, phif_old = old_focal(beds_old)
        fo = focal_observables([c[2] for c in creep], [c[3] for c in creep], n_boot=a.n_boot)
        lam = np.array([c[4]["lambda"] for c in creep])
        print(f"## Focal point (runs {', '.join(str(c[0]['tau']) for c in creep)} at s = 2000)\n")
        print(f"- old: z_f = {zf_old:.2f}, phi_f = {phif_old:.3g}")
        print(f"- new (dumps, median of pairwise crossings): z_f = {fmt(fo['z_f'], fo['z_f_err'])}, phi_f = "
              f"{fmt(fo['phi_f'], fo['phi_f_err'])}, min relative spread at {fmt(fo['z_cv'], fo['z_cv_err'])}, "
              f"{fo['n_cross']} pairwise crossings, at window edge: {fo['focal_at_edge']}; -lambda = {-np.nanmean(lam):.2f} "
              f"(paper: phi_f ~ {REPORTED['phi_f'].value:g} at {REPORTED['z_f'].value:g})\n")
        pts_old, pts_new = [], []
        for c in creep:
            p = c[2]
            pts_new.append(rheology_points(p).assign(tau=c[0]["tau"]))
            # old: all bed bins below z = 0 from the old surface, np.gradient derivative
            zb = old_bed_surface(p)
            b = p.copy()
            b["z"] = b["z"] - zb
            b["dvxdz"] = np.gradient(b["vx"].to_numpy(float), b["z"].to_numpy(float))
            with np.errstate(invalid="ignore", divide="ignore"):
                q = pd.DataFrame({"mu": b["tgc"] / b["pgc"], "Delta": np.sqrt(b["Txx"] / b["pgc"]),
                                  "I": b["dvxdz"] / np.sqrt(b["pgc"])})
            ok = (b["z"] < 0) & (b["pgc"] > 1e-3) & (q["I"] > 0) & (q["mu"] > 0) & (q["mu"] <= 0.3) & (q["Delta"] > 0)
            pts_old.append(q[ok & np.isfinite(q).all(axis=1)])
        print("## mu(Delta, I) collapse\n")
        try:
            fo_, fn = fit_rheology(pd.concat(pts_old)), fit_rheology(pd.concat(pts_new))
        except ValueError as exc:
            print(f"- not fitted: {exc} (old {sum(map(len, pts_old))}, new {sum(map(len, pts_new))} points)\n")
            fo_ = fn = None
    if len(creep) >= 2 and fn is not None:
        print(f"- old points: beta = {fo_['beta']:.2f} ± {fo_['beta_err']:.2g}, alpha = {fo_['alpha']:.2f}, rms ln mu "
              f"= {fo_['rms_ln_mu']:.2f} ({fo_['npoints']} points); plain mu(I) rms {fo_['rms_ln_mu_plain']:.2f}")
        print(f"- new points: beta = {fn['beta']:.2f} ± {fn['beta_err']:.2g}, alpha = {fn['alpha']:.2f} ± "
              f"{fn['alpha_err']:.2g}, rms ln mu = {fn['rms_ln_mu']:.2f} ({fn['npoints']} points); plain mu(I) rms "
              f"{fn['rms_ln_mu_plain']:.2f}\n")
    # Eq. M1a
    print("## Eq. M1a per (s, v_s, drag, closure, engine, init): V / (1.6 s^(1/3))\n")
    grp = ["s", "v_s", "drag", "closure", "engine"]
    old_runs = runs.assign(Q=runs["old_Q"], Q_err=runs["old_Q_err"]).drop(columns=["Q_tail"])
    old_runs = old_runs[old_runs["Q"] > 0]
    fo_t, _ = fit_transport(old_runs.assign(Q_err=old_runs["Q_err"]), tuple(grp), n_boot=0)
    fn_t, _ = fit_transport(runs, tuple(grp), n_boot=a.n_boot)
    print("| group | old: runs, tau_t, V/V_pred | new: runs (dropped), tau_t, V/V_pred, status |")
    print("|---|---|---|")
    for (_, o), (_, n) in zip(fo_t.iterrows(), fn_t.iterrows()):
        g = " ".join(f"{n[k]}" for k in grp)
        print(f"| {g} | {o['nruns']}, {fmt(o['tau_t'])}, {fmt(o['V_over_pred'])} | {n['nruns']} ({n['n_dropped']}), "
              f"{fmt(n['tau_t'], n['tau_t_err'])}, {fmt(n['V_over_pred'], n['V_over_pred_err'])}, {n['status']} |")
    # Eq. M4
    print("\n## Eq. M4 fit\n")
    alive = sustained_transport(runs)
    use = runs[alive]
    try:
        f_old = fit_splash(runs["old_taug0"], runs["old_phi0"], n_boot=a.n_boot)
        print(f"- old (all runs, old phi0 / taug0): phi_stat = {fmt(f_old['phi_stat'], f_old['phi_stat_err'])}, "
              f"phi_f = {fmt(f_old['phi_f'], f_old['phi_f_err'])}, tau_Y = {fmt(f_old['tau_Y'], f_old['tau_Y_err'])}: "
              f"{f_old['status']}")
    except (ValueError, RuntimeError) as exc:
        print(f"- old: {exc}")
    c = use[np.isfinite(use.get("dump_phi0", pd.Series(dtype=float)))] if "dump_phi0" in use else use.iloc[:0]
    try:
        f_new = fit_splash(c["dump_taug0"], c["dump_phi0"], c["dump_phi0_err"], c["dump_taug0_err"],
                           n_boot=a.n_boot)
        print(f"- new (sustained runs with errors, {f_new['nruns']}): phi_stat = "
              f"{fmt(f_new['phi_stat'], f_new['phi_stat_err'])}, phi_f = {fmt(f_new['phi_f'], f_new['phi_f_err'])}, "
              f"tau_Y = {fmt(f_new['tau_Y'], f_new['tau_Y_err'])}: {f_new['status']}")
    except (ValueError, RuntimeError) as exc:
        print(f"- new: {exc}")
    print(f"\nsustained transport (Q > 2 Q_err, Q_tail > Q/4): {int(alive.sum())} of {len(runs)} runs; dropped: "
          f"{', '.join(runs.loc[~alive, 'run'].str.slice(0, 40))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
