"""Fairer triangles at the same face count (lowpoly.optimize.rebalance)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly.mesh import Mesh
from lowpoly.optimize.polish import polish
from lowpoly.optimize.rebalance import rebalance
from lowpoly.triangulate import delaunay

from .test_polish import picture, random_colored_mesh, under, with_and_without


def color_areas(mesh, n=3):
    return np.bincount(mesh.palette_index, weights=mesh.areas, minlength=n)


def check_guarantees(out, mesh):
    """What every rebalanced mesh keeps: a valid tiling, the face and vertex counts, its colors, the area
    floor, no more angles under 10°, no smaller smallest angle than min(10°, before), and more fairness."""
    out.validate(min_area=float(mesh.areas.min()) * (1 - 1e-9))
    assert out.n_faces == mesh.n_faces and out.n_vertices == mesh.n_vertices
    pairs = lambda m: set(zip(map(tuple, m.colors), m.palette_index, strict=True))  # noqa: E731
    assert pairs(out) <= pairs(mesh)  # each face keeps a color and index some face had
    assert under(out) <= under(mesh)
    assert np.degrees(out.angles.min()) >= min(10.0, np.degrees(mesh.angles.min())) - 1e-6
    assert out.fairness.sum() >= mesh.fairness.sum() - 1e-9


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**16), n=st.integers(3, 60), n_colors=st.integers(1, 3))
def test_without_a_budget_not_a_pixel_changes(seed, n, n_colors):
    mesh = polish(random_colored_mesh(seed, n, n_colors))
    out = rebalance(mesh, budget=0.0, target=1.0)
    check_guarantees(out, mesh)
    assert out.meta["rebalance"]["cut_px2"] == 0.0
    assert np.array_equal(picture(out), picture(mesh))
    assert np.allclose(color_areas(out), color_areas(mesh))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**16), n=st.integers(10, 60), budget=st.floats(0.01, 0.5))
def test_with_a_budget_the_picture_changes_by_the_cuts_only(seed, n, budget):
    mesh = polish(random_colored_mesh(seed, n, 2))
    out = rebalance(mesh, budget=budget, target=1.0)
    check_guarantees(out, mesh)
    info = out.meta["rebalance"]
    assert info["largest_cut_px2"] <= budget * mesh.areas.mean() * (1 + 1e-9)
    # each cut moves its triangle from one color to the other
    assert np.abs(color_areas(out) - color_areas(mesh)).sum() <= 2 * info["cut_px2"] + 1e-6


def test_it_stops_at_the_target():
    mesh = polish(random_colored_mesh(5, 50, 2))
    assert mesh.fairness.mean() < 0.9
    out = rebalance(mesh, target=0.88)
    assert out.fairness.mean() >= 0.88 and out.meta["rebalance"]["pairs"] > 0
    assert rebalance(mesh, target=0.85).meta["rebalance"]["pairs"] < out.meta["rebalance"]["pairs"]
    again = rebalance(out, target=0.88)  # already there: nothing to do
    assert again.meta["rebalance"]["pairs"] == 0 and np.array_equal(again.vertices, out.vertices)


def test_a_finely_cut_straight_boundary_loses_its_needles_without_a_pixel_change():
    """Two colors meeting on the line x = 20, cut into 20 short pieces with few vertices elsewhere: the
    Delaunay faces on the line are needles. Vertices on the straight line collapse along it for free."""
    line = np.stack([np.full(21, 20.0), np.linspace(0, 40, 21)], 1)
    v = np.vstack([line, [[0, 0], [0, 40], [40, 0], [40, 40], [6, 20], [34, 20]]])
    m = Mesh(v, delaunay(v), 40, 40)
    idx = (m.centroids[:, 0] > 20).astype(int)
    m = m.replace(colors=np.array([[0.1, 0.1, 0.1], [0.9, 0.9, 0.9]])[idx], palette_index=idx)
    m.validate()
    out = rebalance(m, budget=0.0, target=1.0)
    check_guarantees(out, m)
    assert np.array_equal(picture(out), picture(m))
    assert out.fairness.mean() > m.fairness.mean() + 0.1


def test_alps_ends_rebalanced_and_changes_the_picture_by_its_cuts_only(monkeypatch):
    """`alps`' argmax result is rebalanced after the polish: fairer, the same face count, and its color areas
    differ from the polished result's by no more than the cuts."""
    import lowpoly.optimize.rebalance as module

    out, polished = with_and_without(monkeypatch, module, "rebalance")
    out.validate()
    assert out.n_faces == polished.n_faces == 96
    info = out.meta["rebalance"]
    assert info["pairs"] > 0 and info["largest_cut_px2"] <= module.BUDGET * 96 * 96 / 96
    assert out.fairness.mean() > polished.fairness.mean()
    areas = lambda m: np.bincount(m.palette_index, weights=m.areas, minlength=len(m.palette.colors))  # noqa: E731
    assert np.abs(areas(out) - areas(polished)).sum() <= 2 * info["cut_px2"] + 1e-6
