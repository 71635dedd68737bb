"""Compiled (numba) kernels of adaptive thinning: per-triangle color and error, Delaunay re-triangulation of
the hole left by a removed vertex, and the greedy removal loop with a lazily invalidated binary heap.

Conventions are the project's (`lowpoly.geometry`): pixel coordinates, y down, positive faces have
``cross(b - a, c - a) > 0``; a pixel belongs to a face when its centre is inside it (the rasterizer's
top-left rule, so each pixel is counted once over a tiling).

Examples
--------
>>> import numpy as np
>>> px, py = np.array([0.0, 4.0, 4.0, 0.0, 2.0]), np.array([0.0, 0.0, 4.0, 4.0, 2.0])
>>> out = np.empty((4, 3), np.int64)
>>> earclip_power(px, py, np.array([0, 1, 2, 3]), 4, px[4], py[4], out)  # remove the centre of a square
2
>>> img = np.zeros((16, 3), np.float32); img[[0, 1, 4, 5]] = 1.0  # 4×4 image, white top-left quarter
>>> tris = np.array([[0, 2, 3], [0, 1, 2]])
>>> cols, errs = face_colors_errors(px, py, tris, img, lightness_u8(img), 4, 4, False)
>>> cols[:, 0].round(3).tolist(), errs.round(3).tolist()  # mean colors, Σ|color − pixel| over 3 channels
([0.3, 0.167], [12.6, 5.0])
"""

from __future__ import annotations

import numpy as np
from numba import njit

CAP = 96  # most triangles around one vertex (Delaunay meshes of our candidates stay far below)
TABLE_BITS = 16  # triangle-error cache: 65536 slots (1.5 MB, stays in cache), emptied when 60 % full


@njit(cache=True, inline="always")
def _inside(e, dx, dy):
    return e > 0.0 or (e == 0.0 and (dy > 0.0 or (dy == 0.0 and dx < 0.0)))


@njit(cache=True, inline="always")
def _edge_in(ex, ey, sx, sy, px, py):
    # E = ex·(py − sy) − ey·(px − sx) > 0, or = 0 with the top-left tie rule. The two products are compared
    # rather than subtracted so that the compiler cannot fuse them into one multiply-add, whose single
    # rounding would make E a tiny nonzero where it is exactly 0 (a pixel centre on a vertex or edge) and
    # let two faces, or none, claim that pixel.
    p, q = ex * (py - sy), ey * (px - sx)
    return p > q or (p == q and (ey > 0.0 or (ey == 0.0 and ex < 0.0)))


@njit(cache=True, inline="always")
def _in3(x, py, ax, ay, bx, by, cx, cy):
    """Is the centre of pixel x of the row at height py inside the positive triangle abc (top-left rule)?"""
    px = x + 0.5
    return (
        _edge_in(bx - ax, by - ay, ax, ay, px, py)
        and _edge_in(cx - bx, cy - by, bx, by, px, py)
        and _edge_in(ax - cx, ay - cy, cx, cy, px, py)
    )


@njit(cache=True)
def _spans(ax, ay, bx, by, cx, cy, width, height, spans):
    """Rows of pixels whose centres lie in the positive triangle abc, as (y, x0, x1) inclusive triples in
    spans; their number. Each row's ends come from where the edges cross it; a pixel centre within 1e-7 px
    of an edge is settled by the exact per-pixel test the rasterizer uses, so pixels on a shared edge or
    vertex go to exactly one face."""
    eps = 1e-7
    y0 = max(int(np.floor(min(ay, by, cy))), 0)
    y1 = min(int(np.ceil(max(ay, by, cy))), height - 1)
    # edges a→b, b→c, c→a: start point, direction, x-step per unit of y along the edge
    sx0, sy0, ex0, ey0 = ax, ay, bx - ax, by - ay
    sx1, sy1, ex1, ey1 = bx, by, cx - bx, cy - by
    sx2, sy2, ex2, ey2 = cx, cy, ax - cx, ay - cy
    k0 = ex0 / ey0 if ey0 != 0.0 else 0.0
    k1 = ex1 / ey1 if ey1 != 0.0 else 0.0
    k2 = ex2 / ey2 if ey2 != 0.0 else 0.0
    h0, h1, h2 = ey0 == 0.0, ey1 == 0.0, ey2 == 0.0
    n = 0
    for y in range(y0, y1 + 1):
        py = y + 0.5
        lo, hi = -1e30, 1e30
        ok = True
        # each edge bounds the row's columns from the left (ey < 0) or right (ey > 0); a horizontal one
        # bounds the rows instead
        if h0:
            ok = _inside(ex0 * (py - sy0), ex0, ey0)
        elif ey0 < 0.0:
            lo = max(lo, sx0 + k0 * (py - sy0))
        else:
            hi = min(hi, sx0 + k0 * (py - sy0))
        if h1:
            ok = ok and _inside(ex1 * (py - sy1), ex1, ey1)
        elif ey1 < 0.0:
            lo = max(lo, sx1 + k1 * (py - sy1))
        else:
            hi = min(hi, sx1 + k1 * (py - sy1))
        if h2:
            ok = ok and _inside(ex2 * (py - sy2), ex2, ey2)
        elif ey2 < 0.0:
            lo = max(lo, sx2 + k2 * (py - sy2))
        else:
            hi = min(hi, sx2 + k2 * (py - sy2))
        if not ok or lo > hi + 1.0:
            continue
        xa = max(int(np.ceil(lo - 0.5 - eps)), 0)
        if xa + 0.5 < lo + eps and not _in3(xa, py, ax, ay, bx, by, cx, cy):
            xa += 1
        xb = min(int(np.floor(hi - 0.5 + eps)), width - 1)
        if xb + 0.5 > hi - eps and xb >= xa and not _in3(xb, py, ax, ay, bx, by, cx, cy):
            xb -= 1
        if xa <= xb:
            spans[3 * n], spans[3 * n + 1], spans[3 * n + 2] = y, xa, xb
            n += 1
    return n


@njit(cache=True, fastmath=True)
def _color_error(ax, ay, bx, by, cx, cy, img, light, width, height, band, work, out):
    """Color of triangle abc into out[0:3] and return Σ|color − pixel| over its pixels (Eq. 1–2).

    The color is the mean of the pixels whose lightness lies between the 40 % and 60 % quantiles when
    `band` (Gai & Wang's median band), else the plain mean. Quantiles come from a 256-bin lightness
    histogram with per-bin color sums (`light` is Oklab L quantized to uint8), so one pass finds both; a
    bin on the band's edge counts in proportion to how much of it the band takes."""
    spans, cnt, hsum = work[0], work[1], work[2]
    ns = _spans(ax, ay, bx, by, cx, cy, width, height, spans)
    n = 0
    bmin, bmax = 255, 0
    for s in range(ns):
        row = spans[3 * s] * width
        for q in range(row + spans[3 * s + 1], row + spans[3 * s + 2] + 1):
            k = light[q]
            cnt[k] += 1
            hsum[k, 0] += img[q, 0]
            hsum[k, 1] += img[q, 1]
            hsum[k, 2] += img[q, 2]
            bmin = min(bmin, k)
            bmax = max(bmax, k)
        n += spans[3 * s + 2] - spans[3 * s + 1] + 1
    if n == 0:  # no pixel centre inside: the pixel under the centroid gives the color, no error
        x = min(max(int((ax + bx + cx) / 3.0), 0), width - 1)
        y = min(max(int((ay + by + cy) / 3.0), 0), height - 1)
        for k in range(3):
            out[k] = img[y * width + x, k]
        return 0.0
    if band:
        lo = int(np.floor(0.4 * n))
        hi = max(int(np.ceil(0.6 * n)), lo + 1)
    else:
        lo, hi = 0, n
    r = g = b = 0.0
    c = 0
    for k in range(bmin, bmax + 1):
        m = cnt[k]
        if m:
            take = min(hi, c + m) - max(lo, c)
            if take > 0:
                w = take / m
                r += w * hsum[k, 0]
                g += w * hsum[k, 1]
                b += w * hsum[k, 2]
            c += m
            cnt[k] = 0
            hsum[k, 0] = hsum[k, 1] = hsum[k, 2] = 0.0
    m = hi - lo
    r, g, b = r / m, g / m, b / m
    out[0], out[1], out[2] = r, g, b
    fr, fg, fb = np.float32(r), np.float32(g), np.float32(b)
    err = 0.0
    for s in range(ns):
        row = spans[3 * s] * width
        part = np.float32(0.0)
        for q in range(row + spans[3 * s + 1], row + spans[3 * s + 2] + 1):
            part += abs(img[q, 0] - fr) + abs(img[q, 1] - fg) + abs(img[q, 2] - fb)
        err += part
    return err


@njit(cache=True)
def _workspace(height):
    # row spans, lightness histogram (counts, color sums), then scratch for the hole of a removal
    return (
        np.empty(3 * (height + 2), np.int64),
        np.zeros(256, np.int64),
        np.zeros((256, 3)),
        np.empty(CAP + 2, np.int64),
        np.empty(CAP + 2, np.int64),
        np.empty(CAP + 2, np.int64),
        np.empty(CAP + 2),
    )


@njit(cache=True)
def lightness_u8(flat):
    """Oklab lightness of (N, 3) sRGB floats, quantized to 0…255 (a 4096-entry table linearizes sRGB)."""
    lut = np.empty(4097)
    for i in range(4097):
        c = i / 4096.0
        lut[i] = c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4
    n = flat.shape[0]
    out = np.empty(n, np.uint8)
    for i in range(n):
        r = lut[int(min(max(flat[i, 0], 0.0), 1.0) * 4096.0 + 0.5)]
        g = lut[int(min(max(flat[i, 1], 0.0), 1.0) * 4096.0 + 0.5)]
        b = lut[int(min(max(flat[i, 2], 0.0), 1.0) * 4096.0 + 0.5)]
        lc = np.cbrt(0.4122214708 * r + 0.5363325363 * g + 0.0514459929 * b)
        mc = np.cbrt(0.2119034982 * r + 0.6806995451 * g + 0.1073969566 * b)
        sc = np.cbrt(0.0883024619 * r + 0.2817188376 * g + 0.6299787005 * b)
        L = 0.2104542553 * lc + 0.7936177850 * mc - 0.0040720468 * sc
        out[i] = np.uint8(min(max(L * 255.0 + 0.5, 0.0), 255.0))
    return out


@njit(cache=True)
def face_colors_errors(px, py, faces, img, light, width, height, band):
    """(F, 3) colors and (F,) errors of every face (see `_color_error`)."""
    nf = faces.shape[0]
    cols = np.empty((nf, 3))
    errs = np.empty(nf)
    work = _workspace(height)
    out = np.empty(3)
    for f in range(nf):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        errs[f] = _color_error(
            px[a], py[a], px[b], py[b], px[c], py[c], img, light, width, height, band, work, out
        )
        cols[f, 0], cols[f, 1], cols[f, 2] = out[0], out[1], out[2]
    return cols, errs


@njit(cache=True, inline="always")
def _orient(px, py, a, b, c):
    return (px[b] - px[a]) * (py[c] - py[a]) - (py[b] - py[a]) * (px[c] - px[a])


@njit(cache=True, inline="always")
def _incircle(px, py, a, b, c, d):
    """> 0 when d lies inside the circumcircle of the positive triangle abc."""
    adx, ady = px[a] - px[d], py[a] - py[d]
    bdx, bdy = px[b] - px[d], py[b] - py[d]
    cdx, cdy = px[c] - px[d], py[c] - py[d]
    ad, bd, cd = adx * adx + ady * ady, bdx * bdx + bdy * bdy, cdx * cdx + cdy * cdy
    return adx * (bdy * cd - bd * cdy) - ady * (bdx * cd - bd * cdx) + ad * (bdx * cdy - bdy * cdx)


@njit(cache=True)
def earclip_delaunay(px, py, poly, m, out):
    """Triangulate the positive simple polygon poly[:m] into out (rows of 3 vertex ids), each step cutting
    the ear whose circumcircle holds the fewest other polygon vertices (none for a Delaunay ear). Returns
    the number of triangles (m − 2), or −1 when no non-degenerate triangulation was found."""
    p = poly[:m].copy()
    nt = 0
    while m > 3:
        best, best_score = -1, 1e300
        for i in range(m):
            a, b, c = p[(i - 1) % m], p[i], p[(i + 1) % m]
            if _orient(px, py, a, b, c) <= 0.0:
                continue
            score = -1e300
            empty = True
            for j in range(m):
                d = p[j]
                if d == a or d == b or d == c:
                    continue
                if (
                    _orient(px, py, a, b, d) >= 0.0
                    and _orient(px, py, b, c, d) >= 0.0
                    and _orient(px, py, c, a, d) >= 0.0
                ):
                    empty = False
                    break
                score = max(score, _incircle(px, py, a, b, c, d))
            if not empty:
                continue
            if score <= 0.0:
                best = i
                break
            if score < best_score:
                best, best_score = i, score
        if best < 0:
            return -1
        out[nt, 0], out[nt, 1], out[nt, 2] = p[(best - 1) % m], p[best], p[(best + 1) % m]
        nt += 1
        for j in range(best, m - 1):
            p[j] = p[j + 1]
        m -= 1
    if _orient(px, py, p[0], p[1], p[2]) <= 0.0:
        return -1
    out[nt, 0], out[nt, 1], out[nt, 2] = p[0], p[1], p[2]
    return nt + 1


@njit(cache=True, inline="always")
def _power(px, py, a, b, c, vx, vy):
    """Power of the point (vx, vy) with respect to the circumcircle of the positive triangle abc."""
    bx, by = px[b] - px[a], py[b] - py[a]
    cx, cy = px[c] - px[a], py[c] - py[a]
    d = 2.0 * (bx * cy - by * cx)
    b2, c2 = bx * bx + by * by, cx * cx + cy * cy
    ox, oy = (cy * b2 - by * c2) / d, (bx * c2 - cx * b2) / d
    qx, qy = vx - px[a] - ox, vy - py[a] - oy
    return qx * qx + qy * qy - (ox * ox + oy * oy)


@njit(cache=True)
def earclip_power(px, py, poly, m, vx, vy, out):
    """Triangulate the hole left by removing the vertex (vx, vy) from a Delaunay triangulation, poly[:m]
    being its one-ring in positive order: repeatedly cut the convex ear maximizing the power of the removed
    vertex with respect to the ear's circumcircle, which is a Delaunay triangle (Devillers 1999; on the
    paraboloid lifting, the ear whose plane passes highest over the removed vertex). Only the two
    ears beside a cut change, so this is O(m²) against `earclip_delaunay`'s O(m³). Returns the number of
    triangles, or −1 when an ear fails the emptiness check (the caller then uses `earclip_delaunay`)."""
    return _earclip_power(px, py, poly[:m].copy(), np.empty(m), m, vx, vy, out)


@njit(cache=True)
def _earclip_power(px, py, p, score, m, vx, vy, out):
    """`earclip_power` on p[:m] in place, with `score` as scratch (no allocation in the thinning loop)."""
    for i in range(m):
        a, b, c = p[(i - 1) % m], p[i], p[(i + 1) % m]
        score[i] = -_power(px, py, a, b, c, vx, vy) if _orient(px, py, a, b, c) > 0.0 else np.inf
    nt = 0
    while m > 3:
        best = 0
        for i in range(1, m):
            if score[i] < score[best]:
                best = i
        if not np.isfinite(score[best]):
            return -1
        a, b, c = p[(best - 1) % m], p[best], p[(best + 1) % m]
        for j in range(m):
            d = p[j]
            if (
                d != a
                and d != b
                and d != c
                and _orient(px, py, a, b, d) >= 0.0
                and _orient(px, py, b, c, d) >= 0.0
                and _orient(px, py, c, a, d) >= 0.0
            ):
                return -1
        out[nt, 0], out[nt, 1], out[nt, 2] = a, b, c
        nt += 1
        for j in range(best, m - 1):
            p[j] = p[j + 1]
            score[j] = score[j + 1]
        m -= 1
        for i in ((best - 1) % m, best % m):
            a, b, c = p[(i - 1) % m], p[i], p[(i + 1) % m]
            score[i] = -_power(px, py, a, b, c, vx, vy) if _orient(px, py, a, b, c) > 0.0 else np.inf
    if _orient(px, py, p[0], p[1], p[2]) <= 0.0:
        return -1
    out[nt, 0], out[nt, 1], out[nt, 2] = p[0], p[1], p[2]
    return nt + 1


# -- the thinning loop ------------------------------------------------------------------------------------
@njit(cache=True)
def _link(v, tri, vtri, vdeg, is_border, poly, A, B):
    """Ordered link of v (its one-ring, positive orientation) into poly; its length (−1 if broken).
    A and B are scratch arrays of at least vdeg[v] entries."""
    d = vdeg[v]
    for j in range(d):
        t = vtri[v, j]
        for r in range(3):
            if tri[t, r] == v:
                A[j] = tri[t, (r + 1) % 3]
                B[j] = tri[t, (r + 2) % 3]
    start = A[0]
    if is_border[v]:  # an open fan: start at the neighbour no triangle ends at
        for j in range(d):
            found = False
            for i in range(d):
                if B[i] == A[j]:
                    found = True
                    break
            if not found:
                start = A[j]
                break
    cur = start
    m = 0
    for _ in range(d):
        poly[m] = cur
        m += 1
        nxt = -1
        for j in range(d):
            if A[j] == cur:
                nxt = B[j]
                break
        if nxt < 0:
            return -1
        cur = nxt
    if is_border[v]:
        poly[m] = cur
        m += 1
    elif cur != start:
        return -1
    return m


@njit(cache=True)
def _heap_push(hc, hv, hs, size, cost, v, stamp):
    i = size
    hc[i], hv[i], hs[i] = cost, v, stamp
    while i > 0:
        parent = (i - 1) >> 1
        if hc[parent] < hc[i] or (hc[parent] == hc[i] and hv[parent] <= hv[i]):
            break
        hc[i], hc[parent] = hc[parent], hc[i]
        hv[i], hv[parent] = hv[parent], hv[i]
        hs[i], hs[parent] = hs[parent], hs[i]
        i = parent
    return size + 1


@njit(cache=True)
def _heap_pop(hc, hv, hs, size):
    cost, v, stamp = hc[0], hv[0], hs[0]
    size -= 1
    hc[0], hv[0], hs[0] = hc[size], hv[size], hs[size]
    i = 0
    while True:
        left, right, small = 2 * i + 1, 2 * i + 2, i
        for ch in (left, right):
            if ch < size and (hc[ch] < hc[small] or (hc[ch] == hc[small] and hv[ch] < hv[small])):
                small = ch
        if small == i:
            break
        hc[i], hc[small] = hc[small], hc[i]
        hv[i], hv[small] = hv[small], hv[i]
        hs[i], hs[small] = hs[small], hs[i]
        i = small
    return cost, v, stamp, size


@njit(cache=True, inline="always")
def _key(a, b, c, nv):
    if a > b:
        a, b = b, a
    if b > c:
        b, c = c, b
    if a > b:
        a, b = b, a
    return (a * nv + b) * nv + c


@njit(cache=True)
def _cached_error(a, b, c, px, py, lv, band, work, col, table):
    """Error of triangle abc at the current image level; a triangle's error depends on its corners alone, so
    it is kept in an open-addressing hash table and never computed twice per level."""
    img, light, width, height, inv = lv
    keys, vals, nv, count = table
    key = _key(a, b, c, nv)
    mask = keys.shape[0] - 1
    h = (np.uint64(key) * np.uint64(0x9E3779B97F4A7C15)) >> np.uint64(64 - TABLE_BITS)
    i = np.int64(h) & mask
    while keys[i] != -1:
        if keys[i] == key:
            return vals[i]
        i = (i + 1) & mask
    e = _color_error(
        px[a] * inv,
        py[a] * inv,
        px[b] * inv,
        py[b] * inv,
        px[c] * inv,
        py[c] * inv,
        img,
        light,
        width,
        height,
        band,
        work,
        col,
    ) / (inv * inv)
    keys[i] = key
    vals[i] = e
    count[0] += 1
    return e


@njit(cache=True)
def _evaluate(v, mesh, lv, rules, pending, scratch, table):
    """Cost of removing v (Eq. 2): the error of its re-triangulated hole, minus the error there now when
    `increment`. The new triangles and their errors are kept in pend* for when v is removed.

    The arguments are bundled as `thin` builds them: ``mesh = (px, py, tri, terr, vtri, vdeg, is_border)``,
    ``rules = (band, increment)``, ``pending = (pend, pend_err, pend_n)``, ``scratch = (work, poly, col)``."""
    px, py, tri, terr, vtri, vdeg, is_border = mesh
    band, increment = rules
    pend, pend_err, pend_n = pending
    work, poly, col = scratch
    A, B, P, score = work[3], work[4], work[5], work[6]
    m = _link(v, tri, vtri, vdeg, is_border, poly, A, B)
    if m < 3:
        pend_n[v] = -1
        return np.inf
    nt = -1
    if not is_border[v]:
        P[:m] = poly[:m]
        nt = _earclip_power(px, py, P, score, m, px[v], py[v], pend[v])
    if nt < 0:
        nt = earclip_delaunay(px, py, poly, m, pend[v])
    pend_n[v] = nt
    if nt < 0:
        return np.inf
    for i in range(m):  # no ring vertex may end up with more than CAP triangles
        u = poly[i]
        grow = -1 if is_border[v] and (i == 0 or i == m - 1) else -2
        for k in range(nt):
            grow += (pend[v, k, 0] == u) + (pend[v, k, 1] == u) + (pend[v, k, 2] == u)
        if vdeg[u] + grow > CAP:
            pend_n[v] = -1
            return np.inf
    cost = 0.0
    for k in range(nt):
        e = _cached_error(pend[v, k, 0], pend[v, k, 1], pend[v, k, 2], px, py, lv, band, work, col, table)
        pend_err[v, k] = e
        cost += e
    if increment:
        for j in range(vdeg[v]):
            cost -= terr[vtri[v, j]]
    return cost


@njit(cache=True, inline="always")
def _scaled(cost, w):
    # a weight > 1 makes a vertex dearer to remove, whichever the sign of its cost
    return cost * w if cost > 0.0 else cost / w


@njit(cache=True)
def _drop(vtri, vdeg, u, t):
    for j in range(vdeg[u]):
        if vtri[u, j] == t:
            vdeg[u] -= 1
            vtri[u, j] = vtri[u, vdeg[u]]
            return


@njit(cache=True)
def thin(
    px,
    py,
    faces,
    is_border,
    locked,
    vweight,
    imgs,
    lights,
    offsets,
    widths,
    heights,
    scales,
    switch_at,
    band,
    increment,
):
    """Greedy adaptive thinning (Sec. 3.2): remove the cheapest unlocked vertex, re-triangulate its hole,
    re-evaluate its neighbours (lazy invalidation: stale heap entries are skipped by their stamp); repeat
    until only locked (or unremovable) vertices remain.

    Errors are measured on image level 0 (full resolution) until at most switch_at[1] vertices are left,
    then on level 1 (every scales[1]-th pixel of every scales[1]-th row), and so on; at each switch every
    live triangle and vertex is re-measured, so costs stay comparable within a level.

    Returns the removed vertices in removal order and the cost each had when removed."""
    nv = px.shape[0]
    nf0 = faces.shape[0]
    tcap = nf0 + 2 * nv + 16
    tri = np.empty((tcap, 3), np.int64)
    terr = np.zeros(tcap)
    talive = np.zeros(tcap, np.bool_)
    free = np.empty(tcap, np.int64)
    nfree = 0
    vtri = np.empty((nv, CAP), np.int64)
    vdeg = np.zeros(nv, np.int64)
    work = _workspace(int(heights.max()))
    col = np.empty(3)
    keys = np.full(1 << TABLE_BITS, -1, np.int64)
    table = (keys, np.empty(1 << TABLE_BITS), np.int64(nv), np.zeros(1, np.int64))
    n_cached_max = (1 << TABLE_BITS) * 6 // 10
    level = 0
    o, w, h = offsets[0], widths[0], heights[0]
    lv = (imgs[o : o + w * h], lights[o : o + w * h], w, h, 1.0 / scales[0])
    for t in range(nf0):
        for r in range(3):
            tri[t, r] = faces[t, r]
            u = faces[t, r]
            vtri[u, vdeg[u]] = t
            vdeg[u] += 1
        talive[t] = True
        terr[t] = _cached_error(faces[t, 0], faces[t, 1], faces[t, 2], px, py, lv, band, work, col, table)
    for t in range(tcap - 1, nf0 - 1, -1):
        free[nfree] = t
        nfree += 1
    pend = np.empty((nv, CAP, 3), np.int64)
    pend_err = np.empty((nv, CAP))
    pend_n = np.zeros(nv, np.int64)
    poly = np.empty(CAP + 1, np.int64)
    stamp = np.zeros(nv, np.int64)
    # `_evaluate`'s arguments, bundled (lv and table are tuples too, rebuilt or reset at each level)
    mesh = (px, py, tri, terr, vtri, vdeg, is_border)
    rules = (band, increment)
    pending = (pend, pend_err, pend_n)
    scratch = (work, poly, col)
    alive = np.ones(nv, np.bool_)
    n_alive = nv
    hcap = 16 * nv + 16
    hc = np.empty(hcap)
    hv = np.empty(hcap, np.int64)
    hs = np.empty(hcap, np.int64)
    size = 0
    for v in range(nv):
        if not locked[v]:
            c = _evaluate(v, mesh, lv, rules, pending, scratch, table)
            size = _heap_push(hc, hv, hs, size, _scaled(c, vweight[v]), v, 0)
    order = np.empty(nv, np.int64)
    costs = np.empty(nv)
    n_removed = 0
    while size > 0:
        if level + 1 < scales.shape[0] and n_alive <= switch_at[level + 1]:
            # a coarser level: re-measure every live triangle and vertex there
            level += 1
            o, w, h = offsets[level], widths[level], heights[level]
            lv = (imgs[o : o + w * h], lights[o : o + w * h], w, h, 1.0 / scales[level])
            keys[:] = -1
            table[3][0] = 0
            for t in range(tcap):
                if talive[t]:
                    terr[t] = _cached_error(
                        tri[t, 0], tri[t, 1], tri[t, 2], px, py, lv, band, work, col, table
                    )
            size = 0
            for v in range(nv):
                if alive[v] and not locked[v]:
                    stamp[v] += 1
                    c = _evaluate(v, mesh, lv, rules, pending, scratch, table)
                    size = _heap_push(hc, hv, hs, size, _scaled(c, vweight[v]), v, stamp[v])
            continue
        c, v, s, size = _heap_pop(hc, hv, hs, size)
        if not alive[v] or s != stamp[v]:
            continue  # a stale entry: v was removed or re-evaluated since
        if pend_n[v] < 0 or not np.isfinite(c):
            continue  # cannot be removed without a degenerate triangle: it stays
        # remove v: its triangles die, the pending ones are born
        d = vdeg[v]
        ring = np.empty(d + 1, np.int64)
        nring = 0
        for j in range(d):
            t = vtri[v, j]
            for r in range(3):
                u = tri[t, r]
                if u != v:
                    _drop(vtri, vdeg, u, t)
                    seen = False
                    for q in range(nring):
                        if ring[q] == u:
                            seen = True
                    if not seen:
                        ring[nring] = u
                        nring += 1
            talive[t] = False
            free[nfree] = t
            nfree += 1
        vdeg[v] = 0
        for k in range(pend_n[v]):
            nfree -= 1
            t = free[nfree]
            terr[t] = pend_err[v, k]
            talive[t] = True
            for r in range(3):
                u = pend[v, k, r]
                tri[t, r] = u
                vtri[u, vdeg[u]] = t
                vdeg[u] += 1
        alive[v] = False
        n_alive -= 1
        order[n_removed] = v
        costs[n_removed] = c
        n_removed += 1
        if size + nring >= hcap:  # compact: keep only the live entries
            k2 = 0
            for i in range(size):
                if alive[hv[i]] and hs[i] == stamp[hv[i]]:
                    hc[k2], hv[k2], hs[k2] = hc[i], hv[i], hs[i]
                    k2 += 1
            size = 0
            for i in range(k2):
                size = _heap_push(hc, hv, hs, size, hc[i], hv[i], hs[i])
        for q in range(nring):
            u = ring[q]
            if locked[u]:
                continue
            stamp[u] += 1
            cu = _evaluate(u, mesh, lv, rules, pending, scratch, table)
            size = _heap_push(hc, hv, hs, size, _scaled(cu, vweight[u]), u, stamp[u])
        if table[3][0] > n_cached_max:  # a full table probes slowly: start it afresh
            keys[:] = -1
            table[3][0] = 0
    return order[:n_removed], costs[:n_removed]
