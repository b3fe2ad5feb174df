"""Wind solver benchmarks: time per WindSolver.profile call (both closures, 100 / 1000 cells) and the accuracy of
solve_prandtl (Eq. M2c) against solve_ivp as a function of run time.

    .venv/bin/python benchmarks/bench_wind.py [--quick] [--out benchmarks/results]

Timings are wall-clock on a shared machine: compare the ratios printed side by side in one run, not the absolute
numbers across runs. Writes OUT/bench_wind.json (benchmarks/record.py).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.integrate import solve_ivp

from aeolian.paper import KAPPA, R_C, Z0, mixing_length_slope
from aeolian.wind import WindSolver, solve_prandtl
from record import Record, add_out_option  # benchmarks/record.py: this script's folder is on sys.path

S, TAU, NU = 2200.0, 0.03, 1.2  # quartz in air, a few times the threshold
U_STAR = np.sqrt(S * TAU)


def _best_time(fn, repeat: int, number: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def transport_like_taug(z: np.ndarray) -> np.ndarray:
    """tau_g(z) of a transport layer: ~tau inside the bed (z < 0), decaying over a few grain diameters above."""
    return TAU * np.where(z < 0, 1.0, 0.85 * np.exp(-z / 5.0))


def bench_profile(rec: Record, quick: bool) -> None:
    table = rec.table("profile", "WindSolver.profile, one call (best of repeats), grid from z = -10 (bed) to the top",
                      [("cells", "d"), ("closure", ""), ("substeps", "d"), ("us/call", ".1f"), ("us/cell", ".2f")])
    rows = {}
    for n in (100, 1000):
        z = np.linspace(-10.0, 150.0, n + 1)
        taug = transport_like_taug(z)
        for closure, sub in (("fully_rough", 1), ("mixing_length", 1), ("mixing_length", 4)):
            w = WindSolver(z, S, TAU, nu=NU, closure=closure, substeps=sub)
            t = _best_time(lambda: w.profile(taug, z_s=0.0), repeat=3 if quick else 7, number=5 if quick else 20)
            rows[(n, closure, sub)] = t
            table.add(n, closure, sub, t * 1e6, t * 1e6 / n)
    ratio = {n: rows[(n, "mixing_length", 1)] / rows[(n, "fully_rough", 1)] for n in (100, 1000)}
    print(f"ratio mixing_length / fully_rough: 100 cells {ratio[100]:.1f}x, 1000 cells {ratio[1000]:.1f}x")
    rec.values(mixing_length_us={n: rows[(n, "mixing_length", 1)] * 1e6 for n in (100, 1000)},
               fully_rough_us={n: rows[(n, "fully_rough", 1)] * 1e6 for n in (100, 1000)},
               mixing_length_over_fully_rough=ratio)


def bench_mixing_length_accuracy(rec: Record, quick: bool) -> None:
    table = rec.table("mixing_length", "WindSolver mixing_length accuracy against cells (one RK4 step per cell unless "
                      "substeps), tau_g prescribed on the nodes, reference: solve_ivp (DOP853, rtol 1e-10) of the same "
                      "piecewise-linear tau_g", [("cells", "d"), ("substeps", "d"), ("max abs du / (u*/kappa)", ".2e"),
                                                 ("us/call", ".1f")])
    for n in (40, 160) if quick else (40, 160, 640):
        z = np.linspace(0.0, 100.0, n + 1)
        r = 0.85 * np.exp(-z / 5.0)
        T = lambda x: S * TAU * (1 - np.interp(x, z, r))  # noqa: E731

        def rhs(x, y):
            u, l = y
            t = T(x)
            return [2 * t / (NU + np.sqrt(NU**2 + 4 * l**2 * abs(t))),
                    float(mixing_length_slope(u, l, NU))]  # Eq. S2

        z1 = 1e-5  # near-wall branch l_m = kappa^2 T z^3 / (9 R_c nu^2)
        t0 = T(0.0)
        ref = solve_ivp(rhs, (z1, z[-1]), [t0 * z1 / NU, KAPPA**2 * t0 * z1**3 / (9 * R_C * NU**2)], t_eval=z[1:],
                        rtol=1e-10, atol=1e-12, method="DOP853").y[0]
        for sub in (1, 4):
            w = WindSolver(z, S, TAU, nu=NU, substeps=sub)
            u = w.profile(TAU * r).u
            t = _best_time(lambda: w.profile(TAU * r), 3, 5)
            table.add(n, sub, np.max(np.abs(u[1:] - ref)) / (U_STAR / KAPPA), t * 1e6)


def bench_prandtl_accuracy(rec: Record, quick: bool) -> None:
    # one trajectory class of Eq. S15: tau_g/tau = eps sqrt(1 - z/h) Theta(1 - z/h), with a sqrt kink at z = h
    eps, h = 0.8, 6.0
    f = lambda x: eps * np.sqrt(np.clip(1.0 - np.asarray(x) / h, 0.0, None))  # noqa: E731
    z = np.concatenate(([0.0], np.geomspace(1e-2, 200.0, 200)))

    def rhs(x, y):
        return [U_STAR / KAPPA * np.sqrt(1.0 - f(x)) / (x + Z0)]

    def ivp(rtol):
        a = solve_ivp(rhs, (0.0, h), [0.0], rtol=rtol, atol=rtol * 1e-2, method="DOP853", dense_output=True)
        b = solve_ivp(rhs, (h, z[-1]), a.y[:, -1], rtol=rtol, atol=rtol * 1e-2, method="DOP853", dense_output=True)
        return np.where(z <= h, a.sol(np.minimum(z, h))[0], b.sol(np.maximum(z, h))[0])

    ref = ivp(1e-13)
    scale = U_STAR / KAPPA
    table = rec.table("prandtl", "solve_prandtl (Eq. M2c) against solve_ivp, 201 heights in [0, 200], tau_g/tau = "
                      "0.8 sqrt(1 - z/6) (kink at z = 6); reference solve_ivp DOP853 rtol 1e-13, split at the kink",
                      [("method", ""), ("max abs du / (u*/kappa)", ".2e"), ("ms", ".2f")])
    cases = [
        ("solve_prandtl quad epsrel=1e-6", lambda: solve_prandtl(z, f, U_STAR, points=[h], epsrel=1e-6)),
        ("solve_prandtl quad epsrel=1e-12", lambda: solve_prandtl(z, f, U_STAR, points=[h])),
        ("solve_prandtl quad, no break point", lambda: solve_prandtl(z, f, U_STAR)),
        ("solve_prandtl simpson refine=8", lambda: solve_prandtl(z, f, U_STAR, method="simpson", refine=8)),
        ("solve_prandtl simpson refine=64", lambda: solve_prandtl(z, f, U_STAR, method="simpson", refine=64)),
        ("solve_prandtl simpson refine=512", lambda: solve_prandtl(z, f, U_STAR, method="simpson", refine=512)),
        ("solve_ivp DOP853 rtol=1e-6", lambda: ivp(1e-6)),
        ("solve_ivp DOP853 rtol=1e-10", lambda: ivp(1e-10)),
    ]
    for name, fn in cases:
        u = fn()
        t = _best_time(fn, 2 if quick else 3, 1)
        table.add(name, np.max(np.abs(u - ref)) / scale, t * 1e3)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and sizes")
    add_out_option(ap)
    args = ap.parse_args()
    rec = Record("bench_wind", args.out)
    bench_profile(rec, args.quick)
    bench_mixing_length_accuracy(rec, args.quick)
    bench_prandtl_accuracy(rec, args.quick)
    rec.save()


if __name__ == "__main__":
    main()
