"""Method `fit`: a faithful low poly of the photo with its own colors (what Triangula is used for).

`thinning`'s mesh (mean colors) → vertex positions optimized against the photo itself through ALPS'
differentiable rasterizer and no-inversion line search, every face's color solved in closed form at each
step, error-lowering edge flips every few steps, vertices moved from where they are least needed to where
they lower the error most every few more → the colors solved for the final render (least squares
with its coverage, or the plain means) → optionally mapped to a palette. Exactly F faces, valid after every
step (`lowpoly.optimize.fit`).

Examples
--------
>>> import numpy as np
>>> from lowpoly.methods.fit import run
>>> img = np.zeros((48, 64, 3), np.float32); img[:, 30:] = 1.0
>>> m = run(img, 60, colors="mean", rng=np.random.default_rng(0), steps=6, n_superpixels=200)
>>> m.n_faces, m.is_valid()
(60, True)
"""

from __future__ import annotations

import time

from .._threads import limited_threads
from ..color.faces import SOLVES, apply_palette
from ..errors import InputError
from ..options import DEFAULT_FACES
from .registry import Option, register
from .thinning import run as thinning

STEPS = 120


@register(
    "fit",
    "thinning's mesh with positions and edges fitted to the photo, colors solved per face (faithful)",
    options=(
        Option("--steps", "steps", int, help="gradient steps on the vertex positions", metavar="N"),
        Option(
            "--seconds",
            "seconds",
            float,
            help="stop the steps once the run has taken this many seconds (the colors are still solved)",
            metavar="S",
        ),
        Option(
            "--solve",
            "solve",
            str,
            help="final face colors: least squares with the render's coverage, or the mean of the covered pixels",
            choices=SOLVES,
        ),
        Option(
            "--min-angle", "min_angle", float, help="no face gets sharper than this (degrees)", metavar="DEG"
        ),
        Option("--no-flips", "flips", None, help="no error-lowering edge flips", action="store_false"),
        Option(
            "--no-relocate",
            "relocate",
            None,
            help="no vertex moves to where they lower the error most (gradient steps and flips only)",
            action="store_false",
        ),
        Option(
            "--superpixels",
            "n_superpixels",
            int,
            help="SLIC superpixels of the starting `thinning` mesh",
            metavar="N",
        ),
    ),
)
def run(
    image,
    faces,
    coloring,
    rng,
    progress,
    *,
    steps=STEPS,
    seconds=None,
    solve="lsq",
    min_angle=0.5,
    flips=True,
    relocate=True,
    n_superpixels=3000,
    cpu_threads=1,
    callback=None,
):
    if not isinstance(steps, int) or isinstance(steps, bool) or steps < 0:
        raise InputError(f"`steps` must be a whole number >= 0, got {steps!r}")
    if seconds is not None and not seconds > 0:
        raise InputError(f"`seconds` must be a positive number, got {seconds!r}")
    if solve not in SOLVES:
        raise InputError(f"unknown `solve` {solve!r}: use one of {', '.join(SOLVES)}")
    if not 0 <= min_angle < 60:
        raise InputError(f"`min_angle` must be between 0 and 60 degrees, got {min_angle!r}")
    from ..optimize.fit import fit

    began = time.perf_counter()
    start = thinning(
        image, faces or DEFAULT_FACES, colors="mean", stat="mean", rng=rng, n_superpixels=n_superpixels
    )
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=steps, desc="fit", unit="step", leave=False)

    def report(step, mesh):
        if bar is not None:
            bar.set_postfix(loss=f"{mesh.meta['loss']:.4g}")
            bar.update(1)
        if callback is not None:
            callback(step, mesh)

    with limited_threads(cpu_threads):
        try:
            mesh = fit(
                start,
                image,
                steps=steps,
                seconds=None if seconds is None else seconds - (time.perf_counter() - began),
                solve=solve,
                min_angle=min_angle,
                # off when asked; otherwise `fit`'s own schedule
                **({} if flips else {"flip_every": 0}),
                **({} if relocate else {"relocate_every": 0}),
                callback=report if (bar is not None or callback is not None) else None,
            )
        finally:
            if bar is not None:
                bar.close()
    palette = coloring.palette
    cols, idx = apply_palette(mesh.colors, palette, coloring.colors)
    return mesh.replace(colors=cols, palette=palette if idx is not None else None, palette_index=idx)
