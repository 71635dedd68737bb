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

import numpy as np

from .._check import check_device
from ..color.palette import Palette, parse_palette
from ..errors import InputError
from ..image import load_image, resize
from ..mesh import Mesh
from ..optimize.factory import GUIDANCE_OPTIONS, build_guidance, guidance_options
from ..plan import DETAIL, Plan, color_plan
from ..plan.islands import merge_islands
from ..plan.shade import shade
from ..sampling import border_count, border_points
from ..sampling.stipple import saliency_density, stipple
from ..triangulate import delaunay
from .registry import Option, register

SHARPEN = 0.3  # final softmax temperature: the softmax version reads as flat palette colors, as ALPS' do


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
    steps: int = 250,
    symmetry: bool = False,
    grid: bool = False,
    circle: bool = False,
    density=None,
    gamma: float = 1.0,
    ratio: float = 3.0,
    render_size: int = 256,
    fairness: float | None = None,
    min_angle: float = 10.0,
    device: str = "cpu",
    guidance=None,
    simplify=None,
    cpu_threads: int | None = 1,
    callback=None,
    both: bool = False,
    refine_steps: int = 100,
    plan=True,
    detail: float = DETAIL,
    sharpen: float = SHARPEN,
    subject=None,
) -> Mesh:
    """An ALPS low-poly mesh of exactly `faces` faces over `image` (float sRGB, H×W×3).

    `guidance` replaces the default `ImageGuidance` (any ``loss(rendered) -> scalar``); `simplify` the
    default `lowpoly.simplify.simplify`. See the module docstring for the modes. `cpu_threads` bounds
    torch's CPU threads during the run (1 by default: the steps are small, and on a shared CPU more threads
    spin against other processes; None keeps torch's setting). With `both` the result is a dict of the
    'softmax' and 'argmax' meshes of the same run (Sec. 3.2). `refine_steps` more steps refine the argmax
    version's positions for exact palette colors (`lowpoly.optimize.refine`; 0 = the paper's plain argmax
    of the field on the softmax geometry). `plan` is the color plan the optimizer steers towards
    (`lowpoly.plan`): True makes one from `detail` and `subject`, a `Plan` is used as given, False steers
    towards the palette-mapped photo as the paper does. `sharpen` is the softmax temperature reached by the
    end of the run (1 = the paper's softmax)."""
    check_device(device)
    import torch

    if sum(map(bool, (symmetry, grid, circle))) > 1:
        raise InputError("choose at most one of `symmetry`, `grid` and `circle`")
    if symmetry and (image.shape[1] < 16 or image.shape[0] < 8):  # each half gets a mesh of its own
        raise InputError(
            f"`symmetry` needs an image of at least 16 x 8 pixels, got {image.shape[1]} x {image.shape[0]}"
        )
    if symmetry and (faces % 2 or faces < 4):  # each face has a mirror twin, each half tiles its rectangle
        raise InputError(
            f"`symmetry` needs an even face count of at least 4 (each face has a mirror twin), got {faces}"
        )
    if not isinstance(steps, int) or steps < 0:
        raise InputError(f"`steps` must be a whole number >= 0, got {steps!r}")
    if not isinstance(refine_steps, int) or refine_steps < 0:
        raise InputError(f"`refine_steps` must be a whole number >= 0, got {refine_steps!r}")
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
            palette=palette,
            colors=colors,
            rng=rng,
            seed=seed,
            progress=progress,
            steps=steps,
            symmetry=symmetry,
            grid=grid,
            circle=circle,
            density=density,
            gamma=gamma,
            ratio=ratio,
            render_size=render_size,
            fairness=fairness,
            min_angle=min_angle,
            device=device,
            guidance=guidance,
            simplify=simplify,
            callback=callback,
            refine_steps=refine_steps if (both or colors == "argmax") else 0,
            use_plan=plan,
            detail=detail,
            sharpen=sharpen,
            subject=subject,
        )
    finally:
        torch.set_num_threads(threads)
        numba.set_num_threads(nb_threads)
    if both:
        return outs
    return outs["argmax" if colors == "argmax" else "softmax"]


def _alps(
    image,
    faces,
    *,
    palette,
    colors,
    rng,
    seed,
    progress,
    steps,
    symmetry,
    grid,
    circle,
    density,
    gamma,
    ratio,
    render_size,
    fairness,
    min_angle,
    device,
    guidance,
    simplify,
    callback,
    refine_steps,
    use_plan,
    detail,
    sharpen,
    subject,
):
    import torch

    from ..optimize.color_field import ColorField, fit_field
    from ..optimize.guidance import ImageGuidance
    from ..optimize.modes import circle_mesh, grid_mesh, mirror
    from ..optimize.optimizer import Weights, optimize

    torch.manual_seed(seed)
    hgt, wid = image.shape[:2]
    pal = palette if palette is not None else parse_palette("auto:16", image, seed % 1000)
    # the guidance target: the color plan (subject, bold regions, palette colors chosen per part), or with
    # plan=False the input mapped softly onto the palette (Sec. 4.1.1); at the render resolution
    the_plan = use_plan if isinstance(use_plan, Plan) else None
    if use_plan is True:
        the_plan = color_plan(image, pal, subject=subject, detail=detail, seed=seed, faces=faces)
    if the_plan is not None and density is None:
        dens = the_plan.density()
    else:
        dens = _density_map(density, image, gamma)
    s = render_size / max(wid, hgt)
    rw, rh = max(2, int(round(wid * s))), max(2, int(round(hgt * s)))
    target_np = resize(the_plan.rgb if the_plan is not None else pal.map_image(image, "soft"), rw, rh)
    target = torch.tensor(target_np, dtype=torch.float32, device=device)
    field = fit_field(
        ColorField(torch.tensor(pal.colors, dtype=torch.float32), seed=seed).to(device), target, seed=seed
    )
    guide = build_guidance(guidance, ImageGuidance(target), steps=steps, device=device)
    w = Weights() if fairness is None else Weights(fairness=fairness)
    locked = None
    fixed = grid or circle
    simplifier = simplify
    if simplifier is None and not fixed:
        try:
            from ..simplify import simplify as simplifier
        except ImportError:  # no simplifier stage: start at F faces and keep the topology
            simplifier = None
    coarse = simplifier is not None and steps > 0  # simplification happens during the steps
    if symmetry:
        half_w = wid / 2.0
        dsym = 0.5 * (dens + dens[:, ::-1])[:, : max(2, wid // 2)]
        target_faces = faces // 2
        start = _start_faces(target_faces, ratio, half_w * hgt) if coarse else target_faces
        mesh = initial_mesh(half_w, hgt, start, dsym, rng)
        dens_opt = dsym
    elif grid:
        mesh, target_faces, dens_opt = grid_mesh(wid, hgt, faces), faces, dens
    elif circle:
        mesh, locked = circle_mesh(wid, hgt, faces, rng)
        target_faces, dens_opt = faces, dens
    else:
        target_faces = faces
        start = _start_faces(faces, ratio, wid * hgt) if coarse else faces
        mesh = initial_mesh(wid, hgt, start, dens, rng)
        dens_opt = dens
    min_area = max(0.5, 1.0 * (max(wid, hgt) / 512.0) ** 2)  # ≥ 1 px² at 512 px, never under 0.5 px²
    # the line search never shrinks a face below min(min_area, its area before the step), and collapses and
    # flips make none under min_area: on a tiny image whose first mesh already has smaller faces, the floor
    # the result can promise is that mesh's smallest face
    floor = 0.5 * min(min_area, float(mesh.areas.min()))
    res = optimize(
        mesh,
        guide,
        field,
        faces=target_faces,
        steps=steps,
        render_size=render_size,
        weights=w,
        density=dens_opt,
        locked=locked,
        mirror=symmetry,
        fixed_topology=fixed or not coarse,
        min_area=min_area,
        min_angle=min_angle,
        simplify=simplifier,
        device=device,
        progress=progress,
        callback=callback,
        refine_steps=refine_steps,
        sharpen=sharpen,
    )
    outs = {}
    keep = palette is not None
    for mode in ("softmax", "argmax"):
        hard = mode == "argmax"
        idx = res.hard_index if hard else res.soft_index
        if hard and the_plan is not None:  # no one-face confetti, except the plan's kept features
            m = res.hard_mesh
            feat = the_plan.on_features(m)
            idx = merge_islands(m, idx, keep=feat)
            idx = shade(m, idx, image, pal.oklab, the_plan.face_subject(m), keep=feat)
            idx = merge_islands(m, idx, keep=feat)
        cols = pal.colors[idx] if hard else res.soft_colors
        out = (res.hard_mesh if hard else res.mesh).replace(
            colors=cols, palette=pal if keep else None, palette_index=idx if keep else None
        )
        if symmetry:
            out = mirror(out)
        # final check: valid, and no sliver under the area floor (a MeshError is a bug, never a warning)
        out.validate(min_area=floor)
        sharp = int((np.degrees(out.angles.min(axis=1)) < min_angle - 1e-6).sum())
        out.meta["alps"] = {
            "steps": steps,
            "refine_steps": refine_steps if hard else 0,
            "loss": res.history[-1][0] if res.history else None,
            "faces_under_min_angle": sharp,
            "min_angle": min_angle,
        }
        outs[mode] = out
    return outs


@register(
    "alps",
    "ALPS optimizer: stippled Delaunay, color field, safe gradient steps, fine-to-coarse simplification",
    options=(
        Option("--steps", "steps", int, 250, "optimization steps"),
        Option(
            "--refine-steps",
            "refine_steps",
            int,
            100,
            "extra steps fitting the argmax version's geometry to exact palette colors (0: paper's argmax)",
        ),
        Option("--symmetry", "symmetry", None, False, "exact vertical mirror symmetry", action="store_true"),
        Option(
            "--grid",
            "grid",
            None,
            False,
            "Eulerian grid, fixed topology (needs an even --faces)",
            action="store_true",
        ),
        Option(
            "--circle",
            "circle",
            None,
            False,
            "a fixed ring of vertices; only the inside moves",
            action="store_true",
        ),
        Option(
            "--density",
            "density",
            str,
            None,
            "grayscale image: where to put detail (white = more)",
            metavar="MAP",
        ),
        Option("--gamma", "gamma", float, 1.0, "density contrast (> 1 concentrates detail)"),
        Option("--fairness", "fairness", float, 0.02, "weight of the triangle-fairness term"),
        Option(
            "--no-plan",
            "plan",
            None,
            True,
            "no color plan: steer towards the palette-mapped photo (the paper's image guidance)",
            action="store_false",
        ),
        Option("--device", "device", str, "cpu", "torch device: cpu or cuda"),
        *GUIDANCE_OPTIONS,
    ),
    default_stat="mean",
)
def run(image, faces, coloring, rng, progress, **options):
    options = guidance_options(image, options, rng)  # --guidance sds ...: models loaded and checked here
    return alps(
        image, faces, palette=coloring.palette, colors=coloring.colors, rng=rng, progress=progress, **options
    )
