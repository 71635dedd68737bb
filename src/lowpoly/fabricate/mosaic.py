"""Mosaic, stained glass, marquetry: merged same-color pieces and a laser cut file (ALPS, Sec. 5 "Mosaics").

Adjacent faces of one color merge into one piece (``shapely.coverage_union_all``). The edges between different
pieces and along the border form the cut graph; it is merged into polylines that run between junctions, so
every shared edge is cut exactly once (the paper: "we merge connected edges into polylines and assign single
cut lines to shared edges, preventing redundant cutting").

Files
-----
- ``mosaic-cut.svg`` / ``mosaic-cut.dxf``: the whole design as one cut job (cut a stack of veneers, or a
  template): layer ``cut`` holds the polylines, every shared edge once; layer ``engrave`` the piece numbers.
- ``mosaic.svg`` / ``mosaic.dxf``: one layer per color holding that color's pieces as closed outlines (hide
  the other layers and cut that material's sheet), plus the ``engrave`` layer. The SVG fills each piece with a
  pale tint of its color for orientation; laser software cuts by stroke color.
- ``bom.csv``: the bill of materials, pieces and area per color.

SVGs are in millimetres with hairline strokes (0.0254 mm = 0.001 in, the usual laser convention), cut lines in
`cut_color`, numbers in `engrave_color`.

Examples
--------
>>> import lowpoly
>>> mesh = lowpoly.stylize("example:astronaut", method="delaunay", faces=64, palette="slowly", size=64)
>>> p = plan(mesh, width_mm=200)
>>> bool(abs(sum(x.area for x in p.pieces) - 200 * p.height_mm) < 1e-6)
True
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..mesh import Mesh
from ..options import Option
from . import common as C
from .registry import register

HAIRLINE_MM = 0.0254


@dataclass
class MosaicPlan:
    width_mm: float
    height_mm: float
    scale: float  # mm per mesh unit
    colors: list[str]  # hex per group
    pieces: list[C.Piece]
    cut_lines: list[np.ndarray]  # vertex-index polylines of the cut graph
    vertices_mm: np.ndarray
    cut_edges: np.ndarray  # E×2 mesh edges that are cut (once each)

    def cut_coords(self) -> list[np.ndarray]:
        return [self.vertices_mm[ln] for ln in self.cut_lines]

    @property
    def cut_length_mm(self) -> float:
        return float(sum(np.linalg.norm(np.diff(c, axis=0), axis=1).sum() for c in self.cut_coords()))

    @property
    def naive_cut_length_mm(self) -> float:
        """Total length when every piece is cut around on its own (shared edges twice)."""
        return float(sum(p.polygon.length for p in self.pieces))

    def bom(self) -> list[dict]:
        rows = []
        for g, hx in enumerate(self.colors):
            ps = [p for p in self.pieces if p.group == g]
            rows.append(
                {
                    "color": hx,
                    "pieces": len(ps),
                    "numbers": f"{ps[0].number}-{ps[-1].number}" if ps else "",
                    "area_cm2": round(sum(p.area for p in ps) / 100.0, 2),
                    "largest_piece_mm": _largest(ps),
                }
            )
        return rows


def _largest(ps) -> str:
    if not ps:
        return ""
    b = max((p.polygon.bounds for p in ps), key=lambda b: (b[2] - b[0]) * (b[3] - b[1]))
    return f"{b[2] - b[0]:.0f}x{b[3] - b[1]:.0f}"


def plan(mesh: Mesh, width_mm: float) -> MosaicPlan:
    """Pieces and cut polylines of `mesh` at `width_mm` wide (all coordinates in mm)."""
    scale = width_mm / mesh.width
    _, colors = C.groups(mesh)
    ps = C.pieces(mesh, scale)
    owner = C.piece_of_face(mesh, ps)
    cut = mesh.edges[C.boundary_edge_mask(mesh, owner)]
    return MosaicPlan(
        width_mm, mesh.height * scale, scale, colors, ps, C.chain(cut), C.mm_vertices(mesh, scale), cut
    )


def _numbers_svg(p: MosaicPlan, color: str, size_mm: float | None) -> list[str]:
    out = []
    for piece in p.pieces:
        x, y, r = piece.label_point()
        s = size_mm or float(np.clip(r * 0.9, 1.0, 8.0))
        out.append(C.svg_text(x, y, str(piece.number), s, color))
    return out


def write(
    p: MosaicPlan,
    folder: Path,
    cut_color: str = "#ff0000",
    engrave_color: str = "#0000ff",
    numbers: bool = True,
    text_mm: float | None = None,
) -> None:
    W, H = p.width_mm, p.height_mm
    stroke = f'fill="none" stroke="{cut_color}" stroke-width="{HAIRLINE_MM}" stroke-linejoin="round"'
    nums = C.layer("engrave", _numbers_svg(p, engrave_color, text_mm)) if numbers else []
    cut = [f'<path d="{C.path_d(c, closed=False)}"/>' for c in p.cut_coords()]
    (folder / "mosaic-cut.svg").write_text(
        C.svg_document(W, H, C.layer("cut", cut, stroke) + nums, title="lowpoly mosaic cut file")
    )
    body = []
    for g, hx in enumerate(p.colors):
        items = [
            f'<path fill="{hx}" fill-opacity="0.35" fill-rule="evenodd" d="{C.polygon_d(x.polygon)}"/>'
            for x in p.pieces
            if x.group == g
        ]
        body += C.layer(f"{g + 1:02d} {hx}", items, f'stroke="{cut_color}" stroke-width="{HAIRLINE_MM}"')
    (folder / "mosaic.svg").write_text(
        C.svg_document(W, H, body + nums, title="lowpoly mosaic pieces by color")
    )

    for name, by_color in (("mosaic-cut.dxf", False), ("mosaic.dxf", True)):
        doc = C.dxf_new()
        msp = doc.modelspace()
        if by_color:
            for g, hx in enumerate(p.colors):
                lay = C.dxf_layer(doc, f"C{g + 1:02d}_{hx[1:]}", hx)
                for x in p.pieces:
                    if x.group == g:
                        for ring in (x.polygon.exterior, *x.polygon.interiors):
                            C.dxf_polyline(msp, ring.coords, lay, True, H)
        else:
            lay = C.dxf_layer(doc, "CUT", cut_color)
            for c in p.cut_coords():
                closed = len(c) > 2 and np.array_equal(c[0], c[-1])
                C.dxf_polyline(msp, c, lay, closed, H)
        if numbers:
            lay = C.dxf_layer(doc, "ENGRAVE", engrave_color)
            for x in p.pieces:
                cx, cy, r = x.label_point()
                C.dxf_text(msp, cx, cy, str(x.number), text_mm or float(np.clip(r * 0.9, 1.0, 8.0)), lay, H)
        C.dxf_save(doc, folder / name)

    with open(folder / "bom.csv", "w", newline="") as fh:
        rows = p.bom()
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def _color(text: str) -> str:
    from ..color.palette import parse_hex, to_hex

    return to_hex(parse_hex(text))


# shared with the stencil kind
CUT_COLOR = Option(
    "--cut-color",
    "cut_color",
    _color,
    help="stroke color of cut lines (laser: red = cut)",
    metavar="HEX",
)

OPTIONS = (
    CUT_COLOR,
    Option(
        "--engrave-color",
        "engrave_color",
        _color,
        help="color of engraved piece numbers",
        metavar="HEX",
    ),
    Option("--no-numbers", "no_numbers", None, help="leave out the piece numbers", action="store_true"),
)


@register(
    "mosaic", "merged same-color pieces, a cut file with every shared edge once, bill of materials", OPTIONS
)
def run(
    mesh: Mesh,
    width_mm: float,
    folder: Path,
    *,
    image=None,
    cut_color: str = "#ff0000",
    engrave_color: str = "#0000ff",
    no_numbers: bool = False,
) -> dict:
    p = plan(mesh, width_mm)
    write(p, folder, cut_color=_color(cut_color), engrave_color=_color(engrave_color), numbers=not no_numbers)
    return {
        "width_mm": round(p.width_mm, 3),
        "height_mm": round(p.height_mm, 3),
        "faces": mesh.n_faces,
        "colors": len(p.colors),
        "pieces": len(p.pieces),
        "cut_polylines": len(p.cut_lines),
        "cut_length_mm": round(p.cut_length_mm, 1),
        "cut_length_if_pieces_cut_separately_mm": round(p.naive_cut_length_mm, 1),
        "bill_of_materials": p.bom(),
    }
