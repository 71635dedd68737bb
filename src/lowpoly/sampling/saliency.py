"""Density maps for placing vertices: image-signature saliency (Hou, Harel & Koch 2012) and edge strength.

Both return float32 (H, W) maps in [0, 1] at the image's size.

References
----------
X. Hou, J. Harel, C. Koch, "Image Signature: Highlighting Sparse Salient Regions", IEEE TPAMI 34(1), 2012.

Examples
--------
>>> import numpy as np
>>> img = np.zeros((64, 64, 3), np.float32); img[20:40, 20:40] = 1
>>> s = image_signature(img)
>>> s.shape, float(s.max())
((64, 64), 1.0)
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.fft import dctn, idctn

from ..color.space import srgb_to_lab


def _normalize(a: np.ndarray) -> np.ndarray:
    a = a.astype(np.float32)
    lo, hi = float(a.min()), float(a.max())
    return (a - lo) / (hi - lo) if hi > lo else np.zeros_like(a)


def image_signature(image: np.ndarray, thumb: int = 64, blur: float = 0.045) -> np.ndarray:
    """Saliency as the energy of the inverse DCT of the sign of the DCT of a small Lab thumbnail.

    `thumb` is the thumbnail's longer side in pixels; `blur` the Gaussian σ as a fraction of it."""
    h, w = image.shape[:2]
    s = thumb / max(h, w)
    tw, th = max(2, int(round(w * s))), max(2, int(round(h * s)))
    small = cv2.resize(image.astype(np.float32), (tw, th), interpolation=cv2.INTER_AREA)
    lab = srgb_to_lab(small)
    sal = np.zeros((th, tw))
    for k in range(3):
        sal += idctn(np.sign(dctn(lab[:, :, k], norm="ortho")), norm="ortho") ** 2
    sigma = max(blur * max(tw, th), 0.5)
    sal = cv2.GaussianBlur(sal, (0, 0), sigma)
    return _normalize(cv2.resize(sal, (w, h), interpolation=cv2.INTER_LINEAR))


def edge_map(image: np.ndarray, sigma: float = 1.0) -> np.ndarray:
    """Gradient magnitude of the (slightly blurred) image, max over channels, normalized to [0, 1]."""
    img = np.asarray(image, np.float32)
    if sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), sigma)
    gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3)
    del img
    gx *= gx  # in place: each full-size temporary of a 12 MP photo is 144 MB
    gy *= gy
    gx += gy
    del gy
    mag = np.sqrt(gx, out=gx)
    return _normalize(mag.max(axis=2) if mag.ndim == 3 else mag)
