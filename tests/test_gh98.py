"""Tests for the `gh98` baseline: exact counts, the plain variant's overlaps, the method's validity."""

from __future__ import annotations

import numpy as np
import pytest

from lowpoly import stylize
from lowpoly.errors import InputError
from lowpoly.image import load_image, resize
from lowpoly.methods import METHODS
from lowpoly.methods.gh98 import gh98_mesh, grid_mesh
from lowpoly.metrics import overlaps


def noisy_image(seed=0, h=40, w=48):
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w]
    img = np.stack([(xx + yy) / (w + h), (xx > w / 2) * 0.8, 0.5 + 0.5 * np.sin(xx / 3)], axis=2)
    return np.clip(img + 0.15 * rng.standard_normal(img.shape), 0, 1).astype(np.float32)


def test_grid_mesh_is_a_valid_tiling():
    g = grid_mesh(7, 5)
    g.validate()
    assert g.n_faces == 2 * 7 * 5
    g2 = grid_mesh(10, 9, cell=2.5)
    g2.validate()
    assert g2.n_faces == 2 * 4 * 4
    with pytest.raises(InputError):
        grid_mesh(4, 4, cell=0)


@pytest.mark.parametrize("faces", [200, 99, 32])
def test_plain_gh98_hits_the_count(faces):
    m = gh98_mesh(noisy_image(), faces)
    assert m.n_faces == faces
    assert len(m.colors) == faces


def test_plain_gh98_overlaps_and_the_safe_variant_does_not():
    img = resize(load_image("example:astronaut"), 48, 48)
    plain = gh98_mesh(img, 120, safe=False)
    assert plain.n_faces == 120
    assert overlaps(plain.vertices, plain.faces) > 0  # plain GH98 folds triangles over, as ALPS reports
    assert not plain.is_valid()
    safe = gh98_mesh(img, 120, safe=True)
    safe.validate()
    assert overlaps(safe.vertices, safe.faces) == 0


def test_registered_method_is_valid_and_exact():
    assert "gh98" in METHODS
    m = stylize(noisy_image(), method="gh98", faces=64, palette="slowly", size=None)
    m.validate()
    assert m.n_faces == 64
    assert m.palette_index is not None
