"""PNG export through our own rasterizer (anti-aliased, seamless)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from ..errors import InputError
from ..render.raster import output_size, render

MAX_PIXELS = 100_000_000  # largest PNG written (the anti-aliased render holds several floats per pixel)


def check_size(mesh=None, width=None, height=None) -> None:
    """Refuse a PNG size that is not a whole number of pixels >= 1, or (given the mesh) whose render would
    exceed MAX_PIXELS."""
    for name, v in (("width", width), ("height", height)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1):
            raise InputError(f"the PNG {name} must be a whole number of pixels >= 1, got {v!r}")
    if mesh is not None:
        w, h = output_size(mesh, width, height)
        if w * h > MAX_PIXELS:
            raise InputError(
                f"a {w}x{h} PNG is more than the {MAX_PIXELS // 1_000_000} megapixels lowpoly writes; "
                "give a smaller `png_width`"
            )


def dumps(mesh, width: int | None = None, height: int | None = None, **_) -> bytes:
    from io import BytesIO

    check_size(mesh, width, height)
    buf = BytesIO()
    img = render(mesh, width, height)
    Image.fromarray((np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


def save(mesh, path, width: int | None = None, height: int | None = None, **_) -> None:
    Path(path).write_bytes(dumps(mesh, width, height))
