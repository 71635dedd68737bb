"""Color spaces: sRGB ↔ linear RGB ↔ Oklab, and CIELAB (D65).

All functions take arrays of shape (..., 3) and return the same shape. sRGB and linear RGB are floats in
[0, 1]; Oklab L is in [0, 1]; CIELAB L* is in [0, 100].

References
----------
B. Ottosson, "A perceptual color space for image processing", 2020 (Oklab matrices below).

Examples
--------
>>> import numpy as np
>>> lab = srgb_to_oklab(np.array([1.0, 1.0, 1.0]))
>>> round(float(lab[0]), 6)
1.0
"""

from __future__ import annotations

import numpy as np
from skimage import color as _skcolor

_M1 = np.array(
    [
        [0.4122214708, 0.5363325363, 0.0514459929],
        [0.2119034982, 0.6806995451, 0.1073969566],
        [0.0883024619, 0.2817188376, 0.6299787005],
    ]
)
_M2 = np.array(
    [
        [0.2104542553, 0.7936177850, -0.0040720468],
        [1.9779984951, -2.4285922050, 0.4505937099],
        [0.0259040371, 0.7827717662, -0.8086757660],
    ]
)
_M1_INV = np.linalg.inv(_M1)
_M2_INV = np.linalg.inv(_M2)


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((np.maximum(c, 0) + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, dtype=np.float64)
    # threshold 0.04045 / 12.92 (not the rounded 0.0031308) so that the two directions invert exactly
    return np.where(c <= 0.04045 / 12.92, 12.92 * c, 1.055 * np.maximum(c, 0) ** (1 / 2.4) - 0.055)


def _mul3(c: np.ndarray, m: np.ndarray) -> np.ndarray:
    # einsum, not `c @ m.T`: OpenBLAS is several times slower on (N, 3) @ (3, 3) (threading overhead)
    return np.einsum("...j,ij->...i", c, m)


def linear_to_oklab(c: np.ndarray) -> np.ndarray:
    lms = _mul3(np.asarray(c, dtype=np.float64), _M1)
    return _mul3(np.cbrt(lms), _M2)


def oklab_to_linear(lab: np.ndarray) -> np.ndarray:
    lms = _mul3(np.asarray(lab, dtype=np.float64), _M2_INV) ** 3
    return _mul3(lms, _M1_INV)


def srgb_to_oklab(c: np.ndarray) -> np.ndarray:
    """sRGB in [0, 1] → Oklab (L in [0, 1], a and b roughly in [−0.4, 0.4])."""
    return linear_to_oklab(srgb_to_linear(c))


def oklab_to_srgb(lab: np.ndarray) -> np.ndarray:
    """Oklab → sRGB; out-of-gamut values are *not* clipped (clip yourself where needed)."""
    return linear_to_srgb(oklab_to_linear(lab))


def srgb_to_lab(c: np.ndarray) -> np.ndarray:
    """sRGB in [0, 1] → CIELAB (D65, L* in [0, 100])."""
    c = np.asarray(c, dtype=np.float64)
    return _skcolor.rgb2lab(c.reshape(-1, 1, 3)).reshape(c.shape)


def lab_to_srgb(lab: np.ndarray) -> np.ndarray:
    """CIELAB (D65) → sRGB, clipped to [0, 1] (scikit-image clips out-of-gamut colors)."""
    lab = np.asarray(lab, dtype=np.float64)
    return _skcolor.lab2rgb(lab.reshape(-1, 1, 3)).reshape(lab.shape)


def lightness(c: np.ndarray) -> np.ndarray:
    """Perceptual lightness (Oklab L) of sRGB colors, shape (...)."""
    return srgb_to_oklab(c)[..., 0]
