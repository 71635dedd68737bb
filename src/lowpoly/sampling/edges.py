"""Constrained feature edges (Gai & Wang 2015, Sec. 4.1): Edge Drawing chains → modified Douglas–Peucker
polylines → a clean planar set of constrained points and segments.

1. `edge_chains`: Edge Drawing (Topal & Akinlar 2012; OpenCV-contrib ``cv2.ximgproc``), parameter-free EDPF
   mode by default, gives one-pixel-wide pixel chains.
2. `simplify_chain`: Douglas–Peucker, then the paper's modification: a segment longer than the sampling
   interval L_i = η(L_w + L_h) is cut into equal pieces no longer than L_i (the paper halves at the midpoint;
   equal pieces give the same bound with more even lengths).
3. `constrained_edges`: the polylines, longest chain first, merged into one planar straight-line graph.
   Vertices within `snap` of a kept point are merged with it, vertices within `snap` of the image border are
   moved onto it (so they count as border points), and a segment that crosses, overlaps, runs within `gap` of,
   or meets at less than `min_angle` another kept segment is dropped (and counted). The result never makes the
   constrained Delaunay step fail or produce slivers. A `budget` bounds how many faces the constrained points
   may use (an interior point costs two faces, a border point one), so an exact face count stays reachable.

The four image corners are always constrained points 0–3.

Examples
--------
>>> import numpy as np
>>> img = np.zeros((64, 64, 3), np.float32); img[16:48, 16:48] = 1.0
>>> c = constrained_edges(simplify_all(edge_chains(img), 6.0, 1.0, 64, 64), 64, 64, snap=1.5, gap=1.5)
>>> c.points.shape[1], len(c.segments) >= 4, c.n_dropped
(2, True, 0)
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numba import njit


def edge_chains(image: np.ndarray, pf_mode: bool = True, min_path: int = 10) -> list[np.ndarray]:
    """Edge Drawing pixel chains of an sRGB float image, each a (k, 2) float array of pixel centres (x, y).

    `pf_mode` selects the parameter-free EDPF variant (edges validated by the Helmholtz principle)."""
    gray = cv2.cvtColor((np.clip(image, 0, 1) * 255).astype(np.uint8), cv2.COLOR_RGB2GRAY)
    ed = cv2.ximgproc.createEdgeDrawing()
    p = cv2.ximgproc.EdgeDrawing.Params()
    p.PFmode = bool(pf_mode)
    p.MinPathLength = int(min_path)
    ed.setParams(p)
    ed.detectEdges(gray)
    return [s.reshape(-1, 2).astype(np.float64) + 0.5 for s in ed.getSegments() if len(s) >= 2]


def simplify_chain(chain: np.ndarray, epsilon: float, max_length: float) -> np.ndarray:
    """Douglas–Peucker with tolerance `epsilon`, every segment longer than `max_length` cut into equal pieces.

    Parameters
    ----------
    chain : (k, 2) array
        Polyline vertices in order.
    epsilon : float
        Douglas–Peucker tolerance in pixels.
    max_length : float
        The paper's L_i: no output segment is longer.

    Returns
    -------
    (m, 2) array of polyline vertices (the chain's end points kept)."""
    chain = np.asarray(chain, dtype=np.float64).reshape(-1, 2)
    if len(chain) < 2:
        return chain.copy()
    gap = np.hypot(*(chain[-1] - chain[0]))
    if gap <= 2 * epsilon and len(chain) > 3:
        # (nearly) closed loop: Douglas–Peucker needs a chord, so split at the point farthest from the start
        far = int(np.argmax(np.hypot(*(chain - chain[0]).T)))
        if 0 < far < len(chain) - 1:
            a = simplify_chain(chain[: far + 1], epsilon, max_length)
            b = simplify_chain(chain[far:], epsilon, max_length)
            return np.concatenate([a, b[1:]])
    c = np.ascontiguousarray(chain, dtype=np.float32).reshape(-1, 1, 2)
    dp = cv2.approxPolyDP(c, float(epsilon), False).reshape(-1, 2).astype(np.float64)
    if len(dp) < 2:
        return chain[[0, -1]]
    dp[0], dp[-1] = chain[0], chain[-1]  # the chain's own end points, in float precision
    seg = np.diff(dp, axis=0)
    pieces = np.maximum(np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / max_length - 1e-9), 1).astype(np.int64)
    if (pieces == 1).all():
        return dp
    # segment k contributes the points dp[k] + (j / n_k) · seg[k], j = 1 … n_k
    k = np.repeat(np.arange(len(seg)), pieces)
    j = np.arange(len(k)) - np.repeat(np.cumsum(pieces) - pieces, pieces) + 1
    t = (j / pieces[k])[:, None]
    out = np.concatenate([dp[:1], dp[k] + t * seg[k]])
    out[np.cumsum(pieces)] = dp[1:]  # the Douglas–Peucker vertices exactly
    return out


def simplify_all(
    chains: list[np.ndarray],
    max_length: float,
    epsilon: float,
    width: float,
    height: float,
    min_length: float = 0.0,
    max_points: int | None = None,
) -> list[np.ndarray]:
    """`simplify_chain` on every chain at least `min_length` long (arc length), longest first.

    With `max_points`, stop once the polylines hold that many vertices (the rest could not fit a budget)."""
    lengths = np.array([np.hypot(*np.diff(c, axis=0).T).sum() for c in chains]) if chains else np.zeros(0)
    order = np.argsort(-lengths, kind="stable")
    out, total = [], 0
    for i in order:
        if lengths[i] < min_length or lengths[i] <= 0:
            break
        s = simplify_chain(chains[i], epsilon, max_length)
        if len(s) >= 2:
            out.append(s)
            total += len(s)
            if max_points is not None and total >= max_points:
                break
    return out


@dataclass
class Constraints:
    """Constrained points (corners first) and segments (index pairs) of a planar straight-line graph."""

    points: np.ndarray  # (P, 2) float
    segments: np.ndarray  # (S, 2) int
    on_border: np.ndarray  # (P,) bool
    n_dropped: int = 0  # segments dropped because they crossed, overlapped or nearly touched others
    n_chains: int = 0  # chains offered
    n_kept_chains: int = 0  # chains with at least one kept segment

    @property
    def cost(self) -> int:
        """Faces the points use: 2 per interior point, 1 per border point (corners included)."""
        return int(2 * (~self.on_border).sum() + self.on_border.sum())


@njit(cache=True)
def _pt_seg(px, py, ax, ay, bx, by):
    dx, dy = bx - ax, by - ay
    ll = dx * dx + dy * dy
    t = 0.0 if ll == 0.0 else ((px - ax) * dx + (py - ay) * dy) / ll
    t = min(max(t, 0.0), 1.0)
    ex, ey = ax + t * dx - px, ay + t * dy - py
    return np.sqrt(ex * ex + ey * ey)


@njit(cache=True)
def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def _seg_seg(ax, ay, bx, by, cx, cy, dx, dy):
    """Distance between segments ab and cd (0 when they intersect)."""
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    if ((o1 > 0 and o2 < 0) or (o1 < 0 and o2 > 0)) and ((o3 > 0 and o4 < 0) or (o3 < 0 and o4 > 0)):
        return 0.0
    return min(
        min(_pt_seg(ax, ay, cx, cy, dx, dy), _pt_seg(bx, by, cx, cy, dx, dy)),
        min(_pt_seg(cx, cy, ax, ay, bx, by), _pt_seg(dx, dy, ax, ay, bx, by)),
    )


@njit(cache=True)
def _cos_at(sx, sy, ux, uy, vx, vy):
    """Cosine of the angle at s between s→u and s→v."""
    ax, ay, bx, by = ux - sx, uy - sy, vx - sx, vy - sy
    na, nb = np.sqrt(ax * ax + ay * ay), np.sqrt(bx * bx + by * by)
    if na == 0.0 or nb == 0.0:
        return 1.0
    return (ax * bx + ay * by) / (na * nb)


@njit(cache=True)
def _border_angle_ok(ax, ay, bx, by, w, h, sin_min):
    """A segment leaving a side must do so at `min_angle` or more (or run along it)."""
    dx, dy = bx - ax, by - ay
    n = np.sqrt(dx * dx + dy * dy)
    if n == 0.0:
        return False
    for px, py in ((ax, ay), (bx, by)):
        if px == 0.0 or px == w:
            if not (ax == bx) and abs(dx) / n < sin_min:
                return False
        if py == 0.0 or py == h:
            if not (ay == by) and abs(dy) / n < sin_min:
                return False
    return True


@njit(cache=True)
def _segment_ok(a, b, pts, segs, n_segs, n_fixed, gap, cos_min, w, h):
    """0: acceptable, 1: conflicts with a kept segment, a corner or a side, 2: duplicates a kept segment."""
    ax, ay, bx, by = pts[a, 0], pts[a, 1], pts[b, 0], pts[b, 1]
    if not _border_angle_ok(ax, ay, bx, by, w, h, np.sqrt(max(1.0 - cos_min * cos_min, 0.0))):
        return 1
    for q in range(n_fixed):  # corners belong to no segment
        if q != a and q != b and _pt_seg(pts[q, 0], pts[q, 1], ax, ay, bx, by) < gap:
            return 1
    lox, hix = min(ax, bx) - gap, max(ax, bx) + gap
    loy, hiy = min(ay, by) - gap, max(ay, by) + gap
    for s in range(n_segs):
        c, d = segs[s, 0], segs[s, 1]
        cx, cy, dx, dy = pts[c, 0], pts[c, 1], pts[d, 0], pts[d, 1]
        if max(cx, dx) < lox or min(cx, dx) > hix or max(cy, dy) < loy or min(cy, dy) > hiy:
            continue  # bounding boxes (grown by the gap) apart: nothing to check
        if (c == a and d == b) or (c == b and d == a):
            return 2
        if c == a or c == b or d == a or d == b:
            # shared end point: reject small angles (near overlap)
            if c == a or d == a:
                sh, o1, o2 = a, b, (d if c == a else c)
            else:
                sh, o1, o2 = b, a, (d if c == b else c)
            if _cos_at(pts[sh, 0], pts[sh, 1], pts[o1, 0], pts[o1, 1], pts[o2, 0], pts[o2, 1]) > cos_min:
                return 1
            # the far ends must not nearly touch the other segment
            if _pt_seg(pts[o2, 0], pts[o2, 1], ax, ay, bx, by) < gap:
                return 1
            if _pt_seg(pts[o1, 0], pts[o1, 1], pts[c, 0], pts[c, 1], pts[d, 0], pts[d, 1]) < gap:
                return 1
            continue
        if _seg_seg(ax, ay, bx, by, pts[c, 0], pts[c, 1], pts[d, 0], pts[d, 1]) < gap:
            return 1
    return 0


@njit(cache=True)
def _build(verts, offsets, n_fixed, cap, snap, gap, cos_min, budget, bord, w, h):
    """Greedy planar graph of the chains in order (see `constrained_edges`); returns arrays and counters."""
    pts = np.empty((cap, 2))
    onb = np.zeros(cap, np.bool_)
    segs = np.empty((cap, 2), np.int64)
    pts[:n_fixed] = verts[:n_fixed]
    onb[:n_fixed] = True
    n_pts, n_segs, cost = n_fixed, 0, n_fixed
    dropped, kept_chains = 0, 0
    used = np.zeros(cap, np.bool_)
    remap = np.empty(cap, np.int64)
    for c in range(len(offsets) - 1):
        p0, s0 = n_pts, n_segs
        prev = -1
        chain_dropped = 0
        for k in range(offsets[c], offsets[c + 1]):
            x, y = verts[k, 0], verts[k, 1]
            j, best = -1, snap * snap
            for q in range(n_pts):
                ex = pts[q, 0] - x
                if ex > snap or ex < -snap:
                    continue
                d = ex * ex + (pts[q, 1] - y) ** 2
                if d <= best:
                    j, best = q, d
            if j < 0:
                j = n_pts
                pts[j, 0], pts[j, 1] = x, y
                onb[j] = bord[k]
                n_pts += 1
            if prev >= 0 and j != prev:
                r = _segment_ok(prev, j, pts, segs, n_segs, n_fixed, gap, cos_min, w, h)
                if r == 0:
                    segs[n_segs, 0], segs[n_segs, 1] = prev, j
                    n_segs += 1
                elif r == 1:
                    chain_dropped += 1
            prev = j
        # keep only this chain's new points that a segment uses
        for q in range(p0, n_pts):
            used[q] = False
        for s in range(s0, n_segs):
            used[segs[s, 0]] = True
            used[segs[s, 1]] = True
        m, add = p0, 0
        for q in range(p0, n_pts):
            if used[q]:
                remap[q] = m
                pts[m] = pts[q]
                onb[m] = onb[q]
                add += 1 if onb[m] else 2
                m += 1
        if cost + add > budget:  # roll the whole chain back
            n_pts, n_segs = p0, s0
            continue
        for s in range(s0, n_segs):
            for e in range(2):
                if segs[s, e] >= p0:
                    segs[s, e] = remap[segs[s, e]]
        n_pts, cost = m, cost + add
        dropped += chain_dropped
        if n_segs > s0:
            kept_chains += 1
    return pts[:n_pts].copy(), segs[:n_segs].copy(), onb[:n_pts].copy(), dropped, kept_chains


def snap_to_border(
    points: np.ndarray, width: float, height: float, snap: float
) -> tuple[np.ndarray, np.ndarray]:
    """Points within `snap` of a side moved onto it (and into a corner near one); and which are now on it."""
    p = np.array(points, dtype=np.float64, copy=True)
    p[:, 0] = np.clip(p[:, 0], 0, width)
    p[:, 1] = np.clip(p[:, 1], 0, height)
    p[p[:, 0] <= snap, 0] = 0.0
    p[p[:, 0] >= width - snap, 0] = width
    p[p[:, 1] <= snap, 1] = 0.0
    p[p[:, 1] >= height - snap, 1] = height
    onb = (p[:, 0] == 0) | (p[:, 0] == width) | (p[:, 1] == 0) | (p[:, 1] == height)
    return p, onb


def constrained_edges(
    polylines: list[np.ndarray],
    width: float,
    height: float,
    snap: float = 4.0,
    gap: float = 2.0,
    min_angle: float = 10.0,
    budget: int | None = None,
    border_snap: float | None = None,
) -> Constraints:
    """Merge polylines (in priority order) into a planar set of constrained points and segments.

    Parameters
    ----------
    polylines : list of (k, 2) arrays
        Simplified edge chains, most important first (`simplify_all` orders them by length).
    width, height : float
        The image rectangle; its corners become points 0–3 (left-top, right-top, right-bottom, left-bottom).
    snap : float
        Vertices this close to a kept point merge with it; this close to a side, they move onto it.
    gap : float
        Smallest distance allowed between two segments that share no end point.
    min_angle : float
        Smallest angle in degrees allowed between two segments that share an end point.
    budget : int, optional
        Most faces the points may use (2 per interior point, 1 per border point, corners included); a chain
        that would exceed it is left out whole.
    border_snap : float, optional
        Vertices this close to a side move onto it (default `snap`; Edge Drawing stops a pixel short of the
        border, so about 2 px catches chains that run into it).

    Returns
    -------
    Constraints"""
    corners = np.array([[0, 0], [width, 0], [width, height], [0, height]], dtype=np.float64)
    lines = [p for p in polylines if len(p) >= 2]
    if lines:
        verts = np.concatenate(lines)
        verts, bord = snap_to_border(verts, width, height, snap if border_snap is None else border_snap)
        offsets = np.concatenate([[0], np.cumsum([len(p) for p in lines])]).astype(np.int64)
    else:
        verts, bord, offsets = np.empty((0, 2)), np.zeros(0, bool), np.zeros(1, np.int64)
    allv = np.concatenate([corners, verts])
    allb = np.concatenate([np.ones(4, bool), bord])
    budget = np.iinfo(np.int64).max if budget is None else int(budget)
    cap = len(allv) + 4
    pts, segs, onb, dropped, kept = _build(
        allv,
        offsets + 4,
        4,
        cap,
        float(snap),
        float(gap),
        float(np.cos(np.radians(min_angle))),
        budget,
        allb,
        float(width),
        float(height),
    )
    return Constraints(pts, segs, onb, int(dropped), len(lines), int(kept))
