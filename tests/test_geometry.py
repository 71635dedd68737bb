import numpy as np

from lowpoly import geometry
from lowpoly.metrics import mesh_quality, overlaps


def test_equilateral_fairness_is_one():
    h = np.sqrt(3) / 2
    v = np.array([[0, 0], [1, 0], [0.5, h]])
    assert np.isclose(geometry.fairness(v, np.array([[0, 2, 1]]))[0], 1.0)
    assert geometry.fairness(np.array([[0, 0], [1, 0], [2, 1e-9]]), np.array([[0, 1, 2]]))[0] < 1e-8


def test_equilateral_mesh_fairness_and_quality():
    # a strip of equilateral triangles tiles a parallelogram; measure quality on the soup
    h = np.sqrt(3) / 2
    top = np.array([[i + 0.5, h] for i in range(4)])
    bot = np.array([[i, 0.0] for i in range(5)])
    v = np.concatenate([bot, top])
    f = [[i, 5 + i, i + 1] for i in range(4)] + [[i + 1, 5 + i, 6 + i] for i in range(3)]
    fair = geometry.fairness(v, np.array(f))
    np.testing.assert_allclose(fair, 1.0)


def test_known_sliver_counted_in_sa10(grid):
    from lowpoly.mesh import Mesh

    # a 2-face rectangle 20 wide, 1 high: the smallest angle is atan(1/20) = 2.9 degrees
    m = Mesh([[0, 0], [20, 0], [20, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]], 20, 1)
    q = mesh_quality(m)
    assert q["sa10"] == 100.0
    assert np.isclose(q["min_angle"], np.degrees(np.arctan(1 / 20)))
    q2 = mesh_quality(grid)  # 2x2 squares split: 45 degree corners
    assert q2["sa10"] == 0.0 and np.isclose(q2["min_angle"], 45.0)


def test_overlapping_pair_is_caught_touching_is_not():
    v = np.array([[0, 0], [2, 0], [0, 2], [0.5, 0.5], [3, 0.5], [0.5, 3], [2, 2]], float)
    assert overlaps(v, np.array([[0, 2, 1], [3, 5, 4]])) == 2
    # sharing an edge only
    assert overlaps(v, np.array([[0, 2, 1], [1, 2, 6]])) == 0


def test_overlaps_zero_on_valid_mesh(grid):
    assert overlaps(grid.vertices, grid.faces) == 0


def test_angle_sums():
    from tests.conftest import grid_mesh

    m = grid_mesh(4, 4, 4, 4)
    s = geometry.vertex_angle_sums(m.vertices, m.faces)
    sides = geometry.border_sides(m.vertices, 4, 4).sum(axis=1)
    np.testing.assert_allclose(s[sides == 0], 2 * np.pi)
    np.testing.assert_allclose(s[sides == 1], np.pi)
    np.testing.assert_allclose(s[sides == 2], np.pi / 2)
