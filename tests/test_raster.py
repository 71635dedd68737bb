import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly.methods.delaunay import delaunay_mesh
from lowpoly.render import face_ids, render

from .conftest import grid_mesh


def _random_mesh(seed, faces=60, w=37, h=23):
    img = np.random.default_rng(seed).random((h, w, 3)).astype(np.float32)
    return delaunay_mesh(img, faces, np.random.default_rng(seed))


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 200))
def test_coverage_sums_to_one_everywhere(seed, faces):
    m = _random_mesh(seed, faces)
    white = render(m, colors=np.ones((m.n_faces, 3)))
    np.testing.assert_allclose(white, 1.0, atol=1e-6)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000))
def test_coverage_matches_face_areas(seed):
    m = _random_mesh(seed, 40)
    onehot = np.zeros((m.n_faces, 3))
    rng = np.random.default_rng(seed)
    pick = rng.choice(m.n_faces, m.n_faces // 2, replace=False)
    onehot[pick, 0] = 1.0
    img = render(m, 4 * 37, 4 * 23, supersample=8, colors=onehot)
    covered = img[..., 0].sum() / 16.0  # output pixels are 1/16 of a domain px²
    assert abs(covered - m.areas[pick].sum()) < 0.02 * m.areas.sum()


def test_face_ids_match_point_in_triangle():
    m = _random_mesh(3, 80)
    ids = face_ids(m)
    assert ids.min() >= 0
    ys, xs = np.mgrid[0 : ids.shape[0], 0 : ids.shape[1]]
    p = np.stack([xs.ravel() + 0.5, ys.ravel() + 0.5], axis=1)
    tri = m.vertices[m.faces[ids.ravel()]]
    # barycentric coordinates of each pixel centre in the face it was assigned to are all >= 0
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]

    def cross(u, v):
        return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]

    area = cross(b - a, c - a)
    l0, l1, l2 = cross(b - p, c - p) / area, cross(c - p, a - p) / area, cross(a - p, b - p) / area
    assert min(l0.min(), l1.min(), l2.min()) > -1e-9


def test_render_sizes_and_colors():
    m = grid_mesh(2, 2, 8, 4).replace(colors=np.tile([[0.2, 0.4, 0.6]], (8, 1)))
    assert render(m).shape == (4, 8, 3)
    assert render(m, 80).shape == (40, 80, 3)
    assert render(m, height=2).shape == (2, 4, 3)
    np.testing.assert_allclose(render(m, 33, 17), 0.2 * np.array([1, 2, 3]) * np.ones((17, 33, 3)), atol=1e-6)


def test_vertices_exactly_on_pixel_centres_and_sample_points():
    """Ties at vertices and edges through sample points are resolved to exactly one face."""
    from lowpoly.mesh import Mesh
    from lowpoly.sampling import border_points
    from lowpoly.triangulate import delaunay

    rng = np.random.default_rng(0)
    for _ in range(60):
        pts = np.concatenate(
            [
                border_points(20, 20, 12),
                rng.integers(8, 152, (25, 2)) / 8.0 + 1 / 16,  # on the 4×4 sample lattice
                rng.integers(1, 19, (6, 2)) + 0.5,  # on pixel centres
            ]
        )
        pts = np.unique(pts, axis=0)
        m = Mesh(pts, delaunay(pts), 20, 20)
        if not m.is_valid():
            continue
        assert face_ids(m).min() >= 0
        np.testing.assert_allclose(render(m, colors=np.ones((m.n_faces, 3))), 1.0, atol=1e-6)
