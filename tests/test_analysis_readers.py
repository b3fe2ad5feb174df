"""Dump readers: fast path against MDAnalysis, column orders, LIGGGHTS layouts, and the named bad inputs."""

import numpy as np
import pytest

from analysis.profiles import ProfileAnalysis
from analysis.readers import (ContactReader, DumpError, DumpIndex, contact_heights, liggghts_contact_columns,
                              open_dump)
from benchmarks.synthetic import write_dump

COLS = ["id", "type", "radius", "x", "y", "z", "vx", "vy", "vz"]


def frames(n=200, nframes=4, seed=0, shuffle=True):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(nframes):
        ids = np.arange(1, n + 1)
        if shuffle:
            ids = rng.permutation(ids)
        out.append({"step": 100 * k, "id": ids, "type": np.ones(n), "radius": rng.uniform(0.45, 0.55, n),
                    "x": rng.uniform(0, 10, n), "y": rng.uniform(0, 1, n), "z": rng.uniform(0, 10, n),
                    "vx": rng.normal(1, 1, n), "vy": rng.normal(0, 0.1, n), "vz": rng.normal(0, 0.5, n)})
    return out


def profile(path, backend="fast", batched=True, **kw):
    reader = open_dump(path, backend=backend, **kw)
    return ProfileAnalysis(reader, dz=0.25, zmin=0, zmax=10, batched=batched).run().results


def test_fast_path_and_mdanalysis_give_identical_profiles(tmp_path):
    p = tmp_path / "a.dump"
    write_dump(p, frames(), COLS, fmt="%g")  # LAMMPS' default %g output
    # frame by frame, grains in id order on both sides: the same sums in the same order, bit for bit
    fast = profile(p, "fast", batched=False, dtype=np.float32)
    mda = profile(p, "mdanalysis", batched=False)
    assert np.array_equal(fast.profiles.to_numpy(), mda.profiles.to_numpy(), equal_nan=True)
    assert np.array_equal(fast.timeseries["Q"].to_numpy(), mda.timeseries["Q"].to_numpy())
    # batched (the default): the fast path sums in file order, MDAnalysis in id order; equal to rounding
    fb, mb = profile(p, "fast", dtype=np.float32), profile(p, "mdanalysis")
    for r in (fb, mb):
        np.testing.assert_allclose(r.profiles.to_numpy(), mda.profiles.to_numpy(), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(r.timeseries["Q"], mda.timeseries["Q"], rtol=1e-12, atol=1e-15)
    # default float64 fast path agrees to float32 precision
    f64 = profile(p, "fast")
    assert np.allclose(f64.profiles["phi"], fast.profiles["phi"], rtol=0, atol=1e-12 + 1e-6 * fast.profiles["phi"])


def test_any_column_order_and_padding(tmp_path):
    fr = frames(nframes=2)
    write_dump(tmp_path / "a.dump", fr, COLS)
    write_dump(tmp_path / "b.dump", fr, ["vz", "z", "id", "vx", "radius", "vy", "y", "x", "type"], fmt="%14.8g",
               trailing_space=False)  # padded, foreign column order
    a, b = profile(tmp_path / "a.dump"), profile(tmp_path / "b.dump")
    assert np.allclose(a.profiles.fillna(0), b.profiles.fillna(0), rtol=1e-5, atol=1e-7)  # 8 digits written


def test_diameter_and_scaled_coordinates(tmp_path):
    fr = frames(nframes=1)
    f2 = dict(fr[0])
    f2["diameter"] = 2 * f2.pop("radius")
    f2["zs"] = f2.pop("z") / 10.0  # box 0..10 in z
    f2["xs"], f2["ys"] = f2.pop("x") / 10.0, f2.pop("y")
    write_dump(tmp_path / "a.dump", fr, COLS)
    write_dump(tmp_path / "b.dump", [f2], ["id", "type", "diameter", "xs", "ys", "zs", "vx", "vy", "vz"])
    a, b = profile(tmp_path / "a.dump"), profile(tmp_path / "b.dump")
    assert np.allclose(a.profiles.fillna(0), b.profiles.fillna(0), rtol=1e-6, atol=1e-8)


def test_truncated_last_frame_is_skipped_and_reported(tmp_path):
    p = tmp_path / "a.dump"
    write_dump(p, frames(nframes=3), COLS)
    text = p.read_bytes()
    p.write_bytes(text[: len(text) - 3000])  # cut in the middle of the last frame
    idx = DumpIndex(p)
    assert len(idx) == 2 and any("truncated" in r for r in idx.report)
    res = profile(p)
    assert res.n_frames == 2 and any("truncated" in r for r in res.report)
    res_mda = profile(p, "mdanalysis")  # MDAnalysis path never touches the broken frame
    assert np.allclose(res_mda.profiles["phi"], res.profiles["phi"], atol=1e-6)


def test_frame_with_wrong_atom_count_in_the_middle_fails(tmp_path):
    p = tmp_path / "a.dump"
    write_dump(p, frames(nframes=3), COLS)
    lines = p.read_text().splitlines(keepends=True)
    del lines[15]  # an atom line of the first frame
    p.write_text("".join(lines))
    with pytest.raises(DumpError, match="data lines but its header says 200"):
        DumpIndex(p)
    with pytest.raises(DumpError, match="data lines but its header says 200"):  # counted in the parser threads
        profile(p)


@pytest.mark.parametrize("damage", ["short", "text"])
def test_short_or_unreadable_data_line_fails(tmp_path, damage):
    """A data line with a value missing, or a value that is not a number, in the middle of a frame: the fast path
    names the file and the batch; it never returns a profile with a shifted or missing column."""
    p = tmp_path / "a.dump"
    write_dump(p, frames(nframes=3), COLS)
    lines = p.read_text().splitlines(keepends=True)
    k = 9 + 200 + 9 + 50  # an atom line of the second frame
    parts = lines[k].split()
    parts = parts[:-1] if damage == "short" else parts[:6] + ["abc"] + parts[7:]  # vx, which profiles need
    lines[k] = " ".join(parts) + "\n"
    p.write_text("".join(lines))
    with pytest.raises(DumpError, match="short or unreadable data line"):
        profile(p)


def test_changed_atom_count_fast_ok_mdanalysis_refused(tmp_path):
    fr = frames(nframes=3)
    small = {k: (v[:150] if isinstance(v, np.ndarray) else v) for k, v in fr[1].items()}
    fr[1] = small
    p = tmp_path / "a.dump"
    write_dump(p, fr, COLS)
    with pytest.raises(DumpError, match="atom count changes"):
        open_dump(p, backend="mdanalysis")
    res = profile(p)
    assert res.n_frames == 3
    assert np.isclose(res.profiles["n"].sum(), (200 + 150 + 200) / 3)  # grains per frame, averaged honestly


def test_missing_radius_column_is_named(tmp_path):
    p = tmp_path / "a.dump"
    write_dump(p, frames(nframes=1), ["id", "type", "x", "y", "z", "vx", "vy", "vz"])
    with pytest.raises(DumpError, match=r"lacks column\(s\) \['radius'\]"):
        profile(p)
    assert profile(p, radius=0.5).n_frames == 1  # a fixed radius is accepted when given


def test_empty_and_foreign_files(tmp_path):
    (tmp_path / "empty.dump").write_text("")
    with pytest.raises(DumpError, match="empty file"):
        DumpIndex(tmp_path / "empty.dump")
    (tmp_path / "x.dump").write_text("1 2 3\n4 5 6\n")
    with pytest.raises(DumpError, match="not a LAMMPS/LIGGGHTS text dump"):
        DumpIndex(tmp_path / "x.dump")
    with pytest.raises(FileNotFoundError):
        DumpIndex(tmp_path / "nope.dump")


def test_repeated_steps_from_a_resumed_run_keep_the_last_copy(tmp_path):
    fr = frames(nframes=3)
    again = dict(fr[2])
    again["vx"] = again["vx"] + 10
    p = tmp_path / "a.dump"
    write_dump(p, fr + [again], COLS)
    idx = DumpIndex(p)
    assert list(idx.steps) == [0, 100, 200] and any("repeated" in r for r in idx.report)
    last = list(open_dump(p).frames())[-1]
    assert np.allclose(np.sort(last.data["vx"]), np.sort(again["vx"]), atol=1e-8)


def test_several_files_are_one_trajectory(tmp_path):
    fr = frames(nframes=4)
    for k, f in enumerate(fr):
        write_dump(tmp_path / f"atoms.{f['step']}.dump", [f], COLS)
    write_dump(tmp_path / "all.dump", fr, COLS)
    a = profile(str(tmp_path / "atoms.*.dump"))
    b = profile(tmp_path / "all.dump")
    assert a.n_frames == 4 and np.allclose(a.profiles.fillna(0), b.profiles.fillna(0))


def _contacts(tmp_path, atoms_frame, ids1, ids2, f, names=("id1", "id2", "bx", "by", "bz", "fnx", "fny", "fnz",
                                                         "ftx", "fty", "ftz")):
    z = dict(zip(atoms_frame["id"], atoms_frame["z"]))
    bz = np.array([z[i] - z[j] for i, j in zip(ids1, ids2)])
    rows = np.column_stack([ids1, ids2, np.zeros_like(bz), np.zeros_like(bz), bz, f, 0 * f])
    write_dump(tmp_path / "c.local", [{"step": atoms_frame["step"], "rows": rows}], list(names), kind="entries")
    return tmp_path / "c.local"


def test_contacts_must_match_the_atoms_file(tmp_path):
    fr = frames(nframes=1, shuffle=False)
    write_dump(tmp_path / "a.dump", fr, COLS)
    f = np.array([[0.1, 0.0, 1.0], [0.2, 0.0, 2.0]])
    c = _contacts(tmp_path, fr[0], [1, 2], [3, 4], f)
    res = ProfileAnalysis(open_dump(tmp_path / "a.dump"), 0.5, contacts=ContactReader(c), zmin=0, zmax=10).run()
    assert res.results.n_contact_frames == 1
    # other atoms file (positions differ): branch vectors disagree -> refused
    other = frames(nframes=1, seed=5, shuffle=False)
    write_dump(tmp_path / "b.dump", other, COLS)
    with pytest.raises(DumpError, match="does not belong"):
        ProfileAnalysis(open_dump(tmp_path / "b.dump"), 0.5, contacts=ContactReader(c), zmin=0, zmax=10).run()
    # unknown ids -> refused
    c2 = _contacts(tmp_path, fr[0], [1, 2], [3, 4], f)
    text = c2.read_text().replace("\n1 3 ", "\n1 999 ")
    c2.write_text(text)
    with pytest.raises(DumpError, match="absent from the atoms dump"):
        ProfileAnalysis(open_dump(tmp_path / "a.dump"), 0.5, contacts=ContactReader(c2), zmin=0, zmax=10).run()
    # no common time step -> refused
    fr2 = [dict(fr[0], step=5000)]
    write_dump(tmp_path / "late.dump", fr2, COLS)
    with pytest.raises(DumpError, match="no contact frame has a time step"):
        ProfileAnalysis(open_dump(tmp_path / "late.dump"), 0.5, contacts=ContactReader(c), zmin=0, zmax=10).run()


def test_unnamed_contact_columns_are_refused_and_liggghts_layout_read(tmp_path):
    fr = frames(nframes=1, shuffle=False)
    a = fr[0]
    rows = np.array([[1, 2]], float)
    write_dump(tmp_path / "u.local", [{"step": 0, "rows": np.column_stack([rows, [[1.0, 2.0, 3.0]]])}],
               ["c_p[1]", "c_p[2]", "c_f[1]", "c_f[2]", "c_f[3]"], kind="entries")
    with pytest.raises(DumpError, match="do not say which is"):
        list(ContactReader(tmp_path / "u.local").frames())
    # LIGGGHTS pair/gran/local pos id force_normal force_tangential: 15 fields by position
    z1, z2 = a["z"][0], a["z"][1]
    row = [a["x"][0], a["y"][0], z1, a["x"][1], a["y"][1], z2, 1, 2, 0, 0.5, 0.0, 4.0, 0.1, 0.0, -0.5]
    names = list(liggghts_contact_columns("contacts", ("pos", "id", "force_normal", "force_tangential")))
    write_dump(tmp_path / "l.local", [{"step": 0, "rows": np.array([row])}], names, kind="entries")
    cr = ContactReader(tmp_path / "l.local")
    c = next(cr.frames())
    assert any("LIGGGHTS" in r for r in cr.report)
    assert np.allclose([c.data["fx"][0], c.data["fz"][0]], [0.6, 3.5])
    z1c, z2c = contact_heights(c, None)
    assert np.isclose(z1c[0], z1) and np.isclose(z2c[0], z2)


def test_quasi2d_dump_normalises_by_unit_width(tmp_path):
    # grains confined to y = 0.66 in a box 1.32 wide (as the quasi-2D decks write): phi per Delta_y = 1 (Eq. S4)
    fr = frames(nframes=1)
    fr[0]["y"] = np.full(200, 0.66)
    write_dump(tmp_path / "q.dump", fr, COLS, box=((0, 10), (0, 1.32), (0, 10)))
    res = profile(tmp_path / "q.dump")
    vol = (4 / 3 * np.pi * fr[0]["radius"] ** 3).sum()
    assert np.isclose((res.profiles["phi"] * 0.25).sum(), vol / 10.0)
    assert any("quasi-2D" in r for r in res.report)
    forced = ProfileAnalysis(open_dump(tmp_path / "q.dump"), 0.25, zmin=0, zmax=10, area=13.2).run().results
    assert np.isclose((forced.profiles["phi"] * 0.25).sum(), vol / 13.2)


def test_profiles_on_two_processes_equal_one(tmp_path):
    """run(n_workers=2): shares of the frames on two processes, merged: the same profiles and per-frame Q."""
    p = tmp_path / "a.dump"
    write_dump(p, frames(nframes=5), COLS)
    one = ProfileAnalysis(open_dump(p), dz=0.25, zmin=0, zmax=10).run(tmin=100).results
    two = ProfileAnalysis(open_dump(p), dz=0.25, zmin=0, zmax=10).run(tmin=100, n_workers=2).results
    assert two.n_frames == one.n_frames == 4
    np.testing.assert_allclose(two.profiles.to_numpy(), one.profiles.to_numpy(), rtol=1e-12, atol=1e-15)
    assert two.timeseries.equals(one.timeseries)
    with pytest.raises(ValueError, match="n_workers"):
        ProfileAnalysis(open_dump(p), dz=0.25).run(n_workers=0)
