"""Fairer triangles that do not change the picture (lowpoly.optimize.polish)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly.mesh import Mesh
from lowpoly.optimize.polish import polish
from lowpoly.render import face_ids
from lowpoly.triangulate import delaunay


def random_colored_mesh(seed, n, n_colors, size=64.0):
    """A Delaunay mesh over random points; faces colored by which band of x their centroid falls in, so
    colors come in regions (with one color, every inner vertex is free)."""
    rng = np.random.default_rng(seed)
    corners = np.array([[0, 0], [size, 0], [size, size], [0, size]])
    sides = np.concatenate(
        [
            np.stack([rng.uniform(1, size - 1, 3), np.zeros(3)], 1),
            np.stack([np.full(3, size), rng.uniform(1, size - 1, 3)], 1),
        ]
    )
    pts = np.concatenate([corners, sides, rng.uniform(1, size - 1, (n, 2))])
    faces = delaunay(pts)
    mesh = Mesh(pts, faces, size, size)
    band = np.minimum((mesh.centroids[:, 0] / size * n_colors).astype(int), n_colors - 1)
    palette = np.array([[0.9, 0.2, 0.1], [0.1, 0.5, 0.9], [0.95, 0.95, 0.9]])[:n_colors]
    return mesh.replace(colors=palette[band], palette_index=band)


def picture(mesh, size=128):
    """Each pixel centre's palette index, as a renderer fills the faces."""
    ids = face_ids(mesh, size, size)
    return np.where(ids >= 0, np.asarray(mesh.palette_index)[np.maximum(ids, 0)], -1)


def under(mesh, degrees=10.0):
    return int((np.degrees(mesh.angles.min(axis=1)) < degrees).sum())


def with_and_without(monkeypatch, module, name, method="alps"):
    """`method` on a small disc on a textured ground, then again with `module.name` (a finishing step)
    replaced by the identity: (with, without)."""
    from lowpoly import stylize

    from .test_plan import disc_on_ground

    img, _ = disc_on_ground(size=96)
    kw = dict(method=method, faces=96, palette="borkfest", seed=2)
    if method == "alps":
        kw.update(steps=30, refine_steps=10)
    out = stylize(img, **kw)
    monkeypatch.setattr(module, name, lambda mesh, **_: mesh)
    return out, stylize(img, **kw)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**16), n=st.integers(3, 60), n_colors=st.integers(1, 3))
def test_polish_keeps_the_picture_and_never_makes_worse_triangles(seed, n, n_colors):
    mesh = random_colored_mesh(seed, n, n_colors)
    out = polish(mesh)
    out.validate(min_area=float(mesh.areas.min()) * (1 - 1e-9))
    assert out.n_faces == mesh.n_faces and out.n_vertices == mesh.n_vertices
    assert np.array_equal(picture(out), picture(mesh))  # not a pixel changed
    assert np.allclose(np.bincount(out.palette_index, weights=out.areas, minlength=3),
                       np.bincount(mesh.palette_index, weights=mesh.areas, minlength=3))  # fmt: skip
    assert out.fairness.sum() >= mesh.fairness.sum() - 1e-9
    assert under(out) <= under(mesh)
    corners = np.isin(mesh.vertices, [0.0, 64.0]).all(axis=1)
    assert np.array_equal(out.vertices[corners], mesh.vertices[corners])
    for axis in (0, 1):  # border vertices stay on their side
        for side in (0.0, 64.0):
            on = np.isclose(mesh.vertices[:, axis], side)
            assert np.allclose(out.vertices[on, axis], side)


def test_one_colored_mesh_gets_clearly_fairer():
    mesh = random_colored_mesh(3, 40, 1)
    assert polish(mesh).fairness.mean() > mesh.fairness.mean() + 0.02


def test_a_vertex_between_two_colors_stays_put():
    v = np.array([[0, 0], [10, 0], [10, 10], [0, 10], [2, 7]], float)
    f = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    two = Mesh(v, f, 10, 10, colors=np.array([[0, 0, 0], [0, 0, 0], [1, 1, 1], [1, 1, 1]], float))
    assert np.array_equal(polish(two).vertices, v)
    one = two.replace(colors=np.zeros((4, 3)))
    assert not np.array_equal(polish(one).vertices, v)


def test_a_thin_pair_of_one_color_flips_and_of_two_colors_does_not():
    v = np.array([[0, 0], [10, 0], [6, 4], [-2, 3]], float) + 3  # a convex quad
    f = np.array([[0, 1, 3], [1, 2, 3]])  # split along its long diagonal 1–3: two thin faces
    one = Mesh(v, f, 16, 10, colors=np.zeros((2, 3)))  # not a tiling: its outline vertices stay put
    flipped = polish(one, min_area=1.0)  # the flip makes a face smaller than the smallest one before
    assert not np.array_equal(np.sort(flipped.faces, axis=1), np.sort(f, axis=1))
    assert flipped.fairness.sum() > one.fairness.sum()
    assert np.array_equal(flipped.vertices, v)
    two = one.replace(colors=np.array([[0, 0, 0], [1, 1, 1]], float))
    assert np.array_equal(polish(two, min_area=1.0).faces, f)


@pytest.mark.parametrize("method", ["alps", "fast"])
def test_art_methods_end_polished_with_the_same_picture(method, monkeypatch):
    """`alps`' argmax result and `fast`'s are polished: the same run without the polish draws the same
    pixels with less fair triangles (alps' rebalancing after the polish, which may change a few, left out)."""
    import lowpoly.optimize.polish as module
    from lowpoly import stylize

    from .test_plan import disc_on_ground

    img, _ = disc_on_ground(size=96)
    kw = dict(method=method, faces=96, palette="borkfest", seed=2)
    if method == "alps":
        kw.update(steps=30, refine_steps=10)
    import lowpoly.methods.fast as fast
    import lowpoly.optimize.rebalance as rebalance

    monkeypatch.setattr(rebalance, "rebalance", lambda mesh, **_: mesh)  # the step that may change pixels
    polished = stylize(img, **kw)
    monkeypatch.setattr(module, "polish", lambda mesh, **_: mesh)  # alps imports it at each call
    monkeypatch.setattr(fast, "polish", lambda mesh, **_: mesh)
    raw = stylize(img, **kw)
    polished.validate()
    assert polished.n_faces == raw.n_faces == 96
    assert np.array_equal(picture(polished, 96), picture(raw, 96))
    assert polished.fairness.mean() > raw.fairness.mean()
