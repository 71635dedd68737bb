import numpy as np
import pytest

from lowpoly.color.faces import apply_palette, color_mesh, face_colors
from lowpoly.color.palette import Palette
from lowpoly.errors import InputError
from lowpoly.mesh import Mesh
from lowpoly.metrics import palette_membership

SQUARE = Mesh([[0, 0], [10, 0], [10, 10], [0, 10]], [[0, 1, 2], [0, 2, 3]], 10, 10)


def test_mean_is_area_average_on_flat_faces():
    img = np.zeros((10, 10, 3), np.float32)
    img[..., 0] = 0.25
    img[..., 2] = 0.75
    np.testing.assert_allclose(face_colors(SQUARE, img, "mean"), [[0.25, 0, 0.75]] * 2, atol=1e-6)


def test_band_ignores_outliers():
    rng = np.random.default_rng(0)
    img = np.full((10, 10, 3), 0.5, np.float32)
    # 20 % very dark and 20 % very bright outliers: the band average stays at mid grey, the mean does not
    idx = rng.permutation(100)
    img.reshape(-1, 3)[idx[:20]] = 0.0
    img.reshape(-1, 3)[idx[20:50]] = 1.0
    band = face_colors(SQUARE, img, "band")
    mean = face_colors(SQUARE, img, "mean")
    assert np.all(np.abs(band - 0.5) < np.abs(mean - 0.5) + 1e-9)


def test_tiny_faces_get_a_color():
    v = [[0, 0], [10, 0], [10, 10], [0, 10], [5.01, 5.0]]
    f = [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]]
    m = Mesh(v, f, 10, 10)
    img = np.random.default_rng(1).random((2, 2, 3)).astype(np.float32)  # 4 pixels for 4 faces
    c = face_colors(m, img)
    assert np.all(np.isfinite(c)) and c.shape == (4, 3)


def test_palette_modes_and_membership():
    pal = Palette([[0, 0, 0], [1, 1, 1], [1, 0, 0]])
    cols = np.array([[0.9, 0.2, 0.1], [0.2, 0.2, 0.2]])
    snapped, idx = apply_palette(cols, pal, "argmax")
    assert idx.tolist() == [2, 0]
    np.testing.assert_array_equal(snapped, pal.colors[idx])
    blended, idx2 = apply_palette(cols, pal, "softmax")
    assert idx2.tolist() == [2, 0] and not np.allclose(blended, snapped)
    same, none = apply_palette(cols, pal, "mean")
    assert none is None and np.array_equal(same, cols)
    with pytest.raises(InputError):
        apply_palette(cols, pal, "median")
    img = np.random.default_rng(2).random((10, 10, 3)).astype(np.float32)
    m = color_mesh(SQUARE, img, "band", pal, "argmax")
    assert palette_membership(m) == 1.0
