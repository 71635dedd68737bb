"""Palette colors for the plan's regions: a small labelling problem solved exactly enough by ICM restarts.

Each region (a color cluster) takes one palette color. The energy rewards
- fidelity: the region's color in a *matched* Oklab space — the image's lightness range stretched onto the
  palette's, its chroma scaled to the palette's — close to the palette color (hue counts, not lightness alone);
- kept lightness order: a region darker than another in the photo is not lighter in the plan;
- contrast where the photo has it: neighbouring regions keep at least their matched color difference, and the
  subject keeps a strong difference from the background it touches.
With at most a dozen regions and colors the energy is cheap; iterated conditional modes from the fidelity
optimum and from seeded random starts finds its minimum reliably.

Examples
--------
>>> import numpy as np
>>> pal = np.array([[0.2, 0.0, 0.0], [0.5, 0.1, 0.1], [0.9, 0.0, 0.0]])  # Oklab: dark, red, light
>>> means = np.array([[0.25, 0.0, 0.0], [0.85, 0.0, 0.0]])
>>> area = np.array([0.5, 0.5]); border = np.array([[0, 1.0], [1.0, 0]])
>>> assign_colors(means, area, border, np.array([True, False]), pal).tolist()
[0, 2]
"""

from __future__ import annotations

import numpy as np

HUE_WEIGHT = 4.0  # weights of the hue and chroma differences against the lightness difference (fidelity)
CHROMA_WEIGHT = 1.0
CHROMA_GAIN_WEIGHT = 4.0  # a palette color more colorful than the part costs more (gray fur stays gray)
BACKGROUND_FIDELITY = 0.3  # the background's fidelity weight: its color is chosen more for the subject's sake
STRETCH = 0.7  # how far the photo's lightness range is stretched onto the palette's (1 = all the way)
ORDER_WEIGHT = 4.0
CONTRAST_WEIGHT = 0.5
SUBJECT_CONTRAST = 0.22  # Oklab distance the subject keeps from the background it touches
PART_CONTRAST = 0.12  # the most contrast asked between two neighbouring parts (more is the photo's business)
ORDER_SLACK = 0.04  # lightness difference in the photo below which two regions have no order to keep
SHARED_WEIGHT = 2.0  # cost of a subject region taking a background region's color (a hole in the figure)


def matched(means: np.ndarray, area: np.ndarray, palette: np.ndarray, lightness_range=None) -> np.ndarray:
    """Region colors (K, 3) Oklab moved into the palette's range: lightness stretched linearly from
    `lightness_range` (the photo's 2–98 % pixel lightness; default the regions' own) onto the palette's, by
    `STRETCH` of the way, and chroma scaled by the ratio of typical chromas."""
    if lightness_range is None:
        order = np.argsort(means[:, 0])
        cum = np.cumsum(area[order]) / max(area.sum(), 1e-12)
        lightness_range = (
            means[order, 0][np.searchsorted(cum, 0.02).clip(0, len(order) - 1)],
            means[order, 0][np.searchsorted(cum, 0.98).clip(0, len(order) - 1)],
        )
    lo, hi = lightness_range
    pl = palette[:, 0]
    out = means.copy()
    if hi - lo > 1e-3:
        t = pl.min() + np.clip((means[:, 0] - lo) / (hi - lo), 0, 1) * (pl.max() - pl.min())
        out[:, 0] = means[:, 0] + STRETCH * (t - means[:, 0])
    chroma = np.hypot(means[:, 1], means[:, 2])
    c_img = float(np.sqrt((area * chroma**2).sum() / max(area.sum(), 1e-12)))
    c_pal = float(np.sqrt((np.hypot(palette[:, 1], palette[:, 2]) ** 2).mean()))
    if c_img > 1e-3:
        out[:, 1:] *= np.clip(c_pal / c_img, 0.7, 1.2)
    return out


def chroma_hue2(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Squared chroma and hue (CIE ΔH form) differences (..., ) of Oklab colors, and whether `y` is the more
    colorful (for weights that cost a gain of chroma more than a loss)."""
    cx, cy = np.hypot(x[..., 1], x[..., 2]), np.hypot(y[..., 1], y[..., 2])
    dab2 = (x[..., 1] - y[..., 1]) ** 2 + (x[..., 2] - y[..., 2]) ** 2
    return (cx - cy) ** 2, np.maximum(dab2 - (cx - cy) ** 2, 0.0), cy > cx


def color_distance2(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Weighted squared Oklab difference (..., ) split into lightness, chroma and hue (CIE ΔH form), so a
    chromatic part keeps its hue family rather than only its lightness."""
    dc2, dh2, gain = chroma_hue2(x, y)
    chroma_w = np.where(gain, CHROMA_GAIN_WEIGHT, CHROMA_WEIGHT)
    return (x[..., 0] - y[..., 0]) ** 2 + chroma_w * dc2 + HUE_WEIGHT * dh2


def energy_terms(means, area, border, is_bg, palette, lightness_range=None):
    """Unary (K, P) and pairwise (K, K, P, P) costs of the labelling (see the module docstring)."""
    k, p = len(means), len(palette)
    m = matched(means, area, palette, lightness_range)
    d2 = color_distance2(m[:, None, :], palette[None])
    weight = area * np.where(is_bg, BACKGROUND_FIDELITY, 1.0)
    unary = weight[:, None] * d2 / max(area.sum(), 1e-12)
    pal_d = np.linalg.norm(palette[:, None] - palette[None], axis=-1)  # P×P
    pal_l = palette[:, 0]
    b = border / max(border.sum() / 2, 1e-12)
    pair = np.zeros((k, k, p, p))
    main_bg = int(np.argmax(np.where(is_bg, area, -1.0))) if is_bg.any() else -1
    for i in range(k):
        for j in range(k):
            if i == j:
                continue
            # i darker than j: penalise i lighter than j — within the subject (stripes stay dark) or within
            # the background, not across: the background's color is picked for the subject's contrast
            if is_bg[i] == is_bg[j] and means[i, 0] + ORDER_SLACK < means[j, 0]:
                w = ORDER_WEIGHT * np.sqrt(area[i] * area[j]) / max(area.sum(), 1e-12)
                pair[i, j] += w * np.maximum(pal_l[:, None] - pal_l[None, :], 0.0)
            if p >= 3 and main_bg in (i, j) and not is_bg[i if j == main_bg else j]:
                # no subject part in the main background's color, touching it or not: it reads as a hole
                w = 0.5 * SHARED_WEIGHT * area[i if j == main_bg else j] / max(area.sum(), 1e-12)
                pair[i, j] += w * np.eye(p)
            if b[i, j] > 0:
                want = min(float(np.linalg.norm(m[i] - m[j])), PART_CONTRAST)
                if is_bg[i] != is_bg[j]:
                    want = max(want, SUBJECT_CONTRAST)
                    wb = 8.0 * CONTRAST_WEIGHT
                else:
                    wb = CONTRAST_WEIGHT
                # half on each ordered pair, so the symmetric sum is the whole term
                pair[i, j] += 0.5 * wb * b[i, j] * np.maximum(want - pal_d, 0.0) ** 2
    pair = pair + pair.transpose(1, 0, 3, 2)  # symmetric: cost(i=a, j=b) == cost(j=b, i=a)
    return unary, pair


def total_energy(labels, unary, pair) -> float:
    k = len(labels)
    e = float(unary[np.arange(k), labels].sum())
    for i in range(k):
        e += 0.5 * float(pair[i, np.arange(k), labels[i], labels].sum())
    return e


def assign_colors(
    means: np.ndarray,
    area: np.ndarray,
    border: np.ndarray,
    is_bg: np.ndarray,
    palette: np.ndarray,
    restarts: int = 48,
    seed: int = 0,
    lightness_range=None,
) -> np.ndarray:
    """Palette index (K,) for each region; `means` Oklab (K, 3), `area` (K,), `border` (K, K) shared border
    lengths, `is_bg` (K,) bool, `palette` Oklab (P, 3); `lightness_range` the photo's (low, high)."""
    k, p = len(means), len(palette)
    unary, pair = energy_terms(means, area, border, is_bg, palette, lightness_range)
    rng = np.random.default_rng(seed)
    best, best_e = None, np.inf
    for r in range(restarts):
        lab = np.argmin(unary, axis=1) if r == 0 else rng.integers(0, p, k)
        for _ in range(50):
            changed = False
            for i in rng.permutation(k):
                cost = unary[i] + pair[i, np.arange(k), :, lab].sum(axis=0) - pair[i, i, :, lab[i]]
                c = int(np.argmin(cost))
                if c != lab[i] and cost[c] < cost[lab[i]] - 1e-12:
                    lab[i] = c
                    changed = True
            if not changed:
                break
        e = total_energy(lab, unary, pair)
        if e < best_e - 1e-12:
            best, best_e = lab.copy(), e
    return best
