import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly import stylize
from lowpoly.methods.delaunay import delaunay_mesh, point_budget
from lowpoly.sampling import border_count, border_points


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 3000), st.integers(2, 900), st.integers(2, 900))
def test_point_budget_solves_the_face_formula(faces, w, h):
    hb, inner = point_budget(w, h, faces)
    n = hb + inner
    assert hb >= 4 and inner >= 0
    assert 2 * n - hb - 2 == faces


@settings(max_examples=30, deadline=None)
@given(st.integers(4, 200))
def test_border_points_on_border_and_distinct(h):
    pts = border_points(30, 7, h)
    assert len(pts) == h and len(np.unique(pts, axis=0)) == h
    on = (pts[:, 0] == 0) | (pts[:, 0] == 30) | (pts[:, 1] == 0) | (pts[:, 1] == 7)
    assert on.all()
    for c in ([0, 0], [30, 0], [30, 7], [0, 7]):
        assert any(np.array_equal(p, c) for p in pts)


def test_border_spacing_tracks_face_size():
    assert border_count(512, 512, 512) < border_count(512, 512, 5000)


def test_exact_counts_on_a_photo(photo):
    rng = np.random.default_rng(0)
    for f in (2, 3, 7, 64, 511, 512, 2000):
        m = delaunay_mesh(photo, f, rng)
        m.validate()
        assert m.n_faces == f


def test_seed_reproducible_and_saliency_puts_points_on_detail():
    img = np.zeros((64, 64, 3), np.float32)
    img[:, 32:] = np.random.default_rng(0).random((64, 32, 3))  # left flat, right detailed
    a = stylize(img, method="delaunay", faces=300, seed=3, size=None)
    b = stylize(img, method="delaunay", faces=300, seed=3, size=None)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.colors, b.colors)
    inner = a.vertices[
        (a.vertices[:, 0] > 0) & (a.vertices[:, 0] < 64) & (a.vertices[:, 1] > 0) & (a.vertices[:, 1] < 64)
    ]
    assert (inner[:, 0] > 32).sum() > 2 * (inner[:, 0] < 32).sum()


def test_large_image_works_at_bounded_size_and_returns_full_size():
    img = np.random.default_rng(1).random((900, 1500, 3)).astype(np.float32)
    m = stylize(img, method="delaunay", faces=400, size=256)
    assert (m.width, m.height) == (1500, 900) and m.n_faces == 400
    m.validate()
