"""Delaunay edge flips at a fixed face count (beyond the paper): after each simplification round, interior
edges whose two opposite angles sum to more than π are flipped, which raises the smallest angles without
changing the vertex positions, the face count or the tiling.

An edge (a, b) between faces (a, b, c) and (b, a, d) that is not locally Delaunay always lies in a strictly
convex quad, so the two faces across the other diagonal c–d tile the same quad; each flip is still checked
against a minimum area. Rounds flip an independent set of edges (no two sharing a face) until none is left.

Examples
--------
>>> import numpy as np
>>> v = np.array([[0, 0], [10, 0], [10, 1], [0, 1]], float)
>>> f = np.array([[0, 1, 2], [0, 2, 3]])  # the long diagonal: two thin faces
>>> delaunay_flips(v, f).tolist() == f.tolist()  # a rectangle's diagonals are equally Delaunay
True
"""

from __future__ import annotations

import numpy as np

from .. import geometry


def _opposite_angle(p, q, r):
    """Angle at r in triangle (p, q, r)."""
    u, w = p - r, q - r
    cross = np.abs(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0])
    return np.arctan2(cross, (u * w).sum(1))


def delaunay_flips(
    vertices: np.ndarray, faces: np.ndarray, min_area: float = 0.0, rounds: int = 50, tol: float = 1e-9
) -> np.ndarray:
    """Faces after flipping every non-locally-Delaunay interior edge (positions unchanged)."""
    v = np.asarray(vertices, np.float64)
    f = np.array(faces, np.int64, copy=True)
    for _ in range(rounds):
        edges, sides = geometry.edge_faces(f)
        inner = sides[:, 1] >= 0
        e, s = edges[inner], sides[inner]
        f0, f1 = f[s[:, 0]], f[s[:, 1]]
        a, b = e[:, 0], e[:, 1]
        # the vertex of each face opposite the edge
        c = f0.sum(1) - a - b
        d = f1.sum(1) - a - b
        ang = _opposite_angle(v[a], v[b], v[c]) + _opposite_angle(v[a], v[b], v[d])
        cand = np.flatnonzero(ang > np.pi + tol)
        if len(cand) == 0:
            break
        cand = cand[np.argsort(-ang[cand], kind="stable")]
        used = np.zeros(len(f), bool)
        pick = []
        for k in cand:  # an independent set, worst edges first
            i, j = s[k]
            if not used[i] and not used[j]:
                used[i] = used[j] = True
                pick.append(k)
        pick = np.array(pick)
        a, b, c, d = a[pick], b[pick], c[pick], d[pick]
        i, j = s[pick, 0], s[pick, 1]
        # orient the new faces (c, d, x) positively: the edge c-d replaces a-b
        n0 = np.stack([c, a, d], 1)
        n1 = np.stack([d, b, c], 1)
        n0 = np.where((geometry.signed_areas(v, n0) < 0)[:, None], n0[:, [0, 2, 1]], n0)
        n1 = np.where((geometry.signed_areas(v, n1) < 0)[:, None], n1[:, [0, 2, 1]], n1)
        ok = (geometry.signed_areas(v, n0) > max(min_area, 0.0)) & (
            geometry.signed_areas(v, n1) > max(min_area, 0.0)
        )
        if not ok.any():
            break
        f[i[ok]] = n0[ok]
        f[j[ok]] = n1[ok]
    return f
