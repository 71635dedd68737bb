"""Argmax refinement (beyond the paper): safe gradient steps on the vertex positions with exact palette
colors, so that the argmax version's edges sit where exact colors need them.

ALPS reads its argmax version off the field after optimizing the softmax render (Sec. 3.2): the geometry
was shaped for blended colors, and snapping them to the palette costs fidelity (3 dB PSNR on the gallery).
Here each face takes the palette color that fits the guidance's target image best — least squares over
its pixels, which is the palette color nearest (sRGB) to the face's mean target color — reassigned every
few steps; with a guidance that has no target image (score distillation), the field's argmax. The
positions then follow the guidance, plus a plain sRGB squared error against that target (the error PSNR
measures; alone, the guidance's blurred levels barely see a one-pixel edge offset), under a fairness
constraint: the weight of the mean-fairness term
(1 − mean 4√3·A/(a² + b² + c²), the measured fairness itself) adapts every step by dual ascent so that
the mean fairness settles at `fairness` (or where it started, when that is lower) rather than being traded
away for fidelity. Every step goes through
the same line search as the main loop.

Examples
--------
>>> import numpy as np
>>> from lowpoly.mesh import Mesh
>>> m = Mesh([[0, 0], [4, 0], [4, 4], [0, 4]], [[0, 1, 2], [0, 2, 3]], 4, 4)
>>> target = np.zeros((4, 4, 3), np.float32); target[2:, :] = 1.0  # white bottom half
>>> palette_assignment(m.vertices, m.faces, 4, 4, target, np.array([[0.0, 0, 0], [1.0, 1, 1]])).tolist()
[0, 1]
"""

from __future__ import annotations

import math

import numpy as np
import torch

from ..color.faces import face_colors
from ..mesh import Mesh
from .modes import mirror as mirrored
from .regularizers import mean_fairness
from .state import State


def palette_assignment(
    vertices: np.ndarray,
    faces: np.ndarray,
    width: float,
    height: float,
    target: np.ndarray,
    palette: np.ndarray,
    mirror: bool = False,
) -> np.ndarray:
    """(F,) index of the palette color with the least squared error over each face's pixels of `target`.

    `vertices` are in a `width` × `height` domain, `target` is any resolution of it. With `mirror` the mesh is
    the left half of a symmetric result (the domain is 2·width wide) and a face and its mirror twin share
    one color, chosen over the pixels of both."""
    mesh = Mesh(np.asarray(vertices, np.float64), np.asarray(faces, np.int64), width, height)
    n = mesh.n_faces
    mean = face_colors(mirrored(mesh) if mirror else mesh, target, "mean")
    if mirror:  # twins have mirrored shapes, so (up to a pixel) equal pixel counts
        mean = 0.5 * (mean[:n] + mean[n:])
    pal = np.asarray(palette, np.float64)
    return np.argmin(((mean[:, None, :] - pal[None]) ** 2).sum(-1), axis=1)


def refine(
    state: State,
    V: torch.Tensor,
    color_field,
    guidance,
    *,
    steps: int,
    lr: float,
    border_weight: float,
    min_area: float,
    min_angle: float,
    fairness: float = 0.905,
    pixel_weight: float = 10.0,
    reassign: int = 5,
    on_step=None,
) -> tuple[torch.Tensor, np.ndarray]:
    """`steps` refinement steps from positions `V` on the optimizer's `state` (with its canvas); (positions,
    palette indices).

    `min_angle` is in radians; `pixel_weight` weighs a plain sRGB squared error against the guidance's
    target image on top of the guidance (the error PSNR measures); `on_step(step, loss, V)` is called after
    every step."""
    pal = color_field.palette
    target = getattr(guidance, "image", None)
    target_np = None
    if target is not None:
        target = target.detach().float()
        target_np = target.cpu().numpy()
    mirror = state.mirror
    m = state.mesh
    V = torch.nn.Parameter(V.detach().clone())
    opt = torch.optim.Adam([V], lr=lr)
    lam, idx = 0.01, None

    def assign():
        with torch.no_grad():
            if target_np is None:
                return color_field.argmax(state.barycenters(V.detach())).cpu().numpy()
            return palette_assignment(
                V.detach().cpu().numpy(), m.faces, m.width, m.height, target_np, pal.cpu().numpy(), mirror
            )

    with torch.no_grad():  # a mesh that starts under the target keeps its own fairness instead
        goal = min(float(fairness), float(mean_fairness(V, state.faces)))
    for step in range(steps):
        if step % reassign == 0:
            idx = assign()
            colors = pal[torch.as_tensor(idx, device=pal.device)]
        img = state.render(V, colors)
        g = guidance(img)
        if target is not None and pixel_weight > 0:
            g = g + pixel_weight * ((img - target) ** 2).mean()
        q = mean_fairness(V, state.faces)
        loss = g + lam * (1.0 - q) + border_weight * state.border_loss(V)
        state.safe_update(V, loss, (opt,), min_area, min_angle)
        # dual ascent on the fairness weight: up while the mean fairness is under the target, down above
        lam = min(1.0, max(1e-4, lam * math.exp(10.0 * (goal - float(q.detach())))))
        if on_step is not None:
            on_step(step, float(g.detach()), V)
    return V.detach(), assign()
