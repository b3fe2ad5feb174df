"""Rendered decks: the glued layer is in no integrator, gravity, wall or drag group, both engines get the same
contact coefficients, the lattice starts without overlaps, the hand deck and the CLI (no engine); a prepared bed is at
rest (each engine, one small bed)."""

import json
import re
import numpy as np
import pytest

from aeolian import decks
from aeolian.scene import resolve


def _fix_groups(deck: str) -> dict[str, str]:
    """fix id -> group of every `fix` line."""
    return {m.group(1): m.group(2) for m in re.finditer(r"^fix\s+(\S+)\s+(\S+)\s", deck, re.M)}


@pytest.mark.parametrize("engine,pair", [("lammps", "legacy"), ("lammps", "granular"), ("liggghts", "legacy")])
def test_glued_layer_is_in_no_moving_group(engine, pair):
    deck = decks.render_transport(resolve("smoke"), engine, bed_data="bed.data", launch_ids=[7], lammps_pair=pair)
    groups = _fix_groups(deck)
    assert "integrate" in groups and "gravity" in groups and "floor" in groups
    movers = {k: g for k, g in groups.items() if not k.startswith("m")}  # LIGGGHTS material fixes are global
    assert set(movers.values()) == {"mobile"}, movers
    assert re.search(r"^group\s+mobile type 1$", deck, re.M) and re.search(r"^group\s+glued type 2$", deck, re.M)
    assert "c_glueforce[1]" in deck  # the force the glued layer takes is reported
    assert re.search(r"^velocity\s+launched set", deck, re.M)


def test_both_engines_get_the_same_contact_law():
    sc = resolve("smoke")
    c = sc.contact_coefficients()
    lmp = decks.render_transport(sc, "lammps", bed_data="b", lammps_pair="legacy")
    gra = decks.render_transport(sc, "lammps", bed_data="b")  # pair granular, the transport decks' default
    lig = decks.render_transport(sc, "liggghts", bed_data="b")
    fmt = lambda v: f"{v:.10g}"  # noqa: E731
    assert f"gran/hooke/history {fmt(c['kn'])} {fmt(c['kt'])} {fmt(c['gamma_n'])} {fmt(c['gamma_t'])} 0.5 1" in lmp
    assert f"hooke {fmt(c['kn'])} {fmt(c['gamma_n'])} tangential linear_history {fmt(c['kt'])} 0 0.5 " \
           f"damping mass_velocity" in gra  # x_gamma_t = gamma_t/gamma_n = contact.tangential_damping = 0
    assert "pair_style      gran model hooke/stiffness tangential history" in lig
    kn = re.search(r"property/global kn peratomtypepair 3 (.*)$", lig, re.M).group(1).split()
    assert float(kn[0]) == pytest.approx(c["kn"], rel=1e-9)
    gn = re.search(r"property/global gamman peratomtypepair 3 (.*)$", lig, re.M).group(1).split()
    assert float(gn[0]) == pytest.approx(c["gamma_n"], rel=1e-9) and float(gn[2]) == 0.0  # elastic top wall
    gt = re.search(r"property/global gammat peratomtypepair 3 (.*)$", lig, re.M).group(1).split()
    assert c["gamma_t"] == 0.0 and float(gt[0]) == 0.0  # no tangential dashpot: the same law on both engines
    damped = resolve("smoke").with_overrides(["contact.tangential_damping=0.5"])
    assert damped.contact_coefficients()["gamma_t"] == pytest.approx(0.5 * c["gamma_n"], rel=1e-12)
    assert f"linear_history {fmt(c['kt'])} 0.5 0.5 " in decks.render_transport(damped, "lammps", bed_data="b",
                                                                                 lammps_pair="granular")
    assert not re.search(r"^fix.*wall/reflect", lig, re.M)  # LIGGGHTS 3.8 lacks it: an elastic wall/gran top
    assert re.search(r"^fix\s+top mobile wall/gran .* primitive type 3 zplane", lig, re.M)


def assert_above_the_floor_without_overlaps(sc, a):
    """No grain of the initial rows `a` (lattice_atoms) below the floor or overlapping another (periodic in x)."""
    pos, rad = a[:, 4:7], a[:, 2] / 2
    assert np.all(pos[:, 2] >= rad - 1e-12)
    d = pos[:, None, :] - pos[None, :, :]
    d[..., 0] -= sc.domain.Lx * np.round(d[..., 0] / sc.domain.Lx)
    dist = np.linalg.norm(d, axis=-1) + np.eye(len(a)) * 1e9
    assert np.all(dist >= rad[:, None] + rad[None, :] - 1e-9)


def test_initial_cloud_is_random_mobile_and_without_overlaps():
    """The bed's grains start as a loose random cloud, all mobile, without overlaps (periodic in x) and above the
    floor; the bed deck cuts the floor-ordered layers, lowers the rest and glues its bottom slice."""
    sc = resolve("smoke")
    a = decks.lattice_atoms(sc)
    assert np.all(a[:, 1] == 1)
    assert_above_the_floor_without_overlaps(sc, a)
    deck = decks.render_bed(sc, "lammps", "lattice.data", "bed.data")
    cut = decks.bed_cut(sc)
    assert len(a) == decks.settled_grains(sc) > sc.n_grains  # the layers the deck cuts away settle too
    assert re.search(rf"^region\s+floorlayers block INF INF INF INF INF {cut['cut']:g} units box$", deck, re.M)
    assert re.search(r"^delete_atoms\s+region floorlayers$", deck, re.M)
    assert re.search(rf"^region\s+glue block INF INF INF INF INF {cut['glue']:g} units box$", deck, re.M)
    assert re.search(r"^set\s+region glue type 2$", deck, re.M)


def test_a_glued_row_is_a_regular_row_under_the_cloud():
    """domain.glued_layer = row: a regular row of glued grains on the floor whose gaps no grain passes, the cloud above
    it without overlaps, and a deck that cuts nothing; the default bed's hash does not carry the key."""
    sc = resolve("smoke").with_overrides(["domain.glued_layer=row"])
    a = decks.lattice_atoms(sc)
    row, cloud = a[a[:, 1] == 2], a[a[:, 1] == 1]
    assert len(a) == decks.settled_grains(sc) == sc.n_grains
    np.testing.assert_allclose(row[:, 6], row[:, 2] / 2)  # resting on the floor
    x = np.sort(row[:, 4])
    spacing = np.diff(np.r_[x, x[0] + sc.domain.Lx])
    np.testing.assert_allclose(spacing, sc.domain.Lx / len(row))
    assert spacing.max() < sc.grains.d_max + sc.grains.d_min / 2  # the widest gap is narrower than any grain
    assert_above_the_floor_without_overlaps(sc, a)
    assert cloud[:, 6].min() > row[:, 6].max()
    deck = decks.render_bed(sc, "lammps", "lattice.data", "bed.data")
    assert not re.search(r"^delete_atoms", deck, re.M) and not re.search(r"^set\s+region glue", deck, re.M)
    assert "glued_layer" not in resolve("smoke").bed_keys()["domain"]
    assert sc.bed_hash() != resolve("smoke").bed_hash()
    with pytest.raises(ValueError, match=r"domain.glued_layer.*'lattice'.*random.*row"):
        resolve("smoke").with_overrides(["domain.glued_layer=lattice"])


@pytest.mark.engine("lammps")
def test_a_bed_settled_on_a_glued_row_is_layered(tmp_path):
    """The contrast the random glued layer removes: the same cloud settled on a regular glued row orders into layers
    (layering number above 4 times that of random heights), where the random recipe's beds stay below 4 times
    (tests/test_dem_coupled.py, test_settled_beds_are_random)."""
    from aeolian.dem.bed import prepare_bed

    bed = prepare_bed(resolve("smoke").with_overrides(["domain.glued_layer=row"]), "lammps", tmp_path)
    meta = json.loads((bed / "bed.json").read_text())
    assert meta["layering"] > 4 * meta["layering_random"], meta
    assert meta["n_glued"] == int(resolve("smoke").domain.Lx // resolve("smoke").grains.d_max)


def test_layer_order_parameter():
    """The bed's layering number: 1 for centres in flat rows at the spacing searched, ~1/sqrt(N) for random
    heights (the structure factor of N uncorrelated centres)."""
    from aeolian.dem.bed import layering

    rows = np.repeat(np.arange(0.0, 40.0, 0.85), 20) + 0.5
    assert layering(rows, depth=(0.0, 30.0))["layering"] > 0.99
    assert layering(rows)["layering_period"] == pytest.approx(0.85, abs=2e-3)
    rng = np.random.default_rng(5)
    flat = rng.uniform(0.0, 40.0, 4000)
    out = layering(flat, depth=(0.0, 30.0))
    assert out["layering"] < 4 * out["layering_random"]


@pytest.mark.parametrize("engine", ["lammps", "liggghts"])
@pytest.mark.engine
def test_a_prepared_bed_is_at_rest(engine, tmp_path):
    """A bed the deck wrote is settled, not a snapshot of a falling cloud with its velocities zeroed: loaded into the
    transport deck without wind for 5 time units, no grain moves by 0.1 d and the mean of its 20 highest centres by
    0.02 d (a bed settled for a fixed time moved 37 of 209 grains by 0.25 d or more, its top by 0.9 d)."""
    from aeolian.dem import probes
    from aeolian.dem.bed import prepare_bed
    from aeolian.engines import run_in_process

    scene = resolve("smoke").with_overrides({"domain.Lx": 20.0})
    before = sorted(probes.read_bed(prepare_bed(scene, engine, tmp_path) / "bed.data"))
    after, _ = run_in_process(engine, probes.settle, scene, before, 5.0, 5.0, timeout=600)
    b, a = np.array([g[3:] for g in before]), np.array([g[3:] for g in sorted(after)])
    dx = (a[:, 0] - b[:, 0] + 10.0) % 20.0 - 10.0
    assert np.hypot(dx, a[:, 1] - b[:, 1]).max() < 0.1
    top = lambda z: np.sort(z)[-20:].mean()
    assert abs(top(a[:, 1]) - top(b[:, 1])) < 0.02


@pytest.mark.parametrize("kind", ["quasi2d", "3d"])
@pytest.mark.engine("lammps")
def test_the_decks_neighbour_bins_find_every_contact(kind, tmp_path):
    """LAMMPS bins of the whole neighbour cutoff find every contact the engine's default bins (half the cutoff, what
    the decks use: decks.NEIGHBOR_BIN = 0) find: on a settled bed, every grain's first-step force is the same to
    round-off (a missed contact changes a force by the order of a grain's weight, ~0.5), and so with bins 1.5x and 2x
    wider. (Over a long run the wider bins moved the bed observables: docs/validation.md, "Neighbour bins and the
    bed".)"""
    from aeolian.dem import probes
    from aeolian.dem.bed import prepare_bed
    from aeolian.engines import run_in_process

    dims = {"domain.Lx": 20.0} if kind == "quasi2d" else {"domain.kind": "3d", "domain.Lx": 8.0, "domain.Ly": 6.0}
    scene = resolve("smoke").with_overrides(dims)
    bed = str(prepare_bed(scene, "lammps", tmp_path) / "bed.data")
    cutoff = decks.neighbor_cutoff(scene)
    line = next(x for x in decks.render_transport(scene, "lammps", bed_data="b").splitlines() if "neigh_modify" in x)
    assert ("binsize" in line) == (decks.NEIGHBOR_BIN > 0)  # 0: the engine's default, no binsize given
    sizes = [0.0, 1.0 * cutoff, 1.5 * cutoff, 2.0 * cutoff]
    default, *others = run_in_process("lammps", probes.forces_by_bins, scene, bed, sizes, timeout=600)
    assert np.abs(default).max() > 1.0  # contacts carry the bed's weight
    for size, f in zip(sizes[1:], others):
        assert np.abs(f - default).max() < 1e-9, size


def test_resume_deck_reads_the_restart_and_launches_nobody():
    deck = decks.render_transport(resolve("smoke"), "lammps", restart="restart/restart.5280")
    assert "read_restart    restart/restart.5280" in deck and "read_data" not in deck
    assert "launched" not in deck
    with pytest.raises(ValueError, match="exactly one"):
        decks.render_transport(resolve("smoke"), "lammps")
    with pytest.raises(ValueError, match="lammps_pair"):
        decks.render_transport(resolve("smoke"), "lammps", bed_data="b", lammps_pair="fast")


def _cli(capsys, *args):
    from aeolian.cli import main

    rc = main(["dem", *args])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_cli_example_scene_and_deck(tmp_path, capsys):
    rc, out, _ = _cli(capsys, "example", "smoke")
    assert rc == 0 and "name: smoke" in out and "#" in out
    (tmp_path / "s.yaml").write_text(out)
    rc, _, err = _cli(capsys, "scene", "--from", str(tmp_path / "s.yaml"), "--set", "fluid.tau=0.06",
                      "--out", str(tmp_path / "t.yaml"))
    assert rc == 0, err
    assert resolve(str(tmp_path / "t.yaml")).fluid.tau == 0.06
    rc, _, err = _cli(capsys, "deck", "smoke", "--engine", "liggghts", "--out", str(tmp_path / "deck"))
    assert rc == 0, err
    assert {p.name for p in (tmp_path / "deck").iterdir()} == {"lattice.data", "bed.lig", "transport.lig"}
    assert re.search(r"^run\s+\d+$", (tmp_path / "deck" / "transport.lig").read_text(), re.M)
    rc, _, err = _cli(capsys, "scene", "--from", "smoke", "--set", "time.dt=0.01")
    assert rc == 2 and "time.dt" in err and "t_c/10" in err
