"""Structural modes: Eulerian grid, exact mirror, fixed circle; and the optimizer's schedule."""

import numpy as np
import pytest

from lowpoly.errors import InputError
from lowpoly.mesh import Mesh
from lowpoly.optimize.modes import circle_mesh, grid_mesh, grid_shape, mirror, vertex_degrees
from lowpoly.optimize.optimizer import schedule
from lowpoly.sampling import border_points
from lowpoly.triangulate import delaunay


def _odd(m):
    return np.flatnonzero(vertex_degrees(m.faces, m.n_vertices) % 2)


@pytest.mark.parametrize("w,h,f", [(64, 64, 512), (90, 40, 48), (30, 70, 2)])
def test_grid_is_valid_exact_and_eulerian(w, h, f):
    m = grid_mesh(w, h, f).validate()
    assert m.n_faces == f
    odd = _odd(m)
    assert len(odd) == 2  # an Euler trail exists
    corners = {(0.0, 0.0), (float(w), 0.0), (0.0, float(h)), (float(w), float(h))}
    assert {tuple(p) for p in m.vertices[odd].tolist()} <= corners


def test_grid_shape_follows_the_aspect_and_rejects_odd_counts():
    assert grid_shape(512, 512, 512) == (16, 16)
    nx, ny = grid_shape(200, 100, 400)
    assert 2 * nx * ny == 400 and nx > ny
    with pytest.raises(InputError):
        grid_shape(10, 10, 7)


def test_mirror_is_exact():
    rng = np.random.default_rng(0)
    pts = np.concatenate([border_points(20, 40, 12), rng.uniform(1, 19, (15, 2))])
    half = Mesh(pts, delaunay(pts), 20, 40)
    half = half.replace(colors=rng.random((half.n_faces, 3)))
    full = mirror(half).validate()
    assert full.width == 40 and full.n_faces == 2 * half.n_faces
    # every vertex has its mirror image, and every face its mirrored twin with the same color
    keys = {tuple(np.round(v, 12)) for v in full.vertices}
    assert all((round(40 - x, 12), round(y, 12)) in keys for x, y in full.vertices)
    F = half.n_faces
    a = full.vertices[full.faces[:F]]
    b = full.vertices[full.faces[F:]][:, [0, 2, 1]]
    assert np.array_equal(b[..., 0], 40 - a[..., 0]) and np.array_equal(a[..., 1], b[..., 1])
    assert np.array_equal(full.colors[:F], full.colors[F:])
    axis = half.vertices[:, 0] == 20
    assert full.n_vertices == 2 * half.n_vertices - int(axis.sum())


def test_circle_mesh_has_the_ring_and_exact_faces():
    rng = np.random.default_rng(0)
    m, locked = circle_mesh(128, 128, 300, rng, ring=40)
    m.validate()
    assert m.n_faces == 300
    r = np.hypot(m.vertices[:, 0] - 64, m.vertices[:, 1] - 64)
    ring = np.isclose(r, 0.99 * 64)
    assert ring.sum() == 40 and locked[ring].all()
    assert (~locked).sum() > 0 and (r[~locked] < 0.99 * 64).all()
    with pytest.raises(InputError):
        circle_mesh(128, 128, 60, rng, ring=40)


def test_schedule_ends_at_exactly_the_target():
    plan = schedule(2048, 512, 300, 6)
    assert len(plan) == 6 and plan[max(plan)] == 512
    counts = [plan[k] for k in sorted(plan)]
    assert counts == sorted(counts, reverse=True) and max(plan) < 300 * 0.6
    assert schedule(512, 512, 300, 6) == {}
