"""Fairer triangles at the same face count: a vertex taken from where it is least needed and put where it is
most (beyond the papers).

The polish (`polish.py`) moves only vertices inside one color. The faces it cannot reach lie along color
boundaries: mostly needles on a short boundary edge, whose apex would have to be in two places at once.
`rebalance` removes and adds vertices, in pairs, so the face count stays:
- **a collapse** takes a vertex into a neighbour — a vertex inside one color into any neighbour (no pixel
  changes), or a vertex on a boundary between two colors into its neighbour along that boundary where the
  boundary is nearly straight (the picture changes by the triangle the boundary cuts off, at most `budget`
  of the mean face's area); either frees two faces;
- **a split** puts a new vertex at the midpoint of an interior edge (no pixel changes: each half keeps its
  face's color), which takes two faces.
A pair is tried where it promises most (the fairness gained by the collapse and the split alone), polished
around both, and kept only where the mean fairness rises, no face falls under the area floor, and the mesh gets
no more angles under `min_angle` nor a smaller smallest angle than min(`min_angle`, before). It stops once the
mean fairness reaches `target`, or when no pair helps.

Examples
--------
>>> import numpy as np
>>> from lowpoly.mesh import Mesh
>>> from lowpoly.triangulate import delaunay
>>> rng = np.random.default_rng(1)
>>> pts = np.vstack([[[0, 0], [60, 0], [60, 60], [0, 60]], rng.uniform(0, 60, (40, 2))])
>>> f = delaunay(pts)
>>> m = Mesh(pts, f, 60, 60, colors=np.full((len(f), 3), 0.5))  # one color: no pixel can change
>>> r = rebalance(m, target=1.0)
>>> r.n_faces == m.n_faces, bool(r.fairness.mean() > m.fairness.mean()), r.meta["rebalance"]["cut_px2"]
(True, True, 0.0)
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import geometry
from .config import OptimizeConfig
from .polish import (
    MIN_ANGLE,
    STEPS,
    TOL,
    _color_key,
    _face_stats,
    _move_vertex,
    _try_flip,
    area_floor,
    pinned_sides,
)
from .straighten import _boundary_neighbours

BUDGET = 1 / 16  # of the mean face's area (32 px² at 512 faces on 512²): the most one collapse may change
TARGET = OptimizeConfig.refine_fairness  # mean fairness at which it stops: the refinement's target
CANDIDATES = (8, 32)  # collapses and splits kept per round, then more; pairs tried in order of promise
ROUNDS = 400  # the most pairs it makes
POLISH_SWEEPS = 3  # local polish rounds after each pair


@njit(cache=True)
def _fair(V, a, b, c):
    return _face_stats(V[a, 0], V[a, 1], V[b, 0], V[b, 1], V[c, 0], V[c, 1])


@njit(cache=True)
def _faces_of(F, w, buf):
    """Faces of vertex w, by a scan (the incidence changes with every pair), into buf; returns their count."""
    n = 0
    for f in range(len(F)):
        if F[f, 0] == w or F[f, 1] == w or F[f, 2] == w:
            buf[n] = f
            n += 1
    return n


@njit(cache=True)
def _score(V, F, min_angle):
    """Fairness sum, angles under min_angle, smallest angle and smallest area of the whole mesh."""
    fsum, under, amin, areamin = 0.0, 0, np.inf, np.inf
    for f in range(len(F)):
        ar, fa, an = _fair(V, F[f, 0], F[f, 1], F[f, 2])
        fsum += fa
        under += an < min_angle
        amin = min(amin, an)
        areamin = min(areamin, ar)
    return fsum, under, amin, areamin


@njit(cache=True)
def _collapse_gain(V, F, v, u, buf, floor):
    """Fairness gained by collapsing v into u (the two freed faces count as lost), or -inf where not allowed:
    the two faces of edge (v, u) must be v's only faces with u, their far corners u's and v's only common
    neighbours (else the collapse folds the mesh), and every other face of v stays positive over the floor.
    A v on a two-color boundary goes only along it (u must be one of its two boundary neighbours, see
    `_collapses`); the triangle it cuts off is within the budget."""
    n = _faces_of(F, v, buf)
    dead, before, after = 0, 0.0, 0.0
    for k in range(n):
        f = buf[k]
        ar, fa, _ = _fair(V, F[f, 0], F[f, 1], F[f, 2])
        before += fa
        if F[f, 0] == u or F[f, 1] == u or F[f, 2] == u:
            dead += 1
            continue
        xs = np.empty(3, np.int64)
        for t in range(3):
            xs[t] = u if F[f, t] == v else F[f, t]
        ar, fa, _ = _fair(V, xs[0], xs[1], xs[2])
        if ar < floor:
            return -np.inf
        after += fa
    if dead != 2:
        return -np.inf
    # link condition: count the vertices adjacent to both v and u
    common = 0
    m = _faces_of(F, u, buf[n:])
    for k in range(n):
        for t in range(3):
            w = F[buf[k], t]
            if w == v or w == u:
                continue
            seen = False
            for j in range(k):  # count w once
                seen |= F[buf[j], 0] == w or F[buf[j], 1] == w or F[buf[j], 2] == w
            if seen:
                continue
            for j in range(n, n + m):
                if F[buf[j], 0] == w or F[buf[j], 1] == w or F[buf[j], 2] == w:
                    common += 1
                    break
    if common != 2:
        return -np.inf
    return after - before


@njit(cache=True)
def _split_gain(V, F, i, j, a, b, floor):
    """Fairness gained by splitting edge (a, b), between faces i and j, at its midpoint, or -inf where a half
    would fall under the floor."""
    mx, my = 0.5 * (V[a, 0] + V[b, 0]), 0.5 * (V[a, 1] + V[b, 1])
    gain = 0.0
    for f in (i, j):
        c = F[f, 0] + F[f, 1] + F[f, 2] - a - b
        ar, fa, _ = _fair(V, F[f, 0], F[f, 1], F[f, 2])
        gain -= fa
        for p in (a, b):
            ar2, fa2, _ = _face_stats(mx, my, V[p, 0], V[p, 1], V[c, 0], V[c, 1])
            if abs(ar2) < floor:
                return -np.inf
            gain += abs(fa2)
    return gain


@njit(cache=True)
def _apply(V, F, key, origin, v, u, i, j, a, b, buf):
    """Collapse v into u, then split (a, b) with v's index as the new vertex and the two freed faces' rows."""
    n = _faces_of(F, v, buf)
    dead = np.empty(2, np.int64)
    d = 0
    for k in range(n):
        f = buf[k]
        if F[f, 0] == u or F[f, 1] == u or F[f, 2] == u:
            dead[d] = f
            d += 1
        else:
            for t in range(3):
                if F[f, t] == v:
                    F[f, t] = u
    V[v, 0], V[v, 1] = 0.5 * (V[a, 0] + V[b, 0]), 0.5 * (V[a, 1] + V[b, 1])
    for f, g in ((i, dead[0]), (j, dead[1])):
        # f = (a, b, c) in its own cyclic order becomes (a, v, c) in f's row and (v, b, c) in g's
        for t in range(3):
            if F[f, t] == a:
                p = t
        if F[f, (p + 1) % 3] == b:
            c = F[f, (p + 2) % 3]
            F[f, 0], F[f, 1], F[f, 2] = a, v, c
            F[g, 0], F[g, 1], F[g, 2] = v, b, c
        else:
            c = F[f, (p + 1) % 3]
            F[f, 0], F[f, 1], F[f, 2] = a, c, v
            F[g, 0], F[g, 1], F[g, 2] = v, c, b
        key[g] = key[f]
        origin[g] = origin[f]


@njit(cache=True)
def _polish_around(V, F, key, verts, on_x, on_y, floor, min_angle, steps, buf, sweeps):
    """The polish's vertex moves and flips, only for the given vertices, their neighbours and their faces."""
    ring = np.zeros(len(V), np.bool_)
    for w in verts:
        n = _faces_of(F, w, buf)
        for k in range(n):
            for t in range(3):
                ring[F[buf[k], t]] = True
    active = np.nonzero(ring)[0]
    for _ in range(sweeps):
        changed = False
        for w in active:
            n = _faces_of(F, w, buf)
            changed |= _move_vertex(V, F, key, buf, 0, n, w, on_x, on_y, floor, min_angle, steps)
        for w in active:  # flips: each edge (w, x) of w's faces, with the face on its other side
            n = _faces_of(F, w, buf)
            for k in range(n):
                f = buf[k]
                for t in range(3):
                    if F[f, t] != w:
                        continue
                    x = F[f, (t + 1) % 3]
                    for j in range(n):  # the face on the edge's other side, also one of w's
                        g = buf[j]
                        if g != f and (F[g, 0] == x or F[g, 1] == x or F[g, 2] == x):
                            if _try_flip(V, F, key, f, g, w, x, floor, min_angle):
                                changed = True
                            break
                    break
        if not changed:
            break


@njit(cache=True)
def _collapses(V, F, key, on_x, on_y, floor, budget, buf):
    """Every allowed collapse (v, u) with its gain and the area it cuts off (the picture's change): v inside
    one color into any neighbour (0), or v on a two-color boundary into one of its two neighbours along it,
    cutting off at most `budget` px²."""
    size = 6 * len(F) + 8  # at most one candidate per half-edge
    out_v, out_u = np.empty(size, np.int64), np.empty(size, np.int64)
    out_g, out_c = np.empty(size), np.empty(size)
    count = 0
    nbr = np.empty(64, np.int64)
    for v in range(len(V)):
        if on_x[v] or on_y[v]:
            continue
        n = _faces_of(F, v, buf)
        if n > 32:
            continue
        one = True
        for k in range(n):
            one &= key[buf[k]] == key[buf[0]]
        cut = 0.0
        if one:  # inside one color: into any neighbour
            m = 0
            for k in range(n):
                for t in range(3):
                    w = F[buf[k], t]
                    dup = w == v
                    for j in range(m):
                        dup |= nbr[j] == w
                    if not dup:
                        nbr[m] = w
                        m += 1
        else:  # on a two-color boundary: only along it, cutting off at most the budget
            p, q = _boundary_neighbours(F, key, buf, 0, n, v)
            if p < 0 or q < 0:
                continue
            cut = 0.5 * abs(
                (V[p, 0] - V[v, 0]) * (V[q, 1] - V[v, 1]) - (V[p, 1] - V[v, 1]) * (V[q, 0] - V[v, 0])
            )
            if cut > budget:
                continue
            nbr[0], nbr[1], m = p, q, 2
        for j in range(m):
            g = _collapse_gain(V, F, v, nbr[j], buf, floor)
            if g > -np.inf and count < size:
                out_v[count], out_u[count], out_g[count], out_c[count] = v, nbr[j], g, cut
                count += 1
    return out_v[:count], out_u[:count], out_g[:count], out_c[:count]


@njit(cache=True)
def _splits(V, F, edges, sides, floor):
    """The gain of splitting each edge at its midpoint (-inf for an edge on the outline or under the floor)."""
    g = np.full(len(edges), -np.inf)
    for k in range(len(edges)):
        if sides[k, 1] >= 0:
            g[k] = _split_gain(V, F, sides[k, 0], sides[k, 1], edges[k, 0], edges[k, 1], floor)
    return g


def _better(new, cur, floor, min_angle) -> bool:
    """A pair is kept where the fairness sum rises and none of the guarantees gets worse."""
    return (
        new[0] > cur[0] + TOL
        and new[1] <= cur[1]
        and new[2] >= min(min_angle, cur[2]) - TOL
        and new[3] >= floor
    )


def _first_better(V, F, key, origin, cur, cands, edges, sides, sg, k, args):
    """The first of the pairs of the k best collapses and k best splits, most promising first, that makes the
    mesh better (`_better`) once polished around: the new (V, F, key, origin, score, cut), or None."""
    on_x, on_y, floor, min_angle, steps, buf = args
    cv, cu, cg, cc = cands
    top_c = np.argsort(-cg, kind="stable")[:k]
    top_s = np.argsort(-sg, kind="stable")[:k]
    top_s = top_s[np.isfinite(sg[top_s])]
    pairs = sorted(((cg[c] + sg[s], c, s) for c in top_c for s in top_s), key=lambda t: -t[0])
    for _, c, s in pairs:
        v, u = cv[c], cu[c]
        (a, b), (i, j) = edges[s], sides[s]
        if v in (a, b) or v in F[i] or v in F[j]:
            continue  # the split edge's faces must not be v's
        W, G, K, O = V.copy(), F.copy(), key.copy(), origin.copy()
        _apply(W, G, K, O, v, u, i, j, a, b, buf)
        _polish_around(W, G, K, np.array([u, v]), on_x, on_y, floor, min_angle, steps, buf, POLISH_SWEEPS)
        new = _score(W, G, min_angle)
        if _better(new, cur, floor, min_angle):
            return W, G, K, O, new, cc[c]
    return None


def rebalance(
    mesh,
    min_area: float | None = None,
    min_angle: float = MIN_ANGLE,
    budget: float = BUDGET,
    target: float = TARGET,
    rounds: int = ROUNDS,
):
    """The same face count with fairer triangles (see the module docstring): a new Mesh whose faces keep
    their colors; the picture changes by at most `budget` × the mean face's area per collapse along a boundary
    (0: not at all)."""
    V = np.array(mesh.vertices, np.float64)
    F = np.array(mesh.faces, np.int64)
    key = _color_key(mesh)
    origin = np.arange(len(F))
    floor = area_floor(mesh, min_area)
    on_x, on_y = pinned_sides(mesh)
    steps = np.array(STEPS)
    buf = np.empty(4 * len(F) + 8, np.int64)
    cur = _score(V, F, min_angle)
    args = (on_x, on_y, floor, min_angle, steps, buf)
    most_cut = budget * mesh.width * mesh.height / len(F)
    cuts = []  # the area each pair's collapse cut off: the picture changes by their sum at most
    for most in (0.0, most_cut):  # pairs that change no pixel first; boundary collapses only where those end
        while len(cuts) < rounds and cur[0] < target * len(F):
            found = _round(V, F, key, origin, cur, most, args)
            if found is None:
                break
            V, F, key, origin, cur, cut = found
            cuts.append(float(cut))
    out = mesh.replace(
        vertices=V,
        faces=F,
        colors=mesh.colors[origin],
        palette_index=None if mesh.palette_index is None else mesh.palette_index[origin],
    )
    out.meta["rebalance"] = {
        "pairs": len(cuts),
        "cut_px2": float(sum(cuts)),
        "largest_cut_px2": max(cuts, default=0.0),
    }
    return out


def _round(V, F, key, origin, cur, cut, args):
    """One pair: the candidates of the current mesh (collapses cutting off at most `cut` px²), the first
    pair that makes it better; the new (V, F, key, origin, score, cut), or None."""
    on_x, on_y, floor = args[:3]
    cands = _collapses(V, F, key, on_x, on_y, floor, cut, args[5])
    edges, sides = geometry.edge_faces(F)
    sg = _splits(V, F, edges, sides, floor)
    for k in CANDIDATES:  # the few most promising pairs first, then more before giving up
        found = _first_better(V, F, key, origin, cur, cands, edges, sides, sg, k, args)
        if found is not None:
            return found
    return None


__all__ = ["rebalance"]
