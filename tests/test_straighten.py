"""Straighter outlines: two-color boundary wobbles moved onto their chords (lowpoly.optimize.straighten)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly.mesh import Mesh
from lowpoly.optimize.straighten import straighten
from lowpoly.triangulate import delaunay

from .test_polish import random_colored_mesh, under, with_and_without


def color_areas(mesh, n=3):
    return np.bincount(mesh.palette_index, weights=mesh.areas, minlength=n)


def n_colors_around(mesh):
    """(V,) how many colors each vertex's faces have."""
    out = np.zeros(mesh.n_vertices, int)
    for v in range(mesh.n_vertices):
        out[v] = len(np.unique(mesh.palette_index[(mesh.faces == v).any(axis=1)]))
    return out


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**16), n=st.integers(3, 60), n_colors=st.integers(1, 3))
def test_only_two_color_boundary_vertices_move_and_the_guarantees_hold(seed, n, n_colors):
    mesh = random_colored_mesh(seed, n, n_colors)
    out = straighten(mesh)
    out.validate(min_area=float(mesh.areas.min()) * (1 - 1e-9))
    assert np.array_equal(out.faces, mesh.faces) and np.array_equal(out.colors, mesh.colors)
    moved = np.any(out.vertices != mesh.vertices, axis=1)
    assert moved.sum() == out.meta["straighten"]["moves"]
    assert (n_colors_around(mesh)[moved] == 2).all()
    on_border = np.isin(mesh.vertices, [0.0, 64.0]).any(axis=1)
    assert not moved[on_border].any()
    assert under(out) <= under(mesh)
    assert np.degrees(out.angles.min()) >= min(10.0, np.degrees(mesh.angles.min())) - 1e-6
    # each move gives its triangle from one color to the other
    change = np.abs(color_areas(out) - color_areas(mesh)).sum()
    assert change <= 2 * out.meta["straighten"]["changed_px2"] + 1e-6


def two_colors_along(line):
    """A 40×40 mesh over the points of `line` (x near 20, y from 0 to 40) and a few far ones; faces left of
    the line dark, right of it light."""
    v = np.vstack([line, [[0, 0], [0, 40], [40, 0], [40, 40], [6, 20], [34, 20], [6, 5], [34, 35]]])
    m = Mesh(v, delaunay(v), 40, 40)
    idx = (m.centroids[:, 0] > np.interp(m.centroids[:, 1], line[:, 1], line[:, 0])).astype(int)
    return m.replace(colors=np.array([[0.1] * 3, [0.9] * 3])[idx], palette_index=idx)


def test_a_wobbly_boundary_comes_out_straighter():
    ys = np.linspace(0, 40, 9)
    line = np.stack([20 + 0.8 * (-1) ** np.arange(9) * (ys % 40 > 0), ys], 1)  # ±0.8 px, ends on the border
    m = two_colors_along(line)
    m.validate()
    out = straighten(m)
    inner = slice(1, 8)
    assert out.meta["straighten"]["moves"] > 0
    before, after = (np.abs(x.vertices[inner, 0] - 20) for x in (m, out))
    assert (after <= before + 1e-12).all() and after.mean() < 0.75 * before.mean()  # some stay: angle floors


def test_a_corner_stays():
    ys = np.array([0, 10, 20, 30, 40.0])
    line = np.stack([[20, 20, 27, 20, 20], ys], 1)  # a 7 px tip over a 20 px chord: a corner, not a wobble
    m = two_colors_along(line)
    m.validate()
    assert np.array_equal(straighten(m).vertices[2], [27.0, 20.0])


@pytest.mark.parametrize("method", ["alps", "fast"])
def test_art_methods_end_with_straighter_outlines(method, monkeypatch):
    """`alps`' argmax result and `fast`'s are straightened before the polish: the same run without it has
    other vertices."""
    import lowpoly.methods.fast as fast
    import lowpoly.optimize.straighten as module

    out, plain = with_and_without(monkeypatch, fast if method == "fast" else module, "straighten", method)
    out.validate()
    assert out.n_faces == plain.n_faces == 96
    assert out.meta["straighten"]["moves"] > 0 and "straighten" not in plain.meta
    assert not np.array_equal(out.vertices, plain.vertices)
