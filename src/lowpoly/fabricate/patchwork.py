"""Patchwork: merged same-color patches with a seam allowance, numbered, a cutting list per fabric and a
real-scale PDF pattern tiled onto A4 or Letter pages (ALPS, Sec. 5 "Patchworking", Fig. 14).

Adjacent faces of one color merge into one patch (fewer seams to sew). Each patch is grown by the seam
allowance with mitred corners, the quilter's straight cut lines; a very sharp corner is cut square at
`mitre_limit` × the allowance (the usual trimmed "dog ear"), so no cut line comes closer to the patch than the
allowance. Fabrics are lettered A, B, … in palette order; a patch's label is its number and fabric letter.

Files
-----
- ``patchwork.pdf``: page 1 the assembly diagram (the design, patches numbered) and the fabric legend, then
  the cutting list, then the templates at 1:1 (cut line solid, seam line dashed) tiled over pages with
  `overlap_mm` of overlap, registration marks (⊕) in every overlap to line neighbouring pages up, a page
  grid label and a 50 mm / 1 in check square on each page (print at 100 %, "actual size").
- ``patchwork-templates.svg``: the same template layout as one SVG in mm (for a cutting plotter).
- ``patchwork-assembly.svg``: the assembly diagram at the design's size.
- ``cutting-list.csv``: one row per patch.

Examples
--------
>>> import lowpoly
>>> mesh = lowpoly.stylize("example:astronaut", method="delaunay", faces=64, palette="slowly", size=64)
>>> p = plan(mesh, width_mm=400)
>>> p.seam_mm, len(p.patches) == len(p.cut_pieces)
(6.35, True)
"""

from __future__ import annotations

import csv
import math
import string
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely

from ..color.palette import parse_hex
from ..errors import InputError
from ..mesh import Mesh
from ..options import Option
from . import common as C
from .registry import register

PAGES = {"a4": (210.0, 297.0), "letter": (215.9, 279.4)}
# the PDF page size, an option of patchwork and crochet alike
PAGE = Option("--page", "page", str, help="patchwork/crochet: PDF page size", choices=tuple(PAGES))
PDF_MARGIN_MM = 10.0
SEAM_MM = 6.35  # 1/4 inch


def fabric_letter(g: int) -> str:
    letters = string.ascii_uppercase
    return letters[g] if g < 26 else letters[g // 26 - 1] + letters[g % 26]


@dataclass
class PatchworkPlan:
    width_mm: float
    height_mm: float
    seam_mm: float
    colors: list[str]
    patches: list[C.Piece]  # finished (sewn) shapes
    cut_pieces: list[shapely.Polygon]  # the same, grown by the seam allowance
    offsets: np.ndarray  # N×2 translation of each piece in the template layout
    layout_size: tuple[float, float]

    def cutting_list(self) -> list[dict]:
        rows = []
        for p, cut in zip(self.patches, self.cut_pieces, strict=True):
            x0, y0, x1, y1 = cut.bounds
            rows.append(
                {
                    "patch": p.number,
                    "fabric": fabric_letter(p.group),
                    "color": self.colors[p.group],
                    "faces": len(p.faces),
                    "finished_area_cm2": round(p.area / 100, 2),
                    "cut_area_cm2": round(cut.area / 100, 2),
                    "cut_size_mm": f"{x1 - x0:.0f}x{y1 - y0:.0f}",
                    "seam_length_mm": round(p.polygon.length, 1),
                }
            )
        return rows

    def per_fabric(self) -> list[dict]:
        out = []
        for g, hx in enumerate(self.colors):
            idx = [k for k, p in enumerate(self.patches) if p.group == g]
            out.append(
                {
                    "fabric": fabric_letter(g),
                    "color": hx,
                    "patches": len(idx),
                    "numbers": ", ".join(str(self.patches[k].number) for k in idx),
                    "cut_area_cm2": round(sum(self.cut_pieces[k].area for k in idx) / 100, 1),
                    # bounding boxes + 10 %: what to buy when the pieces are cut as laid out on the fabric
                    "fabric_needed_cm2": round(
                        1.1 * sum(_bbox_area(self.cut_pieces[k]) for k in idx) / 100, 1
                    ),
                }
            )
        return out


def _bbox_area(g) -> float:
    x0, y0, x1, y1 = g.bounds
    return (x1 - x0) * (y1 - y0)


def grow(patch: shapely.Polygon, seam_mm: float, mitre_limit: float = 2.0) -> shapely.Polygon:
    """The cut shape: `patch` grown by `seam_mm` with mitred corners (trimmed beyond `mitre_limit`)."""
    return shapely.buffer(patch, seam_mm, join_style="mitre", mitre_limit=mitre_limit)


def _shelf_pack(boxes: list[tuple[float, float]], groups: list[int], width: float, gap: float):
    """Shelf packing, a new shelf at every fabric change; returns offsets (N×2) and the layout height."""
    off = np.zeros((len(boxes), 2))
    x = y = shelf = 0.0
    last = None
    for k, ((w, h), g) in enumerate(zip(boxes, groups, strict=True)):
        if last is not None and (g != last or x + w > width):
            x, y, shelf = 0.0, y + shelf + gap + (2 * gap if g != last else 0), 0.0
        off[k] = x, y
        x += w + gap
        shelf = max(shelf, h)
        last = g
    return off, y + shelf


def plan(
    mesh: Mesh,
    width_mm: float,
    seam_mm: float = SEAM_MM,
    mitre_limit: float = 2.0,
    gap_mm: float = 8.0,
    layout_width_mm: float | None = None,
) -> PatchworkPlan:
    if not np.isfinite(seam_mm) or seam_mm < 0:
        raise InputError(
            f"the seam allowance must be a non-negative number of mm (1/4 in = 6.35), got {seam_mm!r}"
        )
    scale = width_mm / mesh.width
    _, colors = C.groups(mesh)
    patches = C.pieces(mesh, scale)
    cuts = [grow(p.polygon, seam_mm, mitre_limit) if seam_mm > 0 else p.polygon for p in patches]
    boxes = [(c.bounds[2] - c.bounds[0], c.bounds[3] - c.bounds[1]) for c in cuts]
    lw = max(layout_width_mm or width_mm, max(b[0] for b in boxes))
    # tallest first within each fabric: shelves waste less paper
    order = sorted(range(len(cuts)), key=lambda k: (patches[k].group, -boxes[k][1]))
    packed, lh = _shelf_pack([boxes[k] for k in order], [patches[k].group for k in order], lw, gap_mm)
    off = np.zeros_like(packed)
    off[order] = packed
    off = off - np.array([[c.bounds[0], c.bounds[1]] for c in cuts])  # bbox corner → slot corner
    return PatchworkPlan(width_mm, mesh.height * scale, seam_mm, colors, patches, cuts, off, (lw, lh))


# -- SVG ---------------------------------------------------------------------------------------------------
def _label(p: C.Piece) -> str:
    return f"{p.number}{fabric_letter(p.group)}"


def templates_svg(pp: PatchworkPlan) -> str:
    body = []
    for p, cut, (dx, dy) in zip(pp.patches, pp.cut_pieces, pp.offsets, strict=True):
        hx = pp.colors[p.group]
        t = shapely.affinity.translate
        body.append(
            f'<path fill="{hx}" fill-opacity="0.25" stroke="#000000" stroke-width="0.3" fill-rule="evenodd" '
            f'd="{C.polygon_d(t(cut, dx, dy))}"/>'
        )
        body.append(
            f'<path fill="none" stroke="#000000" stroke-width="0.2" stroke-dasharray="2,1.5" '
            f'd="{C.polygon_d(t(p.polygon, dx, dy))}"/>'
        )
        x, y, r = p.label_point()
        body.append(C.svg_text(x + dx, y + dy, _label(p), float(np.clip(r * 0.7, 2.0, 10.0)), "#000000"))
    w, h = pp.layout_size
    return C.svg_document(w, h, body, title="lowpoly patchwork templates (cut solid, sew dashed)")


def assembly_svg(pp: PatchworkPlan) -> str:
    body = []
    for p in pp.patches:
        hx = pp.colors[p.group]
        body.append(
            f'<path fill="{hx}" stroke="#000000" stroke-width="{C.num(0.0015 * pp.width_mm + 0.2)}" '
            f'fill-rule="evenodd" d="{C.polygon_d(p.polygon)}"/>'
        )
    for p in pp.patches:
        x, y, r = p.label_point()
        body.append(
            C.svg_text(x, y, _label(p), float(np.clip(r * 0.8, 1.5, 12.0)), C.contrast(pp.colors[p.group]))
        )
    return C.svg_document(pp.width_mm, pp.height_mm, body, title="lowpoly patchwork assembly diagram")


# -- PDF ---------------------------------------------------------------------------------------------------
def _rgb(hx: str):
    from reportlab.lib.colors import Color

    return Color(*parse_hex(hx).tolist())


def _path(c, poly, k: float = 1.0):
    p = c.beginPath()
    for ring in (poly.exterior, *poly.interiors):
        xy = np.asarray(ring.coords) * k
        p.moveTo(*xy[0])
        for q in xy[1:]:
            p.lineTo(*q)
        p.close()
    return p


def _text(c, x, y, s, size, hx="#000000", font="Helvetica"):
    """Centred text at (x, y) in a y-down frame (the frame flips glyphs, so flip back locally)."""
    c.saveState()
    c.translate(x, y)
    c.scale(1, -1)
    c.setFillColor(_rgb(hx))
    c.setFont(font, size)
    c.drawCentredString(0, -0.35 * size, s)
    c.restoreState()


def _regmark(c, x, y, r=3.0):
    c.circle(x, y, r, stroke=1, fill=0)
    c.line(x - 1.7 * r, y, x + 1.7 * r, y)
    c.line(x, y - 1.7 * r, x, y + 1.7 * r)


def tiles(layout: tuple[float, float], printable: tuple[float, float], overlap: float):
    """Tile origins (x0, y0) covering `layout` with pages of `printable` size overlapping by `overlap`."""
    (lw, lh), (pw, ph) = layout, printable
    sx, sy = pw - overlap, ph - overlap
    nx = max(1, math.ceil((lw - overlap) / sx))
    ny = max(1, math.ceil((lh - overlap) / sy))
    return [(i * sx, j * sy, i, j) for j in range(ny) for i in range(nx)], (nx, ny), (sx, sy)


def check_page(page: str) -> str:
    """`page` in lower case, refused up front unless it is one of `PAGES`."""
    page = page.lower()
    if page not in PAGES:
        raise InputError(f"unknown page size {page!r}: use {' or '.join(PAGES)}")
    return page


def write_pdf(pp: PatchworkPlan, path: Path, page: str = "a4", overlap_mm: float = 15.0) -> dict:
    from reportlab.lib.units import mm
    from reportlab.pdfgen import canvas

    PW, PH = PAGES[page]
    c = canvas.Canvas(str(path), pagesize=(PW * mm, PH * mm))
    c.setTitle("lowpoly patchwork pattern")

    def frame():  # mm units, origin at the top-left corner of the page, y down
        c.translate(0, PH * mm)
        c.scale(mm, -mm)

    _pdf_assembly(c, pp, PW, PH, frame)
    _pdf_cutting_list(c, pp, PW, PH, frame)
    origins, nx, ny = _pdf_templates(c, pp, PW, PH, frame, overlap_mm)
    c.save()
    return {"template_pages": len(origins), "page_grid": f"{nx}x{ny}", "pages_total": c.getPageNumber() - 1}


def _pdf_assembly(c, pp: PatchworkPlan, PW: float, PH: float, frame) -> None:
    """Page 1: the assembly diagram and the fabric legend."""
    margin = PDF_MARGIN_MM
    c.saveState()
    frame()
    _text(
        c,
        PW / 2,
        margin + 2,
        f"Patchwork {pp.width_mm:.0f} x {pp.height_mm:.0f} mm - assembly diagram",
        5,
        font="Helvetica-Bold",
    )
    avail = (PW - 2 * margin, PH * 0.62)
    k = min(avail[0] / pp.width_mm, avail[1] / pp.height_mm)
    ox, oy = (PW - k * pp.width_mm) / 2, margin + 8
    c.saveState()
    c.translate(ox, oy)
    c.setLineWidth(0.15 / k)
    c.scale(k, k)
    for p in pp.patches:
        c.setFillColor(_rgb(pp.colors[p.group]))
        c.drawPath(_path(c, p.polygon), stroke=1, fill=1, fillMode=0)
    for p in pp.patches:
        x, y, r = p.label_point()
        _text(c, x, y, _label(p), float(np.clip(r * 0.8, 1.2 / k, 4.0 / k)), C.contrast(pp.colors[p.group]))
    c.restoreState()
    y = oy + k * pp.height_mm + 8
    _text(c, PW / 2, y, f"seam allowance {pp.seam_mm:g} mm on every side (included in the templates)", 3.2)
    y += 7
    for f in pp.per_fabric():
        c.setFillColor(_rgb(f["color"]))
        c.rect(margin, y - 2.5, 6, 5, stroke=1, fill=1)
        c.setFillColor(_rgb("#000000"))
        c.saveState()
        c.translate(margin + 9, y)
        c.scale(1, -1)
        c.setFont("Helvetica", 3.2)
        c.drawString(
            0,
            -1.1,
            f"fabric {f['fabric']}  {f['color']}  {f['patches']} patches, "
            f"about {f['fabric_needed_cm2'] / 100:.2f} dm2",
        )
        c.restoreState()
        y += 7
        if y > PH - margin:
            break
    c.restoreState()
    c.showPage()


def _pdf_cutting_list(c, pp: PatchworkPlan, PW: float, PH: float, frame) -> None:
    margin, header = PDF_MARGIN_MM, 10.0
    rows = pp.cutting_list()
    per_col, cols, line = int((PH - 2 * margin - header) / 4.2), 2, 4.2
    for start in range(0, len(rows), per_col * cols):
        c.saveState()
        frame()
        _text(
            c,
            PW / 2,
            margin + 2,
            "Cutting list (patch, fabric, cut size, finished area)",
            5,
            font="Helvetica-Bold",
        )
        c.setFont("Helvetica", 3.0)
        for n, r in enumerate(rows[start : start + per_col * cols]):
            col, row = divmod(n, per_col)
            x, y = margin + col * (PW - 2 * margin) / cols, margin + header + row * line
            c.saveState()
            c.translate(x, y)
            c.scale(1, -1)
            c.drawString(
                0,
                0,
                f"{r['patch']:>4}  {r['fabric']}  {r['color']}  cut {r['cut_size_mm']} mm  "
                f"{r['finished_area_cm2']} cm2",
            )
            c.restoreState()
        c.restoreState()
        c.showPage()


def _pdf_templates(c, pp: PatchworkPlan, PW: float, PH: float, frame, overlap_mm: float):
    """The templates at 1:1, tiled over pages with registration marks; (tile origins, nx, ny)."""
    margin, header = PDF_MARGIN_MM, 10.0
    pw, ph = PW - 2 * margin, PH - 2 * margin - header
    origins, (nx, ny), (sx, sy) = tiles(pp.layout_size, (pw, ph), overlap_mm)
    marks = [
        (i * sx + overlap_mm / 2, j * sy + f * ph)
        for i in range(1, nx)
        for j in range(ny)
        for f in (0.25, 0.75)
    ]
    marks += [
        (i * sx + f * pw, j * sy + overlap_mm / 2)
        for j in range(1, ny)
        for i in range(nx)
        for f in (0.25, 0.75)
    ]
    shifted = [
        (shapely.affinity.translate(cut, dx, dy), shapely.affinity.translate(p.polygon, dx, dy), p)
        for p, cut, (dx, dy) in zip(pp.patches, pp.cut_pieces, pp.offsets, strict=True)
    ]
    for x0, y0, i, j in origins:
        view = shapely.box(x0, y0, x0 + pw, y0 + ph)
        c.saveState()
        frame()
        _text(
            c,
            PW / 2,
            margin + 3,
            f"Templates page {chr(65 + j) if j < 26 else j + 1}{i + 1}  (row {j + 1} of "
            f"{ny}, column {i + 1} of {nx}) - print at 100 %; cut on solid lines, sew on dashed lines",
            3.2,
        )
        c.translate(margin, margin + header)
        c.saveState()
        clip = c.beginPath()
        clip.rect(0, 0, pw, ph)
        c.clipPath(clip, stroke=0, fill=0)
        c.translate(-x0, -y0)
        _pdf_pieces(c, pp, shifted, view, overlap_mm)
        c.setLineWidth(0.25)
        for mx, my in marks:
            _regmark(c, mx, my)
        c.restoreState()
        # scale check: a 50 mm bar and a 1 inch square in the bottom margin
        c.setLineWidth(0.25)
        c.line(0, ph + 5, 50, ph + 5)
        for t in (0, 50):
            c.line(t, ph + 3.5, t, ph + 6.5)
        _text(c, 25, ph + 8, "50 mm", 2.5)
        c.rect(pw - 25.4, ph + 1.5, 25.4, 6, stroke=1, fill=0)
        _text(c, pw - 12.7, ph + 4.5, "1 in", 2.5)
        c.restoreState()
        c.showPage()
    return origins, nx, ny


def _pdf_pieces(c, pp: PatchworkPlan, shifted, view, overlap_mm: float) -> None:
    """The cut and seam lines and labels of the pieces on one template page (`view`, layout mm)."""
    for cut, seam, p in shifted:
        if not cut.intersects(view):
            continue
        c.setFillColor(_rgb(pp.colors[p.group]), alpha=0.18)
        c.setLineWidth(0.35)
        c.setDash()
        c.drawPath(_path(c, cut), stroke=1, fill=1, fillMode=0)
        c.setLineWidth(0.2)
        c.setDash(2, 1.5)
        c.drawPath(_path(c, seam), stroke=1, fill=0)
        c.setDash()
        x, y, r = p.label_point()
        dx, dy = pp.offsets[p.number - 1]
        inner = view.buffer(-(overlap_mm + 3.0))  # clear of the overlap strips
        if not inner.contains(shapely.Point(x + dx, y + dy)):  # label the part on this page instead
            part = seam.intersection(inner)
            if part.is_empty or part.area < 1.0:
                continue
            if part.geom_type != "Polygon":
                part = max(part.geoms, key=lambda g: g.area) if hasattr(part, "geoms") else part
            if part.geom_type != "Polygon":
                continue
            circle = shapely.get_coordinates(shapely.maximum_inscribed_circle(part, 0.5))
            x, y = circle[0] - (dx, dy)
            r = float(np.linalg.norm(circle[1] - circle[0]))
        _text(c, x + dx, y + dy, _label(p), float(np.clip(r * 0.7, 2.5, 10.0)))


def write(pp: PatchworkPlan, folder: Path, page: str = "a4", overlap_mm: float = 15.0) -> dict:
    (folder / "patchwork-templates.svg").write_text(templates_svg(pp))
    (folder / "patchwork-assembly.svg").write_text(assembly_svg(pp))
    with open(folder / "cutting-list.csv", "w", newline="") as fh:
        rows = pp.cutting_list()
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return write_pdf(pp, folder / "patchwork.pdf", page, overlap_mm)


OPTIONS = (
    Option("--seam-mm", "seam_mm", float, help="patchwork: seam allowance (1/4 in = 6.35 mm)", metavar="MM"),
    PAGE,
    Option(
        "--overlap-mm",
        "overlap_mm",
        float,
        help="patchwork: overlap of neighbouring template pages",
        metavar="MM",
    ),
)


@register(
    "patchwork", "fabric patches with seam allowance, cutting list, real-scale tiled PDF pattern", OPTIONS
)
def run(
    mesh: Mesh,
    width_mm: float,
    folder: Path,
    *,
    image=None,
    seam_mm: float = SEAM_MM,
    page: str = "a4",
    overlap_mm: float = 15.0,
) -> dict:
    page = check_page(page)
    if not np.isfinite(overlap_mm) or not 0 <= overlap_mm <= 50:
        raise InputError(f"the page overlap must be between 0 and 50 mm, got {overlap_mm!r}")
    # lay the templates out a whole number of pages wide, so no column of pages is nearly empty
    step = PAGES[page][0] - 2 * PDF_MARGIN_MM - overlap_mm
    pp = plan(mesh, width_mm, seam_mm, layout_width_mm=max(1, int(width_mm // step)) * step + overlap_mm)
    pdf = write(pp, folder, page, overlap_mm)
    return {
        "width_mm": round(pp.width_mm, 3),
        "height_mm": round(pp.height_mm, 3),
        "seam_allowance_mm": pp.seam_mm,
        "patches": len(pp.patches),
        "faces": mesh.n_faces,
        # every inner seam is the side of two patches; the outer border is nobody's seam
        "seam_length_m": round(
            (sum(p.polygon.length for p in pp.patches) - 2 * (pp.width_mm + pp.height_mm)) / 2000, 2
        ),
        "page": page,
        "template_layout_mm": [round(pp.layout_size[0], 2), round(pp.layout_size[1], 2)],
        **pdf,
        "fabrics": pp.per_fabric(),
    }
