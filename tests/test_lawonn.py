"""The `lawonn` baseline: exact face counts, validity, the boundary-integral gradient against finite
differences, the mesh operations, and the plain algorithm's fold count."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly.mesh import Mesh
from lowpoly.methods import METHODS
from lowpoly.methods.lawonn import (
    delaunay_flips,
    energy_flips,
    energy_gradient,
    face_stats,
    lawonn_mesh,
    plain_overlaps,
    split_faces,
)
from lowpoly.metrics import overlaps
from lowpoly.pipeline import stylize
from lowpoly.render.raster import face_ids
from lowpoly.triangulate import delaunay


def blobs(h=48, w=64):
    y, x = np.mgrid[0:h, 0:w]
    img = np.zeros((h, w, 3), np.float32)
    img[..., 0] = (x - 20) ** 2 + (y - 20) ** 2 < 150
    img[..., 1] = (x > 38) & (y > 12)
    img[..., 2] = 0.3 + 0.4 * (x / w)
    return img


@settings(max_examples=8, deadline=None)
@given(faces=st.integers(10, 120), seed=st.integers(0, 2**16))
def test_exact_face_count_and_valid(faces, seed):
    m = lawonn_mesh(blobs(), faces, np.random.default_rng(seed), iterations=12, split_every=3)
    assert m.n_faces == faces
    m.validate()


@pytest.mark.parametrize("flips", ["energy", "delaunay"])
def test_registered_method_through_stylize(flips):
    assert "lawonn" in METHODS
    m = stylize(
        blobs(), method="lawonn", faces=50, palette="borkfest", seed=3, size=None, iterations=10, flips=flips
    )
    assert m.n_faces == 50 and m.is_valid()
    assert set(np.unique(m.palette_index)) <= set(range(len(m.palette)))
    again = stylize(
        blobs(), method="lawonn", faces=50, palette="borkfest", seed=3, size=None, iterations=10, flips=flips
    )
    assert np.array_equal(m.vertices, again.vertices)  # same seed, same mesh


def linear_image(h, w, s=1):
    """I(x, y) = (x/w, y/h, 0.2) sampled at the pixel centres of an s-times finer grid."""
    y, x = np.mgrid[0 : h * s, 0 : w * s]
    px, py = (x + 0.5) / s, (y + 0.5) / s
    return np.stack([px / w, py / h, np.full(px.shape, 0.2)], axis=2)


def energy(v, f, colors, h, w, s=8):
    """E = Σ_f ∫_f |I − c_f|² by point sampling on an s-times finer grid (colors held fixed)."""
    fine = linear_image(h, w, s)
    ids = face_ids(Mesh(v * s, f, w * s, h * s), w * s, h * s)
    d = fine - colors[ids]
    return float((d**2).sum()) / s**2


def test_gradient_matches_finite_differences():
    h, w = 20, 24
    v = np.array([[0, 0], [24, 0], [24, 20], [0, 20], [10.3, 8.7], [15.2, 12.1]], float)
    f = delaunay(v)
    colors = np.random.default_rng(0).random((len(f), 3))
    g = energy_gradient(v, f, linear_image(h, w), colors, per_px=8.0)
    eps = 0.2
    for vi in (4, 5):
        for c in range(2):
            vp, vm = v.copy(), v.copy()
            vp[vi, c] += eps
            vm[vi, c] -= eps
            fd = (energy(vp, f, colors, h, w) - energy(vm, f, colors, h, w)) / (2 * eps)
            assert g[vi, c] == pytest.approx(fd, rel=0.03, abs=0.02 * np.abs(g[4:]).max())


def test_face_stats_mean_and_error():
    img = np.zeros((4, 4, 3))
    img[:, :2] = 1.0
    v = np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    mean, err = face_stats(v, f, img)
    ids = face_ids(Mesh(v, f, 4, 4)).ravel()
    for k in range(2):
        pix = img.reshape(-1, 3)[ids == k]
        assert np.allclose(mean[k], pix.mean(axis=0))
        assert err[k] == pytest.approx(((pix - pix.mean(axis=0)) ** 2).sum())


def test_split_adds_two_faces_each_and_keeps_area():
    v = np.array([[0, 0], [6, 0], [6, 4], [0, 4], [2, 2]], float)
    f = delaunay(v)
    v2, f2 = split_faces(v, f, np.array([0, 2]))
    m = Mesh(v2, f2, 6, 4).validate()
    assert m.n_faces == len(f) + 4 and m.n_vertices == len(v) + 2


def test_delaunay_flips_leave_a_valid_delaunay_mesh():
    rng = np.random.default_rng(2)
    v = np.concatenate([[[0, 0], [30, 0], [30, 20], [0, 20]], rng.uniform([1, 1], [29, 19], (25, 2))])
    f = delaunay(v)
    # scramble connectivity by splitting, which breaks the Delaunay property
    v2, f2 = split_faces(v, f, np.arange(0, len(f), 3))
    f3 = delaunay_flips(v2, f2, passes=50)
    Mesh(v2, f3, 30, 20).validate()
    assert sorted(map(tuple, np.sort(f3, axis=1))) == sorted(map(tuple, np.sort(delaunay(v2), axis=1)))


def test_energy_flips_never_raise_the_error():
    img = blobs()
    rng = np.random.default_rng(5)
    v = np.concatenate([[[0, 0], [64, 0], [64, 48], [0, 48]], rng.uniform([1, 1], [63, 47], (30, 2))])
    f = delaunay(v)
    f2 = energy_flips(v, f, img, passes=4)
    Mesh(v, f2, 64, 48).validate()
    assert face_stats(v, f2, img)[1].sum() <= face_stats(v, f, img)[1].sum() + 1e-9


def test_plain_algorithm_counts_its_folds():
    out = plain_overlaps(blobs(), 80, np.random.default_rng(0), iterations=30, step=8.0, smooth=0.0)
    m = out["mesh"]
    assert m.n_faces == 80
    assert out["overlapping"] == overlaps(m.vertices, m.faces)
    assert out["valid"] == m.is_valid()
    assert out["inverted"] == int((m.areas <= 0).sum())
    # with huge steps and no regularizer the plain algorithm folds (the safe one does not: next test)
    assert out["overlapping"] > 0 and not out["valid"]


@settings(max_examples=5, deadline=None)
@given(seed=st.integers(0, 2**16))
def test_safe_mode_never_folds_even_with_huge_steps(seed):
    m = lawonn_mesh(blobs(), 80, np.random.default_rng(seed), iterations=25, step=8.0, smooth=0.0)
    m.validate()
    assert overlaps(m.vertices, m.faces) == 0


@pytest.mark.parametrize(
    "bad", [{"iterations": 0}, {"step": -1.0}, {"smooth": 1.5}, {"tolerance": -2.0}, {"flips": "random"}]
)
def test_bad_options_are_input_errors(bad):
    from lowpoly.errors import InputError

    with pytest.raises(InputError):
        stylize(blobs(), method="lawonn", faces=30, size=None, **bad)


@settings(max_examples=6, deadline=None)
@given(iterations=st.integers(1, 12), faces=st.integers(4, 60))
def test_few_iterations_still_hit_the_face_count(iterations, faces):
    m = lawonn_mesh(blobs(), faces, np.random.default_rng(0), iterations=iterations)
    assert m.n_faces == faces and m.is_valid()
