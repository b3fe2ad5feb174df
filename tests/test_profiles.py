"""Known answers for the binning kernel aeolian.profiles (Eqs. S3-S9)."""

import pickle

import numpy as np
import pytest

from aeolian.profiles import ProfileAccumulator, sphere_volume, transport_rate, uniform_edges


def simple_cubic(nx, ny, nz, a, r):
    """Centres of a simple cubic lattice of spacing a, layers at z = a/2, 3a/2, ..."""
    x, y, z = np.meshgrid((np.arange(nx) + 0.5) * a, (np.arange(ny) + 0.5) * a, (np.arange(nz) + 0.5) * a,
                          indexing="ij")
    return x.ravel(), y.ravel(), z.ravel(), np.full(x.size, r)


def test_lattice_packing_gives_exact_phi():
    # simple cubic packing of touching spheres: phi = pi/6 per layer bin of width a (Eq. S4)
    a, r = 1.0, 0.5
    x, y, z, rad = simple_cubic(6, 4, 5, a, r)
    acc = ProfileAccumulator(uniform_edges(0, 5 * a, a), area=6 * a * 4 * a)
    acc.add_frame(z, rad, np.zeros((z.size, 3)))
    prof = acc.profiles()
    assert np.allclose(prof["phi"], np.pi / 6, rtol=1e-14)
    assert np.allclose(prof["n"], 24)
    # finer bins: the layer's volume sits in one bin of width a/4 -> phi = 4 pi/6 there, 0 elsewhere
    acc2 = ProfileAccumulator(uniform_edges(0, 5 * a, a / 4), area=24.0)
    acc2.add_frame(z, rad, np.zeros((z.size, 3)))
    phi = acc2.profiles()["phi"].to_numpy()
    assert np.allclose(phi[2::4], 4 * np.pi / 6) and np.allclose(np.delete(phi, np.s_[2::4]), 0)
    # integral of phi equals the total grain volume per area in both
    assert np.isclose((phi * a / 4).sum(), z.size * sphere_volume(r) / 24.0)


def test_prescribed_velocity_field_moments():
    # v_x = U(z) + c_x, v_z = c_z with c_x, c_z uniform on a lattice of values: <v_x> = U, <c_x^2>, <c_x c_z> known
    rng = np.random.default_rng(1)
    edges = uniform_edges(0, 4, 0.5)
    acc = ProfileAccumulator(edges, area=10.0)
    zc = 0.5 * (edges[:-1] + edges[1:])
    U = 2.0 * zc  # prescribed shear profile
    sx, sz, rho = 0.3, 0.2, 0.5  # prescribed fluctuation amplitudes and correlation
    for frame in range(4):
        z = np.repeat(zc, 200) + rng.uniform(-0.2, 0.2, zc.size * 200) * 0  # centres at bin middles
        # exactly balanced fluctuations: +-1 patterns so sample moments equal the prescribed ones
        e1 = np.tile([1, -1, 1, -1], zc.size * 50).astype(float)
        e2 = np.tile([1, 1, -1, -1], zc.size * 50).astype(float)
        cx = sx * e1
        cz = sz * (rho * e1 + np.sqrt(1 - rho**2) * e2)
        vx = np.repeat(U, 200) + cx
        acc.add_frame(z, 0.5, np.column_stack([vx, np.zeros_like(vx), cz]))
    p = acc.profiles()
    assert np.allclose(p["vx"], U, atol=1e-13)
    assert np.allclose(p["vz"], 0, atol=1e-13)
    assert np.allclose(p["Txx"], sx**2, rtol=1e-12)
    assert np.allclose(p["Tzz"], sz**2, rtol=1e-12)
    assert np.allclose(p["Txz"], rho * sx * sz, rtol=1e-12)
    assert np.allclose(p["pgk"], p["phi"] * sz**2)  # Eq. S7 kinetic part
    assert np.allclose(p["tgk"], -p["phi"] * rho * sx * sz)  # Eq. S6 kinetic part
    # Eq. S5: Q from the profile equals the per-frame sum
    assert np.isclose((p["q"] * 0.5).sum(), acc.transport_rate())


def test_volume_weighting_of_mixed_sizes():
    # two grains in one bin: <v_x> is weighted by r^3 (Eq. S3)
    acc = ProfileAccumulator(np.array([0.0, 1.0]), area=1.0)
    acc.add_frame([0.5, 0.5], [0.5, 1.0], np.array([[1.0, 0, 0], [0.0, 0, 0]]))
    w = 0.5**3 / (0.5**3 + 1.0)
    assert np.isclose(acc.profiles()["vx"].iloc[0], w)
    assert np.isclose(transport_rate([0.5, 1.0], [1.0, 0.0], 1.0), sphere_volume(0.5))


def test_contact_pair_hand_value():
    # grain 1 at z=1.3 rests on grain 2 at z=0.3; force on 1 by 2: F = (-2, 0, 5); area 4.
    # Eqs. S8-S9: over the branch line, p_g^c = F_z/A = 1.25 and tau_g^c = -F_x/A = 0.5; zero outside.
    acc = ProfileAccumulator(uniform_edges(0, 2, 0.25), area=4.0)
    acc.add_contacts([1.3], [0.3], np.array([[-2.0, 0.0, 5.0]]))
    p = acc.profiles()
    frac = np.array([0, 0.2 / 0.25, 1, 1, 1, 0.05 / 0.25, 0, 0])  # overlap of [0.3, 1.3] with each bin / dz
    assert np.allclose(p["pgc"], 1.25 * frac, atol=1e-14)
    assert np.allclose(p["tgc"], 0.5 * frac, atol=1e-14)
    # swapping the labels (force on 2 by 1 is -F) gives the same stresses
    acc2 = ProfileAccumulator(uniform_edges(0, 2, 0.25), area=4.0)
    acc2.add_contacts([0.3], [1.3], np.array([[2.0, 0.0, -5.0]]))
    assert np.allclose(acc2.profiles()["pgc"], p["pgc"])


def _brute_overlap(a, b, edges):
    lo, hi = edges[:-1], edges[1:]
    return np.clip(np.minimum(b, hi) - np.maximum(a, lo), 0, None)


def test_segment_overlap_matches_brute_force():
    rng = np.random.default_rng(7)
    edges = uniform_edges(-1, 3, 0.07)
    z1 = rng.uniform(-1.5, 3.5, 500)
    z2 = z1 + rng.uniform(-1.1, 1.1, 500)
    f = rng.normal(size=(500, 3))
    acc = ProfileAccumulator(edges, area=2.0)
    acc.add_contacts(z1, z2, f)
    want_p = np.zeros(edges.size - 1)
    for a1, a2, fz in zip(z1, z2, f[:, 2]):
        want_p += fz * np.sign(a1 - a2) * _brute_overlap(min(a1, a2), max(a1, a2), edges)
    want_p /= 2.0 * 0.07
    assert np.allclose(acc.profiles()["pgc"], want_p, atol=1e-12)


def test_merge_pickle_and_state_roundtrip(tmp_path):
    rng = np.random.default_rng(3)
    edges = uniform_edges(0, 5, 0.2)
    z, v = rng.uniform(0, 5, 300), rng.normal(size=(300, 3))
    whole = ProfileAccumulator(edges, 3.0)
    whole.add_frame(z, 0.5, v)
    whole.add_frame(z[::-1], 0.5, v)
    a, b = ProfileAccumulator(edges, 3.0), ProfileAccumulator(edges, 3.0)
    a.add_frame(z, 0.5, v)
    b.add_frame(z[::-1], 0.5, v)
    merged = pickle.loads(pickle.dumps(a)) + b
    assert merged.nframes == 2
    assert np.allclose(merged.profiles().fillna(0), whole.profiles().fillna(0))
    whole.save(tmp_path / "acc.npz")
    back = ProfileAccumulator.load(tmp_path / "acc.npz")
    assert np.allclose(back.profiles().fillna(0), whole.profiles().fillna(0))
    with pytest.raises(ValueError, match="different z_edges"):
        a.merge(ProfileAccumulator(uniform_edges(0, 5, 0.5), 3.0))


def test_grains_outside_grid_are_counted_not_binned():
    acc = ProfileAccumulator(uniform_edges(0, 1, 0.5), 1.0)
    acc.add_frame([-0.1, 0.2, 1.0, np.nan], 0.5, np.zeros((4, 3)))
    assert acc.outside == 3 and acc.profiles()["n"].sum() == 1


@pytest.mark.parametrize("bad", [dict(z_edges=[0, 0], area=1), dict(z_edges=[0, 1], area=0),
                                 dict(z_edges=[1, 0], area=1)])
def test_bad_grid_is_refused(bad):
    with pytest.raises(ValueError):
        ProfileAccumulator(np.asarray(bad["z_edges"], float), bad["area"])


def test_compiled_binning_equals_searchsorted_and_bincount():
    """The uniform grid's compiled pass (aeolian.kernels.bin_moments) against an independent numpy binning:
    bins [lo, hi) by searchsorted, sums by bincount. Heights on edges, below, above, NaN and inf included."""
    rng = np.random.default_rng(3)
    edges = uniform_edges(-0.5, 10, 0.25)
    z = np.concatenate([rng.uniform(-2, 12, 700), edges, edges[[0, -1]] - 1e-12, [np.nan, np.inf, -np.inf]])
    r, v = rng.uniform(0.45, 0.55, z.size), rng.normal(size=(z.size, 3))
    acc = ProfileAccumulator(edges, 20.0)
    acc.add_frame(z, r, v)
    acc.add_frame(z[:50], r[:50], v[:50])
    zz, rr, vv = np.concatenate([z, z[:50]]), np.concatenate([r, r[:50]]), np.concatenate([v, v[:50]])
    with np.errstate(invalid="ignore"):
        k = np.searchsorted(edges, zz, side="right") - 1
    inside = (k >= 0) & (k < edges.size - 1) & np.isfinite(zz)
    k, vol, vv = k[inside], sphere_volume(rr[inside]), vv[inside]
    nb = edges.size - 1
    expect = [np.bincount(k, weights=w, minlength=nb) for w in (
        np.ones(k.size), vol, vol * vv[:, 0], vol * vv[:, 1], vol * vv[:, 2], vol * vv[:, 0] ** 2,
        vol * vv[:, 1] ** 2, vol * vv[:, 2] ** 2, vol * vv[:, 0] * vv[:, 2])]
    np.testing.assert_allclose(acc.sums, np.array(expect), rtol=1e-12, atol=1e-14)
    assert acc.outside == zz.size - k.size and acc.nframes == 2
    assert acc.sums[0, 0] > 0 and acc.sums[0, -1] > 0  # the edge heights did land in the end bins
