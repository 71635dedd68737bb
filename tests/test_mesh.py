import numpy as np
import pytest

from lowpoly.errors import MeshError
from lowpoly.mesh import Mesh

from .conftest import grid_mesh


def test_grid_is_valid_and_derived_properties(grid):
    assert grid.validate() is grid
    assert grid.n_faces == 12
    assert np.all(grid.areas > 0)
    assert grid.areas.sum() == pytest.approx(24.0)
    np.testing.assert_allclose(grid.angles.sum(axis=1), np.pi)
    # Euler: V - E + F = 1 for a disc
    assert grid.n_vertices - len(grid.edges) + grid.n_faces == 1
    assert len(grid.boundary_edges) == 2 * (3 + 2)
    assert set(grid.boundary_vertices.tolist()) == set(range(12)) - {5, 6}
    # each interior edge has two faces, each boundary edge one
    assert (grid.edge_faces[:, 1] >= 0).sum() == len(grid.face_adjacency) == len(grid.edges) - 10


def test_arrays_are_read_only(grid):
    with pytest.raises(ValueError):
        grid.vertices[0, 0] = 1.0
    moved = grid.vertices.copy()
    moved[5] += 0.1
    m2 = grid.replace(vertices=moved)
    assert not np.allclose(m2.areas, grid.areas)  # a new mesh, fresh caches


def _problems(mesh):
    with pytest.raises(MeshError) as e:
        mesh.validate()
    return " | ".join(e.value.problems)


def test_inverted_face_is_caught(grid):
    v = grid.vertices.copy()
    v[5] = [4.5, 3.5]  # drag an interior vertex across its neighbours
    assert "inverted" in _problems(grid.replace(vertices=v))


def test_zero_area_face_is_caught():
    v = [[0, 0], [2, 0], [2, 2], [0, 2], [1, 0]]
    f = [[0, 4, 3], [4, 1, 2], [4, 2, 3], [0, 1, 4]]  # last face: three collinear points on the border
    assert "area" in _problems(Mesh(v, f, 2, 2))


def test_gap_is_caught(grid):
    m = Mesh(grid.vertices, grid.faces[:-1], 6, 4)
    assert "boundary edges inside" in _problems(m)


def test_overlap_is_caught(grid):
    m = Mesh(grid.vertices, np.concatenate([grid.faces, grid.faces[:1]]), 6, 4)
    msg = _problems(m)
    assert "non-manifold" in msg or "directed edge" in msg


def test_folded_overlap_without_inversion_is_caught():
    # two triangles covering the same square twice: each positive, boundary on the border, area 2x
    v = [[0, 0], [1, 0], [1, 1], [0, 1]]
    f = [[0, 1, 2], [0, 2, 3], [1, 2, 3], [1, 3, 0]]
    assert _problems(Mesh(v, f, 1, 1))


def test_vertex_outside_domain_is_caught(grid):
    v = grid.vertices.copy()
    v[0] = [-1, -1]
    assert "outside" in _problems(grid.replace(vertices=v))


def test_inconsistent_orientation_is_caught(grid):
    f = grid.faces.copy()
    f[0] = f[0][::-1]
    msg = _problems(grid.replace(faces=f))
    assert "inverted" in msg or "orientation" in msg


def test_scaled_keeps_border_exact():
    m = grid_mesh(5, 3, 10, 7)
    s = m.scaled(1234.5, 777.25)
    s.validate()
    assert s.vertices[:, 0].max() == 1234.5 and s.vertices[:, 1].max() == 777.25


def test_colors_must_match_faces(grid):
    with pytest.raises(ValueError):
        Mesh(grid.vertices, grid.faces, 6, 4, colors=np.zeros((3, 3)))


def test_cached_arrays_are_read_only():
    m = Mesh([[0, 0], [4, 0], [4, 3], [0, 3]], [[0, 1, 2], [0, 2, 3]], 4, 3)
    for name in (
        "areas",
        "angles",
        "edge_lengths",
        "centroids",
        "edges",
        "edge_faces",
        "face_adjacency",
        "boundary_edges",
        "boundary_vertices",
        "fairness",
    ):
        a = getattr(m, name)
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 0
    assert m.areas.tolist() == [6.0, 6.0]  # the cache is as computed


def test_edges_and_edge_faces_compute_unique_edges_once(monkeypatch):
    from lowpoly import geometry

    calls = []
    real = geometry.unique_edges
    monkeypatch.setattr(geometry, "unique_edges", lambda f: calls.append(1) or real(f))
    m = Mesh([[0, 0], [4, 0], [4, 3], [0, 3]], [[0, 1, 2], [0, 2, 3]], 4, 3)
    edges, sides = m.edges, m.edge_faces
    m.boundary_edges, m.face_adjacency, m.problems()
    assert len(calls) == 1
    assert edges.tolist() == [[0, 1], [0, 2], [0, 3], [1, 2], [2, 3]]
    assert sides.tolist() == [[0, -1], [0, 1], [1, -1], [0, -1], [1, -1]]
    assert m.face_adjacency.tolist() == [[0, 1]]
