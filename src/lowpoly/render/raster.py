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
from numba import njit, prange

_HALF_DIAG = 0.7072  # slightly over √2/2: a pixel centre this far inside every edge is fully covered


@njit(cache=True, inline="always")
def _inside(e, dx, dy):
    # top-left rule: a point on an edge belongs to the face for which that edge runs "downward or leftward"
    return e > 0.0 or (e == 0.0 and (dy > 0.0 or (dy == 0.0 and dx < 0.0)))


@njit(cache=True, inline="always")
def _edge(px, py, qx, qy):
    """Canonical form of edge p→q: start at the lexicographically smaller endpoint and carry the sign, so
    the two faces sharing an edge compute bit-identical edge functions of opposite sign (no seams, no
    double coverage from rounding)."""
    if px < qx or (px == qx and py < qy):
        return px, py, qx - px, qy - py, 1.0
    return qx, qy, px - qx, py - qy, -1.0


@njit(cache=True, inline="always")
def _efun(lx, ly, dx, dy, sg, x, y):
    return sg * (dx * (y - ly) - dy * (x - lx))


@njit(cache=True, parallel=True)
def _rasterize(verts, faces, colors, width, height, ss, rgb, ids, want_rgb, want_ids, order, starts, band):
    # Bands of `band` rows are independent (no two write the same pixel), so they run in parallel; each
    # band walks the faces that overlap it (`order[starts[k]:starts[k + 1]]`), clipped to its rows.
    for k in prange(len(starts) - 1):
        for i in range(starts[k], starts[k + 1]):
            _face(
                verts,
                faces,
                colors,
                width,
                height,
                ss,
                rgb,
                ids,
                want_rgb,
                want_ids,
                order[i],
                k * band,
                min((k + 1) * band, height) - 1,
            )


@njit(cache=True)
def _face(verts, faces, colors, width, height, ss, rgb, ids, want_rgb, want_ids, f, ylo, yhi):
    inv = 1.0 / ss
    ax, ay = verts[faces[f, 0], 0], verts[faces[f, 0], 1]
    bx, by = verts[faces[f, 1], 0], verts[faces[f, 1], 1]
    cx, cy = verts[faces[f, 2], 0], verts[faces[f, 2], 1]
    area2 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    if area2 <= 0.0:
        return
    x0 = max(int(np.floor(min(ax, bx, cx))), 0)
    x1 = min(int(np.ceil(max(ax, bx, cx))), width - 1)
    y0 = max(int(np.floor(min(ay, by, cy))), ylo)
    y1 = min(int(np.ceil(max(ay, by, cy))), yhi)
    # edges a→b, b→c, c→a in canonical form; E > 0 inside
    l0x, l0y, d0x, d0y, s0 = _edge(ax, ay, bx, by)
    l1x, l1y, d1x, d1y, s1 = _edge(bx, by, cx, cy)
    l2x, l2y, d2x, d2y, s2 = _edge(cx, cy, ax, ay)
    # actual directions, for the tie rule
    t0x, t0y, t1x, t1y, t2x, t2y = s0 * d0x, s0 * d0y, s1 * d1x, s1 * d1y, s2 * d2x, s2 * d2y
    h0 = _HALF_DIAG * np.sqrt(d0x * d0x + d0y * d0y)
    h1 = _HALF_DIAG * np.sqrt(d1x * d1x + d1y * d1y)
    h2 = _HALF_DIAG * np.sqrt(d2x * d2x + d2y * d2y)
    r, g, b = np.float32(colors[f, 0]), np.float32(colors[f, 1]), np.float32(colors[f, 2])
    for y in range(y0, y1 + 1):
        py = y + 0.5
        for x in range(x0, x1 + 1):
            px = x + 0.5
            E0 = _efun(l0x, l0y, d0x, d0y, s0, px, py)
            E1 = _efun(l1x, l1y, d1x, d1y, s1, px, py)
            E2 = _efun(l2x, l2y, d2x, d2y, s2, px, py)
            if want_ids and _inside(E0, t0x, t0y) and _inside(E1, t1x, t1y) and _inside(E2, t2x, t2y):
                ids[y, x] = f
            if not want_rgb:
                continue
            if E0 <= -h0 or E1 <= -h1 or E2 <= -h2:
                continue
            if E0 >= h0 and E1 >= h1 and E2 >= h2:
                rgb[y, x, 0] += r
                rgb[y, x, 1] += g
                rgb[y, x, 2] += b
                continue
            # only the edges this pixel straddles need testing at the S×S sample points
            c0, c1, c2 = E0 < h0, E1 < h1, E2 < h2
            hits = 0
            for j in range(ss):
                sy = y + (j + 0.5) * inv
                for i in range(ss):
                    sx = x + (i + 0.5) * inv
                    if c0 and not _inside(_efun(l0x, l0y, d0x, d0y, s0, sx, sy), t0x, t0y):
                        continue
                    if c1 and not _inside(_efun(l1x, l1y, d1x, d1y, s1, sx, sy), t1x, t1y):
                        continue
                    if c2 and not _inside(_efun(l2x, l2y, d2x, d2y, s2, sx, sy), t2x, t2y):
                        continue
                    hits += 1
            if hits:
                cov = np.float32(hits * inv * inv)
                rgb[y, x, 0] += cov * r
                rgb[y, x, 1] += cov * g
                rgb[y, x, 2] += cov * b


_BAND = 16  # rows per parallel band


def _bands(verts: np.ndarray, faces: np.ndarray, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Faces listed per band of rows they overlap: (face order, band start offsets)."""
    y = verts[faces, 1]
    b0 = np.clip(np.floor(y.min(axis=1)).astype(np.int64), 0, height - 1) // _BAND
    b1 = np.clip(np.ceil(y.max(axis=1)).astype(np.int64), 0, height - 1) // _BAND
    n = b1 - b0 + 1
    face = np.repeat(np.arange(len(faces)), n)
    band = np.repeat(b0, n) + (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n))
    order = np.argsort(band, kind="stable")
    nb = (height + _BAND - 1) // _BAND
    starts = np.searchsorted(band[order], np.arange(nb + 1))
    return face[order].astype(np.int64), starts.astype(np.int64)


def _draw(mesh, w, h, ss, colors, rgb, ids, want_rgb, want_ids) -> None:
    verts = np.ascontiguousarray(mesh.vertices * np.array([w / mesh.width, h / mesh.height]))
    faces = np.ascontiguousarray(mesh.faces)
    order, starts = _bands(verts, faces, h)
    _rasterize(verts, faces, colors, w, h, int(ss), rgb, ids, want_rgb, want_ids, order, starts, _BAND)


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
    _draw(mesh, w, h, supersample, cols, rgb, ids, True, False)
    return rgb


def face_ids(mesh, width: int | None = None, height: int | None = None) -> np.ndarray:
    """(H, W) int32 map of the face covering each pixel centre (−1 where none does)."""
    w, h = output_size(mesh, width, height)
    ids = np.full((h, w), -1, np.int32)
    rgb = np.zeros((1, 1, 3), np.float32)
    _draw(mesh, w, h, 1, np.zeros((len(mesh.faces), 3)), rgb, ids, False, True)
    return ids
