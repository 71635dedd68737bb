"""Straighter outlines: the small wobbles of a boundary between two colors taken out (beyond the papers).

A mesh fitted to a color plan follows the plan's pixel outlines, so a boundary that should read as one straight
cut wobbles a few pixels from side to side. Judged blind, the straightened version was preferred: "straighter,
crisper", "bold and straight" against "wobbly", "jagged nicks". `straighten` moves each vertex that lies on a
boundary between exactly two colors onto the chord of its two neighbours along that boundary, where it is
within `tau` of the chord's length from it: a wobble. A corner (an ear's tip, a beak) is further from its
chord and stays. Each move changes the picture by the triangle between the vertex and the chord, at most `cut`
of the mean face's area, and is made only where the vertex's faces keep the area floor, get no more angles
under `min_angle` and no smaller smallest angle than min(`min_angle`, before). One sweep, Gauss-Seidel.
Vertices on the image border, and those with one or more than two colors around them, stay where they are.

Examples
--------
>>> import numpy as np
>>> from lowpoly.mesh import Mesh
>>> from lowpoly.triangulate import delaunay
>>> v = np.array([[0, 0], [20, 0], [20, 20], [0, 20], [11, 10], [4, 14], [16, 6]], float)
>>> m = Mesh(v, delaunay(v), 20, 20)
>>> below = (m.centroids[:, 1] > m.centroids[:, 0]).astype(int)  # two colors, split along the diagonal
>>> s = straighten(m.replace(colors=np.array([[0.0] * 3, [1.0] * 3])[below]))
>>> s.vertices[4].tolist(), s.meta["straighten"]  # the wobble at (11, 10) moved onto the diagonal
([10.5, 10.5], {'moves': 1, 'changed_px2': 10.0})
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import geometry
from .polish import MIN_ANGLE, _color_key, _star, area_floor, pinned_sides

TAU = 0.15  # a vertex closer than this fraction of its boundary neighbours' distance to their chord: a wobble
CUT = 0.5  # of the mean face's area: the most one move may change the picture
END = 0.15  # the chord point a vertex moves to lies at least this fraction from either neighbour


@njit(cache=True)
def _boundary_neighbours(F, key, fidx, s, e, v):
    """v's two neighbours along the boundary between the two colors of its faces fidx[s:e] (each has one
    face of either color among them), or (-1, -1) where v has not exactly two colors and two such
    neighbours."""
    k0, k1 = key[fidx[s]], -1
    for k in range(s, e):
        c = key[fidx[k]]
        if c != k0:
            if k1 != -1 and c != k1:
                return -1, -1
            k1 = c
    if k1 == -1:
        return -1, -1
    p, q = -1, -1
    for k in range(s, e):
        for t in range(3):
            w = F[fidx[k], t]
            if w == v or w == p or w == q:
                continue
            c0, c1 = 0, 0
            for j in range(s, e):
                g = fidx[j]
                if F[g, 0] == w or F[g, 1] == w or F[g, 2] == w:
                    if key[g] == k0:
                        c0 += 1
                    else:
                        c1 += 1
            if c0 == 1 and c1 == 1:
                if p == -1:
                    p = w
                elif q == -1:
                    q = w
                else:
                    return -1, -1
    return p, q


@njit(cache=True)
def _sweep(V, F, key, fidx, first, deg, on_x, on_y, tau, most, floor, min_angle):
    """One sweep of wobbles moved onto their chords; returns (moves, the area they changed)."""
    moved, changed = 0, 0.0
    for v in range(len(V)):
        if on_x[v] or on_y[v]:
            continue
        s, e = first[v], first[v] + deg[v]
        p, q = _boundary_neighbours(F, key, fidx, s, e, v)
        if p < 0 or q < 0:
            continue
        dx, dy = V[q, 0] - V[p, 0], V[q, 1] - V[p, 1]
        length2 = dx * dx + dy * dy
        if length2 == 0.0:
            continue
        t = ((V[v, 0] - V[p, 0]) * dx + (V[v, 1] - V[p, 1]) * dy) / length2
        t = min(max(t, END), 1.0 - END)
        cx, cy = V[p, 0] + t * dx, V[p, 1] + t * dy
        h2 = (V[v, 0] - cx) ** 2 + (V[v, 1] - cy) ** 2
        cut = 0.5 * abs(dx * (V[v, 1] - V[p, 1]) - dy * (V[v, 0] - V[p, 0]))
        if h2 == 0.0 or h2 > tau * tau * length2 or cut > most:
            continue
        _, _, ang0, under0 = _star(V, F, fidx, s, e, v, V[v, 0], V[v, 1], min_angle)
        _, amin, ang, under = _star(V, F, fidx, s, e, v, cx, cy, min_angle)
        if amin < floor or ang < min(min_angle, ang0) or under > under0:
            continue
        V[v, 0], V[v, 1] = cx, cy
        moved += 1
        changed += cut
    return moved, changed


def straighten(
    mesh, min_area: float | None = None, min_angle: float = MIN_ANGLE, tau: float = TAU, cut: float = CUT
):
    """The same mesh with its two-color boundaries' wobbles moved onto their chords (see the module
    docstring): a new Mesh; faces, colors and counts stay, `meta["straighten"]` holds the moves made and the
    area they changed (px²)."""
    V = np.array(mesh.vertices, np.float64)
    F = np.asarray(mesh.faces, np.int64)
    key = _color_key(mesh)
    floor = area_floor(mesh, min_area)
    on_x, on_y = pinned_sides(mesh)
    fidx, first, deg = geometry.vertex_faces(F, len(V))
    most = cut * mesh.width * mesh.height / max(len(F), 1)
    moved, changed = _sweep(V, F, key, fidx, first, deg, on_x, on_y, tau, most, floor, min_angle)
    out = mesh.replace(vertices=V, faces=mesh.faces, colors=mesh.colors, palette_index=mesh.palette_index)
    out.meta["straighten"] = {"moves": int(moved), "changed_px2": float(changed)}
    return out


__all__ = ["straighten"]
