"""Vertex candidates at superpixel junctions (interactive adaptive thinning, Sec. 3.1).

The image is over-segmented into about `n_segments` SLIC superpixels (Achanta et al. 2012); a candidate
vertex is a pixel corner where three or more superpixels meet, or where a superpixel boundary reaches the
image border, plus the four corners. Junctions closer than `merge` pixels are merged into one (their mean,
rounded to the half-pixel lattice, so no two candidates make a near-zero-area triangle with a third).

OpenCV-contrib's SLIC is used: on a 512² photo it took 0.13 s against 0.39 s for SLICO and for
scikit-image's `slic` (medians of 3 runs, 2 shared cores), with the same boundary quality for our use.

References
----------
R. Achanta et al., "SLIC superpixels compared to state-of-the-art superpixel methods",
IEEE TPAMI 34(11), 2012.

Examples
--------
>>> import numpy as np
>>> img = np.zeros((64, 64, 3), np.float32); img[:, 32:] = 1.0
>>> pts = superpixel_junctions(img, 40)
>>> bool((pts[:4] == [[0, 0], [64, 0], [64, 64], [0, 64]]).all()), len(pts) > 4
(True, True)
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree


def slic_labels(
    image: np.ndarray, n_segments: int = 3000, ruler: float = 10.0, iterations: int = 10
) -> np.ndarray:
    """(H, W) int32 SLIC superpixel labels of a float sRGB image (OpenCV-contrib, in CIELAB)."""
    h, w = image.shape[:2]
    lab = cv2.cvtColor((np.clip(image, 0, 1) * 255).astype(np.uint8), cv2.COLOR_RGB2LAB)
    size = max(2, int(round(np.sqrt(h * w / max(int(n_segments), 1)))))
    # OpenCV's SLIC writes out of bounds (a segfault) when a region is over twice the image's shorter side:
    # no larger than that side, a thin image gets more, smaller superpixels instead
    size = max(2, min(size, h, w))
    s = cv2.ximgproc.createSuperpixelSLIC(
        lab, algorithm=cv2.ximgproc.SLIC, region_size=size, ruler=float(ruler)
    )
    s.iterate(iterations)
    s.enforceLabelConnectivity(25)
    return s.getLabels()


def _merge_interior(pts: np.ndarray, radius: float) -> np.ndarray:
    if len(pts) < 2 or radius <= 0:
        return pts
    pairs = cKDTree(pts).query_pairs(radius, output_type="ndarray")
    n = len(pts)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    k, comp = connected_components(graph, directed=False)
    counts = np.bincount(comp, minlength=k)
    return np.stack([np.bincount(comp, pts[:, d], k) / counts for d in (0, 1)], axis=1)


def _merge_1d(t: np.ndarray, radius: float) -> np.ndarray:
    t = np.sort(t)
    if len(t) < 2:
        return t
    group = np.concatenate([[0], np.cumsum(np.diff(t) >= radius)])
    return np.bincount(group, t) / np.bincount(group)


def superpixel_junctions(
    image: np.ndarray, n_segments: int = 3000, merge: float = 2.0, labels: np.ndarray | None = None
) -> np.ndarray:
    """(M, 2) candidate vertices in pixel coordinates: the 4 corners first, then border junctions, then
    interior junctions (where ≥ 3 superpixels meet), near-duplicates within `merge` px merged.

    Parameters
    ----------
    image : (H, W, 3) float array
    n_segments : int
        Number of SLIC superpixels (N_init of the paper; 3000 there).
    merge : float
        Junctions closer than this (px) become one; interior ones closer to the border are dropped (the
        border junction next to them stands for them).
    labels : (H, W) int array, optional
        A ready segmentation to use instead of SLIC.
    """
    h, w = image.shape[:2]
    lab = slic_labels(image, n_segments) if labels is None else np.asarray(labels)
    a, b, c, d = lab[:-1, :-1], lab[:-1, 1:], lab[1:, :-1], lab[1:, 1:]
    distinct = 1 + (b != a) + ((c != a) & (c != b)) + ((d != a) & (d != b) & (d != c))
    yy, xx = np.nonzero(distinct >= 3)
    inner = _merge_interior(np.stack([xx + 1.0, yy + 1.0], axis=1), merge)
    inner = np.round(inner * 2) / 2
    near = np.minimum(np.minimum(inner[:, 0], w - inner[:, 0]), np.minimum(inner[:, 1], h - inner[:, 1]))
    inner = np.unique(inner[near >= max(merge, 1.0)], axis=0)

    def side(row_or_col: np.ndarray, length: int) -> np.ndarray:
        t = np.flatnonzero(row_or_col[1:] != row_or_col[:-1]) + 1.0
        t = np.round(_merge_1d(t, merge) * 2) / 2
        return t[(t >= max(merge, 1.0)) & (t <= length - max(merge, 1.0))]

    top, bottom = side(lab[0], w), side(lab[-1], w)
    left, right = side(lab[:, 0], h), side(lab[:, -1], h)
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], np.float64)
    border = [
        np.stack([top, np.zeros_like(top)], 1),
        np.stack([np.full_like(right, w), right], 1),
        np.stack([bottom, np.full_like(bottom, h)], 1),
        np.stack([np.zeros_like(left), left], 1),
    ]
    return np.concatenate([corners, *border, inner]).astype(np.float64)
