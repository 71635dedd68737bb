"""Machine embroidery: fill stitches per face, faces ordered along a path cover of the dual graph, outlines
as Eulerian trails; machine files via pyembroidery and an SVG ready for Ink/Stitch (ALPS, Sec. 5
"Embroidery", Figs. 11 and 12).

Stitch plan
-----------
- One thread per color, colors in palette order.
- Within a color, faces are ordered by a vertex-disjoint path cover of the dual graph restricted to that
  color (consecutive faces share an edge), found greedily with Warnsdorff's rule (always step to the
  neighbour with the fewest unvisited neighbours, then grow the path's other end). A minimum path cover is
  NP-hard (it contains the Hamiltonian path problem); the greedy cover stays close to the number of pieces.
  Paths are chained nearest end first. Only moving to a new path needs a jump.
- Each face is filled with parallel rows (tatami, boustrophedon) running parallel to the edge it shares with
  the next face, swept from the opposite corner towards that edge, so the needle ends beside the next face's
  start corner and walks on without a jump. Rows are `row_spacing_mm` apart and split into stitches of at
  most `stitch_mm`, staggered row to row.
- Outlines (edges between different colors, and the border) are stitched last in `outline_color` (default:
  the darkest color) as running stitch or satin (zigzag). The outline graph is split into the fewest trails
  (Euler): each connected part with 2k odd-degree vertices needs max(1, k) trails; odd vertices are paired
  nearest first, the circuit of the augmented graph found with Hierholzer's algorithm and cut at the added
  edges. A part with no odd vertex (an Eulerian graph, e.g. the paper's grid mode) is one trail.

Files: ``embroidery.dst``, ``.pes``, ``.jef``, ``.exp`` (pyembroidery; 0.1 mm units), ``embroidery.svg``
(Ink/Stitch: faces as fill paths with ``inkstitch:angle`` etc. in stitch order, outlines as stroke paths
with ``inkstitch:stroke_method``), and ``embroidery-preview.png``.

Examples
--------
>>> import lowpoly
>>> mesh = lowpoly.stylize("example:astronaut", method="delaunay", faces=64, palette="slowly", size=64)
>>> p = plan(mesh, width_mm=90)
>>> p.color_changes == len(p.colors) - 1, p.threads[-1] == p.outline_color
(True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..color.palette import hex_bytes
from ..errors import InputError
from ..mesh import Mesh
from ..options import Option
from . import common as C
from .registry import register

HOOPS = {  # inner sewing field in mm (common machine hoops)
    "4x4": (100.0, 100.0),
    "5x7": (130.0, 180.0),
    "6x10": (160.0, 260.0),
    "8x8": (200.0, 200.0),
    "8x12": (200.0, 300.0),
    "9.5x14": (240.0, 360.0),
}
FORMATS = ("dst", "pes", "jef", "exp")
HARD_LIMIT_MM = 12.1  # the longest stitch DST can encode (121 units of 0.1 mm); no machine sews longer
MAX_STITCH_MM = 7.0  # default longest stitch anywhere (running, satin, travel): longer ones snag
LOCK_MM = 0.7  # length of each tie-in / tie-off stitch
FILE_SLACK_MM = 0.15  # machine files round every needle point to 0.1 mm: a stitch may grow by up to √2·0.1
UNDERLAY_MM = 2.0  # row spacing of the fill underlay
RUNNING_MM = 2.5  # running-stitch outline length (or the asked stitch length when shorter)


# -- ordering ----------------------------------------------------------------------------------------------
def _greedy_cover(comp: list[int], nbr: dict[int, list[int]], key: dict, first: int) -> list[list[int]]:
    """Warnsdorff path cover of one connected part, its first path started at `first`."""
    left = set(comp)
    free = {n: sum(m in left for m in nbr[n]) for n in comp}  # unvisited neighbours

    def take(n):
        left.discard(n)
        for m in nbr[n]:
            free[m] -= 1

    paths = []
    start = first
    while left:
        take(start)
        path = [start]
        for grow_front in (False, True):
            while True:
                cand = [m for m in nbr[path[0] if grow_front else path[-1]] if m in left]
                if not cand:
                    break
                nxt = min(cand, key=lambda m: (free[m], key[m]))
                take(nxt)
                if grow_front:
                    path.insert(0, nxt)
                else:
                    path.append(nxt)
        paths.append(path)
        if left:
            start = min(left, key=lambda n: (free[n], key[n]))
    return paths


def path_cover(
    nodes: np.ndarray, pairs: np.ndarray, pos: np.ndarray | None = None, tries: int = 8
) -> list[list[int]]:
    """A vertex-disjoint path cover of the graph (`nodes`, edges `pairs`), greedy (Warnsdorff's rule).

    Every node is in exactly one path and consecutive nodes of a path are joined by an edge. In each
    connected part, a path starts at a node with the fewest unvisited neighbours (ties: smallest y then x of
    `pos`) and grows at both ends towards the neighbour with the fewest unvisited neighbours. The first
    start is tried at up to `tries` such nodes per part and the cover with the fewest paths is kept."""
    nodes = [int(n) for n in nodes]
    nbr: dict[int, list[int]] = {n: [] for n in nodes}
    for a, b in np.asarray(pairs, np.int64).reshape(-1, 2).tolist():
        if a in nbr and b in nbr:
            nbr[a].append(b)
            nbr[b].append(a)
    key = {n: (tuple(pos[n][::-1]) if pos is not None else (0.0, 0.0), n) for n in nodes}
    seen: set[int] = set()
    paths = []
    for n0 in sorted(nodes, key=lambda n: key[n]):
        if n0 in seen:
            continue
        comp, todo = [], [n0]  # the connected part of n0
        seen.add(n0)
        while todo:
            v = todo.pop()
            comp.append(v)
            for w in nbr[v]:
                if w not in seen:
                    seen.add(w)
                    todo.append(w)
        starts = sorted(comp, key=lambda n: (len(nbr[n]), key[n]))[: max(1, tries)]
        paths += min((_greedy_cover(comp, nbr, key, s0) for s0 in starts), key=len)
    return paths


def path_cover_lower_bound(mesh: Mesh, label: np.ndarray) -> int:
    """No path cover of the same-color dual graph has fewer paths than this: per piece, max(1, ⌈leaves/2⌉)
    (a face with one same-color neighbour must end a path, and a path has two ends)."""
    adj = mesh.face_adjacency
    same = adj[label[adj[:, 0]] == label[adj[:, 1]]]
    comp = C.same_group_components(mesh, label)
    deg = np.bincount(same.ravel(), minlength=mesh.n_faces)
    leaves = np.bincount(comp, weights=(deg == 1).astype(float), minlength=comp.max() + 1)
    return int(np.maximum(1, np.ceil(leaves / 2)).sum())


def chain_nearest(seqs: list[np.ndarray], start: np.ndarray) -> list[tuple[int, bool]]:
    """Order point sequences nearest end first from `start`: (index, reversed) pairs."""
    left = list(range(len(seqs)))
    out, cur = [], np.asarray(start, float)
    while left:
        d = [(min(np.linalg.norm(seqs[i][0] - cur), np.linalg.norm(seqs[i][-1] - cur)), i) for i in left]
        i = min(d)[1]
        rev = bool(np.linalg.norm(seqs[i][-1] - cur) < np.linalg.norm(seqs[i][0] - cur))
        out.append((i, rev))
        cur = seqs[i][0] if rev else seqs[i][-1]
        left.remove(i)
    return out


def euler_trails(edges: np.ndarray, coords: np.ndarray) -> tuple[list[list[int]], int]:
    """Split an undirected edge set into the fewest trails (each edge once); also the odd-vertex count.

    Odd vertices of each connected part are paired nearest first and joined by virtual edges; Hierholzer's
    algorithm then gives one circuit per part, which is cut at the virtual edges."""
    edges = np.asarray(edges, np.int64).reshape(-1, 2)
    if len(edges) == 0:
        return [], 0
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    verts = np.unique(edges)
    idx = {int(v): k for k, v in enumerate(verts)}
    e = np.vectorize(idx.get)(edges)
    n = len(verts)
    _, comp = connected_components(
        coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)), directed=False
    )
    deg = np.bincount(e.ravel(), minlength=n)
    odd = np.flatnonzero(deg % 2)
    all_edges = [tuple(x) for x in e.tolist()]
    virtual = []
    for c in np.unique(comp[odd]):
        pts = list(odd[comp[odd] == c])
        while pts:  # greedy nearest pairing
            a = pts.pop(0)
            d = [np.linalg.norm(coords[verts[a]] - coords[verts[b]]) for b in pts]
            b = pts.pop(int(np.argmin(d)))
            virtual.append(len(all_edges))
            all_edges.append((a, b))
    is_virtual = np.zeros(len(all_edges), bool)
    is_virtual[virtual] = True
    adj: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for k, (a, b) in enumerate(all_edges):
        adj[a].append((b, k))
        adj[b].append((a, k))
    used = np.zeros(len(all_edges), bool)
    ptr = [0] * n
    trails = []
    for c in range(comp.max() + 1):
        members = np.flatnonzero(comp == c)
        start = int(members[0])
        # Hierholzer, iterative; circuit as a list of (vertex, edge used to reach it)
        stack, circuit = [(start, -1)], []
        while stack:
            v = stack[-1][0]
            while ptr[v] < len(adj[v]) and used[adj[v][ptr[v]][1]]:
                ptr[v] += 1
            if ptr[v] == len(adj[v]):
                circuit.append(stack.pop())
            else:
                w, k = adj[v][ptr[v]]
                used[k] = True
                stack.append((w, k))
        circuit.reverse()
        vs = [v for v, _ in circuit]
        ks = [k for _, k in circuit[1:]]  # ks[i] joins vs[i] and vs[i + 1]
        cuts = [i for i, k in enumerate(ks) if is_virtual[k]]
        if not cuts:
            trails.append([int(verts[v]) for v in vs])
            continue
        # rotate the closed circuit to start right after a virtual edge, then cut at every virtual edge
        r = cuts[0] + 1
        vs = vs[r:-1] + vs[: r + 1]
        ks = ks[r:] + ks[:r]
        cur, local = [vs[0]], []
        for i, k in enumerate(ks):
            if is_virtual[k]:
                local.append(cur)
                cur = [vs[i + 1]]
            else:
                cur.append(vs[i + 1])
        if len(cur) > 1:
            local.append(cur)
        trails += [[int(verts[v]) for v in t] for t in local]
    return trails, len(odd)


# -- stitches ----------------------------------------------------------------------------------------------
def _split(a: np.ndarray, b: np.ndarray, max_len: float, phase: float) -> np.ndarray:
    """Points from a to b (a excluded, b included), steps ≤ max_len, the first step shortened by `phase`
    (staggering); a tiny last step is avoided by halving the last two."""
    L = float(np.linalg.norm(b - a))
    if L <= max_len:
        return b[None]
    first = max_len * (1 - phase) if phase > 0 else max_len
    ts = np.arange(first, L, max_len)
    if L - ts[-1] < 0.2 * max_len:
        ts[-1] = ((ts[-2] if len(ts) > 1 else 0.0) + L) / 2
    return np.vstack([a + np.outer(ts / L, b - a), b[None]])


def fill_triangle(
    apex, b, c, spacing: float, max_len: float, end_at_c: bool, staggers: int = 4
) -> np.ndarray:
    """Tatami rows parallel to edge b–c, swept from `apex` towards it, ending beside c (or b)."""
    apex, b, c = (np.asarray(p, float) for p in (apex, b, c))
    bc = c - b
    h = abs(bc[0] * (apex - b)[1] - bc[1] * (apex - b)[0]) / max(np.linalg.norm(bc), 1e-12)
    n = max(1, int(round(h / spacing)))
    pts = []
    for i in range(n):
        t = (i + 0.5) / n
        left, right = apex + t * (b - apex), apex + t * (c - apex)
        forward = (n - 1 - i) % 2 == 0  # the last row runs towards c when end_at_c
        if not end_at_c:
            forward = not forward
        s, e = (left, right) if forward else (right, left)
        pts.append(s[None])  # after the first row: a short step along the side to this row's start
        pts.append(_split(s, e, max_len, (i % staggers) / staggers))
    return np.vstack(pts)


def dedupe(pts: np.ndarray, min_len: float) -> np.ndarray:
    """Drop stitches shorter than `min_len` (they break thread); keeps the first and the last point."""
    if len(pts) < 3:
        return pts
    keep = [0]
    for i in range(1, len(pts) - 1):
        if np.linalg.norm(pts[i] - pts[keep[-1]]) >= min_len:
            keep.append(i)
    if np.linalg.norm(pts[-1] - pts[keep[-1]]) < min_len and len(keep) > 1:
        keep.pop()
    keep.append(len(pts) - 1)
    return pts[keep]


def running(line: np.ndarray, length: float) -> np.ndarray:
    out = [line[:1]]
    for a, b in zip(line[:-1], line[1:], strict=False):
        out.append(_split(a, b, length, 0.0))
    return np.vstack(out)


def cap(pts: np.ndarray, max_len: float) -> np.ndarray:
    """Split every step longer than `max_len` into equal steps (so none is longer)."""
    if len(pts) < 2:
        return pts
    d = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    n = np.maximum(1, np.ceil(d / max_len - 1e-9)).astype(int)
    if (n == 1).all():
        return pts
    out = [pts[:1]]
    for a, b, k in zip(pts[:-1], pts[1:], n, strict=True):
        out.append(a + np.outer(np.arange(1, k + 1) / k, b - a))
    return np.vstack(out)


def locked(pts: np.ndarray, length: float = LOCK_MM) -> np.ndarray:
    """`pts` with a tie-in and a tie-off: at each end two stitches out along the first (last) stitch and
    two back, so the thread is knotted into itself before and after a trim."""
    if len(pts) < 2:
        return pts

    def knot(p, q):  # p, towards q and back, twice
        d = q - p
        u = p + d * min(1.0, length / max(float(np.linalg.norm(d)), 1e-12))
        return np.array([u, p, u, p])

    return np.vstack([pts[:1], knot(pts[0], pts[1]), pts[1:], knot(pts[-1], pts[-2])])


def underlay(tri: np.ndarray, k: int, entry: np.ndarray, max_len: float, spacing: float = UNDERLAY_MM):
    """Underlay of face corners `tri` whose top fill starts at corner k: sparse rows across the top rows'
    direction, inset from the edges, from the corner nearest `entry` to beside corner k; None when the face
    is too small to need one (inradius under 1 mm)."""
    a, b, c = (np.linalg.norm(tri[(i + 2) % 3] - tri[(i + 1) % 3]) for i in range(3))
    s = a + b + c
    e1, e2 = tri[1] - tri[0], tri[2] - tri[0]
    r = abs(e1[0] * e2[1] - e1[1] * e2[0]) / s  # inradius = 2·area / perimeter
    if r < 1.0:
        return None
    inc = (a * tri[0] + b * tri[1] + c * tri[2]) / s
    small = inc + (tri - inc) * (1 - min(0.5, 0.4 * r) / r)  # every edge moved inwards
    o1, o2 = (k + 1) % 3, (k + 2) % 3
    start, other = (
        (o1, o2) if np.linalg.norm(small[o1] - entry) <= np.linalg.norm(small[o2] - entry) else (o2, o1)
    )
    return fill_triangle(small[start], small[other], small[k], spacing, max_len, True)


def satin(line: np.ndarray, width: float, spacing: float) -> np.ndarray:
    """Zigzag of `width` along a polyline, one peak every `spacing` mm (alternating sides)."""
    seg = np.diff(line, axis=0)
    L = np.linalg.norm(seg, axis=1)
    keep = L > 1e-9
    line, seg, L = np.vstack([line[:1], line[1:][keep]]), seg[keep], L[keep]
    if len(L) == 0:
        return line[:1]
    s = np.concatenate([[0.0], np.cumsum(L)])
    ts = np.linspace(0, s[-1], max(2, int(math.ceil(s[-1] / spacing)) + 1))
    k = np.clip(np.searchsorted(s, ts, side="right") - 1, 0, len(L) - 1)
    u = (ts - s[k]) / L[k]
    p = line[k] + seg[k] * u[:, None]
    nrm = np.stack([-seg[k, 1], seg[k, 0]], axis=1) / L[k][:, None]
    side = np.where(np.arange(len(ts)) % 2 == 0, 1.0, -1.0)
    return p + nrm * (side * width / 2)[:, None]


@dataclass
class Block:
    """One thread: its color and its stitch sequences (each sewn without a jump inside)."""

    color: str
    kind: str  # 'fill' or 'outline'
    seqs: list[np.ndarray] = field(default_factory=list)
    faces: list[list[int]] = field(default_factory=list)  # fill: face order per sequence
    trails: list[np.ndarray] = field(default_factory=list)  # outline: the trail polylines (mm)


@dataclass
class EmbroideryPlan:
    width_mm: float
    height_mm: float
    colors: list[str]
    blocks: list[Block]
    outline_color: str | None
    odd_vertices: int
    angles: np.ndarray  # fill angle per face, degrees counterclockwise from +x on screen
    hoop: str | None
    options: dict

    @property
    def stitches(self) -> int:
        return int(sum(len(s) for b in self.blocks for s in b.seqs))

    @property
    def threads(self) -> list[str]:
        """Thread colors in sewing order (consecutive blocks of one color share a thread)."""
        out = []
        for b in self.blocks:
            if not out or out[-1] != b.color:
                out.append(b.color)
        return out

    @property
    def color_changes(self) -> int:
        return len(self.threads) - 1

    @property
    def jumps(self) -> int:
        """Moves between stitch sequences (within a block and from block to block)."""
        return int(sum(len(b.seqs) for b in self.blocks) - 1)


def _exit_geometry(tri: np.ndarray, f: int, g: int | None, faces: np.ndarray):
    """Corner indices (apex, b, c) of face f so that b–c is the edge shared with g (else its longest edge)."""
    fv = faces[f]
    if g is not None:
        shared = set(fv.tolist()) & set(faces[g].tolist())
        k = next(i for i in range(3) if fv[i] not in shared)  # the apex is the corner off the shared edge
    else:
        lens = [np.linalg.norm(tri[f][(i + 1) % 3] - tri[f][(i + 2) % 3]) for i in range(3)]
        k = int(np.argmax(lens))
    return k, (k + 1) % 3, (k + 2) % 3


def _check_stitches(outline, row_spacing_mm, stitch_mm, satin_mm, min_stitch_mm, max_stitch_mm) -> None:
    """InputError unless the outline kind and the stitch sizes make a machine-safe plan."""
    if outline not in ("none", "running", "satin"):
        raise InputError(f"unknown outline {outline!r}: use none, running or satin")
    for name, v in (
        ("row spacing", row_spacing_mm),
        ("stitch length", stitch_mm),
        ("satin width", satin_mm),
        ("longest stitch", max_stitch_mm),
    ):
        if not np.isfinite(v) or v <= 0:
            raise InputError(f"the {name} must be a positive number of mm, got {v!r}")
    if max_stitch_mm > HARD_LIMIT_MM:
        raise InputError(
            f"`max_stitch_mm` {max_stitch_mm:g} is over {HARD_LIMIT_MM} mm, the longest stitch DST can hold"
        )
    if stitch_mm > max_stitch_mm:
        raise InputError(
            f"`stitch_mm` {stitch_mm:g} is longer than the longest stitch allowed ({max_stitch_mm:g} mm, "
            "`max_stitch_mm`); give a shorter stitch or raise the limit"
        )
    if math.hypot(satin_mm, row_spacing_mm) > max_stitch_mm - FILE_SLACK_MM:
        raise InputError(
            f"a {satin_mm:g} mm satin has stitches over {max_stitch_mm:g} mm; give a narrower one"
        )
    if min_stitch_mm * 2 > stitch_mm:
        raise InputError(f"`stitch_mm` must be at least {2 * min_stitch_mm:g} mm, got {stitch_mm:g}")


def plan(
    mesh: Mesh,
    width_mm: float,
    row_spacing_mm: float = 0.4,
    stitch_mm: float = 3.0,
    outline: str = "running",
    outline_color: str | None = None,
    satin_mm: float = 1.2,
    hoop: str | None = None,
    min_stitch_mm: float = 0.3,
    max_stitch_mm: float = MAX_STITCH_MM,
    underlay_fill: bool = True,
) -> EmbroideryPlan:
    """The stitch plan of `mesh` at `width_mm` wide (mm coordinates, y down).

    Machine-safe: every fill stitch is at most `stitch_mm` and every stitch of any kind (outline, satin,
    the travel from face to face) at most `max_stitch_mm` (≤ 12.1 mm, DST's limit); each stitch sequence
    opens with a tie-in and closes with a tie-off (`locked`); faces with room get an underlay."""
    _check_stitches(outline, row_spacing_mm, stitch_mm, satin_mm, min_stitch_mm, max_stitch_mm)
    scale = width_mm / mesh.width
    H = mesh.height * scale
    fits = hoop_check(width_mm, H, hoop)
    fill_len = stitch_mm - FILE_SLACK_MM
    n_under = 0
    label, colors = C.groups(mesh)
    V = C.mm_vertices(mesh, scale)
    tri = V[mesh.faces]
    cent = tri.mean(axis=1)
    adj = mesh.face_adjacency
    same = adj[label[adj[:, 0]] == label[adj[:, 1]]]
    angles = np.zeros(mesh.n_faces)
    blocks = []
    cur = np.zeros(2)
    oc = None
    if outline != "none":
        oc = outline_color or colors[int(np.argmin([_luma(h) for h in colors]))]
    # the outline's own color is filled last, so the outline follows without a thread change
    order_g = sorted(range(len(colors)), key=lambda g: colors[g] == oc)
    for g in order_g:
        hx = colors[g]
        faces_g = np.flatnonzero(label == g)
        paths = path_cover(faces_g, same, cent)
        seqs = []
        for path in paths:
            pts = []
            for i, f in enumerate(path):
                nxt = path[i + 1] if i + 1 < len(path) else None
                k, kb, kc = _exit_geometry(tri, f, nxt, mesh.faces)
                apex, b, c = tri[f][k], tri[f][kb], tri[f][kc]
                end_at_c = True
                if nxt is not None:  # end beside the corner where the next face's rows begin
                    nk, _, _ = _exit_geometry(
                        tri, nxt, path[i + 2] if i + 2 < len(path) else None, mesh.faces
                    )
                    end_at_c = not np.array_equal(tri[nxt][nk], b)
                d = c - b
                angles[f] = math.degrees(math.atan2(-d[1], d[0])) % 180.0
                under = underlay(tri[f], k, pts[-1][-1] if pts else b, fill_len) if underlay_fill else None
                if under is not None:
                    pts.append(under)
                    n_under += len(under)
                pts.append(fill_triangle(apex, b, c, row_spacing_mm, fill_len, end_at_c))
            seqs.append(locked(cap(dedupe(np.vstack(pts), min_stitch_mm), fill_len)))
        block = Block(hx, "fill")
        for i, rev in chain_nearest(seqs, cur):
            block.seqs.append(seqs[i][::-1] if rev else seqs[i])
            block.faces.append(paths[i][::-1] if rev else paths[i])
        cur = block.seqs[-1][-1]
        blocks.append(block)
    odd = 0
    if outline != "none":
        cut = mesh.edges[C.boundary_edge_mask(mesh, label)]
        trails, odd = euler_trails(cut, V)
        lines = [V[t] for t in trails]
        seqs = [
            running(ln, min(RUNNING_MM, stitch_mm - FILE_SLACK_MM))
            if outline == "running"
            else satin(ln, satin_mm, row_spacing_mm)
            for ln in lines
        ]
        seqs = [locked(cap(np.clip(s, [0, 0], [width_mm, H]), max_stitch_mm - FILE_SLACK_MM)) for s in seqs]
        order = chain_nearest(seqs, cur)
        block = Block(
            oc,
            "outline",
            [seqs[i][::-1] if rev else seqs[i] for i, rev in order],
            trails=[lines[i][::-1] if rev else lines[i] for i, rev in order],
        )
        blocks.append(block)
    opts = dict(
        row_spacing_mm=row_spacing_mm,
        stitch_mm=stitch_mm,
        outline=outline,
        satin_mm=satin_mm,
        max_stitch_mm=max_stitch_mm,
        underlay=underlay_fill,
        underlay_stitches=n_under,
    )
    return EmbroideryPlan(width_mm, H, colors, blocks, oc, odd, angles, fits, opts)


def _luma(hx: str) -> float:
    r, g, b = hex_bytes(hx).tolist()
    return 0.299 * r + 0.587 * g + 0.114 * b


def hoop_check(width_mm: float, height_mm: float, hoop: str | None) -> str | None:
    """The hoop that holds the design: the one asked for (InputError when too small) or the smallest."""

    def fits(name):
        w, h = HOOPS[name]
        return (width_mm <= w and height_mm <= h) or (width_mm <= h and height_mm <= w)

    if hoop is not None:
        if hoop not in HOOPS:
            raise InputError(f"unknown hoop {hoop!r}: use one of {', '.join(HOOPS)}")
        if not fits(hoop):
            w, h = HOOPS[hoop]
            raise InputError(
                f"the {width_mm:.0f} x {height_mm:.0f} mm design does not fit the {hoop} hoop "
                f"({w:.0f} x {h:.0f} mm); give a smaller `width_mm` or a larger `hoop`"
            )
        return hoop
    ok = [n for n in sorted(HOOPS, key=lambda n: HOOPS[n][0] * HOOPS[n][1]) if fits(n)]
    return ok[0] if ok else None


# -- writing -----------------------------------------------------------------------------------------------
def pattern(p: EmbroideryPlan, trim_mm: float = 3.0):
    """The pyembroidery EmbPattern of the plan (units of 0.1 mm)."""
    import pyembroidery as pe

    pat = pe.EmbPattern()
    last = None
    for bi, b in enumerate(p.blocks):
        if bi == 0 or b.color != p.blocks[bi - 1].color:
            pat.add_thread(_thread(b.color, b.kind))
            if bi > 0:
                pat.add_command(pe.COLOR_CHANGE)
        for s in b.seqs:
            x0, y0 = s[0] * 10
            if last is not None:
                if np.linalg.norm(s[0] - last) > trim_mm:
                    pat.add_command(pe.TRIM)
                pat.add_stitch_absolute(pe.JUMP, x0, y0)
            for x, y in s * 10:
                pat.add_stitch_absolute(pe.STITCH, x, y)
            last = s[-1]
    pat.add_command(pe.END)
    return pat


def _thread(hx: str, kind: str):
    import pyembroidery as pe

    t = pe.EmbThread()
    t.set_hex_color(hx)
    t.description = f"lowpoly {kind} {hx}"
    return t


def inkstitch_svg(p: EmbroideryPlan, mesh: Mesh) -> str:
    scale = p.width_mm / mesh.width
    V = C.mm_vertices(mesh, scale)
    o = p.options
    body = []
    for bi, b in enumerate(p.blocks):
        items = []
        if b.kind == "fill":
            for path in b.faces:
                for f in path:
                    items.append(
                        f'<path fill="{b.color}" stroke="none" d="{C.path_d(V[mesh.faces[f]])}" '
                        f'inkstitch:fill_method="auto_fill" inkstitch:angle="{p.angles[f]:.1f}" '
                        f'inkstitch:row_spacing_mm="{o["row_spacing_mm"]:g}" '
                        f'inkstitch:max_stitch_length_mm="{o["stitch_mm"]:g}" inkstitch:fill_underlay="{str(o["underlay"]).lower()}" '
                        f'inkstitch:staggers="4"/>'
                    )
        else:
            sat = o["outline"] == "satin"
            width = o["satin_mm"] if sat else 0.3
            method = (
                (
                    'inkstitch:stroke_method="zigzag_stitch" '
                    f'inkstitch:zigzag_spacing_mm="{o["row_spacing_mm"]:g}"'
                )
                if sat
                else (
                    'inkstitch:stroke_method="running_stitch" '
                    f'inkstitch:running_stitch_length_mm="{min(RUNNING_MM, o["stitch_mm"]):g}"'
                )
            )
            for line in b.trails:  # the trail itself; Ink/Stitch makes the stitches
                items.append(
                    f'<path fill="none" stroke="{b.color}" stroke-width="{width:g}" stroke-linejoin="round" '
                    f'd="{C.path_d(line, closed=False)}" {method}/>'
                )
        body += C.layer(f"{bi + 1:02d} {b.kind} {b.color}", items)
    return C.svg_document(
        p.width_mm,
        p.height_mm,
        body,
        ns='xmlns:inkstitch="http://inkstitch.org/namespace"',
        title="lowpoly embroidery for Ink/Stitch",
    )


def write(p: EmbroideryPlan, mesh: Mesh, folder: Path, formats=FORMATS) -> None:
    import pyembroidery as pe

    pat = pattern(p)
    for ext in formats:
        # PES version 6 stores the thread colors exactly (version 1 only nearest Brother threads)
        pe.write(pat, str(folder / f"embroidery.{ext}"), {"version": 6} if ext == "pes" else {})
    preview(p).save(folder / "embroidery-preview.png", optimize=True)
    (folder / "embroidery.svg").write_text(inkstitch_svg(p, mesh))


def preview(p: EmbroideryPlan, px_per_mm: float = 6.0):
    """A PIL image of the stitches (pyembroidery's own PNG writer is pure Python and ~100× slower)."""
    from PIL import Image, ImageDraw

    px_per_mm = min(px_per_mm, 2000 / max(p.width_mm, p.height_mm))  # a big design: at most 2000 px
    w, h = int(round(p.width_mm * px_per_mm)) + 1, int(round(p.height_mm * px_per_mm)) + 1
    img = Image.new("RGB", (w, h), "white")
    draw = ImageDraw.Draw(img)
    lw = max(1, int(round(0.35 * px_per_mm)))
    for b in p.blocks:
        for s in b.seqs:
            draw.line([tuple(q) for q in (s * px_per_mm).tolist()], fill=b.color, width=lw)
    return img


def naive_jumps(mesh: Mesh) -> int:
    """Jumps when each color's faces are sewn in index order (a jump wherever two in a row share no edge)."""
    label, colors = C.groups(mesh)
    adj = {tuple(sorted(x)) for x in mesh.face_adjacency.tolist()}
    n = 0
    for g in range(len(colors)):
        fs = np.flatnonzero(label == g)
        n += 1 + sum((min(a, b), max(a, b)) not in adj for a, b in zip(fs[:-1], fs[1:], strict=False))
    return n - 1


OPTIONS = (
    Option(
        "--hoop",
        "hoop",
        str,
        help="embroidery: hoop to check against (default: report the smallest that fits)",
        choices=tuple(HOOPS),
    ),
    Option(
        "--outline",
        "outline",
        str,
        help="embroidery: outline stitch",
        choices=("none", "running", "satin"),
    ),
    Option(
        "--outline-color",
        "outline_color",
        str,
        help="embroidery: outline thread (default: darkest color)",
        metavar="HEX",
    ),
    Option(
        "--row-spacing-mm",
        "row_spacing_mm",
        float,
        help="embroidery: distance between fill rows",
        metavar="MM",
    ),
    Option("--stitch-mm", "stitch_mm", float, help="embroidery: longest fill stitch", metavar="MM"),
    Option(
        "--max-stitch-mm",
        "max_stitch_mm",
        float,
        help=f"embroidery: longest stitch of any kind, travel and satin included (at most {HARD_LIMIT_MM})",
        metavar="MM",
    ),
    Option(
        "--no-underlay",
        "no_underlay",
        None,
        help="embroidery: no fill underlay (thin fabric, or a stabiliser that holds it)",
        action="store_true",
    ),
)


@register(
    "embroidery", "machine files (DST, PES, JEF, EXP) and an Ink/Stitch SVG, jump-minimised order", OPTIONS
)
def run(
    mesh: Mesh,
    width_mm: float,
    folder: Path,
    *,
    image=None,
    hoop: str | None = None,
    outline: str = "running",
    outline_color: str | None = None,
    row_spacing_mm: float = 0.4,
    stitch_mm: float = 3.0,
    max_stitch_mm: float = MAX_STITCH_MM,
    no_underlay: bool = False,
) -> dict:
    if outline_color is not None:
        from .mosaic import _color

        outline_color = _color(outline_color)
    p = plan(
        mesh,
        width_mm,
        row_spacing_mm,
        stitch_mm,
        outline,
        outline_color,
        hoop=hoop,
        max_stitch_mm=max_stitch_mm,
        underlay_fill=not no_underlay,
    )
    write(p, mesh, folder)
    warnings = []
    if p.hoop is None:
        big = max(HOOPS.values(), key=lambda wh: wh[0] * wh[1])
        warnings.append(
            f"the {p.width_mm:.0f} x {p.height_mm:.0f} mm design fits no standard hoop (largest "
            f"{big[0]:.0f} x {big[1]:.0f} mm): give a smaller --width-mm, or split it and re-hoop"
        )
    lengths = np.concatenate([np.linalg.norm(np.diff(s, axis=0), axis=1) for b in p.blocks for s in b.seqs])
    fill_paths = {b.color: len(b.seqs) for b in p.blocks if b.kind == "fill"}
    return {
        "width_mm": round(p.width_mm, 3),
        "height_mm": round(p.height_mm, 3),
        "hoop": p.hoop,
        "fits_hoop": p.hoop is not None,
        "stitches": p.stitches,
        "color_changes": p.color_changes,
        "jumps": p.jumps,
        "jumps_if_faces_in_index_order": naive_jumps(mesh)
        + sum(len(b.seqs) for b in p.blocks if b.kind == "outline"),
        "fill_paths_per_color": fill_paths,
        "fill_paths_lower_bound": path_cover_lower_bound(mesh, C.groups(mesh)[0]),
        "outline": outline,
        "outline_trails": sum(len(b.seqs) for b in p.blocks if b.kind == "outline"),
        "outline_odd_vertices": p.odd_vertices,
        "threads": p.threads,
        "longest_stitch_mm": round(float(lengths.max()), 2),
        "underlay": not no_underlay,
        "underlay_stitches": p.options["underlay_stitches"],
        "warnings": warnings,
    }
