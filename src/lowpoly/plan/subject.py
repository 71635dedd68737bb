"""Subject estimate: where the picture's subject is, as a soft (H, W) map in [0, 1] and a binary mask.

Saliency by boundary connectivity (Zhu, Liang, Wei & Sun 2014): a superpixel is background when it is
well connected to the image border through similar colors (large boundary length relative to the area of
its color-geodesic neighbourhood); the saliency is then a least-squares smoothing of background-weighted
contrast. The saliency seeds GrabCut (Rother et al. 2004), whose color models give a crisp silhouette.
A user mask (white = subject, black = background, gray = decide) overrides the estimate where it is sure.

References
----------
W. Zhu, S. Liang, Y. Wei, J. Sun, "Saliency Optimization from Robust Background Detection", CVPR 2014.
C. Rother, V. Kolmogorov, A. Blake, "GrabCut: interactive foreground extraction", SIGGRAPH 2004.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> img = 0.6 + 0.05 * rng.random((96, 96, 3)).astype(np.float32)
>>> yy, xx = np.mgrid[:96, :96]
>>> img[(yy - 48) ** 2 + (xx - 48) ** 2 < 20 ** 2] = [0.8, 0.1, 0.1]
>>> mask = estimate_subject(img, seed=0).mask
>>> bool(mask[48, 48]), bool(mask[5, 5])
(True, False)
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ..color.space import srgb_to_oklab

SIGMA_COLOR = 0.10  # Oklab distance at which two superpixels stop looking alike (the paper's 10 CIELAB units)
SIGMA_BNDCON = 1.0
SIGMA_SPACE = 0.25  # as a fraction of the image diagonal
REFINE_SIZE = 512  # the silhouette is redrawn at this working size (longer side)
BAND = 0.03  # how far (of the longer side) the redrawn silhouette may move from the coarse one


@dataclass(frozen=True)
class Subject:
    """`saliency` (H, W) in [0, 1]; `mask` (H, W) bool, the subject; `confidence` how clearly they part."""

    saliency: np.ndarray
    mask: np.ndarray
    confidence: float


def _superpixels(lab: np.ndarray, n: int, seed: int) -> np.ndarray:
    from skimage.segmentation import slic

    return slic(
        lab,
        n_segments=n,
        compactness=10.0,
        start_label=0,
        channel_axis=-1,
        convert2lab=False,
        enforce_connectivity=True,
    )


def _adjacency(seg: np.ndarray, n: int) -> np.ndarray:
    """(E, 2) pairs of 4-connected neighbouring superpixels."""
    pairs = np.concatenate(
        [
            np.stack([seg[:, 1:].ravel(), seg[:, :-1].ravel()], 1),
            np.stack([seg[1:, :].ravel(), seg[:-1, :].ravel()], 1),
        ]
    )
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    pairs = np.sort(pairs, axis=1)
    return np.unique(pairs, axis=0)


def boundary_saliency(image: np.ndarray, n_superpixels: int = 300, seed: int = 0) -> np.ndarray:
    """Saliency (H, W) in [0, 1] by boundary connectivity and background-weighted contrast (Zhu et al.)."""
    h, w = image.shape[:2]
    lab = srgb_to_oklab(image.astype(np.float64))
    # SLIC's compactness is in CIELAB-like units: scale Oklab to that range for segmentation only
    seg = _superpixels(lab * np.array([100.0, 250.0, 250.0]), n_superpixels, seed)
    n = int(seg.max()) + 1
    counts = np.bincount(seg.ravel(), minlength=n).astype(np.float64)
    mean = np.stack([np.bincount(seg.ravel(), lab[..., k].ravel(), n) for k in range(3)], 1) / counts[:, None]
    yy, xx = np.mgrid[:h, :w]
    diag = float(np.hypot(h, w))
    pos = np.stack([np.bincount(seg.ravel(), xx.ravel(), n), np.bincount(seg.ravel(), yy.ravel(), n)], 1)
    pos = pos / counts[:, None] / diag
    border = np.zeros(n, bool)
    border[np.unique(np.concatenate([seg[0], seg[-1], seg[:, 0], seg[:, -1]]))] = True
    pairs = _adjacency(seg, n)
    d_app = np.linalg.norm(mean[pairs[:, 0]] - mean[pairs[:, 1]], axis=1)
    graph = coo_matrix((d_app + 1e-6, (pairs[:, 0], pairs[:, 1])), shape=(n, n)).tocsr()
    geo = dijkstra(graph, directed=False)
    sim = np.exp(-(geo**2) / (2 * SIGMA_COLOR**2))
    area = sim.sum(axis=1)
    length = sim[:, border].sum(axis=1)
    bndcon = length / np.sqrt(area)
    w_bg = 1.0 - np.exp(-(bndcon**2) / (2 * SIGMA_BNDCON**2))
    d_all = np.linalg.norm(mean[:, None] - mean[None], axis=2)
    d_spa2 = ((pos[:, None] - pos[None]) ** 2).sum(axis=2)
    w_spa = np.exp(-d_spa2 / (2 * SIGMA_SPACE**2))
    ctr = (d_all * w_spa * w_bg[None]).sum(axis=1)
    w_fg = ctr / max(ctr.max(), 1e-12)
    # saliency optimization (Eq. 7): min Σ w_bg s² + Σ w_fg (s − 1)² + Σ w_ij (s_i − s_j)²
    w_ij = np.exp(-(d_app**2) / (2 * SIGMA_COLOR**2)) + 0.1
    lap = coo_matrix(
        (
            np.concatenate([-w_ij, -w_ij]),
            (np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]])),
        ),
        shape=(n, n),
    ).toarray()
    lap[np.diag_indices(n)] = -lap.sum(axis=1)
    a = np.diag(w_bg + w_fg) + lap
    s = np.linalg.solve(a, w_fg)
    s = (s - s.min()) / max(s.max() - s.min(), 1e-12)
    return s[seg].astype(np.float32)


def working_size(w: int, h: int, size: int) -> tuple[int, int]:
    """(width, height) of a copy whose longer side is at most `size` pixels (at least 8 each)."""
    s = min(1.0, size / max(h, w))
    return max(8, int(round(w * s))), max(8, int(round(h * s)))


def _impose(gc: np.ndarray, prior: np.ndarray | None) -> None:
    """The user's mask over a GrabCut label image, in place: white and black are sure, gray is left open."""
    if prior is not None:
        gc[prior >= 0.75] = cv2.GC_FGD
        gc[prior <= 0.25] = cv2.GC_BGD


def _cut(image: np.ndarray, gc: np.ndarray, passes: int, seed: int) -> np.ndarray:
    """GrabCut of an sRGB float image from the label image `gc` (seeded): the subject as (H, W) bool."""
    u8 = (np.clip(image, 0, 1) * 255).astype(np.uint8)
    cv2.setRNGSeed(int(seed))
    bgd, fgd = np.zeros((1, 65)), np.zeros((1, 65))
    cv2.grabCut(u8[..., ::-1].copy(), gc, None, bgd, fgd, passes, cv2.GC_INIT_WITH_MASK)
    return (gc == cv2.GC_FGD) | (gc == cv2.GC_PR_FGD)


def _grabcut(image: np.ndarray, saliency: np.ndarray, prior: np.ndarray | None, seed: int) -> np.ndarray:
    gc = np.full(saliency.shape, cv2.GC_PR_BGD, np.uint8)
    gc[saliency > 0.5] = cv2.GC_PR_FGD
    gc[saliency < 0.1] = cv2.GC_BGD
    gc[saliency > 0.9] = cv2.GC_FGD
    _impose(gc, prior)
    if (
        not ((gc == cv2.GC_FGD) | (gc == cv2.GC_PR_FGD)).any()
        or not ((gc == cv2.GC_BGD) | (gc == cv2.GC_PR_BGD)).any()
    ):
        return gc == cv2.GC_FGD if prior is not None else saliency > 0.5
    return _cut(image, gc, 4, seed)


def _clean(mask: np.ndarray, min_fraction: float = 0.01) -> np.ndarray:
    """Drop specks: keep connected parts of at least `min_fraction` of the image (and the largest)."""
    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if n <= 1:
        return mask
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.zeros(n, bool)
    keep[1:] = areas >= max(min_fraction * mask.size, 1)
    keep[1 + int(np.argmax(areas))] = True
    return keep[lab]


def refine_silhouette(
    image: np.ndarray,
    mask: np.ndarray,
    prior: np.ndarray | None = None,
    size: int = REFINE_SIZE,
    seed: int = 0,
) -> np.ndarray:
    """The silhouette of a coarse subject `mask` redrawn along the photo's own edges, at up to `size` pixels.

    The coarse estimate is made on a small copy from blocky superpixel saliency, which rounds off what sticks
    out (ears, a beak's tip, handlebars). GrabCut, seeded with the coarse mask shrunk (sure subject) and grown
    (sure background) by `BAND` of the image, decides the band between by color at the finer scale. Returns
    (H', W') bool at the working size (the image's, when it is at most `size`)."""
    sw, sh = working_size(image.shape[1], image.shape[0], size)
    img = cv2.resize(image.astype(np.float32), (sw, sh), interpolation=cv2.INTER_AREA)
    m = cv2.resize(mask.astype(np.uint8), (sw, sh), interpolation=cv2.INTER_NEAREST)
    if not m.any() or m.all():
        return m.astype(bool)
    r = max(1, int(round(BAND * max(sw, sh))))
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    gc = np.where(m > 0, cv2.GC_PR_FGD, cv2.GC_PR_BGD).astype(np.uint8)
    gc[cv2.erode(m, disc) > 0] = cv2.GC_FGD
    gc[cv2.dilate(m, disc) == 0] = cv2.GC_BGD
    if prior is not None:
        _impose(gc, cv2.resize(np.asarray(prior, np.float32), (sw, sh), interpolation=cv2.INTER_NEAREST))
    if not (gc == cv2.GC_FGD).any() or not (gc == cv2.GC_BGD).any():
        return m.astype(bool)
    out = _cut(img, gc, 3, seed)
    # the silhouette moves, but no hole opens inside the figure (a dark eye patch like a dark background):
    # what left the subject stays out only where it joins the background
    _, comp = cv2.connectedComponents((~out).astype(np.uint8), connectivity=4)
    outside = np.unique(comp[(~out) & (m == 0)])
    return _clean(out | ~np.isin(comp, outside))


def estimate_subject(
    image: np.ndarray, subject: np.ndarray | None = None, size: int = 256, seed: int = 0
) -> Subject:
    """Estimate the subject of an (H, W, 3) sRGB image; `subject` (H, W) in [0, 1] is a user prior.

    Works on a copy whose longer side is `size` pixels and returns maps at the image's size."""
    h, w = image.shape[:2]
    sw, sh = working_size(w, h, size)
    small = cv2.resize(image.astype(np.float32), (sw, sh), interpolation=cv2.INTER_AREA)
    small = cv2.bilateralFilter(small, 7, 0.1, 5)
    sal = boundary_saliency(small, seed=seed)
    prior = None
    if subject is not None:
        prior = cv2.resize(np.asarray(subject, np.float32), (sw, sh), interpolation=cv2.INTER_NEAREST)
        sure = (prior >= 0.75) | (prior <= 0.25)
        sal = np.where(sure, (prior >= 0.75).astype(np.float32), sal)
    mask = _clean(_grabcut(small, sal, prior, seed))
    if prior is not None:
        mask = np.where(prior >= 0.75, True, np.where(prior <= 0.25, False, mask))
    inside = sal[mask].mean() if mask.any() else 0.0
    outside = sal[~mask].mean() if (~mask).any() else 0.0
    conf = float(np.clip(inside - outside, 0.0, 1.0))
    full_sal = cv2.resize(sal, (w, h), interpolation=cv2.INTER_LINEAR)
    full_mask = cv2.resize(mask.astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST).astype(bool)
    return Subject(full_sal, full_mask, conf)
