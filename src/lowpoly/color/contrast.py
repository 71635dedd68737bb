"""Lightness contrast between adjacent faces (interactive adaptive thinning, Sec. 4, Eq. 3–4).

For every pair of faces (i, j) sharing an edge the wanted lightness difference is
``d_ij = max(|L_i − L_j|, L_min)`` (Eq. 3), with the sign of ``L_i − L_j``. The new lightnesses L' solve, in
the least-squares sense, ``L'_i − L'_j = ±d_ij`` for every pair and ``L'_i = L_i`` for every face (Eq. 4):
the normal equations ``(BᵀB + I) L' = Bᵀd + L`` (B the signed face-adjacency incidence matrix, BᵀB the
graph Laplacian) are sparse, symmetric and well conditioned, so conjugate gradients solve them in a few
milliseconds. CIELAB L* (0–100) is changed; a* and b* are kept; colors come back clipped into sRGB.

Examples
--------
>>> import numpy as np
>>> cols = np.array([[0.5, 0.5, 0.5], [0.52, 0.52, 0.52]])
>>> out = enhance_contrast(cols, np.array([[0, 1]]), 10.0)
>>> L = srgb_to_lab(out)[:, 0]
>>> bool(abs(L[1] - L[0]) > abs(np.diff(srgb_to_lab(cols)[:, 0]))[0])
True
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import cg

from .space import lab_to_srgb, srgb_to_lab


def contrast_targets(lightness: np.ndarray, pairs: np.ndarray, l_min: float) -> np.ndarray:
    """Signed wanted differences L_i − L_j for each adjacent pair (Eq. 3); ties get the + sign."""
    diff = lightness[pairs[:, 0]] - lightness[pairs[:, 1]]
    sign = np.where(diff < 0, -1.0, 1.0)
    return sign * np.maximum(np.abs(diff), float(l_min))


def contrast_residual(new: np.ndarray, old: np.ndarray, pairs: np.ndarray, targets: np.ndarray) -> float:
    """Squared residual of the system of Eq. 4 at lightnesses `new`."""
    r1 = new[pairs[:, 0]] - new[pairs[:, 1]] - targets
    return float(r1 @ r1 + (new - old) @ (new - old))


def solve_lightness(lightness: np.ndarray, pairs: np.ndarray, l_min: float) -> np.ndarray:
    """Least-squares lightnesses L' of Eq. 4 for CIELAB lightnesses `lightness` and face pairs `pairs`."""
    L = np.asarray(lightness, dtype=np.float64)
    n = len(L)
    if l_min <= 0 or len(pairs) == 0:
        return L.copy()
    d = contrast_targets(L, pairs, l_min)
    m = len(pairs)
    rows = np.repeat(np.arange(m), 2)
    B = sp.csr_matrix((np.tile([1.0, -1.0], m), (rows, pairs.ravel())), shape=(m, n))
    A = (B.T @ B + sp.identity(n, format="csr")).tocsr()
    rhs = B.T @ d + L
    out, _ = cg(A, rhs, x0=L.copy(), rtol=1e-10, atol=0.0, maxiter=500)
    return out


def enhance_contrast(colors: np.ndarray, pairs: np.ndarray, l_min: float) -> np.ndarray:
    """sRGB face colors with the lightness contrast of Sec. 4: at least about `l_min` L* units between
    adjacent faces (`pairs`, K×2 face indices), as far as the least-squares balance with the original
    lightness allows."""
    colors = np.asarray(colors, dtype=np.float64)
    if l_min <= 0 or len(pairs) == 0:
        return colors.copy()
    lab = srgb_to_lab(colors)
    lab[:, 0] = np.clip(solve_lightness(lab[:, 0], np.asarray(pairs), l_min), 0.0, 100.0)
    return np.clip(lab_to_srgb(lab), 0.0, 1.0)
