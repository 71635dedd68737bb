"""Faithful fitting (beyond the paper): vertex positions optimized against the photo itself, with every face's
color solved in closed form, through ALPS' differentiable rasterizer and no-inversion line search.

Each step solves the colors for the current positions (the mean of the pixels whose centres a face covers,
which minimises the squared error for fixed positions), renders with them, and takes one Adam step on the
positions under the sRGB squared error against the photo. The colors are held fixed for the gradient: at
the least-squares colors the error's derivative with respect to the colors is zero, so this is the
gradient of the error with its colors solved (the envelope theorem). Every step goes through the line
search of `lowpoly.optimize.line_search` (no face inverts, shrinks under the area floor or sharpens under
the angle floor), border vertices slide along their sides and corners stay, so every iterate is a valid
tiling with the face count it started with. The render starts coarse and ends at the image's own resolution.

Every few steps, interior edges whose flip lowers the error (pixel-centre means on both sides, summed over
the quad) are flipped (`error_flips`), an independent set at a time; the face count stays the same.

Gradient steps only slide vertices; where the start put too few of them no step brings more. So every few
steps in the first 80 % of the run, vertices are also moved across the image (`relocate`): the vertices
whose removal costs the least error go to the points in faces and edge midpoints where a new vertex gains
the most, pair by pair while the gain beats half the cost, both measured exactly with pixel-centre means
(+0.2 to +1.5 dB on the gallery photos at ~490 faces; docs/benchmarks.md).

The final colors are solved for the render that measures the result (`lowpoly.render.raster.render`,
4×4 samples in edge pixels): ``solve="lsq"`` the least squares with that coverage, ``solve="mean"`` the
pixel-centre means (`lowpoly.color.faces.face_colors`).

Examples
--------
>>> import numpy as np
>>> from lowpoly.mesh import Mesh
>>> from lowpoly.triangulate import delaunay
>>> rng = np.random.default_rng(0)
>>> pts = np.concatenate([[[0, 0], [32, 0], [32, 32], [0, 32]], rng.uniform(2, 30, (12, 2))])
>>> m = Mesh(pts, delaunay(pts), 32, 32)
>>> img = np.zeros((32, 32, 3), np.float32); img[:, 13:] = 1.0
>>> out = fit(m, img, steps=10)
>>> out.n_faces == m.n_faces, out.is_valid()
(True, True)
"""

from __future__ import annotations

import math
import time

import numpy as np
import torch
from numba import njit

from .. import geometry
from ..color.faces import SOLVES, face_colors, means_from_sums
from ..mesh import Mesh
from ..render.raster import face_ids
from .raster import rasterize
from .regularizers import fairness_loss
from .state import State

SUPERSAMPLE = 4  # the final render's samples per edge pixel side (`lowpoly.render.raster.render`)
# where a relocated vertex may land in a face (barycentric weights): its centroid, or halfway from it to a
# corner — the best of these is kept, and the gradient steps then place it finely
FACE_SPLITS = ((1 / 3, 1 / 3, 1 / 3), (2 / 3, 1 / 6, 1 / 6), (1 / 6, 2 / 3, 1 / 6), (1 / 6, 1 / 6, 2 / 3))
# a move is taken when its insertion gains at least this share of its removal's cost: the gain is measured
# with the new vertex where it lands, before the gradient steps place it well, so it understates the move
# (on the gallery photos 0.5 gave +0.06 dB on average over 1.0, which only takes moves that pay at once)
RELOCATE_ACCEPT = 0.5


def mean_colors(mesh: Mesh, image: np.ndarray) -> np.ndarray:
    """(F, 3) mean of the `image` pixels whose centres each face covers (`face_colors`, stat 'mean')."""
    return face_colors(mesh, image, "mean")


def lsq_colors(mesh: Mesh, image: np.ndarray, supersample: int = SUPERSAMPLE) -> np.ndarray:
    """(F, 3) colors c minimising Σ_p (Σ_f a_pf c_f − I_p)² over the pixels of `image`, where a_pf is face f's
    coverage of pixel p in our render (the share of its `supersample`² sample points that f holds), clipped
    to [0, 1]. A face that holds no sample keeps its mean color."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    h, w = image.shape[:2]
    s = int(supersample)
    F = mesh.n_faces
    # sample (j, i) of pixel (y, x) is at (s·y + j, s·x + i); most pixels hold one face in all their samples
    ids = face_ids(mesh, w * s, h * s).reshape(h, s, w, s).transpose(0, 2, 1, 3).reshape(h * w, s * s)
    pure = (ids == ids[:, :1]).all(1) & (ids[:, 0] >= 0)
    rows, cols, vals = [np.flatnonzero(pure)], [ids[pure, 0]], [np.ones(int(pure.sum()))]
    mixed = np.flatnonzero(~pure)
    sub = ids[mixed]
    keep = sub >= 0
    key = np.repeat(mixed, s * s)[keep.ravel()].astype(np.int64) * F + sub[keep]
    uniq, count = np.unique(key, return_counts=True)
    rows.append(uniq // F)
    cols.append(uniq % F)
    vals.append(count / s**2)
    rows, cols, vals = (np.concatenate(a) for a in (rows, cols, vals))
    A = sp.csr_matrix((vals, (rows, cols)), shape=(h * w, F))
    mean = mean_colors(mesh, image)
    # a tiny pull towards the means keeps AᵀA invertible for faces with no samples, with no visible effect
    eps = 1e-9 * max(1.0, float(A.sum()) / F)
    lhs = (A.T @ A + eps * sp.identity(F)).tocsc()
    rhs = A.T @ image.reshape(-1, 3).astype(np.float64) + eps * mean
    return np.clip(np.asarray(spsolve(lhs, rhs)).reshape(F, 3), 0.0, 1.0)


def solve_colors(mesh: Mesh, image: np.ndarray, solve: str = "lsq") -> np.ndarray:
    """The face colors of `solve` ('lsq' | 'mean') for `mesh` over `image` (see the module docstring)."""
    if solve not in SOLVES:
        raise ValueError(f"unknown color solve {solve!r}: use one of {', '.join(SOLVES)}")
    return lsq_colors(mesh, image) if solve == "lsq" else mean_colors(mesh, image)


# -- edge flips that lower the error ------------------------------------------------------------------------
def _triangle_sums(tri: np.ndarray, prefix: np.ndarray, prefix2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per triangle (T×3×2, any orientation): pixel-centre count and squared-error-about-the-mean, from the
    per-row prefix sums of the image (H×(W+1)×3) and of its squares (H×(W+1))."""
    cnt, _, sse = _sums_kernel(np.ascontiguousarray(tri, np.float64), prefix, prefix2)
    return cnt, sse


def _step_colors(mesh: Mesh, image: np.ndarray, sums: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """`mean_colors` of `mesh` over `image` from the image's `_prefix_sums`: the same pixel-centre means, in
    time proportional to the faces' rows rather than to the image's pixels (a tenth of a step's time)."""
    cnt, total, _ = _sums_kernel(np.ascontiguousarray(mesh.vertices[mesh.faces], np.float64), *sums)
    return means_from_sums(mesh, image, total, cnt)  # an empty face: the pixel under its centroid


@njit(cache=True)
def _sums_kernel(tri, prefix, prefix2):  # pragma: no cover - compiled; tested through _triangle_sums
    h, w1 = prefix2.shape
    w = w1 - 1
    n = tri.shape[0]
    cnt = np.zeros(n)
    total = np.zeros((n, 3))
    sse = np.zeros(n)
    for t in range(n):
        ymin = min(tri[t, 0, 1], tri[t, 1, 1], tri[t, 2, 1])
        ymax = max(tri[t, 0, 1], tri[t, 1, 1], tri[t, 2, 1])
        y0 = int(min(max(np.ceil(ymin - 0.5), 0.0), h))
        y1 = int(min(max(np.floor(ymax - 0.5), -1.0), h - 1))
        c = 0.0
        s0 = s1 = s2 = q = 0.0
        for y in range(y0, y1 + 1):
            py = y + 0.5
            lo, hi = -np.inf, np.inf
            for k in range(3):  # each edge line's crossing of the row bounds the span from one side
                px, pyk = tri[t, k, 0], tri[t, k, 1]
                qx, qy = tri[t, (k + 1) % 3, 0], tri[t, (k + 1) % 3, 1]
                rx, ry = tri[t, (k + 2) % 3, 0], tri[t, (k + 2) % 3, 1]
                dy = qy - pyk
                if abs(dy) < 1e-12:
                    continue
                x = px + (py - pyk) * (qx - px) / dy
                # the third vertex is on the inside: it says which side of the crossing the span lies on
                if rx > px + (ry - pyk) * (qx - px) / dy:
                    lo = max(lo, x)
                else:
                    hi = min(hi, x)
            xa = int(min(max(np.ceil(lo - 0.5), 0.0), w))
            xb = max(int(min(max(np.floor(hi - 0.5) + 1.0, 0.0), w)), xa)
            c += xb - xa
            s0 += prefix[y, xb, 0] - prefix[y, xa, 0]
            s1 += prefix[y, xb, 1] - prefix[y, xa, 1]
            s2 += prefix[y, xb, 2] - prefix[y, xa, 2]
            q += prefix2[y, xb] - prefix2[y, xa]
        cnt[t] = c
        total[t, 0], total[t, 1], total[t, 2] = s0, s1, s2
        sse[t] = q - (s0 * s0 + s1 * s1 + s2 * s2) / max(c, 1.0)
    return cnt, total, sse


def error_flips(
    vertices: np.ndarray,
    faces: np.ndarray,
    image: np.ndarray,
    min_area: float = 1.0,
    min_angle: float = 0.0,
    rounds: int = 2,
    sums: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, int]:
    """(faces, flips made): interior edges flipped where the two new faces' squared error about their
    pixel-centre means (`image` over the mesh's domain, one pixel per unit) is lower than the old two's.

    A flip is made only in a strictly convex quad, when both new faces have at least `min_area` px² and a
    smallest angle of at least `min_angle` radians (or of the old pair's, when that is smaller), so the mesh
    stays a valid tiling and the line search's floors still hold. Each round flips an independent set (no
    two flips share a face), largest gain first. `sums` is ``_prefix_sums(image)`` when the caller has it."""
    v = np.asarray(vertices, np.float64)
    f = np.array(faces, np.int64, copy=True)
    prefix, prefix2 = _prefix_sums(np.asarray(image, np.float64)) if sums is None else sums
    made = 0
    for _ in range(rounds):
        edges, sides = geometry.edge_faces(f)
        inner = sides[:, 1] >= 0
        e, s = edges[inner], sides[inner]
        a, b = e[:, 0], e[:, 1]
        c = f[s[:, 0]].sum(1) - a - b
        d = f[s[:, 1]].sum(1) - a - b
        n0 = np.stack([c, a, d], 1)
        n1 = np.stack([d, b, c], 1)
        ar0, ar1 = geometry.signed_areas(v, n0), geometry.signed_areas(v, n1)
        # orient the new faces positively; a quad is strictly convex when both have the same sign
        n0 = np.where((ar0 < 0)[:, None], n0[:, [0, 2, 1]], n0)
        n1 = np.where((ar1 < 0)[:, None], n1[:, [0, 2, 1]], n1)
        convex = (np.sign(ar0) == np.sign(ar1)) & (
            np.minimum(np.abs(ar0), np.abs(ar1)) >= max(min_area, 1e-12)
        )
        old_sse = _triangle_sums(v[f], prefix, prefix2)[1]
        cand = np.flatnonzero(convex)
        if len(cand) == 0:
            break
        _, sse0 = _triangle_sums(v[n0[cand]], prefix, prefix2)
        _, sse1 = _triangle_sums(v[n1[cand]], prefix, prefix2)
        gain = old_sse[s[cand, 0]] + old_sse[s[cand, 1]] - sse0 - sse1
        ang = geometry.angles(v, np.concatenate([n0[cand], n1[cand]])).min(1).reshape(2, -1).min(0)
        old_ang = geometry.angles(v, f).min(1)
        floor = np.minimum(min_angle, np.minimum(old_ang[s[cand, 0]], old_ang[s[cand, 1]]))
        good = (gain > 1e-9 * max(1.0, float(old_sse.sum()))) & (ang >= floor)
        cand, gain = cand[good], gain[good]
        if len(cand) == 0:
            break
        used = np.zeros(len(f), bool)
        pick = []
        for k in cand[np.argsort(-gain, kind="stable")]:
            i, j = s[k]
            if not used[i] and not used[j]:
                used[i] = used[j] = True
                pick.append(k)
        pick = np.array(pick)
        f[s[pick, 0]] = n0[pick]
        f[s[pick, 1]] = n1[pick]
        made += len(pick)
    return f, made


def _floors_ok(v: np.ndarray, tris: np.ndarray, min_area: float, min_angle: float) -> np.ndarray:
    """Which triangles (T×3, the project's orientation) have at least `min_area` px² and no angle under
    `min_angle` radians."""
    ok = geometry.signed_areas(v, tris) >= max(min_area, 1e-9)
    return ok & (geometry.angles(v, tris).min(1) >= min_angle)


def _removals(v, f, sse, interior, stars, prefix, prefix2, min_area, min_angle):
    """For every interior vertex, the cheapest valid half-edge collapse into a neighbour: (vertex, target,
    error increase), cheapest first. The increase is exact: the squared error about the pixel-centre means of
    the faces the collapse leaves, minus that of the vertex's star (`stars`: `geometry.vertex_faces`)."""
    inc_t, first, deg = stars
    star_sse = np.bincount(f.ravel(), weights=np.repeat(sse, 3), minlength=len(v))
    a = np.concatenate([f[:, 0], f[:, 1], f[:, 2]])  # every directed edge a→u of a face, once per side
    u = np.concatenate([f[:, 1], f[:, 2], f[:, 0]])
    pair = np.unique(np.stack([np.concatenate([a, u]), np.concatenate([u, a])], 1), axis=0)
    pair = pair[interior[pair[:, 0]]]
    n = deg[pair[:, 0]]
    row = np.repeat(np.arange(len(pair)), n)
    t = inc_t[np.repeat(first[pair[:, 0]], n) + np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)]
    tri = f[t]
    stays = ~(tri == pair[row, 1:2]).any(1)  # the two faces on edge a–u vanish
    row, tri = row[stays], tri[stays]
    tri = np.where(tri == pair[row, 0:1], pair[row, 1:2], tri)
    bad = np.bincount(row, weights=~_floors_ok(v, tri, min_area, min_angle), minlength=len(pair))
    new = np.bincount(row, weights=_triangle_sums(v[tri], prefix, prefix2)[1], minlength=len(pair))
    cost = np.where(bad > 0, np.inf, new - star_sse[pair[:, 0]])
    by = np.lexsort((cost, pair[:, 0]))
    best = by[np.r_[True, pair[by[1:], 0] != pair[by[:-1], 0]]]
    best = best[np.isfinite(cost[best])]
    best = best[np.argsort(cost[best], kind="stable")]
    return pair[best, 0], pair[best, 1], cost[best]


def _insertions(v, f, sse, prefix, prefix2, min_area, min_angle):
    """Candidate vertex insertions, largest exact error decrease first: each face split at one of the
    `FACE_SPLITS` points (+2 faces) and each interior edge split at its midpoint (+2 faces). Returns (points,
    faces replaced (k×2, −1 when one), new faces (k×4×3, vertex −1 = the new point, a face split's fourth
    row −2), gains)."""
    nf = len(f)
    fs = np.tile(f, (len(FACE_SPLITS), 1))  # face split j·F + i puts point j in face i
    on = np.tile(np.arange(nf), len(FACE_SPLITS))
    inside = np.einsum("jk,fkd->jfd", np.asarray(FACE_SPLITS), v[f]).reshape(-1, 2)
    edges, sides = geometry.edge_faces(f)
    inner = sides[:, 1] >= 0
    e, s = edges[inner], sides[inner]
    k, n = len(e), len(fs)
    pts = np.concatenate([inside, v[e].mean(1)])
    p = len(v) + np.arange(len(pts))
    vv = np.concatenate([v, pts])
    # face splits: (a, b, p), (b, c, p), (c, a, p) keep the face's orientation
    cs = np.stack([np.stack([fs[:, i], fs[:, (i + 1) % 3], p[:n]], 1) for i in range(3)], 1)
    # edge splits: each side face (x, y, z) with the edge x–y becomes (x, p, z), (p, y, z)
    es = []
    for j in range(2):
        t = f[s[:, j]]
        # rotate each face so that its corner opposite the edge is last
        opp = t.sum(1) - e.sum(1)
        r = np.argmax(t == opp[:, None], axis=1)
        t = np.stack([t[np.arange(k), (r + 1) % 3], t[np.arange(k), (r + 2) % 3], opp], 1)
        es += [np.stack([t[:, 0], p[n:], t[:, 2]], 1), np.stack([p[n:], t[:, 1], t[:, 2]], 1)]
    es = np.stack(es, 1)
    cs4 = np.concatenate([cs, cs[:, :1]], 1)  # pad face splits to 4 (the pad is not counted)
    newt = np.concatenate([cs4, es])
    tris = newt.reshape(-1, 3)
    ok = _floors_ok(vv, tris, min_area, min_angle).reshape(-1, 4)
    new = _triangle_sums(vv[tris], prefix, prefix2)[1].reshape(-1, 4)
    three = np.r_[np.ones(n, bool), np.zeros(k, bool)]
    valid = np.where(three, ok[:, :3].all(1), ok.all(1))
    new_sse = np.where(three, new[:, :3].sum(1), new.sum(1))
    old = np.concatenate([np.stack([on, np.full(n, -1)], 1), s])
    old_sse = sse[old[:, 0]] + np.where(old[:, 1] >= 0, sse[np.maximum(old[:, 1], 0)], 0)
    gain = np.where(valid, old_sse - new_sse, -np.inf)
    order = np.argsort(-gain, kind="stable")
    order = order[np.isfinite(gain[order])]
    newt = np.where(newt >= len(v), -1, newt)
    newt[:n, 3] = -2  # no fourth face
    return pts[order], old[order], newt[order], gain[order]


def relocate(
    mesh: Mesh,
    image: np.ndarray,
    count: int,
    min_area: float = 1.0,
    min_angle: float = 0.0,
    accept: float = RELOCATE_ACCEPT,
    sums: tuple[np.ndarray, np.ndarray] | None = None,
) -> Mesh:
    """`mesh` with up to `count` vertices moved to where they lower the error most: the interior vertices
    whose removal (a half-edge collapse into a neighbour) raises the squared error about the faces'
    pixel-centre means least go to the points in faces (`FACE_SPLITS`) or edge midpoints where an inserted
    vertex lowers it most, pair by pair while the gain is more than `accept` times the cost. Both are
    measured exactly on `image` (`_triangle_sums`); with ``accept=1`` every move lowers the error. Every
    collapse and split leaves faces of at least `min_area` px² with no angle under `min_angle` degrees, and
    no two touch the same face, so the result is a valid mesh with exactly as many faces (or `mesh` itself
    when no move is taken). `sums` is ``_prefix_sums(image)`` when the caller has it."""
    v = np.asarray(mesh.vertices, np.float64)
    f = np.asarray(mesh.faces, np.int64)
    prefix, prefix2 = _prefix_sums(np.asarray(image, np.float64)) if sums is None else sums
    sse = _triangle_sums(v[f], prefix, prefix2)[1]
    ang = math.radians(min_angle)
    interior = np.ones(len(v), bool)
    interior[mesh.boundary_vertices] = False
    stars = geometry.vertex_faces(f, len(v))
    gone, into, cost = _removals(v, f, sse, interior, stars, prefix, prefix2, min_area, ang)
    pts, old, newt, gain = _insertions(v, f, sse, prefix, prefix2, min_area, ang)
    inc_t, first, deg = stars
    used_f = np.zeros(len(f), bool)
    used_v = np.zeros(len(v), bool)
    moves, adds = [], []
    j = 0
    for a, b, c in zip(gone, into, cost, strict=True):
        if len(moves) >= count:
            break
        star = inc_t[first[a] : first[a] + deg[a]]
        if used_v[a] or used_f[star].any():
            continue
        while j < len(gain) and used_f[old[j][old[j] >= 0]].any():
            j += 1
        if j == len(gain) or gain[j] <= accept * c:
            break
        if np.isin(old[j], star).any():
            continue  # this insertion is inside the star: try the next removal
        moves.append((a, b, star))
        adds.append(j)
        used_f[star] = True
        used_f[old[j][old[j] >= 0]] = True
        # stars stay apart, so each collapse sees the faces it was costed on
        used_v[np.unique(f[star])] = True
        j += 1
    if not moves:
        return mesh
    faces = f.copy()
    drop = np.zeros(len(f), bool)
    for a, b, star in moves:
        for t in star:
            if (faces[t] == b).any():
                drop[t] = True
            else:
                faces[t][faces[t] == a] = b
    extra = []
    for i, j in enumerate(adds):
        drop[old[j][old[j] >= 0]] = True
        t = newt[j][(newt[j] != -2).all(1)]
        extra.append(np.where(t == -1, len(v) + i, t))
    verts = np.concatenate([v, pts[adds]])
    faces = np.concatenate([faces[~drop], *extra])
    alive = np.ones(len(verts), bool)
    alive[[a for a, _, _ in moves]] = False
    out = Mesh(verts[alive], (np.cumsum(alive) - 1)[faces], mesh.width, mesh.height)
    if out.n_faces != mesh.n_faces or not out.is_valid():
        return mesh  # defensive: a move the local checks could not see
    return out.replace(colors=_step_colors(out, image, (prefix, prefix2)), meta=mesh.meta)


def _prefix_sums(img: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-row prefix sums of an image (H×(W+1)×3) and of its squared norms (H×(W+1))."""
    h, w = img.shape[:2]
    prefix = np.zeros((h, w + 1, 3))
    prefix[:, 1:] = np.cumsum(img, axis=1)
    prefix2 = np.zeros((h, w + 1))
    prefix2[:, 1:] = np.cumsum((img**2).sum(2), axis=1)
    return prefix, prefix2


# -- the optimization loop ----------------------------------------------------------------------------------
def render_schedule(steps: int, levels: tuple[float, ...] = (0.25, 0.5, 1.0)) -> np.ndarray:
    """(render scale of each step): the steps split evenly over the coarse-to-fine `levels` (share of the
    image's own resolution); the last level is the image's."""
    per = np.array_split(np.arange(steps), len(levels))
    out = np.ones(steps)
    for lv, idx in zip(levels, per, strict=True):
        out[idx] = lv
    return out


def fit(
    mesh: Mesh,
    image: np.ndarray,
    *,
    steps: int = 120,
    lr: float = 1.5,
    final_lr: float = 0.1,
    levels: tuple[float, ...] = (0.25, 0.5, 1.0),
    flip_every: int = 10,
    relocate_every: int = 15,
    relocate_share: float = 0.05,
    relocate_until: float = 0.8,
    fairness: float = 0.0,
    min_area: float = 0.5,
    min_angle: float = 0.5,
    solve: str = "lsq",
    seconds: float | None = None,
    callback=None,
) -> Mesh:
    """`mesh` with positions (and, with `flip_every`, edges) fitted to `image` and its colors solved.

    Parameters
    ----------
    mesh : Mesh
        A valid mesh over `image`'s domain (one unit per pixel).
    image : (H, W, 3) float array
        The photo, sRGB in [0, 1].
    steps : int
        Gradient steps (fewer when `seconds` runs out first).
    lr, final_lr : float
        Adam step size in pixels at the first and the last step (geometric decay between them).
    levels : tuple of float
        Coarse-to-fine render scales (share of the image's resolution), each for an equal share of the steps.
    flip_every : int
        Error-lowering edge flips (`error_flips`) every this many steps and after the last (0: none).
    relocate_every, relocate_share, relocate_until : int, float, float
        Every `relocate_every` steps (0: never) until that share of the steps, up to `relocate_share` of the
        face count in vertices are moved to where they lower the error most (`relocate`).
    fairness : float
        Weight of ALPS' fairness term (Eq. 5) beside the mean squared error (0: fidelity alone).
    min_area, min_angle : float
        Line-search floors (px², degrees): no face gets smaller or sharper than these or than it already is.
    solve : 'lsq' | 'mean'
        How the final colors are solved (see the module docstring).
    seconds : float, optional
        Stop stepping once this much time has passed since the call (the final solve still runs).
    callback : callable, optional
        ``callback(step, mesh)`` after every step with the current mesh, colored with the step's colors and
        its error (mean squared, at the step's render scale) in ``mesh.meta["loss"]``.
    """
    start = time.perf_counter()
    if solve not in SOLVES:
        raise ValueError(f"unknown color solve {solve!r}: use one of {', '.join(SOLVES)}")
    img = np.ascontiguousarray(image, np.float32)
    h, w = img.shape[:2]
    if (w, h) != (round(mesh.width), round(mesh.height)):
        raise ValueError(f"the image is {w}x{h} but the mesh's domain is {mesh.width:g}x{mesh.height:g}")
    from ..image import resize

    targets = {}
    scales = render_schedule(steps, levels)
    min_ang = math.radians(min_angle)
    sums = _prefix_sums(img.astype(np.float64))  # the photo's row sums, for every step's colors and moves
    state = State(mesh, None, torch.device("cpu"), False)
    V = torch.nn.Parameter(state.V.clone())
    opt = torch.optim.Adam([V], lr=lr)
    decay = (final_lr / lr) ** (1.0 / max(steps - 1, 1))
    for step in range(steps):
        if seconds is not None and time.perf_counter() - start > seconds:
            break
        sc = float(scales[step])
        size = (max(2, round(w * sc)), max(2, round(h * sc)))
        if size not in targets:
            small = img if size == (w, h) else resize(img, *size)
            targets[size] = torch.from_numpy(np.ascontiguousarray(small))
        target = targets[size]
        cols = _step_colors(state.mesh.replace(vertices=V.detach().numpy()), img, sums)
        for g in opt.param_groups:
            g["lr"] = lr * decay**step
        out = rasterize(
            (V * torch.tensor([size[0] / w, size[1] / h], dtype=V.dtype)).float(),
            state.faces,
            torch.from_numpy(cols).float(),
            *size,
        )
        err = ((out - target) ** 2).mean()
        loss = err + state.border_loss(V)
        if fairness > 0:
            loss = loss + fairness * fairness_loss(V, state.faces)
        state.safe_update(V, loss, (opt,), min_area, min_ang)
        if flip_every and (step + 1) % flip_every == 0:
            state = _flipped(state, V, img, min_area, min_ang, sums)
        if relocate_every and (step + 1) % relocate_every == 0 and step < relocate_until * steps:
            cur = state.mesh.replace(vertices=V.detach().numpy())
            new = relocate(cur, img, round(relocate_share * cur.n_faces), min_area, min_angle, sums=sums)
            state = State(new, None, state.dev, False)
            V = torch.nn.Parameter(state.V.clone())
            opt = torch.optim.Adam([V], lr=lr * decay**step)
        if callback is not None:
            m = state.mesh.replace(vertices=V.detach().numpy())
            callback(
                step,
                m.replace(colors=_step_colors(m, img, sums), meta={**m.meta, "loss": float(err.detach())}),
            )
    if flip_every:
        state = _flipped(state, V, img, min_area, min_ang, sums)
    out = state.mesh.replace(vertices=V.detach().numpy(), palette=None, palette_index=None)
    return out.replace(colors=solve_colors(out, img, solve)).validate(min_area=None)


def _flipped(state: State, V: torch.Tensor, image, min_area: float, min_angle: float, sums) -> State:
    """The state after `error_flips` at positions `V` (the same state when nothing flipped); `sums` are the
    image's `_prefix_sums`."""
    v = V.detach().numpy()
    faces, made = error_flips(v, state.mesh.faces, image, min_area, min_angle, sums=sums)
    if not made:
        return state
    mesh = state.mesh.replace(vertices=v, faces=faces)
    return State(mesh, None, state.dev, False)
