"""Eq. S1 drag and the coupling loop: a single grain in a prescribed wind on both engines against solve_ivp,
the drag's limits, and the grain-borne stress integral."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from aeolian.coupling import Coupler, drag_coefficient, drag_force
from aeolian.engines import run_in_process
from aeolian.scene import resolve

U_WIND = 20.0  # prescribed uniform wind (sqrt(g d))


def test_drag_force_matches_cd_form_and_stokes_limit():
    s, nu, law = 2000.0, 1.3, (24.0, 0.5, 2.0)
    u_r = np.array([[3.0, 0.0, -4.0], [1e-9, 0.0, 0.0], [0.0, 0.0, 0.0]])
    d = np.array([1.1, 0.9, 1.0])
    f = drag_force(u_r, d, s, nu, law)
    re = 5.0 * 1.1 / nu
    expect = math.pi / (8 * s) * 1.1**2 * drag_coefficient(np.array([re]), law)[0] * 5.0 * u_r[0]  # Eq. S1
    np.testing.assert_allclose(f[0], expect, rtol=1e-12)
    assert f[1, 0] == pytest.approx(3 * math.pi * nu / s * 0.9 * 1e-9, rel=1e-6)  # Stokes: 3 pi rho_f nu d u_r
    assert np.all(f[2] == 0)


def test_grain_borne_stress_is_the_drag_above_each_height():
    sc = resolve("smoke")
    c = Coupler(sc)
    z = np.array([12.2, 12.7, 20.1, 30.4])
    fx = np.array([0.01, 0.02, 0.03, 0.04])
    area = sc.domain.Lx * sc.domain.Ly
    c.fema[:] = np.bincount(c._cells(z)[0], weights=fx, minlength=c.fema.size) / (area * sc.wind.dz)  # f_x(z)
    tg = c.taug_profile()
    for h in (0.0, 12.5, 13.0, 25.0, 40.0):
        assert tg[int(round(h / sc.wind.dz))] == pytest.approx(fx[z >= h].sum() / area, rel=1e-12)


class _ArrayEngine:
    """The engine face the coupler reads, on plain arrays (no engine)."""

    def __init__(self, **arrays):
        self.named = arrays

    def array(self, name):
        return self.named[name]

    def arrays(self, *names):
        return tuple(self.named[n] for n in names)

    def step(self):
        return 0

    def dt(self):
        return 1e-3


@pytest.mark.parametrize("law", [(24.0, 0.5, 2.0), (32.0, 1.0, 1.5)])
def test_callback_equals_the_numpy_drag_binning_and_sums(law):
    """The compiled callback pass (aeolian.kernels) against the same physics in numpy: Eq. S1 drag on the mobile
    grains only, with u_x interpolated on the wind grid (grains below the floor and above the top clipped), the
    per-cell streamwise drag, and the time-series sums (Eq. S5 Q, moving grains, glued force, total drag, top)."""
    sc = resolve("smoke").with_overrides({"fluid.drag_law": list(law)})
    c = Coupler(sc)
    rng = np.random.default_rng(7)
    n = 500
    x = np.c_[rng.uniform(0, sc.domain.Lx, n), np.full(n, 0.5), rng.uniform(-1.0, sc.wind.top + 1.0, n)]
    v = rng.normal(0.0, 2.0, (n, 3))
    v[:5] = 0.0  # u_r = u_x(z) or 0: the viscous limit
    r = rng.uniform(0.45, 0.55, n)
    types = np.where(rng.random(n) < 0.2, 2, 1).astype(np.int32)
    f = rng.normal(size=(n, 3))
    c.weight = 1.0
    eng = _ArrayEngine(x=x, v=v, radius=r, type=types, f=f)
    forces = c(eng)
    # the in-place form (the engines hand over their own force array) writes the same forces and average
    twin, out = Coupler(sc), np.full((n, 3), np.nan)
    twin.weight = 1.0
    assert twin(eng, out) is out
    np.testing.assert_array_equal(out, forces)
    np.testing.assert_array_equal(twin.fema, c.fema)
    z = x[:, 2]
    k, frac = c._cells(z)
    u_r = -v.copy()
    u_r[:, 0] += np.interp(np.clip(z, 0, c.edges[-1]), c.edges, c.u)
    mobile = types == 1
    expect = drag_force(u_r, 2 * r, sc.fluid.s, sc.nu, law) * mobile[:, None]  # Eq. S1
    np.testing.assert_allclose(forces, expect, rtol=1e-12, atol=1e-300)
    cells = np.bincount(k, weights=expect[:, 0], minlength=c.fema.size)
    area = sc.domain.Lx * sc.domain.Ly
    np.testing.assert_allclose(c.fema, cells / (area * sc.wind.dz), rtol=1e-12, atol=1e-15)
    row = c.pop_sample()
    assert row["Q"] == pytest.approx(np.sum(4 / 3 * math.pi * r**3 * v[:, 0] * mobile) / area, rel=1e-12)
    assert row["moving"] == np.count_nonzero(mobile & (np.linalg.norm(v, axis=1) > 0.1 * sc.u_star))
    assert row["glued_fx"] == pytest.approx(f[types == 2, 0].sum() / area, rel=1e-12)
    assert row["drag_fx"] == pytest.approx(expect[:, 0].sum() / area, rel=1e-12)
    assert row["zmax"] == z[mobile].max()


@pytest.mark.parametrize("bad, cause", [("nan", "NaN/inf"), ("fast", "energy jump")])
def test_callback_stops_on_a_blow_up_and_leaves_the_average_alone(bad, cause):
    sc = resolve("smoke")
    c = Coupler(sc)
    n = 50
    x = np.c_[np.linspace(1, 90, n), np.full(n, 0.5), np.linspace(0.5, 30, n)]
    v = np.ones((n, 3))
    if bad == "nan":
        x[17, 2] = np.nan  # a NaN height must not become a cell index
    else:
        v[3, 0] = 10 * c.v_limit
    before = c.fema.copy()
    eng = _ArrayEngine(x=x, v=v, radius=np.full(n, 0.5), type=np.ones(n, np.int32), f=np.zeros((n, 3)))
    forces = c(eng)
    assert cause in c.failure and "time.dt" in c.failure
    assert np.all(forces == 0.0)
    out = np.ones((n, 3))  # the engine's array still holds the last call's forces: zeroed
    assert np.all(c(eng, out) == 0.0)
    np.testing.assert_array_equal(c.fema, before)
    assert c.pop_sample()["samples"] == 0  # no row of diagnostics from a blown-up state


def _one_grain(engine, scene_dict, every, t_end):
    """One mobile grain (d = 1) high above the floor, gravity 1, Eq. S1 drag in a uniform wind U_WIND."""
    from aeolian import decks
    from aeolian.scene import Scene
    import tempfile, os

    sc = Scene.from_dict(scene_dict)
    tmp = tempfile.mkdtemp()
    data = os.path.join(tmp, "one.data")
    ntypes = decks.ntypes(engine.name)
    with open(data, "w") as fh:
        fh.write(f"one grain\n\n1 atoms\n{ntypes} atom types\n\n0 {sc.domain.Lx} xlo xhi\n0 {sc.box_Ly} ylo yhi\n"
                 f"0 {sc.wind.top} zlo zhi\n\nAtoms\n\n1 1 1.0 1.0 1.0 {sc.box_Ly / 2} {sc.wind.top - 10}\n")
    deck = decks.render_transport(sc, engine.name, bed_data=data, outdir=tmp)
    engine.commands(deck.splitlines())
    # a falling grain crosses the skin every step: coarse bins keep the neighbour rebuilds of the tall box cheap
    engine.command("neighbor 3.0 bin")

    def drag(eng):
        v = np.array(eng.array("v"))
        r = np.array(eng.array("radius"))
        u_r = -v
        u_r[:, 0] += U_WIND
        return drag_force(u_r, 2 * r, sc.fluid.s, sc.nu, sc.drag_triple)

    engine.set_external_force("mobile", drag, every)
    out = []
    dt = sc.dt
    for t in np.linspace(t_end / 8, t_end, 8):
        engine.run(int(round(t / dt)) - engine.step())
        out.append([engine.step() * dt, *np.array(engine.array("v"))[0]])
    return np.array(out)


@pytest.mark.parametrize("engine", ["lammps", "liggghts"])
def test_single_grain_reaches_terminal_and_wind_velocity(engine):
    # No contacts: a stiffer-than-needed t_c only sets dt = t_c/20 = 0.015, 1/1000 of the drag relaxation time
    # (~v_s/g = 30). t_end = 240 is 8 relaxation times; the grain falls ~7000 d, so the box is 10000 d high.
    sc = resolve("smoke").with_overrides(["wind.top=10000", "domain.Lx=10", "contact.t_c=0.3", "coupling.window=10"])
    t_end = 240.0
    got = run_in_process(engine, _one_grain, sc.to_dict(), 1, t_end, timeout=300)

    def rhs(t, y):  # m dv/dt = F_d(u - v) - m g z^  (Eq. S1, buoyancy-reduced gravity 1)
        u_r = np.array([[U_WIND - y[0], 0.0, -y[1]]])
        f = drag_force(u_r, np.array([1.0]), sc.fluid.s, sc.nu, sc.drag_triple)[0]
        m = math.pi / 6
        return [f[0] / m, f[2] / m - 1.0]

    ref = solve_ivp(rhs, (0, t_end), [0.0, 0.0], t_eval=got[:, 0], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(got[:, 1], ref.y[0], rtol=2e-3, atol=2e-3)
    np.testing.assert_allclose(got[:, 3], ref.y[1], rtol=2e-3, atol=2e-3)
    assert got[-1, 3] == pytest.approx(-sc.fluid.v_s, rel=5e-3)  # terminal velocity of the drag law
    assert got[-1, 1] == pytest.approx(U_WIND, rel=5e-3)  # streamwise: the wind speed


def test_moving_average_weights_and_state_round_trip():
    sc = resolve("smoke")
    c = Coupler(sc)
    w = sc.coupling.every * sc.dt / sc.coupling.window
    assert c.weight == pytest.approx(w)
    c.wind_calls = 10**9  # the wind stays as it is: one grain at rest at a fixed height takes a constant drag
    grain = _ArrayEngine(x=np.array([[1.0, 0.5, 30.2]]), v=np.zeros((1, 3)), radius=np.array([0.5]),
                         type=np.ones(1, np.int32), f=np.zeros((1, 3)))
    fx = c(grain)[0, 0]
    for _ in range(199):  # a constant drag: the average approaches it as 1 - (1 - w)^n
        assert c(grain)[0, 0] == fx
    k = int(30.2 / sc.wind.dz)
    assert fx > 0
    assert c.fema[k] == pytest.approx((1 - (1 - w) ** 200) * fx / (sc.domain.Lx * sc.domain.Ly * sc.wind.dz),
                                      rel=1e-12)
    d = Coupler(sc)
    d.load_state(c.state())
    np.testing.assert_array_equal(d.fema, c.fema)
    bad = c.state()
    bad["fema"] = bad["fema"][:-1]
    with pytest.raises(ValueError, match="another wind grid"):
        d.load_state(bad)
    with pytest.raises(ValueError, match="another version"):
        d.load_state({"fwin": np.zeros((3, 4))})


def test_mixing_length_wall_below_the_bed_surface():
    """A bed whose grains take only 80% of tau above its surface: no wind below z_b - wall_depth (the residual
    20% is the fluid stress left at the wall), the mixing-length profile above it."""
    sc = resolve("smoke")
    c = Coupler(sc)
    area = sc.domain.Lx * sc.domain.Ly
    zbed = np.repeat(np.arange(0.25, 10.0, 0.5), int(area * 0.5 * 0.55 / (math.pi / 6)))  # packed, phi ~ 0.55
    c.set_bed_surface(zbed, np.full(zbed.size, 0.5))
    assert c.z_b == pytest.approx(10.0)
    c.fema[:] = 0.0
    c.fema[c._cells(np.array([12.0]))[0]] = 0.8 * sc.fluid.tau / sc.wind.dz  # force density: 80% of tau at z = 12
    c.update_wind()
    z_w, tau_w = c.wall_fluid_stress()
    assert z_w == pytest.approx(10.0 - sc.wind.wall_depth)
    assert tau_w == pytest.approx(0.2 * sc.fluid.tau, rel=1e-9)
    assert np.all(c.u[c.edges <= z_w] == 0.0)
    above = c.edges > z_w
    assert np.all(c.u[above] > 0) and np.all(np.diff(c.u[above]) > 0)
    # the same wind as the solver fed tau_g = tau below the wall directly
    # (the composed numpy + WindSolver path against the compiled update)
    from aeolian.coupling import _wind_solver, edge_wind
    tg = np.where(c.edges <= z_w, sc.fluid.tau, np.where(c.edges <= 12.0, 0.8 * sc.fluid.tau, 0.0))
    np.testing.assert_allclose(c.u, edge_wind(*_wind_solver(sc, c.edges), c.edges, tg, 0.0), rtol=1e-12)
    np.testing.assert_allclose(c._du, np.diff(c.u), rtol=0, atol=0)
