"""SVG export (one path per triangle, one Inkscape layer per palette color) and SVG import (any SVG whose
paths are triangles: ours, or other tools' such as ALPS' published results).

Neighbouring triangles drawn edge to edge show faint hairline seams in most viewers (each edge is
anti-aliased against the background). By default every path is also stroked in its own fill color with a
0.5 px round-joined stroke, which closes the seams on screen; ``seams=False`` writes the exact geometry only,
for cutting machines.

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
from xml.sax.saxutils import quoteattr

import numpy as np

from ..color.palette import Palette, parse_hex, to_hex
from ..errors import InputError
from ..geometry import boundary_edges
from ..mesh import Mesh
from ..triangulate.delaunay import orient

_LOWPOLY_NS = "https://lowpoly.invalid/ns"
_NS = (
    'xmlns="http://www.w3.org/2000/svg" '
    'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
    f'xmlns:lowpoly="{_LOWPOLY_NS}"'
)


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


def to_svg(mesh: Mesh, seams: bool = True, stroke_width: float = 0.5) -> str:
    """The SVG document as text (pixel units; width/height = the mesh domain)."""
    v = mesh.vertices
    w, h = _num(mesh.width), _num(mesh.height)
    head = [f'<svg {_NS} width="{w}" height="{h}" viewBox="0 0 {w} {h}">']
    if mesh.palette is not None:
        head.append(
            f"<metadata><lowpoly:palette name={quoteattr(mesh.palette.name)} "
            f'colors="{",".join(mesh.palette.hex)}"/></metadata>'
        )
    body = []
    for label, k, idx in _layers(mesh):
        attrs = f'inkscape:groupmode="layer" inkscape:label={quoteattr(label)}'
        if k is not None:
            attrs += f' lowpoly:palette-index="{k}"'
        if seams:
            attrs += f' stroke-width="{_num(stroke_width)}" stroke-linejoin="round"'
        body.append(f"<g {attrs}>")
        for f in idx:
            a, b, c = v[mesh.faces[f]]
            col = to_hex(mesh.colors[f])
            stroke = f' stroke="{col}"' if seams else ""
            body.append(
                f'<path fill="{col}"{stroke} d="M{_num(a[0])},{_num(a[1])}L{_num(b[0])},{_num(b[1])}'
                f'L{_num(c[0])},{_num(c[1])}Z"/>'
            )
        body.append("</g>")
    return "\n".join(head + body + ["</svg>\n"])


def save(mesh: Mesh, path, seams: bool = True, **_) -> None:
    Path(path).write_text(to_svg(mesh, seams=seams))


# -- import ------------------------------------------------------------------------------------------------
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
    """Triangles (T×3×2, px), their fill colors (T×3), the canvas size and each triangle's element values."""
    import svgelements as se

    try:
        doc = se.SVG.parse(str(path), reify=True)
    except Exception as e:  # svgelements raises many kinds on malformed files
        raise InputError(f"cannot parse SVG {str(path)!r}: {e}") from None
    width = float(doc.width) if doc.width else None
    height = float(doc.height) if doc.height else None
    tris, fills, values = [], [], []
    for el in doc.elements():
        if not isinstance(el, se.Shape) or isinstance(el, (se.Group, se.SVG)):
            continue
        path_el = el if isinstance(el, se.Path) else se.Path(el)
        if el.fill is None or el.fill.value is None:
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
                    raise InputError(f"{str(path)!r} has curved path segments: not a triangle mesh")
            if len(pts) > 3 and np.allclose(pts[0], pts[-1]):
                pts = pts[:-1]
            if len(pts) < 3:
                continue
            if len(pts) != 3:
                raise InputError(f"{str(path)!r} has a {len(pts)}-sided polygon: not a triangle mesh")
            tris.append(pts)
            fills.append(rgb)
            values.append(el.values)
    if not tris:
        raise InputError(f"{str(path)!r} holds no filled triangles")
    tris = np.array(tris, dtype=np.float64)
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
    tris, fills, width, height, values = read_triangles(path)
    verts, label = _weld(tris.reshape(-1, 2), weld_tol)
    faces = orient(verts, label.reshape(-1, 3))
    on_boundary = np.zeros(len(verts), bool)
    on_boundary[boundary_edges(faces).ravel()] = True
    for k, side in ((0, width), (1, height)):
        x = verts[:, k]
        x[on_boundary & (np.abs(x) < snap)] = 0.0
        x[on_boundary & (np.abs(x - side) < snap)] = side
    text = Path(path).read_text(errors="replace")
    palette, index = None, None
    marker = "lowpoly:palette name="
    if marker in text:
        import re

        m = re.search(r'<lowpoly:palette name=("[^"]*"|\'[^\']*\') colors="([^"]*)"', text)
        if m:
            palette = Palette([parse_hex(h) for h in m.group(2).split(",")], m.group(1)[1:-1])
            ks = [v.get(f"{{{_LOWPOLY_NS}}}palette-index") for v in values]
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
