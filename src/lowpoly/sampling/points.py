"""Point sets: weighted random interior samples and evenly spaced border points.

Examples
--------
>>> import numpy as np
>>> pts = border_points(100, 50, 12)
>>> len(pts), bool(((pts[:, 0] == 0) | (pts[:, 0] == 100) | (pts[:, 1] == 0) | (pts[:, 1] == 50)).all())
(12, True)
>>> rng = np.random.default_rng(0)
>>> sample_points(np.ones((10, 10)), 5, rng).shape
(5, 2)
"""

from __future__ import annotations

import numpy as np


def sample_points(density: np.ndarray, n: int, rng: np.random.Generator, jitter: float = 0.4) -> np.ndarray:
    """`n` points inside the image, at distinct pixels drawn with probability ∝ density, jittered within
    their pixel by at most `jitter` px (so no two points coincide and none touches the border)."""
    h, w = density.shape
    if n <= 0:
        return np.empty((0, 2))
    p = np.array(density, dtype=np.float64).ravel()  # a copy, changed in place (large images)
    p[~(np.isfinite(p) & (p > 0))] = 0.0
    p += 1e-9 * max(p.max(), 1.0)  # every pixel possible, so n up to w·h distinct pixels always exist
    if n > p.size:
        raise ValueError(f"cannot draw {n} distinct pixels from a {w}x{h} image")
    p /= p.sum()
    idx = rng.choice(p.size, size=n, replace=False, p=p)
    y, x = np.divmod(idx, w)
    off = rng.uniform(-jitter, jitter, size=(n, 2))
    return np.stack([x + 0.5 + off[:, 0], y + 0.5 + off[:, 1]], axis=1)


def border_count(width: float, height: float, faces: int) -> int:
    """A number h of border points (corners included) spaced like the edges of `faces` even triangles,
    with h ≥ 4, h ≤ faces + 2 and h ≡ faces (mod 2), so that F = 2n − h − 2 has a whole solution n."""
    edge = np.sqrt(4.0 * width * height / (np.sqrt(3.0) * faces))
    h = int(round(2.0 * (width + height) / edge))
    h = min(max(h, 4), faces + 2)
    if (h - faces) % 2:
        h = h + 1 if h + 1 <= faces + 2 else h - 1
    return max(h, 4 + (faces % 2))


def border_points(width: float, height: float, h: int) -> np.ndarray:
    """`h` ≥ 4 points on the rectangle's border: the four corners plus h − 4 spread over the sides in
    proportion to their length, evenly spaced on each side. Ordered around the border."""
    if h < 4:
        raise ValueError("a rectangle needs at least its 4 corners")
    sides = np.array([width, height, width, height], dtype=np.float64)
    extra = h - 4
    share = extra * sides / sides.sum()
    k = np.floor(share).astype(int)
    for i in np.argsort(-(share - k))[: extra - k.sum()]:
        k[i] += 1
    starts = [(0.0, 0.0), (width, 0.0), (width, height), (0.0, height)]
    dirs = [(1, 0), (0, 1), (-1, 0), (0, -1)]
    pts = []
    for (sx, sy), (dx, dy), n, length in zip(starts, dirs, k, sides, strict=True):
        t = np.arange(n + 1) / (n + 1) * length  # corner first, then n evenly spaced points
        pts.append(np.stack([sx + dx * t, sy + dy * t], axis=1))
    out = np.concatenate(pts)
    out[:, 0] = np.clip(out[:, 0], 0, width)
    out[:, 1] = np.clip(out[:, 1], 0, height)
    return out
