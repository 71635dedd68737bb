"""Render every fabrication kind for one gallery image into docs/img/fabricate-sheet.png.

    PYTHONPATH=src python docs/make_fabricate_sheet.py [--faces 512] [--out docs/img/fabricate-sheet.png]

Needs resvg-py (SVG → PNG) and pypdfium2 (PDF → PNG): ``pip install lowpoly[test,docs]``.
"""

from __future__ import annotations

import argparse
import io
import re
import sys
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))
sys.path.insert(0, str(REPO))

import lowpoly  # noqa: E402
from lowpoly.fabricate import fabricate  # noqa: E402

PANDA_PALETTE = "#f2efe6,#a9a398,#1d1c1e,#2e7b50,#63b07e"  # fur white, shade, black, grass dark/light
TILE = 360


def _font_dirs() -> list[str]:
    import matplotlib

    return [str(Path(matplotlib.__file__).parent / "mpl-data" / "fonts" / "ttf")]


def svg_png(path: Path, width_px: int, hairline: float | None = None) -> Image.Image:
    """resvg wants a pixel size: swap the mm size for px (the viewBox keeps the geometry)."""
    import resvg_py

    s = path.read_text()
    m = re.search(r'viewBox="([-\d.]+) ([-\d.]+) ([\d.]+) ([\d.]+)"', s)
    w, h = float(m.group(3)), float(m.group(4))
    s = re.sub(
        r'width="[\d.]+mm" height="[\d.]+mm"',
        f'width="{width_px}" height="{round(width_px * h / w)}"',
        s,
        count=1,
    )
    if hairline:  # laser hairlines are invisible at screen size
        s = s.replace('stroke-width="0.0254"', f'stroke-width="{hairline}"')
    png = resvg_py.svg_to_bytes(
        svg_string=s,
        background="white",
        font_dirs=_font_dirs(),
        font_family="DejaVu Sans",
        sans_serif_family="DejaVu Sans",
    )
    return Image.open(io.BytesIO(bytes(png))).convert("RGB")


def pdf_png(path: Path, page: int, width_px: int) -> Image.Image:
    import pypdfium2 as pdfium

    pdf = pdfium.PdfDocument(str(path))
    pg = pdf[page]
    return pg.render(scale=width_px / pg.get_width()).to_pil().convert("RGB")


def fit(img: Image.Image, w: int, h: int) -> Image.Image:
    img = img.copy()
    img.thumbnail((w, h), Image.LANCZOS)
    out = Image.new("RGB", (w, h), "white")
    out.paste(img, ((w - img.width) // 2, (h - img.height) // 2))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--faces", type=int, default=512)
    ap.add_argument("--out", default=str(REPO / "docs" / "img" / "fabricate-sheet.png"))
    args = ap.parse_args()
    from benchmarks.common import gallery_images

    src = gallery_images().get("panda", "example:chelsea")
    mesh = lowpoly.stylize(src, method="delaunay", faces=args.faces, palette=PANDA_PALETTE if "panda" in src else "auto:5")
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        reports = {
            "mosaic": fabricate(mesh, "mosaic", 300, t / "mosaic"),
            "stencil": fabricate(mesh, "stencil", 300, t / "stencil", bridge_mm=2.0),
            "patchwork": fabricate(mesh, "patchwork", 600, t / "patchwork"),
            "embroidery": fabricate(mesh, "embroidery", 120, t / "embroidery"),
            "crochet": fabricate(mesh, "crochet", 600, t / "crochet", image=src),
        }
        art = Image.fromarray((np.clip(lowpoly.render(mesh, TILE), 0, 1) * 255).astype(np.uint8))
        from lowpoly.fabricate import embroidery as E

        emb = Image.open(t / "embroidery" / "embroidery-preview.png").convert("RGB")
        fine = E.preview(E.plan(mesh, 120), px_per_mm=16)  # the detail at a finer pixel pitch
        zoom = fine.crop(
            (int(fine.width * 0.35), int(fine.height * 0.55), int(fine.width * 0.6), int(fine.height * 0.8))
        )
        assembly = pdf_png(t / "patchwork" / "patchwork.pdf", 0, TILE * 2)
        assembly = assembly.crop((0, 0, assembly.width, int(assembly.height * 0.66)))
        r = reports
        mo, cr = r["mosaic"], r["crochet"]
        tiles = [
            (art, f"low-poly mesh: {mesh.n_faces} faces, {len(mesh.palette)} colors"),
            (
                svg_png(t / "mosaic" / "mosaic.svg", TILE * 2, hairline=0.6),
                f"mosaic: {r['mosaic']['pieces']} pieces",
            ),
            (
                svg_png(t / "mosaic" / "mosaic-cut.svg", TILE * 2, hairline=0.6),
                f"cut file: {mo['cut_polylines']} polylines, {mo['cut_length_mm'] / 1000:.1f} m",
            ),
            (
                svg_png(t / "stencil" / "stencils.svg", TILE * 3, hairline=0.3),
                f"stencils: one sheet per color, bridges >= {r['stencil']['min_bridge_mm']:g} mm, connected",
            ),
            (assembly, f"patchwork: {r['patchwork']['patches']} patches, assembly page"),
            (
                pdf_png(t / "patchwork" / "patchwork.pdf", 2, TILE * 2),
                f"template page 1 of {r['patchwork']['template_pages']} (1:1, 1/4 in seam)",
            ),
            (emb, f"embroidery: {r['embroidery']['stitches']} stitches, {r['embroidery']['jumps']} jumps"),
            (zoom.resize((TILE, TILE), Image.LANCZOS), "embroidery detail: fill angle per face, outline"),
            (
                svg_png(t / "crochet" / "crochet-chart.svg", TILE * 2),
                f"crochet: {cr['pieces']} pieces, {cr['yarn_changes_pieces_grouped_by_color']} yarn changes",
            ),
            (
                Image.open(t / "crochet" / "tapestry-plan.png").convert("RGB"),
                f"tapestry grid {cr['tapestry']['grid']}: {cr['tapestry']['color_changes']} yarn changes",
            ),
        ]
    font = ImageFont.truetype(str(Path(_font_dirs()[0]) / "DejaVuSans.ttf"), 15)
    label_h = 26
    layout = [[0, 1, 2], [3], [4, 5, 6], [7, 8, 9]]
    W = 3 * TILE
    rows = []
    for row in layout:
        w = W // len(row)
        h = TILE if len(row) > 1 else TILE * 5 // 8
        strip = Image.new("RGB", (W, h + label_h), "white")
        d = ImageDraw.Draw(strip)
        for k, i in enumerate(row):
            img, text = tiles[i]
            strip.paste(fit(img, w - 8, h - 8), (k * w + 4, 4))
            d.text((k * w + 8, h + 3), text, fill="black", font=font)
        rows.append(strip)
    sheet = Image.new("RGB", (W, sum(r.height for r in rows)), "white")
    y = 0
    for r_ in rows:
        sheet.paste(r_, (0, y))
        y += r_.height
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    sheet.quantize(colors=64, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(
        out, optimize=True
    )
    print(f"{out} {sheet.size} {out.stat().st_size // 1024} KB")


if __name__ == "__main__":
    main()
