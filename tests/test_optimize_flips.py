"""Delaunay edge flips keep the tiling and the face count and remove non-Delaunay edges."""

import numpy as np

from lowpoly.mesh import Mesh
from lowpoly.optimize.flips import delaunay_flips
from lowpoly.sampling import border_points
from lowpoly.triangulate import delaunay


def test_flips_restore_a_delaunay_triangulation_after_vertices_move():
    rng = np.random.default_rng(0)
    pts = np.concatenate([border_points(50, 50, 20), rng.uniform(2, 48, (40, 2))])
    f = delaunay(pts)
    # scramble: move interior points a little (the connectivity is then no longer Delaunay, still valid)
    moved = pts.copy()
    for _ in range(20):
        trial = moved.copy()
        trial[20:] += rng.normal(0, 0.6, (40, 2))
        if Mesh(trial, f, 50, 50).is_valid():
            moved = trial
    before = Mesh(moved, f, 50, 50).validate()
    after = Mesh(moved, delaunay_flips(moved, f), 50, 50).validate()
    assert after.n_faces == before.n_faces
    assert after.angles.min() >= before.angles.min() - 1e-12
    ref = Mesh(moved, delaunay(moved), 50, 50)
    assert np.isclose(np.sort(after.angles.min(1)).sum(), np.sort(ref.angles.min(1)).sum(), rtol=1e-6)


def test_an_already_delaunay_mesh_is_unchanged():
    rng = np.random.default_rng(1)
    pts = np.concatenate([border_points(30, 20, 14), rng.uniform(1, 19, (15, 2))])
    f = delaunay(pts)
    assert np.array_equal(delaunay_flips(pts, f), f)
