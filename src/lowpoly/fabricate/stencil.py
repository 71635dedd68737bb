"""Stencils: one sheet per color, each face of that color cut out inset, so the material kept along the mesh
edges forms the bridges (ALPS, Sec. 5 "Stencil printing", Fig. 15).

Every face of the color becomes a hole: the triangle shrunk towards its incenter so that its sides move in by
half the bridge width b. Two holes then stay at least b apart: a point of one hole has a disc of radius b/2
inside its own triangle, and the triangles do not overlap. The kept material is the sheet minus the holes; it
is one piece because the mesh's edge graph is connected. Both facts are checked on the result, not assumed:
the sheet must come out of shapely as a single valid polygon, and the smallest bridge is measured (nearest
hole to each hole, and hole to sheet edge). A face too small for a hole of at least `min_hole_mm` across is
left uncut and reported (print it by hand, or raise the width).

Files: ``stencil-NN-rrggbb.svg`` and ``.dxf`` per color (layer ``cut``: sheet outline and holes, hairline,
in mm), and ``stencils.svg``, every sheet side by side for a look.

Examples
--------
>>> import lowpoly
>>> mesh = lowpoly.stylize("example:astronaut", method="delaunay", faces=64, palette="slowly", size=64)
>>> sheets = plan(mesh, width_mm=200, bridge_mm=2.0)
>>> all(s.connected for s in sheets), min(s.min_bridge_mm for s in sheets) >= 2.0 - 1e-9
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely

from ..errors import InputError
from ..mesh import Mesh
from ..options import Option
from . import common as C
from .mosaic import CUT_COLOR, HAIRLINE_MM, _color
from .registry import register


@dataclass
class Sheet:
    group: int
    color: str
    sheet: shapely.Polygon  # the sheet outline (design plus margin)
    holes: list[shapely.Polygon]  # cut-outs, one per face that got one
    faces: np.ndarray  # face index of each hole
    skipped: np.ndarray  # faces of this color too small for a hole
    material: shapely.Geometry  # sheet minus holes
    min_bridge_mm: float

    @property
    def connected(self) -> bool:
        """One piece: shapely's validity includes 'interior is connected', so holes touching each other or
        cutting a region loose fail it."""
        return (
            self.material.geom_type == "Polygon"
            and bool(self.material.is_valid)
            and not self.material.is_empty
        )


def inset_triangles(tri: np.ndarray, d: float) -> tuple[np.ndarray, np.ndarray]:
    """Triangles (F×3×2) with every side moved inwards by `d`, and each one's inradius.

    The inset of a triangle is the triangle scaled about its incenter by (r − d)/r (r: inradius); rows with
    r ≤ d come back degenerate and are for the caller to drop."""
    a = np.linalg.norm(tri[:, 2] - tri[:, 1], axis=1)
    b = np.linalg.norm(tri[:, 0] - tri[:, 2], axis=1)
    c = np.linalg.norm(tri[:, 1] - tri[:, 0], axis=1)
    per = a + b + c
    incenter = (a[:, None] * tri[:, 0] + b[:, None] * tri[:, 1] + c[:, None] * tri[:, 2]) / per[:, None]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    r = 2 * area / per
    k = np.clip((r - d) / np.where(r > 0, r, 1), 0, None)
    return incenter[:, None] + (tri - incenter[:, None]) * k[:, None, None], r


def min_bridge(holes: list, sheet: shapely.Polygon) -> float:
    """Smallest material width: nearest other hole of each hole, and each hole to the sheet's edge."""
    if not holes:
        return float("inf")
    arr = np.array(holes, dtype=object)
    edge = shapely.distance(arr, sheet.exterior).min()
    if len(holes) < 2:
        return float(edge)
    tree = shapely.STRtree(arr)
    _, dist = tree.query_nearest(arr, exclusive=True, return_distance=True, all_matches=False)
    return float(min(edge, dist.min()))


def plan(
    mesh: Mesh, width_mm: float, bridge_mm: float = 1.5, margin_mm: float = 10.0, min_hole_mm: float = 1.0
) -> list[Sheet]:
    """One `Sheet` per color of `mesh` at `width_mm` wide."""
    for name, v in (("bridge", bridge_mm), ("min hole", min_hole_mm)):
        if not np.isfinite(v) or v <= 0:
            raise InputError(f"the {name} width must be a positive number of mm, got {v!r}")
    if not np.isfinite(margin_mm) or margin_mm < bridge_mm / 2:
        raise InputError(
            f"the margin must be at least half the bridge width ({bridge_mm / 2:g} mm), got {margin_mm!r}"
        )
    scale = width_mm / mesh.width
    H = mesh.height * scale
    label, colors = C.groups(mesh)
    tri = C.mm_vertices(mesh, scale)[mesh.faces]
    inset, r = inset_triangles(tri, bridge_mm / 2)
    ok = r - bridge_mm / 2 >= min_hole_mm / 2
    sheet = shapely.box(-margin_mm, -margin_mm, width_mm + margin_mm, H + margin_mm)
    out = []
    for g, hx in enumerate(colors):
        mine = np.flatnonzero(label == g)
        keep = mine[ok[mine]]
        holes = list(shapely.polygons(np.concatenate([inset[keep], inset[keep, :1]], axis=1)))
        material = shapely.difference(sheet, shapely.union_all(holes)) if holes else sheet
        out.append(Sheet(g, hx, sheet, holes, keep, mine[~ok[mine]], material, min_bridge(holes, sheet)))
    return out


def _sheet_svg(s: Sheet, cut_color: str, preview: bool) -> list[str]:
    fill = f'fill="{s.color}" fill-rule="evenodd"' if preview else 'fill="none"'
    d = C.path_d(s.sheet.exterior.coords) + "".join(C.path_d(h.exterior.coords) for h in s.holes)
    return [f'<path {fill} stroke="{cut_color}" stroke-width="{HAIRLINE_MM}" d="{d}"/>']


def write(sheets: list[Sheet], folder: Path, cut_color: str = "#ff0000") -> list[str]:
    x0, y0, x1, y1 = sheets[0].sheet.bounds
    w, h = x1 - x0, y1 - y0
    names = []
    for s in sheets:
        name = f"stencil-{s.group + 1:02d}-{s.color[1:]}"
        names.append(name)
        (folder / f"{name}.svg").write_text(
            C.svg_document(
                w,
                h,
                C.layer("cut", _sheet_svg(s, cut_color, False)),
                origin=(x0, y0),
                title=f"lowpoly stencil for {s.color}: {len(s.holes)} holes, "
                f"min bridge {s.min_bridge_mm:.2f} mm",
            )
        )
        doc = C.dxf_new()
        msp = doc.modelspace()
        lay = C.dxf_layer(doc, "CUT", cut_color)
        for ring in [s.sheet.exterior] + [hole.exterior for hole in s.holes]:
            C.dxf_polyline(msp, ring.coords, lay, True, y1 + y0)
        C.dxf_save(doc, folder / f"{name}.dxf")
    gap = 10.0
    body = []
    for k, s in enumerate(sheets):  # the preview: every sheet in its color, side by side
        body.append(f'<g transform="translate({C.num(k * (w + gap))},0)">')
        body += _sheet_svg(s, "#000000", True)
        body.append("</g>")
    n = len(sheets)
    (folder / "stencils.svg").write_text(
        C.svg_document(
            n * w + (n - 1) * gap, h, body, origin=(x0, y0), title="lowpoly stencils, one sheet per color"
        )
    )
    return names


OPTIONS = (
    Option(
        "--bridge-mm",
        "bridge_mm",
        float,
        help="stencil: width of the material kept along every edge",
        metavar="MM",
    ),
    Option("--margin-mm", "margin_mm", float, help="stencil: sheet border around the design", metavar="MM"),
    Option(
        "--min-hole-mm",
        "min_hole_mm",
        float,
        help="stencil: smallest hole worth cutting (inscribed circle diameter)",
        metavar="MM",
    ),
    CUT_COLOR,
)


@register("stencil", "one laser-cut stencil sheet per color; the mesh edges are the bridges", OPTIONS)
def run(
    mesh: Mesh,
    width_mm: float,
    folder: Path,
    *,
    image=None,
    bridge_mm: float = 1.5,
    margin_mm: float = 10.0,
    min_hole_mm: float = 1.0,
    cut_color: str = "#ff0000",
) -> dict:
    sheets = plan(mesh, width_mm, bridge_mm, margin_mm, min_hole_mm)
    bad = [s.color for s in sheets if not s.connected]
    if bad:  # cannot happen by construction; a failure here is a bug, never a silent bad file
        raise AssertionError(f"stencil sheets for {', '.join(bad)} fell apart")
    names = write(sheets, folder, _color(cut_color))
    H = mesh.height * width_mm / mesh.width
    return {
        "width_mm": round(width_mm, 3),
        "height_mm": round(H, 3),
        "bridge_mm": bridge_mm,
        "margin_mm": margin_mm,
        "sheets": [
            {
                "file": n + ".svg",
                "color": s.color,
                "holes": len(s.holes),
                "faces_too_small": int(len(s.skipped)),
                "uncut_area_cm2": round(
                    float(mesh.areas[s.skipped].sum()) * (width_mm / mesh.width) ** 2 / 100, 2
                ),
                "connected": s.connected,
                "min_bridge_mm": round(s.min_bridge_mm, 4) if s.holes else None,
                "open_area_cm2": round(sum(h.area for h in s.holes) / 100, 2),
            }
            for n, s in zip(names, sheets, strict=True)
        ],
        # None when no face is large enough for a hole (nothing to bridge)
        "min_bridge_mm": round(min(s.min_bridge_mm for s in sheets), 4)
        if any(s.holes for s in sheets)
        else None,
        "all_connected": all(s.connected for s in sheets),
    }
