"""The no-inversion line search of ALPS (Sec. 3.3, Eq. 6–7), with a minimum area and a minimum angle.

A face is acceptable at new positions when its signed area is at least ``min(min_area, previous area)`` and
its smallest angle at least ``min(min_angle, previous smallest angle)``: no face may become inverted, smaller
than the threshold, or sharper than the threshold, and a face already under a threshold may not get worse.
So the previous positions are always acceptable and the search always ends. When the full step fails, the
vertices of failing faces are flagged and held; the others take the largest α ∈ {1, ½, ¼, …, 0} that keeps
every face acceptable (Eq. 6); then the flagged ones take the largest such β (Eq. 7).

Because the previous mesh tiles the domain and no face inverts (and border vertices stay on their sides),
the new mesh tiles it too (Obs. 3.1): every step keeps the mesh valid.

Examples
--------
>>> import torch
>>> v = torch.tensor([[0.0, 0], [4, 0], [4, 4], [0, 4], [2, 2]], dtype=torch.float64)
>>> f = torch.tensor([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
>>> new = v.clone(); new[4] = torch.tensor([9.0, 2.0])  # would invert two faces
>>> out = safe_step(v, new, f, min_area=0.1)
>>> bool((face_areas(out, f) >= 0.1).all())
True
"""

from __future__ import annotations

import torch


def face_areas(vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """Signed face areas (positive for the project's orientation)."""
    a, b, c = vertices[..., faces[:, 0], :], vertices[..., faces[:, 1], :], vertices[..., faces[:, 2], :]
    ab, ac = b - a, c - a
    return 0.5 * (ab[..., 0] * ac[..., 1] - ab[..., 1] * ac[..., 0])


def min_angles(vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """Smallest corner angle of each face in radians (negative for an inverted face)."""
    tri = vertices[..., faces, :]
    u = tri.roll(-1, dims=-2) - tri
    w = tri.roll(1, dims=-2) - tri
    cross = u[..., 0] * w[..., 1] - u[..., 1] * w[..., 0]
    return torch.atan2(cross, (u * w).sum(-1)).min(dim=-1).values


class _Acceptable:
    """Per-face acceptance test relative to the previous positions."""

    def __init__(self, prev: torch.Tensor, faces: torch.Tensor, min_area: float, min_angle: float):
        self.faces = faces
        self.area_floor = face_areas(prev, faces).clamp(max=float(min_area))
        self.use_angle = min_angle > 0
        if self.use_angle:
            self.angle_floor = min_angles(prev, faces).clamp(max=float(min_angle))

    def __call__(self, v: torch.Tensor) -> torch.Tensor:
        ok = face_areas(v, self.faces) >= self.area_floor
        if self.use_angle:
            ok &= min_angles(v, self.faces) >= self.angle_floor
        return ok


@torch.no_grad()
def safe_step(
    prev: torch.Tensor,
    new: torch.Tensor,
    faces: torch.Tensor,
    min_area: float = 0.0,
    min_angle: float = 0.0,
    halvings: int = 10,
) -> torch.Tensor:
    """Positions between `prev` and `new` (per vertex) that keep every face acceptable (Eq. 6–7).

    Parameters
    ----------
    prev, new : (V, 2) tensors
        Positions before and after the optimizer's step; `prev` must be a valid mesh.
    faces : (F, 3) long tensor
    min_area : float
        Area threshold in px² (the paper's inversion threshold, raised above 0; at least 1e-7 of the squared
        extent, below which `Mesh.validate` calls a face degenerate).
    min_angle : float
        Smallest-angle threshold in radians (0 disables it).
    halvings : int
        Step sizes tried: 1, ½, …, 2^-halvings, then 0.
    """
    extent = float((prev.max(0).values - prev.min(0).values).max())
    min_area = max(float(min_area), 1e-7 * extent**2)  # never let a face shrink to (numerically) nothing
    ok = _Acceptable(prev, faces, min_area, min_angle)
    bad = ~ok(new)
    if not bad.any():
        return new.clone()
    flagged = torch.zeros(len(prev), dtype=torch.bool, device=prev.device)
    flagged[faces[bad].reshape(-1)] = True
    steps = torch.tensor([2.0**-k for k in range(halvings + 1)] + [0.0], dtype=prev.dtype, device=prev.device)
    delta = new - prev
    # every step size is tried at once (one batched test instead of up to `halvings` + 2 in turn); the first
    # acceptable one in the list is taken, as trying them in order would
    moving = torch.where(flagged[:, None], torch.zeros_like(delta), delta)
    cur = _first_ok(ok, prev, moving, steps, fallback=prev)  # Eq. 6: the unflagged vertices
    moving = torch.where(flagged[:, None], delta, torch.zeros_like(delta))
    return _first_ok(ok, cur, moving, steps, fallback=cur)  # Eq. 7: the flagged ones, the others at V^α


def _first_ok(ok: _Acceptable, base: torch.Tensor, delta: torch.Tensor, steps: torch.Tensor, fallback):
    """``base + s·delta`` for the first step size s in `steps` whose positions keep every face acceptable
    (`fallback` when none does)."""
    cands = base[None] + steps[:, None, None] * delta[None]
    good = ok(cands).all(dim=-1)
    if not bool(good.any()):
        return fallback
    return cands[int(torch.nonzero(good)[0, 0])]
