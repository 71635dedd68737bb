"""Rasterize a Mesh: an anti-aliased RGB image and a face-id map, at any size.

Each face is scanned over its bounding box with edge functions. Pixels whose centre lies at least half a
pixel diagonal inside every edge are fully covered and take the face color directly; only pixels near an edge
are supersampled (S×S points, default 4×4). Points exactly on an edge go to one face only (a top-left fill
rule), so coverage over a valid tiling sums to one everywhere and shared edges show no seam.

Examples
--------
>>> import numpy as np
>>> from lowpoly.mesh import Mesh
>>> m = Mesh([[0, 0], [4, 0], [4, 4], [0, 4]], [[0, 1, 2], [0, 2, 3]], 4, 4, colors=[[1, 0, 0], [0, 0, 1]])
>>> img = render(m)
>>> img.shape, bool(np.allclose(img.sum(axis=2), 1.0))
((4, 4, 3), True)
>>> face_ids(m).tolist()[0]
[1, 0, 0, 0]
"""

from __future__ import annotations

import numpy as np
from numba import njit

_HALF_DIAG = 0.7072  # slightly over √2/2: a pixel centre this far inside every edge is fully covered


@njit(cache=True, inline="always")
def _inside(e, dx, dy):
    # top-left rule: a point on an edge belongs to the face for which that edge runs "downward or leftward"
    return e > 0.0 or (e == 0.0 and (dy > 0.0 or (dy == 0.0 and dx < 0.0)))


@njit(cache=True)
def _rasterize(verts, faces, colors, width, height, ss, rgb, ids, want_rgb, want_ids):
    inv = 1.0 / ss
    o0 = np.empty(ss * ss)
    o1 = np.empty(ss * ss)
    o2 = np.empty(ss * ss)
    for f in range(faces.shape[0]):
        ax, ay = verts[faces[f, 0], 0], verts[faces[f, 0], 1]
        bx, by = verts[faces[f, 1], 0], verts[faces[f, 1], 1]
        cx, cy = verts[faces[f, 2], 0], verts[faces[f, 2], 1]
        area2 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        if area2 <= 0.0:
            continue
        x0 = max(int(np.floor(min(ax, bx, cx))), 0)
        x1 = min(int(np.ceil(max(ax, bx, cx))), width - 1)
        y0 = max(int(np.floor(min(ay, by, cy))), 0)
        y1 = min(int(np.ceil(max(ay, by, cy))), height - 1)
        # edges a→b, b→c, c→a; E(p) = cross(edge, p - start) > 0 inside
        e0x, e0y = bx - ax, by - ay
        e1x, e1y = cx - bx, cy - by
        e2x, e2y = ax - cx, ay - cy
        n0 = np.sqrt(e0x * e0x + e0y * e0y)
        n1 = np.sqrt(e1x * e1x + e1y * e1y)
        n2 = np.sqrt(e2x * e2x + e2y * e2y)
        # edge-function offsets of the S×S sample points from the pixel centre
        for s in range(ss * ss):
            ox = ((s % ss) + 0.5) * inv - 0.5
            oy = ((s // ss) + 0.5) * inv - 0.5
            o0[s] = e0x * oy - e0y * ox
            o1[s] = e1x * oy - e1y * ox
            o2[s] = e2x * oy - e2y * ox
        t0, t1, t2 = _HALF_DIAG * n0, _HALF_DIAG * n1, _HALF_DIAG * n2
        r, g, b = np.float32(colors[f, 0]), np.float32(colors[f, 1]), np.float32(colors[f, 2])
        for y in range(y0, y1 + 1):
            py = y + 0.5
            px0 = x0 + 0.5
            # edge functions at the row's first pixel centre, then stepped by their x-derivative (−e_y)
            E0 = e0x * (py - ay) - e0y * (px0 - ax)
            E1 = e1x * (py - by) - e1y * (px0 - bx)
            E2 = e2x * (py - cy) - e2y * (px0 - cx)
            for x in range(x0, x1 + 1):
                if x > x0:
                    E0 -= e0y
                    E1 -= e1y
                    E2 -= e2y
                if want_ids and _inside(E0, e0x, e0y) and _inside(E1, e1x, e1y) and _inside(E2, e2x, e2y):
                    ids[y, x] = f
                if not want_rgb:
                    continue
                if E0 <= -t0 or E1 <= -t1 or E2 <= -t2:
                    continue
                if E0 >= t0 and E1 >= t1 and E2 >= t2:
                    rgb[y, x, 0] += r
                    rgb[y, x, 1] += g
                    rgb[y, x, 2] += b
                    continue
                # only the edges this pixel straddles need testing at the S×S sample offsets
                c0, c1, c2 = E0 < t0, E1 < t1, E2 < t2
                hits = 0
                for s in range(ss * ss):
                    if c0 and not _inside(E0 + o0[s], e0x, e0y):
                        continue
                    if c1 and not _inside(E1 + o1[s], e1x, e1y):
                        continue
                    if c2 and not _inside(E2 + o2[s], e2x, e2y):
                        continue
                    hits += 1
                if hits:
                    cov = np.float32(hits * inv * inv)
                    rgb[y, x, 0] += cov * r
                    rgb[y, x, 1] += cov * g
                    rgb[y, x, 2] += cov * b


def _to_pixels(mesh, width: int, height: int) -> np.ndarray:
    return np.ascontiguousarray(mesh.vertices * np.array([width / mesh.width, height / mesh.height]))


def output_size(mesh, width: int | None = None, height: int | None = None) -> tuple[int, int]:
    """Pixel size of a render: the mesh domain rounded, or scaled to the given width/height (aspect kept)."""
    if width is None and height is None:
        return max(1, int(round(mesh.width))), max(1, int(round(mesh.height)))
    if height is None:
        return int(width), max(1, int(round(width * mesh.height / mesh.width)))
    if width is None:
        return max(1, int(round(height * mesh.width / mesh.height))), int(height)
    return int(width), int(height)


def render(
    mesh,
    width: int | None = None,
    height: int | None = None,
    supersample: int = 4,
    colors: np.ndarray | None = None,
) -> np.ndarray:
    """Render `mesh` to a float32 (H, W, 3) sRGB image with anti-aliased edges.

    Parameters
    ----------
    mesh : Mesh
    width, height : int, optional
        Output size in pixels; defaults to the mesh domain (one pixel per unit).
    supersample : int
        S for the S×S samples taken in pixels that an edge crosses.
    colors : (F, 3) array, optional
        Colors to draw instead of `mesh.colors`.
    """
    w, h = output_size(mesh, width, height)
    rgb = np.zeros((h, w, 3), np.float32)
    ids = np.zeros((1, 1), np.int32)
    cols = np.ascontiguousarray(mesh.colors if colors is None else colors, dtype=np.float64)
    _rasterize(_to_pixels(mesh, w, h), np.ascontiguousarray(mesh.faces), cols, w, h, int(supersample), rgb, ids,
               True, False)
    return rgb


def face_ids(mesh, width: int | None = None, height: int | None = None) -> np.ndarray:
    """(H, W) int32 map of the face covering each pixel centre (−1 where none does)."""
    w, h = output_size(mesh, width, height)
    ids = np.full((h, w), -1, np.int32)
    rgb = np.zeros((1, 1, 3), np.float32)
    _rasterize(_to_pixels(mesh, w, h), np.ascontiguousarray(mesh.faces), np.zeros((len(mesh.faces), 3)), w, h, 1,
               rgb, ids, False, True)
    return ids
