"""The optimizer's state: one topology of the mesh being optimized, as torch tensors, with what a step needs
from it — the render the loss sees, the faces' barycenters for the color field, the border projection and
the safe update. The main loop (`lowpoly.optimize.optimizer`), the argmax refinement
(`lowpoly.optimize.refine`) and the faithful fit (`lowpoly.optimize.fit`) all step a `State`.

A state is rebuilt after every change of topology (a simplification round, edge flips): `State.rebuilt`
keeps the device, the mirror mode and the canvas. The positions being optimized are a separate tensor
(an ``nn.Parameter`` with its own Adam state, restarted with each topology; `State.positions` makes them)
so that a step's arithmetic is plain to read where it happens.

Examples
--------
>>> import torch
>>> from lowpoly.optimize.modes import grid_mesh
>>> s = State(grid_mesh(8, 8, 8), canvas=Canvas.of(8, 8, 16, mirror=False))
>>> V, opt = s.positions(lr=0.1)
>>> s.render(V, torch.ones(8, 3)).shape, s.barycenters(V).shape
(torch.Size([16, 16, 3]), torch.Size([8, 2]))
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from .. import geometry
from ..mesh import Mesh
from .line_search import safe_step
from .raster import rasterize
from .regularizers import border_loss


@dataclass(frozen=True)
class Canvas:
    """The render the loss sees: positions (working pixels) times `scale` on a `size` (w, h) raster, and the
    full domain (w, h; twice the width in mirror mode) that the color field's barycenters are relative to."""

    scale: float
    size: tuple[int, int]
    domain: torch.Tensor

    @classmethod
    def of(cls, width: float, height: float, render_size: int, mirror: bool, device="cpu") -> Canvas:
        """The canvas of a `width` × `height` working domain (the left half in `mirror` mode) whose render
        has `render_size` pixels on its longer side."""
        full_w = width * (2 if mirror else 1)
        scale = render_size / max(full_w, height)
        size = (max(2, int(round(full_w * scale))), max(2, int(round(height * scale))))
        domain = torch.tensor([full_w, height], dtype=torch.float64, device=torch.device(device))
        return cls(scale, size, domain)


class State:
    """Torch tensors of the current topology: `V` (the mesh's positions, float64), `faces`, the border
    `sides` and `corner`s, the `locked` vertices and the border term's targets; the `canvas` (optional: only
    `render` and `barycenters` need it)."""

    def __init__(
        self,
        mesh: Mesh,
        locked: np.ndarray | None = None,
        dev="cpu",
        mirror: bool = False,
        canvas: Canvas | None = None,
    ):
        self.mesh = mesh
        self.dev = dev = torch.device(dev)
        self.mirror = mirror
        self.canvas = canvas
        self.has_locked = locked is not None  # the simplifier is told of locked vertices only when there are
        self.V = torch.tensor(mesh.vertices, dtype=torch.float64, device=dev)
        self.faces = torch.tensor(mesh.faces, dtype=torch.long, device=dev)
        tol = 1e-9 * max(mesh.width, mesh.height)
        sides = geometry.border_sides(mesh.vertices, mesh.width, mesh.height, tol)
        self.sides = torch.tensor(sides, device=dev)
        self.corner = torch.tensor(sides.sum(1) >= 2, device=dev)
        self.locked = torch.zeros(len(mesh.vertices), dtype=torch.bool, device=dev)
        if locked is not None:
            self.locked |= torch.tensor(np.asarray(locked, bool), device=dev)
        idx, ax, val = [], [], []
        for k, (a, value) in enumerate(((0, 0.0), (1, 0.0), (0, mesh.width), (1, mesh.height))):
            on = np.flatnonzero(sides[:, k])
            idx.append(on)
            ax.append(np.full(len(on), a))
            val.append(np.full(len(on), value))
        self.b_idx = torch.tensor(np.concatenate(idx), dtype=torch.long, device=dev)
        self.b_ax = torch.tensor(np.concatenate(ax), dtype=torch.long, device=dev)
        self.b_val = torch.tensor(np.concatenate(val), dtype=torch.float64, device=dev)
        if mirror:  # render the mirror image too: vertices x → 2·w − x, faces reversed
            n = len(self.V)
            self.mirror_faces = torch.cat([self.faces, (self.faces + n)[:, [0, 2, 1]]])
        else:
            self.mirror_faces = None

    def rebuilt(self, mesh: Mesh, locked: np.ndarray | None = None) -> State:
        """The state of a new topology `mesh` on the same device, mirror mode and canvas."""
        return State(mesh, locked, self.dev, self.mirror, self.canvas)

    def positions(self, lr: float) -> tuple[torch.nn.Parameter, torch.optim.Adam]:
        """Fresh positions to optimize (a copy of `V`) and their Adam optimizer with step size `lr`."""
        V = torch.nn.Parameter(self.V.clone())
        return V, torch.optim.Adam([V], lr=lr)

    def locked_array(self) -> np.ndarray | None:
        """The locked vertices as a bool array, or None when none were given."""
        return self.locked.cpu().numpy() if self.has_locked else None

    def render(self, V: torch.Tensor, colors: torch.Tensor) -> torch.Tensor:
        """The (h, w, 3) render of positions `V` with face `colors` on the canvas (its mirror image beside
        it in mirror mode)."""
        c = self.canvas
        w, h = c.size
        # render in float32; the positions themselves stay float64 for exact checks
        Vr = (V * c.scale).float()
        colors = colors.float()
        if self.mirror_faces is None:
            return rasterize(Vr, self.faces, colors, w, h)
        mv = torch.stack([2 * self.mesh.width * c.scale - Vr[:, 0], Vr[:, 1]], 1)
        return rasterize(torch.cat([Vr, mv]), self.mirror_faces, torch.cat([colors, colors]), w, h)

    def barycenters(self, V: torch.Tensor) -> torch.Tensor:
        """(F, 2) float32 barycenters of the faces at positions `V`, relative to the canvas' domain."""
        faces = self.faces
        return (V.index_select(0, faces.reshape(-1)).reshape(-1, 3, 2).mean(1) / self.canvas.domain).float()

    @torch.no_grad()
    def project(self, prev: torch.Tensor, new: torch.Tensor) -> torch.Tensor:
        """Border vertices back on their sides, corners and locked vertices where they were, all inside."""
        m = self.mesh
        out = new.clone()
        s = self.sides
        out[s[:, 0], 0] = 0.0
        out[s[:, 1], 1] = 0.0
        out[s[:, 2], 0] = m.width
        out[s[:, 3], 1] = m.height
        out[:, 0] = out[:, 0].clamp(0.0, m.width)
        out[:, 1] = out[:, 1].clamp(0.0, m.height)
        hold = self.corner | self.locked
        out[hold] = prev[hold]
        return out

    def border_loss(self, V: torch.Tensor) -> torch.Tensor:
        """The soft border term of Eq. 5 for positions `V` of this topology."""
        return border_loss(V, self.b_idx, self.b_ax, self.b_val)

    def safe_update(self, V: torch.Tensor, loss: torch.Tensor, optimizers, min_area: float, min_angle: float):
        """One gradient step of `optimizers` on `loss`, after which `V` is projected (`project`) and cut back
        by the line search (`safe_step`): every iterate stays a valid tiling."""
        for opt in optimizers:
            opt.zero_grad()
        loss.backward()
        prev = V.detach().clone()
        for opt in optimizers:
            opt.step()
        with torch.no_grad():
            V.copy_(safe_step(prev, self.project(prev, V.detach()), self.faces, min_area, min_angle))
