"""PNG export through our own rasterizer (anti-aliased, seamless)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from ..render.raster import render


def dumps(mesh, width: int | None = None, height: int | None = None, **_) -> bytes:
    from io import BytesIO

    buf = BytesIO()
    img = render(mesh, width, height)
    Image.fromarray((np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


def save(mesh, path, width: int | None = None, height: int | None = None, **_) -> None:
    Path(path).write_bytes(dumps(mesh, width, height))
