"""Rank the superpixel candidates once by adaptive thinning, then build a mesh for any K (or exact F) fast.

`rank` runs Sec. 3 of the paper: SLIC junction candidates (`lowpoly.sampling.superpixels`), the Delaunay
triangulation of all M of them, then greedy removal of the point whose removal costs least (Eq. 2), with
only its neighbours re-evaluated (`lowpoly.thinning.kernel`). The removal order reversed is the order of
importance. `Ranking.mesh` is the interactive part (Sec. 4–5): the Delaunay triangulation of the K most
important points, face colors, the lightness contrast of Eq. 3–4 and the weight map.

The cost of a removal is the increase of the approximation error Σ|M_x − I_x| (Eq. 1) over the hole, each
face colored with the 40–60 % lightness-band mean (``criterion="increment"``, the anticipated error of
adaptive thinning, Demaret et al. 2005), or the paper's Eq. 2 read literally: the error of the
re-triangulated hole alone (``criterion="local"``).

Examples
--------
>>> import numpy as np
>>> from lowpoly.image import load_image
>>> r = rank(load_image("example:astronaut")[::4, ::4], n_superpixels=300)
>>> m = r.mesh(60, contrast=5.0)
>>> m.n_vertices, m.is_valid()
(60, True)
>>> r.mesh(faces=101).n_faces
101
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._check import check_image
from ..color.contrast import enhance_contrast
from ..color.faces import apply_palette
from ..errors import InputError, MeshError
from ..mesh import Mesh
from ..sampling.superpixels import superpixel_junctions
from ..triangulate import delaunay
from . import kernel

CRITERIA = ("increment", "local")
WEIGHT_MODES = ("keep", "scale")


def _levels(image: np.ndarray, min_pixels: float):
    """Image levels for the error: full resolution, then every 2nd, 4th, … pixel, and the vertex counts at
    which the thinning moves to each (when the mean triangle would still hold `min_pixels` samples there)."""
    h, w = image.shape[:2]
    flat = np.ascontiguousarray(image.reshape(-1, 3), dtype=np.float32)
    light = kernel.lightness_u8(flat)
    imgs, lights, offsets, widths, heights, scales, switch = [flat], [light], [0], [w], [h], [1.0], [np.inf]
    s = 2
    while min_pixels > 0 and min(w, h) // s >= 8:
        sub = image[s // 2 :: s, s // 2 :: s]
        fl = np.ascontiguousarray(sub.reshape(-1, 3), dtype=np.float32)
        offsets.append(offsets[-1] + widths[-1] * heights[-1])
        imgs.append(fl)
        lights.append(kernel.lightness_u8(fl))
        widths.append(sub.shape[1])
        heights.append(sub.shape[0])
        scales.append(float(s))
        switch.append(w * h / (2.0 * s * s * min_pixels))
        s *= 2
    return (
        np.concatenate(imgs),
        np.concatenate(lights),
        np.array(offsets, np.int64),
        np.array(widths, np.int64),
        np.array(heights, np.int64),
        np.array(scales),
        np.array(switch),
        flat,
        light,
    )


def load_weights(weights, width: int, height: int) -> np.ndarray:
    """A weight map as an (height, width) float array in [0, 1]: from an array of any size (resized) or an
    image file (its gray level; white = 1 = painted)."""
    import cv2

    from ..image import load_image

    if isinstance(weights, np.ndarray):
        w = np.asarray(weights, dtype=np.float64)
        if w.ndim == 3:
            w = w[:, :, :3].mean(axis=2)
        if w.ndim != 2 or min(w.shape) < 1:
            raise InputError(f"the weight map must be an (H, W) array, got shape {np.shape(weights)}")
        if not np.all(np.isfinite(w)):
            raise InputError("the weight map contains NaN or infinite values")
        if w.max() > 1.0:
            w = w / (255.0 if w.max() <= 255 else w.max())
    else:
        w = load_image(weights).astype(np.float64).mean(axis=2)
    if w.shape != (height, width):
        w = cv2.resize(w, (width, height), interpolation=cv2.INTER_LINEAR)
    return np.clip(w, 0.0, 1.0)


def _vertex_weights(points: np.ndarray, weights: np.ndarray) -> np.ndarray:
    h, w = weights.shape
    x = np.clip(np.floor(points[:, 0]).astype(int), 0, w - 1)
    y = np.clip(np.floor(points[:, 1]).astype(int), 0, h - 1)
    return weights[y, x]


@dataclass
class Ranking:
    """Candidates ranked by importance; `mesh(k)` builds a low poly for any vertex count in milliseconds.

    Attributes
    ----------
    points : (M, 2) candidate vertices (pixel coordinates; the 4 corners are points[:4]).
    order : (M,) candidate indices, most important first (corners and unremovable points lead).
    costs : (M,) each candidate's removal cost when it was removed (inf for those never removed).
    image : the (H, W, 3) image the ranking was made on (its colors fill the faces).
    """

    points: np.ndarray
    order: np.ndarray
    costs: np.ndarray
    image: np.ndarray
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        h, w = self.image.shape[:2]
        self.width, self.height = w, h
        p = self.points
        self.is_border = (p[:, 0] == 0) | (p[:, 0] == w) | (p[:, 1] == 0) | (p[:, 1] == h)
        self.is_corner = ((p[:, 0] == 0) | (p[:, 0] == w)) & ((p[:, 1] == 0) | (p[:, 1] == h))
        self._flat = np.ascontiguousarray(self.image.reshape(-1, 3), dtype=np.float32)
        self._light = kernel.lightness_u8(self._flat)

    @property
    def n_candidates(self) -> int:
        return len(self.points)

    def max_faces(self) -> int:
        """The most faces a mesh of these candidates can have (all of them used)."""
        return 2 * len(self.points) - int(self.is_border.sum()) - 2

    # -- which points ------------------------------------------------------------------------------------
    def priority(self, weights=None, weight_mode: str = "keep", gain: float = 4.0) -> np.ndarray:
        """Candidate indices in the order they enter a mesh: corners first, then by importance, with the
        weight map applied (Sec. 5).

        ``weight_mode="keep"``: every candidate where the weight is ≥ 0.5 comes before all others (the
        paper's "keep all the sampled vertices in this area"). ``"scale"``: a candidate's importance (one
        over its rank) is multiplied by 1 + gain·weight, a softer emphasis."""
        if weight_mode not in WEIGHT_MODES:
            raise InputError(f"unknown weight mode {weight_mode!r}: use one of {', '.join(WEIGHT_MODES)}")
        order = self.order
        if weights is None:
            key = np.arange(len(order), dtype=np.float64)
        else:
            wv = _vertex_weights(self.points[order], load_weights(weights, self.width, self.height))
            pos = np.arange(len(order), dtype=np.float64)
            if weight_mode == "keep":
                key = pos - len(order) * (wv >= 0.5)
            else:
                key = (pos + 1.0) / (1.0 + float(gain) * wv)
        key = np.where(self.is_corner[order], -np.inf, key)
        return order[np.argsort(key, kind="stable")]

    def select(
        self,
        k: int | None = None,
        faces: int | None = None,
        weights=None,
        weight_mode: str = "keep",
        gain: float = 4.0,
    ) -> np.ndarray:
        """Vertex positions of the mesh with `k` vertices (corners included), or with exactly `faces` faces.

        With h of the n points on the border a Delaunay triangulation of the rectangle has F = 2n − h − 2
        faces, so adding a point adds 2 faces (inside) or 1 (on the border). F is reached by taking points
        in priority order and, where the next inside point would overshoot by one, the next border point
        instead (or, when no border candidate is left, the midpoint of the longest border gap)."""
        pri = self.priority(weights, weight_mode, gain)
        if (k is None) == (faces is None):
            raise InputError("give either a vertex count (`points` K) or a face count (`faces` F), not both")
        if k is not None:
            if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 4 <= k <= len(pri):
                raise InputError(
                    f"`points` must be a whole number from 4 to {len(pri)} (the candidates found), "
                    f"got {k!r}; raise `n_superpixels` for more"
                )
            return self.points[pri[:k]]
        top = self.max_faces()
        if isinstance(faces, bool) or not isinstance(faces, int | np.integer) or not 2 <= faces <= top:
            raise InputError(
                f"`faces` must be a whole number from 2 to {top} for this image's {len(pri)} "
                f"candidates, got {faces!r}; raise `n_superpixels` for more"
            )
        border = self.is_border[pri]
        f = 2 * np.arange(1, len(pri) + 1) - np.cumsum(border) - 2
        n = int(np.searchsorted(f, faces))  # first prefix length − 1 with f ≥ faces
        if f[n] == faces:
            return self.points[pri[: n + 1]]
        chosen = self.points[pri[:n]]  # f = faces − 1 here; one more border point makes it exact
        rest = np.flatnonzero(border[n:])
        if len(rest):
            return np.concatenate([chosen, self.points[pri[n + rest[0]]][None]])
        return np.concatenate([chosen, _border_midpoint(chosen, self.width, self.height)[None]])

    # -- the mesh ----------------------------------------------------------------------------------------
    def mesh(
        self,
        k: int | None = None,
        *,
        faces: int | None = None,
        contrast: float = 0.0,
        weights=None,
        weight_mode: str = "keep",
        gain: float = 4.0,
        stat: str = "band",
        palette=None,
        colors: str = "argmax",
        check: bool = True,
    ) -> Mesh:
        """The colored low poly of the `k` most important candidates (or exactly `faces` faces).

        Parameters
        ----------
        k : int
            Vertex count, corners included (4 … M).
        faces : int
            Exact face count instead of `k`.
        contrast : float
            L_min of Eq. 3: the least CIELAB lightness difference wanted between adjacent faces (0: off).
        weights : (H, W) array or image path, optional
            Weight map of Sec. 5 (1 = painted); see `priority` for `weight_mode` and `gain`.
        stat : 'band' | 'mean'
            Face color: the 40–60 % lightness-band mean (the paper, after Gai & Wang) or the plain mean.
        palette, colors
            Palette mapping after the contrast (`lowpoly.color.faces.apply_palette`).
        check : bool
            Validate the mesh (`Mesh.validate`) and its face count.
        """
        if stat not in ("band", "mean"):
            raise InputError(f"unknown color statistic {stat!r}: use band or mean")
        if not np.isfinite(contrast) or contrast < 0:
            raise InputError(f"`contrast` must be a lightness difference >= 0 (e.g. 8), got {contrast!r}")
        pts = self.select(k, faces, weights, weight_mode, gain)
        tri = delaunay(pts)
        cols, _ = kernel.face_colors_errors(
            np.ascontiguousarray(pts[:, 0]),
            np.ascontiguousarray(pts[:, 1]),
            tri,
            self._flat,
            self._light,
            self.width,
            self.height,
            stat == "band",
        )
        if contrast > 0:
            cols = enhance_contrast(cols, _adjacent_faces(tri, len(pts)), contrast)
        cols, idx = apply_palette(np.clip(cols, 0, 1), palette, colors)
        out = Mesh(
            pts,
            tri,
            self.width,
            self.height,
            cols,
            palette if idx is not None else None,
            idx,
            meta={"vertices": len(pts), "contrast": contrast},
        )
        if check:
            out.validate()
            want = (
                faces
                if faces is not None
                else 2 * len(pts) - int(_on_border(pts, self.width, self.height).sum()) - 2
            )
            if out.n_faces != want:
                raise MeshError([f"thinning mesh has {out.n_faces} faces, {want} expected"])
        return out


def _adjacent_faces(tri: np.ndarray, n_vertices: int) -> np.ndarray:
    """K×2 pairs of faces sharing an edge (a sort of integer edge keys; faster than `geometry.face_adjacency`
    for the interactive path)."""
    a = tri.ravel()
    b = np.roll(tri, -1, axis=1).ravel()
    key = np.minimum(a, b) * n_vertices + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = np.flatnonzero(ks[1:] == ks[:-1])
    return np.stack([order[same] // 3, order[same + 1] // 3], axis=1)


def _on_border(p: np.ndarray, w: float, h: float) -> np.ndarray:
    return (p[:, 0] == 0) | (p[:, 0] == w) | (p[:, 1] == 0) | (p[:, 1] == h)


def _border_midpoint(points: np.ndarray, w: float, h: float) -> np.ndarray:
    """Midpoint of the longest gap between consecutive border points (a new border vertex)."""
    p = points[_on_border(points, w, h)]
    # position along the perimeter, clockwise from (0, 0)
    t = np.where(
        p[:, 1] == 0,
        p[:, 0],
        np.where(
            p[:, 0] == w, w + p[:, 1], np.where(p[:, 1] == h, 2 * w + h - p[:, 0], 2 * (w + h) - p[:, 1])
        ),
    )
    t = np.unique(np.mod(t, 2 * (w + h)))
    gaps = np.diff(np.concatenate([t, [t[0] + 2 * (w + h)]]))
    i = int(np.argmax(gaps))
    m = np.mod(t[i] + gaps[i] / 2, 2 * (w + h))
    m = np.round(m * 2) / 2
    if m < w:
        return np.array([m, 0.0])
    if m < w + h:
        return np.array([w, m - w])
    if m < 2 * w + h:
        return np.array([2 * w + h - m, h])
    return np.array([0.0, 2 * (w + h) - m])


def rank(
    image: np.ndarray,
    n_superpixels: int = 3000,
    merge: float = 2.0,
    criterion: str = "increment",
    stat: str = "band",
    weights=None,
    gain: float = 4.0,
    min_pixels: float = 128.0,
    points: np.ndarray | None = None,
) -> Ranking:
    """Rank vertex candidates by adaptive thinning (Sec. 3).

    Parameters
    ----------
    image : (H, W, 3) float sRGB array
    n_superpixels : int
        SLIC superpixels whose junctions are the candidates (N_init; 3000 in the paper).
    merge : float
        Junctions closer than this many pixels are merged.
    criterion : 'increment' | 'local'
        Removal cost: the error increase over the hole (default), or the hole's error after removal
        (Eq. 2 literally).
    stat : 'band' | 'mean'
        Face color inside the error: the 40–60 % lightness band (the paper) or the mean.
    weights : (H, W) array or image path, optional
        Scales each candidate's removal cost by 1 + gain·weight, so painted regions keep more vertices
        in every mesh (the rank-time form of Sec. 5; `Ranking.mesh` has the instant forms).
    min_pixels : float
        Once the mean triangle covers this many samples of a coarser level (every 2nd, 4th, … pixel),
        errors are measured there; 0 measures every pixel to the end (slower, barely different).
    points : (M, 2) array, optional
        Candidates to use instead of the superpixel junctions; must contain the four corners.
    """
    image = check_image(image)
    h, w = image.shape[:2]
    if criterion not in CRITERIA:
        raise InputError(f"unknown criterion {criterion!r}: use one of {', '.join(CRITERIA)}")
    if stat not in ("band", "mean"):
        raise InputError(f"unknown color statistic {stat!r}: use band or mean")
    if (
        isinstance(n_superpixels, bool)
        or not isinstance(n_superpixels, int | np.integer)
        or n_superpixels < 4
    ):
        raise InputError(f"`n_superpixels` must be a whole number >= 4, got {n_superpixels!r}")
    pts = (
        superpixel_junctions(image, int(n_superpixels), merge)
        if points is None
        else np.asarray(points, float)
    )
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], float)
    if points is not None:
        if pts.ndim != 2 or pts.shape[1] != 2 or not all((pts == c).all(axis=1).any() for c in corners):
            raise InputError("candidate points must be an (M, 2) array that contains the four image corners")
    on_b = _on_border(pts, w, h)
    is_corner = ((pts[:, 0] == 0) | (pts[:, 0] == w)) & ((pts[:, 1] == 0) | (pts[:, 1] == h))
    vweight = np.ones(len(pts))
    if weights is not None:
        vweight = 1.0 + float(gain) * _vertex_weights(pts, load_weights(weights, w, h))
    faces = delaunay(pts)
    degree = int(np.bincount(faces.ravel(), minlength=len(pts)).max())
    if degree > kernel.CAP:
        raise InputError(
            f"a candidate point has {degree} neighbours (at most {kernel.CAP}): spread the candidate "
            "points more evenly"
        )
    imgs, lights, offs, ws, hs, scales, switch, _, _ = _levels(image, min_pixels)
    removed, costs = kernel.thin(
        np.ascontiguousarray(pts[:, 0]),
        np.ascontiguousarray(pts[:, 1]),
        faces,
        on_b,
        is_corner,
        vweight,
        imgs,
        lights,
        offs,
        ws,
        hs,
        scales,
        switch,
        stat == "band",
        criterion == "increment",
    )
    kept = np.setdiff1d(np.arange(len(pts)), removed)
    kept = np.concatenate([kept[is_corner[kept]], kept[~is_corner[kept]]])
    order = np.concatenate([kept, removed[::-1]])
    all_costs = np.full(len(pts), np.inf)
    all_costs[removed] = costs
    return Ranking(
        pts,
        order,
        all_costs,
        image,
        meta={"n_superpixels": n_superpixels, "criterion": criterion, "stat": stat},
    )
