"""A differentiable, flat-shaded, anti-aliased triangle rasterizer in pure torch (CPU and CUDA).

Every (face, pixel) pair inside a face's padded bounding box gets a coverage
``clamp(0.5 + d, 0, 1)``, where d is the pixel centre's smallest signed distance (in pixels) to the face's
three edge lines. A pixel's color is the coverage-weighted mean of its faces' colors. Only pairs in the
one-pixel band around an edge (|d| < 0.5) carry a gradient with respect to the vertex positions: pixels deep
inside a face take its color directly (gradient for the color only), and pixels outside are dropped. On a
valid tiling the two faces on each side of an edge have opposite distances, so their coverages sum to one and
the normalisation only matters near vertices.

Examples
--------
>>> import torch
>>> v = torch.tensor([[0.0, 0.0], [8.0, 0.0], [8.0, 8.0], [0.0, 8.0]], requires_grad=True)
>>> f = torch.tensor([[0, 1, 2], [0, 2, 3]])
>>> c = torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
>>> img = rasterize(v, f, c, 8, 8)
>>> tuple(img.shape), round(float(img.sum(dim=2).mean()), 6)
((8, 8, 3), 1.0)
"""

from __future__ import annotations

import torch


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
def _pairs(tri: torch.Tensor, width: int, height: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(face index, pixel index) of every pixel centre in each face's bounding box padded by one pixel."""
    dev = tri.device
    lo = tri.min(dim=1).values
    hi = tri.max(dim=1).values
    x0 = (lo[:, 0] - 1.0).floor().clamp(0, width - 1).long()
    x1 = (hi[:, 0] + 0.5).floor().clamp(0, width - 1).long()
    y0 = (lo[:, 1] - 1.0).floor().clamp(0, height - 1).long()
    y1 = (hi[:, 1] + 0.5).floor().clamp(0, height - 1).long()
    bw = x1 - x0 + 1
    count = bw * (y1 - y0 + 1)
    fid = torch.repeat_interleave(torch.arange(len(tri), device=dev), count)
    start = torch.cumsum(count, 0) - count
    local = torch.arange(int(count.sum()), device=dev) - start[fid]
    w = bw[fid]
    px = x0[fid] + local % w
    py = y0[fid] + torch.div(local, w, rounding_mode="floor")
    return fid, py * width + px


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
    tri = vertices.index_select(0, faces.reshape(-1)).reshape(-1, 3, 2)
    n, o = _edge_lines(tri)
    fid, pix = _pairs(tri.detach(), width, height)
    centres = torch.stack([(pix % width).to(vertices.dtype) + 0.5, (pix // width).to(vertices.dtype) + 0.5], 1)
    with torch.no_grad():
        d = ((n.detach()[fid] * centres[:, None, :]).sum(-1) - o.detach()[fid]).min(dim=1).values
    inner = d >= 0.5
    band = (d > -0.5) & ~inner
    # band pairs: distances recomputed with autograd so positions get gradients
    bf, bp = fid[band], pix[band]
    # index_select, not fancy indexing: its backward is a fast index_add rather than an accumulating index_put
    nb = n.reshape(-1, 6).index_select(0, bf).reshape(-1, 3, 2)
    ob = o.index_select(0, bf)
    db = ((nb * centres[band][:, None, :]).sum(-1) - ob).min(dim=1).values
    cov = (0.5 + db).clamp(0.0, 1.0)
    inf, inp = fid[inner], pix[inner]
    npx = width * height
    C = colors.shape[1]
    total = torch.zeros(npx, device=dev, dtype=colors.dtype)
    total = total.index_add(0, inp, torch.ones(len(inp), device=dev, dtype=colors.dtype))
    total = total.index_add(0, bp, cov.to(colors.dtype))
    acc = torch.zeros(npx, C, device=dev, dtype=colors.dtype)
    acc = acc.index_add(0, inp, colors.index_select(0, inf))
    acc = acc.index_add(0, bp, cov[:, None].to(colors.dtype) * colors.index_select(0, bf))
    covered = total > 1e-6
    out = torch.where(covered[:, None], acc / total.clamp_min(1e-6)[:, None],
                      torch.full_like(acc, float(background)))
    return out.reshape(height, width, C)
