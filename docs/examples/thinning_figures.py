"""Figures of docs/thinning.md: a sweep of K on two gallery photos, and the contrast and weight-map tools.

Run from the repository root: ``PYTHONPATH=src python docs/examples/thinning_figures.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from lowpoly.image import load_image
from lowpoly.render.raster import render
from lowpoly.thinning import rank

ROOT = Path(__file__).resolve().parents[2]
GALLERY = ROOT.parent / "shared" / "bench" / "alps-gallery" / "inputs"
OUT = ROOT / "docs" / "img"
TILE = 256


def _source(name: str) -> str:
    p = GALLERY / f"{name}.jpg"
    return str(p) if p.exists() else "example:astronaut"


def _tile(img: np.ndarray, label: str) -> Image.Image:
    im = Image.fromarray((np.clip(img, 0, 1) * 255).astype(np.uint8)).resize((TILE, TILE), Image.LANCZOS)
    d = ImageDraw.Draw(im)
    d.rectangle([0, 0, 8 + 7 * len(label), 16], fill=(0, 0, 0))
    d.text((4, 3), label, fill=(255, 255, 255))
    return im


def _sheet(rows: list[list[Image.Image]]) -> Image.Image:
    sheet = Image.new("RGB", (TILE * len(rows[0]), TILE * len(rows)), "white")
    for i, row in enumerate(rows):
        for j, im in enumerate(row):
            sheet.paste(im, (j * TILE, i * TILE))
    return sheet


def sweep(names=("fox", "toucan"), ks=(100, 300, 1000)) -> Path:
    rows = []
    for name in names:
        img = load_image(_source(name))
        r = rank(img)
        row = [_tile(img, f"{name}: input, M={r.n_candidates}")]
        for k in ks:
            m = r.mesh(k)
            row.append(_tile(render(m), f"K={k}, F={m.n_faces}"))
        rows.append(row)
    return _save(_sheet(rows), OUT / "thinning_sweep.png")


def _save(sheet: Image.Image, path: Path) -> Path:
    sheet.quantize(256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(path, optimize=True)
    return path


def tools(name="panda", k=500) -> Path:
    img = load_image(_source(name))
    h, w = img.shape[:2]
    r = rank(img)
    row1 = [_tile(img, f"{name}: input")]
    for lmin in (0, 10, 20):
        row1.append(_tile(render(r.mesh(k, contrast=lmin)), f"K={k}, L_min={lmin}"))
    mask = np.zeros((h, w))
    mask[int(0.47 * h) : int(0.63 * h), int(0.38 * w) : int(0.75 * w)] = 1.0  # the eyes
    shown = img * (0.35 + 0.65 * mask[:, :, None])
    row2 = [_tile(shown, "weight map (bright = painted)")]
    row2.append(_tile(render(r.mesh(k)), f"K={k}, no weights"))
    row2.append(_tile(render(r.mesh(k, weights=mask, weight_mode="scale")), f"K={k}, scale"))
    row2.append(_tile(render(r.mesh(k, weights=mask)), f"K={k}, keep all painted"))
    return _save(_sheet([row1, row2]), OUT / "thinning_tools.png")


if __name__ == "__main__":
    for p in (sweep(), tools()):
        print(p, p.stat().st_size // 1024, "KB")
