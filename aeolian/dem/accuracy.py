"""Non-chaotic accuracy measures of the DEM numerics: batched binary collisions and a paired splash test.

Both run the transport decks themselves (:mod:`aeolian.dem.probes`) at any step dt, the validator's limits not
applied, so that the error of every dt / t_c and t_c can be measured (benchmarks/bench_accuracy.py tabulates it).

* **Binary collisions** (:func:`collision_layout`, :func:`collision_measures`): pairs of mean grains (d = 1, both
  mobile) meeting in the x-z plane at relative speed v and impact angle theta (from the tangent plane: 90 = head on,
  10 = grazing), many well-separated pairs in one box without gravity. Each (v, theta) is repeated at PHASES
  contact starts spread over one step (the error of a coarse step depends on where the contact falls on the step
  grid: the largest over the phases is the error a run sees). Measures, in the frame of the impact (the normal
  where the contact starts; fast oblique contacts turn it while the grains slide past each other): normal
  restitution e_n (relative normal velocity of the centres, out over in), tangential restitution e_t (tangential
  relative velocity of the centres, out over in), the rebound angle of the relative velocity from the tangent plane, and the contact duration (the overlap's start and end interpolated between steps). Head on, the
  analytic references are the law's own: Hooke e and t_c by construction (Scene.contact_coefficients), Hertz
  :func:`aeolian.scene.hertz_collision`. Errors are deterministic: exact differences.
* **Splash** (:func:`splash_measures`, :func:`paired`): one grain shot into a settled bed at many impact points,
  the same bed and points for every numerics, so numerics are compared impact by impact: the mean paired
  difference and its standard error over impact points.

Natural units: d = 1, grain density 1, g = 1.
"""

from __future__ import annotations

import math

import numpy as np

from aeolian.scene import R_EFF, SOFT_OVERLAP, Scene, hertz_collision

SPEEDS = (1.0, 3.0, 10.0, 30.0, 100.0, 300.0)  # relative impact speeds, sqrt(g d): hops from s ~ 2 to s ~ 1e6
ANGLES = (10.0, 20.0, 30.0, 60.0, 90.0)  # impact angle from the tangent plane, degrees
PHASES = 4  # contact starts spread over one step
SPACING = 50.0  # between pairs (d): grains of one pair never reach another's within the run
LEAD = 0.5  # the contacts start LEAD t_c (+ the phase) after the run's start
TAIL = 3.0  # the run goes on TAIL t_c after the latest contact start (Hertz at v_n = 0.17 lasts 1.4 t_c)
EJECT_SPEED = math.sqrt(2.0)  # sqrt(2 g d): an ejectum leaves the bed faster than this
EJECT_RISE = 0.5  # ... with its centre this far above the bed's highest centre at the start
DISPLACED = 0.25  # a bed grain that ends this far (d) from where it started is displaced


def numerics(base: Scene, law: str, t_c: float) -> Scene:
    """`base` with the contact law and contact time (its validated step auto; the probes set their own dt)."""
    return base.with_overrides([f"contact.law={law}", f"contact.t_c={float(t_c)!r}", "time.dt=auto",
                                "initial.condition=rest"])


def collision_scene(base: Scene, law: str, t_c: float, n_pairs: int) -> Scene:
    """The scene of a collision batch: a box large enough for `n_pairs` pairs SPACING apart on a square-ish grid."""
    nx = int(math.ceil(math.sqrt(n_pairs)))
    nz = int(math.ceil(n_pairs / nx))
    return numerics(base, law, t_c).with_overrides({"domain.Lx": nx * SPACING, "wind.top": (nz + 1) * SPACING})


def collision_layout(t_c: float, dt: float, speeds=SPEEDS, angles=ANGLES, phases: int = PHASES) -> tuple[list, list]:
    """Atoms [(id, type, diameter, x, z, v_x, v_z)] and per pair (v, theta, phase, t0) for a collision batch.

    Pair p (ids 2p+1, 2p+2, both mobile, d = 1) sits at its grid cell; in the centre-of-mass frame grain 2p+2
    moves at w/2 and 2p+1 at -w/2, w = v (cos theta, -sin theta), placed so that their centres are 1 apart along
    z (the normal) at t0 = LEAD t_c + ((phase + 1/2) / phases) dt, the first time they touch (never on a step)."""
    nx = int(math.ceil(math.sqrt(len(speeds) * len(angles) * phases)))
    atoms, meta = [], []
    for p, (v, th, k) in enumerate((v, th, k) for v in speeds for th in angles for k in range(phases)):
        t0 = LEAD * t_c + (k + 0.5) / phases * dt
        a = math.radians(th)
        w = np.array([v * math.cos(a), -v * math.sin(a)])
        r0 = np.array([0.0, 1.0]) - w * t0  # b - a at the start
        c = np.array([(p % nx + 0.5) * SPACING, (p // nx + 0.5) * SPACING])
        xa, xb = c - r0 / 2, c + r0 / 2
        atoms += [(2 * p + 1, 1, 1.0, xa[0], xa[1], -w[0] / 2, -w[1] / 2),
                  (2 * p + 2, 1, 1.0, xb[0], xb[1], w[0] / 2, w[1] / 2)]
        meta.append({"v": v, "theta": th, "phase": k, "t0": t0})
    return atoms, meta


def collision_steps(t_c: float, dt: float) -> int:
    return int(math.ceil((LEAD * t_c + dt + TAIL * t_c) / dt))


def collision_measures(out: dict, meta: list) -> list[dict]:
    """Per pair of :func:`collision_layout`, from :func:`aeolian.dem.probes.collide`'s output: e_n, e_t, the
    rebound angle (deg; in the frame of the normal where the contact starts), the contact duration, the number of steps in contact and whether it was one clean contact
    (touched, parted, once). e_t and the angle are NaN head on."""
    x, v, dt = out["x"][:, :, [0, 2]], out["v"][:, [0, 2]], out["dt"]
    rows = []
    for p, m in enumerate(meta):
        r = x[:, 2 * p + 1] - x[:, 2 * p]
        dist = np.hypot(r[:, 0], r[:, 1])
        inside = dist < 1.0
        row = dict(m)
        idx = np.flatnonzero(inside)
        clean = idx.size > 0 and idx[0] > 0 and idx[-1] < len(dist) - 1 and idx.size == idx[-1] - idx[0] + 1
        row.update(clean=bool(clean), steps=int(idx.size))
        if not clean:
            rows.append({**row, "e_n": math.nan, "e_t": math.nan, "angle": math.nan, "duration": math.nan})
            continue
        i1, i2 = idx[0], idx[-1]
        t_in = (i1 - 1 + (dist[i1 - 1] - 1.0) / (dist[i1 - 1] - dist[i1])) * dt
        t_out = (i2 + (1.0 - dist[i2]) / (dist[i2 + 1] - dist[i2])) * dt
        n0 = r[i1] / dist[i1]  # the normal where the contact starts, the frame of the impact
        a = math.radians(m["theta"])
        w = m["v"] * np.array([math.cos(a), -math.sin(a)])
        wp = v[2 * p + 1] - v[2 * p]
        t0v = np.array([n0[1], -n0[0]])
        vn_in, vt_in = w @ n0, w @ t0v
        vn_out, vt_out = wp @ n0, wp @ t0v
        head_on = m["theta"] >= 90.0
        row.update(e_n=float(-vn_out / vn_in), duration=float(t_out - t_in),
                   e_t=math.nan if head_on else float(vt_out / vt_in),
                   angle=math.nan if head_on else float(math.degrees(math.atan2(vn_out, vt_out))))
        rows.append(row)
    return rows


def soft(scene: Scene, v: float, theta: float) -> bool:
    """The contact is too soft for this impact: the head-on overlap bound at its normal speed reaches SOFT_OVERLAP
    (the run summaries' warning, aeolian.scene), where grains pass through each other."""
    return scene.head_on_overlap(v * math.sin(math.radians(theta))) >= SOFT_OVERLAP


def analytic_head_on(scene: Scene, speed: float) -> tuple[float, float]:
    """(restitution, duration) of a head-on collision of two mean grains at `speed` under the scene's law: Hooke
    e and t_c by construction of its coefficients, Hertz the integration of its equation."""
    if scene.contact.law == "hooke":
        return scene.contact.restitution, scene.contact.t_c
    c = scene.contact_coefficients()
    return hertz_collision(c["kn"], c["m_eff"], R_EFF, c["gamma_n"], float(speed))


def verlet_head_on(kn: float, m_eff: float, gamma_n: float, speed: float, dt: float, t0: float) -> tuple[float, int]:
    """The engines' own discretisation of a head-on Hooke collision: velocity Verlet (nve/sphere) on the separation
    u of two centres 1 apart at contact, F = k_n (1 - u) - m_eff gamma_n u' while u < 1, the damping taking the
    half-step velocity (the force is computed between the two half kicks), the contact starting t0 after the run's
    start at approach speed `speed`. Returns (restitution, steps in contact): e_n of the engines exactly, so its
    departure from e is the analytic discretisation error of the step."""
    u, s, f, steps = 1.0 + speed * t0, -speed, 0.0, 0
    while u < 1.0 or s < 0.0:
        s += 0.5 * dt * f / m_eff
        u += s * dt
        f = kn * (1.0 - u) - m_eff * gamma_n * s if u < 1.0 else 0.0
        steps += u < 1.0
        s += 0.5 * dt * f / m_eff
    return s / speed, steps


# ------------------------------------------------------------------------------------------------ splash
def impact_points(n: int, length: float) -> np.ndarray:
    """`n` impact points spread evenly over a periodic bed of `length`, off the grid of the bed's lattice."""
    return (np.arange(n) + 0.37) * length / n


def splash_measures(sample: dict, length: float) -> dict:
    """One splash of :func:`aeolian.dem.probes.splash_samples`: the impactor's rebound speed and angle (degrees
    above the horizontal; at its first sample above the bed's highest centre + 1 moving up after it came within 1
    of it; speed 0 and angle NaN if it stays in the bed), the number of ejecta (bed grains whose centre rises
    EJECT_RISE above the bed's highest centre moving up, faster than EJECT_SPEED at that first sample), their mean
    speed there (NaN without ejecta), and the bed grains displaced by DISPLACED or more at the end (periodic in x)."""
    x, v, types = sample["x"], sample["v"], sample["types"]
    bed = np.arange(x.shape[1] - 1)
    top = float(x[0, bed, 2].max())
    z, vz = x[:, -1, 2], v[:, -1, 2]
    near = np.flatnonzero(z < top + 1.0)
    rebound, angle = 0.0, math.nan
    if near.size:
        out = np.flatnonzero((np.arange(len(z)) > near[0]) & (z > top + 1.0) & (vz > 0))
        if out.size:
            vx, vzz = v[out[0], -1, 0], v[out[0], -1, 2]
            rebound, angle = float(math.hypot(vx, vzz)), float(math.degrees(math.atan2(vzz, vx)))
    mobile = bed[types[bed] == 1]
    up = (x[:, mobile, 2] > top + EJECT_RISE) & (v[:, mobile, 2] > 0)
    speeds = []
    for j in np.flatnonzero(up.any(axis=0)):
        k = int(np.argmax(up[:, j]))
        s = float(np.linalg.norm(v[k, mobile[j]]))
        if s > EJECT_SPEED:
            speeds.append(s)
    d = x[-1, mobile] - x[0, mobile]
    d[:, 0] = (d[:, 0] + length / 2) % length - length / 2
    return {"rebound_speed": rebound, "rebound_angle": angle, "ejecta": len(speeds),
            "ejecta_speed": float(np.mean(speeds)) if speeds else math.nan,
            "displaced": int((np.linalg.norm(d, axis=1) >= DISPLACED).sum())}


SPLASH_MEASURES = ("rebound_speed", "rebound_angle", "ejecta", "ejecta_speed", "displaced")


def paired(values: np.ndarray, reference: np.ndarray) -> dict:
    """Mean paired difference of `values` against `reference` (same impact points; pairs with a NaN dropped), its
    standard error over the pairs, both relative to the reference's mean too, and whether it is resolved (standard
    error below a third of the mean difference). An exact zero difference at every point is resolved as zero."""
    a, b = np.asarray(values, float), np.asarray(reference, float)
    ok = np.isfinite(a) & np.isfinite(b)
    n = int(ok.sum())
    if n < 2:
        return {"n": n, "diff": math.nan, "sem": math.nan, "rel": math.nan, "rel_sem": math.nan, "resolved": False,
                "ref_mean": math.nan}
    d = a[ok] - b[ok]
    mean, sem = float(d.mean()), float(d.std(ddof=1) / math.sqrt(n))
    ref = float(b[ok].mean())
    scale = abs(ref) if ref else math.nan
    return {"n": n, "diff": mean, "sem": sem, "rel": mean / scale, "rel_sem": sem / scale, "ref_mean": ref,
            "resolved": bool(sem < abs(mean) / 3.0) or (sem == 0.0 and mean == 0.0)}


# ------------------------------------------------------------------------------------------------ engine children
# module-level targets of aeolian.engines.run_in_process (benchmarks/bench_accuracy.py, tests/test_accuracy.py)
def collision_child(engine, base: dict, law: str, t_c: float, fractions) -> dict:
    """Collision batches at every dt = frac t_c of `fractions` (the system cleared between them): frac -> rows of
    :func:`collision_measures` (with "soft"), and the wall seconds of each batch."""
    import time

    from aeolian.dem import probes

    out = {}
    for frac in fractions:
        dt = frac * t_c
        atoms, meta = collision_layout(t_c, dt)
        scene = collision_scene(Scene.from_dict(base), law, t_c, len(meta))
        t0 = time.perf_counter()
        engine.command("clear")
        raw = probes.collide(engine, scene, atoms, collision_steps(t_c, dt), dt)
        rows = collision_measures(raw, meta)
        for r in rows:
            r["soft"] = soft(scene, r["v"], r["theta"])
        out[frac] = {"rows": rows, "wall": time.perf_counter() - t0}
    return out


def splash_child(engine, scene: dict, bed: list, points, dt: float, length: float, **kw) -> list[dict]:
    """:func:`splash_measures` of every impact of :func:`aeolian.dem.probes.splash_samples`."""
    from aeolian.dem import probes

    return [splash_measures(s, length) for s in probes.splash_samples(engine, Scene.from_dict(scene), bed, points,
                                                                      dt, **kw)]


def settle_child(engine, scene: dict, bed: list, duration: float) -> tuple[list, list]:
    from aeolian.dem import probes

    return probes.settle(engine, Scene.from_dict(scene), bed, duration)


def cost_child(engine, scene: dict, bed: list, dt: float, nsteps: int) -> dict:
    from aeolian.dem import probes

    return probes.bare_rate(engine, Scene.from_dict(scene), bed, dt, nsteps)
