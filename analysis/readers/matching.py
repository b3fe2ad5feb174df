"""Matching a contact frame to the atoms frame of the same step: the centre heights of the two grains of each
contact (:func:`contact_heights`), with the checks that the two files belong together.
"""

from __future__ import annotations

import numpy as np

from .index import DumpError, Frame


def contact_heights(contacts: Frame, atoms: Frame | None, *, tol: float = 1e-3,
                    path: str = "") -> tuple[np.ndarray, np.ndarray]:
    """Centre heights (z1, z2) of the two grains of each contact.

    From the atoms frame of the same step (z of id1; z2 = z1 - dz when the branch vector is given, else z of
    id2), or from z1, z2 in the contact dump. Raises :class:`DumpError` when the files do not belong together:
    other step, unknown ids, or branch vectors that disagree with the atom positions by more than ``tol`` (d).
    """
    c = contacts.data
    if atoms is None:
        if "z1" in c and "z2" in c:
            return c["z1"], c["z2"]
        raise DumpError(f"{path}: contact dump has no positions (z1, z2); give the atoms dump of the same run")
    if atoms.step != contacts.step:
        raise DumpError(f"{path}: contacts at step {contacts.step} but atoms at step {atoms.step}: dump both with "
                        f"the same interval")
    ids = atoms.data.get("id")
    if ids is None:
        raise DumpError(f"{path}: atoms dump has no `id` column, so contacts cannot be matched to grains")
    z = np.asarray(atoms.data["z"], float)
    i1 = np.searchsorted(ids, c["id1"])
    i2 = np.searchsorted(ids, c["id2"])
    n = ids.size
    bad = (i1 >= n) | (i2 >= n)
    bad |= ids[np.minimum(i1, n - 1)] != c["id1"]
    bad |= ids[np.minimum(i2, n - 1)] != c["id2"]
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise DumpError(f"{path}: step {contacts.step}: contact between ids {c['id1'][k]} and {c['id2'][k]} names "
                        f"grain(s) absent from the atoms dump ({int(bad.sum())} such contacts): the contacts file "
                        f"does not belong to this atoms file")
    z1 = z[i1]
    if "dz" in c:
        z2 = z1 - c["dz"]
        # non-periodic z: the branch vector must join the two dumped centres
        dev = np.abs(z[i2] - z2)
        if dev.size and dev.max() > tol:
            k = int(np.argmax(dev))
            raise DumpError(f"{path}: step {contacts.step}: branch vector of contact {c['id1'][k]}-{c['id2'][k]} "
                            f"differs from the atom positions by {dev[k]:.3g} d: the contacts file does not belong "
                            f"to this atoms file (or z is periodic)")
        return z1, z2
    z2 = z[i2]
    if "z1" in c:
        dev = np.abs(c["z1"] - z1)
        if dev.size and dev.max() > tol:
            raise DumpError(f"{path}: step {contacts.step}: contact positions differ from the atoms dump by up to "
                            f"{dev.max():.3g} d: the contacts file does not belong to this atoms file")
    return z1, z2
