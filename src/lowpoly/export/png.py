"""PNG export through our own rasterizer (anti-aliased, seamless)."""

from __future__ import annotations

import numpy as np
from PIL import Image

from ..render.raster import render


def save(mesh, path, width: int | None = None, height: int | None = None, **_) -> None:
    img = render(mesh, width, height)
    Image.fromarray((np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)).save(path, format="PNG")
