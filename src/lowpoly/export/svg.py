"""SVG export and import.

The SVG is seamless by construction. Two triangles drawn edge to edge each anti-alias their shared edge
against whatever lies below, so a plain triangle SVG shows see-through hairlines between same-colored faces
in every real renderer. We write, bottom to top:

1. a locked ``regions`` layer: each color's faces merged into one path (``shapely.coverage_union_all``,
   exact on a valid mesh), stroked in its own color so neighbouring regions overlap by half a stroke —
   every pixel is covered opaquely, and a same-color area has no inner edge at all;
2. one editable Inkscape layer per palette color holding one path per triangle (exact geometry), which
   decides the color boundaries.

``seams=False`` writes the exact triangles only (no underlay, no strokes), for cutting machines. The
document has a ``<title>``, the Inkscape/sodipodi namespaces, a ``sodipodi:namedview`` with the document
units, and width/height with units: px by default, or millimetres (``width_mm``) with the viewBox kept in
image pixels.

Examples
--------
>>> import numpy as np, tempfile, os
>>> from lowpoly.mesh import Mesh
>>> m = Mesh([[0, 0], [4, 0], [4, 3], [0, 3]], [[0, 1, 2], [0, 2, 3]], 4, 3, colors=[[1, 0, 0], [0, 0, 1]])
>>> path = os.path.join(tempfile.mkdtemp(), "m.svg")
>>> save(m, path)
>>> load(path).n_faces
2
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from ..color.palette import Palette, parse_hex, to_hex
from ..errors import InputError
from ..geometry import boundary_edges
from ..mesh import Mesh
from ..triangulate.delaunay import orient

LOWPOLY_NS = "https://lowpoly.invalid/ns"
_NS = (
    'xmlns="http://www.w3.org/2000/svg" '
    'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
    'xmlns:sodipodi="http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd" '
    f'xmlns:lowpoly="{LOWPOLY_NS}"'
)
REGION_STROKE = 1.5  # px: neighbouring regions overlap by half of it, so no pixel is left part-covered


def _num(x: float) -> str:
    s = f"{x:.4f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _layers(mesh: Mesh) -> list[tuple[str, int | None, np.ndarray]]:
    """(label, palette index or None, face indices) per layer."""
    if mesh.palette is not None and mesh.palette_index is not None:
        out = []
        for k, hx in enumerate(mesh.palette.hex):
            idx = np.flatnonzero(mesh.palette_index == k)
            if len(idx):
                out.append((f"{k + 1:02d} {hx}", k, idx))
        return out
    hexes = np.array([to_hex(c) for c in mesh.colors])
    uniq = np.unique(hexes)
    if len(uniq) <= 64:
        return [(hx, None, np.flatnonzero(hexes == hx)) for hx in uniq]
    return [("faces", None, np.arange(mesh.n_faces))]


def _region_paths(mesh: Mesh) -> list[tuple[str, str]]:
    """(hex color, path data) of every color's merged region (holes and separate parts as subpaths)."""
    import shapely

    hexes = np.array([to_hex(c) for c in mesh.colors])
    tri = mesh.vertices[mesh.faces]
    polys = shapely.polygons(np.concatenate([tri, tri[:, :1]], axis=1))
    out = []
    for hx in dict.fromkeys(hexes.tolist()):  # colors in order of first face
        region = shapely.coverage_union_all(polys[hexes == hx])
        rings = [r for p in getattr(region, "geoms", [region]) for r in (p.exterior, *p.interiors)]
        d = "".join(
            "M" + "L".join(f"{_num(x)},{_num(y)}" for x, y in np.asarray(r.coords)[:-1]) + "Z" for r in rings
        )
        out.append((hx, d))
    return out


def _title(mesh: Mesh) -> str:
    meta = mesh.meta or {}
    parts = [f"lowpoly: {mesh.n_faces} triangles"]
    if meta.get("method"):
        parts.append(f"method {meta['method']}")
    if mesh.palette is not None:
        parts.append(f"palette {mesh.palette.name}")
    return ", ".join(parts)


def to_svg(mesh: Mesh, seams: bool = True, width_mm: float | None = None, title: str | None = None) -> str:
    """The SVG document as text; user units are image pixels (the viewBox is the mesh domain).

    `width_mm` writes width and height in millimetres (the aspect ratio kept), otherwise in px."""
    v = mesh.vertices
    w, h = _num(mesh.width), _num(mesh.height)
    if width_mm is None:
        size, units = f'width="{w}px" height="{h}px"', "px"
    else:
        if not np.isfinite(width_mm) or width_mm <= 0:
            raise InputError(f"the SVG width must be a positive number of mm, got {width_mm!r}")
        hmm = width_mm * mesh.height / mesh.width
        size, units = f'width="{_num(width_mm)}mm" height="{_num(hmm)}mm"', "mm"
    head = [
        f'<svg {_NS} version="1.1" {size} viewBox="0 0 {w} {h}">',
        f"<title>{escape(title or _title(mesh))}</title>",
        f'<sodipodi:namedview id="namedview" inkscape:document-units="{units}" pagecolor="#ffffff"/>',
    ]
    if mesh.palette is not None:
        head.append(
            f"<metadata><lowpoly:palette name={quoteattr(mesh.palette.name)} "
            f'colors="{",".join(mesh.palette.hex)}"/></metadata>'
        )
    body = []
    if seams:
        body.append(
            '<g id="regions" inkscape:groupmode="layer" inkscape:label="regions (seam underlay)" '
            f'sodipodi:insensitive="true" lowpoly:role="regions" stroke-width="{_num(REGION_STROKE)}" '
            'stroke-linejoin="round">'
        )
        for hx, d in _region_paths(mesh):
            body.append(
                f'<path lowpoly:role="region" fill="{hx}" stroke="{hx}" fill-rule="evenodd" d="{d}"/>'
            )
        body.append("</g>")
    for label, k, idx in _layers(mesh):
        attrs = f'inkscape:groupmode="layer" inkscape:label={quoteattr(label)}'
        if k is not None:
            attrs += f' lowpoly:palette-index="{k}"'
        body.append(f"<g {attrs}>")
        for f in idx:
            a, b, c = v[mesh.faces[f]]
            body.append(
                f'<path fill="{to_hex(mesh.colors[f])}" d="M{_num(a[0])},{_num(a[1])}L{_num(b[0])},{_num(b[1])}'
                f'L{_num(c[0])},{_num(c[1])}Z"/>'
            )
        body.append("</g>")
    return "\n".join(head + body + ["</svg>\n"])


def dumps(mesh: Mesh, seams: bool = True, width_mm: float | None = None, **_) -> bytes:
    return to_svg(mesh, seams=seams, width_mm=width_mm).encode()


def save(mesh: Mesh, path, seams: bool = True, width_mm: float | None = None, **_) -> None:
    Path(path).write_bytes(dumps(mesh, seams=seams, width_mm=width_mm))


# -- import ------------------------------------------------------------------------------------------------
_ROLE = f"{{{LOWPOLY_NS}}}role"


def _source_bytes(source) -> tuple[bytes, str]:
    """(the document's bytes, a name for messages) of a path, bytes or a binary/text file object."""
    if isinstance(source, (bytes, bytearray, memoryview)):
        return bytes(source), "the SVG data"
    if hasattr(source, "read"):
        data = source.read()
        return (data.encode() if isinstance(data, str) else bytes(data)), "the SVG stream"
    p = Path(source)
    try:
        return p.read_bytes(), repr(str(p))
    except OSError as e:
        raise InputError(f"cannot read {str(p)!r}: {e.strerror or e}") from None


def _physical_size(data: bytes) -> bool:
    """True when the root's width is given in a physical unit (mm, cm, in, pt, pc, q)."""
    import re
    import xml.etree.ElementTree as ET

    try:
        width = ET.fromstring(data).get("width") or ""
    except ET.ParseError:
        return False
    return re.fullmatch(r"\s*[0-9.eE+-]+\s*(mm|cm|in|pt|pc|q)\s*", width) is not None


def read_palette(data: bytes) -> Palette | None:
    """The palette in our metadata, found with an XML parser by namespace (not by prefix or attribute
    order, which an editor such as Inkscape may change on re-save); None when there is none."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(data)
    except ET.ParseError:
        return None
    el = root.find(f".//{{{LOWPOLY_NS}}}palette")
    if el is None or not el.get("colors"):
        return None
    try:
        return Palette([parse_hex(h.strip()) for h in el.get("colors").split(",")], el.get("name", "custom"))
    except (InputError, ValueError):
        return None


def _weld(points: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Merge points closer than `tol` (union-find over KD-tree pairs); (unique points, index per input)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    pairs = cKDTree(points).query_pairs(tol, output_type="ndarray")
    n = len(points)
    g = (
        coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
        if len(pairs)
        else coo_matrix((n, n))
    )
    _, label = connected_components(g, directed=False)
    uniq = np.zeros((label.max() + 1, 2))
    np.add.at(uniq, label, points)
    uniq /= np.bincount(label)[:, None]
    return uniq, label


def read_triangles(path) -> tuple[np.ndarray, np.ndarray, float, float, list]:
    """Triangles (T×3×2, px), their fill colors (T×3), the canvas size and each triangle's element values.

    `path` is a file name, the document's bytes or a file object. Our seam underlay (elements marked
    ``lowpoly:role="region"``) is skipped: the triangles are the mesh."""
    return _read_triangles(*_source_bytes(path))


def _read_triangles(data: bytes, name: str):
    import io

    import svgelements as se

    try:
        doc = se.SVG.parse(io.BytesIO(data), reify=True)
    except Exception as e:  # svgelements raises many kinds on malformed files
        raise InputError(f"cannot parse SVG {name}: {e}") from None
    width = float(doc.width) if doc.width else None
    height = float(doc.height) if doc.height else None
    vb = doc.viewbox
    if vb is not None and vb.width and vb.height and width and height and _physical_size(data):
        # a print size (mm, cm, in, pt): the mesh is in user units (ours: image pixels), not in 96-dpi px;
        # a px or unitless size is the canvas size in pixels, as other tools' results mean it
        sx, sy = width / vb.width, height / vb.height
        origin, width, height = np.array([vb.x, vb.y], float), float(vb.width), float(vb.height)
    else:
        sx = sy = 1.0
        origin = np.zeros(2)
    tris, fills, values = [], [], []
    for el in doc.elements():
        if not isinstance(el, se.Shape) or isinstance(el, (se.Group, se.SVG)):
            continue
        path_el = el if isinstance(el, se.Path) else se.Path(el)
        if el.fill is None or el.fill.value is None or el.values.get(_ROLE) == "region":
            continue
        rgb = np.array([el.fill.red, el.fill.green, el.fill.blue], float) / 255.0
        for sub in path_el.as_subpaths():
            pts = []
            for seg in se.Path(sub):
                if isinstance(seg, (se.Move, se.Line)):
                    pts.append((seg.end.x, seg.end.y))
                elif isinstance(seg, se.Close):
                    continue
                else:
                    raise InputError(f"{name} has curved path segments: not a triangle mesh")
            if len(pts) > 3 and np.allclose(pts[0], pts[-1]):
                pts = pts[:-1]
            if len(pts) < 3:
                continue
            if len(pts) != 3:
                raise InputError(f"{name} has a {len(pts)}-sided polygon: not a triangle mesh")
            tris.append(pts)
            fills.append(rgb)
            values.append(el.values)
    if not tris:
        raise InputError(f"{name} holds no filled triangles")
    tris = np.array(tris, dtype=np.float64) / [sx, sy] + origin
    if width is None or height is None:
        lo, hi = tris.reshape(-1, 2).min(axis=0), tris.reshape(-1, 2).max(axis=0)
        width, height = float(hi[0] - min(lo[0], 0)), float(hi[1] - min(lo[1], 0))
    return tris, np.array(fills), width, height, values


def load(path, weld_tol: float = 5e-3, snap: float = 0.25) -> Mesh:
    """Parse an SVG of triangles back into a Mesh.

    SVG writers round coordinates, so corners of neighbouring triangles that are closer than `weld_tol` px
    become one vertex, and vertices on the mesh boundary within `snap` px of the canvas border are put
    exactly on it (interior vertices are never moved). Nothing
    else is repaired: a file with holes, folds or slivers loads as a mesh that fails `validate()`, which is
    how other tools' output is measured. A palette written by `save` (in the metadata and layer
    attributes) is restored with the indices."""
    data, name = _source_bytes(path)
    tris, fills, width, height, values = _read_triangles(data, name)
    verts, label = _weld(tris.reshape(-1, 2), weld_tol)
    faces = orient(verts, label.reshape(-1, 3))
    on_boundary = np.zeros(len(verts), bool)
    on_boundary[boundary_edges(faces).ravel()] = True
    for k, side in ((0, width), (1, height)):
        x = verts[:, k]
        x[on_boundary & (np.abs(x) < snap)] = 0.0
        x[on_boundary & (np.abs(x - side) < snap)] = side
    palette, index = read_palette(data), None
    if palette is not None:
        ks = [v.get(f"{{{LOWPOLY_NS}}}palette-index") for v in values]
        if all(k is not None for k in ks):
            index = np.array([int(k) for k in ks], np.int64)
    return Mesh(
        verts,
        faces,
        width,
        height,
        colors=fills,
        palette=palette if index is not None else None,
        palette_index=index,
    )
