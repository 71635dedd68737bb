"""Compiled CPU kernels (numba) with hand-written gradients for the hot spots of an optimizer step: the
rasterizer's blend of its (face, pixel) pairs (`Blend`), the image guidance's sRGB → Oklab conversion
(`oklab`, `oklab_backward`) and its pyramid loss (`PyramidLoss`).

Autograd through the torch formulation (`lowpoly.optimize.raster._blend`, kept for CUDA) spent most of an
optimizer step in small element-wise ops and their backward: index_add/index_select pairs, the
normalisation, the clamps; the Oklab conversion and the pyramid's pooling and squared errors were a dozen
more ops each way.
Each kernel computes the same thing as its torch formulation, which stays for CUDA (the tests compare both,
values and gradients, and check the gradients against finite differences); sums are accumulated in double.

Examples
--------
>>> import torch
>>> from lowpoly.optimize.raster import _classified, _edge_lines
>>> v = torch.tensor([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]], requires_grad=True)
>>> tri = v[torch.tensor([[0, 1, 2], [0, 2, 3]])]
>>> n, o = _edge_lines(tri)
>>> coef = torch.cat([n.reshape(-1, 6), o], dim=1)
>>> colors = torch.tensor([[1.0], [0.0]])
>>> img = Blend.apply(coef, colors, _classified(tri.detach(), coef.detach(), 4, 4), 16, 0.0)
>>> img.sum().backward()
>>> round(float(img.detach().sum()), 4), tuple(v.grad.shape)
(8.0, (4, 2))
"""

from __future__ import annotations

import numpy as np
import torch
from numba import njit


@njit(cache=True)
def _blend_forward(coef, colors, inner_f, inner_p, band_f, band_p, band_x, band_y, npx, background):
    # coverage clamp(0.5 + d, 0, 1) of each band pair (d: the smallest of the three edge distances, `edge`
    # the edge that gives it), then each pixel's coverage-weighted mean of its faces' colors
    nb = len(band_f)
    C = colors.shape[1]
    cov = np.empty(nb, colors.dtype)
    edge = np.empty(nb, np.int8)
    total = np.zeros(npx, colors.dtype)
    acc = np.zeros((npx, C), colors.dtype)
    for i in range(len(inner_f)):
        f = inner_f[i]
        p = inner_p[i]
        total[p] += 1
        for c in range(C):
            acc[p, c] += colors[f, c]
    for i in range(nb):
        f = band_f[i]
        p = band_p[i]
        x = band_x[i]
        y = band_y[i]
        k = 0
        d = coef[f, 0] * x + coef[f, 1] * y - coef[f, 6]
        d1 = coef[f, 2] * x + coef[f, 3] * y - coef[f, 7]
        if d1 < d:
            d = d1
            k = 1
        d2 = coef[f, 4] * x + coef[f, 5] * y - coef[f, 8]
        if d2 < d:
            d = d2
            k = 2
        w = 0.5 + d
        cov[i] = min(max(w, 0.0), 1.0)
        edge[i] = k if 0.0 <= w <= 1.0 else -1
        w = cov[i]
        total[p] += w
        for c in range(C):
            acc[p, c] += w * colors[f, c]
    out = np.empty((npx, C), colors.dtype)
    for p in range(npx):
        if total[p] > 1e-6:
            for c in range(C):
                out[p, c] = acc[p, c] / total[p]
        else:
            for c in range(C):
                out[p, c] = background
    return out, cov, edge, total


@njit(cache=True)
def _blend_backward(grad, out, total, colors, cov, edge, inner_f, inner_p, band_f, band_p, band_x, band_y, F):
    # out = acc / total: d out / d acc = 1 / total, d out / d total = -out / total (covered pixels only)
    C = colors.shape[1]
    g = np.zeros_like(grad)
    for p in range(len(total)):
        if total[p] > 1e-6:
            for c in range(C):
                g[p, c] = grad[p, c] / total[p]
    gcol = np.zeros((F, C), colors.dtype)
    gcoef = np.zeros((F, 9), np.float64)  # sums of many terms that cancel: accumulated in double
    for i in range(len(inner_f)):
        f = inner_f[i]
        p = inner_p[i]
        for c in range(C):
            gcol[f, c] += g[p, c]
    for i in range(len(band_f)):
        f = band_f[i]
        p = band_p[i]
        w = cov[i]
        gw = 0.0
        for c in range(C):
            gcol[f, c] += w * g[p, c]
            gw += np.float64(g[p, c]) * (colors[f, c] - out[p, c])
        if edge[i] >= 0:  # the clamp passes the gradient on [0, 1]; d's gradient goes to its edge
            k = edge[i]
            gcoef[f, 2 * k] += gw * band_x[i]
            gcoef[f, 2 * k + 1] += gw * band_y[i]
            gcoef[f, 6 + k] -= gw
    return gcol, gcoef


class Blend(torch.autograd.Function):
    """(H·W, C) pixels of the pairs of `lowpoly.optimize.raster` on the CPU, differentiable in the edge
    coefficients `coef` (F×9: n0x n0y n1x n1y n2x n2y o0 o1 o2) and the face colors (F×C)."""

    @staticmethod
    def forward(ctx, coef, colors, pairs, npx, background):
        inf, inp, bf, bp, bx, by = (a.numpy() for a in pairs)
        col = np.ascontiguousarray(colors.detach().numpy())
        c = np.ascontiguousarray(coef.detach().numpy()).astype(col.dtype, copy=False)
        out, cov, edge, total = _blend_forward(
            c, col, inf, inp, bf, bp, bx.astype(col.dtype, copy=False), by.astype(col.dtype, copy=False),
            int(npx), col.dtype.type(background),
        )  # fmt: skip
        ctx.saved = (out, cov, edge, total, col, inf, inp, bf, bp, bx, by, coef.dtype)
        return torch.from_numpy(out)

    @staticmethod
    def backward(ctx, grad):
        out, cov, edge, total, col, inf, inp, bf, bp, bx, by, cdt = ctx.saved
        g = np.ascontiguousarray(grad.detach().numpy()).astype(col.dtype, copy=False)
        bx, by = bx.astype(col.dtype, copy=False), by.astype(col.dtype, copy=False)
        gcol, gcoef = _blend_backward(g, out, total, col, cov, edge, inf, inp, bf, bp, bx, by, len(col))
        return torch.from_numpy(gcoef).to(cdt), torch.from_numpy(gcol), None, None, None


@njit(cache=True)
def _block_sums(src, count, rows, cols, channels):
    # sums of the first `channels` channels and of `count` (H×W) over the blocks of an (H, W, C) grid:
    # cell (y, x) is in block (rows[y], cols[x])
    out = np.zeros((rows[-1] + 1, cols[-1] + 1, channels), np.float64)
    n = np.zeros((rows[-1] + 1, cols[-1] + 1), np.float64)
    for y in range(src.shape[0]):
        i = rows[y]
        for x in range(src.shape[1]):
            j = cols[x]
            n[i, j] += count[y, x]
            for c in range(channels):
                out[i, j, c] += src[y, x, c]
    return out, n


@njit(cache=True)
def _push(coarse, fine, rows, cols):
    # adds each block's value of `coarse` to every cell of the block in `fine` (the first channels)
    for y in range(fine.shape[0]):
        i = rows[y]
        for x in range(fine.shape[1]):
            j = cols[x]
            for c in range(coarse.shape[2]):
                fine[y, x, c] += coarse[i, j, c]


@njit(cache=True)
def _squared_error(mean, target, weight, grad):
    # weight · mean((mean − target)²) over all values; its gradient with respect to `mean` into `grad`
    scale = weight / target.size
    loss = 0.0
    for i in range(target.shape[0]):
        for j in range(target.shape[1]):
            for c in range(target.shape[2]):
                r = np.float64(mean[i, j, c]) - target[i, j, c]
                loss += r * r
                grad[i, j, c] += 2.0 * r * scale
    return loss * scale


@njit(cache=True)
def _edge_error(q, tx, ty, weight, g):
    # weight · (mean((∂x q − tx)²) + mean((∂y q − ty)²)) of the lightness q (h×w×C, channel 0); gradient into g
    h, w = q.shape[0], q.shape[1]
    sx, sy = weight / (h * (w - 1)), weight / ((h - 1) * w)
    loss = 0.0
    for i in range(h):
        for j in range(w - 1):
            r = q[i, j + 1, 0] - q[i, j, 0] - tx[i, j]
            loss += sx * r * r
            g[i, j + 1, 0] += 2.0 * sx * r
            g[i, j, 0] -= 2.0 * sx * r
    for i in range(h - 1):
        for j in range(w):
            r = q[i + 1, j, 0] - q[i, j, 0] - ty[i, j]
            loss += sy * r * r
            g[i + 1, j, 0] += 2.0 * sy * r
            g[i, j, 0] -= 2.0 * sy * r
    return loss


def _blocks(shape, r: int):
    """Block row and column of each cell of an (H, W, ...) grid cut into r×r blocks (the last ones partial,
    as avg_pool2d's with ceil_mode and count_include_pad=False)."""
    return np.arange(shape[0]) // r, np.arange(shape[1]) // r


def pyramid_loss(lab: np.ndarray, levels, edges, edge_weight: float) -> tuple[float, np.ndarray]:
    """(loss, d loss / d lab) of `PyramidLoss` for an (H, W, 3) array.

    Each level's block sums are built from the finest level whose factor divides its own (the image for
    the first), and the gradients flow back the same way: one pass over the image each way however many
    levels there are, for the default factors 1, 2, 4, 8."""
    ks = sorted(
        {k for k, _ in levels if k > 1} | ({edges[0]} if edges is not None and edges[0] > 1 else set())
    )
    ones = np.ones(lab.shape[:2])
    sums = {1: (lab, ones)}
    base = {}
    for k in ks:
        base[k] = max(b for b in sums if k % b == 0)
        s, n = _block_sums(*sums[base[k]], *_blocks(sums[base[k]][1].shape, k // base[k]), 3)
        sums[k] = (s, n)
    means = {k: (s if k == 1 else s / n[..., None]) for k, (s, n) in sums.items()}
    grads = {k: np.zeros(means[k].shape) for k in ks}
    grad = np.zeros_like(lab)
    loss = 0.0
    for k, t in levels:
        loss += _squared_error(means[k], t, 1.0 / len(levels), grad if k == 1 else grads[k])
    if edges is not None and edge_weight > 0:
        k, tx, ty = edges
        loss += _edge_error(means[k], tx, ty, float(edge_weight), grad if k == 1 else grads[k])
    # each pixel of a block gets the block mean's gradient ÷ its count: pushed down from the coarsest level
    per_pixel = {k: grads[k] / sums[k][1][..., None] for k in ks}
    for k in reversed(ks):
        fine = grad if base[k] == 1 else per_pixel[base[k]]
        _push(per_pixel[k], fine, *_blocks(fine.shape, k // base[k]))
    return loss, grad


class PyramidLoss(torch.autograd.Function):
    """The loss of `lowpoly.optimize.guidance.ImageGuidance` of an (H, W, 3) Oklab CPU tensor: the mean over
    the pyramid levels of the squared error of the k×k block means against the target's, plus the weighted
    lightness-gradient term; the gradient is taken in the same compiled pass (the loss is a scalar)."""

    @staticmethod
    def forward(ctx, lab, levels, edges, edge_weight):
        """`levels`: ((k, (h, w, 3) target block means), ...); `edges`: (k, tx (h, w−1), ty (h−1, w)) or None."""
        loss, grad = pyramid_loss(np.ascontiguousarray(lab.detach().numpy()), levels, edges, edge_weight)
        ctx.grad = torch.from_numpy(grad)
        return torch.tensor(loss, dtype=lab.dtype)

    @staticmethod
    def backward(ctx, g):
        return g * ctx.grad, None, None, None


@njit(cache=True, fastmath=True)
def _oklab_kernel(rgb, m1, m2, k, width):
    # sRGB → Oklab of (N, 3) pixels with the two derivatives the backward needs; `k` holds the constants in
    # rgb's dtype so the arithmetic stays in it: 0, 1, 0.04045, 1/12.92, 0.055, 1/1.055, 2.4, 1/3, 1e-9.
    # A pixel equal to the one before it or the one above it (rows of `width` pixels), as most of a
    # flat-shaded render is, copies its results.
    n = rgb.shape[0]
    lab = np.empty_like(rgb)
    dlin = np.empty_like(rgb)
    dcube = np.empty_like(rgb)
    lin = np.empty(3, rgb.dtype)
    cube = np.empty(3, rgb.dtype)
    for i in range(n):
        same = -1
        for o in (i - 1, i - width):
            if o >= 0 and rgb[i, 0] == rgb[o, 0] and rgb[i, 1] == rgb[o, 1] and rgb[i, 2] == rgb[o, 2]:
                same = o
                break
        if same >= 0:
            for c in range(3):
                lab[i, c] = lab[same, c]
                dlin[i, c] = dlin[same, c]
                dcube[i, c] = dcube[same, c]
            continue
        for c in range(3):
            x = rgb[i, c]
            v = min(max(x, k[0]), k[1])
            if v <= k[2]:
                lin[c] = v * k[3]
                d = k[3]
            else:
                u = (v + k[4]) * k[5]
                lin[c] = u ** k[6]
                d = k[6] * lin[c] / u * k[5]
            dlin[i, c] = d if (x >= k[0] and x <= k[1]) else k[0]  # the clamp to [0, 1] cuts the gradient
        for r in range(3):
            s = m1[r, 0] * lin[0] + m1[r, 1] * lin[1] + m1[r, 2] * lin[2]
            if s >= k[8]:
                cube[r] = s ** k[7]
                dcube[i, r] = k[7] / (cube[r] * cube[r])
            else:  # black: the clamp holds s at 1e-9, no gradient
                cube[r] = k[8] ** k[7]
                dcube[i, r] = k[0]
        for r in range(3):
            lab[i, r] = m2[r, 0] * cube[0] + m2[r, 1] * cube[1] + m2[r, 2] * cube[2]
    return lab, dlin, dcube


def oklab(rgb: np.ndarray, m1: np.ndarray, m2: np.ndarray, width: int = 1):
    """(Oklab, d linear / d sRGB, d cube root / d lms) of (N, 3) sRGB pixels, rows of `width` pixels (the
    forward of `lowpoly.optimize.guidance.Oklab`), in rgb's dtype."""
    dt = rgb.dtype
    k = np.array([0.0, 1.0, 0.04045, 1 / 12.92, 0.055, 1 / 1.055, 2.4, 1 / 3, 1e-9], dt)
    return _oklab_kernel(rgb, m1.astype(dt), m2.astype(dt), k, max(1, int(width)))


@njit(cache=True)
def oklab_backward(grad, dlin, dcube, m1, m2):
    """d loss / d sRGB of (N, 3) pixels from d loss / d Oklab and the derivatives `oklab` saved:
    ((grad · M2) ∘ dcube) · M1 ∘ dlin, per pixel."""
    out = np.empty_like(grad)
    h = np.empty(3, grad.dtype)
    for i in range(grad.shape[0]):
        for r in range(3):
            h[r] = (grad[i, 0] * m2[0, r] + grad[i, 1] * m2[1, r] + grad[i, 2] * m2[2, r]) * dcube[i, r]
        for c in range(3):
            out[i, c] = (h[0] * m1[0, c] + h[1] * m1[1, c] + h[2] * m1[2, c]) * dlin[i, c]
    return out
