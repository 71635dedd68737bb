"""The feature flow field of Gai & Wang (2015, Sec. 4.3): lanes parallel to the feature edges.

`edge_distance` is the exact Euclidean distance D(x) from each pixel centre to the nearest pixel of the
rasterized constrained segments (OpenCV's exact transform, Felzenszwalb–Huttenlocher; the paper used jump
flooding, which is approximate). `flow_field` turns it into the lane map

    F(x) = 255 · frac(D/m)          where ⌊D/m⌋ is even  (rising across an even lane),
    F(x) = 255 · (1 − frac(D/m))    where ⌊D/m⌋ is odd   (falling across an odd lane),

a triangle wave of period 2m that is 0 on the edges and at every even multiple of m, and 255 at the odd
multiples, where the weighted CVT (`lowpoly.sampling.cvt`) gathers the points in rows parallel to the edges.
The paper prints the same condition twice; this is its evident intent. The paper uses m = L_i / 2.

Examples
--------
>>> import numpy as np
>>> D = edge_distance(np.array([[[0.5, 0.5], [0.5, 9.5]]]), 10, 10)
>>> float(D[0, 0]), float(D[0, 3])
(0.0, 3.0)
>>> flow_field(np.array([0.0, 1.0, 2.0, 3.0, 4.0]), 2.0).tolist()
[0.0, 127.5, 255.0, 127.5, 0.0]
"""

from __future__ import annotations

import cv2
import numpy as np


def rasterize_segments(segments: np.ndarray, width: int, height: int) -> np.ndarray:
    """(H, W) uint8 mask, 1 on the pixels each (S, 2, 2) segment (x, y pixel coordinates) passes through."""
    mask = np.zeros((height, width), np.uint8)
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2)
    if len(seg):
        shift = 4  # sub-pixel end points, 1/16 px
        p = np.round((seg - 0.5) * (1 << shift)).astype(np.int32)  # pixel centres sit at integer indices
        cv2.polylines(mask, list(p), False, 1, 1, cv2.LINE_8, shift)
    return mask


def edge_distance(segments: np.ndarray, width: int, height: int) -> np.ndarray:
    """Exact Euclidean distance (float32, H×W, pixels) from each pixel to the rasterized segments.

    With no segments every distance is +inf."""
    mask = rasterize_segments(segments, width, height)
    if not mask.any():
        return np.full((height, width), np.inf, np.float32)
    return cv2.distanceTransform((1 - mask).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)


def flow_field(distance: np.ndarray, m: float) -> np.ndarray:
    """The lane map F(x) in [0, 255] (float32) of lane width `m` from a distance map (inf → 255)."""
    t = np.asarray(distance, dtype=np.float32) * np.float32(1.0 / m)
    t[~np.isfinite(t)] = 1.0  # no edges: full weight
    # triangle wave of period 2: |((t + 1) mod 2) − 1| is 0 at even t, 1 at odd t, linear between
    f = np.abs(np.mod(t + 1.0, 2.0, dtype=np.float32) - 1.0)
    return (255.0 * f).astype(np.float32)
