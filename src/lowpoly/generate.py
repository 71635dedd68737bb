"""`generate`: low-poly art from a text prompt alone (ALPS with score distillation on a blank canvas).

The canvas starts as uniform blue noise — weighted Voronoi stippling with a flat density, so the first mesh
is even everywhere — and the color field starts from a smooth random mix of the palette colors (seeded), so
that the first SDS steps have color edges to move. The diffusion model sees an all-zero depth map through its
ControlNet (ALPS, Sec. 3.3: "if only a text prompt is given"). Everything else is `lowpoly.methods.alps`: the
line search keeps every step a valid tiling, simplification ends at exactly F faces, and the argmax version
takes the field's argmax (there is no target image).

Examples
--------
>>> import numpy as np
>>> from lowpoly.color.palette import parse_palette
>>> start_image(8, 6, parse_palette("slowly"), np.random.default_rng(0)).shape
(6, 8, 3)
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ._check import check_faces, check_seed
from .color.palette import parse_palette
from .errors import InputError, MeshError
from .mesh import Mesh
from .methods.alps_config import AlpsConfig
from .optimize.config import SDSConfig
from .options import DEFAULT_FACES, DEFAULT_SIZE

DEFAULT_PALETTE = "pico-8"

EPILOG = """\
examples:
  lowpoly generate "an ice cream cone" -o cone.svg --model models/sd15 --palette borkfest --faces 512
  lowpoly generate "a red fox, low poly" -o fox.svg -o fox.png --model models/sdxl --controlnet models/depth-xl \\
      --device cuda --steps 400 --seed 3
  lowpoly generate "a lighthouse" -o lh.json --model stable-diffusion-v1-5/stable-diffusion-v1-5 --size 768x512
"""


def start_image(width: int, height: int, palette, rng: np.random.Generator, cells: int = 4) -> np.ndarray:
    """A smooth random mix of palette colors: a `cells`×`cells` grid of random palette colors, bilinearly
    interpolated to width × height (the color field's first fit)."""
    from .image import resize

    idx = rng.integers(len(palette), size=(cells, cells))
    small = np.asarray(palette.colors, np.float32)[idx]
    return np.clip(resize(small, int(width), int(height)), 0, 1).astype(np.float32)


def parse_size(text) -> tuple[int, int]:
    """'512' or '768x512' → (width, height)."""
    s = str(text).lower().strip()
    try:
        w, h = (int(s), int(s)) if "x" not in s else (int(v) for v in s.split("x", 1))
    except ValueError:
        raise InputError(f"`size` {text!r}: give PX or WxH in pixels, e.g. 512 or 768x512") from None
    if w < 16 or h < 16 or w > 8192 or h > 8192:
        raise InputError(f"`size` {text!r}: each side must be 16 to 8192 pixels")
    return w, h


def generate(
    prompt: str,
    faces: int = DEFAULT_FACES,
    *,
    model,
    controlnet=None,
    palette=DEFAULT_PALETTE,
    colors: str = "argmax",
    size=DEFAULT_SIZE,
    seed: int = 0,
    steps: int = AlpsConfig.steps,
    refine_steps: int = AlpsConfig.refine_steps,
    device: str = "cpu",
    progress: bool = False,
    config=None,
    **alps_options,
) -> Mesh:
    """A valid low-poly Mesh of exactly `faces` faces for `prompt`, drawn by score distillation.

    `model`/`controlnet` as in `lowpoly.models.load_diffusion`; `palette` any palette spec but ``auto:K``;
    `size` PX or (W, H) or 'WxH'; `config` an `SDSConfig`; other keywords go to `lowpoly.methods.alps.alps`."""
    from .methods.alps import alps
    from .optimize.factory import guidance_plan

    seed = check_seed(seed)
    w, h = size if isinstance(size, tuple) else parse_size(size)
    faces = check_faces(faces, w, h)
    if isinstance(palette, str) and palette.strip().lower().startswith("auto:"):
        raise InputError(
            "generate needs a fixed palette: auto:K reads colors from an image, and there is none"
        )
    pal = parse_palette(palette if palette is not None else DEFAULT_PALETTE)
    if colors not in ("argmax", "softmax"):
        raise InputError(f"`colors` {colors}: generate makes palette colors, use argmax or softmax")
    rng = np.random.default_rng(seed)
    plan = guidance_plan(
        "sds",
        prompt=prompt,
        model=model,
        controlnet=controlnet,
        config=config,
        device=device,
        seed=int(rng.integers(2**31)),
    )
    canvas = start_image(w, h, pal, rng)
    mesh = alps(
        canvas,
        faces,
        palette=pal,
        colors=colors,
        rng=rng,
        progress=progress,
        steps=steps,
        refine_steps=refine_steps,
        density=np.ones((h, w)),
        guidance=plan,
        device=device,
        **alps_options,
    )
    mesh.validate()
    if mesh.n_faces != faces:
        raise MeshError([f"generate made {mesh.n_faces} faces, {faces} were asked for"])
    from . import __version__

    mesh.meta.update(
        method="generate",
        faces=faces,
        palette=pal.name,
        colors=colors,
        seed=seed,
        size=[w, h],
        options={**plan.meta, "steps": steps, "refine_steps": refine_steps, "device": device},
        version=__version__,
    )
    return mesh


def add_parser(sub) -> None:
    """The `lowpoly generate` subcommand."""
    p = sub.add_parser(
        "generate",
        help="low-poly art from a text prompt alone (score distillation; needs local diffusion weights)",
        description="Draw a valid low-poly mesh with exactly --faces triangles from a text prompt, by score "
        "distillation from a local text-to-image diffusion model (see docs/sds.md). Nothing is downloaded.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("prompt", help="what to draw")
    p.add_argument(
        "-o", "--output", action="append", required=True, metavar="OUT", help="output .svg .png .json"
    )
    p.add_argument(
        "--model",
        required=True,
        metavar="PATH",
        help="SD 1.x/2.x or SDXL: diffusers folder, .safetensors checkpoint, or a hub id in the local cache",
    )
    p.add_argument(
        "--controlnet", default=None, metavar="PATH", help="depth ControlNet (fed an all-zero map)"
    )
    p.add_argument(
        "--faces",
        type=int,
        default=DEFAULT_FACES,
        metavar="F",
        help=f"exact triangle count (default {DEFAULT_FACES})",
    )
    p.add_argument(
        "--palette", default=DEFAULT_PALETTE, metavar="P", help=f"palette (default {DEFAULT_PALETTE})"
    )
    p.add_argument("--colors", choices=("argmax", "softmax"), default="argmax", help="color mode")
    p.add_argument(
        "--size",
        default=str(DEFAULT_SIZE),
        metavar="PX|WxH",
        help=f"canvas size in pixels (default {DEFAULT_SIZE})",
    )
    steps, refine = AlpsConfig.steps, AlpsConfig.refine_steps
    p.add_argument("--steps", type=int, default=steps, help=f"optimization steps (default {steps})")
    p.add_argument(
        "--refine-steps", type=int, default=refine, help=f"argmax refinement steps (default {refine})"
    )
    sds = SDSConfig()
    p.add_argument(
        "--cfg",
        type=float,
        default=sds.guidance_scale,
        help=f"classifier-free guidance scale (default {sds.guidance_scale:g})",
    )
    p.add_argument(
        "--negative-prompt", default=sds.negative_prompt, metavar="TEXT", help="unconditional text of CFG"
    )
    p.add_argument(
        "--sds-size", type=int, default=sds.size, metavar="PX", help="side the model sees (default: its own)"
    )
    p.add_argument("--no-augment", action="store_true", help="no render augmentations")
    p.add_argument("--device", default="cpu", help="torch device: cpu or cuda (fp16 on CUDA)")
    p.add_argument("--seed", type=int, default=0, help="random seed; same seed, same output (default 0)")
    p.add_argument("--no-seams-fix", dest="seams", action="store_false", help="SVG: exact geometry only")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_generate)


def _cmd_generate(args) -> int:
    from . import export

    for o in args.output:
        export.check_writable(o)
        export.format_of(o)
    for name in ("steps", "refine_steps"):
        if getattr(args, name) < 0:
            raise InputError(f"--{name.replace('_', '-')} must be a whole number >= 0")
    cfg = SDSConfig(
        guidance_scale=args.cfg,
        size=args.sds_size,
        augment=not args.no_augment,
        negative_prompt=args.negative_prompt,
    )
    mesh = generate(
        args.prompt,
        args.faces,
        model=args.model,
        controlnet=args.controlnet,
        palette=args.palette,
        colors=args.colors,
        size=args.size,
        seed=args.seed,
        steps=args.steps,
        refine_steps=args.refine_steps,
        device=args.device,
        progress=not args.quiet and sys.stderr.isatty(),
        config=cfg,
    )
    for o in args.output:
        export.save(mesh, o, seams=args.seams)
    if not args.quiet:
        print(f"{mesh.n_faces} faces -> {', '.join(args.output)}", file=sys.stderr)
    return 0
