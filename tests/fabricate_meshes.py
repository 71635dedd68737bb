"""Small meshes for the fabrication tests (imported by tests/test_fabricate*.py)."""

from __future__ import annotations

import numpy as np

from lowpoly.color.palette import Palette
from lowpoly.mesh import Mesh
from lowpoly.triangulate.delaunay import delaunay

PALETTE = Palette([[0.95, 0.93, 0.9], [0.1, 0.1, 0.12], [0.2, 0.5, 0.3]], "test3")


def random_mesh(
    seed: int,
    n_points: int = 30,
    n_colors: int = 3,
    width: float = 64.0,
    height: float = 48.0,
    smooth: bool = True,
) -> Mesh:
    """A valid Delaunay mesh of random points with palette colors (spatially coherent when `smooth`)."""
    rng = np.random.default_rng(seed)
    corners = np.array([[0, 0], [width, 0], [width, height], [0, height]], float)
    border = np.concatenate(
        [
            np.stack([rng.uniform(0.1, 0.9, 3) * width, np.zeros(3)], axis=1),
            np.stack([rng.uniform(0.1, 0.9, 3) * width, np.full(3, height)], axis=1),
            np.stack([np.zeros(2), rng.uniform(0.1, 0.9, 2) * height], axis=1),
            np.stack([np.full(2, width), rng.uniform(0.1, 0.9, 2) * height], axis=1),
        ]
    )
    inner = rng.uniform([2, 2], [width - 2, height - 2], (n_points, 2))
    pts = np.concatenate([corners, border, inner])
    faces = delaunay(pts)
    cent = pts[faces].mean(axis=1)
    if smooth:  # colors from a few random seeds: regions of several faces, holes and pinches happen
        seeds = rng.uniform([0, 0], [width, height], (6, 2))
        region = np.argmin(((cent[:, None] - seeds[None]) ** 2).sum(axis=2), axis=1)
        idx = rng.integers(0, n_colors, 6)[region]
    else:
        idx = rng.integers(0, n_colors, len(faces))
    m = Mesh(pts, faces, width, height, colors=PALETTE.colors[idx], palette=PALETTE, palette_index=idx)
    m.validate()
    return m


def grid_mesh(nx: int, ny: int, labels=None, size: float = 10.0) -> Mesh:
    """nx×ny squares, each split by the same diagonal; `labels(i, j, k)` → palette index of triangle k."""
    xs, ys = np.meshgrid(np.arange(nx + 1) * size, np.arange(ny + 1) * size)
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1)
    vid = lambda i, j: j * (nx + 1) + i  # noqa: E731
    faces, idx = [], []
    for j in range(ny):
        for i in range(nx):
            a, b, c, d = vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)
            faces += [[a, b, c], [a, c, d]]
            idx += [labels(i, j, 0) if labels else 0, labels(i, j, 1) if labels else 0]
    idx = np.array(idx)
    m = Mesh(pts, faces, nx * size, ny * size, colors=PALETTE.colors[idx], palette=PALETTE, palette_index=idx)
    m.validate()
    return m
