"""Initial vertices for ALPS (Sec. 3.1): a saliency density with a contrast control, weighted Voronoi
stippling (Secord 2002), evenly spaced border points, and blue-noise points in a disk.

Stippling is Lloyd's algorithm on a pixel grid: every pixel goes to its nearest site, and each site moves to
the density-weighted centroid of its pixels. Border points take part as fixed sites, so interior points keep
their distance from the border. The result is much more even than inverse-CDF sampling, which gives a fairer
initial Delaunay triangulation.

References
----------
A. Secord, "Weighted Voronoi Stippling", NPAR 2002.
X. Hou, J. Harel, C. Koch, "Image Signature: Highlighting Sparse Salient Regions", TPAMI 2012.

Examples
--------
>>> import numpy as np
>>> d = np.ones((64, 64))
>>> rng = np.random.default_rng(0)
>>> pts = stipple(d, 40, rng, iterations=5)
>>> pts.shape, bool((pts > 0).all() and (pts < 64).all())
((40, 2), True)
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.spatial import cKDTree

from .points import sample_points
from .saliency import edge_map, image_signature


def saliency_density(
    image: np.ndarray, gamma: float = 1.0, floor: float = 0.2, edge_weight: float = 0.3
) -> np.ndarray:
    """Sampling density: image-signature saliency mixed with edge strength, raised to `gamma` (the paper's
    density contrast, Fig. 7: > 1 concentrates detail, < 1 evens it out), plus a uniform `floor` share.
    Normalised to mean 1."""
    d = (1.0 - edge_weight) * image_signature(image) + edge_weight * cv2.GaussianBlur(
        edge_map(image), (0, 0), 2.0
    )
    d = np.clip(d / max(float(d.max()), 1e-9), 0, 1) ** float(gamma)
    d = d / max(float(d.mean()), 1e-9)
    return (1.0 - floor) * d + floor


def stipple(
    density: np.ndarray,
    n: int,
    rng: np.random.Generator,
    fixed: np.ndarray | None = None,
    iterations: int = 20,
    grid: int = 192,
    mask: np.ndarray | None = None,
) -> np.ndarray:
    """`n` points distributed like `density` by weighted Voronoi stippling (Secord 2002).

    Parameters
    ----------
    density : (H, W) array
        Non-negative density over the image (pixel coordinates).
    n : int
        Number of free points.
    rng : Generator
        Seeds the initial inverse-CDF sample.
    fixed : (K, 2) array, optional
        Points that take part as Voronoi sites but never move (e.g. border points).
    iterations : int
        Lloyd iterations.
    grid : int
        The Lloyd step runs on a grid with this many cells on the longer side (speed).
    mask : (H, W) bool array, optional
        Where points may go (e.g. a disk); density is zero elsewhere.
    """
    h, w = density.shape
    dens = np.asarray(density, np.float64)
    if mask is not None:
        dens = np.where(mask, dens, 0.0)
    if n <= 0:
        return np.empty((0, 2))
    pts = sample_points(dens, n, rng)
    s = min(1.0, grid / max(h, w))
    gw, gh = max(2, int(round(w * s))), max(2, int(round(h * s)))
    small = (
        cv2.resize(dens.astype(np.float32), (gw, gh), interpolation=cv2.INTER_AREA).astype(np.float64).ravel()
    )
    sx, sy = w / gw, h / gh
    yy, xx = np.mgrid[0:gh, 0:gw]
    cells = np.stack([(xx.ravel() + 0.5) * sx, (yy.ravel() + 0.5) * sy], axis=1)
    keep = small > 0
    cells, wts = cells[keep], small[keep]
    fixed = np.empty((0, 2)) if fixed is None else np.asarray(fixed, np.float64)
    for _ in range(iterations):
        sites = np.concatenate([pts, fixed])
        _, owner = cKDTree(sites).query(cells, workers=1)
        mine = owner < n
        o = owner[mine]
        mass = np.bincount(o, weights=wts[mine], minlength=n)
        cx = np.bincount(o, weights=wts[mine] * cells[mine, 0], minlength=n)
        cy = np.bincount(o, weights=wts[mine] * cells[mine, 1], minlength=n)
        moved = mass > 0
        pts[moved] = np.stack([cx[moved], cy[moved]], axis=1) / mass[moved, None]
    # keep points strictly inside and distinct (Lloyd centroids of grid cells can coincide in empty areas)
    pts[:, 0] = np.clip(pts[:, 0], 0.25, w - 0.25)
    pts[:, 1] = np.clip(pts[:, 1], 0.25, h - 0.25)
    pts += rng.uniform(-1e-3, 1e-3, size=pts.shape)
    return pts


def disk_points(cx: float, cy: float, r: float, n: int) -> np.ndarray:
    """`n` evenly spaced points on the circle of radius `r` around (cx, cy), starting at the top."""
    t = -np.pi / 2 + 2 * np.pi * np.arange(n) / n
    return np.stack([cx + r * np.cos(t), cy + r * np.sin(t)], axis=1)
