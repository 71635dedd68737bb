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

from .. import geometry
from ..color.faces import SOLVES, face_colors
from ..mesh import Mesh
from ..render.raster import face_ids
from .raster import rasterize
from .regularizers import fairness_loss
from .state import State

SUPERSAMPLE = 4  # the final render's samples per edge pixel side (`lowpoly.render.raster.render`)
# the colors of a step are solved on at most this many pixels (a quarter of a 512² photo): the means barely
# change with the resolution, and solving them at the full one took a third of a step
COLOR_PIXELS = 256 * 256


def _fit_size(width: int, height: int, pixels: int) -> tuple[int, int]:
    """The size of `width` × `height` scaled down to about `pixels` pixels."""
    k = math.sqrt(pixels / (width * height))
    return max(2, round(width * k)), max(2, round(height * k))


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
    h, w1 = prefix2.shape
    w = w1 - 1
    y0 = np.clip(np.ceil(tri[:, :, 1].min(1) - 0.5), 0, h).astype(np.int64)
    y1 = np.clip(np.floor(tri[:, :, 1].max(1) - 0.5), -1, h - 1).astype(np.int64)
    n = np.maximum(y1 - y0 + 1, 0)
    t = np.repeat(np.arange(len(tri)), n)
    y = np.repeat(y0, n) + (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n))
    py = y + 0.5
    lo = np.full(len(t), -np.inf)
    hi = np.full(len(t), np.inf)
    for k in range(3):  # each edge line's crossing of the row bounds the span from one side
        p, q = tri[t, k], tri[t, (k + 1) % 3]
        r = tri[t, (k + 2) % 3]
        dy = q[:, 1] - p[:, 1]
        flat = np.abs(dy) < 1e-12
        x = p[:, 0] + (py - p[:, 1]) * (q[:, 0] - p[:, 0]) / np.where(flat, 1.0, dy)
        # the third vertex is on the inside: it says which side of the crossing the span lies on
        xr = p[:, 0] + (r[:, 1] - p[:, 1]) * (q[:, 0] - p[:, 0]) / np.where(flat, 1.0, dy)
        right = r[:, 0] > xr
        lo = np.where(~flat & right, np.maximum(lo, x), lo)
        hi = np.where(~flat & ~right, np.minimum(hi, x), hi)
    xa = np.clip(np.ceil(lo - 0.5), 0, w).astype(np.int64)
    xb = np.clip(np.floor(hi - 0.5) + 1, 0, w).astype(np.int64)
    xb = np.maximum(xb, xa)
    cnt = np.bincount(t, weights=xb - xa, minlength=len(tri))
    s = np.stack([np.bincount(t, prefix[y, xb, k] - prefix[y, xa, k], len(tri)) for k in range(3)], 1)
    s2 = np.bincount(t, weights=prefix2[y, xb] - prefix2[y, xa], minlength=len(tri))
    sse = s2 - (s**2).sum(1) / np.maximum(cnt, 1)
    return cnt, sse


def error_flips(
    vertices: np.ndarray,
    faces: np.ndarray,
    image: np.ndarray,
    min_area: float = 1.0,
    min_angle: float = 0.0,
    rounds: int = 2,
) -> tuple[np.ndarray, int]:
    """(faces, flips made): interior edges flipped where the two new faces' squared error about their
    pixel-centre means (`image` over the mesh's domain, one pixel per unit) is lower than the old two's.

    A flip is made only in a strictly convex quad, when both new faces have at least `min_area` px² and a
    smallest angle of at least `min_angle` radians (or of the old pair's, when that is smaller), so the mesh
    stays a valid tiling and the line search's floors still hold. Each round flips an independent set (no
    two flips share a face), largest gain first."""
    v = np.asarray(vertices, np.float64)
    f = np.array(faces, np.int64, copy=True)
    prefix, prefix2 = _prefix_sums(np.asarray(image, np.float64))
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


def relocate(
    mesh: Mesh, image: np.ndarray, count: int, min_area: float = 1.0, min_angle: float = 0.0
) -> Mesh:
    """`mesh` with `count` vertices moved to where the error is: the `count` faces of largest squared error
    about their mean color are split at their centroids (+2 faces each), then edges are collapsed by
    color quadric error (`lowpoly.simplify.simplify`, with its no-inversion checks) back to the face count
    it had. The result is a valid mesh with exactly as many faces; `min_area` (px²) and `min_angle`
    (degrees) are the simplifier's floors."""
    from ..simplify import simplify  # noqa: PLC0415  (the simplifier is an optional stage)

    img = np.asarray(image, np.float64)
    prefix, prefix2 = _prefix_sums(img)
    v, f = mesh.vertices, mesh.faces
    _, sse = _triangle_sums(v[f], prefix, prefix2)
    big = geometry.signed_areas(v, f) >= 6 * max(min_area, 1e-9)  # each third keeps twice the floor
    order = np.argsort(-np.where(big, sse, -np.inf), kind="stable")
    pick = order[: min(int(count), int(big.sum()))]
    if len(pick) == 0:
        return mesh
    p = len(v) + np.arange(len(pick))
    a, b, c = f[pick, 0], f[pick, 1], f[pick, 2]
    keep = np.setdiff1d(np.arange(len(f)), pick)
    faces = np.concatenate([f[keep], np.stack([a, b, p], 1), np.stack([b, c, p], 1), np.stack([c, a, p], 1)])
    verts = np.concatenate([v, v[f[pick]].mean(1)])
    split = Mesh(verts, faces, mesh.width, mesh.height)
    split = split.replace(colors=mean_colors(split, image))
    out = simplify(split, mesh.n_faces, safe=True, min_area=min_area, min_angle=min_angle)
    return out.replace(colors=mean_colors(out, image), meta=mesh.meta)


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
    relocate_every: int = 0,
    relocate_share: float = 0.05,
    relocate_until: float = 0.7,
    fairness: float = 0.0,
    min_area: float = 1.0,
    min_angle: float = 2.0,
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
            targets[size] = (small, torch.from_numpy(np.ascontiguousarray(small)))
        small, target = targets[size]
        csize = size if size[0] * size[1] <= COLOR_PIXELS else _fit_size(w, h, COLOR_PIXELS)
        if csize not in targets:
            targets[csize] = (resize(img, *csize), None)
        cols = mean_colors(state.mesh.replace(vertices=V.detach().numpy()).scaled(*csize), targets[csize][0])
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
            state = _flipped(state, V, img, min_area, min_ang)
        if relocate_every and (step + 1) % relocate_every == 0 and step < relocate_until * steps:
            cur = state.mesh.replace(vertices=V.detach().numpy())
            new = relocate(cur, img, round(relocate_share * cur.n_faces), min_area, min_angle)
            state = State(new, None, state.dev, False)
            V = torch.nn.Parameter(state.V.clone())
            opt = torch.optim.Adam([V], lr=lr * decay**step)
        if callback is not None:
            m = state.mesh.replace(vertices=V.detach().numpy())
            callback(
                step, m.replace(colors=mean_colors(m, img), meta={**m.meta, "loss": float(err.detach())})
            )
    if flip_every:
        state = _flipped(state, V, img, min_area, min_ang)
    out = state.mesh.replace(vertices=V.detach().numpy(), palette=None, palette_index=None)
    return out.replace(colors=solve_colors(out, img, solve)).validate(min_area=None)


def _flipped(state: State, V: torch.Tensor, image: np.ndarray, min_area: float, min_angle: float) -> State:
    """The state after `error_flips` at positions `V` (the same state when nothing flipped)."""
    v = V.detach().numpy()
    faces, made = error_flips(v, state.mesh.faces, image, min_area, min_angle)
    if not made:
        return state
    mesh = state.mesh.replace(vertices=v, faces=faces)
    return State(mesh, None, state.dev, False)
