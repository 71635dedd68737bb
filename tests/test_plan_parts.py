"""The subject's parts (lowpoly.plan.parts): superpixels merged across weak edges, split at strong ones."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly.color.space import srgb_to_oklab
from lowpoly.plan.parts import subject_parts


def shaded_cone_and_scoop(size=96):
    """A tan cone lit from the right (lightness ramps across it) under a pink scoop, on a gray ground."""
    yy, xx = np.mgrid[:size, :size].astype(float)
    img = np.full((size, size, 3), 0.5)
    cone = (yy > size * 0.45) & (np.abs(xx - size / 2) < (size - yy) * 0.35)
    scoop = (yy - size * 0.35) ** 2 + (xx - size / 2) ** 2 < (size * 0.2) ** 2
    shade = 0.55 + 0.45 * np.clip((xx - size * 0.3) / (size * 0.4), 0, 1)
    img[cone] = np.array([0.85, 0.62, 0.35]) * shade[cone, None]
    img[scoop] = [0.95, 0.6, 0.7]
    return img, cone & ~scoop, scoop


def test_a_shaded_part_is_one_part_and_a_strong_edge_splits():
    img, cone, scoop = shaded_cone_and_scoop()
    mask = cone | scoop
    labels = subject_parts(srgb_to_oklab(img), mask, k=2, min_area=30)
    assert (labels[mask] >= 0).all() and (labels[~mask] == -1).all()
    core = cone & (np.abs(np.gradient(cone.astype(float))[1]) == 0)  # away from the cone's outline
    cone_label = np.bincount(labels[core]).argmax()
    assert (labels[core] == cone_label).mean() > 0.95  # the lit and the shaded side: one part
    assert np.bincount(labels[scoop]).argmax() != cone_label  # the scoop is another


def test_parts_are_deterministic_and_at_most_k():
    img, cone, scoop = shaded_cone_and_scoop()
    lab = srgb_to_oklab(img)
    a = subject_parts(lab, cone | scoop, k=3, min_area=30)
    b = subject_parts(lab, cone | scoop, k=3, min_area=30)
    assert np.array_equal(a, b)
    assert len(np.unique(a[cone | scoop])) <= 3


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**16),
    k=st.integers(1, 12),
    size=st.integers(8, 48),
    cover=st.floats(0.0, 1.0),
)
def test_any_mask_is_labelled_exactly(seed, k, size, cover):
    rng = np.random.default_rng(seed)
    img = rng.random((size, size, 3))
    mask = rng.random((size, size)) < cover
    labels = subject_parts(srgb_to_oklab(img), mask, k=k, min_area=10)
    assert labels.shape == mask.shape
    assert (labels[~mask] == -1).all() and (labels[mask] >= 0).all()


def test_no_subject_part_takes_the_main_background_color():
    """A light part inside a dark figure on a light ground would take the ground's color: a hole."""
    from lowpoly.plan import assign

    pal = np.array([[0.2, 0.0, 0.0], [0.55, 0.0, 0.0], [0.92, 0.0, 0.0]])  # Oklab: dark, mid, light
    means = np.array([[0.9, 0.0, 0.0], [0.3, 0.0, 0.0], [0.88, 0.0, 0.0]])  # ground, figure, inner part
    area = np.array([0.7, 0.25, 0.05])
    border = np.array([[0, 1.0, 0], [1.0, 0, 0.3], [0, 0.3, 0]])  # the inner part touches only the figure
    is_bg = np.array([True, False, False])
    got = assign.assign_colors(means, area, border, is_bg, pal)
    assert got[2] != got[0] and got[1] != got[0]
    # the rule is what keeps it: without it the inner part takes the ground's light color
    old = assign.SHARED_WEIGHT
    try:
        assign.SHARED_WEIGHT = 0.0
        assert assign.assign_colors(means, area, border, is_bg, pal)[2] == got[0]
    finally:
        assign.SHARED_WEIGHT = old
