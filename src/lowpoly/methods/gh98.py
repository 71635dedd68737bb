"""Method `gh98`: Garland & Heckbert 1998 — a pixel-grid mesh of the image simplified by edge collapse with
color quadrics down to F faces (the baseline of ALPS Sec. 4.1, which ran libigl's qslim).

Every vertex of the grid carries the image color at its position, and each triangle contributes GH98's
quadric of its plane through (x, y, r, g, b) (`lowpoly.simplify.quadrics.vertex_attribute_quadrics`). The
collapse order, placement and stopping rule are GH98's; corners, border sides and the link condition are
kept as in qslim.

Two behaviours:

- `gh98_mesh(..., safe=False)` is plain GH98: no check against folding triangles, so the result may
  overlap itself (ALPS counted 22 intersecting triangles per mesh on average). Benchmarks and the paper's
  Table 2 reproduction use it and count the overlaps with `lowpoly.metrics.overlaps`.
- The registered method `gh98` (``lowpoly stylize --method gh98``) runs the same simplification with the
  inversion checks on (`safe=True`), because everything `stylize` returns must be a valid tiling.

Examples
--------
>>> import numpy as np
>>> from lowpoly.methods.gh98 import gh98_mesh
>>> img = np.random.default_rng(0).random((24, 32, 3)).astype(np.float32)
>>> m = gh98_mesh(img, 101, safe=True)
>>> m.n_faces, m.is_valid()
(101, True)
"""

from __future__ import annotations

import numpy as np

from ..color.faces import face_colors
from ..errors import InputError
from ..mesh import Mesh
from ..simplify import simplify
from .registry import Option, register_mesh

COLOR_SCALE = 1.0  # (x, y) in pixels, colors in [0, 1]: the plain (x, y, r, g, b) a qslim user passes


def grid_mesh(width: int, height: int, cell: float = 1.0) -> Mesh:
    """A regular grid over the width × height rectangle, about `cell` px per square, each square split into
    two triangles along the same diagonal."""
    if not (cell > 0 and np.isfinite(cell)):
        raise InputError(f"the grid cell must be a positive number of pixels, got {cell!r}")
    nx, ny = max(int(np.ceil(width / cell)), 1), max(int(np.ceil(height / cell)), 1)
    xs, ys = np.meshgrid(np.linspace(0, width, nx + 1), np.linspace(0, height, ny + 1))
    v = np.stack([xs.ravel(), ys.ravel()], axis=1)
    i = (np.arange(nx)[None, :] + (nx + 1) * np.arange(ny)[:, None]).ravel()
    tl, tr, br, bl = i, i + 1, i + nx + 2, i + nx + 1
    f = np.concatenate([np.stack([tl, tr, br], 1), np.stack([tl, br, bl], 1)])
    return Mesh(v, f, width, height)


def gh98_mesh(
    image: np.ndarray,
    faces: int,
    *,
    safe: bool = False,
    fallback: bool = True,
    cell: float = 1.0,
    color_scale: float = COLOR_SCALE,
    line_weight: float = 0.0,
) -> Mesh:
    """GH98 simplification of a `cell`-px grid mesh of `image` down to exactly `faces` faces.

    Colors are the mean of the image pixels in each face (with ``safe=False`` inverted faces cover no
    pixel and take the pixel under their centroid). ``safe=False`` (plain GH98) may return an overlapping
    mesh; ``fallback=False`` places every collapse at the quadric's optimum only, as libigl's qslim does
    (see `lowpoly.simplify.simplify`); ``line_weight`` > 0 adds the line quadrics of Liu et al. 2025 (not
    part of GH98)."""
    img = np.asarray(image, np.float32)
    h, w = img.shape[:2]
    grid = grid_mesh(w, h, cell)
    if faces > grid.n_faces:
        raise InputError(f"{faces} faces is more than the {grid.n_faces}-face grid; use a smaller `cell`")
    out = simplify(
        grid, faces, image=img * float(color_scale), line_weight=line_weight, safe=safe, fallback=fallback
    )
    return out.replace(colors=face_colors(out, img, "mean"))


@register_mesh(
    "gh98",
    "Garland-Heckbert 1998: pixel-grid mesh simplified by color-quadric edge collapse (baseline; inversion "
    "checks on so the result is valid)",
    options=(
        Option(
            "--cell",
            "cell",
            float,
            "2, halved until the grid has 4x the faces",
            "grid cell size in px of the initial mesh (larger = faster)",
        ),
        Option(
            "--color-scale",
            "color_scale",
            float,
            help="weight of color against position in the quadrics (color range = this many px)",
        ),
    ),
)
def run(image, faces, rng, progress, cell=None, color_scale=COLOR_SCALE):
    if cell is None:
        # a 2-px grid is 4x faster to simplify than a 1-px one at the same F; refine it only where the
        # face count needs a finer start
        h, w = image.shape[:2]
        cell = 2.0
        while cell > 0.25 and 2 * np.ceil(w / cell) * np.ceil(h / cell) < 4 * faces:
            cell /= 2
    return gh98_mesh(image, faces, safe=True, cell=cell, color_scale=color_scale)
