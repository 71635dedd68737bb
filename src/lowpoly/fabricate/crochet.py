"""Crochet: the patch-based plan of ALPS Fig. 13 — every face crocheted on its own in one yarn, then joined —
compared with a pixel-grid tapestry plan of the same image and size (ALPS, Sec. 5 "Tapestry crocheting").

For each face: its number (the assembly order), yarn color, the lengths of its three edges in cm and the
numbers of the earlier faces it is joined to. The assembly order is a breadth-first walk of the dual graph
from the top-left face, so each new face is sewn to at least one face already in place.

The comparison counts yarn changes. Tapestry crochet works row by row across a grid of stitches
(`stitch_cm` wide, `row_cm` tall) and changes yarn wherever two neighbouring stitches of a row differ. The
patch plan changes yarn never inside a piece; crocheting the pieces grouped by color needs only
(colors − 1) changes. The grid is read from the source image (quantised to the mesh's colors in Oklab) when
it is given, otherwise from the mesh itself.

Files: ``crochet-chart.svg`` and ``crochet.pdf`` (chart, then the face table), ``crochet.csv``, and
``tapestry-plan.png`` (the pixel-grid plan, one square per stitch).

Examples
--------
>>> import lowpoly
>>> mesh = lowpoly.stylize("example:astronaut", faces=64, palette="slowly", size=64)
>>> p = plan(mesh, width_mm=500)
>>> len(p.order) == mesh.n_faces, p.tapestry_changes > 0
(True, True)
"""

from __future__ import annotations

import csv
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..color.palette import Palette, parse_hex
from ..errors import InputError
from ..mesh import Mesh
from ..methods.registry import Option
from . import common as C
from . import register


@dataclass
class CrochetPlan:
    width_mm: float
    height_mm: float
    colors: list[str]
    label: np.ndarray  # color group per face
    order: np.ndarray  # face index of piece number 1, 2, …
    number: np.ndarray  # piece number per face
    edges_cm: np.ndarray  # F×3 edge lengths (a→b, b→c, c→a), cm
    joins: list[list[int]]  # per face: numbers of earlier pieces it is sewn to
    grid: np.ndarray  # rows×cols color group per stitch (the tapestry plan)
    stitch_cm: float
    row_cm: float
    vertices_mm: np.ndarray
    faces: np.ndarray

    @property
    def tapestry_changes(self) -> int:
        """Yarn changes of the tapestry plan: neighbouring stitches of a row in different colors."""
        return int((self.grid[:, 1:] != self.grid[:, :-1]).sum())

    @property
    def changes_in_assembly_order(self) -> int:
        lab = self.label[self.order]
        return int((lab[1:] != lab[:-1]).sum())

    def rows(self) -> list[dict]:
        out = []
        for n, f in enumerate(self.order, 1):
            e = self.edges_cm[f]
            out.append(
                {
                    "piece": n,
                    "yarn": self.colors[self.label[f]],
                    "edge_1_cm": round(float(e[0]), 1),
                    "edge_2_cm": round(float(e[1]), 1),
                    "edge_3_cm": round(float(e[2]), 1),
                    "area_cm2": round(float(_area(self.vertices_mm[self.faces[f]])) / 100, 1),
                    "join_to": " ".join(str(j) for j in self.joins[f]),
                }
            )
        return out


def _area(t: np.ndarray) -> float:
    e1, e2 = t[1] - t[0], t[2] - t[0]
    return 0.5 * abs(e1[0] * e2[1] - e1[1] * e2[0])


def assembly_order(mesh: Mesh, pos: np.ndarray) -> np.ndarray:
    """Breadth-first order of the dual graph from the top-left face; neighbours taken top to bottom."""
    n = mesh.n_faces
    nbr: list[list[int]] = [[] for _ in range(n)]
    for a, b in mesh.face_adjacency.tolist():
        nbr[a].append(b)
        nbr[b].append(a)
    key = pos[:, 1] + 0.5 * pos[:, 0]
    start = int(np.argmin(pos[:, 0] + pos[:, 1]))
    seen = np.zeros(n, bool)
    seen[start] = True
    out, queue = [], deque([start])
    while queue:
        f = queue.popleft()
        out.append(f)
        for g in sorted(nbr[f], key=lambda g: key[g]):
            if not seen[g]:
                seen[g] = True
                queue.append(g)
    return np.array(out, np.int64)  # a valid mesh's dual graph is connected: every face is reached


def tapestry_grid(
    mesh: Mesh, colors: list[str], label: np.ndarray, cols: int, rows: int, image=None
) -> np.ndarray:
    """rows×cols color group per stitch: from `image` (quantised to `colors`) or from the mesh's faces."""
    if image is not None:
        from ..image import load_image, resize

        img = resize(load_image(image), cols, rows)
        pal = Palette([parse_hex(h) for h in colors])
        return pal.nearest(img.reshape(-1, 3)).reshape(rows, cols)
    from ..render import face_ids

    ids = face_ids(mesh, cols, rows)
    return label[np.maximum(ids, 0)]


def plan(mesh: Mesh, width_mm: float, stitch_cm: float = 0.5, row_cm: float = 0.5, image=None) -> CrochetPlan:
    for name, v in (("stitch width", stitch_cm), ("row height", row_cm)):
        if not np.isfinite(v) or v <= 0:
            raise InputError(f"the {name} must be a positive number of cm, got {v!r}")
    scale = width_mm / mesh.width
    H = mesh.height * scale
    cols, rows = max(1, int(round(width_mm / 10 / stitch_cm))), max(1, int(round(H / 10 / row_cm)))
    if cols * rows > 25_000_000:
        raise InputError(
            f"a {cols} x {rows} stitch grid is too large; give a smaller --width-mm or larger stitches"
        )
    label, colors = C.groups(mesh)
    V = C.mm_vertices(mesh, scale)
    tri = V[mesh.faces]
    edges_cm = (
        np.stack([np.linalg.norm(tri[:, (k + 1) % 3] - tri[:, k], axis=1) for k in range(3)], axis=1) / 10
    )
    order = assembly_order(mesh, tri.mean(axis=1))
    number = np.empty(mesh.n_faces, np.int64)
    number[order] = np.arange(1, mesh.n_faces + 1)
    joins: list[list[int]] = [[] for _ in range(mesh.n_faces)]
    for a, b in mesh.face_adjacency.tolist():
        late, early = (a, b) if number[a] > number[b] else (b, a)
        joins[late].append(int(number[early]))
    joins = [sorted(j) for j in joins]
    grid = tapestry_grid(mesh, colors, label, cols, rows, image)
    return CrochetPlan(
        width_mm, H, colors, label, order, number, edges_cm, joins, grid, stitch_cm, row_cm, V, mesh.faces
    )


def chart_svg(p: CrochetPlan) -> str:
    body = []
    sw = C.num(0.0015 * p.width_mm + 0.2)
    for f in p.order:
        hx = p.colors[p.label[f]]
        body.append(
            f'<path fill="{hx}" stroke="#000000" stroke-width="{sw}" stroke-linejoin="round" '
            f'd="{C.path_d(p.vertices_mm[p.faces[f]])}"/>'
        )
    for f in p.order:
        x, y, r = _incircle(p.vertices_mm[p.faces[f]])
        body.append(
            C.svg_text(
                x, y, str(p.number[f]), float(np.clip(r * 0.9, 0.8, 30)), C.contrast(p.colors[p.label[f]])
            )
        )
    return C.svg_document(
        p.width_mm, p.height_mm, body, title="lowpoly crochet chart (piece numbers = assembly order)"
    )


def _incircle(t: np.ndarray) -> tuple[float, float, float]:
    a, b, c = (np.linalg.norm(t[(k + 2) % 3] - t[(k + 1) % 3]) for k in range(3))
    s = a + b + c
    x, y = (a * t[0] + b * t[1] + c * t[2]) / s
    return float(x), float(y), 2 * _area(t) / s


def tapestry_png(p: CrochetPlan, path: Path, cell: int = 6) -> None:
    from PIL import Image

    pal = np.array([[int(h[i : i + 2], 16) for i in (1, 3, 5)] for h in p.colors], np.uint8)
    img = pal[p.grid]
    rows, cols = p.grid.shape
    cell = max(1, min(cell, 1600 // max(cols, rows, 1)))
    img = np.repeat(np.repeat(img, cell, axis=0), cell, axis=1)
    if cell >= 4:  # faint stitch grid
        img[::cell] = (img[::cell] * 0.8).astype(np.uint8)
        img[:, ::cell] = (img[:, ::cell] * 0.8).astype(np.uint8)
    Image.fromarray(img).save(path, optimize=True)


def write_pdf(p: CrochetPlan, path: Path, page: str = "a4") -> None:
    from reportlab.lib.units import mm
    from reportlab.pdfgen import canvas

    from .patchwork import PAGES, _rgb

    PW, PH = PAGES[page]
    margin = 12.0
    c = canvas.Canvas(str(path), pagesize=(PW * mm, PH * mm))
    c.setTitle("lowpoly crochet plan")
    # chart
    k = min((PW - 2 * margin) / p.width_mm, (PH - 3 * margin) / p.height_mm)
    c.setFont("Helvetica-Bold", 12)
    c.drawCentredString(
        PW * mm / 2,
        (PH - margin + 2) * mm,
        f"Crochet chart {p.width_mm / 10:.0f} x {p.height_mm / 10:.0f} cm, {len(p.order)} pieces",
    )
    c.saveState()
    c.translate(margin * mm, (PH - 2 * margin) * mm)
    c.scale(k * mm, -k * mm)
    c.setLineWidth(0.2 / k)
    for f in p.order:
        t = p.vertices_mm[p.faces[f]]
        c.setFillColor(_rgb(p.colors[p.label[f]]))
        path_ = c.beginPath()
        path_.moveTo(*t[0])
        path_.lineTo(*t[1])
        path_.lineTo(*t[2])
        path_.close()
        c.drawPath(path_, stroke=1, fill=1)
    for f in p.order:
        x, y, r = _incircle(p.vertices_mm[p.faces[f]])
        size = float(np.clip(r * 0.9, 0.9 / k, 4.0 / k))
        c.saveState()
        c.translate(x, y)
        c.scale(1, -1)
        c.setFillColor(_rgb(C.contrast(p.colors[p.label[f]])))
        c.setFont("Helvetica", size)
        c.drawCentredString(0, -0.35 * size, str(p.number[f]))
        c.restoreState()
    c.restoreState()
    c.showPage()
    # table
    rows = p.rows()
    line, per_page = 4.4, int((PH - 2 * margin - 10) / 4.4)
    for start in range(0, len(rows), per_page):
        c.setFont("Helvetica-Bold", 9)
        c.drawString(margin * mm, (PH - margin) * mm, "piece  yarn      edges (cm)              joined to")
        c.setFont("Helvetica", 8)
        for n, r in enumerate(rows[start : start + per_page]):
            y = (PH - margin - 7 - n * line) * mm
            c.setFillColor(_rgb(r["yarn"]))
            c.rect(margin * mm + 10 * mm, y - 0.6 * mm, 3.5 * mm, 3 * mm, stroke=1, fill=1)
            c.setFillColor(_rgb("#000000"))
            c.drawString(margin * mm, y, f"{r['piece']:>4}")
            c.drawString(margin * mm + 15 * mm, y, r["yarn"])
            c.drawString(
                margin * mm + 33 * mm,
                y,
                f"{r['edge_1_cm']:5.1f}  {r['edge_2_cm']:5.1f}  {r['edge_3_cm']:5.1f}",
            )
            c.drawString(margin * mm + 68 * mm, y, r["join_to"])
        c.showPage()
    c.save()


def write(p: CrochetPlan, folder: Path, page: str = "a4") -> None:
    (folder / "crochet-chart.svg").write_text(chart_svg(p))
    with open(folder / "crochet.csv", "w", newline="") as fh:
        rows = p.rows()
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    write_pdf(p, folder / "crochet.pdf", page)
    tapestry_png(p, folder / "tapestry-plan.png")


OPTIONS = (
    Option(
        "--stitch-cm",
        "stitch_cm",
        float,
        0.5,
        "crochet: width of one stitch (tapestry comparison)",
        metavar="CM",
    ),
    Option(
        "--row-cm", "row_cm", float, 0.5, "crochet: height of one row (tapestry comparison)", metavar="CM"
    ),
    Option("--page", "page", str, "a4", "patchwork/crochet: PDF page size", choices=("a4", "letter")),
)


@register(
    "crochet", "one crocheted piece per face: chart, edge lengths, assembly order; vs tapestry", OPTIONS
)
def run(
    mesh: Mesh,
    width_mm: float,
    folder: Path,
    *,
    image=None,
    stitch_cm: float = 0.5,
    row_cm: float = 0.5,
    page: str = "a4",
) -> dict:
    page = page.lower()
    if page not in ("a4", "letter"):
        raise InputError(f"unknown page size {page!r}: use a4 or letter")
    p = plan(mesh, width_mm, stitch_cm, row_cm, image)
    write(p, folder, page)
    seam = (
        float(
            sum(
                np.linalg.norm(p.vertices_mm[a] - p.vertices_mm[b])
                for a, b in mesh.edges[mesh.edge_faces[:, 1] >= 0]
            )
        )
        / 1000
    )
    rows, cols = p.grid.shape
    return {
        "width_cm": round(p.width_mm / 10, 2),
        "height_cm": round(p.height_mm / 10, 2),
        "pieces": len(p.order),
        "colors": len(p.colors),
        "edge_cm_min": round(float(p.edges_cm.min()), 2),
        "edge_cm_max": round(float(p.edges_cm.max()), 2),
        # a piece needs a few stitches per side to be crocheted at all
        "pieces_with_an_edge_under_2_stitches": int((p.edges_cm.min(axis=1) < 2 * stitch_cm).sum()),
        "seam_length_m": round(seam, 2),
        "yarn_changes_pieces_grouped_by_color": len(p.colors) - 1,
        "yarn_changes_in_assembly_order": p.changes_in_assembly_order,
        "yarn_changes_inside_pieces": 0,
        "tapestry": {
            "grid": f"{cols}x{rows}",
            "stitches": cols * rows,
            "color_changes": p.tapestry_changes,
            "rows_with_changes": int((p.grid[:, 1:] != p.grid[:, :-1]).any(axis=1).sum()),
            "from": "image" if image is not None else "mesh",
        },
    }
