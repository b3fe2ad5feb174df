"""Minimal-model benchmarks: time per solve (cold: curve built; warm: curve cached), the whole Fig. 2 sweep
(static + cooperative, 4 v_s x 7 s, tau_c .. 10 tau_t) on 2 processes, and the analytic trajectory / wind
(Eqs. S12, S17) against solve_ivp of Eqs. M2a-M2c: error next to run time.

    .venv/bin/python benchmarks/bench_model.py [--quick] [--out benchmarks/results]

Timings are wall-clock on a shared machine (CPU time printed next to them): compare ratios within one run.
Writes OUT/bench_model.json (benchmarks/record.py).
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import time

import numpy as np
from scipy.integrate import solve_ivp

from aeolian import paper
from aeolian.model import steady, sweep, thresholds
from aeolian.paper import KAPPA, Z0, taug_exact_sum, wind_profile
from record import Record, add_out_option  # benchmarks/record.py: this script's folder is on sys.path

CASE = (4**3 * 100**2 / 10, 100.0)  # s = 6.4e4, v_s = 10^2


def _timed(fn):
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def bench_solve(rec: Record):
    s, v_s = CASE
    t = rec.table("solve", "One solve (cold: builds the curve; warm: curve cached)",
                  [("splash", ""), ("cold ms", ".1f"), ("cold CPU ms", ".1f"), ("warm ms", ".1f")])
    for splash in ("static", "cooperative"):
        steady.curve.cache_clear()
        tau = 4 * thresholds(s, v_s)["tau_t_sat"]
        steady.curve.cache_clear()
        _, cold, cold_cpu = _timed(lambda: steady.solve(s, v_s, tau, splash))
        _, warm, _ = _timed(lambda: steady.solve(s, v_s, 1.01 * tau, splash))
        t.add(splash, cold * 1e3, cold_cpu * 1e3, warm * 1e3)


def bench_sweep(rec: Record, n_tau, jobs):
    c0 = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
    df, wall, cpu = _timed(lambda: sweep(n_tau=n_tau, tau_max_factor=10.0, jobs=jobs))
    child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime - c0
    n_ok = int(df.converged.sum())
    load = os.getloadavg()[0]
    print(f"Fig. 2 sweep (static + cooperative, 28 cases x 2, n_tau = {n_tau}, jobs = {jobs}): {wall:.2f} s wall, "
          f"{child + cpu:.2f} s cpu in all processes (load average {load:.1f} on {os.cpu_count()} cores; "
          f"idle-machine estimate {(child + cpu) / jobs:.1f} s), {n_ok} states, {len(df) - n_ok} without a state")
    rec.values(sweep_n_tau=n_tau, sweep_jobs=jobs, sweep_wall_s=wall, sweep_cpu_s=child + cpu, sweep_states=n_ok,
               sweep_without_state=len(df) - n_ok, sweep_load=load)


def _ode(st, vx0, vz0, rtol):
    u = lambda z: wind_profile(max(z, 0.0), st.eps_s, st.eps_r, st.h_s, st.h_r, st.u_star)  # noqa: E731
    ground = lambda t, y: y[1]  # noqa: E731
    ground.terminal, ground.direction = True, -1
    T = 2.5 * vz0 + 10
    sol = solve_ivp(lambda t, y: [y[2], y[3], (u(y[1]) - y[2]) / st.v_s, -1 - y[3] / st.v_s], (0, T),
                    [0, 0, vx0, vz0], events=ground, rtol=rtol, atol=rtol, max_step=T / 200)
    return sol.y_events[0][0][2], sol.y_events[0][0][3]


def bench_accuracy(rec: Record):
    s, v_s = CASE
    st = [x for x in steady.solve(s, v_s, 4 * thresholds(s, v_s)["tau_t_sat"]) if x.state == "saturated"][0]
    ref, t_ode, _ = _timed(lambda: _ode(st, st.v_up_s_x, st.v_up_s_z, 1e-10))

    def analytic():
        vz = paper.impact_vz(np.array(st.v_up_s_z), v_s)  # Eq. S12a
        u = wind_profile(paper.transport_height(st.v_up_s_z, vz, v_s), st.eps_s, st.eps_r, st.h_s, st.h_r, st.u_star)
        return paper.impact_vx(st.v_up_s_x, st.v_up_s_z, vz, v_s, u), vz  # Eq. S12b

    n = 200
    _, t_ana, _ = _timed(lambda: [analytic() for _ in range(n)])
    vx, vz = analytic()
    rec.values(s12_vx_error=vx / ref[0] - 1, s12_vz_error=float(vz) / ref[1] - 1, s12_us=t_ana / n * 1e6,
               s12_ode_ms=t_ode * 1e3, s12_speedup=t_ode / (t_ana / n))
    impact = rec.table("impact", "Salton impact, Eq. S12 against solve_ivp of Eqs. M2a-M2c (rtol 1e-10)",
                       [("method", ""), ("v_x error", "+.1e"), ("v_z error", "+.1e"), ("time ms", ".3g")])
    impact.add("Eq. S12 (analytic)", vx / ref[0] - 1, float(vz) / ref[1] - 1, t_ana / n * 1e3)
    impact.add("solve_ivp rtol 1e-10 (the reference)", 0.0, 0.0, t_ode * 1e3)
    for rtol in (1e-4, 1e-6, 1e-8):
        (ox, oz), t, _ = _timed(lambda: _ode(st, st.v_up_s_x, st.v_up_s_z, rtol))
        impact.add(f"solve_ivp rtol {rtol:.0e}", ox / ref[0] - 1, oz / ref[1] - 1, t * 1e3)
    z = np.array([st.zbar_r, st.zbar_s, st.h_s])
    taug = lambda x: float(taug_exact_sum(x, (st.eps_s, st.eps_r), (st.h_s, st.h_r)))  # noqa: E731

    def rhs(x, u):
        r = 1 - taug(x)
        return [st.u_star / (KAPPA * (x + Z0)) * math.copysign(math.sqrt(abs(r)), r)]

    sol, t_num, _ = _timed(lambda: solve_ivp(rhs, (0, z[-1]), [0.0], dense_output=True, rtol=1e-10, atol=1e-12,
                                             max_step=z[-1] / 2000))
    _, t_s17, _ = _timed(lambda: [wind_profile(z, st.eps_s, st.eps_r, st.h_s, st.h_r, st.u_star) for _ in range(n)])
    err = wind_profile(z, st.eps_s, st.eps_r, st.h_s, st.h_r, st.u_star) / sol.sol(z)[0] - 1
    wind = rec.table("wind", f"Wind, Eq. S17 against Eq. M2c (exact stress sum, solve_ivp); analytic "
                     f"{t_s17 / n * 1e6:.0f} us against the ODE's {t_num * 1e3:.1f} ms",
                     [("height", ""), ("z", ".3g"), ("Eq. S17 error", "+.2%")])
    for name, zi, e in zip(("z*_r", "z*_s", "h_s"), z, err):
        wind.add(name, zi, e)
    rec.values(s17_errors=list(err), s17_us=t_s17 / n * 1e6, s17_ode_ms=t_num * 1e3)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="coarser sweep (n_tau = 6)")
    add_out_option(p)
    a = p.parse_args(argv)
    rec = Record("bench_model", a.out)
    bench_solve(rec)
    bench_accuracy(rec)
    bench_sweep(rec, 6 if a.quick else 24, 2)
    rec.save()


if __name__ == "__main__":
    main()
