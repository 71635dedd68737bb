"""`stylize`: the main job — image in, valid colored Mesh out — for any registered method.

It loads and checks the input, resolves the palette, works at a bounded resolution (`size`), runs the method,
scales the mesh back to the original image size, and checks the result: valid, and exactly the face count
asked for. A failed check raises `MeshError` (a bug, never a warning).

Examples
--------
>>> from lowpoly import stylize
>>> m = stylize("example:astronaut", method="delaunay", faces=200, palette="borkfest", seed=1, size=128)
>>> m.n_faces, m.width, set(m.palette_index.tolist()) <= set(range(len(m.palette)))
(200, 512.0, True)
"""

from __future__ import annotations

import numpy as np

from . import __version__
from ._check import check_faces, check_options, check_seed
from .color.faces import MODES
from .color.palette import parse_palette
from .errors import InputError, MeshError
from .image import load_image, resize, working_size
from .mesh import Mesh
from .methods import get_method
from .options import DEFAULT_FACES, DEFAULT_SIZE
from .plan import DETAIL, Plan

COLOR_MODES = (*MODES, "plan")  # plan: the color plan's palette color per face, for any method


def makes_plan(method, colors: str | None, options: dict) -> bool:
    """Whether `stylize` makes a color plan (given a palette) for this method, colors and options: for
    ``colors='plan'``, and for a method with a ``plan`` option (alps) unless it is False. `subject`,
    `detail` and `plan_out` apply then (the web app asks before sending the painted subject)."""
    m = get_method(method) if isinstance(method, str) else method
    known = {o.dest for o in m.options}
    return colors == "plan" or ("plan" in known and options.get("plan", True) is not False)


def stylize(
    image,
    method: str = "alps",
    faces: int | None = DEFAULT_FACES,
    palette=None,
    colors: str | None = None,
    seed: int = 0,
    size: int | None = DEFAULT_SIZE,
    stat: str | None = None,
    progress: bool = False,
    palette_match: bool = True,
    detail: float = DETAIL,
    subject=None,
    plan_out=None,
    **options,
) -> Mesh:
    """Turn an image into a low-poly Mesh.

    Parameters
    ----------
    image : str, Path, (H, W, 3) array, PIL image, bytes or binary file object
        A file Pillow reads, ``example:NAME`` (bundled photos), an sRGB array, or an image in memory.
    method : str
        A registered method (`lowpoly.methods.METHODS`); default ``alps``, our best art (``delaunay`` is
        the fast baseline).
    faces : int
        Exact number of triangles in the result.
    palette : str, Palette or None
        Built-in name, hex list, palette file or ``auto:K``; None keeps the image's own colors.
    colors : 'argmax' | 'softmax' | 'mean' | 'plan'
        Exact palette colors, convex palette mixes, unpaletted colors, or the color plan's palette color
        per face (`lowpoly.plan`; any method); default 'argmax' with a palette. The `alps` method steers
        its mesh towards the plan itself (unless ``plan=False``).
    seed : int
        Same seed, same output.
    size : int or None
        The method works with the image's longer side at most this many pixels; the mesh is returned in the
        original image's pixel coordinates.
    stat : 'mean' | 'band'
        How a face's color is read from its pixels (default: the method's own).
    palette_match : bool
        Map the image's lightness range onto the palette's before matching colors (`Palette.matched`), so
        a palette unrelated to the image's hues still shows its light and dark areas; False: plain nearest
        Oklab color.
    detail : float in [0, 1]
        The color plan's abstraction: few bold regions (0) to many small ones (1).
    subject : (H, W) array in [0, 1], image path or None
        The plan's subject mask (white = subject, black = background, gray = let the program decide).
    plan_out : path or None
        Also write the color plan as a PNG (at the working size).
    **options
        Method-specific parameters (see `lowpoly stylize --help`).
    """
    # ``callback(step, mesh)`` for methods that take steps (alps; the web app's progress and cancel)
    callback = options.pop("callback", None)
    seed = check_seed(seed)
    m = get_method(method)
    img = load_image(image)
    h0, w0 = img.shape[:2]
    if size is not None and (not isinstance(size, int) or isinstance(size, bool) or size < 2):
        raise InputError(f"`size` must be a whole number of pixels >= 2, got {size!r}")
    wk, hk = working_size(w0, h0, size)
    work = resize(img, wk, hk)
    if faces is None and not m.faces_optional:
        raise InputError(f"method {method!r} needs a face count (`faces` F)")
    if faces is not None:
        faces = check_faces(faces, wk, hk)
    pal = parse_palette(palette, work, seed)
    if pal is not None and palette_match:
        pal = pal.matched(work)
    if colors is None:
        colors = "argmax" if pal is not None else "mean"
    if colors not in COLOR_MODES:
        raise InputError(f"unknown color mode {colors!r}: use one of {', '.join(COLOR_MODES)}")
    if colors != "mean" and pal is None:
        raise InputError(f"`colors` {colors} needs a palette (`palette` NAME|HEX,...|FILE|auto:K)")
    known = {o.dest for o in m.options}
    unknown = set(options) - known
    if unknown:
        raise InputError(f"method {method!r} has no option(s) {', '.join(sorted(unknown))}")
    options = check_options(m, options)
    from .plan import color_plan, save_plan

    plan = None
    if pal is not None and makes_plan(m, colors, options):
        plan = color_plan(work, pal, subject=subject, detail=detail, seed=seed, faces=faces or DEFAULT_FACES)
        if "plan" in known:
            options["plan"] = plan
    if plan is None and (plan_out is not None or subject is not None):
        raise InputError(
            "`plan_out` and `subject` need a color plan: give a palette, and `method` alps or `colors` plan"
        )
    if plan_out is not None:
        save_plan(plan, plan_out)
    rng = np.random.default_rng(seed)
    mesh = m.run(
        work,
        faces,
        palette=pal,
        colors="argmax" if colors == "plan" else colors,
        rng=rng,
        progress=progress,
        stat=stat or m.default_stat,
        **options,
        **({} if callback is None else {"callback": callback}),
    )
    if colors == "plan" and "plan" not in known:  # any method: each face takes the plan's color, as in alps
        idx = plan.finished_index(mesh, work)
        mesh = mesh.replace(colors=pal.colors[idx], palette=pal, palette_index=idx)
    if (wk, hk) != (w0, h0):
        mesh = mesh.scaled(w0, h0)
    mesh.validate()
    if faces is not None and mesh.n_faces != faces:
        raise MeshError([f"method {method!r} made {mesh.n_faces} faces, {faces} were asked for"])
    mesh.meta.update(
        method=method,
        faces=faces,
        palette=None if pal is None else pal.name,
        colors=colors,
        seed=seed,
        size=size,
        options={k: v for k, v in options.items() if v is not None and not isinstance(v, Plan)},
        version=__version__,
    )
    return mesh
