"""Mesh regularizers of ALPS (Sec. 3.3, Eq. 5): triangle fairness and border sliding (the palette term is
`ColorField.palette_loss`).

Examples
--------
>>> import math, torch
>>> h = math.sqrt(3) / 2
>>> v = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.5, h]], dtype=torch.float64)
>>> float(fairness_loss(v, torch.tensor([[0, 2, 1]]))) < 1e-12
True
"""

from __future__ import annotations

import math

import torch


def face_angles(vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """(F, 3) corner angles (radians), differentiable; column k is the angle at corner k."""
    tri = vertices.index_select(0, faces.reshape(-1)).reshape(-1, 3, 2)
    u = tri.roll(-1, dims=1) - tri
    w = tri.roll(1, dims=1) - tri
    cross = (u[..., 0] * w[..., 1] - u[..., 1] * w[..., 0]).abs()
    dot = (u * w).sum(-1)
    return torch.atan2(cross, dot)


def fairness_loss(vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """L_fairness = Σ_f Σ_{v∈f} (θ_v − π/3)², here averaged over faces so its weight does not depend on F."""
    return ((face_angles(vertices, faces) - math.pi / 3) ** 2).sum(1).mean()


def border_loss(
    vertices: torch.Tensor, index: torch.Tensor, axis: torch.Tensor, value: torch.Tensor
) -> torch.Tensor:
    """L_border = Σ_i (v[index_i, axis_i] − value_i)²: constrained vertices stay on their lines (border sides,
    or a symmetry axis). The optimizer also projects onto those lines after each step, so this term only
    carries the paper's soft form."""
    if len(index) == 0:
        return vertices.sum() * 0.0
    return ((vertices[index, axis] - value) ** 2).sum()


def mean_fairness(vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """Differentiable mean over faces of 4·√3·area / (a² + b² + c²) (1 = equilateral; `lowpoly.metrics`)."""
    tri = vertices.index_select(0, faces.reshape(-1)).reshape(-1, 3, 2)
    e = tri.roll(-1, dims=1) - tri
    area = 0.5 * (e[:, 0, 0] * (-e[:, 2, 1]) - e[:, 0, 1] * (-e[:, 2, 0]))
    return (4.0 * math.sqrt(3.0) * area / (e**2).sum((1, 2)).clamp_min(1e-12)).mean()
