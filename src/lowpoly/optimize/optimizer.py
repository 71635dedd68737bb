"""The ALPS optimization loop (Sec. 3.3–3.4): gradient steps on vertex positions and the color field under a
guidance loss and the regularizers of Eq. 5, every step made safe by the no-inversion line search, with
fine-to-coarse edge-collapse simplification every few steps down to exactly F faces.

Positions live in the working image's pixels; the loss is computed on a render at a reduced resolution
(`render_size` on the longer side), which keeps a step cheap. Border vertices slide on their sides and corners
stay (a projection after every step, on top of the paper's soft border term); locked vertices never move.

Examples
--------
>>> import numpy as np, torch
>>> from lowpoly.mesh import Mesh
>>> from lowpoly.optimize.color_field import ColorField
>>> from lowpoly.optimize.guidance import ImageGuidance
>>> from lowpoly.optimize.modes import grid_mesh
>>> m = grid_mesh(32, 32, 32)
>>> pal = torch.tensor([[0.0, 0, 0], [1.0, 1, 1]])
>>> target = torch.zeros(32, 32, 3); target[:, 16:] = 1
>>> r = optimize(m, ImageGuidance(target), ColorField(pal), faces=32, steps=5, render_size=32)
>>> r.mesh.n_faces, r.mesh.is_valid()
(32, True)
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from ..errors import MeshError
from ..mesh import Mesh
from .color_field import ColorField
from .config import OptimizeConfig, Weights
from .flips import delaunay_flips
from .guidance import Guidance
from .refine import refine
from .regularizers import fairness_loss
from .state import Canvas, State


def _renamed(old: str, new: str) -> property:
    def get(self):
        warnings.warn(f"Result.{old} is deprecated; use Result.{new}", DeprecationWarning, stacklevel=2)
        return getattr(self, new)

    return property(get, doc=f"Deprecated name of `{new}`.")


@dataclass
class Result:
    """The optimized mesh with its softmax colors, the argmax version (its own positions when refined, see
    `lowpoly.optimize.refine`) with its palette indices, and a log of the run.

    The fields were called ``softmax``, ``argmax``, ``argmax_mesh`` and ``field_argmax`` before; those names
    still read (with a DeprecationWarning)."""

    mesh: Mesh  # the softmax version's geometry
    soft_colors: np.ndarray  # F×3 softmax colors (convex palette mixes) of `mesh`'s faces
    hard_index: np.ndarray  # palette index of each face of `hard_mesh`
    history: list = field(default_factory=list)
    hard_mesh: Mesh | None = None  # the argmax version's geometry
    soft_index: np.ndarray | None = None  # the field's argmax (palette index) of each face of `mesh`

    softmax = _renamed("softmax", "soft_colors")
    argmax = _renamed("argmax", "hard_index")
    argmax_mesh = _renamed("argmax_mesh", "hard_mesh")
    field_argmax = _renamed("field_argmax", "soft_index")


def schedule(start: int, end: int, steps: int, rounds: int, until: float = 0.6) -> dict[int, int]:
    """{step: face count} of the fine-to-coarse schedule: `rounds` geometric reductions from `start` to
    exactly `end` faces, spread evenly over the first `until` share of the steps."""
    if start <= end or rounds < 1:
        return {}
    last = max(1, int(until * steps))
    out = {}
    for i in range(1, rounds + 1):
        t = max(1, round(i * last / rounds)) - 1
        out[t] = end if i == rounds else int(round(start * (end / start) ** (i / rounds)))
    return out


def optimize(
    mesh: Mesh,
    guidance: Guidance,
    color_field: ColorField,
    *,
    faces: int,
    config: OptimizeConfig | None = None,
    density: np.ndarray | None = None,
    locked: np.ndarray | None = None,
    mirror: bool = False,
    fixed_topology: bool = False,
    simplify=None,
    device: str | torch.device = "cpu",
    progress: bool = False,
    callback=None,
    **settings,
) -> Result:
    """Optimize `mesh` (and the color field) under `guidance` down to exactly `faces` faces.

    Parameters
    ----------
    mesh : Mesh
        Valid initial mesh over the working domain (the left half in `mirror` mode).
    guidance : Guidance
        ``loss(rendered (H, W, 3) tensor) -> scalar`` at the render resolution.
    color_field : ColorField
        Palette color field (already fitted to the target, Sec. 3.2); it is trained further here.
    faces : int
        Exact face count of the result (of the half mesh in `mirror` mode).
    config : OptimizeConfig, optional
        The settings (steps, render size, step sizes, loss weights, schedule, line-search thresholds,
        refinement, sharpening); each of its fields can also be given as a keyword (``steps=50``), which
        overrides `config`'s.
    density : (H, W) array, optional
        Per-vertex quadric scaling for the simplifier (Sec. 3.4), sampled at the vertices.
    locked : (V,) bool array, optional
        Vertices that never move (circle mode); the simplifier keeps them too.
    mirror : bool
        The mesh is the left half of a vertically symmetric result (Sec. 4.3).
    fixed_topology : bool
        Never simplify (grid and circle modes); `mesh` must then have `faces` faces.
    simplify : callable, optional
        ``simplify(mesh, faces, ...) -> Mesh`` (default `lowpoly.simplify.simplify`).
    device : str or torch.device
        'cpu' or 'cuda'.
    progress : bool
        Show a tqdm bar with the loss and the face count.
    callback : callable, optional
        ``callback(step, mesh)`` after every step with the current (uncolored) mesh, e.g. to check it; the
        step's guidance loss is in ``mesh.meta["loss"]``.
    """
    cfg = replace(config or OptimizeConfig(), **settings)
    steps, lr, refine_steps, min_area = cfg.steps, cfg.lr, cfg.refine_steps, cfg.min_area
    weights = cfg.weights or Weights()  # None: the default weights
    dev = torch.device(device)
    color_field = color_field.to(dev)
    plan = {} if fixed_topology else schedule(mesh.n_faces, faces, steps, cfg.rounds, cfg.until)
    if (fixed_topology or not plan) and mesh.n_faces != faces:
        raise ValueError(
            f"the mesh has {mesh.n_faces} faces but {faces} are asked for and it cannot be "
            "simplified (fixed topology or more faces asked than it has)"
        )
    if plan and simplify is None:
        from ..simplify import simplify  # noqa: PLC0415  (the simplifier is an optional stage)
    min_ang = math.radians(cfg.min_angle)
    state = State(mesh, locked, dev, mirror, Canvas.of(mesh.width, mesh.height, cfg.render_size, mirror, dev))
    V, opt_v = state.positions(lr)
    opt_f = torch.optim.Adam(color_field.parameters(), lr=cfg.field_lr)
    log = _Log(steps + refine_steps, mirror, progress, callback)
    for step in range(steps):
        color_field.temperature = 1.0 - (1.0 - cfg.sharpen) * step / max(steps - 1, 1)
        if step in plan:  # fewer, larger faces; the positions' optimizer starts afresh on the new topology
            state = simplify_round(
                state, V, color_field, plan[step], simplify, density, min_area, cfg.min_angle, cfg.flips
            )
            V, opt_v = state.positions(lr)
        colors = color_field.colors(state.barycenters(V))
        g = guidance(state.render(V, colors))
        loss = (
            g
            + weights.fairness * fairness_loss(V, state.faces)
            + weights.border * state.border_loss(V)
            + weights.palette * color_field.palette_loss()
        )
        state.safe_update(V, loss, (opt_v, opt_f), min_area, min_ang)
        log(step, float(g.detach()), state.mesh, V)
    with torch.no_grad():
        bc = state.barycenters(V.detach())
        soft = np.clip(color_field.colors(bc).double().cpu().numpy(), 0, 1)
        idx = color_field.argmax(bc).cpu().numpy()
    out = state.mesh.replace(vertices=V.detach().cpu().numpy(), colors=soft, palette_index=None)
    hard, field_idx = out, idx
    if refine_steps > 0:
        Vh, idx = refine(
            state,
            V,
            color_field,
            guidance,
            steps=refine_steps,
            lr=lr,
            border_weight=weights.border,
            min_area=min_area,
            min_angle=min_ang,
            fairness=cfg.refine_fairness,
            on_step=lambda k, g, V: log(steps + k, g, state.mesh, V),
        )
        hard = state.mesh.replace(vertices=Vh.cpu().numpy(), colors=soft, palette_index=None)
    log.close()
    return Result(out, soft, idx, log.history, hard, field_idx)


def simplify_round(
    state: State,
    V: torch.Tensor,
    color_field: ColorField,
    faces: int,
    simplify,
    density: np.ndarray | None,
    min_area: float,
    min_angle: float,
    flips: bool,
) -> State:
    """One simplification round (Sec. 3.4): the mesh at positions `V`, colored by the field, collapsed by
    `simplify` to exactly `faces` faces with the line search's thresholds (`density` scaling each vertex's
    quadric, locked vertices kept), then Delaunay flips; the new topology's state."""
    with torch.no_grad():
        cols = color_field.colors(state.barycenters(V.detach())).double().cpu().numpy()
    cur = state.mesh.replace(vertices=V.detach().cpu().numpy(), colors=np.clip(cols, 0, 1))
    locked = state.locked_array()
    wts = None
    if density is not None:  # sampled at the vertices
        dh, dw = density.shape
        vv = cur.vertices
        xi = np.clip((vv[:, 0] / cur.width * dw).astype(int), 0, dw - 1)
        yi = np.clip((vv[:, 1] / cur.height * dh).astype(int), 0, dh - 1)
        wts = density[yi, xi]
    new, vmap, _ = simplify(
        cur,
        faces,
        weights=wts,
        locked=locked,
        safe=True,
        min_area=min_area,
        min_angle=min_angle,
        return_maps=True,
    )
    if new.n_faces != faces:
        raise MeshError([f"the simplifier made {new.n_faces} faces, {faces} were asked for"])
    if flips:
        new = new.replace(faces=delaunay_flips(new.vertices, new.faces, min_area)).validate()
    return state.rebuilt(new, None if locked is None else locked[vmap])


class _Log:
    """The run's history of (guidance loss, faces), the callback and the progress bar, step by step (the
    main loop and the refinement alike)."""

    def __init__(self, total: int, mirror: bool, progress: bool, callback):
        self.history = []
        self.callback = callback
        self.faces_per_face = 2 if mirror else 1  # the bar counts the whole (mirrored) result's faces
        self.bar = None
        if progress:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc="alps", unit="step", leave=False)

    def __call__(self, step: int, g: float, mesh: Mesh, V: torch.Tensor):
        self.history.append((g, mesh.n_faces))
        if self.callback is not None:
            self.callback(
                step, mesh.replace(vertices=V.detach().cpu().numpy(), meta={**mesh.meta, "loss": g})
            )
        if self.bar is not None:
            self.bar.set_postfix(loss=f"{g:.4g}", faces=mesh.n_faces * self.faces_per_face)
            self.bar.update(1)

    def close(self):
        if self.bar is not None:
            self.bar.close()
