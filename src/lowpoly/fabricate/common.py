"""Geometry shared by the fabrication kinds: millimetre scale, color groups, merged pieces, the cut-edge graph
merged into polylines, and small SVG/DXF writers.

A *group* is one material (a palette color, or one exact color when the mesh has no palette). A *piece* is an
edge-connected set of faces of one group, merged into one polygon with ``shapely.coverage_union_all``
(exact on a valid mesh: the faces share their vertices bit for bit). Two faces of one color that touch only
at a vertex are two pieces: a sheet cannot hold together through a point.

Examples
--------
>>> import numpy as np
>>> from lowpoly.mesh import Mesh
>>> m = Mesh([[0, 0], [4, 0], [4, 3], [0, 3]], [[0, 1, 2], [0, 2, 3]], 4, 3, colors=[[1, 0, 0], [1, 0, 0]])
>>> ps = pieces(m, scale=10.0)
>>> len(ps), round(ps[0].polygon.area, 6)
(1, 1200.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.sax.saxutils import escape, quoteattr

import numpy as np
import shapely

from ..color.palette import hex_bytes, parse_hex, to_hex
from ..mesh import Mesh

MM_PER_PT = 25.4 / 72.0


@dataclass
class Piece:
    """One merged polygon of one color (coordinates in mm)."""

    number: int  # 1-based, in the order of `pieces`
    group: int  # index into `groups(mesh)[1]`
    faces: np.ndarray  # face indices of the mesh
    polygon: shapely.Polygon

    @property
    def area(self) -> float:
        return float(self.polygon.area)

    def label_point(self) -> tuple[float, float, float]:
        """(x, y, radius) of the largest circle inside the piece: where its number goes, and how big."""
        circle = shapely.maximum_inscribed_circle(self.polygon, tolerance=0.02 * math.sqrt(self.area + 1e-12))
        c = shapely.get_coordinates(circle)
        return float(c[0, 0]), float(c[0, 1]), float(np.linalg.norm(c[1] - c[0]))


def groups(mesh: Mesh) -> tuple[np.ndarray, list[str]]:
    """(group index per face, hex color per group).

    With a palette, groups follow palette order (unused colors dropped); otherwise one group per exact
    color, in order of first appearance."""
    if mesh.palette is not None and mesh.palette_index is not None:
        used = np.unique(mesh.palette_index)
        remap = np.full(len(mesh.palette), -1, np.int64)
        remap[used] = np.arange(len(used))
        return remap[mesh.palette_index], [mesh.palette.hex[k] for k in used]
    hexes = [to_hex(c) for c in mesh.colors]
    order: dict[str, int] = {}
    label = np.array([order.setdefault(h, len(order)) for h in hexes], np.int64)
    return label, list(order)


def mm_vertices(mesh: Mesh, scale: float) -> np.ndarray:
    """Vertex coordinates in mm (one multiply per coordinate, so shared vertices stay bit-identical)."""
    return mesh.vertices * scale


def triangles(mesh: Mesh, scale: float) -> np.ndarray:
    """F shapely triangles in mm."""
    tri = mm_vertices(mesh, scale)[mesh.faces]
    return shapely.polygons(np.concatenate([tri, tri[:, :1]], axis=1))


def same_group_components(mesh: Mesh, label: np.ndarray) -> np.ndarray:
    """Component id per face: faces joined through edges whose two faces have the same group."""
    from scipy.sparse import coo_matrix  # imported here: the CLI builds its parser without scipy
    from scipy.sparse.csgraph import connected_components

    adj = mesh.face_adjacency
    same = adj[label[adj[:, 0]] == label[adj[:, 1]]]
    n = mesh.n_faces
    g = coo_matrix((np.ones(len(same)), (same[:, 0], same[:, 1])), shape=(n, n))
    return connected_components(g, directed=False)[1]


def pieces(mesh: Mesh, scale: float) -> list[Piece]:
    """Merged same-color pieces in mm, numbered 1… by color group, then top to bottom, left to right."""
    label, _ = groups(mesh)
    comp = same_group_components(mesh, label)
    tris = triangles(mesh, scale)
    cent = mesh.centroids * scale
    out = []
    for c in range(comp.max() + 1):
        idx = np.flatnonzero(comp == c)
        poly = shapely.coverage_union_all(tris[idx])
        if poly.geom_type != "Polygon":  # cannot happen for an edge-connected set of a valid mesh
            raise AssertionError(f"piece of faces {idx[:5].tolist()} merged into a {poly.geom_type}")
        out.append(Piece(0, int(label[idx[0]]), idx, shapely.normalize(poly)))
    # reading order: rows of about one piece height, then x
    rows = np.array([cent[p.faces, 1].min() for p in out])
    xs = np.array([cent[p.faces, 0].min() for p in out])
    band = max(float(np.sqrt(np.median([p.area for p in out]))), 1e-9)
    order = sorted(range(len(out)), key=lambda i: (out[i].group, int(rows[i] // band), xs[i]))
    out = [out[i] for i in order]
    for n, p in enumerate(out, 1):
        p.number = n
    return out


def piece_of_face(mesh: Mesh, ps: list[Piece]) -> np.ndarray:
    owner = np.empty(mesh.n_faces, np.int64)
    for k, p in enumerate(ps):
        owner[p.faces] = k
    return owner


def boundary_edge_mask(mesh: Mesh, region: np.ndarray) -> np.ndarray:
    """Edges of `mesh.edges` that separate two regions (region = an id per face) or lie on the border."""
    ef = mesh.edge_faces
    border = ef[:, 1] < 0
    a = region[ef[:, 0]]
    b = np.where(border, -1, region[np.maximum(ef[:, 1], 0)])
    return border | (a != b)


def chain(edges: np.ndarray) -> list[np.ndarray]:
    """Merge an undirected edge set (E×2 vertex ids) into polylines that stop at vertices of degree ≠ 2.

    Every edge lands in exactly one polyline; a closed loop repeats its first vertex at the end."""
    edges = np.asarray(edges, np.int64).reshape(-1, 2)
    if len(edges) == 0:
        return []
    nbrs: dict[int, list[tuple[int, int]]] = {}
    for e, (u, v) in enumerate(edges.tolist()):
        nbrs.setdefault(u, []).append((v, e))
        nbrs.setdefault(v, []).append((u, e))
    used = np.zeros(len(edges), bool)
    lines = []

    def walk(start: int, first: tuple[int, int]) -> list[int]:
        line = [start]
        v, e = first
        used[e] = True
        line.append(v)
        while len(nbrs[v]) == 2 and v != start:
            nxt = next(((w, f) for w, f in nbrs[v] if not used[f]), None)
            if nxt is None:
                break
            v, e = nxt
            used[e] = True
            line.append(v)
        return line

    for u in sorted(nbrs):  # open chains from every junction or end
        if len(nbrs[u]) != 2:
            for item in nbrs[u]:
                if not used[item[1]]:
                    lines.append(np.array(walk(u, item)))
    for u in sorted(nbrs):  # what is left are closed loops of degree-2 vertices
        for item in nbrs[u]:
            if not used[item[1]]:
                lines.append(np.array(walk(u, item)))
    return lines


def polyline_edges(lines: list[np.ndarray]) -> np.ndarray:
    """The sorted vertex pairs of every segment of `lines` (one row per segment, repeats kept)."""
    if not lines:
        return np.empty((0, 2), np.int64)
    return np.sort(np.concatenate([np.stack([ln[:-1], ln[1:]], axis=1) for ln in lines]), axis=1)


# -- SVG ---------------------------------------------------------------------------------------------------
SVG_NS = 'xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"'


def num(x: float) -> str:
    s = f"{x:.4f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def path_d(coords, closed: bool = True) -> str:
    c = np.asarray(coords, float)
    if closed and len(c) > 1 and np.allclose(c[0], c[-1]):
        c = c[:-1]
    d = "M" + "L".join(f"{num(x)},{num(y)}" for x, y in c)
    return d + ("Z" if closed else "")


def polygon_d(poly) -> str:
    """Path data of a polygon with its holes (draw with fill-rule evenodd)."""
    rings = [poly.exterior, *poly.interiors]
    return "".join(path_d(r.coords) for r in rings)


def svg_document(
    width_mm: float, height_mm: float, body: list[str], ns: str = "", origin=(0.0, 0.0), title: str = ""
) -> str:
    """An SVG whose user unit is one millimetre (width/height in mm, viewBox in mm)."""
    x0, y0 = origin
    head = (
        f'<svg {SVG_NS}{(" " + ns) if ns else ""} width="{num(width_mm)}mm" height="{num(height_mm)}mm" '
        f'viewBox="{num(x0)} {num(y0)} {num(width_mm)} {num(height_mm)}">'
    )
    t = [f"<title>{escape(title)}</title>"] if title else []
    return "\n".join([head, *t, *body, "</svg>\n"])


def layer(label: str, items: list[str], attrs: str = "") -> list[str]:
    return [
        f'<g inkscape:groupmode="layer" inkscape:label={quoteattr(label)}{(" " + attrs) if attrs else ""}>',
        *items,
        "</g>",
    ]


def svg_text(x: float, y: float, text: str, size: float, fill: str) -> str:
    return (
        f'<text x="{num(x)}" y="{num(y)}" font-family="sans-serif" font-size="{num(size)}" '
        f'text-anchor="middle" dominant-baseline="central" fill="{fill}">{escape(text)}</text>'
    )


def contrast(hx: str) -> str:
    """Black or white, whichever reads better on `hx`."""
    r, g, b = parse_hex(hx).tolist()
    return "#000000" if 0.299 * r + 0.587 * g + 0.114 * b > 0.55 else "#ffffff"


# -- DXF ---------------------------------------------------------------------------------------------------
def dxf_new():
    """A new ezdxf R2010 drawing in millimetres."""
    import ezdxf
    from ezdxf import units

    doc = ezdxf.new("R2010", setup=False)
    doc.units = units.MM
    doc.header["$MEASUREMENT"] = 1
    return doc


def nearest_aci(rgb) -> int:
    """The AutoCAD Color Index (1–255) nearest to an sRGB triple (0–255): what laser and plotter programs
    map to cut / engrave / power settings (red 1 and blue 5 for the usual cut and engrave colors). ACI 7
    is never chosen: it shows black or white depending on the background."""
    from ezdxf.colors import aci2rgb

    codes = [i for i in range(1, 256) if i != 7]  # 7 is drawn black or white by the background: no color
    table = np.array([aci2rgb(i) for i in codes], float)
    return codes[int(np.argmin(((table - np.asarray(rgb, float)) ** 2).sum(axis=1)))]


def dxf_layer(doc, name: str, hx: str | None = None) -> str:
    """Add a layer and return its name (DXF-safe). With a color `hx`, the layer carries both the nearest
    ACI (older readers and laser software key on it) and the exact true color."""
    safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)
    if safe not in doc.layers:
        lay = doc.layers.add(safe)
        if hx:
            rgb = tuple(hex_bytes(hx).tolist())
            lay.color = nearest_aci(rgb)
            lay.rgb = rgb
    return safe


def dxf_save(doc, path) -> None:
    """Write the drawing with its extents in the header ($EXTMIN/$EXTMAX) and the view zoomed to them, so
    a viewer opens on the design instead of an empty default window."""
    from ezdxf import bbox, zoom

    msp = doc.modelspace()
    box = bbox.extents(msp)
    if box.has_data:  # ezdxf copies the layout's extents and limits into the header when it saves
        msp.dxf.extmin = (box.extmin.x, box.extmin.y, 0.0)
        msp.dxf.extmax = (box.extmax.x, box.extmax.y, 0.0)
        msp.dxf.limmin = (box.extmin.x, box.extmin.y)
        msp.dxf.limmax = (box.extmax.x, box.extmax.y)
        zoom.extents(msp)
        doc.header["$EXTMIN"] = (
            msp.dxf.extmin
        )  # ezdxf does not copy an extent at the origin (Vec3 0 is false)
        doc.header["$EXTMAX"] = msp.dxf.extmax
    doc.saveas(path)


def dxf_polyline(msp, coords, layer_name: str, closed: bool, flip_h: float) -> None:
    """DXF's y axis points up: store (x, H − y) so the drawing looks like the SVG."""
    c = np.asarray(coords, float)
    if closed and len(c) > 1 and np.allclose(c[0], c[-1]):
        c = c[:-1]
    pts = [(float(x), float(flip_h - y)) for x, y in c]
    msp.add_lwpolyline(pts, close=closed, dxfattribs={"layer": layer_name})


def dxf_text(msp, x: float, y: float, text: str, size: float, layer_name: str, flip_h: float) -> None:
    from ezdxf.enums import TextEntityAlignment

    t = msp.add_text(text, height=size, dxfattribs={"layer": layer_name})
    t.set_placement((x, flip_h - y), align=TextEntityAlignment.MIDDLE_CENTER)
