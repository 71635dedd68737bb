"""The color plan: what each part of the picture should become before any triangle is placed.

`color_plan` estimates the subject (`subject.py`), splits subject and background into a few bold color
regions (`regions.py`) and gives each region a palette color (`assign.py`) so that the subject stands out from
a calm background, neighbouring parts keep their contrast, the subject's lightness order is kept and hues are
kept where the palette has them. The plan is an image of exact palette colors; `alps` optimizes its mesh
towards it, and any method can color its faces from it (`Plan.face_index`).

`detail` in [0, 1] is the abstraction control: few large regions (0) to many small ones (1).

Examples
--------
>>> import numpy as np
>>> from lowpoly.color.palette import parse_palette
>>> rng = np.random.default_rng(0)
>>> img = (0.55 + 0.1 * rng.random((96, 96, 3))).astype(np.float32)
>>> yy, xx = np.mgrid[:96, :96]
>>> img[(yy - 48) ** 2 + (xx - 48) ** 2 < 22 ** 2] = [0.85, 0.35, 0.1]
>>> plan = color_plan(img, parse_palette("borkfest"), seed=0)
>>> plan.index.shape, int(plan.index[48, 48]) != int(plan.index[4, 4])
((96, 96), True)
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from .._check import check_seed
from ..color.palette import Palette
from ..errors import InputError
from ..options import DEFAULT_FACES

PLAN_SIZE = 256  # the plan is made at this working size (longer side) and scaled to the image
DETAIL = 0.5


@dataclass(frozen=True)
class Plan:
    """A color plan at the image's size: `index` (H, W) palette indices, `subject` (H, W) bool,
    `saliency` (H, W) in [0, 1], `features` (H, W) bool (small kept details), and the `palette`."""

    index: np.ndarray
    subject: np.ndarray
    saliency: np.ndarray
    features: np.ndarray
    palette: Palette

    @cached_property
    def rgb(self) -> np.ndarray:
        """(H, W, 3) float32 sRGB image of the plan's palette colors."""
        return self.palette.colors[self.index].astype(np.float32)

    @cached_property
    def boundaries(self) -> np.ndarray:
        """(H, W) bool: pixels where the plan's color changes to a 4-neighbour."""
        b = np.zeros(self.index.shape, bool)
        dx = self.index[:, 1:] != self.index[:, :-1]
        dy = self.index[1:, :] != self.index[:-1, :]
        b[:, 1:] |= dx
        b[:, :-1] |= dx
        b[1:, :] |= dy
        b[:-1, :] |= dy
        return b

    def density(
        self, floor: float = 0.15, subject: float = 0.45, edges: float = 0.4, features: float = 1.2
    ) -> np.ndarray:
        """Where the mesh should spend its faces: a `floor` everywhere, more on the subject, more along the
        plan's boundaries, most on the small kept features (so they get faces of their own). Mean 1."""
        h, w = self.index.shape
        sigma = max(1.0, 0.012 * max(h, w))
        near = cv2.GaussianBlur(self.boundaries.astype(np.float32), (0, 0), sigma)
        near = near / max(float(near.max()), 1e-9)
        feat = cv2.GaussianBlur(self.features.astype(np.float32), (0, 0), sigma)
        feat = feat / max(float(feat.max()), 1e-9)
        subj = cv2.GaussianBlur(self.subject.astype(np.float32), (0, 0), 2 * sigma)
        d = floor + subject * subj + edges * near + features * feat
        return (d / d.mean()).astype(np.float64)

    def on_features(self, mesh, share: float = 0.3) -> np.ndarray:
        """(F,) bool: faces of `mesh` (over the plan's left part when narrower) mostly on a kept feature."""
        return self._mostly(mesh, self.features, share, int(round(mesh.width)), int(round(mesh.height)))

    def face_subject(self, mesh) -> np.ndarray:
        """(F,) bool: faces of `mesh` (over the plan's left part when narrower) mostly on the subject."""
        return self._mostly(mesh, self.subject, 0.5, self.index.shape[1], self.index.shape[0])

    @staticmethod
    def _mostly(mesh, mask: np.ndarray, share: float, w: int, h: int) -> np.ndarray:
        """(F,) bool: faces of `mesh`, drawn at w × h, with more than `share` of their pixels in `mask`."""
        from ..render.raster import face_ids

        ids = face_ids(mesh, w, h).ravel()
        inside = mask[:h, :w].ravel()
        ok = ids >= 0
        total = np.bincount(ids[ok], minlength=mesh.n_faces)
        hit = np.bincount(ids[ok], weights=inside[ok], minlength=mesh.n_faces)
        return hit > share * np.maximum(total, 1)

    def finished_index(
        self, mesh, image: np.ndarray, index: np.ndarray | None = None, shading: bool = False
    ) -> np.ndarray:
        """(F,) the palette index of every face of `mesh` (over `image`, the plan's size) as the art shows it:
        `index` (default `face_index`, the plan's majority) with the background calmed (`calm_background`)
        and stray islands merged (`merge_islands`); the kept features are never changed. With `shading`, the
        subject is then shaded in facets (`shade`) and the islands that shading left merged again (judged
        blind, the flat version won 40 of 60 verdicts: docs/alps.md, eighth round)."""
        from .islands import calm_background, merge_islands
        from .shade import shade

        idx = self.face_index(mesh) if index is None else index
        feat, subj = self.on_features(mesh), self.face_subject(mesh)
        idx = calm_background(mesh, idx, subj, keep=feat)
        # islands merge on their own side of the silhouette: a handlebar's facets join the scooter's colors,
        # never the wall's, so thin parts of the subject keep their shape
        idx = merge_islands(mesh, idx, keep=feat, subject=subj)
        if not shading:
            return idx
        idx = shade(mesh, idx, image, self.palette.oklab, subj, keep=feat)
        return merge_islands(mesh, idx, keep=feat, subject=subj)

    def face_index(self, mesh) -> np.ndarray:
        """(F,) the plan's majority palette index over each face's pixels of `mesh` (same size as the plan)."""
        from ..render.raster import face_ids

        ids = face_ids(mesh, self.index.shape[1], self.index.shape[0])
        votes = np.zeros((mesh.n_faces, len(self.palette)), np.int64)
        np.add.at(votes, (ids.ravel(), self.index.ravel()), 1)
        empty = votes.sum(axis=1) == 0
        out = votes.argmax(axis=1)
        if empty.any():  # a face smaller than a pixel: the plan's color at its barycenter
            c = mesh.vertices[mesh.faces[empty]].mean(axis=1)
            xi = np.clip(c[:, 0].astype(int), 0, self.index.shape[1] - 1)
            yi = np.clip(c[:, 1].astype(int), 0, self.index.shape[0] - 1)
            out[empty] = self.index[yi, xi]
        return out


def save_plan(plan: Plan, path) -> None:
    """Write the plan's colors as a PNG (atomically: a failure leaves no file)."""
    from PIL import Image

    from ..export import atomic_path

    with atomic_path(path) as tmp:
        Image.fromarray((plan.rgb * 255 + 0.5).astype(np.uint8)).save(tmp, format="PNG")


def _detail(detail) -> float:
    if isinstance(detail, bool) or not isinstance(detail, int | float) or not 0.0 <= float(detail) <= 1.0:
        raise InputError(f"detail must be a number from 0 (bold, few regions) to 1 (many), got {detail!r}")
    return float(detail)


def _user_subject(subject, width: int, height: int) -> np.ndarray | None:
    """The user's subject mask as (H, W) float in [0, 1] (white = subject, black = background, gray = auto)."""
    if subject is None:
        return None
    from ..image import load_image, resize

    m = subject if isinstance(subject, np.ndarray) else load_image(subject)
    m = np.asarray(m, np.float32)
    if m.ndim == 3:
        m = m.mean(axis=2)
    if m.ndim != 2 or not np.isfinite(m).all() or m.min() < 0 or m.max() > 1:
        raise InputError("the subject mask must be a grayscale image (white = subject, black = background)")
    return np.clip(resize(m, width, height), 0.0, 1.0)


def _border_lengths(labels: np.ndarray, n: int) -> np.ndarray:
    a = np.concatenate([labels[:, 1:].ravel(), labels[1:, :].ravel()])
    b = np.concatenate([labels[:, :-1].ravel(), labels[:-1, :].ravel()])
    m = np.zeros((n, n))
    np.add.at(m, (a, b), 1.0)
    m = m + m.T
    m[np.diag_indices(n)] = 0
    return m


def _upsample_index(small: np.ndarray, n: int, width: int, height: int) -> np.ndarray:
    """Nearest labels look blocky when scaled up: interpolate each label's indicator and take the largest."""
    if small.shape == (height, width):
        return small
    best = np.zeros((height, width), np.float32)
    out = np.zeros((height, width), np.int64)
    for i in np.unique(small):
        up = cv2.resize((small == i).astype(np.float32), (width, height), interpolation=cv2.INTER_LINEAR)
        win = up > best
        out[win] = i
        best = np.maximum(best, up)
    return out


def color_plan(
    image: np.ndarray,
    palette: Palette,
    *,
    subject=None,
    detail: float = DETAIL,
    seed: int = 0,
    faces: int = DEFAULT_FACES,
) -> Plan:
    """The color plan of an (H, W, 3) sRGB image over `palette`.

    Parameters
    ----------
    subject : (H, W) array in [0, 1], image path or None
        The user's subject mask: white (1) subject, black (0) background, gray left to the estimate.
    detail : float in [0, 1]
        Few large regions (0) to many small ones (1).
    seed : int
        Same seed, same plan.
    faces : int
        The triangle budget the plan is for: its smallest region is about the size of a few faces.
    """
    from .assign import assign_colors
    from .regions import segment, smooth
    from .subject import estimate_subject, refine_silhouette, working_size

    seed = check_seed(seed)
    detail = _detail(detail)
    if not isinstance(palette, Palette):
        raise InputError("color_plan needs a Palette (lowpoly.color.palette.parse_palette)")
    h, w = image.shape[:2]
    prior = _user_subject(subject, w, h)
    sw, sh = working_size(w, h, PLAN_SIZE)
    small = cv2.resize(image.astype(np.float32), (sw, sh), interpolation=cv2.INTER_AREA)
    small_prior = None if prior is None else cv2.resize(prior, (sw, sh), interpolation=cv2.INTER_AREA)
    subj = estimate_subject(small, subject=small_prior, seed=seed)
    mask = refine_silhouette(image, subj.mask, prior, seed=seed)
    small_mask = cv2.resize(mask.astype(np.float32), (sw, sh), interpolation=cv2.INTER_AREA) >= 0.5
    k_subject = int(round(2 + 5 * detail))
    k_background = 1 + (len(palette) >= 4) + (detail >= 0.3 and len(palette) >= 6)
    face_area = sw * sh / max(int(faces), 1)
    min_area = face_area * (3.0 - 2.4 * detail)
    lab = smooth(small)
    labels, means, is_bg = segment(small, small_mask, k_subject, k_background, min_area, seed, lab=lab)
    n = len(means)
    area = np.bincount(labels.ravel(), minlength=n).astype(np.float64)
    lrange = tuple(np.percentile(lab[..., 0], [2, 98]))
    idx = assign_colors(
        means, area, _border_lengths(labels, n), is_bg, palette.oklab, seed=seed, lightness_range=lrange
    )
    pal_small = idx[labels]
    feat_small = _features(labels, lab[..., 0], n, min_area)
    index = _upsample_index(pal_small, len(palette), w, h)
    big = lambda a: cv2.resize(a.astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST).astype(bool)  # noqa: E731
    sal = cv2.resize(subj.saliency, (w, h), interpolation=cv2.INTER_LINEAR)
    return Plan(index, big(mask), sal, big(feat_small), palette)


def _features(labels: np.ndarray, lightness: np.ndarray, n: int, min_area: float) -> np.ndarray:
    """Pieces that survived cleaning although under the minimum area: the kept features."""
    out = np.zeros(labels.shape, bool)
    for i in range(n):
        count, comp, stats, _ = cv2.connectedComponentsWithStats((labels == i).astype(np.uint8), 8)
        small = np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] < min_area) + 1
        if len(small):
            out |= np.isin(comp, small)
    return out


__all__ = ["Plan", "color_plan", "save_plan", "DETAIL"]
