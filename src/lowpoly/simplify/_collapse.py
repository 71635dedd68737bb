"""The numba kernel of `lowpoly.simplify`: greedy 2D edge collapse with a lazily invalidated heap.

Everything here works on bare arrays; `lowpoly.simplify.decimate` builds the quadrics and wraps the result
in a Mesh. Layout:

- ``K[v]`` is vertex v's quadric as a homogeneous (d+1)×(d+1) matrix over (x, y, attributes…, 1), so the
  error of a point z is ``[z, 1]ᵀ K [z, 1]``.
- ``side[v]`` is a bit mask of the rectangle sides the vertex lies on (1 left, 2 top, 4 right, 8 bottom);
  ``fixed[v]`` marks corners and user-locked vertices (they never move and always survive a collapse).
- Each vertex's star (incident faces) is a slice ``refs[start[v] : start[v] + count[v]]`` of a pool; a
  collapse appends the merged star at the end of the pool and the pool is compacted when it runs full.
- Heap entries are ``(cost, u, w, version[u], version[w])``. A collapse bumps the survivor's version, so
  entries of changed edges are skipped when popped ("lazy invalidation"); an entry whose versions still
  match is re-evaluated when popped (a neighbour may have moved, changing which placements pass the checks)
  and pushed back if its cost went up.
- The inner kernels take their arrays bundled in four tuples that `collapse_to` builds once: ``mesh`` (P,
  faces, falive, valive, K, side, fixed), ``stars`` (start, count, refs), ``scratch`` (mark, tag, out) and
  ``rules`` (W, H, safe, amin2, min_angle, fallback; rebuilt when the thresholds are relaxed).
"""

from __future__ import annotations

import heapq

import numpy as np
from numba import njit

# status codes returned by `collapse_to`
OK, STUCK = 0, 1


@njit(cache=True)
def _solve(M, r, n):
    """Solve M[:n,:n] z = r[:n] in place by Gaussian elimination with partial pivoting; False if singular."""
    scale = 0.0
    for i in range(n):
        scale = max(scale, abs(M[i, i]))
    if scale == 0.0:
        return False
    for c in range(n):
        p = c
        for i in range(c + 1, n):
            if abs(M[i, c]) > abs(M[p, c]):
                p = i
        if abs(M[p, c]) <= 1e-12 * scale:
            return False
        if p != c:
            for j in range(n):
                M[c, j], M[p, j] = M[p, j], M[c, j]
            r[c], r[p] = r[p], r[c]
        for i in range(c + 1, n):
            f = M[i, c] / M[c, c]
            if f != 0.0:
                for j in range(c, n):
                    M[i, j] -= f * M[c, j]
                r[i] -= f * r[c]
    for c in range(n - 1, -1, -1):
        s = r[c]
        for j in range(c + 1, n):
            s -= M[c, j] * r[j]
        r[c] = s / M[c, c]
    return True


@njit(cache=True)
def _minimize(K, z, free, nfree, M, r):
    """Minimise [z,1]ᵀK[z,1] over the coordinates listed in free[:nfree] (others keep z's values).

    Writes the minimiser into z and returns (ok, cost)."""
    d = K.shape[0] - 1
    for a in range(nfree):
        i = free[a]
        s = K[i, d]
        for j in range(d):
            is_free = False
            for b in range(nfree):
                if free[b] == j:
                    is_free = True
                    break
            if not is_free:
                s += K[i, j] * z[j]
        r[a] = -s
        for b in range(nfree):
            M[a, b] = K[i, free[b]]
    ok = _solve(M, r, nfree)
    if ok:
        for a in range(nfree):
            z[free[a]] = r[a]
    return ok, _cost(K, z)


@njit(cache=True)
def _cost(K, z):
    d = K.shape[0] - 1
    s = K[d, d]
    for i in range(d):
        t = 2.0 * K[i, d]
        for j in range(d):
            t += K[i, j] * z[j]
        s += z[i] * t
    return s


@njit(cache=True)
def _tri_min_angle(ax, ay, bx, by, cx, cy):
    m = np.pi
    for k in range(3):
        if k == 0:
            px, py, qx, qy, rx, ry = ax, ay, bx, by, cx, cy
        elif k == 1:
            px, py, qx, qy, rx, ry = bx, by, cx, cy, ax, ay
        else:
            px, py, qx, qy, rx, ry = cx, cy, ax, ay, bx, by
        ux, uy, wx, wy = qx - px, qy - py, rx - px, ry - py
        m = min(m, np.arctan2(abs(ux * wy - uy * wx), ux * wx + uy * wy))
    return m


@njit(cache=True)
def _passes(px, py, u, w, fu, nu, fw, nw, P, faces, amin2, min_angle):
    """Whether moving u and w to (px, py) keeps every other face of their stars above the area and angle
    thresholds — or at least no worse than the worst face the collapse replaces, so slivers and tiny faces
    already in the mesh can still be collapsed away. Inverted or zero-area faces never pass (the input's
    faces are all positive, so the floor is too)."""
    ang = min_angle
    for side_i in range(2):
        n_ = nu if side_i == 0 else nw
        for a in range(n_):
            f = fu[a] if side_i == 0 else fw[a]
            i0, i1, i2 = faces[f, 0], faces[f, 1], faces[f, 2]
            ax, ay = P[i0, 0], P[i0, 1]
            bx, by = P[i1, 0], P[i1, 1]
            cx, cy = P[i2, 0], P[i2, 1]
            area2 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
            if area2 > 0.0:
                amin2 = min(amin2, area2)
            if min_angle > 0.0:
                ang = min(ang, _tri_min_angle(ax, ay, bx, by, cx, cy))
    for side_i in range(2):
        n_ = nu if side_i == 0 else nw
        for a in range(n_):
            f = fu[a] if side_i == 0 else fw[a]
            i0, i1, i2 = faces[f, 0], faces[f, 1], faces[f, 2]
            hu = i0 == u or i1 == u or i2 == u
            hw = i0 == w or i1 == w or i2 == w
            if hu and hw:
                continue  # dies with the collapse
            if side_i == 1 and hu:
                continue  # already seen from u's star
            ax, ay = P[i0, 0], P[i0, 1]
            bx, by = P[i1, 0], P[i1, 1]
            cx, cy = P[i2, 0], P[i2, 1]
            if i0 == u or i0 == w:
                ax, ay = px, py
            elif i1 == u or i1 == w:
                bx, by = px, py
            else:
                cx, cy = px, py
            area2 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
            if area2 <= 0.0 or area2 < amin2:
                return False
            if ang > 0.0 and _tri_min_angle(ax, ay, bx, by, cx, cy) < ang:
                return False
    return True


@njit(cache=True)
def _star_faces(v, start, count, refs, faces, falive, out):
    """Alive faces incident to v (written into out); returns how many."""
    n = 0
    for i in range(start[v], start[v] + count[v]):
        f = refs[i]
        if falive[f] and (faces[f, 0] == v or faces[f, 1] == v or faces[f, 2] == v):
            out[n] = f
            n += 1
    return n


@njit(cache=True)
def _evaluate(u, w, mesh, stars, scratch, rules):
    """Cost and placement of collapsing edge (u, w).

    Returns (cost, n_shared_faces) with the placement in out[0:2]; cost is +inf when the collapse is not
    allowed (not an edge, both ends fixed, leaves a side, breaks the link condition, or — when `safe` —
    every candidate placement inverts or degenerates a face of the one-ring). Without `fallback` only the
    quadric's optimum is a candidate (libigl's qslim), and a singular quadric makes the edge +inf."""
    P, faces, falive, valive, K, side, fixed = mesh
    start, count, refs = stars
    mark, tag, out = scratch
    W, H, safe, amin2, min_angle, fallback = rules
    inf = np.inf
    if not (valive[u] and valive[w]) or u == w:
        return inf, 0
    if fixed[u] and fixed[w]:
        return inf, 0
    su, sw = side[u], side[w]
    fu = np.empty(count[u], np.int64)
    fw = np.empty(count[w], np.int64)
    nu = _star_faces(u, start, count, refs, faces, falive, fu)
    nw = _star_faces(w, start, count, refs, faces, falive, fw)
    # faces on the edge, and the link condition |N(u) ∩ N(w)| == faces on the edge
    nshared = 0
    for a in range(nu):
        f = fu[a]
        if faces[f, 0] == w or faces[f, 1] == w or faces[f, 2] == w:
            nshared += 1
    if nshared == 0:
        return inf, 0
    tag[0] += 2
    t1, t2 = tag[0], tag[0] + 1
    for a in range(nu):
        f = fu[a]
        for k in range(3):
            mark[faces[f, k]] = t1
    common = 0
    for a in range(nw):
        f = fw[a]
        for k in range(3):
            x = faces[f, k]
            if x != u and x != w and mark[x] == t1:
                mark[x] = t2
                common += 1
    if common != nshared:
        return inf, nshared
    # border rules: the merged vertex lies on every side either end lies on
    req = su | sw
    if su != 0 and sw != 0 and nshared != 1:
        return inf, nshared  # a chord between two border vertices: collapsing it pinches the domain
    # candidate placements
    d = K.shape[1] - 1
    Ks = K[u] + K[w]
    free = np.empty(d, np.int64)
    M = np.empty((d, d))
    r = np.empty(d)
    cand = np.empty((4, d))
    ccost = np.full(4, inf)
    ncand = 0
    nattr = d - 2
    if fixed[u] or fixed[w]:
        fv = u if fixed[u] else w
        if (side[fv] & req) != req:
            return inf, nshared  # a locked vertex off the side the other end must stay on
        px, py = P[fv, 0], P[fv, 1]
        z = cand[0]
        z[0], z[1] = px, py
        for a in range(nattr):
            free[a] = 2 + a
        ok, c = _minimize(Ks, z, free, nattr, M, r)
        if not ok:
            for a in range(nattr):
                z[2 + a] = 0.0
            c = _cost(Ks, z)
        ccost[0] = c
        ncand = 1
    else:
        nbits = (req & 1) + ((req >> 1) & 1) + ((req >> 2) & 1) + ((req >> 3) & 1)
        if nbits >= 2:
            return inf, nshared
        # which coordinate a side pins, and to what
        pin, pinval = -1, 0.0
        if req == 1:
            pin, pinval = 0, 0.0
        elif req == 2:
            pin, pinval = 1, 0.0
        elif req == 4:
            pin, pinval = 0, W
        elif req == 8:
            pin, pinval = 1, H
        # 0: optimum of the summed quadric; 1, 2, 3: u, w, midpoint (projected onto the side)
        for ci in range(4):
            z = cand[ci]
            for j in range(d):
                z[j] = 0.0
            if ci == 1:
                z[0], z[1] = P[u, 0], P[u, 1]
            elif ci == 2:
                z[0], z[1] = P[w, 0], P[w, 1]
            elif ci == 3:
                z[0], z[1] = 0.5 * (P[u, 0] + P[w, 0]), 0.5 * (P[u, 1] + P[w, 1])
            else:
                z[0], z[1] = 0.5 * (P[u, 0] + P[w, 0]), 0.5 * (P[u, 1] + P[w, 1])
            if pin >= 0:
                z[pin] = pinval
            nf = 0
            if ci == 0:
                for j in range(2):
                    if j != pin:
                        free[nf] = j
                        nf += 1
            for a in range(nattr):
                free[nf] = 2 + a
                nf += 1
            ok, c = _minimize(Ks, z, free, nf, M, r)
            if ok:
                ccost[ci] = c
            elif ci > 0:
                ccost[ci] = _cost(Ks, z)
            if ci == 0:
                # the optimum is the cheapest placement: take it when it passes, skip the fallbacks
                if ok and (not safe or _passes(z[0], z[1], u, w, fu, nu, fw, nw, P, faces, amin2, min_angle)):
                    out[0], out[1] = z[0], z[1]
                    return max(c, 0.0) + _tie(P, u, w), nshared
                ccost[0] = inf  # singular or fails a check
                if not fallback:
                    return inf, nshared
        ncand = 4
    # take the cheapest candidate that passes the checks
    order = np.argsort(ccost[:ncand])
    for oi in range(ncand):
        ci = order[oi]
        c = ccost[ci]
        if c == inf:
            break
        px, py = cand[ci, 0], cand[ci, 1]
        if not safe or _passes(px, py, u, w, fu, nu, fw, nw, P, faces, amin2, min_angle):
            out[0], out[1] = px, py
            return max(c, 0.0) + _tie(P, u, w), nshared
    return inf, nshared


@njit(cache=True, inline="always")
def _tie(P, u, w):
    # a cost too small to reorder real errors, which breaks exact ties (a flat image's quadrics are all
    # zero) by edge length: without it the lowest-index vertex wins every tie, gathers a huge star and every
    # collapse re-evaluates all of it (31 s instead of 0.3 s for a solid 155x99 image)
    dx, dy = P[u, 0] - P[w, 0], P[u, 1] - P[w, 1]
    return 1e-9 * (dx * dx + dy * dy)


@njit(cache=True)
def _compact(start, count, refs, faces, falive, valive):
    """Rebuild the star pool from the alive faces (when it has run full)."""
    V = start.shape[0]
    count[:] = 0
    for f in range(faces.shape[0]):
        if falive[f]:
            for k in range(3):
                count[faces[f, k]] += 1
    s = 0
    for v in range(V):
        start[v] = s
        s += count[v]
    fill = np.zeros(V, np.int64)
    for f in range(faces.shape[0]):
        if falive[f]:
            for k in range(3):
                v = faces[f, k]
                refs[start[v] + fill[v]] = f
                fill[v] += 1
    return s


@njit(cache=True)
def _push_vertex_edges(heap, v, mesh, stars, scratch, rules, version, only_upper):
    """Evaluate and push every edge (v, n) around v (only n > v when `only_upper`)."""
    faces, falive = mesh[1], mesh[2]
    start, count, refs = stars
    mark, tag = scratch[0], scratch[1]
    nbr = np.empty(3 * count[v], np.int64)
    nn = 0
    tag[0] += 2
    t = tag[0]
    for i in range(start[v], start[v] + count[v]):
        f = refs[i]
        if not falive[f]:
            continue
        if not (faces[f, 0] == v or faces[f, 1] == v or faces[f, 2] == v):
            continue
        for k in range(3):
            x = faces[f, k]
            if x != v and mark[x] != t:
                mark[x] = t
                nbr[nn] = x
                nn += 1
    pushed = 0
    for a in range(nn):
        x = nbr[a]
        if only_upper and x < v:
            continue
        c, ns = _evaluate(v, x, mesh, stars, scratch, rules)
        if c < np.inf:
            heapq.heappush(heap, (c, v, x, version[v], version[x]))
            pushed += 1
    return pushed


@njit(cache=True)
def collapse_to(
    P, faces, K, side, fixed, valive, falive, target, W, H, safe, amin2, min_angle, eps2, fallback
):
    """Collapse edges of the mesh (P, faces) in order of quadric cost until exactly `target` faces remain.

    `amin2` is twice the smallest face area a collapse may create, `min_angle` the smallest angle (radians,
    0 = off); when no collapse passes them, both are relaxed once (to twice the area `eps2`, no angle).
    Mutates P, faces, K, side, fixed and the alive flags `valive`, `falive` (so a second call continues
    where the first stopped). Returns (status, number of collapses, relaxed)."""
    V = P.shape[0]
    F = faces.shape[0]
    count = np.zeros(V, np.int64)
    start = np.zeros(V, np.int64)
    cap = 6 * F + 64
    refs = np.empty(cap, np.int64)
    used = _compact(start, count, refs, faces, falive, valive)
    version = np.zeros(V, np.int64)
    mark = np.zeros(V, np.int64)
    tag = np.zeros(1, np.int64)
    out = np.zeros(2)
    # the kernel's arguments, bundled: the mesh arrays, the star pool, scratch space, the collapse rules
    mesh = (P, faces, falive, valive, K, side, fixed)
    stars = (start, count, refs)
    scratch = (mark, tag, out)
    rules = (float(W), float(H), safe, float(amin2), float(min_angle), fallback)
    heap = [(0.0, 0, 0, 0, 0)]
    heap.pop()
    nalive = 0
    for f in range(F):
        if falive[f]:
            nalive += 1
    # removable border vertices: F ≡ (border vertices) mod 2, so an odd number of faces left to remove
    # needs one of them; never spend the last one while that is the case
    nside = 0
    for v in range(V):
        if valive[v] and side[v] != 0 and not fixed[v]:
            nside += 1
    ncoll = 0
    relaxed = False
    need_rebuild = True
    progressed = True
    while nalive > target:
        if need_rebuild:
            if not progressed:
                # a full rebuild found nothing to collapse: drop the quality thresholds once, then give up
                if rules[4] > 0.0 or rules[3] > eps2:
                    rules = (float(W), float(H), safe, float(eps2), 0.0, fallback)
                    relaxed = True
                else:
                    return STUCK, ncoll, relaxed
            heap = [(0.0, 0, 0, 0, 0)]
            heap.pop()
            for v in range(V):
                if valive[v]:
                    _push_vertex_edges(heap, v, mesh, stars, scratch, rules, version, True)
            need_rebuild = False
            progressed = False
        if len(heap) == 0:
            need_rebuild = True
            continue
        c0, u, w, vu, vw = heapq.heappop(heap)
        if not (valive[u] and valive[w]) or version[u] != vu or version[w] != vw:
            continue  # stale: an end changed since this entry was pushed
        c, ns = _evaluate(u, w, mesh, stars, scratch, rules)
        if c == np.inf:
            continue  # no longer allowed (a neighbour moved); it comes back when an end changes
        if c > c0 * (1.0 + 1e-9) + 1e-300:
            heapq.heappush(heap, (c, u, w, vu, vw))
            continue
        if nalive - ns < target:
            continue  # one face to go: only a border collapse (one face) fits
        if ns == 1 and nside == 1 and (nalive - 1 - target) % 2 == 1:
            continue  # the last removable border vertex must stay for the final, odd step
        # survivor: the fixed end, else a border end, else the lower index
        if fixed[w] or (not fixed[u] and side[w] != 0 and side[u] == 0):
            s, g = w, u
        elif fixed[u] or side[u] != 0:
            s, g = u, w
        else:
            s, g = (u, w) if u < w else (w, u)
        px, py = out[0], out[1]
        # rewrite the stars: faces with both ends die, the rest of g's faces take s
        need = count[u] + count[w]
        if used + need > cap:
            used = _compact(start, count, refs, faces, falive, valive)
        new_start = used
        n = 0
        for e in range(2):
            v = g if e == 0 else s
            for i in range(start[v], start[v] + count[v]):
                f = refs[i]
                if not falive[f]:
                    continue
                hs = faces[f, 0] == s or faces[f, 1] == s or faces[f, 2] == s
                hg = faces[f, 0] == g or faces[f, 1] == g or faces[f, 2] == g
                if not (hs or hg):
                    continue
                if hs and hg:
                    falive[f] = False
                    nalive -= 1
                    continue
                if hg:
                    for k in range(3):
                        if faces[f, k] == g:
                            faces[f, k] = s
                refs[used + n] = f
                n += 1
        start[s] = new_start
        count[s] = n
        used += n
        count[g] = 0
        valive[g] = False
        P[s, 0], P[s, 1] = px, py
        for i in range(K.shape[1]):
            for j in range(K.shape[2]):
                K[s, i, j] += K[g, i, j]
        if ns == 1:
            nside -= 1  # a border collapse removes one border vertex
        side[s] = side[s] | side[g]
        fixed[s] = fixed[s] or fixed[g]
        version[s] += 1
        ncoll += 1
        progressed = True
        _push_vertex_edges(heap, s, mesh, stars, scratch, rules, version, False)
        # the ring edges (x, y) of faces (s, x, y): the merge changed their link condition (and, in safe
        # mode, their one-ring geometry), so an edge dropped earlier as not allowed may be allowed now
        for i in range(start[s], start[s] + count[s]):
            f = refs[i]
            for k in range(3):
                if faces[f, k] == s:
                    x, y = faces[f, (k + 1) % 3], faces[f, (k + 2) % 3]
                    c, _ = _evaluate(x, y, mesh, stars, scratch, rules)
                    if c < np.inf:
                        heapq.heappush(heap, (c, x, y, version[x], version[y]))
    return OK, ncoll, relaxed
