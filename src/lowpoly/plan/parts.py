"""Parts of the subject: superpixels merged across weak edges, so a part lit on one side and shaded on the
other stays one part (a cone, a cheek) while a strong edge (cone against scoop, beak against head) keeps two.

SLIC superpixels of the smoothed Oklab subject are merged greedily, the pair with the weakest shared border
first: the cost of a merge is the mean edge strength along the shared border plus their color difference,
lowered for pieces smaller than a region may be, until `k` parts are left. Unlike color clustering, which puts
every dark pixel in one cluster wherever it is, the parts follow the photo's own boundaries.

Examples
--------
>>> import numpy as np
>>> from lowpoly.color.space import srgb_to_oklab
>>> img = np.full((64, 64, 3), 0.8); img[:, 32:] = [0.2, 0.3, 0.8]
>>> img[:, :32] *= np.linspace(0.6, 1.0, 32)[None, :, None]  # a shaded part beside a blue one
>>> labels = subject_parts(srgb_to_oklab(img), np.ones((64, 64), bool), k=2, min_area=40)
>>> len(np.unique(labels[:, :28])), int(labels[5, 5]) != int(labels[5, 60])
(1, True)
"""

from __future__ import annotations

import heapq

import cv2
import numpy as np

CHROMA_EDGE = 2.0  # chroma edges count this much more than lightness edges (shading changes lightness)
COLOR_COST = 1.0  # weight of the mean color difference beside the border's edge strength
STRONG_EDGE = 0.25  # merge cost of a strong edge: merging stops there once the parts are few enough
MOST_PARTS = 4  # the subject keeps up to this many times its asked part count while the edges are strong


def _edge_strength(lab: np.ndarray) -> np.ndarray:
    w = np.array([1.0, CHROMA_EDGE, CHROMA_EDGE])
    g = 0.0
    for c in range(3):
        ch = (lab[..., c] * w[c]).astype(np.float32)
        gx = cv2.Sobel(ch, cv2.CV_32F, 1, 0, ksize=3)
        gy = cv2.Sobel(ch, cv2.CV_32F, 0, 1, ksize=3)
        g = g + gx * gx + gy * gy
    return np.sqrt(g) / 8.0


def subject_parts(
    lab: np.ndarray,
    mask: np.ndarray,
    k: int,
    min_area: float,
    most: int | None = None,
    strong: float = np.inf,
) -> np.ndarray:
    """(H, W) int labels 0..k'-1 of the subject's parts; -1 outside `mask`. Merging stops at `k` parts, or
    earlier, at up to `most` parts, once the cheapest merge costs more than `strong` (a strong edge)."""
    most = k if most is None else max(k, most)
    from skimage.segmentation import slic

    area = int(mask.sum())
    out = np.full(mask.shape, -1, np.int64)
    if area == 0:
        return out
    n_seg = int(np.clip(area / max(min_area / 3.0, 4.0), k, 600))
    scaled = (lab - lab[mask].min(axis=0)) / np.maximum(np.ptp(lab[mask], axis=0), 1e-6)
    sp = slic(scaled, n_segments=n_seg, compactness=0.1, mask=mask, start_label=1, channel_axis=-1)
    sp = np.where(mask, sp, 0)
    left = mask & (sp == 0)  # slic can leave tiny masked specks unlabelled: each becomes a piece of its own
    if left.any():
        count, comp = cv2.connectedComponents(left.astype(np.uint8), connectivity=4)
        sp = np.where(left, comp + sp.max(), sp)
    n = int(sp.max()) + 1
    edge = _edge_strength(lab)
    # shared borders (4-neighbours): edge strength sum and length per pair of superpixels
    a = np.concatenate([sp[:, 1:].ravel(), sp[1:, :].ravel()])
    b = np.concatenate([sp[:, :-1].ravel(), sp[:-1, :].ravel()])
    e = np.concatenate(
        [np.maximum(edge[:, 1:], edge[:, :-1]).ravel(), np.maximum(edge[1:, :], edge[:-1, :]).ravel()]
    )
    keep = (a != b) & (a > 0) & (b > 0)
    lo, hi = np.minimum(a[keep], b[keep]), np.maximum(a[keep], b[keep])
    key = lo * n + hi
    uniq, inv = np.unique(key, return_inverse=True)
    border_e = dict(zip(uniq.tolist(), np.bincount(inv, weights=e[keep]).tolist(), strict=True))
    border_n = dict(zip(uniq.tolist(), np.bincount(inv).astype(float).tolist(), strict=True))
    flat = sp.ravel()
    cnt = np.bincount(flat, minlength=n).astype(float)
    col = np.stack([np.bincount(flat, weights=lab[..., c].ravel(), minlength=n) for c in range(3)], 1)
    parent = np.arange(n)

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    nbr: dict[int, dict[int, list[float]]] = {}
    for kk in border_e:
        i, j = divmod(kk, n)
        nbr.setdefault(i, {})[j] = [border_e[kk], border_n[kk]]
        nbr.setdefault(j, {})[i] = [border_e[kk], border_n[kk]]

    def cost(i, j):
        be, bn = nbr[i][j]
        dc = np.linalg.norm(col[i] / cnt[i] - col[j] / cnt[j])
        small = min(cnt[i], cnt[j]) / max(min_area, 1.0)
        return (be / bn + COLOR_COST * dc) * min(1.0, small) ** 0.5

    # greedy merging, cheapest pair first: a heap whose stale entries are told apart by region versions
    alive = set(i for i in range(1, n) if cnt[i] > 0)
    version = np.zeros(n, np.int64)
    heap = [(cost(i, j), i, j, 0, 0) for i in nbr for j in nbr[i] if j > i]
    heapq.heapify(heap)
    while len(alive) > k and heap:
        c, i, j, vi, vj = heapq.heappop(heap)
        if i not in alive or j not in alive or version[i] != vi or version[j] != vj:
            continue
        if c > strong and len(alive) <= most:
            break
        parent[j] = i  # j into i
        cnt[i] += cnt[j]
        col[i] += col[j]
        for m, (be, bn) in nbr.pop(j).items():
            del nbr[m][j]
            if m == i:
                continue
            cur = nbr[i].get(m, [0.0, 0.0])
            cur = [cur[0] + be, cur[1] + bn]
            nbr[i][m] = cur
            nbr[m][i] = cur
        alive.discard(j)
        version[i] += 1
        for m in nbr[i]:
            a_, b_ = min(i, m), max(i, m)
            heapq.heappush(heap, (cost(a_, b_), a_, b_, version[a_], version[b_]))
    roots = np.array([find(x) for x in range(n)])
    ids = {r: t for t, r in enumerate(sorted(alive))}
    lut = np.array([ids.get(r, -1) for r in roots])
    out[mask] = lut[sp[mask]]
    return out
