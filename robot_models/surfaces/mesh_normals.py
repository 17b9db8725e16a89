"""The pieces of the mesh surface's smooth normal field (robot_models.surfaces.mesh): the
corner normals of a triangle mesh with its creases kept, and the tangent frame's rates for
a normal whose rate is given."""

from __future__ import annotations

import numpy as np

from robot_models.arrays import Array, IntArray
from robot_models.surfaces.base import POLE_COS


def _unit(a: Array) -> Array:
    out: Array = a / np.linalg.norm(a, axis=-1, keepdims=True)
    return out


def _cross(a: Array, b: Array) -> Array:
    """a x b of two 3-vectors (np.cross costs ~20 us a call; this ~1 us)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def tangent_rates(n: Array, rate: Array) -> tuple[Array, Array, Array, Array, Array]:
    """``surfaces.base.tangent_frame`` (the same convention and formulas), with the normal's
    rate along a tangent t given as ``rate @ t``: t1, t2, dn_ds, dt1_ds, dt2_ds."""
    a = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < POLE_COS else np.array([1.0, 0.0, 0.0])
    na = float(n @ a)
    Pa = a - n * na
    norm = float(np.sqrt(Pa @ Pa))
    t2 = Pa / norm
    t1 = _cross(t2, n)
    dn_ds = np.empty((2, 3))
    dt1_ds = np.empty((2, 3))
    dt2_ds = np.empty((2, 3))
    for k, t in enumerate((t1, t2)):
        dn = rate @ t
        dPa = -(dn * na + n * float(dn @ a))
        dt2 = (dPa - t2 * float(t2 @ dPa)) / norm
        dn_ds[k] = dn
        dt2_ds[k] = dt2
        dt1_ds[k] = _cross(dt2, n) + _cross(t2, dn)
    return t1, t2, dn_ds, dt1_ds, dt2_ds


def corner_normals(V: Array, F: IntArray, crease: float) -> Array:
    """(m, 3 corners, 3) the normal each face uses at each of its vertices: the
    angle-weighted mean of the normals of the faces around that vertex that lie within
    ``crease`` [rad] of this face's normal (smoothing across edges, not across creases)."""
    P = V[F]  # (m, 3 corners, 3)
    n_f = _unit(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]))
    angle = np.empty(F.shape)
    for k in range(3):
        a = _unit(P[:, (k + 1) % 3] - P[:, k])
        b = _unit(P[:, (k + 2) % 3] - P[:, k])
        angle[:, k] = np.arccos(np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0))
    vertex = F.reshape(-1)
    face = np.repeat(np.arange(len(F)), 3)
    weight = angle.reshape(-1)
    order = np.argsort(vertex, kind="stable")
    counts = np.bincount(vertex, minlength=len(V))
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    size = counts[vertex[order]]  # the group size of each sorted corner
    first = starts[vertex[order]]
    me = np.repeat(np.arange(len(order)), size)  # each (corner, partner) pair, sorted order
    block = np.repeat(np.cumsum(size) - size, size)
    partner = first[me] + (np.arange(len(me)) - block)
    fi, fj = face[order[me]], face[order[partner]]
    near = np.einsum("ij,ij->i", n_f[fi], n_f[fj]) > np.cos(crease)
    out = np.zeros((len(order), 3))
    contribution = weight[order[partner[near]], None] * n_f[fj[near]]
    np.add.at(out, order[me[near]], contribution)
    return _unit(out).reshape(len(F), 3, 3)
