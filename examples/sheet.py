"""Contact sheets: tiles of images with captions, used by the example scripts and the docs.

>>> import numpy as np
>>> img = contact_sheet([[np.zeros((8, 8, 3))]], [["x"]], tile=16)
>>> img.size
(16, 32)
"""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw


def contact_sheet(rows, captions, tile: int = 256, pad: int = 4, caption_h: int = 16) -> Image.Image:
    """A grid image: `rows` is a list of rows of float RGB arrays; `captions` the matching strings."""
    n_rows, n_cols = len(rows), max(len(r) for r in rows)
    W = n_cols * tile + (n_cols - 1) * pad
    H = n_rows * (tile + caption_h) + (n_rows - 1) * pad
    sheet = Image.new("RGB", (W, H), "white")
    draw = ImageDraw.Draw(sheet)
    for i, (row, caps) in enumerate(zip(rows, captions, strict=True)):
        for j, (img, cap) in enumerate(zip(row, caps, strict=True)):
            im = Image.fromarray((np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8))
            im.thumbnail((tile, tile), Image.LANCZOS)
            x, y = j * (tile + pad), i * (tile + caption_h + pad)
            sheet.paste(im, (x, y))
            draw.text((x + 2, y + tile + 2), cap, fill=(0, 0, 0))
    return sheet
