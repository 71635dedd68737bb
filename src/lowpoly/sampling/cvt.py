"""Weighted centroidal Voronoi relaxation on the pixel grid (Lloyd 1982; Gai & Wang 2015, Sec. 4.4).

Each iteration finds every pixel's nearest point with one labelled distance transform
(``cv2.distanceTransformWithLabels``), sums the pixel weights w, w·x and w·y per cell with three weighted
`numpy.bincount` calls, and moves each free point to its cell's weighted centroid c = Σ wᵢxᵢ / Σ wᵢ (the
paper's update v⁽ᵏ⁺¹⁾ ← Σ wᵢxᵢ / Σ wᵢ). No loop runs over points. Points marked fixed stay; border points
move along their side only (the paper's rule against shrinking), using the centroid's coordinate along it.

Examples
--------
>>> import numpy as np
>>> pts = np.array([[0, 0], [10, 0], [10, 10], [0, 10], [2.0, 2.0], [3.0, 2.5]])
>>> kind = np.array([FIXED] * 4 + [FREE] * 2)
>>> out = lloyd(pts, kind, np.ones((10, 10), np.float32), iterations=10)
>>> bool(np.all(out[:4] == pts[:4])), bool(np.linalg.norm(out[4] - out[5]) > 3)
(True, True)
"""

from __future__ import annotations

import cv2
import numpy as np

FIXED, FREE, LEFT, TOP, RIGHT, BOTTOM = -2, -1, 0, 1, 2, 3


def voronoi_labels(points: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """(H, W) label map of each pixel's nearest point, and the point index owning every label (−1: none).

    Points are placed at the pixel containing them; when several share a pixel only one of them owns its
    cell (the others keep their place in `lloyd`)."""
    px = np.clip(np.floor(points[:, 0]).astype(np.int64), 0, width - 1)
    py = np.clip(np.floor(points[:, 1]).astype(np.int64), 0, height - 1)
    src = np.full((height, width), 255, np.uint8)
    src[py, px] = 0
    _, labels = cv2.distanceTransformWithLabels(
        src, cv2.DIST_L2, cv2.DIST_MASK_PRECISE, labelType=cv2.DIST_LABEL_PIXEL
    )
    labels = labels.astype(np.intp)  # bincount would convert it on every call otherwise
    owner = np.full(int(labels.max()) + 1, -1, np.int64)
    owner[labels[py, px]] = np.arange(len(points))
    return labels, owner


def lloyd(
    points: np.ndarray,
    kind: np.ndarray,
    weight: np.ndarray,
    iterations: int = 10,
    margin: float = 1.0,
    progress: bool = False,
) -> np.ndarray:
    """Move free points to the weighted centroids of their Voronoi cells, `iterations` times.

    Parameters
    ----------
    points : (N, 2) array
        Point positions in pixels (x, y) over the rectangle [0, W] × [0, H] of `weight`.
    kind : (N,) int array
        FIXED (never moves), FREE (moves anywhere inside, kept `margin` px from the border), or the side a
        border point slides along: LEFT (x = 0), TOP (y = 0), RIGHT (x = W), BOTTOM (y = H).
    weight : (H, W) array
        Pixel weights w ≥ 0 (the paper: w = F(x)/255, the feature flow field).
    iterations : int
        Lloyd iterations (the paper: 10).

    Returns
    -------
    (N, 2) array of the new positions."""
    h, w = weight.shape
    p = np.array(points, dtype=np.float64, copy=True)
    kind = np.asarray(kind)
    wt = np.asarray(weight, dtype=np.float64).ravel()
    ys, xs = np.divmod(np.arange(h * w), w)
    wx, wy = wt * (xs + 0.5), wt * (ys + 0.5)
    free, horiz, vert = kind == FREE, (kind == TOP) | (kind == BOTTOM), (kind == LEFT) | (kind == RIGHT)
    steps = range(int(iterations))
    if progress:
        from tqdm import tqdm

        steps = tqdm(steps, desc="CVT", leave=False)
    for _ in steps:
        labels, owner = voronoi_labels(p, w, h)
        lab = labels.ravel()
        n = len(owner)
        s = np.bincount(lab, weights=wt, minlength=n)
        cx = np.bincount(lab, weights=wx, minlength=n)
        cy = np.bincount(lab, weights=wy, minlength=n)
        ok = (owner >= 0) & (s > 0)
        idx, lb = owner[ok], np.flatnonzero(ok)
        c = np.full((len(p), 2), np.nan)
        c[idx, 0], c[idx, 1] = cx[lb] / s[lb], cy[lb] / s[lb]
        has = ~np.isnan(c[:, 0])
        m = free & has
        p[m] = c[m]
        m = horiz & has
        p[m, 0] = c[m, 0]
        m = vert & has
        p[m, 1] = c[m, 1]
        p[free, 0] = np.clip(p[free, 0], margin, w - margin)
        p[free, 1] = np.clip(p[free, 1], margin, h - margin)
        p[horiz, 0] = np.clip(p[horiz, 0], margin, w - margin)
        p[vert, 1] = np.clip(p[vert, 1], margin, h - margin)
    return p


def relax(
    points: np.ndarray,
    kind: np.ndarray,
    weight: np.ndarray,
    iterations: int = 10,
    cell: float = 10.0,
    progress: bool = False,
) -> np.ndarray:
    """`lloyd` on a coarser copy of the weight grid when the cells are large.

    With N points on an H×W image a cell spans about √(HW/N) pixels; the grid is area-averaged so that a cell
    still spans at least `cell` grid pixels, which bounds the cost by the number of points, not pixels.
    Fixed points come back exactly and border points exactly on their side."""
    h, w = weight.shape
    spacing = np.sqrt(h * w / max(len(points), 1))
    s = min(1.0, cell / spacing)
    if s >= 0.75:
        return lloyd(points, kind, weight, iterations, progress=progress)
    ws, hs = max(2, int(round(w * s))), max(2, int(round(h * s)))
    small = cv2.resize(np.asarray(weight, np.float32), (ws, hs), interpolation=cv2.INTER_AREA)
    k = np.array([ws / w, hs / h])
    out = (
        lloyd(np.asarray(points, float) * k, kind, small, iterations, margin=1.0 * k.min(), progress=progress)
        / k
    )
    kind = np.asarray(kind)
    out[kind == FIXED] = np.asarray(points)[kind == FIXED]
    out[kind == LEFT, 0], out[kind == RIGHT, 0] = 0.0, w
    out[kind == TOP, 1], out[kind == BOTTOM, 1] = 0.0, h
    return out
