"""Per-vertex error quadrics for 2D image meshes: GH98 attribute quadrics, line quadrics, quadric scaling.

A quadric over the point z = (x, y, a₁ … a_k) is stored as the homogeneous (d+1)×(d+1) matrix
``K = [[A, b], [bᵀ, c]]`` (d = 2 + k), with error ``[z, 1]ᵀ K [z, 1] = zᵀAz + 2bᵀz + c``. Summing two
quadrics sums their errors, so a collapsed vertex carries the sum of its ends' quadrics (Garland & Heckbert
1997, Eq. 2).

- `face_attribute_quadrics`: flat per-face attributes (the mesh colors). Every vertex of face f sits at
  (x, y, a_f) in the (x, y, r, g, b) space of GH98 (1998, Sec. 3); the face's plane there is
  ``{(x, y, a_f)}``, so GH98's quadric reduces to ``area_f · ‖a − a_f‖²`` — the area-weighted squared color
  error of the faces a vertex touches. It says nothing about the position (the plane contains every x, y).
- `vertex_attribute_quadrics`: per-vertex attributes (image pixels sampled at the vertices): GH98's general
  triangle quadric ``A = I − e₁e₁ᵀ − e₂e₂ᵀ`` for the orthonormal frame (e₁, e₂) of the triangle in ℝᵈ
  (GH98 Sec. 3.1), weighted by the face's area. Here position and color are coupled.
- `line_quadrics`: Liu et al. (SGP 2025) add, per vertex, q₀q₀ᵀ + q₁q₁ᵀ for two planes through the vertex
  perpendicular to its normal, weighted by the vertex area times a small weight. On a flat 2D mesh those
  planes are the lines x = x_v and y = y_v, so the term is ``w_v · ‖(x, y) − (x_v, y_v)‖²``: it pins the
  optimal placement where the color term is flat (ALPS Sec. 3.4) and spreads vertices evenly.
- Quadric scaling (ALPS Sec. 3.4): every vertex's summed quadric times a per-vertex weight (the density),
  so dense areas cost more to simplify and keep their detail.

Examples
--------
>>> import numpy as np
>>> v = np.array([[0, 0], [2, 0], [0, 2]], float); f = np.array([[0, 2, 1]])
>>> K = face_attribute_quadrics(v, f, np.array([[1.0, 0.0, 0.0]]))
>>> K.shape
(3, 6, 6)
>>> float(K[0, 2, 2]), float(K[0, 5, 5])  # area · ‖a‖² with a = (1, 0, 0), area 2
(2.0, 2.0)
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import geometry


@njit(cache=True)
def _scatter_kernel(faces, per_face, out):
    for f in range(faces.shape[0]):
        for k in range(3):
            out[faces[f, k]] += per_face[f]


def _scatter(faces: np.ndarray, per_face: np.ndarray, n_vertices: int) -> np.ndarray:
    """Sum a per-face (F, D, D) array into each of the face's three vertices."""
    out = np.zeros((n_vertices,) + per_face.shape[1:])
    _scatter_kernel(np.ascontiguousarray(faces, np.int64), np.ascontiguousarray(per_face, np.float64), out)
    return out


def face_attribute_quadrics(vertices: np.ndarray, faces: np.ndarray, attributes: np.ndarray) -> np.ndarray:
    """(V, d+1, d+1) GH98 quadrics of flat per-face attributes (F×k), weighted by face area."""
    attributes = np.asarray(attributes, np.float64)
    F, k = attributes.shape
    d = 2 + k
    area = np.abs(geometry.signed_areas(vertices, faces))
    Kf = np.zeros((F, d + 1, d + 1))
    idx = np.arange(2, d)
    Kf[:, idx, idx] = area[:, None]
    Kf[:, 2:d, d] = -area[:, None] * attributes
    Kf[:, d, 2:d] = -area[:, None] * attributes
    Kf[:, d, d] = area * (attributes**2).sum(axis=1)
    return _scatter(np.asarray(faces), Kf, len(vertices))


def vertex_attribute_quadrics(vertices: np.ndarray, faces: np.ndarray, attributes: np.ndarray) -> np.ndarray:
    """(V, d+1, d+1) GH98 quadrics of the triangles through (x, y, attributes) of their corners (V×k)."""
    pts = np.concatenate([np.asarray(vertices, np.float64), np.asarray(attributes, np.float64)], axis=1)
    d = pts.shape[1]
    p, q, r = pts[faces[:, 0]], pts[faces[:, 1]], pts[faces[:, 2]]
    e1 = q - p
    e1 /= np.maximum(np.linalg.norm(e1, axis=1, keepdims=True), 1e-300)
    e2 = r - p
    e2 -= (e2 * e1).sum(axis=1, keepdims=True) * e1
    e2 /= np.maximum(np.linalg.norm(e2, axis=1, keepdims=True), 1e-300)
    pe1 = (p * e1).sum(axis=1, keepdims=True)
    pe2 = (p * e2).sum(axis=1, keepdims=True)
    A = np.eye(d)[None] - e1[:, :, None] * e1[:, None, :] - e2[:, :, None] * e2[:, None, :]
    b = pe1 * e1 + pe2 * e2 - p
    c = (p * p).sum(axis=1) - pe1[:, 0] ** 2 - pe2[:, 0] ** 2
    area = np.abs(geometry.signed_areas(vertices, faces))
    Kf = np.zeros((len(faces), d + 1, d + 1))
    Kf[:, :d, :d] = A
    Kf[:, :d, d] = b
    Kf[:, d, :d] = b
    Kf[:, d, d] = c
    return _scatter(np.asarray(faces), Kf * area[:, None, None], len(vertices))


def vertex_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """A third of the area of the faces around each vertex (the areas sum to the mesh's area)."""
    area = np.abs(geometry.signed_areas(vertices, faces)) / 3.0
    return np.bincount(np.asarray(faces).ravel(), weights=np.repeat(area, 3), minlength=len(vertices))


def line_quadrics(vertices: np.ndarray, faces: np.ndarray, d: int, weight: float = 1e-3) -> np.ndarray:
    """(V, d+1, d+1) line quadrics of a flat mesh: ``weight · vertex area · ‖(x, y) − (x_v, y_v)‖²``."""
    v = np.asarray(vertices, np.float64)
    w = weight * vertex_areas(v, faces)
    K = np.zeros((len(v), d + 1, d + 1))
    K[:, 0, 0] = w
    K[:, 1, 1] = w
    K[:, :2, d] = -w[:, None] * v
    K[:, d, :2] = -w[:, None] * v
    K[:, d, d] = w * (v**2).sum(axis=1)
    return K


def sample_image(image: np.ndarray, points: np.ndarray, width: float, height: float) -> np.ndarray:
    """Bilinear samples (N×C) of an (H, W, C) image at points given in a width × height domain."""
    img = np.asarray(image, np.float64)
    if img.ndim == 2:
        img = img[:, :, None]
    h, w = img.shape[:2]
    x = np.clip(points[:, 0] * (w / width) - 0.5, 0, w - 1)
    y = np.clip(points[:, 1] * (h / height) - 0.5, 0, h - 1)
    x0 = np.minimum(np.floor(x).astype(int), w - 2 if w > 1 else 0)
    y0 = np.minimum(np.floor(y).astype(int), h - 2 if h > 1 else 0)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    return (img[y0, x0] * (1 - fx) * (1 - fy) + img[y0, x1] * fx * (1 - fy) + img[y1, x0] * (1 - fx) * fy
            + img[y1, x1] * fx * fy)
