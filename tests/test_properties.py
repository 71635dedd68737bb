"""Property tests: any image the user can give, any face count in range and any palette give a mesh that
validates with exactly that many faces, and the mesh survives JSON and SVG round trips."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lowpoly import export, stylize
from lowpoly._check import max_faces


@st.composite
def images(draw):
    w = draw(st.integers(2, 48))
    h = draw(st.sampled_from([2, 3, 5, 17, 40, 64]))
    if draw(st.booleans()):
        w, h = h, w
    kind = draw(st.sampled_from(["flat", "noise", "gradient", "blocks"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**16)))
    if kind == "flat":
        img = np.full((h, w, 3), rng.random(3))
    elif kind == "noise":
        img = rng.random((h, w, 3))
    elif kind == "gradient":
        img = np.linspace(0, 1, w)[None, :, None] * np.ones((h, 1, 3))
    else:
        img = np.kron(rng.random((2, 2, 3)), np.ones((h, w, 1)))[:h, :w]
    return img.astype(np.float32)


palettes = st.one_of(
    st.none(),
    st.sampled_from(["borkfest", "slowly", "black-white", "auto:3"]),
    st.lists(st.tuples(*[st.integers(0, 255)] * 3), min_size=1, max_size=6).map(
        lambda cs: ",".join(f"#{r:02x}{g:02x}{b:02x}" for r, g, b in cs)
    ),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(images(), st.data(), palettes, st.sampled_from(["argmax", "softmax", "mean"]), st.integers(0, 99))
def test_any_input_gives_a_valid_exact_mesh(img, data, palette, colors, seed):
    h, w = img.shape[:2]
    faces = data.draw(st.integers(2, min(max_faces(w, h), 600)), label="faces")
    if palette is None:
        colors = "mean"
    m = stylize(img, method="delaunay", faces=faces, palette=palette, colors=colors, seed=seed, size=None)
    m.validate()
    assert m.n_faces == faces
    if colors == "argmax":
        d = np.abs(m.colors[:, None] - m.palette.colors[None]).max(axis=2).min(axis=1)
        assert d.max() == 0


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(images(), st.integers(2, 300), st.sampled_from([None, "mushroom"]), st.integers(0, 9))
def test_round_trips(tmp_path_factory, img, faces, palette, seed):
    h, w = img.shape[:2]
    faces = min(faces, max_faces(w, h))
    m = stylize(img, method="delaunay", faces=faces, palette=palette, seed=seed, size=None)
    d = tmp_path_factory.mktemp("rt")
    j = export.load(export.save(m, d / "m.json"))
    assert np.array_equal(j.vertices, m.vertices) and np.array_equal(j.faces, m.faces)
    assert np.array_equal(j.colors, m.colors)
    s = export.load(export.save(m, d / "m.svg"))
    assert s.n_faces == m.n_faces
    assert np.isclose(s.areas.sum(), w * h)
    assert sorted(map(tuple, np.round(s.colors * 255).astype(int))) == sorted(
        map(tuple, np.round(m.colors * 255).astype(int))
    )


def test_max_faces_is_reachable():
    img = np.random.default_rng(0).random((3, 4, 3)).astype(np.float32)
    m = stylize(img, method="delaunay", faces=max_faces(4, 3), size=None)
    assert m.n_faces == 24 and m.is_valid()


@settings(max_examples=20, deadline=None)
@given(st.sampled_from([(2, 1000), (1000, 2), (3, 700), (2, 2)]), st.data(), st.integers(0, 9))
def test_extreme_aspect_ratios(shape, data, seed):
    h, w = shape
    img = np.random.default_rng(seed).random((h, w, 3)).astype(np.float32)
    faces = data.draw(st.integers(2, max_faces(w, h)), label="faces")
    m = stylize(img, method="delaunay", faces=faces, palette="slowly", seed=seed, size=None)
    m.validate()
    assert m.n_faces == faces and (m.width, m.height) == (w, h)
