"""Per-face colors from an image: the mean, or the 40–60 % lightness band of Gai & Wang (2016, Sec. 4.6),
then optionally a palette: snapped (argmax, exact palette colors) or blended (softmax, convex mixes).

Examples
--------
>>> import numpy as np
>>> from lowpoly.mesh import Mesh
>>> m = Mesh([[0, 0], [4, 0], [4, 4], [0, 4]], [[0, 1, 2], [0, 2, 3]], 4, 4)
>>> img = np.zeros((4, 4, 3), np.float32); img[:, :2] = 1.0
>>> face_colors(m, img, "mean").round(2).tolist()
[[0.17, 0.17, 0.17], [0.7, 0.7, 0.7]]
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..render.raster import face_ids
from .palette import Palette
from .space import srgb_to_oklab

SOLVES = ("lsq", "mean")  # how method `fit` solves its final face colors: least squares or plain means

STATS = ("mean", "band")
MODES = ("argmax", "softmax", "mean")


def _centroid_samples(mesh, image: np.ndarray, which: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    c = mesh.centroids[which] * np.array([w / mesh.width, h / mesh.height])
    x = np.clip(c[:, 0].astype(int), 0, w - 1)
    y = np.clip(c[:, 1].astype(int), 0, h - 1)
    return image[y, x].astype(np.float64)


def face_colors(
    mesh, image: np.ndarray, stat: str = "mean", band: tuple[float, float] = (0.4, 0.6)
) -> np.ndarray:
    """F×3 sRGB colors of the image pixels whose centres fall in each face.

    ``stat="mean"`` averages them; ``stat="band"`` sorts them by lightness (Oklab L) and averages those
    between the `band` quantiles (40–60 % by default), which ignores outliers and edge pixels. Faces that
    cover no pixel centre take the pixel under their centroid."""
    if stat not in STATS:
        raise InputError(f"unknown color statistic {stat!r}: use one of {', '.join(STATS)}")
    h, w = image.shape[:2]
    ids = face_ids(mesh, w, h).ravel()
    keep = ids >= 0
    F = mesh.n_faces
    if stat == "mean":  # per channel, without a float64 copy of the whole image (144 MB a 12 MP photo)
        ids = ids if keep.all() else ids[keep]
        counts = np.bincount(ids, minlength=F).astype(np.float64)
        sums = np.empty((F, 3))
        for k in range(3):
            channel = image[:, :, k].ravel()
            sums[:, k] = np.bincount(ids, weights=channel if keep.all() else channel[keep], minlength=F)
        return means_from_sums(mesh, image, sums, counts)
    pix = image.reshape(-1, 3).astype(np.float64)
    ids, pix = ids[keep], pix[keep]
    if len(ids):
        L = srgb_to_oklab(pix)[:, 0]
        # one float key orders by face, then lightness (L in [0, 1]): several times faster than lexsort
        order = np.argsort(ids + 0.5 * np.clip(L, 0.0, 1.0))
        ids, pix = ids[order], pix[order]
        counts = np.bincount(ids, minlength=F)
        start = np.concatenate([[0], np.cumsum(counts)[:-1]])
        rank = np.arange(len(ids)) - start[ids]
        n = counts[ids]
        lo = np.floor(band[0] * n)
        hi = np.maximum(np.ceil(band[1] * n), lo + 1)  # at least the median pixel
        sel = (rank >= lo) & (rank < hi)
        ids, pix = ids[sel], pix[sel]
    counts = np.bincount(ids, minlength=F).astype(np.float64)
    sums = np.stack([np.bincount(ids, weights=pix[:, k], minlength=F) for k in range(3)], axis=1)
    return means_from_sums(mesh, image, sums, counts)


def means_from_sums(mesh, image, sums, counts) -> np.ndarray:
    """Per-face means from sums and counts; faces that cover no pixel centre take the pixel under their
    centroid."""
    out = sums / np.maximum(counts, 1)[:, None]
    empty = np.flatnonzero(counts == 0)
    if len(empty):
        out[empty] = _centroid_samples(mesh, image, empty)
    return np.clip(out, 0.0, 1.0)


def apply_palette(
    colors: np.ndarray, palette: Palette | None, mode: str = "argmax", temperature: float = 0.01
) -> tuple[np.ndarray, np.ndarray | None]:
    """Map face colors onto a palette: 'argmax' (exact nearest colors, with indices), 'softmax' (convex blend,
    index of the dominant color) or 'mean' (unchanged)."""
    if mode not in MODES:
        raise InputError(f"unknown color mode {mode!r}: use one of {', '.join(MODES)}")
    if palette is None or mode == "mean":
        return np.asarray(colors, float), None
    if mode == "argmax":
        return palette.snap(colors)
    w = palette.soft_weights(colors, temperature)
    return np.clip(w @ palette.colors, 0, 1), np.argmax(w, axis=1)


def color_mesh(
    mesh,
    image: np.ndarray,
    stat: str = "mean",
    palette: Palette | None = None,
    mode: str = "argmax",
    temperature: float = 0.01,
):
    """The mesh with face colors from `image` (see `face_colors`) mapped through `palette` (`apply_palette`)."""
    cols, idx = apply_palette(face_colors(mesh, image, stat), palette, mode, temperature)
    return mesh.replace(colors=cols, palette=palette if idx is not None else None, palette_index=idx)
