"""Method `alps`: the ALPS optimizer (Wiersma et al., SIGGRAPH 2026, Sec. 3–4) with image guidance.

Saliency density → weighted Voronoi stippling with several times more faces than asked → Delaunay →
color field fitted to the (palette-mapped) image → gradient steps on positions and field under the image
guidance and the regularizers, each step made safe by the line search, with edge-collapse simplification
down to exactly F faces → softmax or argmax palette colors. Structural modes: ``symmetry`` (exact vertical
mirror), ``grid`` (Eulerian grid, fixed topology), ``circle`` (a fixed ring, blue noise inside) and a user
``density`` map.

Examples
--------
>>> import numpy as np
>>> from lowpoly.color.palette import parse_palette
>>> img = np.random.default_rng(0).random((48, 48, 3)).astype(np.float32)
>>> m = alps(img, 32, palette=parse_palette("slowly"), steps=4, grid=True, rng=np.random.default_rng(0))
>>> m.n_faces, m.is_valid()
(32, True)
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .._check import check_device
from ..color.palette import Palette, parse_palette
from ..errors import InputError
from ..image import load_image, resize
from ..mesh import Mesh
from ..optimize.factory import GUIDANCE_OPTIONS, build_guidance, guidance_options
from ..plan import Plan, color_plan
from ..sampling import border_count, border_points
from ..sampling.stipple import saliency_density, stipple
from ..triangulate import delaunay
from .alps_config import ANGLE_TOL, SHARPEN, AlpsConfig
from .registry import Option, register

__all__ = ["alps", "AlpsConfig", "SHARPEN", "initial_mesh", "run"]


def initial_mesh(
    width: int, height: int, faces: int, density: np.ndarray, rng: np.random.Generator, iterations: int = 20
) -> Mesh:
    """Sec. 3.1: stippled interior points, evenly spaced border points, Delaunay; exactly `faces` faces."""
    h = border_count(width, height, faces)
    n_in = (faces - h + 2) // 2
    bp = border_points(width, height, h)
    pts = np.concatenate([bp, stipple(density, n_in, rng, fixed=bp, iterations=iterations)])
    return Mesh(pts, delaunay(pts), width, height)


def _start_faces(faces: int, ratio: float, area: float) -> int:
    """Faces of the initial mesh, which the simplifier brings down to `faces`: `ratio` times more, but no more
    than one per pixel (its stippled points go to distinct pixels, and smaller faces than that would fall
    under the area floor)."""
    return max(faces, min(int(ratio * faces), int(area)))


def _density_map(spec, image: np.ndarray, gamma: float) -> np.ndarray:
    hgt, wid = image.shape[:2]
    if spec is None:
        return saliency_density(image, gamma=gamma)
    d = spec if isinstance(spec, np.ndarray) else load_image(spec)
    d = np.asarray(d, np.float64)
    if d.ndim == 3:
        d = d.mean(axis=2)
    d = resize(d.astype(np.float32), wid, hgt).astype(np.float64)
    if not np.isfinite(d).all() or d.min() < 0 or d.max() <= 0:
        raise InputError("the density map must be a non-negative image with some non-zero pixels")
    d = (d / d.max()) ** float(gamma)
    return 0.9 * d / max(d.mean(), 1e-9) + 0.1


def alps(
    image: np.ndarray,
    faces: int,
    *,
    palette: Palette | None = None,
    colors: str = "argmax",
    rng: np.random.Generator | None = None,
    progress: bool = False,
    guidance=None,
    simplify=None,
    cpu_threads: int | None = 1,
    callback=None,
    both: bool = False,
    config: AlpsConfig | None = None,
    **settings,
) -> Mesh:
    """An ALPS low-poly mesh of exactly `faces` faces over `image` (float sRGB, H×W×3).

    The run's settings are an `AlpsConfig` (`config`), each of whose fields can also be given as a keyword
    (``steps=250``, ``refine_steps=100``, ``symmetry``/``grid``/``circle``, ``density``, ``gamma``,
    ``ratio``, ``render_size``, ``fairness``, ``min_angle``, ``device``, ``plan``, ``detail``, ``sharpen``,
    ``subject``), overriding `config`'s. See the module docstring for the modes.

    `guidance` replaces the default `ImageGuidance` (any ``loss(rendered) -> scalar``); `simplify` the
    default `lowpoly.simplify.simplify`. `cpu_threads` bounds torch's CPU threads during the run (1 by
    default: the steps are small, and on a shared CPU more threads spin against other processes; None keeps
    torch's setting). With `both` the result is a dict of the
    'softmax' and 'argmax' meshes of the same run (Sec. 3.2). `refine_steps` more steps refine the argmax
    version's positions for exact palette colors (`lowpoly.optimize.refine`; 0 = the paper's plain argmax
    of the field on the softmax geometry). `plan` is the color plan the optimizer steers towards
    (`lowpoly.plan`): True makes one from `detail` and `subject`, a `Plan` is used as given, False steers
    towards the palette-mapped photo as the paper does. `sharpen` is the softmax temperature reached by the
    end of the run (1 = the paper's softmax)."""
    cfg = AlpsConfig.of(config, **settings)
    check_device(cfg.device)
    import torch

    cfg.check(image.shape, faces)
    rng = rng or np.random.default_rng(0)
    seed = int(rng.integers(2**31))
    import numba

    threads, nb_threads = torch.get_num_threads(), numba.get_num_threads()
    if cpu_threads:
        # numba's parallel kernels (the plan's face maps, the refinement's face colors) too: their idle
        # threads spinning beside torch's made the default command 3-7x slower on a busy 2-core machine
        torch.set_num_threads(int(cpu_threads))
        numba.set_num_threads(min(int(cpu_threads), numba.config.NUMBA_NUM_THREADS))
    try:
        outs = _alps(
            image,
            faces,
            replace(cfg, refine_steps=cfg.refine_steps if (both or colors == "argmax") else 0),
            palette=palette,
            rng=rng,
            seed=seed,
            progress=progress,
            guidance=guidance,
            simplify=simplify,
            callback=callback,
        )
    finally:
        torch.set_num_threads(threads)
        numba.set_num_threads(nb_threads)
    if both:
        return outs
    return outs["argmax" if colors == "argmax" else "softmax"]


def _start_mesh(cfg: AlpsConfig, wid: int, hgt: int, faces: int, dens: np.ndarray, rng, coarse: bool):
    """The mode's initial mesh (Sec. 3.1, 4.3), its face count to reach, the density the simplifier sees
    and the locked vertices (circle mode); `coarse`: the simplifier brings it down during the steps."""
    from ..optimize.modes import circle_mesh, grid_mesh

    if cfg.symmetry:
        half_w = wid / 2.0
        dsym = 0.5 * (dens + dens[:, ::-1])[:, : max(2, wid // 2)]
        target_faces = faces // 2
        start = _start_faces(target_faces, cfg.ratio, half_w * hgt) if coarse else target_faces
        return initial_mesh(half_w, hgt, start, dsym, rng), target_faces, dsym, None
    if cfg.grid:
        return grid_mesh(wid, hgt, faces), faces, dens, None
    if cfg.circle:
        mesh, locked = circle_mesh(wid, hgt, faces, rng)
        return mesh, faces, dens, locked
    start = _start_faces(faces, cfg.ratio, wid * hgt) if coarse else faces
    return initial_mesh(wid, hgt, start, dens, rng), faces, dens, None


def _alps(image, faces, cfg: AlpsConfig, *, palette, rng, seed, progress, guidance, simplify, callback):
    import torch

    from ..optimize.color_field import ColorField, fit_field
    from ..optimize.guidance import ImageGuidance
    from ..optimize.modes import mirror
    from ..optimize.optimizer import optimize
    from ..optimize.polish import polish
    from ..optimize.rebalance import rebalance
    from ..optimize.straighten import straighten

    torch.manual_seed(seed)
    hgt, wid = image.shape[:2]
    steps, device, symmetry = cfg.steps, cfg.device, cfg.symmetry
    pal = palette if palette is not None else parse_palette("auto:16", image, seed % 1000)
    # the guidance target: the color plan (subject, bold regions, palette colors chosen per part), or with
    # plan=False the input mapped softly onto the palette (Sec. 4.1.1); at the render resolution
    the_plan = cfg.plan if isinstance(cfg.plan, Plan) else None
    if cfg.plan is True:
        the_plan = color_plan(image, pal, subject=cfg.subject, detail=cfg.detail, seed=seed, faces=faces)
    if the_plan is not None and cfg.density is None:
        dens = the_plan.density()
    else:
        dens = _density_map(cfg.density, image, cfg.gamma)
    s = cfg.render_size / max(wid, hgt)
    rw, rh = max(2, int(round(wid * s))), max(2, int(round(hgt * s)))
    target_np = resize(the_plan.rgb if the_plan is not None else pal.map_image(image, "soft"), rw, rh)
    target = torch.tensor(target_np, dtype=torch.float32, device=device)
    field = fit_field(
        ColorField(torch.tensor(pal.colors, dtype=torch.float32), seed=seed).to(device), target, seed=seed
    )
    guide = build_guidance(guidance, ImageGuidance(target), steps=steps, device=device)
    fixed = cfg.grid or cfg.circle
    simplifier = simplify
    if simplifier is None and not fixed:
        try:
            from ..simplify import simplify as simplifier
        except ImportError:  # no simplifier stage: start at F faces and keep the topology
            simplifier = None
    coarse = simplifier is not None and steps > 0  # simplification happens during the steps
    mesh, target_faces, dens_opt, locked = _start_mesh(cfg, wid, hgt, faces, dens, rng, coarse)
    min_area = cfg.min_area(wid, hgt)
    # the line search never shrinks a face below min(min_area, its area before the step), and collapses and
    # flips make none under min_area: on a tiny image whose first mesh already has smaller faces, the floor
    # the result can promise is that mesh's smallest face
    floor = 0.5 * min(min_area, float(mesh.areas.min()))
    opt_cfg = cfg.optimizer(min_area, cfg.refine_steps)
    res = optimize(
        mesh,
        guide,
        field,
        faces=target_faces,
        config=opt_cfg,
        density=dens_opt,
        locked=locked,
        mirror=symmetry,
        fixed_topology=fixed or not coarse,
        simplify=simplifier,
        device=device,
        progress=progress,
        callback=callback,
    )
    outs = {}
    keep = palette is not None
    for mode in ("softmax", "argmax"):
        hard = mode == "argmax"
        idx = res.hard_index if hard else res.soft_index
        if hard and the_plan is not None:  # no one-face confetti, except the plan's kept features
            idx = the_plan.finished_index(res.hard_mesh, image, idx)
        cols = pal.colors[idx] if hard else res.soft_colors
        out = (res.hard_mesh if hard else res.mesh).replace(
            colors=cols, palette=pal if keep else None, palette_index=idx if keep else None
        )
        # the outlines' wobbles straightened, fairer triangles where that changes no pixel, then vertices
        # moved from where they are least needed to where they are most until the fairness target is met;
        # refine_steps=0 keeps the paper's argmax, on the softmax geometry, and the tied modes their ties
        if hard and cfg.refine_steps > 0 and not (symmetry or fixed):
            out = straighten(out, min_area=min_area, min_angle=cfg.min_angle)
            out = polish(out, min_area=min_area, min_angle=cfg.min_angle)
            out = rebalance(out, min_area=min_area, min_angle=cfg.min_angle, target=opt_cfg.refine_fairness)
        if symmetry:
            out = mirror(out)
        # final check: valid, and no sliver under the area floor (a MeshError is a bug, never a warning)
        out.validate(min_area=floor)
        sharp = int((np.degrees(out.angles.min(axis=1)) < cfg.min_angle - ANGLE_TOL).sum())
        out.meta["alps"] = {
            "steps": steps,
            "refine_steps": cfg.refine_steps if hard else 0,
            "loss": res.history[-1][0] if res.history else None,
            "faces_under_min_angle": sharp,
            "min_angle": cfg.min_angle,
        }
        outs[mode] = out
    return outs


def _setting(flag: str, dest: str, type, help: str, **kw) -> Option:
    """alps' `Option` for the `AlpsConfig` field `dest`, its default read from there (written once)."""
    return Option(flag, dest, type, getattr(AlpsConfig, dest), help, **kw)


@register(
    "alps",
    "ALPS optimizer: stippled Delaunay, color field, safe gradient steps, fine-to-coarse simplification",
    options=(
        _setting("--steps", "steps", int, "optimization steps"),
        _setting(
            "--refine-steps",
            "refine_steps",
            int,
            "extra steps fitting the argmax version's geometry to exact palette colors (0: paper's argmax)",
        ),
        _setting("--symmetry", "symmetry", None, "exact vertical mirror symmetry", action="store_true"),
        _setting(
            "--grid",
            "grid",
            None,
            "Eulerian grid, fixed topology (needs an even --faces)",
            action="store_true",
        ),
        _setting(
            "--circle", "circle", None, "a fixed ring of vertices; only the inside moves", action="store_true"
        ),
        _setting(
            "--density", "density", str, "grayscale image: where to put detail (white = more)", metavar="MAP"
        ),
        _setting("--gamma", "gamma", float, "density contrast (> 1 concentrates detail)"),
        _setting("--fairness", "fairness", float, "weight of the triangle-fairness term"),
        _setting(
            "--no-plan",
            "plan",
            None,
            "no color plan: steer towards the palette-mapped photo (the paper's image guidance)",
            action="store_false",
        ),
        _setting("--device", "device", str, "torch device: cpu or cuda"),
        *GUIDANCE_OPTIONS,
    ),
    default_stat="mean",
)
def run(image, faces, coloring, rng, progress, **options):
    options = guidance_options(image, options, rng)  # --guidance sds ...: models loaded and checked here
    return alps(
        image, faces, palette=coloring.palette, colors=coloring.colors, rng=rng, progress=progress, **options
    )
