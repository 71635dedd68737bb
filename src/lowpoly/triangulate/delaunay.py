"""Delaunay triangulation of a point set covering the image rectangle.

pythoncdt (the CDT library: robust predicates, collinear border points handled exactly) computes the
triangulation with the four sides of the rectangle as constrained edges, so the border is never bridged by a
sliver and every face count follows F = 2n − h − 2 for n points with h on the border.

Examples
--------
>>> import numpy as np
>>> pts = np.array([[0, 0], [10, 0], [10, 10], [0, 10], [5, 5]], float)
>>> len(delaunay(pts))
4
"""

from __future__ import annotations

import numpy as np

from .. import geometry


def orient(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Faces reordered so every one is positive (see `lowpoly.geometry`)."""
    faces = np.array(faces, dtype=np.int64, copy=True)
    neg = geometry.signed_areas(vertices, faces) < 0
    faces[neg] = faces[neg][:, [0, 2, 1]]
    return faces


def delaunay(points: np.ndarray, constraints: np.ndarray | None = None) -> np.ndarray:
    """Faces (F×3, positively oriented) of the (constrained) Delaunay triangulation of `points`.

    `constraints` is an optional K×2 array of vertex-index pairs that must appear as edges. The points'
    convex hull is triangulated; for a point set containing the rectangle's corners that is the rectangle."""
    import pythoncdt as cdt

    pts = np.ascontiguousarray(points, dtype=np.float64)
    t = cdt.Triangulation(cdt.VertexInsertionOrder.AUTO, cdt.IntersectingConstraintEdges.NOT_ALLOWED, 0.0)
    t.insert_vertices(pts)
    if constraints is not None and len(constraints):
        t.insert_edges(np.ascontiguousarray(constraints, dtype=np.uint32))
    t.erase_super_triangle()
    faces = t.triangles_array()["vertices"].astype(np.int64).reshape(-1, 3)
    return orient(pts, faces)
