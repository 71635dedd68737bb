"""Method `fast`: thinning's mesh weighted by the color plan, in the plan's finished colors."""

import numpy as np
import pytest

from lowpoly import stylize
from lowpoly.color.palette import parse_palette
from lowpoly.methods.fast import plan_weights
from lowpoly.methods.fast import run as fast
from lowpoly.methods.thinning import run as thinning
from lowpoly.plan import color_plan

from .test_plan import disc_on_ground


def _on_disc(mesh, centre=48, radius=24):
    c = mesh.centroids
    return np.hypot(c[:, 0] - centre, c[:, 1] - centre) < radius


def test_fast_is_exact_valid_palette_only_and_seeded():
    img, _ = disc_on_ground(size=96)
    a = stylize(img, method="fast", faces=120, palette="borkfest", seed=3)
    b = stylize(img, method="fast", faces=120, palette="borkfest", seed=3)
    a.validate()
    assert a.n_faces == 120
    assert np.abs(a.palette.colors[a.palette_index] - a.colors).max() < 1e-9
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.palette_index, b.palette_index)
    # the disc and the ground take different colors
    on = _on_disc(a, radius=12)
    c = a.centroids
    corner = (np.minimum(c[:, 0], 96 - c[:, 0]) < 12) & (np.minimum(c[:, 1], 96 - c[:, 1]) < 12)
    assert np.bincount(a.palette_index[on]).argmax() != np.bincount(a.palette_index[corner]).argmax()


def test_the_plan_puts_more_faces_on_the_subject_than_plain_thinning():
    """A striped disc on a textured ground: plain thinning spends its faces on both textures; the plan's
    weights move some of them onto the subject."""
    img, disc = disc_on_ground(size=128)
    yy = np.mgrid[:128, :128][0]
    img[disc] = np.clip(img[disc] + 0.1 * np.sin(yy / 3.0)[disc][:, None], 0, 1)
    pal = parse_palette("borkfest")
    rng = np.random.default_rng(0)
    plan = color_plan(img, pal, seed=0, faces=150)
    w = plan_weights(plan)
    assert w.min() >= 0 and w.max() <= 1 and w[disc].mean() > w[~disc].mean()
    planned = fast(img, 150, palette=pal, rng=rng, plan=plan)
    plain = thinning(img, 150, colors="mean", stat="mean", rng=rng)
    assert planned.n_faces == plain.n_faces == 150
    assert _on_disc(planned, 64, 30).sum() > _on_disc(plain, 64, 30).sum()


def test_without_a_palette_fast_is_thinning_with_mean_colors():
    img, _ = disc_on_ground(size=64)
    rng = np.random.default_rng(0)
    a = fast(img, 60, rng=rng)
    b = thinning(img, 60, colors="mean", stat="mean", rng=rng)
    assert np.array_equal(a.vertices, b.vertices) and np.allclose(a.colors, b.colors)
    assert a.palette is None


@pytest.mark.parametrize("colors", ["softmax", "mean"])
def test_other_color_modes_keep_thinnings_coloring(colors):
    img, _ = disc_on_ground(size=64)
    m = stylize(img, method="fast", faces=60, palette="borkfest", colors=colors, seed=0)
    m.validate()
    assert m.n_faces == 60
