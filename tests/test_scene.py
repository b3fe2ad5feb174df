"""Scene validation, YAML round trip, examples, overrides, and the contact coefficients against an independent
integration of the spring-dashpot collision."""

import math
import warnings

import pytest
from scipy.integrate import solve_ivp

from aeolian.scene import EXAMPLES, Scene, example_path, hertz_restitution, resolve


def test_examples_load_and_round_trip(tmp_path):
    for name in EXAMPLES:
        sc = resolve(name)
        assert sc.name == name
        sc.save(tmp_path / f"{name}.yaml")
        again = Scene.load(tmp_path / f"{name}.yaml")
        assert again.to_dict() == sc.to_dict()
        # the packaged file is commented YAML, not the bare dump
        assert "#" in example_path(name).read_text()


def test_smoke_is_ci_sized_and_in_the_requested_regime():
    sc = resolve("smoke")
    assert 900 <= sc.n_grains <= 1200
    assert sc.domain.kind == "quasi2d" and sc.domain.Ly == 1
    assert 0.03 <= sc.fluid.tau <= 0.08 and 1500 <= sc.fluid.s <= 2500
    assert sc.u_star == pytest.approx(math.sqrt(sc.fluid.s * sc.fluid.tau))


def test_viscosity_balances_weight_at_settling_velocity():
    sc = resolve("smoke")
    re_c, cd_inf, m = sc.drag_triple
    re = sc.fluid.v_s / sc.nu
    cd = ((re_c / re) ** (1 / m) + cd_inf ** (1 / m)) ** m  # Eq. S1
    assert math.pi / (8 * sc.fluid.s) * cd * sc.fluid.v_s**2 == pytest.approx(math.pi / 6, rel=1e-9)


@pytest.mark.parametrize("key,value,needle", [
    ("time.dt", 0.0031, "t_c/10"),
    ("fluid.drag_law", "stokes", "duran"),
    ("fluid.drag_law", [24, 0.5], "three positive numbers"),
    ("seed", 12345, "prime above 10000"),
    ("domain.Ly", 2.0, "quasi2d domain has Delta_y = 1"),
    ("wind.closure", "k-epsilon", "mixing_length"),
    ("contact.restitution", 1.5, "(0, 1]"),
    ("contact.tangential_damping", -0.5, "gamma_t/gamma_n >= 0"),
    ("grains.d_max", 1.2, "d_min + d_max = 2"),
    ("fluid.v_s", 500.0, "no viscosity"),
    ("coupling.wind_every", 15, "multiple of coupling.every"),
    ("initial.condition", "explode", "launch"),
])
def test_bad_values_name_key_value_and_fix(key, value, needle):
    with pytest.raises(ValueError) as err:
        resolve("smoke").with_overrides({key: value})
    msg = str(err.value)
    assert f"'{key}'" in msg and repr(value) in msg and needle in msg


def test_unknown_key_lists_valid_keys(tmp_path):
    data = resolve("smoke").to_dict()
    data["fluid"]["taux"] = 0.05
    with pytest.raises(ValueError, match=r"fluid\.taux.*valid keys in fluid are"):
        Scene.from_dict(data)
    with pytest.raises(ValueError, match="key=value"):
        resolve("smoke").with_overrides(["fluid.tau"])


def test_dt_warns_between_tc20_and_tc10():
    with pytest.warns(UserWarning, match="t_c/20"):
        resolve("smoke").with_overrides(["time.dt=0.002"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        resolve("smoke").with_overrides(["time.dt=0.0015"])


def test_overrides_parse_yaml_values():
    sc = resolve("smoke").with_overrides(["fluid.drag_law=[32, 1, 1.5]", "domain.Lx=200", "wind.closure=fully_rough"])
    assert sc.drag_triple == (32.0, 1.0, 1.5)
    assert sc.domain.Lx == 200.0 and isinstance(sc.domain.Lx, float)
    assert sc.wind.closure == "fully_rough"


def test_bed_hash_follows_only_bed_keys():
    sc = resolve("smoke")
    assert sc.with_overrides(["fluid.tau=0.07"]).bed_hash() == sc.bed_hash()
    assert sc.with_overrides(["initial.condition=rest"]).bed_hash() == sc.bed_hash()
    assert sc.with_overrides(["domain.Lx=120"]).bed_hash() != sc.bed_hash()
    assert sc.with_overrides(["contact.friction=0.4"]).bed_hash() != sc.bed_hash()


def test_hooke_coefficients_give_contact_time_and_restitution():
    """Integrate m_eff x'' = -k x - m_eff g_n x' with solve_ivp until the spring force vanishes."""
    sc = resolve("smoke")
    c = sc.contact_coefficients()
    k, g, m = c["kn"], c["gamma_n"], c["m_eff"]

    def rhs(t, y):
        return [y[1], -k / m * y[0] - g * y[1]]

    def separation(t, y):  # contact ends when the normal force k x + m g x' returns to zero (x > 0 is overlap)
        return k * y[0] + m * g * y[1] if t > 1e-6 else 1.0
    separation.terminal, separation.direction = True, -1
    sol = solve_ivp(rhs, (0, 1), [0.0, 1.0], events=separation, rtol=1e-11, atol=1e-13, max_step=1e-4)
    t_end = sol.t_events[0][0]
    v_out = -sol.y_events[0][0][1]
    # the overlap-zero time is pi/omega exactly; the force-zero time is slightly earlier (attractive-force cut)
    omega = math.sqrt(k / m - g**2 / 4)
    assert math.pi / omega == pytest.approx(sc.contact.t_c, rel=1e-12)
    assert t_end == pytest.approx(sc.contact.t_c, rel=0.05)
    x_end = solve_ivp(rhs, (0, sc.contact.t_c), [0.0, 1.0], rtol=1e-11, atol=1e-13).y[1][-1]
    assert -x_end == pytest.approx(sc.contact.restitution, rel=1e-6)
    assert v_out > 0.85


def test_hertz_damping_gives_the_restitution_at_unit_speed():
    """Hertz: gamma_n is solved so that the engines' law (dashpot scaled by sqrt(R_eff delta)) rebounds with e at
    impact speed 1; no dashpot rebounds elastically (energy conservation, exact); e falls with the impact speed."""
    sc = resolve("smoke").with_overrides(["contact.law=hertz"])
    c = sc.contact_coefficients()
    k, m = c["kn"], c["m_eff"]
    assert hertz_restitution(k, m, 0.25, 0.0) == pytest.approx(1.0, abs=1e-6)
    assert hertz_restitution(k, m, 0.25, c["gamma_n"]) == pytest.approx(sc.contact.restitution, abs=1e-8)
    e = [hertz_restitution(k, m, 0.25, c["gamma_n"], v) for v in (0.3, 1.0, 5.0)]
    assert e[0] > e[1] > e[2]
    assert resolve("smoke").with_overrides(["contact.law=hertz", "contact.restitution=1.0"]) \
        .contact_coefficients()["gamma_n"] == 0.0


@pytest.mark.parametrize("law", ["hooke", "hertz"])
def test_head_on_overlap_is_the_undamped_peak(law):
    """Scene.head_on_overlap against solve_ivp of m_eff x'' = -F(x) (no dashpot) up to x' = 0, at three speeds; the
    overlap grows as t_c at a given speed for both laws (the runner's advice on soft contacts relies on it)."""
    sc = resolve("smoke").with_overrides([f"contact.law={law}"])
    c = sc.contact_coefficients()
    k, m = c["kn"], c["m_eff"]
    force = (lambda x: k * x) if law == "hooke" else (lambda x: k * math.sqrt(0.25 * max(x, 0.0)) * max(x, 0.0))

    def turn(t, y):
        return y[1]
    turn.terminal, turn.direction = True, -1
    for v in (1.0, 10.0, 50.0):
        sol = solve_ivp(lambda t, y: [y[1], -force(y[0]) / m], (0, 1), [0.0, v], events=turn, rtol=1e-11, atol=1e-13)
        assert sc.head_on_overlap(v) == pytest.approx(sol.y_events[0][0][0], rel=1e-6)
    if law == "hooke":
        assert sc.head_on_overlap(10.0) == pytest.approx(10.0 * sc.contact.t_c / math.pi, rel=0.01)
    stiffer = resolve("smoke").with_overrides([f"contact.law={law}", f"contact.t_c={sc.contact.t_c / 2}"])
    assert stiffer.head_on_overlap(10.0) == pytest.approx(0.5 * sc.head_on_overlap(10.0), rel=0.01)


BAD_YAML = {
    "indentation": ("name: bad\nfluid:\n  s: 2000\n   tau: 0.05\n", 4),  # a key indented deeper than its sibling
    "unclosed flow mapping": ("name: bad\nfluid: {s: 2000, tau: 0.05\ntime:\n  duration: 10\n", 3),
}


@pytest.mark.parametrize("case", sorted(BAD_YAML))
def test_yaml_syntax_error_names_file_line_and_fix(tmp_path, case):
    text, line = BAD_YAML[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError) as err:
        Scene.load(path)
    msg = str(err.value)
    assert "\n" not in msg and str(path) in msg and f"line {line}," in msg and "fix the YAML" in msg


@pytest.mark.parametrize("argv", [["dem", "scene", "--from", "{bad}"], ["dem", "run", "{bad}", "--out", "{out}"],
                                  ["dem", "bed", "{bad}", "--out", "{out}"]])
def test_cli_turns_a_yaml_syntax_error_into_one_line_and_exit_2(tmp_path, capsys, argv):
    from aeolian.cli import main

    bad, out = tmp_path / "bad.yaml", tmp_path / "out"
    bad.write_text(BAD_YAML["indentation"][0])
    assert main([a.format(bad=bad, out=out) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("aeolian: error: scene file") and "line 4," in err and len(err.splitlines()) == 1
    assert not out.exists()  # nothing was started


def test_set_with_a_yaml_syntax_error_names_the_key(capsys):
    from aeolian.cli import main

    assert main(["dem", "scene", "--from", "smoke", "--set", "fluid.tau=[0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "'fluid.tau'" in err and "not a YAML value" in err and len(err.splitlines()) == 1
