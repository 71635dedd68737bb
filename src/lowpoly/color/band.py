"""Fast 40–60 % lightness-band face colors (Gai & Wang 2015, Sec. 4.6) in one compiled pass.

The same statistic as ``face_colors(mesh, image, "band")`` — the pixels whose centres fall in a face, sorted
by Oklab lightness, the ones between the 40 % and 60 % ranks averaged — computed without building Oklab
for every pixel or sorting the whole image: pixels are bucketed by face (a counting sort), only L is
computed (in float32, which is plenty to rank by), and each face's pixels are sorted on their own. About
2× faster than the NumPy path at 1 MP; colors agree with it to ~1e-4 (a near-tie in L may pick a
different, equally light pixel).

Examples
--------
>>> import numpy as np
>>> from lowpoly.mesh import Mesh
>>> m = Mesh([[0, 0], [4, 0], [4, 4], [0, 4]], [[0, 2, 1], [0, 3, 2]], 4, 4)
>>> img = np.zeros((4, 4, 3), np.float32); img[:, :2] = 1.0
>>> band_colors(m, img).round(2).tolist()
[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..render.raster import face_ids
from .space import _M1, _M2

_M1_F32 = np.ascontiguousarray(_M1, dtype=np.float32)
_L_ROW = np.ascontiguousarray(_M2[0], dtype=np.float32)


@njit(cache=True)
def _band(ids, pix, n_faces, lo_q, hi_q, m1, l_row):
    counts = np.zeros(n_faces, np.int64)
    for i in range(ids.shape[0]):
        if ids[i] >= 0:
            counts[ids[i]] += 1
    start = np.zeros(n_faces + 1, np.int64)
    for f in range(n_faces):
        start[f + 1] = start[f] + counts[f]
    fill = start[:-1].copy()
    order = np.empty(start[n_faces], np.int64)
    light = np.empty(start[n_faces], np.float32)  # float32 is plenty to rank by, and twice as fast
    lin = np.empty(3, np.float32)
    for i in range(ids.shape[0]):
        f = ids[i]
        if f < 0:
            continue
        for c in range(3):
            v = pix[i, c]
            if v <= np.float32(0.04045):
                lin[c] = v / np.float32(12.92)
            else:
                lin[c] = ((v + np.float32(0.055)) / np.float32(1.055)) ** np.float32(2.4)
        ll = np.float32(0.0)
        for k in range(3):
            ll += l_row[k] * np.cbrt(m1[k, 0] * lin[0] + m1[k, 1] * lin[1] + m1[k, 2] * lin[2])
        order[fill[f]] = i
        light[fill[f]] = ll
        fill[f] += 1
    out = np.zeros((n_faces, 3))
    for f in range(n_faces):
        n = counts[f]
        if n == 0:
            continue
        s0 = start[f]
        rank = np.argsort(light[s0 : s0 + n])
        lo = int(np.floor(lo_q * n))
        hi = max(int(np.ceil(hi_q * n)), lo + 1)
        for j in range(lo, hi):
            p = order[s0 + rank[j]]
            out[f, 0] += pix[p, 0]
            out[f, 1] += pix[p, 1]
            out[f, 2] += pix[p, 2]
        out[f] /= hi - lo
    return out, counts


def band_colors(mesh, image: np.ndarray, band: tuple[float, float] = (0.4, 0.6)) -> np.ndarray:
    """F×3 sRGB colors: the mean of each face's pixels between the `band` lightness quantiles.

    Faces that cover no pixel centre take the pixel under their centroid (as `face_colors` does)."""
    h, w = image.shape[:2]
    ids = face_ids(mesh, w, h).ravel()
    pix = np.ascontiguousarray(image.reshape(-1, 3), dtype=np.float32)
    out, counts = _band(ids, pix, mesh.n_faces, float(band[0]), float(band[1]), _M1_F32, _L_ROW)
    empty = np.flatnonzero(counts == 0)
    if len(empty):
        c = mesh.centroids[empty] * np.array([w / mesh.width, h / mesh.height])
        x = np.clip(c[:, 0].astype(int), 0, w - 1)
        y = np.clip(c[:, 1].astype(int), 0, h - 1)
        out[empty] = image[y, x]
    return np.clip(out, 0.0, 1.0)
