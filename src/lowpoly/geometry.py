"""Plain functions on triangle arrays: areas, angles, edges, adjacency, boundary, overlaps.

Every function takes bare NumPy arrays (vertices V×2 float, faces F×3 int) so it works on any mesh or
triangle soup; `Mesh` exposes them as cached properties.

Orientation convention: in pixel coordinates (x right, y down) a face (a, b, c) is *positive* when
``cross(b - a, c - a) > 0``. On screen, with y pointing down, positive faces run clockwise.

Examples
--------
>>> import numpy as np
>>> v = np.array([[0, 0], [1, 0], [0, 1]], float)
>>> float(signed_areas(v, np.array([[0, 1, 2]]))[0])
0.5
"""

from __future__ import annotations

import numpy as np


def corners(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    return v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]


def signed_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Signed area of each face, positive for the project's orientation (see module docstring)."""
    a, b, c = corners(vertices, faces)
    ab, ac = b - a, c - a
    return 0.5 * (ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])


def edge_lengths(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """F×3 lengths; column k is the edge opposite corner k."""
    a, b, c = corners(vertices, faces)
    return np.stack(
        [np.linalg.norm(c - b, axis=1), np.linalg.norm(a - c, axis=1), np.linalg.norm(b - a, axis=1)], axis=1
    )


def angles(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """F×3 interior angles in radians; column k is the angle at corner k (robust atan2 form)."""
    a, b, c = corners(vertices, faces)
    out = np.empty((len(a), 3))
    for k, (p, q, r) in enumerate(((a, b, c), (b, c, a), (c, a, b))):
        u, w = q - p, r - p
        cross = np.abs(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0])
        dot = (u * w).sum(axis=1)
        out[:, k] = np.arctan2(cross, dot)
    return out


def fairness(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Per-face fairness 4·√3·area / (a² + b² + c²): 1 for an equilateral triangle, 0 for a degenerate one."""
    area = np.abs(signed_areas(vertices, faces))
    sq = (edge_lengths(vertices, faces) ** 2).sum(axis=1)
    return np.where(sq > 0, 4.0 * np.sqrt(3.0) * area / np.where(sq > 0, sq, 1.0), 0.0)


def directed_edges(faces: np.ndarray) -> np.ndarray:
    """(3F)×2 directed half-edges; row 3·f + k runs from corner k to corner k+1 of face f."""
    f = np.asarray(faces, dtype=np.int64)
    return np.stack([f, np.roll(f, -1, axis=1)], axis=2).reshape(-1, 2)


def unique_edges(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Undirected edges (E×2, sorted pairs), the edge index of each half-edge, and each edge's use count."""
    half = directed_edges(faces)
    key = np.sort(half, axis=1)
    # one integer per pair: the same order as np.unique(axis=0), ten times faster (the web app's slider)
    n = int(key.max()) + 1 if len(key) else 1
    pairs, inverse, counts = np.unique(key[:, 0] * n + key[:, 1], return_inverse=True, return_counts=True)
    edges = np.stack([pairs // n, pairs % n], axis=1)
    return edges, inverse.reshape(-1), counts


def edge_faces(faces: np.ndarray, unique: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Undirected edges (E×2) and the faces on each side (E×2, −1 where the edge is on the boundary).

    Only meaningful on a manifold mesh (each edge used once or twice). `unique` is ``unique_edges(faces)``
    when the caller has it already."""
    edges, inverse, counts = unique_edges(faces) if unique is None else unique
    face_of_half = np.repeat(np.arange(len(faces)), 3)
    order = np.argsort(inverse, kind="stable")
    sides = np.full((len(edges), 2), -1, dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    sides[:, 0] = face_of_half[order[starts]]
    two = counts >= 2
    sides[two, 1] = face_of_half[order[starts[two] + 1]]
    return edges, sides


def face_adjacency(faces: np.ndarray) -> np.ndarray:
    """K×2 pairs of faces that share an edge."""
    _, sides = edge_faces(faces)
    return sides[sides[:, 1] >= 0]


def boundary_edges(faces: np.ndarray) -> np.ndarray:
    """Directed half-edges used by exactly one face (the mesh boundary), in face orientation."""
    half = directed_edges(faces)
    _, inverse, counts = unique_edges(faces)
    return half[counts[inverse] == 1]


def vertex_faces(faces: np.ndarray, n_vertices: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each vertex's faces (its star), as (faces, first, deg): vertex i's are ``faces[first[i] : first[i] +
    deg[i]]``, in increasing face order.

    >>> faces, first, deg = vertex_faces(np.array([[0, 1, 2], [0, 2, 3]]), 4)
    >>> faces[first[2] : first[2] + deg[2]].tolist(), deg.tolist()
    ([0, 1], [2, 1, 2, 1])
    """
    f = np.asarray(faces).ravel()
    order = np.argsort(f, kind="stable")
    deg = np.bincount(f, minlength=n_vertices)
    return order // 3, np.cumsum(deg) - deg, deg


def vertex_angle_sums(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Sum of the face angles around each vertex (2π inside a flat mesh, π on a border side, π/2 at corners)."""
    ang = angles(vertices, faces)
    return np.bincount(np.asarray(faces).ravel(), weights=ang.ravel(), minlength=len(vertices))


def _bbox_candidate_pairs(tri: np.ndarray) -> np.ndarray:
    """Pairs (i < j) of triangles whose bounding boxes overlap, via a uniform grid."""
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    n = len(tri)
    if n < 2:
        return np.empty((0, 2), np.int64)
    extent = np.maximum(hi.max(axis=0) - lo.min(axis=0), 1e-12)
    cell = max(float(np.median(hi - lo)) * 2.0, float(extent.max()) / 4096)
    origin = lo.min(axis=0)
    c0 = np.floor((lo - origin) / cell).astype(np.int64)
    c1 = np.floor((hi - origin) / cell).astype(np.int64)
    span = (c1 - c0 + 1).prod(axis=1)
    tid = np.repeat(np.arange(n), span)
    offs = np.arange(span.sum()) - np.repeat(np.cumsum(span) - span, span)
    w = np.repeat(c1[:, 0] - c0[:, 0] + 1, span)
    cx = np.repeat(c0[:, 0], span) + offs % w
    cy = np.repeat(c0[:, 1], span) + offs // w
    key = cx * (int(c1[:, 1].max()) + 2) + cy
    order = np.lexsort((tid, key))
    key, tid = key[order], tid[order]
    bounds = np.flatnonzero(np.diff(key)) + 1
    pairs = []
    for grp in np.split(tid, bounds):
        if len(grp) > 1:
            i, j = np.triu_indices(len(grp), 1)
            pairs.append(np.stack([grp[i], grp[j]], axis=1))
    if not pairs:
        return np.empty((0, 2), np.int64)
    pairs = np.unique(np.concatenate(pairs), axis=0)
    a, b = pairs[:, 0], pairs[:, 1]
    keep = np.all(lo[a] < hi[b], axis=1) & np.all(lo[b] < hi[a], axis=1)
    return pairs[keep]


def overlapping_pairs(vertices: np.ndarray, faces: np.ndarray, tol: float = 1e-7) -> np.ndarray:
    """Pairs of faces whose interiors overlap (by more than `tol` pixels of penetration).

    A separating-axis test over the six edge normals of each candidate pair; triangles that only touch
    along an edge or at a vertex do not count. Works on triangle soups as well as meshes, so it also
    measures other tools' output (e.g. parsed SVGs)."""
    tri = np.stack(corners(vertices, faces), axis=1)  # F×3×2
    # orient every triangle positively so edge normals point outward consistently
    neg = signed_areas(vertices, faces) < 0
    tri[neg] = tri[neg][:, ::-1]
    pairs = _bbox_candidate_pairs(tri)
    if len(pairs) == 0:
        return pairs
    A, B = tri[pairs[:, 0]], tri[pairs[:, 1]]
    separated = np.zeros(len(pairs), bool)
    for P, Q in ((A, B), (B, A)):
        for k in range(3):
            e = P[:, (k + 1) % 3] - P[:, k]
            normal = np.stack([e[:, 1], -e[:, 0]], axis=1)  # outward for positive (y-down cross>0) faces
            norm = np.linalg.norm(normal, axis=1)
            normal = normal / np.where(norm > 0, norm, 1.0)[:, None]
            p_proj = np.einsum("nij,nj->ni", P, normal)
            q_proj = np.einsum("nij,nj->ni", Q, normal)
            # P lies at or below p_proj.max along its outward normal; Q separated if its min is beyond it
            separated |= q_proj.min(axis=1) >= p_proj.max(axis=1) - tol
    return pairs[~separated]


def point_in_domain(vertices: np.ndarray, width: float, height: float, tol: float = 1e-9) -> np.ndarray:
    v = np.asarray(vertices)
    return (v[:, 0] >= -tol) & (v[:, 0] <= width + tol) & (v[:, 1] >= -tol) & (v[:, 1] <= height + tol)


def border_sides(vertices: np.ndarray, width: float, height: float, tol: float = 1e-9) -> np.ndarray:
    """V×4 booleans: vertex lies on the left, top, right, bottom side of the domain rectangle."""
    v = np.asarray(vertices)
    return np.stack(
        [
            np.abs(v[:, 0]) <= tol,
            np.abs(v[:, 1]) <= tol,
            np.abs(v[:, 0] - width) <= tol,
            np.abs(v[:, 1] - height) <= tol,
        ],
        axis=1,
    )
