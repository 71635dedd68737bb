"""Fairer triangles that do not change the picture (beyond the papers).

Once the faces have their colors, some moves cannot change a single pixel:
- a vertex whose faces all have one color may move anywhere its star stays valid: the star is one flat-colored
  polygon whatever its inner vertex (a vertex on the image border slides along its side; corners stay);
- the shared edge of two faces of one color may flip to the quad's other diagonal.
`polish` makes those moves where they raise the fairness of the faces they touch, so the calm parts of a
result get rounder triangles for free. Every face keeps at least the area floor (the smaller of `min_area` and
the smallest face before), no star gets more angles under `min_angle` than it had, nor a smaller smallest
angle than min(`min_angle`, its own before). The face count, the tiling and the colors stay exactly as they
were.

Examples
--------
>>> import numpy as np
>>> from lowpoly.mesh import Mesh
>>> v = np.array([[0, 0], [10, 0], [10, 10], [0, 10], [2, 7]], float)
>>> f = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
>>> m = Mesh(v, f, 10, 10, colors=np.full((4, 3), 0.5))
>>> p = polish(m)
>>> bool(p.fairness.mean() > m.fairness.mean()), p.n_faces, p.vertices[4].round(1).tolist()
(True, 4, [5.0, 5.0])
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import geometry

SWEEPS = 8  # rounds of vertex moves and flips (each round stops early once nothing moves)
MIN_ANGLE = 10.0  # degrees: a move may not add angles under this
STEPS = (1.0, 0.5, 0.25)  # tried fractions of the way to each candidate position
TOL = 1e-9


@njit(cache=True)
def _face_stats(ax, ay, bx, by, cx, cy):
    """Signed area, fairness and smallest angle (degrees) of one triangle."""
    area = 0.5 * ((bx - ax) * (cy - ay) - (by - ay) * (cx - ax))
    ab = (bx - ax) ** 2 + (by - ay) ** 2
    bc = (cx - bx) ** 2 + (cy - by) ** 2
    ca = (ax - cx) ** 2 + (ay - cy) ** 2
    sq = ab + bc + ca
    fair = 4.0 * np.sqrt(3.0) * area / sq if sq > 0 else 0.0
    cross = abs(2.0 * area)
    a1 = np.arctan2(cross, (bx - ax) * (cx - ax) + (by - ay) * (cy - ay))
    a2 = np.arctan2(cross, (ax - bx) * (cx - bx) + (ay - by) * (cy - by))
    a3 = np.pi - a1 - a2
    return area, fair, np.degrees(min(a1, a2, a3))


@njit(cache=True)
def _star(V, F, fidx, s, e, v, qx, qy, min_angle):
    """Fairness sum, smallest area, smallest angle and angles under `min_angle` of v's star with v at q."""
    fsum, amin, angmin, under = 0.0, np.inf, np.inf, 0
    for k in range(s, e):
        f = fidx[k]
        xs = np.empty(3)
        ys = np.empty(3)
        for t in range(3):
            u = F[f, t]
            xs[t] = qx if u == v else V[u, 0]
            ys[t] = qy if u == v else V[u, 1]
        area, fair, ang = _face_stats(xs[0], ys[0], xs[1], ys[1], xs[2], ys[2])
        fsum += fair
        amin = min(amin, area)
        angmin = min(angmin, ang)
        under += ang < min_angle
    return fsum, amin, angmin, under


@njit(cache=True)
def _move_vertex(V, F, key, fidx, s, e, v, on_x, on_y, min_area, min_angle, steps):
    """Move vertex v (star: faces fidx[s:e]) to the fairest allowed candidate if its star has one color;
    returns whether it moved."""
    if e == s or (on_x[v] and on_y[v]):
        return False
    for k in range(s + 1, e):
        if key[fidx[k]] != key[fidx[s]]:
            return False
    f0, _, ang0, under0 = _star(V, F, fidx, s, e, v, V[v, 0], V[v, 1], min_angle)
    # candidates: the mean apex of the equilateral triangles on the star's outer edges, and the ring's mean
    apx, apy, rx, ry = 0.0, 0.0, 0.0, 0.0
    for k in range(s, e):
        f = fidx[k]
        p = 0 if F[f, 0] == v else (1 if F[f, 1] == v else 2)
        a, b = F[f, (p + 1) % 3], F[f, (p + 2) % 3]
        mx, my = 0.5 * (V[a, 0] + V[b, 0]), 0.5 * (V[a, 1] + V[b, 1])
        dx, dy = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1]
        # (v, a, b) has positive area: v lies left of a -> b, where (-dy, dx) points
        apx += mx - dy * np.sqrt(3.0) / 2.0
        apy += my + dx * np.sqrt(3.0) / 2.0
        rx += mx
        ry += my
    n = e - s
    best, bx, by = f0 + TOL, V[v, 0], V[v, 1]
    for c in range(2):
        cx, cy = (apx / n, apy / n) if c == 0 else (rx / n, ry / n)
        for t in steps:
            qx = V[v, 0] if on_x[v] else V[v, 0] + t * (cx - V[v, 0])
            qy = V[v, 1] if on_y[v] else V[v, 1] + t * (cy - V[v, 1])
            fs, amin, ang, under = _star(V, F, fidx, s, e, v, qx, qy, min_angle)
            if amin < min_area or ang < min(min_angle, ang0) or under > under0:
                continue
            if fs > best:
                best, bx, by = fs, qx, qy
    if bx == V[v, 0] and by == V[v, 1]:
        return False
    V[v, 0], V[v, 1] = bx, by
    return True


@njit(cache=True)
def _move_vertices(V, F, key, fidx, first, deg, on_x, on_y, min_area, min_angle, steps):
    """One Gauss-Seidel sweep of vertex moves inside one-colored stars; returns how many moved."""
    moved = 0
    for v in range(len(V)):
        moved += _move_vertex(V, F, key, fidx, first[v], first[v] + deg[v], v, on_x, on_y, min_area, min_angle,
                              steps)  # fmt: skip
    return moved


@njit(cache=True)
def _try_flip(V, F, key, i, j, a, b, min_area, min_angle):
    """Flip the edge (a, b) between faces i and j to the quad's other diagonal if both have one color and the
    flip is fairer and allowed; returns whether it flipped."""
    if key[i] != key[j]:
        return False
    c = F[i, 0] + F[i, 1] + F[i, 2] - a - b
    d = F[j, 0] + F[j, 1] + F[j, 2] - a - b
    old_a = 0.0
    old_f = 0.0
    old_ang = np.inf
    old_under = 0
    for f in (i, j):
        ar, fa, an = _face_stats(V[F[f, 0], 0], V[F[f, 0], 1], V[F[f, 1], 0], V[F[f, 1], 1],
                                 V[F[f, 2], 0], V[F[f, 2], 1])  # fmt: skip
        old_a += ar
        old_f += fa
        old_ang = min(old_ang, an)
        old_under += an < min_angle
    new = np.empty((2, 3), np.int64)
    new_a, new_f, new_ang, new_under, ok = 0.0, 0.0, np.inf, 0, True
    for t in range(2):
        x, y, z = (c, d, a) if t == 0 else (d, c, b)
        ar, fa, an = _face_stats(V[x, 0], V[x, 1], V[y, 0], V[y, 1], V[z, 0], V[z, 1])
        if ar < 0:  # orient it positively
            x, y = y, x
            ar, fa = -ar, -fa
        new[t, 0], new[t, 1], new[t, 2] = x, y, z
        ok &= ar >= min_area
        new_a += ar
        new_f += fa
        new_ang = min(new_ang, an)
        new_under += an < min_angle
    # the other diagonal tiles the same quad only when the quad is convex: then the areas agree
    ok &= abs(new_a - old_a) <= 1e-9 * max(old_a, 1.0)
    ok &= new_ang >= min(min_angle, old_ang) and new_under <= old_under
    if not (ok and new_f > old_f + TOL):
        return False
    F[i], F[j] = new[0], new[1]
    return True


@njit(cache=True)
def _flip_edges(V, F, key, edges, sides, min_area, min_angle):
    """Flip one-colored interior edges to the quad's other diagonal where that is fairer (an independent set:
    no face flips twice in a call); returns how many flipped."""
    used = np.zeros(len(F), np.bool_)
    flips = 0
    for k in range(len(edges)):
        i, j = sides[k, 0], sides[k, 1]
        if j < 0 or used[i] or used[j]:
            continue
        if _try_flip(V, F, key, i, j, edges[k, 0], edges[k, 1], min_area, min_angle):
            used[i] = used[j] = True
            flips += 1
    return flips


def _color_key(mesh) -> np.ndarray:
    """(F,) equal for faces of exactly one color (and one palette index, when the mesh has them)."""
    rows = mesh.colors
    if mesh.palette_index is not None:
        rows = np.concatenate([rows, mesh.palette_index[:, None].astype(np.float64)], axis=1)
    return np.unique(rows, axis=0, return_inverse=True)[1].ravel().astype(np.int64)


def area_floor(mesh, min_area: float | None) -> float:
    """The smallest face a finishing step may leave: `min_area`, or the mesh's smallest face where that is
    smaller already (None: the smallest face)."""
    smallest = float(mesh.areas.min())
    return smallest if min_area is None else min(float(min_area), smallest)


def pinned_sides(mesh) -> tuple[np.ndarray, np.ndarray]:
    """(V,) masks of the vertices whose x, and whose y, may not move: those on a vertical, a horizontal image
    side (both for a corner). A vertex on the mesh's outline slides only along an image side that both its
    outline edges follow (always so for a mesh that tiles the image); any other outline vertex stays put."""
    V = mesh.vertices
    on_x = (np.abs(V[:, 0]) <= TOL) | (np.abs(V[:, 0] - mesh.width) <= TOL)
    on_y = (np.abs(V[:, 1]) <= TOL) | (np.abs(V[:, 1] - mesh.height) <= TOL)
    pinned = np.zeros(len(V), bool)
    for a, b in np.asarray(mesh.boundary_edges):
        along = (on_x[a] and on_x[b] and V[a, 0] == V[b, 0]) or (on_y[a] and on_y[b] and V[a, 1] == V[b, 1])
        pinned[[a, b]] |= not along
    return on_x | pinned, on_y | pinned


def polish(mesh, min_area: float | None = None, min_angle: float = MIN_ANGLE, sweeps: int = SWEEPS):
    """The same picture with fairer triangles (see the module docstring): a new Mesh with moved vertices and
    flipped one-colored edges; faces keep their colors, and vertex and face counts stay."""
    V = np.array(mesh.vertices, np.float64)
    F = np.array(mesh.faces, np.int64)
    key = _color_key(mesh)
    floor = area_floor(mesh, min_area)
    on_x, on_y = pinned_sides(mesh)
    steps = np.array(STEPS)
    for _ in range(sweeps):
        fidx, first, deg = geometry.vertex_faces(F, len(V))
        moved = _move_vertices(V, F, key, fidx, first, deg, on_x, on_y, floor, min_angle, steps)
        edges, sides = geometry.edge_faces(F)
        flips = _flip_edges(V, F, key, edges, sides, floor, min_angle)
        if moved == 0 and flips == 0:
            break
    # flips keep each face's row, and both faces of a flip share their color: the color arrays stay valid
    return mesh.replace(vertices=V, faces=F, colors=mesh.colors, palette_index=mesh.palette_index)


__all__ = ["area_floor", "pinned_sides", "polish"]
