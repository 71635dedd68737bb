"""Initialisation (Sec. 3.1): stippling follows the density and is more even than random sampling."""

import numpy as np
from scipy.spatial import cKDTree

from lowpoly.methods.alps import initial_mesh
from lowpoly.sampling import sample_points
from lowpoly.sampling.stipple import saliency_density, stipple


def test_stipple_follows_the_density():
    d = np.ones((64, 64))
    d[:, 32:] = 4.0
    pts = stipple(d, 200, np.random.default_rng(0))
    right = (pts[:, 0] > 32).sum()
    assert 0.7 < right / 200 < 0.9  # 4/5 of the mass is on the right


def test_stipple_is_more_even_than_random_sampling():
    d = np.ones((80, 80))
    rng = np.random.default_rng(1)
    st = stipple(d, 150, rng)
    rnd = sample_points(d, 150, np.random.default_rng(1))
    nn_st = cKDTree(st).query(st, 2)[0][:, 1]
    nn_rnd = cKDTree(rnd).query(rnd, 2)[0][:, 1]
    assert nn_st.min() > 2 * nn_rnd.min()
    assert nn_st.std() / nn_st.mean() < nn_rnd.std() / nn_rnd.mean()


def test_initial_mesh_has_exact_faces_and_is_valid():
    img = np.random.default_rng(2).random((60, 90, 3)).astype(np.float32)
    dens = saliency_density(img, gamma=2.0)
    assert dens.shape == (60, 90) and np.isclose(dens.mean(), 1.0, atol=1e-6)
    for f in (50, 51, 300):
        m = initial_mesh(90, 60, f, dens, np.random.default_rng(0)).validate()
        assert m.n_faces == f
