"""Method `delaunay`: saliency- and edge-weighted random points, evenly spaced border points, Delaunay,
face colors. The honest baseline every other method must beat.

With h points on the border (corners included) and n points in all, a Delaunay triangulation of the
rectangle has exactly F = 2n − h − 2 faces, so F is hit exactly by choosing h (`border_count`, same parity
as F) and n = (F + h + 2) / 2.

Examples
--------
>>> import numpy as np
>>> from lowpoly.methods.delaunay import delaunay_mesh
>>> img = np.random.default_rng(0).random((64, 48, 3)).astype(np.float32)
>>> m = delaunay_mesh(img, 100, rng=np.random.default_rng(0))
>>> m.n_faces, m.is_valid()
(100, True)
"""

from __future__ import annotations

import numpy as np

from ..mesh import Mesh
from ..sampling import border_count, border_points, edge_map, image_signature, sample_points
from ..triangulate import delaunay
from .registry import Option, register_mesh


def point_budget(width: float, height: float, faces: int) -> tuple[int, int]:
    """(h border points, interior points) giving exactly `faces` Delaunay faces."""
    h = border_count(width, height, faces)
    return h, (faces - h + 2) // 2


def density(image: np.ndarray, edge_weight: float = 0.5, floor: float = 0.15) -> np.ndarray:
    """Sampling density: saliency and edge strength mixed, plus a uniform floor so flat areas get points."""
    d = (1 - edge_weight) * image_signature(image) + edge_weight * edge_map(image)
    return d + floor * max(float(d.mean()), 1e-6)


def delaunay_mesh(
    image: np.ndarray, faces: int, rng: np.random.Generator, edge_weight: float = 0.5, floor: float = 0.15
) -> Mesh:
    """An uncolored Delaunay mesh of exactly `faces` faces over the image rectangle."""
    hgt, wid = image.shape[:2]
    h, inner = point_budget(wid, hgt, faces)
    pts = np.concatenate(
        [border_points(wid, hgt, h), sample_points(density(image, edge_weight, floor), inner, rng)]
    )
    return Mesh(pts, delaunay(pts), wid, hgt)


@register_mesh(
    "delaunay",
    "weighted random points + border points, Delaunay, face colors (fast baseline)",
    options=(
        Option(
            "--edge-weight", "edge_weight", float, help="share of edge strength vs saliency in the density"
        ),
        Option("--floor", "floor", float, help="uniform share of the density, so flat areas get points"),
    ),
)
def run(image, faces, rng, progress, edge_weight=0.5, floor=0.15):
    return delaunay_mesh(image, faces, rng, edge_weight, floor)
