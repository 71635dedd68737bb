"""A differentiable, flat-shaded, anti-aliased triangle rasterizer in pure torch (CPU and CUDA).

Every (face, pixel) pair inside a face's padded bounding box gets a coverage
``clamp(0.5 + d, 0, 1)``, where d is the pixel centre's smallest signed distance (in pixels) to the face's
three edge lines. A pixel's color is the coverage-weighted mean of its faces' colors. Only pairs in the
one-pixel band around an edge (|d| < 0.5) carry a gradient with respect to the vertex positions: pixels deep
inside a face take its color directly (gradient for the color only), and pixels outside are dropped. On a
valid tiling the two faces on each side of an edge have opposite distances, so their coverages sum to one and
the normalisation only matters near vertices. On the CPU the pairs are split into inner and band ones by a
compiled loop (numba) that never materialises the whole boxes: fitting 489 faces at 512² went from ~210 to
~55 ms per forward and backward pass (one thread); elsewhere torch does the split.

Examples
--------
>>> import torch
>>> v = torch.tensor([[0.0, 0.0], [8.0, 0.0], [8.0, 8.0], [0.0, 8.0]], requires_grad=True)
>>> f = torch.tensor([[0, 1, 2], [0, 2, 3]])
>>> c = torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
>>> img = rasterize(v, f, c, 8, 8)
>>> tuple(img.shape), round(float(img.detach().sum(dim=2).mean()), 6)
((8, 8, 3), 1.0)
"""

from __future__ import annotations

import numpy as np
import torch
from numba import njit

from .fused import Blend


def _edge_lines(tri: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Unit inward normals (F×3×2) and offsets (F×3) of each face's edges: d(p) = n·p − o > 0 inside.

    Faces are positive, cross(b − a, c − a) > 0 with y down; the inward normal of edge p→q is (−e_y, e_x)."""
    p = tri
    q = tri.roll(-1, dims=1)
    e = q - p
    n = torch.stack([-e[..., 1], e[..., 0]], dim=-1)
    n = n / n.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    return n, (n * p).sum(-1)


@torch.no_grad()
def _pairs(tri: torch.Tensor, width: int, height: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(face, pixel x, pixel y) of every pixel whose centre lies within half a pixel of a face's bounding box
    (a centre further out has d <= -0.5 and no coverage)."""
    dev = tri.device
    lo = tri.min(dim=1).values
    hi = tri.max(dim=1).values
    x0 = (lo[:, 0] - 1.0).ceil().clamp(0, width - 1).long()
    x1 = hi[:, 0].floor().clamp(0, width - 1).long()
    y0 = (lo[:, 1] - 1.0).ceil().clamp(0, height - 1).long()
    y1 = hi[:, 1].floor().clamp(0, height - 1).long()
    bw = x1 - x0 + 1
    count = bw * (y1 - y0 + 1)
    fid = torch.repeat_interleave(torch.arange(len(tri), device=dev), count)
    start = torch.cumsum(count, 0) - count
    local = torch.arange(int(count.sum()), device=dev) - start[fid]
    w = bw[fid]
    row = torch.div(local, w, rounding_mode="floor")
    return fid, x0[fid] + (local - row * w), y0[fid] + row


@njit(cache=True)
def _classify_kernel(coef, x0, x1, y0, y1, width, inner_f, inner_p, band_f, band_p, band_x, band_y):
    # one pass over every face's box: pairs deep inside (d >= 0.5) and in the band (-0.5 < d < 0.5)
    ni = 0
    nb = 0
    for f in range(len(coef)):
        c = coef[f]
        for y in range(y0[f], y1[f] + 1):
            cy = y + 0.5
            for x in range(x0[f], x1[f] + 1):
                cx = x + 0.5
                d = min(
                    c[0] * cx + c[1] * cy - c[6], c[2] * cx + c[3] * cy - c[7], c[4] * cx + c[5] * cy - c[8]
                )
                if d >= 0.5:
                    inner_f[ni] = f
                    inner_p[ni] = y * width + x
                    ni += 1
                elif d > -0.5:
                    band_f[nb] = f
                    band_p[nb] = y * width + x
                    band_x[nb] = cx
                    band_y[nb] = cy
                    nb += 1
    return ni, nb


@torch.no_grad()
def _classified(tri: torch.Tensor, coef: torch.Tensor, width: int, height: int):
    """(inner faces, inner pixels, band faces, band pixels, band centres x, y) of the (face, pixel) pairs of
    `_pairs`, split by the pixel centre's distance d: inner (d >= 0.5, full coverage) and band (|d| < 0.5);
    the rest are dropped. On the CPU a compiled loop does this without materialising every pair of the boxes."""
    lo = tri.min(dim=1).values
    hi = tri.max(dim=1).values
    x0 = (lo[:, 0] - 1.0).ceil().clamp(0, width - 1).long().numpy()
    x1 = hi[:, 0].floor().clamp(0, width - 1).long().numpy()
    y0 = (lo[:, 1] - 1.0).ceil().clamp(0, height - 1).long().numpy()
    y1 = hi[:, 1].floor().clamp(0, height - 1).long().numpy()
    total = int(((x1 - x0 + 1).clip(0) * (y1 - y0 + 1).clip(0)).sum())
    inner_f = np.empty(total, np.int64)
    inner_p = np.empty(total, np.int64)
    band_f = np.empty(total, np.int64)
    band_p = np.empty(total, np.int64)
    c = np.ascontiguousarray(coef.numpy())
    band_x = np.empty(total, c.dtype)
    band_y = np.empty(total, c.dtype)
    ni, nb = _classify_kernel(c, x0, x1, y0, y1, width, inner_f, inner_p, band_f, band_p, band_x, band_y)
    out = ((inner_f, ni), (inner_p, ni), (band_f, nb), (band_p, nb), (band_x, nb), (band_y, nb))
    return tuple(torch.from_numpy(a[:n]) for a, n in out)


def rasterize(
    vertices: torch.Tensor,
    faces: torch.Tensor,
    colors: torch.Tensor,
    width: int,
    height: int,
    background: float = 0.0,
) -> torch.Tensor:
    """Render positive triangles to an (height, width, C) image, differentiable in vertices and colors.

    Parameters
    ----------
    vertices : (V, 2) tensor
        Positions in output pixels (x right, y down; pixel (i, j) has its centre at (j + 0.5, i + 0.5)).
    faces : (F, 3) long tensor
        Positively oriented faces (see `lowpoly.geometry`).
    colors : (F, C) tensor
        Flat color of each face.
    width, height : int
        Output size.
    background : float
        Value of pixels no face covers.
    """
    dev = vertices.device
    dt = vertices.dtype
    tri = vertices.index_select(0, faces.reshape(-1)).reshape(-1, 3, 2)
    n, o = _edge_lines(tri)
    coef = torch.cat([n.reshape(-1, 6), o], dim=1)  # per face: n0x n0y n1x n1y n2x n2y o0 o1 o2
    if dev.type == "cpu":  # one compiled pass each way (lowpoly.optimize.fused) over the pairs
        pairs = _classified(tri.detach(), coef.detach(), width, height)
        return Blend.apply(coef, colors, pairs, width * height, background).reshape(height, width, -1)
    fid, px, py = _pairs(tri.detach(), width, height)
    cx = px.to(dt) + 0.5
    cy = py.to(dt) + 0.5
    pix = py * width + px
    with torch.no_grad():
        c = coef.detach()[fid]
        d = torch.minimum(
            torch.minimum(c[:, 0] * cx + c[:, 1] * cy - c[:, 6], c[:, 2] * cx + c[:, 3] * cy - c[:, 7]),
            c[:, 4] * cx + c[:, 5] * cy - c[:, 8],
        )
    inner = d >= 0.5
    band = (d > -0.5) & ~inner
    pairs = fid[inner], pix[inner], fid[band], pix[band], cx[band], cy[band]
    return _blend(coef, colors, pairs, width * height, background).reshape(height, width, -1)


def _blend(coef, colors, pairs, npx: int, background: float) -> torch.Tensor:
    """(npx, C) pixels of the inner and band pairs (`_classified`) in torch ops, differentiable through
    autograd (what `lowpoly.optimize.fused.Blend` computes on the CPU in one pass)."""
    inf, inp, bf, bp, bx, by = pairs
    dev = colors.device
    # band pairs: distances recomputed with autograd so positions get gradients; index_select rather than
    # fancy indexing, since its backward is a fast index_add instead of an accumulating index_put
    cb = coef.index_select(0, bf)
    db = torch.minimum(
        torch.minimum(cb[:, 0] * bx + cb[:, 1] * by - cb[:, 6], cb[:, 2] * bx + cb[:, 3] * by - cb[:, 7]),
        cb[:, 4] * bx + cb[:, 5] * by - cb[:, 8],
    )
    cov = (0.5 + db).clamp(0.0, 1.0).to(colors.dtype)
    C = colors.shape[1]
    total = torch.zeros(npx, device=dev, dtype=colors.dtype)
    total = total.index_add(0, inp, torch.ones(len(inp), device=dev, dtype=colors.dtype))
    total = total.index_add(0, bp, cov)
    acc = torch.zeros(npx, C, device=dev, dtype=colors.dtype)
    acc = acc.index_add(0, inp, colors.index_select(0, inf))
    acc = acc.index_add(0, bp, cov[:, None] * colors.index_select(0, bf))
    covered = total > 1e-6
    return torch.where(
        covered[:, None], acc / total.clamp_min(1e-6)[:, None], torch.full_like(acc, float(background))
    )
