"""Guidance: what the optimizer is steered by, as a differentiable ``loss(rendered) -> scalar``.

ALPS (Sec. 3.3) steers with score distillation; the default here is `ImageGuidance`, a perceptual
image-space loss against the input (the palette-mapped input when a palette is given): Oklab error at
several blur scales (a box pyramid) — coarse scales reward getting regions right rather than copying
pixels — plus an edge term matching Oklab lightness gradients, which pulls mesh edges onto image edges.
Any callable with the `Guidance` signature plugs in (score distillation is one).

Examples
--------
>>> import torch
>>> target = torch.rand(32, 32, 3)
>>> g = ImageGuidance(target)
>>> float(g(target)) < 1e-9 < float(g(torch.zeros(32, 32, 3)))
True
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import torch
import torch.nn.functional as F

from .fused import PyramidLoss, oklab, oklab_backward

_M1 = torch.tensor(
    [
        [0.4122214708, 0.5363325363, 0.0514459929],
        [0.2119034982, 0.6806995451, 0.1073969566],
        [0.0883024619, 0.2817188376, 0.6299787005],
    ]
)
_M2 = torch.tensor(
    [
        [0.2104542553, 0.7936177850, -0.0040720468],
        [1.9779984951, -2.4285922050, 0.4505937099],
        [0.0259040371, 0.7827717662, -0.8086757660],
    ]
)


class Guidance(Protocol):
    """Anything that scores a rendered (H, W, 3) sRGB tensor with a differentiable scalar loss."""

    def __call__(self, image: torch.Tensor) -> torch.Tensor: ...


def _oklab_torch(rgb, m1, m2):
    """(Oklab, d linear / d sRGB, d cube root / d lms) of an (..., 3) sRGB tensor in torch ops."""
    c = rgb.clamp(0.0, 1.0)
    low = c <= 0.04045
    u = c.mul(1.0 / 1.055).add_(0.055 / 1.055)  # >= 0.052: no clamp needed
    high = u.pow(2.4)
    lin = torch.where(low, c * (1.0 / 12.92), high)
    dlin = torch.where(low, 1.0 / 12.92, high.div_(u).mul_(2.4 / 1.055))
    dlin.mul_(rgb == c)  # the clamp cuts the gradient outside [0, 1]
    s = lin @ m1.T
    cube = s.clamp_min(1e-9).pow_(1.0 / 3.0)
    dcube = cube.square().mul_(3.0).reciprocal_().masked_fill_(s < 1e-9, 0.0)  # black: clamped, no gradient
    return cube @ m2.T, dlin, dcube


class Oklab(torch.autograd.Function):
    """`srgb_to_oklab` as an autograd function, with its derivatives taken in the forward pass from the
    powers it computes anyway (d u^2.4 = 2.4·u^2.4/u, d s^(1/3) = 1/(3·s^(2/3))): the backward is two 3×3
    products and no further powers, where autograd would take a power per element for each of the two."""

    @staticmethod
    def forward(ctx, rgb):
        m1, m2 = _M1.to(rgb), _M2.to(rgb)
        if rgb.device.type == "cpu":  # compiled, one pass (lowpoly.optimize.fused)
            x = np.ascontiguousarray(rgb.detach().numpy().reshape(-1, 3))
            width = rgb.shape[-2] if rgb.dim() >= 3 else 1
            lab, dlin, dcube = (
                torch.from_numpy(a).reshape(rgb.shape) for a in oklab(x, m1.numpy(), m2.numpy(), width)
            )
        else:
            lab, dlin, dcube = _oklab_torch(rgb, m1, m2)
        ctx.save_for_backward(dlin, dcube, m1, m2)
        return lab

    @staticmethod
    def backward(ctx, grad):
        dlin, dcube, m1, m2 = ctx.saved_tensors
        if grad.device.type == "cpu":
            g = np.ascontiguousarray(grad.detach().numpy().reshape(-1, 3), dlin.numpy().dtype)
            flat = (a.numpy().reshape(-1, 3) for a in (dlin, dcube))
            return torch.from_numpy(oklab_backward(g, *flat, m1.numpy(), m2.numpy())).reshape(grad.shape)
        return ((grad @ m2) * dcube) @ m1 * dlin


def srgb_to_oklab(rgb: torch.Tensor) -> torch.Tensor:
    """Differentiable sRGB → Oklab on (..., 3) tensors (Ottosson 2020)."""
    return Oklab.apply(rgb)


def _pool(img: torch.Tensor, k: int) -> torch.Tensor:
    """(C, H, W) → area average over k×k blocks (the blur of one pyramid level; cheap to differentiate)."""
    if k <= 1:
        return img
    return F.avg_pool2d(img[None], k, k, ceil_mode=True, count_include_pad=False)[0]


def _grads(L: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    return L[:, :, 1:] - L[:, :, :-1], L[:, 1:, :] - L[:, :-1, :]


class ImageGuidance:
    """Perceptual loss against a target image: mean_s ‖blur_s(Oklab(r)) − blur_s(Oklab(t))‖² + an edge term.

    The blur scales are the levels of a box pyramid (k×k area averages), which cost far less than Gaussian
    convolutions at the full render size and differentiate as cheaply.

    Parameters
    ----------
    target : (H, W, 3) tensor
        sRGB target at the render resolution.
    scales : sequence of int
        Pyramid factors k (1 = unblurred).
    edge_weight : float
        Weight of the Oklab-lightness gradient term, taken at the `edge_scale` level.
    """

    def __init__(
        self, target: torch.Tensor, scales=(1, 2, 4, 8), edge_weight: float = 0.5, edge_scale: int = 2
    ):
        self.image = target.float()  # sRGB, read by the argmax refinement (lowpoly.optimize.refine)
        self.scales = tuple(int(s) for s in scales)
        self.edge_weight = float(edge_weight)
        self.edge_scale = int(edge_scale)
        lab = srgb_to_oklab(target.float()).permute(2, 0, 1)
        self.target = [_pool(lab, s) for s in self.scales]
        self.target_edges = _grads(_pool(lab[:1], self.edge_scale))
        # the same targets (H, W, C)-major for the compiled loss (lowpoly.optimize.fused), used on the CPU
        # when every level the edge term differentiates is at least 2 × 2 (a smaller one has no mean)
        q = self.target_edges[0]
        self._fused = target.device.type == "cpu" and min(q.shape[1], q.shape[2] + 1) >= 2
        self._levels = [
            (s, t.permute(1, 2, 0).double().contiguous().numpy())
            for s, t in zip(self.scales, self.target, strict=True)
        ]
        self._edges = (self.edge_scale, *(t[0].double().contiguous().numpy() for t in self.target_edges))

    def __call__(self, image: torch.Tensor) -> torch.Tensor:
        if self._fused and image.device.type == "cpu":
            return PyramidLoss.apply(srgb_to_oklab(image), self._levels, self._edges, self.edge_weight)
        lab = srgb_to_oklab(image).permute(2, 0, 1)
        loss = sum(((_pool(lab, s) - t) ** 2).mean() for s, t in zip(self.scales, self.target, strict=True))
        loss = loss / len(self.scales)
        if self.edge_weight > 0:
            gx, gy = _grads(_pool(lab[:1], self.edge_scale))
            tx, ty = self.target_edges
            loss = loss + self.edge_weight * (((gx - tx) ** 2).mean() + ((gy - ty) ** 2).mean())
        return loss
