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
>>> mesh = lowpoly.stylize("example:astronaut", method="delaunay", faces=64, palette="slowly", size=64)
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

from ..color.palette import Palette, hex_bytes, parse_hex
from ..errors import InputError
from ..mesh import Mesh
from ..options import Option
from . import common as C
from .crochet_pattern import MIN_ROWS, MIN_STITCHES, PiecePattern, piece_pattern, yarn_cm
from .patchwork import PAGE, check_page
from .registry import register

GAUGE = 20.0  # single crochet stitches per 10 cm (the 0.5 cm stitch of the tapestry comparison)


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
    gauge: float = GAUGE  # stitches per 10 cm
    row_gauge: float = GAUGE  # rows per 10 cm
    patterns: list[PiecePattern] | None = None  # per face
    yarn_per_stitch_cm: float | None = None

    def yarn(self) -> list[dict]:
        """Per color: pieces, stitches and yarn in metres (with the allowance)."""
        out = []
        for g, hx in enumerate(self.colors):
            fs = np.flatnonzero(self.label == g)
            st = int(sum(self.patterns[f].stitches for f in fs))
            m = yarn_cm(st, self.gauge, self.yarn_per_stitch_cm) / 100
            out.append({"yarn": hx, "pieces": len(fs), "stitches": st, "metres": round(m, 1)})
        return out

    @property
    def too_small(self) -> list[int]:
        """Piece numbers too small to crochet (an edge under MIN_STITCHES stitches or under MIN_ROWS rows)."""
        return sorted(int(self.number[f]) for f, p in enumerate(self.patterns) if p.too_small)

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
            pat = self.patterns[f]
            out.append(
                {
                    "piece": n,
                    "yarn": self.colors[self.label[f]],
                    "edge_1_cm": round(float(e[0]), 1),
                    "edge_2_cm": round(float(e[1]), 1),
                    "edge_3_cm": round(float(e[2]), 1),
                    "area_cm2": round(float(_area(self.vertices_mm[self.faces[f]])) / 100, 1),
                    "base_edge": pat.base_edge + 1,
                    "foundation_chain": pat.base_stitches + 1,
                    "rows": pat.rows,
                    "stitches": pat.stitches,
                    "too_small": pat.too_small,
                    "join_to": " ".join(str(j) for j in self.joins[f]),
                    "pattern": pat.text(),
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


def plan(
    mesh: Mesh,
    width_mm: float,
    stitch_cm: float | None = None,
    row_cm: float | None = None,
    image=None,
    gauge: float = GAUGE,
    row_gauge: float | None = None,
    yarn_per_stitch_cm: float | None = None,
) -> CrochetPlan:
    """The crochet plan at `width_mm` wide and `gauge` single crochets (and `row_gauge` rows, default the
    same) per 10 cm; the tapestry comparison uses the same stitch unless `stitch_cm` / `row_cm` say."""
    row_gauge = gauge if row_gauge is None else row_gauge
    for name, v in (("--gauge", gauge), ("--row-gauge", row_gauge)):
        if not np.isfinite(v) or not 1 <= v <= 200:
            raise InputError(f"{name} is stitches (rows) per 10 cm, between 1 and 200; got {v!r}")
    stitch_cm = 10 / gauge if stitch_cm is None else stitch_cm
    row_cm = 10 / row_gauge if row_cm is None else row_cm
    for name, v in (
        ("stitch width", stitch_cm),
        ("row height", row_cm),
        ("yarn per stitch", yarn_per_stitch_cm),
    ):
        if v is not None and (not np.isfinite(v) or v <= 0):
            raise InputError(f"the {name} must be a positive number of cm, got {v!r}")
    scale = width_mm / mesh.width
    H = mesh.height * scale
    cols, rows = max(1, int(round(width_mm / 10 / stitch_cm))), max(1, int(round(H / 10 / row_cm)))
    if cols * rows > 25_000_000:
        raise InputError(
            f"a {cols} x {rows} stitch grid is too large; give a smaller `width_mm` or larger stitches"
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
    patterns = [piece_pattern(t / 10, gauge, row_gauge) for t in tri]
    return CrochetPlan(
        width_mm,
        H,
        colors,
        label,
        order,
        number,
        edges_cm,
        joins,
        grid,
        stitch_cm,
        row_cm,
        V,
        mesh.faces,
        gauge,
        row_gauge,
        patterns,
        yarn_per_stitch_cm,
    )


def too_small_warning(p: CrochetPlan) -> str | None:
    """One line naming the pieces too small to crochet and the gauge or width that would fix them."""
    small = p.too_small
    if not small:
        return None
    need = 1.0
    for pat in p.patterns:  # how much larger (in stitches) the design must be for every piece to work
        need = max(need, MIN_STITCHES / max(pat.shortest_edge_stitches, 1e-9))
        need = max(need, (MIN_ROWS - 0.5) / max(pat.height_cm * p.row_gauge / 10, 1e-9))
    shown = ", ".join(map(str, small[:8])) + (", …" if len(small) > 8 else "")
    fix = (
        f"give --width-mm {p.width_mm * need:.0f} or --gauge {p.gauge * need:.0f}"
        if need <= 4
        else "they are slivers: use fewer faces, or a method with fairer triangles (--method alps)"
    )
    return (
        f"{len(small)} of {len(p.order)} pieces are too small to crochet at {p.gauge:g} stitches per 10 cm "
        f"(an edge under {MIN_STITCHES} stitches or fewer than {MIN_ROWS} rows: pieces {shown}); they are "
        f"marked ! in the pattern, to be embroidered on; to crochet them all, {fix}"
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

    pal = np.array([hex_bytes(h) for h in p.colors], np.uint8)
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
    _pattern_pages(c, p, PW, PH, margin)
    c.save()


def _pattern_pages(c, p: CrochetPlan, PW: float, PH: float, margin: float) -> None:
    """The written pattern: gauge, yarn per color, how to work and join, then every piece's rows."""
    import textwrap

    from reportlab.lib.units import mm

    from .patchwork import _rgb

    y = PH - margin

    def line(text, size=9, bold=False, x=0.0, gap=1.45):
        nonlocal y
        if y < margin + 6:
            c.showPage()
            y = PH - margin
        c.setFillColor(_rgb("#000000"))
        c.setFont("Helvetica-Bold" if bold else "Helvetica", size)
        c.drawString((margin + x) * mm, y * mm, text)
        y -= size * gap * 25.4 / 72

    small = set(p.too_small)
    line(
        f"Crochet pattern: {p.width_mm / 10:.0f} x {p.height_mm / 10:.0f} cm in {len(p.order)} pieces",
        13,
        True,
    )
    line(
        f"Gauge: {p.gauge:g} single crochet (sc) and {p.row_gauge:g} rows = 10 cm. Crochet a swatch first; "
        "with more stitches per 10 cm",
    )
    line("use a smaller hook, with fewer a larger one.")
    line("")
    line("Yarn", 11, True)
    for r in p.yarn():
        c.setFillColor(_rgb(r["yarn"]))
        c.rect(margin * mm, (y - 0.6) * mm, 3.5 * mm, 3 * mm, stroke=1, fill=1)
        line(
            f"{r['yarn']}   {r['pieces']:>4} pieces   {r['stitches']:>7} sc   about {r['metres']:.0f} m", x=6
        )
    line(
        "Yarn is an estimate (one sc takes about 6 stitch widths of yarn, plus 15 % for chains, tails and seams).",
        8,
    )
    line("")
    line("How to work a piece", 11, True)
    for t in (
        "Each piece is a triangle worked flat in rows of sc from its base edge (its longest edge) to the opposite",
        "corner: chain the foundation, then row 1 along it. 'dec' is sc2tog: one stitch fewer at that end of the",
        "row. Chain 1 and turn at the end of every row. Measure the base against the table's edge length.",
    ):
        line(t)
    line("")
    line("Assembly", 11, True)
    for t in (
        "Join the pieces in number order (the chart's numbers): each piece is sewn or slip-stitched to the earlier",
        "pieces listed under 'join to', so every new piece meets the work already joined. Crochet all the pieces",
        f"of one yarn before changing: {len(p.colors) - 1} yarn changes in all.",
    ):
        line(t)
    if small:
        line("")
        line(
            f"{len(small)} pieces (marked !) are too small to crochet at this gauge: embroider them on afterwards.",
            9,
            True,
        )
    c.showPage()
    y = PH - margin
    for r in p.rows():
        flag = " !" if r["piece"] in small else ""
        head = (
            f"{r['piece']:>4}{flag}   {r['yarn']}   edges {r['edge_1_cm']:.1f} / {r['edge_2_cm']:.1f} / "
            f"{r['edge_3_cm']:.1f} cm, base = edge {r['base_edge']}   {r['rows']} rows, {r['stitches']} sc   "
            f"join to {r['join_to'] or '-'}"
        )
        if y < margin + 14:
            c.showPage()
            y = PH - margin
        c.setFillColor(_rgb(r["yarn"]))
        c.rect((margin - 5) * mm, (y - 0.6) * mm, 3 * mm, 2.6 * mm, stroke=1, fill=1)
        line(head, 8, True)
        for t in textwrap.wrap(r["pattern"], 130):
            line(t, 7, x=6)
        y -= 1.0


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
        "--gauge",
        "gauge",
        float,
        help="crochet: single crochet stitches per 10 cm, from your swatch",
        metavar="STITCHES_PER_10CM",
    ),
    Option(
        "--row-gauge",
        "row_gauge",
        float,
        help="crochet: rows per 10 cm (default: the same as --gauge)",
        metavar="ROWS_PER_10CM",
    ),
    Option(
        "--yarn-per-stitch-cm",
        "yarn_per_stitch_cm",
        float,
        help="crochet: yarn one stitch takes, measured on your swatch (default: 6 stitch widths)",
        metavar="CM",
    ),
    Option(
        "--stitch-cm",
        "stitch_cm",
        float,
        help="crochet: width of one tapestry stitch (default: from --gauge)",
        metavar="CM",
    ),
    Option(
        "--row-cm",
        "row_cm",
        float,
        help="crochet: height of one tapestry row (default: from --row-gauge)",
        metavar="CM",
    ),
    PAGE,
)


@register(
    "crochet",
    "a crochet pattern, one piece per face: gauge, rows and stitches, yarn per color, assembly order; vs tapestry",
    OPTIONS,
)
def run(
    mesh: Mesh,
    width_mm: float,
    folder: Path,
    *,
    image=None,
    gauge: float = GAUGE,
    row_gauge: float | None = None,
    yarn_per_stitch_cm: float | None = None,
    stitch_cm: float | None = None,
    row_cm: float | None = None,
    page: str = "a4",
) -> dict:
    page = check_page(page)
    p = plan(mesh, width_mm, stitch_cm, row_cm, image, gauge, row_gauge, yarn_per_stitch_cm)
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
    warning = too_small_warning(p)
    return {
        "width_cm": round(p.width_mm / 10, 2),
        "height_cm": round(p.height_mm / 10, 2),
        "gauge_stitches_per_10cm": p.gauge,
        "gauge_rows_per_10cm": p.row_gauge,
        "pieces": len(p.order),
        "colors": len(p.colors),
        "stitches": int(sum(x.stitches for x in p.patterns)),
        "yarn": p.yarn(),
        "edge_cm_min": round(float(p.edges_cm.min()), 2),
        "edge_cm_max": round(float(p.edges_cm.max()), 2),
        # a piece needs a few stitches per side (and rows) to be crocheted at all
        "pieces_too_small": len(p.too_small),
        "pieces_with_an_edge_under_2_stitches": int((p.edges_cm.min(axis=1) < 2 * 10 / p.gauge).sum()),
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
        "warnings": [warning] if warning else [],
    }
