"""Contact sheet of the default command on the 10 gallery photos: photo | color plan | ours | ALPS' result.

Each photo with the first of its two judging palettes (the palettes in turn over the sorted photos, as in
the blind judging of docs/alps.md); ours is `lowpoly stylize PHOTO --palette P` (512 faces, seed 0) and the
plan is the one it wrote (`--plan-out`). Run from the repository root:
``PYTHONPATH=src python -m benchmarks.plan_sheet [docs/img/plan_sheet.png]``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np
from PIL import Image, ImageDraw

from benchmarks.common import PALETTES, alps_result, gallery_images
from lowpoly import stylize
from lowpoly.export.svg import load
from lowpoly.image import load_image
from lowpoly.render import render

TILE = 176
LABELS = ["photo", "color plan", "ours (default)", "ALPS (paper's result)"]


def _tile(img: np.ndarray) -> np.ndarray:
    return cv2.resize(np.asarray(img, np.float32)[..., :3], (TILE, TILE), interpolation=cv2.INTER_AREA)


def row(path: str, name: str, palette: str) -> np.ndarray:
    img = load_image(path)
    with tempfile.TemporaryDirectory() as tmp:
        plan = Path(tmp) / "plan.png"
        mesh = stylize(img, palette=palette, plan_out=plan)
        plan_img = load_image(plan)
    svg = alps_result(name, palette)
    ref = render(load(svg), 512, 512) if svg is not None else np.ones_like(img)
    return np.concatenate([_tile(t) for t in (img, plan_img, render(mesh), ref)], axis=1)


def sheet(columns: int = 2) -> Image.Image:
    images = gallery_images()
    # photo i (sorted) is judged with PALETTES[2i % 8] and PALETTES[(2i + 1) % 8]: the first of the two
    rows = [row(images[n], n, PALETTES[(2 * i) % 8]) for i, n in enumerate(sorted(images))]
    per = (len(rows) + columns - 1) // columns
    blank = np.ones_like(rows[0])
    cols = []
    for c in range(columns):
        part = rows[c * per : (c + 1) * per]
        cols.append(np.concatenate(part + [blank] * (per - len(part)), axis=0))
    gap = np.ones((cols[0].shape[0], 12, 3), np.float32)
    body = np.concatenate([x for c in cols for x in (c, gap)][:-1], axis=1)
    pic = Image.fromarray((np.clip(body, 0, 1) * 255 + 0.5).astype(np.uint8))
    out = Image.new("RGB", (pic.width, pic.height + 20), "white")
    d = ImageDraw.Draw(out)
    for c in range(columns):
        for k, label in enumerate(LABELS):
            d.text((c * (4 * TILE + 12) + k * TILE + 5, 4), label, fill="black")
    out.paste(pic, (0, 20))
    return out


if __name__ == "__main__":
    path = sys.argv[1] if len(sys.argv) > 1 else "docs/img/plan_sheet.png"
    sheet().quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)
    print(path)
