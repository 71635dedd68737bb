"""Regions of a color plan: the subject's parts and a few color clusters for the background, cleaned into
bold connected regions (no speckles), with small high-contrast features (eyes, highlights) kept on purpose.

Both work on an edge-preserving smoothed Oklab copy (mean-shift filtering), separately inside and outside the
subject mask, so the background never borrows the subject's colors. The subject is split into *parts* that
follow its own edges (`parts.subject_parts`: superpixels merged across weak edges, so a shaded side stays
with its lit side); the background is clustered by k-means, and clusters that are not clearly different
scenery merge (one wall in light and shadow is one region). Cleaning is a majority
(mode) filter at the scale of a face, then merging every connected piece under the minimum area into the
neighbour it shares the longest border with — unless it is a *feature*: compact and clearly darker or
lighter than everything around it.

Examples
--------
>>> import numpy as np
>>> img = np.full((64, 64, 3), 0.9, np.float32); img[16:48, 16:48] = [0.2, 0.3, 0.8]
>>> mask = np.zeros((64, 64), bool); mask[16:48, 16:48] = True
>>> labels, means, is_bg = segment(img, mask, k_subject=2, k_background=1, min_area=20)
>>> int(labels[2, 2]) != int(labels[32, 32]), bool(is_bg[labels[2, 2]]), bool(is_bg[labels[32, 32]])
(True, True, False)
"""

from __future__ import annotations

import cv2
import numpy as np

from ..color.space import srgb_to_oklab
from .parts import MOST_PARTS, STRONG_EDGE, subject_parts

BACKGROUND_SPLIT = 0.15  # Oklab distance between two background clusters that keeps them apart
FEATURE_CONTRAST = 0.12  # Oklab lightness step that makes a small piece a feature worth keeping
MODE_RADIUS = 0.35  # the majority filter's radius, in units of the smallest region's side


def smooth(image: np.ndarray, spatial: float = 8.0, color: float = 20.0) -> np.ndarray:
    """Edge-preserving smoothing of an sRGB float image — OpenCV mean-shift filtering, then a bilateral
    pass that flattens what texture is left (seeds on a bun, fur) — returned in Oklab."""
    u8 = (np.clip(image, 0, 1) * 255 + 0.5).astype(np.uint8)
    out = cv2.pyrMeanShiftFiltering(np.ascontiguousarray(u8[..., ::-1]), spatial, color)[..., ::-1]
    out = cv2.bilateralFilter(out.astype(np.float32) / 255.0, 9, 0.12, spatial)
    return srgb_to_oklab(np.clip(out, 0, 1).astype(np.float64))


def _kmeans(x: np.ndarray, k: int, seed: int, sample: int = 6000) -> tuple[np.ndarray, np.ndarray]:
    """(labels, centers) of k-means on rows of x (OpenCV, seeded, on a subsample then assigned)."""
    k = max(1, min(k, len(np.unique(np.round(x, 3), axis=0))))
    rng = np.random.default_rng(seed)
    pick = x if len(x) <= sample else x[rng.choice(len(x), sample, replace=False)]
    cv2.setRNGSeed(int(seed))
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
    _, _, centers = cv2.kmeans(pick.astype(np.float32), k, None, crit, 4, cv2.KMEANS_PP_CENTERS)
    centers = centers.astype(np.float64)
    lab = np.argmin(((x[:, None, :] - centers[None]) ** 2).sum(-1), axis=1)
    return lab, centers


def _calm(x: np.ndarray, labels: np.ndarray, centers: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge background clusters that are not clearly different scenery (one wall in light and shadow is
    one region; sky and ice, or a branch across a wall, are two): the closest pair of centers merges while
    it is nearer than `BACKGROUND_SPLIT`, and clusters under 2 % of the background join their nearest."""
    labels = labels.copy()
    while len(centers) > 1:
        share = np.bincount(labels, minlength=len(centers)) / len(labels)
        d = np.linalg.norm(centers[:, None] - centers[None], axis=2) + np.eye(len(centers)) * 9
        i, j = np.unravel_index(np.argmin(d), d.shape)
        tiny = int(np.argmin(share))
        if share[tiny] < 0.02:
            i, j = tiny, int(np.argmin(d[tiny]))
        elif d[i, j] >= BACKGROUND_SPLIT:
            break
        labels[labels == i] = j
        keep = np.arange(len(centers)) != i
        remap = np.cumsum(keep) - 1
        labels = remap[labels]
        centers = np.stack([x[labels == c].mean(axis=0) for c in range(keep.sum())])
    return labels, centers


def mode_filter(labels: np.ndarray, n: int, radius: int, allowed: np.ndarray | None = None) -> np.ndarray:
    """Each pixel takes the most frequent label in its (2r+1)² window (ties: the lower label); with
    `allowed` (n, H, W) bool, only among the labels allowed there."""
    if radius < 1:
        return labels
    size = 2 * radius + 1
    votes = np.stack([cv2.blur((labels == i).astype(np.float32), (size, size)) for i in range(n)])
    if allowed is not None:
        votes = np.where(allowed, votes, -1.0)
    return np.argmax(votes, axis=0)


def _neighbour_counts(piece: np.ndarray, labels: np.ndarray, n: int) -> np.ndarray:
    ring = cv2.dilate(piece.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool) & ~piece
    return np.bincount(labels[ring], minlength=n)


def merge_small(
    labels: np.ndarray, lightness: np.ndarray, n: int, min_area: float, keep_features: bool = True
) -> np.ndarray:
    """Merge every connected piece smaller than `min_area` pixels into its longest-bordering neighbour
    label, except compact features at least `FEATURE_CONTRAST` darker or lighter than their surround."""
    labels = labels.copy()
    for _ in range(3):  # merging can leave a new small piece next to another: a few passes settle it
        changed = False
        for i in range(n):
            count, comp, stats, _ = cv2.connectedComponentsWithStats((labels == i).astype(np.uint8), 8)
            for c in np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] < min_area) + 1:
                x, y, w, h, area = stats[c]
                x0, y0 = max(0, x - 2), max(0, y - 2)
                x1, y1 = min(labels.shape[1], x + w + 2), min(labels.shape[0], y + h + 2)
                piece = comp[y0:y1, x0:x1] == c
                around = _neighbour_counts(piece, labels[y0:y1, x0:x1], n)
                if around.sum() == 0:
                    continue
                if keep_features and area >= 0.15 * min_area and area >= 0.35 * w * h:
                    ring_l = lightness[y0:y1, x0:x1][
                        cv2.dilate(piece.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool) & ~piece
                    ]
                    step = abs(float(np.median(lightness[y0:y1, x0:x1][piece])) - float(np.median(ring_l)))
                    if step >= FEATURE_CONTRAST:
                        continue
                labels[y0:y1, x0:x1][piece] = int(np.argmax(around))
                changed = True
        if not changed:
            break
    return labels


def segment(
    image: np.ndarray,
    subject: np.ndarray,
    k_subject: int,
    k_background: int,
    min_area: float,
    seed: int = 0,
    lab: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cluster labels (H, W), their mean Oklab colors (K, 3) and which are background (K,) bool.

    `subject` is the (H, W) bool subject mask; `min_area` the smallest region in pixels."""
    lab = smooth(image) if lab is None else lab
    flat = lab.reshape(-1, 3)
    fg = subject.ravel()
    labels = np.zeros(len(flat), np.int64)
    parts = []
    for inside, k in ((False, k_background), (True, k_subject)):
        sel = fg == inside
        if not sel.any():
            continue
        x = flat[sel]
        if inside:  # the subject's parts follow its own edges; the background is a few color clusters
            lab_k = subject_parts(lab, subject, k, min_area, most=MOST_PARTS * k, strong=STRONG_EDGE)[subject]
            centers = np.stack([x[lab_k == c].mean(axis=0) for c in range(int(lab_k.max()) + 1)])
        else:
            lab_k, centers = _calm(x, *_kmeans(x, k, seed))
        labels[sel] = lab_k + sum(len(c) for c, _ in parts)
        parts.append((centers, inside))
    n = sum(len(c) for c, _ in parts)
    is_bg = np.concatenate([np.full(len(c), not inside) for c, inside in parts])
    labels = labels.reshape(subject.shape)
    radius = max(1, int(round(MODE_RADIUS * np.sqrt(min_area))))
    # each side votes among its own labels: the smoothing must not round off the silhouette (ears, a beak)
    labels = mode_filter(labels, n, radius, allowed=subject[None] != is_bg[:, None, None])
    labels = merge_small(labels, lab[..., 0], n, min_area)
    counts = np.bincount(labels.ravel(), minlength=n)
    means = (
        np.stack([np.bincount(labels.ravel(), flat[:, c], n) for c in range(3)], 1)
        / np.maximum(counts, 1)[:, None]
    )
    return labels, means, is_bg
