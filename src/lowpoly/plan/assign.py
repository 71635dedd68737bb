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

HUE_WEIGHT = 2.0  # weight of the a/b distance against the lightness distance in the fidelity term
ORDER_WEIGHT = 4.0
CONTRAST_WEIGHT = 0.5
SUBJECT_CONTRAST = 0.22  # Oklab distance the subject keeps from the background it touches
PART_CONTRAST = 0.12  # the most contrast asked between two neighbouring parts (more is the photo's business)
ORDER_SLACK = 0.04  # lightness difference in the photo below which two regions have no order to keep


def matched(means: np.ndarray, area: np.ndarray, palette: np.ndarray) -> np.ndarray:
    """Region colors (K, 3) Oklab moved into the palette's range: lightness stretched linearly from the
    regions' area-weighted 2–98 % range onto the palette's, chroma scaled by the ratio of typical chromas."""
    order = np.argsort(means[:, 0])
    cum = np.cumsum(area[order]) / max(area.sum(), 1e-12)
    lo = means[order, 0][np.searchsorted(cum, 0.02).clip(0, len(order) - 1)]
    hi = means[order, 0][np.searchsorted(cum, 0.98).clip(0, len(order) - 1)]
    pl = palette[:, 0]
    out = means.copy()
    if hi - lo > 1e-3:
        out[:, 0] = pl.min() + np.clip((means[:, 0] - lo) / (hi - lo), 0, 1) * (pl.max() - pl.min())
    chroma = np.hypot(means[:, 1], means[:, 2])
    c_img = float(np.sqrt((area * chroma**2).sum() / max(area.sum(), 1e-12)))
    c_pal = float(np.sqrt((np.hypot(palette[:, 1], palette[:, 2]) ** 2).mean()))
    if c_img > 1e-3:
        out[:, 1:] *= np.clip(c_pal / c_img, 0.7, 1.2)
    return out


def energy_terms(means, area, border, is_bg, palette):
    """Unary (K, P) and pairwise (K, K, P, P) costs of the labelling (see the module docstring)."""
    k, p = len(means), len(palette)
    m = matched(means, area, palette)
    d2 = ((m[:, None, :] - palette[None]) ** 2 * np.array([1.0, HUE_WEIGHT, HUE_WEIGHT])).sum(-1)
    unary = area[:, None] * d2 / max(area.sum(), 1e-12)
    pal_d = np.linalg.norm(palette[:, None] - palette[None], axis=-1)  # P×P
    pal_l = palette[:, 0]
    b = border / max(border.sum() / 2, 1e-12)
    pair = np.zeros((k, k, p, p))
    for i in range(k):
        for j in range(k):
            if i == j:
                continue
            if means[i, 0] + ORDER_SLACK < means[j, 0]:  # i darker than j: penalise i lighter than j
                w = ORDER_WEIGHT * np.sqrt(area[i] * area[j]) / max(area.sum(), 1e-12)
                pair[i, j] += w * np.maximum(pal_l[:, None] - pal_l[None, :], 0.0)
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
) -> np.ndarray:
    """Palette index (K,) for each region; `means` Oklab (K, 3), `area` (K,), `border` (K, K) shared border
    lengths, `is_bg` (K,) bool, `palette` Oklab (P, 3)."""
    k, p = len(means), len(palette)
    unary, pair = energy_terms(means, area, border, is_bg, palette)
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
