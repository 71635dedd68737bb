"""Structural modes of ALPS (Sec. 4.3): vertical symmetry, an Eulerian grid, a fixed circle.

- Symmetry: the optimizer works on the left half [0, W/2] × [0, H] as a mesh of its own, whose right side is
  the axis (so axis vertices stay on it like border vertices); `mirror` builds the full mesh with the right
  half mirrored exactly and colors copied.
- Grid: `grid_mesh` splits nx × ny quads by the same diagonal. Interior vertices then have degree 6, side
  vertices degree 4, and two opposite corners degree 3 (the other two 2): exactly two odd vertices, so the
  edges form one Euler trail. The topology stays fixed during optimization, so the property is kept.
- Circle: `circle_mesh` puts a ring of evenly spaced vertices on a circle, blue noise inside, and
  triangulates with the ring as constrained edges; everything but the inside is locked.

Examples
--------
>>> m = grid_mesh(64, 64, 32)
>>> m.n_faces, sorted(set(vertex_degrees(m.faces, m.n_vertices).tolist()))
(32, [2, 3, 4, 6])
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..mesh import Mesh
from ..sampling import border_points
from ..sampling.stipple import disk_points, stipple
from ..triangulate import delaunay


def vertex_degrees(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """Number of distinct edges at each vertex."""
    f = np.asarray(faces)
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    e = np.unique(e, axis=0)
    return np.bincount(e.ravel(), minlength=n_vertices)


# -- symmetry ------------------------------------------------------------------------------------------------
def mirror(half: Mesh, colors: np.ndarray | None = None, palette_index: np.ndarray | None = None) -> Mesh:
    """The full mesh of a left-half mesh mirrored about its right side x = half.width.

    Axis vertices (exactly on x = half.width) are shared; mirrored faces get reversed orientation and the
    same colors and palette indices as their originals."""
    v = half.vertices
    axis = v[:, 0] == half.width
    free = np.flatnonzero(~axis)
    W = 2.0 * half.width
    mv = np.stack([W - v[free, 0], v[free, 1]], axis=1)
    index = np.arange(len(v))
    index[free] = len(v) + np.arange(len(free))
    faces = np.concatenate([half.faces, index[half.faces][:, [0, 2, 1]]])
    cols = half.colors if colors is None else colors
    pi = half.palette_index if palette_index is None else palette_index
    return Mesh(
        np.concatenate([v, mv]),
        faces,
        W,
        half.height,
        colors=np.concatenate([cols, cols]),
        palette=half.palette,
        palette_index=None if pi is None else np.concatenate([pi, pi]),
    )


# -- Eulerian grid -------------------------------------------------------------------------------------------
def grid_shape(width: float, height: float, faces: int) -> tuple[int, int]:
    """(nx, ny) with 2·nx·ny = faces and nx/ny as close as possible to width/height."""
    if faces % 2:
        raise InputError(f"`grid` needs an even face count (two triangles per grid cell), got {faces}")
    q = faces // 2
    best = None
    for nx in range(1, q + 1):
        if q % nx:
            continue
        ny = q // nx
        err = abs(np.log((nx / ny) / (width / height)))
        if best is None or err < best[0]:
            best = (err, nx, ny)
    return best[1], best[2]


def grid_mesh(width: float, height: float, faces: int) -> Mesh:
    """A regular grid of exactly `faces` triangles, every quad split by the same diagonal (Eulerian)."""
    nx, ny = grid_shape(width, height, faces)
    xs = np.linspace(0, width, nx + 1)
    ys = np.linspace(0, height, ny + 1)
    X, Y = np.meshgrid(xs, ys)
    v = np.stack([X.ravel(), Y.ravel()], axis=1)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    a = (j * (nx + 1) + i).ravel()  # top-left corner of each cell
    b, c, d = a + 1, a + nx + 2, a + nx + 1  # top-right, bottom-right, bottom-left
    f = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])  # positive with y down
    return Mesh(v, f, width, height)


# -- circle ------------------------------------------------------------------------------------------------
def ring_size(faces: int) -> int:
    """Default number of ring vertices for `faces` faces (63 at 512)."""
    return max(8, int(round(2.8 * np.sqrt(faces))))


def circle_mesh(
    width: float,
    height: float,
    faces: int,
    rng: np.random.Generator,
    density: np.ndarray | None = None,
    ring: int | None = None,
    radius: float = 0.99,
) -> tuple[Mesh, np.ndarray]:
    """A mesh of exactly `faces` faces with a ring of `ring` fixed vertices on a circle of `radius` × the
    half-canvas, blue noise (uniform stippling) inside, and the corners outside; returns (mesh, locked),
    locked being True for every vertex but the inside ones. The default ring has round(2.8·√faces)
    vertices: 63 at 512 faces, as in ALPS' embroidery design."""
    ring = ring_size(faces) if ring is None else int(ring)
    cx, cy = width / 2, height / 2
    r = radius * min(width, height) / 2
    rp = disk_points(cx, cy, r, ring)
    spacing = 2 * np.pi * r / ring
    h = max(4, int(round(2 * (width + height) / spacing)))
    if (h - faces) % 2:
        h += 1
    n_total = (faces + h + 2) // 2
    n_in = n_total - h - ring
    if n_in < 1:
        raise InputError(
            f"`circle` needs more faces: {faces} leave no room inside a ring of {ring} vertices "
            f"(use at least {2 * (h + ring + 1) - h - 2})"
        )
    bp = border_points(width, height, h)
    hgt, wid = int(round(height)), int(round(width))
    yy, xx = np.mgrid[0:hgt, 0:wid]
    inside = (xx + 0.5 - cx) ** 2 + (yy + 0.5 - cy) ** 2 < (r - 0.5 * spacing) ** 2
    dens = np.ones((hgt, wid)) if density is None else np.asarray(density, float)
    ip = stipple(dens, n_in, rng, fixed=rp, mask=inside)
    pts = np.concatenate([bp, rp, ip])
    k = len(bp) + np.arange(ring)
    cons = np.stack([k, np.roll(k, -1)], axis=1)
    f = delaunay(pts, cons)
    locked = np.ones(len(pts), bool)
    locked[len(bp) + ring :] = False
    return Mesh(pts, f, width, height), locked
