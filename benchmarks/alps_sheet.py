"""Contact sheet for docs/alps.md: input, ours (softmax), ours (argmax), ALPS' own result, one row per image.

Run from the repository root: ``PYTHONPATH=src python -m benchmarks.alps_sheet [docs/img/alps_sheet.png]``.
"""

from __future__ import annotations

import sys

import cv2
import numpy as np
from PIL import Image, ImageDraw

from benchmarks.common import alps_result, gallery_images, gallery_palettes
from lowpoly.color.palette import Palette, parse_hex
from lowpoly.export.svg import load
from lowpoly.image import load_image
from lowpoly.methods.alps import alps
from lowpoly.render import render

ROWS = [("fox", "borkfest"), ("panda", "neon-space"), ("toucan", "mushroom"), ("the_scream", "eulbink")]
TILE = 224


def _tile(img: np.ndarray) -> np.ndarray:
    return cv2.resize(np.asarray(img, np.float32), (TILE, TILE), interpolation=cv2.INTER_AREA)


def sheet(rows=ROWS, extra: dict | None = None) -> Image.Image:
    images, palettes = gallery_images(), gallery_palettes()
    tiles = []
    for name, pn in rows:
        if name not in images:
            continue
        img = load_image(images[name])
        pal = Palette([parse_hex(h) for h in palettes.get(pn, palettes[next(iter(palettes))])], pn).matched(
            img
        )
        outs = alps(img, 512, palette=pal, rng=np.random.default_rng(0), both=True, **(extra or {}))
        row = [img, render(outs["softmax"]), render(outs["argmax"])]
        svg = alps_result(name, pn)
        row.append(render(load(svg), 512, 512) if svg is not None else np.ones_like(img))
        tiles.append(np.concatenate([_tile(t) for t in row], axis=1))
    pic = Image.fromarray((np.clip(np.concatenate(tiles, axis=0), 0, 1) * 255).astype(np.uint8))
    head = Image.new("RGB", (pic.width, 22), "white")
    d = ImageDraw.Draw(head)
    for k, label in enumerate(["input", "ours softmax", "ours argmax", "ALPS (paper's result)"]):
        d.text((k * TILE + 6, 5), label, fill="black")
    out = Image.new("RGB", (pic.width, pic.height + 22), "white")
    out.paste(head, (0, 0))
    out.paste(pic, (0, 22))
    return out


def modes_sheet(name: str = "fox", palette: str = "borkfest") -> Image.Image:
    """The structural modes (Sec. 4.3) on one image: default, --symmetry, --grid, --circle."""
    images, palettes = gallery_images(), gallery_palettes()
    img = load_image(images[name] if name in images else next(iter(images.values())))
    pal = Palette([parse_hex(h) for h in palettes[palette]], palette)
    tiles = []
    for kw in ({}, {"symmetry": True}, {"grid": True}, {"circle": True}):
        m = alps(img, 512, palette=pal, rng=np.random.default_rng(0), **kw)
        tiles.append(_tile(render(m)))
    return Image.fromarray((np.clip(np.concatenate(tiles, axis=1), 0, 1) * 255).astype(np.uint8))


if __name__ == "__main__":
    path = sys.argv[1] if len(sys.argv) > 1 else "docs/img/alps_sheet.png"
    pic = sheet().quantize(colors=256, method=Image.Quantize.MEDIANCUT)  # keeps the PNG under 400 KB
    pic.save(path, optimize=True)
    modes = path.replace("alps_sheet", "alps_modes")
    modes_sheet().save(modes, optimize=True)
    print(path, modes)
