"""Tests for lowpoly.simplify: exact face counts, validity, corners/border/locked vertices, plain GH98."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly import geometry
from lowpoly.errors import InputError
from lowpoly.mesh import Mesh
from lowpoly.simplify import SimplifyError, simplify, vertex_quadrics
from lowpoly.simplify.quadrics import face_attribute_quadrics, vertex_attribute_quadrics
from lowpoly.triangulate import delaunay


def random_mesh(n_inner: int, n_border: int, seed: int, w: float = 64.0, h: float = 48.0) -> Mesh:
    rng = np.random.default_rng(seed)
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], float)
    per = max(n_border // 4, 0)
    sides = [
        np.stack([rng.uniform(1, w - 1, per), np.zeros(per)], 1),
        np.stack([np.full(per, w), rng.uniform(1, h - 1, per)], 1),
        np.stack([rng.uniform(1, w - 1, per), np.full(per, h)], 1),
        np.stack([np.zeros(per), rng.uniform(1, h - 1, per)], 1),
    ]
    inner = rng.uniform([0.5, 0.5], [w - 0.5, h - 0.5], (n_inner, 2))
    pts = np.concatenate([corners, *sides, inner])
    pts = np.unique(np.round(pts, 6), axis=0)
    f = delaunay(pts)
    return Mesh(pts, f, w, h, colors=rng.random((len(f), 3)))


def side_mask(v, w, h):
    return geometry.border_sides(v, w, h, 1e-9)


def grid_mesh(n: int, m: int, seed: int = 0) -> Mesh:
    xs, ys = np.meshgrid(np.arange(n + 1, dtype=float), np.arange(m + 1, dtype=float))
    v = np.stack([xs.ravel(), ys.ravel()], 1)
    i = np.arange(n)[None, :] + (n + 1) * np.arange(m)[:, None]
    a, b, c, d = i.ravel(), i.ravel() + 1, i.ravel() + n + 2, i.ravel() + n + 1
    f = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return Mesh(v, f, n, m, colors=np.random.default_rng(seed).random((len(f), 3)))


# -- exact counts and validity -------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(n_inner=st.integers(5, 120), n_border=st.integers(0, 24), seed=st.integers(0, 10_000),
       frac=st.floats(0.0, 1.0))
def test_hits_exact_count_and_stays_valid(n_inner, n_border, seed, frac):
    m = random_mesh(n_inner, n_border, seed)
    m.validate()
    target = int(round(2 + frac * (m.n_faces - 2)))
    if len(m.boundary_vertices) == 4 and (m.n_faces - target) % 2:
        with pytest.raises(SimplifyError, match="border collapse removes 1"):
            simplify(m, target)  # only corners on the border: the face count's parity cannot change
        target -= 1
    s = simplify(m, target)
    assert s.n_faces == target
    s.validate()
    # border vertices stay on the border (a side pins one coordinate) and corners stay
    corners = np.array([[0, 0], [m.width, 0], [m.width, m.height], [0, m.height]])
    for c in corners:
        assert np.any(np.all(s.vertices == c, axis=1))


@pytest.mark.parametrize("target", [512, 511, 300, 101, 10, 3, 2])
def test_many_targets_on_a_larger_mesh(target):
    m = random_mesh(1200, 60, seed=3, w=256, h=256)
    s = simplify(m, target)
    assert s.n_faces == target
    s.validate()


def test_pixel_grid_exact_and_valid():
    m = grid_mesh(24, 16)
    for target in (500, 333, 64, 7):
        s = simplify(m, target)
        assert s.n_faces == target
        s.validate()


def test_colors_are_carried_from_surviving_faces():
    m = random_mesh(200, 12, seed=5)
    s, vidx, fidx = simplify(m, 120, return_maps=True)
    assert np.array_equal(s.colors, m.colors[fidx])
    assert len(vidx) == s.n_vertices and len(np.unique(fidx)) == 120


# -- constraints -------------------------------------------------------------------------------------


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), safe=st.booleans())
def test_border_vertices_stay_on_their_side(seed, safe):
    m = random_mesh(150, 20, seed)
    s, vidx, _ = simplify(m, 61, safe=safe, return_maps=True)
    old = vidx >= 0  # -1: a vertex the final border split added
    vidx = vidx[old]
    before = side_mask(m.vertices, m.width, m.height)[vidx]
    after = side_mask(s.vertices[old], s.width, s.height)
    # a surviving border vertex keeps every side it was on
    assert np.all(after[before])
    # border vertices moved only along their side
    moved = s.vertices[old] - m.vertices[vidx]
    assert np.all(moved[before[:, 0] | before[:, 2], 0] == 0)
    assert np.all(moved[before[:, 1] | before[:, 3], 1] == 0)


def test_locked_vertices_stay_and_are_never_removed():
    m = random_mesh(300, 16, seed=11)
    rng = np.random.default_rng(0)
    locked = np.zeros(m.n_vertices, bool)
    locked[rng.choice(m.n_vertices, 25, replace=False)] = True
    s, vidx, _ = simplify(m, 100, locked=locked, return_maps=True)
    s.validate()
    assert set(np.flatnonzero(locked)) <= set(vidx.tolist())
    kept = np.isin(vidx, np.flatnonzero(locked))
    assert np.array_equal(s.vertices[kept], m.vertices[vidx[kept]])


def test_impossible_targets_raise_clear_errors():
    m = random_mesh(40, 8, seed=2)
    with pytest.raises(SimplifyError, match="ask for 2 to"):
        simplify(m, m.n_faces + 1)
    with pytest.raises(SimplifyError):
        simplify(m, 1)
    locked = np.ones(m.n_vertices, bool)
    with pytest.raises(SimplifyError, match="no allowed collapse"):
        simplify(m, m.n_faces - 2, locked=locked)
    with pytest.raises(InputError, match="weights"):
        simplify(m, 10, weights=np.zeros(m.n_vertices))


def test_min_angle_and_min_area_thresholds():
    # a grid has no angle under 45°, so no collapse may create one under the threshold; its faces have
    # 0.5 px², so a collapse may create faces under min_area only down to that (never worse than before)
    g = grid_mesh(24, 24, seed=3)
    s = simplify(g, 200, min_angle=20.0, min_area=2.0)
    s.validate()
    assert s.n_faces == 200 and not s.meta["simplify"]["relaxed"]
    assert np.degrees(s.angles.min()) >= 20.0 - 1e-9
    assert s.areas.min() >= 0.5 - 1e-9
    plain = simplify(g, 200)
    assert np.degrees(plain.angles.min()) < 20.0  # the threshold did something
    assert np.mean(s.areas < 2.0) < np.mean(plain.areas < 2.0)


def test_min_angle_also_collapses_slivers_already_there():
    # a Delaunay mesh has slivers; a collapse may not make the worst angle of its one-ring worse, so the
    # threshold removes them instead of freezing them in place
    m = random_mesh(600, 30, seed=4, w=128, h=128)
    s = simplify(m, 200, min_angle=15.0)
    s.validate()
    before = np.degrees(m.angles.min(axis=1))
    after = np.degrees(s.angles.min(axis=1))
    assert (after < 10).mean() < (before < 10).mean()
    assert after.min() >= before.min()


# -- the quadrics ------------------------------------------------------------------------------------------


def test_face_attribute_quadric_is_area_weighted_color_error():
    m = random_mesh(30, 4, seed=1)
    K = face_attribute_quadrics(m.vertices, m.faces, m.colors)
    rng = np.random.default_rng(0)
    for v in rng.choice(m.n_vertices, 5, replace=False):
        z = np.concatenate([rng.uniform(0, 40, 2), rng.random(3), [1.0]])
        star = np.flatnonzero((m.faces == v).any(axis=1))
        expect = (m.areas[star] * ((z[2:5] - m.colors[star]) ** 2).sum(axis=1)).sum()
        assert np.isclose(z @ K[v] @ z, expect)


def test_vertex_attribute_quadric_vanishes_on_the_triangle_plane():
    rng = np.random.default_rng(2)
    v = np.array([[0, 0], [5, 1], [1, 4]], float)
    a = rng.random((3, 3))
    K = vertex_attribute_quadrics(v, np.array([[0, 1, 2]]), a)[0]
    pts = np.concatenate([v, a], 1)
    for _ in range(4):
        bary = rng.dirichlet([1, 1, 1])
        z = np.concatenate([bary @ pts, [1.0]])
        assert abs(z @ K @ z) < 1e-9
    z = np.concatenate([pts[0] + np.array([0, 0, 0.1, 0, 0]), [1.0]])
    assert z @ K @ z > 0


def test_weights_scale_the_quadrics():
    m = random_mesh(30, 4, seed=1)
    w = np.linspace(1, 3, m.n_vertices)
    assert np.allclose(vertex_quadrics(m, weights=w), vertex_quadrics(m) * w[:, None, None])


def test_heavy_weights_keep_detail():
    m = random_mesh(600, 20, seed=9, w=128, h=128)
    left = m.vertices[:, 0] < 64
    w = np.where(left, 50.0, 1.0)
    s = simplify(m, 200, weights=w)
    assert (s.centroids[:, 0] < 64).sum() > (s.centroids[:, 0] >= 64).sum()


# -- plain GH98 ---------------------------------------------------------------------------------------------


def _reference_gh98(mesh: Mesh, target: int, line_weight: float = 1e-3):
    """Brute-force plain GH98: every step, evaluate every edge from scratch and collapse the cheapest.

    Independent of the kernel's heap and star bookkeeping; shares only the quadric construction."""
    K = vertex_quadrics(mesh, line_weight=line_weight)
    P = mesh.vertices.copy()
    F = [tuple(f) for f in mesh.faces]
    W, H = mesh.width, mesh.height
    s = geometry.border_sides(P, W, H, 1e-9)
    side = {i: set(np.flatnonzero(s[i])) for i in range(len(P))}
    fixed = {i for i in range(len(P)) if len(side[i]) >= 2}
    alive = list(range(len(F)))

    def placement(u, w):
        Ks = K[u] + K[w]
        req = side[u] | side[w]
        if u in fixed or w in fixed:
            fv = u if u in fixed else w
            if not req <= side[fv]:
                return None
            pos_free, base = [], P[fv].copy()
        else:
            if len(req) >= 2:
                return None
            pin = {0: (0, 0.0), 1: (1, 0.0), 2: (0, W), 3: (1, H)}.get(next(iter(req))) if req else None
            base = (P[u] + P[w]) / 2
            pos_free = [0, 1]
            if pin:
                base[pin[0]] = pin[1]
                pos_free.remove(pin[0])
        d = Ks.shape[0] - 1
        free = pos_free + list(range(2, d))
        z = np.zeros(d + 1)
        z[:2], z[d] = base, 1.0
        fixedc = [i for i in range(d + 1) if i not in free]
        sol = np.linalg.solve(Ks[np.ix_(free, free)], -Ks[np.ix_(free, fixedc)] @ z[fixedc])
        z[free] = sol
        return z @ Ks @ z, z[:2]

    while len(alive) > target:
        edges = {}
        for fi in alive:
            f = F[fi]
            for k in range(3):
                a, b = f[k], f[(k + 1) % 3]
                edges.setdefault((min(a, b), max(a, b)), []).append(fi)
        best = None
        for (a, b), fs in edges.items():
            if len(alive) - len(fs) < target:
                continue
            free_border = sum(1 for v in {x for fi in alive for x in F[fi]} if side[v] and v not in fixed)
            if len(fs) == 1 and free_border == 1 and (len(alive) - 1 - target) % 2:
                continue  # keep the last free border vertex for the final odd step
            if side[a] and side[b] and len(fs) != 1:
                continue
            if a in fixed and b in fixed:
                continue
            na = {x for fi in alive if a in F[fi] for x in F[fi]} - {a, b}
            nb = {x for fi in alive if b in F[fi] for x in F[fi]} - {a, b}
            if len(na & nb) != len(fs):
                continue
            p = placement(a, b)
            if p is None:
                continue
            if best is None or p[0] < best[0]:
                best = (p[0], a, b, p[1], fs)
        assert best is not None
        _, a, b, pos, fs = best
        keep, gone = (b, a) if (b in fixed or (a not in fixed and side[b] and not side[a])) else (a, b)
        P[keep] = pos
        K[keep] = K[keep] + K[gone]
        side[keep] |= side[gone]
        if gone in fixed:
            fixed.add(keep)
        alive = [fi for fi in alive if fi not in fs]
        for fi in alive:
            if gone in F[fi]:
                F[fi] = tuple(keep if x == gone else x for x in F[fi])
    return sorted(tuple(np.round(P[list(F[fi])], 6).ravel()) for fi in alive)


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 14, 21])
def test_unsafe_mode_is_plain_greedy_gh98(seed):
    m = random_mesh(25, 8, seed)
    target = m.n_faces // 3
    s = simplify(m, target, safe=False)
    got = sorted(tuple(np.round(s.vertices[f], 6).ravel()) for f in s.faces)
    assert got == _reference_gh98(m, target)


def test_unsafe_mode_can_fold_where_safe_mode_does_not():
    # plain GH98 on a noisy pixel grid flips triangles (the baseline's overlaps); the safe mode never does
    folded = 0
    for seed in range(4):
        m = grid_mesh(20, 20, seed)
        bad = simplify(m, 60, safe=False)
        folded += int((bad.areas <= 0).sum() > 0 or not bad.is_valid())
        simplify(m, 60).validate()
    assert folded > 0


@pytest.mark.parametrize("k", [1, 8])
def test_any_attribute_dimension_and_the_image_data_term(k):
    m = random_mesh(200, 12, seed=7)
    a = np.random.default_rng(0).random((m.n_faces, k))
    s = simplify(m, 99, attributes=a)
    assert s.n_faces == 99
    s.validate()
    img = np.random.default_rng(1).random((24, 32, 3))
    t = simplify(m, 98, image=img)
    assert t.n_faces == 98
    t.validate()
    with pytest.raises(InputError, match="attributes"):
        simplify(m, 50, attributes=a[:-1])
