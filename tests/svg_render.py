"""Render SVG text with real renderers (resvg through resvg-py, librsvg's rsvg-convert) and measure seams:
pixels inside one-color regions whose alpha or color differs from the region's color."""

from __future__ import annotations

import shutil
import subprocess
from io import BytesIO

import numpy as np
from PIL import Image

RENDERERS = ("resvg", "rsvg-convert", "inkscape")


def available(renderer: str) -> bool:
    if renderer == "resvg":
        try:
            import resvg_py  # noqa: F401
        except ImportError:
            return False
        return True
    return shutil.which(renderer) is not None


def render(svg_text: str, renderer: str, background: str | None = None) -> np.ndarray:
    """H×W×4 uint8 RGBA at the SVG's own size (its width/height in px)."""
    if renderer == "resvg":
        import resvg_py

        png = bytes(resvg_py.svg_to_bytes(svg_string=svg_text, background=background))
    elif renderer == "rsvg-convert":
        cmd = ["rsvg-convert", "-f", "png"] + (["-b", background] if background else [])
        png = subprocess.run(cmd, input=svg_text.encode(), capture_output=True, check=True).stdout
    else:
        bg = ["--export-background", background, "--export-background-opacity", "1"] if background else []
        png = inkscape(svg_text, "png", *bg)
    return np.asarray(Image.open(BytesIO(png)).convert("RGBA"))


def inkscape(svg_text: str, export_type: str, *extra: str) -> bytes:
    """Inkscape's own export of the document (``--export-type``), as bytes."""
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        src, out = Path(tmp) / "in.svg", Path(tmp) / f"out.{export_type}"
        src.write_text(svg_text)
        env = {"HOME": tmp, "PATH": "/usr/bin:/bin:/usr/local/bin"}
        cmd = ["inkscape", str(src), f"--export-type={export_type}", f"--export-filename={out}", *extra]
        subprocess.run(cmd, capture_output=True, check=True, timeout=120, env=env)
        return out.read_bytes()


def interiors(mesh, margin: float = 1.5) -> tuple[np.ndarray, np.ndarray]:
    """(mask of pixels whose centre lies at least `margin` px inside a one-color region, 0–255 color
    expected there).

    Regions are the exact union of each color's triangles (shapely); the margin (more than half a pixel
    diagonal plus the renderers' anti-aliasing reach) keeps every pixel that could touch another color —
    a color boundary, or a sliver thinner than a pixel — out of the judgement."""
    import shapely

    from lowpoly.color.palette import to_hex

    w, h = int(round(mesh.width)), int(round(mesh.height))
    yy, xx = np.mgrid[0:h, 0:w] + 0.5
    inside = np.zeros((h, w), bool)
    expect = np.zeros((h, w, 3), np.int16)
    hexes = np.array([to_hex(c) for c in mesh.colors])
    tri = mesh.vertices[mesh.faces]
    polys = shapely.polygons(np.concatenate([tri, tri[:, :1]], axis=1))
    for hx in np.unique(hexes):
        core = shapely.coverage_union_all(polys[hexes == hx]).buffer(-margin)
        hit = shapely.contains_xy(core, xx, yy)
        inside |= hit
        expect[hit] = [int(hx[i : i + 2], 16) for i in (1, 3, 5)]
    return inside, expect


def seam_stats(mesh, svg_text: str, renderer: str, background: str | None) -> dict:
    """Alpha and color deviations inside one-color regions of the rendered SVG."""
    rgba = render(svg_text, renderer, background).astype(np.int16)
    inside, expect = interiors(mesh)
    alpha = rgba[..., 3][inside]
    dev = np.abs(rgba[..., :3] - expect).max(axis=2)[inside]
    return {
        "pixels": int(inside.sum()),
        "min_alpha": int(alpha.min()),
        "alpha_under_255": int((alpha < 255).sum()),
        "max_color_dev": int(dev.max()),
        "color_dev_over_1": int((dev > 1).sum()),
    }
