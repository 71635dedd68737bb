"""Method `lawonn`: Stylized Image Triangulation (Lawonn & Günther 2019), the baseline of ALPS' Table 2.

The mesh starts as a saliency-weighted Delaunay triangulation (as in the paper, and in `delaunay`) with about
60 % of the target faces. Then, for a fixed number of iterations:

1. every face takes the mean color of its pixels (the optimal constant color);
2. every vertex moves by gradient descent on the approximation error
   E = Σ_f ∫_f |I(x) − c_f|² dx. With the colors at their optimum, the derivative of E with respect to a
   vertex v is a boundary integral over the edges incident to v (Reynolds transport):
   ∂E/∂v = Σ_{e ∋ v} ∫_e (|I − c_A|² − |I − c_B|²) λ_v(x) n_e ds, where A and B are the faces on either
   side of e, n_e the unit normal pointing from A into B and λ_v the hat function of v along e. It is
   evaluated by sampling the image (bilinearly) at about one point per pixel along every edge;
3. a Laplacian (umbrella) term pulls every vertex towards the mean of its neighbours — the paper's
   regularizer against needle triangles; border vertices slide along their side, corners stay;
4. every `split_every` iterations the faces whose error ∫_f |I − c_f|² exceeds the tolerance are split at
   their centroid (highest error first), then interior edges are flipped where a flip lowers the error of
   the two faces (``flips="energy"``, the paper's criterion: connectivity follows image edges, which makes
   the slivers of ALPS' Table 2) or, with ``flips="delaunay"``, where they fail the Delaunay test (fairer).

Each centroid split adds exactly two faces and the start has the target's parity, so the face count is
matched exactly: after the last round the remaining budget goes to the highest-error faces, which amounts to
choosing the error tolerance that yields F faces (ALPS set that tolerance by hand for F = 512).

The plain algorithm can move a vertex across an edge and fold the mesh (ALPS, Fig. 6: intersections in 8 of
15 meshes). The registered method (``safe=True``) keeps every step that would make a face smaller than
`min_area` at the previous position (the vertices of such faces are held back, as in ALPS' line search),
so its result is always a valid tiling. `plain_overlaps` runs the plain algorithm and counts what it folds.

References
----------
K. Lawonn, T. Günther, "Stylized Image Triangulation", Computer Graphics Forum 38(1), 2019.

Examples
--------
>>> import numpy as np
>>> from lowpoly.methods.lawonn import lawonn_mesh
>>> img = np.zeros((48, 64, 3), np.float32); img[10:30, 20:50] = 1.0
>>> m = lawonn_mesh(img, 60, np.random.default_rng(0), iterations=20)
>>> m.n_faces, m.is_valid()
(60, True)
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import geometry
from ..errors import InputError
from ..mesh import Mesh
from ..render.raster import face_ids
from ..triangulate import orient
from .delaunay import delaunay_mesh
from .registry import Option, register_mesh


# -- per-face colors and errors -------------------------------------------------------------------------
@njit(cache=True)
def _accumulate(ids, pix, n_faces):
    n = np.zeros(n_faces)
    s1 = np.zeros((n_faces, 3))
    s2 = np.zeros(n_faces)
    for i in range(ids.shape[0]):
        f = ids[i]
        if f < 0:
            continue
        n[f] += 1.0
        for k in range(3):
            s1[f, k] += pix[i, k]
            s2[f] += pix[i, k] * pix[i, k]
    return n, s1, s2


def face_stats(vertices: np.ndarray, faces: np.ndarray, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F×3 mean colors, F errors Σ|I − c_f|² over the pixels whose centres fall in each face)."""
    h, w = image.shape[:2]
    ids = face_ids(Mesh(vertices, faces, w, h), w, h).ravel()
    n, s1, s2 = _accumulate(ids, np.ascontiguousarray(image, dtype=np.float64).reshape(-1, 3), len(faces))
    mean = s1 / np.maximum(n, 1)[:, None]
    # faces that cover no pixel centre read the pixel under their centroid
    empty = np.flatnonzero(n == 0)
    if len(empty):
        c = vertices[faces[empty]].mean(axis=1)
        x = np.clip(c[:, 0].astype(int), 0, w - 1)
        y = np.clip(c[:, 1].astype(int), 0, h - 1)
        mean[empty] = image[y, x]
    err = np.maximum(s2 - n * (mean**2).sum(axis=1), 0.0)
    return mean, err


def _bilinear(image: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Image colors at points `p` (N×2, pixel coordinates, pixel centres at +0.5), bilinear, edges clamped."""
    import cv2

    n = len(p)
    cols = 4096  # cv2.remap wants maps under 32767 rows and columns: fold the points into a padded block
    m = np.zeros((-(-n // cols) * cols, 2), np.float32)
    m[:n] = np.asarray(p, dtype=np.float32) - 0.5
    m = m.reshape(-1, cols, 2)
    out = cv2.remap(
        np.ascontiguousarray(image, dtype=np.float32),
        m[..., 0],
        m[..., 1],
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
    return out.reshape(-1, 3)[:n].astype(np.float64)


def energy_gradient(
    vertices: np.ndarray, faces: np.ndarray, image: np.ndarray, colors: np.ndarray, per_px: float = 1.0
) -> np.ndarray:
    """V×2 gradient of E = Σ_f ∫_f |I − c_f|² with respect to the vertex positions, colors held fixed.

    Boundary-integral form (see the module docstring), sampled at `per_px` points per pixel of edge length
    (at least 2 per edge). Edges on the domain border contribute nothing: they only slide along it."""
    edges, sides = geometry.edge_faces(faces)
    inner = sides[:, 1] >= 0
    edges, sides = edges[inner], sides[inner]
    v, w = vertices[edges[:, 0]], vertices[edges[:, 1]]
    d = w - v
    length = np.linalg.norm(d, axis=1)
    n = np.stack([d[:, 1], -d[:, 0]], axis=1) / np.maximum(length, 1e-12)[:, None]
    # orient n from face A (sides[:, 0]) into face B: A's centroid lies on the other side
    ca = vertices[faces[sides[:, 0]]].mean(axis=1)
    flip = ((ca - v) * n).sum(axis=1) > 0
    n[flip] *= -1
    k = np.clip(np.ceil(length * per_px), 2, 256).astype(np.int64)
    eid = np.repeat(np.arange(len(edges)), k)
    start = np.repeat(np.cumsum(k) - k, k)
    t = (np.arange(k.sum()) - start + 0.5) / k[eid]
    p = v[eid] + t[:, None] * d[eid]
    col = _bilinear(image, p)
    g = ((col - colors[sides[eid, 0]]) ** 2).sum(axis=1) - ((col - colors[sides[eid, 1]]) ** 2).sum(axis=1)
    ds = (length / k)[eid]
    wv = g * (1 - t) * ds
    ww = g * t * ds
    # per edge first (short sums), then onto the two end vertices
    E, V = len(edges), len(vertices)
    sv, sw = np.bincount(eid, wv, minlength=E), np.bincount(eid, ww, minlength=E)
    grad = np.empty((V, 2))
    for c in range(2):
        grad[:, c] = np.bincount(edges[:, 0], sv * n[:, c], minlength=V) + np.bincount(
            edges[:, 1], sw * n[:, c], minlength=V
        )
    return grad


# -- mesh operations ----------------------------------------------------------------------------------
def _neighbour_mean(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    e = geometry.unique_edges(faces)[0]
    V = len(vertices)
    s = np.stack(
        [
            np.bincount(e[:, 0], vertices[e[:, 1], c], V) + np.bincount(e[:, 1], vertices[e[:, 0], c], V)
            for c in range(2)
        ],
        axis=1,
    )
    deg = np.bincount(e.ravel(), minlength=V)
    return s / np.maximum(deg, 1)[:, None]


def split_faces(vertices: np.ndarray, faces: np.ndarray, which: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split each face in `which` at its centroid into three (orientation kept): +1 vertex, +2 faces each."""
    which = np.asarray(which, dtype=np.int64)
    if len(which) == 0:
        return vertices, faces
    c = vertices[faces[which]].mean(axis=1)
    p = len(vertices) + np.arange(len(which))
    a, b, cc = faces[which, 0], faces[which, 1], faces[which, 2]
    keep = np.ones(len(faces), bool)
    keep[which] = False
    new = np.concatenate([np.stack([a, b, p], 1), np.stack([b, cc, p], 1), np.stack([cc, a, p], 1)])
    return np.concatenate([vertices, c]), np.concatenate([faces[keep], new])


def _flip_candidates(vertices: np.ndarray, faces: np.ndarray):
    """Interior edges whose quadrilateral is strictly convex: (edge, face A, face B, opposite in A, in B,
    Delaunay excess = sum of the two opposite angles − π)."""
    edges, sides = geometry.edge_faces(faces)
    inner = np.flatnonzero(sides[:, 1] >= 0)
    e, fa, fb = edges[inner], sides[inner, 0], sides[inner, 1]
    oa = faces[fa].sum(axis=1) - e.sum(axis=1)
    ob = faces[fb].sum(axis=1) - e.sum(axis=1)

    def angle(o, p, q):
        u, w = vertices[p] - vertices[o], vertices[q] - vertices[o]
        return np.arctan2(np.abs(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]), (u * w).sum(axis=1))

    excess = angle(oa, e[:, 0], e[:, 1]) + angle(ob, e[:, 0], e[:, 1]) - np.pi
    # the flipped faces (oa, ob, e0) and (ob, oa, e1) must have opposite, non-zero orientations
    t1 = geometry.signed_areas(vertices, np.stack([oa, ob, e[:, 0]], 1))
    t2 = geometry.signed_areas(vertices, np.stack([oa, ob, e[:, 1]], 1))
    convex = (t1 * t2 < 0) & (np.minimum(np.abs(t1), np.abs(t2)) > 1e-9)
    k = np.flatnonzero(convex)
    return e[k], fa[k], fb[k], oa[k], ob[k], excess[k]


def _independent(order: np.ndarray, fa: np.ndarray, fb: np.ndarray, n_faces: int) -> np.ndarray:
    """A greedy subset of `order` in which no face belongs to two edges."""
    used = np.zeros(n_faces, bool)
    chosen = []
    for i in order:
        if not used[fa[i]] and not used[fb[i]]:
            used[fa[i]] = used[fb[i]] = True
            chosen.append(i)
    return np.array(chosen, dtype=np.int64)


def _flipped(vertices, faces, e, fa, fb, oa, ob):
    out = np.array(faces, copy=True)
    out[fa] = np.stack([oa, ob, e[:, 0]], 1)
    out[fb] = np.stack([ob, oa, e[:, 1]], 1)
    return orient(vertices, out)


def delaunay_flips(vertices: np.ndarray, faces: np.ndarray, passes: int = 8) -> np.ndarray:
    """Flip interior edges whose two opposite angles sum to more than π (Lawson's flips), only where the
    quadrilateral is strictly convex, so a valid mesh stays valid. Returns the new faces."""
    faces = np.array(faces, dtype=np.int64, copy=True)
    for _ in range(passes):
        e, fa, fb, oa, ob, excess = _flip_candidates(vertices, faces)
        cand = np.flatnonzero(excess > 1e-9)
        if len(cand) == 0:
            break
        c = _independent(cand[np.argsort(-excess[cand])], fa, fb, len(faces))
        faces = _flipped(vertices, faces, e[c], fa[c], fb[c], oa[c], ob[c])
    return faces


def energy_flips(vertices: np.ndarray, faces: np.ndarray, image: np.ndarray, passes: int = 2) -> np.ndarray:
    """Flip interior edges where the flip lowers the color error of the two faces (Lawonn & Günther's
    criterion: connectivity follows the image, not triangle shape). Convex quadrilaterals only.

    Each pass flips an independent set of candidate edges tentatively — the flipped quadrilaterals still tile
    the same area, so one rasterization scores them all — and keeps the flips that lower the error."""
    faces = np.array(faces, dtype=np.int64, copy=True)
    _, err = face_stats(vertices, faces, image)
    for _ in range(passes):
        e, fa, fb, oa, ob, _ = _flip_candidates(vertices, faces)
        if len(e) == 0:
            break
        c = _independent(np.argsort(-(err[fa] + err[fb])), fa, fb, len(faces))
        trial = _flipped(vertices, faces, e[c], fa[c], fb[c], oa[c], ob[c])
        _, terr = face_stats(vertices, trial, image)
        gain = (err[fa[c]] + err[fb[c]]) - (terr[fa[c]] + terr[fb[c]])
        keep = c[gain > 1e-6 * (err[fa[c]] + err[fb[c]] + 1e-12)]
        if len(keep) == 0:
            break
        faces = _flipped(vertices, faces, e[keep], fa[keep], fb[keep], oa[keep], ob[keep])
        _, err = face_stats(vertices, faces, image)
    return faces


def _slide_mask(vertices: np.ndarray, width: float, height: float) -> np.ndarray:
    """V×2 multipliers: 0 for a coordinate pinned to the border (both at a corner), 1 otherwise."""
    sides = geometry.border_sides(vertices, width, height, 1e-9)
    m = np.ones_like(vertices)
    m[sides[:, 0] | sides[:, 2], 0] = 0
    m[sides[:, 1] | sides[:, 3], 1] = 0
    return m


def _hold_back(
    prev: np.ndarray, new: np.ndarray, faces: np.ndarray, min_area: float, min_angle: float
) -> np.ndarray:
    """Keep at `prev` the vertices of every face the step would make smaller than `min_area`, or sharper than
    `min_angle` (radians) and sharper than before, until no face is (ends: `prev` itself passes)."""
    new = new.copy()
    sharp_before = geometry.angles(prev, faces).min(axis=1)
    while True:
        sharp = geometry.angles(new, faces).min(axis=1)
        bad = (geometry.signed_areas(new, faces) <= min_area) | ((sharp < min_angle) & (sharp < sharp_before))
        if not bad.any():
            return new
        idx = np.unique(faces[bad])
        moved = np.any(new[idx] != prev[idx], axis=1)
        if not moved.any():  # prev already bad there (cannot happen from a valid start): stop holding
            return new
        new[idx] = prev[idx]


# -- the algorithm ------------------------------------------------------------------------------------
def lawonn_mesh(
    image: np.ndarray,
    faces: int,
    rng: np.random.Generator,
    iterations: int = 80,
    step: float = 3.0,
    smooth: float = 0.02,
    tolerance: float | None = None,
    start: float = 0.6,
    split_every: int = 8,
    safe: bool = True,
    min_area: float = 0.05,
    min_angle: float = 1.0,
    flips: str = "energy",
    flip_every: int = 0,
    reach: float = 4.0,
    progress: bool = False,
    history: list | None = None,
) -> Mesh:
    """An uncolored mesh of exactly `faces` faces by Stylized Image Triangulation (see the module docstring).

    Parameters
    ----------
    image : (H, W, 3) float array
        sRGB image; the mesh covers [0, W] × [0, H].
    faces : int
        Exact face count of the result.
    iterations : int
        Gradient-descent steps.
    step : float
        Largest vertex move per step in pixels (decays linearly to a fifth of it).
    smooth : float
        Weight of the Laplacian regularizer (share of the way to the neighbours' mean per step).
    tolerance : float or None
        Faces whose error ∫|I − c_f|² (sRGB², summed over pixels) exceeds it are split first; None uses the
        mean face error of the start mesh. The face count is matched regardless.
    start : float
        The start mesh has about this share of the target faces.
    safe : bool
        Hold back steps that would fold the mesh (the registered method); False runs the plain algorithm.
    min_area : float
        Smallest face area in px² that the safe mode allows.
    min_angle : float
        Safe mode also holds back steps that make a face's smallest angle drop below this (degrees).
    flips : 'delaunay' | 'energy'
        Edge flips after each split round (and every `flip_every` steps): Lawson's Delaunay flips (fair
        triangles), or flips that lower the color error (connectivity follows image edges; slivers).
    flip_every : int
        Flips every this many steps as well (0: only after splits).
    reach : float
        The longest move of a step, in multiples of `step` (the gradient is scaled so that 95 % of the
        vertices move at most `step`).
    history : list or None
        When given, receives the energy Σ_f error_f after every step.
    """
    if flips not in ("delaunay", "energy"):
        raise InputError(f"`flips` must be delaunay or energy, got {flips!r}")
    if not (isinstance(iterations, int | np.integer) and iterations >= 1):
        raise InputError(f"`iterations` must be a whole number >= 1, got {iterations!r}")
    if not (np.isfinite(step) and step > 0):
        raise InputError(f"`step` must be a positive number of pixels, got {step!r}")
    if not (np.isfinite(smooth) and 0 <= smooth < 1):
        raise InputError(f"`smooth` must be in [0, 1), got {smooth!r}")
    if tolerance is not None and not (np.isfinite(tolerance) and tolerance >= 0):
        raise InputError(f"`tolerance` must be a non-negative number, got {tolerance!r}")
    img = np.asarray(image, dtype=np.float64)
    hgt, wid = img.shape[:2]
    f0 = faces - 2 * int(round((1 - start) * faces / 2))
    f0 = max(f0, 2 + faces % 2)
    mesh = delaunay_mesh(image, f0, rng)
    V, F = np.array(mesh.vertices), np.array(mesh.faces)
    colors, err = face_stats(V, F, img)
    tol = float(err.mean()) if tolerance is None else float(tolerance)
    rounds = max(1, int(0.7 * iterations) // split_every)

    def flip(V, F):
        return delaunay_flips(V, F) if flips == "delaunay" else energy_flips(V, F, img)

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=iterations, desc="lawonn", leave=False)
    for it in range(iterations):
        # split rounds over the first 70 % of the iterations, the remaining budget forced in the last one
        r = it // split_every
        if it % split_every == 0 and r < rounds and len(F) < faces:
            budget = (faces - len(F)) // 2
            left = rounds - r
            n = (
                budget
                if left == 1
                else min(
                    budget, int(np.ceil(budget / left)), int((err > tol).sum()) or int(np.ceil(budget / left))
                )
            )
            # faces too small to split into three faces above min_area are never chosen
            order = np.argsort(-np.where(geometry.signed_areas(V, F) > 4 * min_area, err, -1.0))
            if n > 0:
                V, F = split_faces(V, F, order[:n])
                F = flip(V, F)
                colors, err = face_stats(V, F, img)
        g = energy_gradient(V, F, img, colors)
        gn = np.linalg.norm(g, axis=1)
        scale = np.percentile(gn, 95) if len(gn) else 0.0
        lr = step * (1 - 0.8 * it / max(iterations - 1, 1))
        move = -lr * g / max(scale, 1e-12)
        # normalized gradient descent: 95 % of the vertices move at most lr, the strongest up to `reach`·lr
        move *= np.minimum(1.0, reach * lr / np.maximum(np.linalg.norm(move, axis=1), 1e-12))[:, None]
        move += smooth * (_neighbour_mean(V, F) - V)
        new = V + move * _slide_mask(V, wid, hgt)
        new[:, 0] = np.clip(new[:, 0], 0, wid)
        new[:, 1] = np.clip(new[:, 1], 0, hgt)
        if safe:
            new = _hold_back(V, new, F, min_area, np.radians(min_angle))
        V = new
        if flip_every and it % flip_every == flip_every - 1:
            F = flip(V, F)
        colors, err = face_stats(V, F, img)
        if history is not None:
            history.append(float(err.sum()))
        if bar is not None:
            bar.update()
    if bar is not None:
        bar.close()
    return Mesh(V, F, wid, hgt, meta={"tolerance": tol})


def plain_overlaps(image: np.ndarray, faces: int, rng: np.random.Generator, **options) -> dict:
    """Run the plain algorithm (no fold check, ``safe=False``) and count what it breaks.

    Returns ``{"overlapping": faces whose interior overlaps another face, "inverted": faces turned over,
    "valid": whether the result is a valid tiling, "mesh": the plain mesh}``."""
    from ..metrics import overlaps

    m = lawonn_mesh(image, faces, rng, safe=False, **options)
    inverted = int((m.areas <= 0).sum())
    return {
        "overlapping": overlaps(m.vertices, m.faces),
        "inverted": inverted,
        "valid": m.is_valid(),
        "mesh": m,
    }


@register_mesh(
    "lawonn",
    "Stylized Image Triangulation (Lawonn & Günther 2019): gradient descent on the color error, "
    "splits, flips",
    options=(
        Option("--iterations", "iterations", int, help="gradient-descent steps"),
        Option("--step", "step", float, help="vertex move per step (95th percentile), in pixels"),
        Option("--smooth", "smooth", float, help="weight of the Laplacian regularizer against needles"),
        Option(
            "--tolerance",
            "tolerance",
            float,
            help="split faces whose squared color error exceeds this first (default: mean start error)",
        ),
        Option(
            "--flips",
            "flips",
            str,
            help="edge flips: energy (lower color error, the paper's look) or delaunay (fairer triangles)",
            choices=("energy", "delaunay"),
        ),
    ),
)
def run(image, faces, rng, progress, iterations=80, step=3.0, smooth=0.02, tolerance=None, flips="energy"):
    return lawonn_mesh(
        image,
        faces,
        rng,
        iterations=iterations,
        step=step,
        smooth=smooth,
        tolerance=tolerance,
        flips=flips,
        progress=progress,
    )
