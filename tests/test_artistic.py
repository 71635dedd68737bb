"""Tests of method `artistic` (Gai & Wang 2015) and its stages: edges, flow, CVT, constraints, colors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from lowpoly import stylize
from lowpoly.cli import main
from lowpoly.color.space import srgb_to_lab
from lowpoly.errors import InputError
from lowpoly.image import load_image
from lowpoly.methods.artistic import artistic_mesh, default_points, interval, post_colors
from lowpoly.sampling.cvt import BOTTOM, FIXED, FREE, LEFT, RIGHT, TOP, lloyd, voronoi_labels
from lowpoly.sampling.edges import constrained_edges, edge_chains, simplify_chain
from lowpoly.sampling.flow import edge_distance, flow_field, rasterize_segments
from lowpoly.triangulate import delaunay


def shapes_image(seed: int, w: int = 96, h: int = 80) -> np.ndarray:
    """Flat background with a few random colored rectangles and discs (clear edges, some touching borders)."""
    rng = np.random.default_rng(seed)
    img = np.empty((h, w, 3), np.float32)
    img[:] = rng.uniform(0.2, 0.8, 3)
    yy, xx = np.mgrid[0:h, 0:w]
    for _ in range(rng.integers(1, 5)):
        col = rng.uniform(0, 1, 3)
        if rng.random() < 0.5:
            x0, y0 = rng.integers(-10, w), rng.integers(-10, h)
            img[max(y0, 0) : y0 + rng.integers(10, h), max(x0, 0) : x0 + rng.integers(10, w)] = col
        else:
            cx, cy, r = rng.uniform(0, w), rng.uniform(0, h), rng.uniform(5, w / 2)
            img[(xx - cx) ** 2 + (yy - cy) ** 2 < r * r] = col
    return img + rng.normal(0, 0.01, img.shape).astype(np.float32)


def segment_is_edge_union(mesh, a: int, b: int, tol: float = 1e-7) -> bool:
    """True when the mesh vertices on segment ab, in order, are joined by mesh edges from a to b."""
    v = mesh.vertices
    p, q = v[a], v[b]
    d = q - p
    ll = float(d @ d)
    rel = v - p
    t = rel @ d / ll
    off = np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]) / np.sqrt(ll)
    on = np.flatnonzero((off <= tol * max(mesh.width, mesh.height)) & (t > -1e-9) & (t < 1 + 1e-9))
    chain = on[np.argsort(t[on])]
    if chain[0] != a or chain[-1] != b:
        return False
    edges = {tuple(e) for e in mesh.edges.tolist()}
    return all(tuple(sorted((int(i), int(j)))) in edges for i, j in zip(chain[:-1], chain[1:], strict=True))


# -- the whole method ------------------------------------------------------------------------------------


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), faces=st.integers(2, 600))
def test_exact_faces_valid_and_constraints_are_edges(seed, faces):
    img = shapes_image(seed)
    m, parts = artistic_mesh(img, faces, np.random.default_rng(seed))
    m.validate()
    assert m.n_faces == faces
    c = parts.constraints
    assert np.array_equal(m.vertices[: len(c.points)], c.points)  # constrained points never move
    for a, b in c.segments:
        assert segment_is_edge_union(m, int(a), int(b))


@settings(max_examples=10, deadline=None)
@given(
    eta=st.floats(0.005, 0.2),
    lam=st.floats(0.0, 1.0),
    iterations=st.integers(0, 12),
    max_constrained=st.floats(0.0, 1.0),
    faces=st.integers(20, 400),
)
def test_any_parameters_give_a_valid_exact_mesh(eta, lam, iterations, max_constrained, faces):
    img = shapes_image(7, 72, 56)
    m, parts = artistic_mesh(
        img,
        faces,
        np.random.default_rng(0),
        eta=eta,
        lam=lam,
        iterations=iterations,
        max_constrained=max_constrained,
    )
    m.validate()
    assert m.n_faces == faces
    assert parts.constraints.cost <= max(int(max_constrained * (faces + 2)), 4)


@settings(max_examples=30, deadline=None)
@given(w=st.integers(2, 14), h=st.integers(2, 14), data=st.data())
def test_tiny_images_give_a_mesh_or_a_clear_error(w, h, data):
    faces = data.draw(st.integers(2, 2 * w * h))
    img = np.random.default_rng(w * 100 + h).random((h, w, 3)).astype(np.float32)
    try:
        m = stylize(img, method="artistic", faces=faces, size=None)
    except InputError as e:
        assert "faces" in str(e) and "\n" not in str(e)
        return
    assert m.n_faces == faces and m.is_valid()


def test_cdt_failure_falls_back_without_constraints(monkeypatch):
    import lowpoly.methods.artistic as art

    real = art.delaunay

    def refuse(points, constraints=None):
        if constraints is not None and len(constraints):
            raise RuntimeError("refused")
        return real(points)

    monkeypatch.setattr(art, "delaunay", refuse)
    m, parts = artistic_mesh(shapes_image(3), 300, np.random.default_rng(0))
    m.validate()
    assert m.n_faces == 300
    assert parts.constraints_dropped == len(parts.constraints.segments) > 0
    assert m.meta["constrained_segments"] == 0


def test_constraints_on_a_photo_are_unions_of_mesh_edges():
    img = load_image("example:astronaut")[::2, ::2]
    m, parts = artistic_mesh(img, 1500, np.random.default_rng(3))
    m.validate()
    assert m.n_faces == 1500
    segs = parts.constraints.segments
    assert len(segs) > 50
    assert all(segment_is_edge_union(m, int(a), int(b)) for a, b in segs)


def test_border_points_from_edge_chains_are_counted():
    # a stripe crossing the whole image: its edges end on the left and right sides
    img = np.full((80, 120, 3), 0.8, np.float32)
    img[30:50] = (0.1, 0.2, 0.6)
    m, parts = artistic_mesh(img, 400, np.random.default_rng(0))
    c = parts.constraints
    assert c.on_border.sum() > 4  # corners plus chain ends snapped onto the sides
    on_side = (c.points[:, 0] == 0) | (c.points[:, 0] == 120)
    assert on_side[4:].any()
    m.validate()
    assert m.n_faces == 400


def test_default_point_count_is_the_papers():
    img = shapes_image(1, 100, 100)
    assert default_points(100, 100, 0.05) == 10 * 10  # L_i = 0.05 · 200 = 10
    m, _ = artistic_mesh(img, None, np.random.default_rng(0), eta=0.05)
    assert m.n_vertices == 100
    m.validate()
    m, _ = artistic_mesh(img, None, np.random.default_rng(0), points=321)
    assert m.n_vertices == 321
    m.validate()


def test_lambda_changes_the_salient_density():
    # a salient textured square on a flat background
    h = w = 128
    img = np.full((h, w, 3), 0.55, np.float32)
    rng = np.random.default_rng(0)
    img[40:90, 40:90] = np.clip(rng.normal((0.9, 0.2, 0.1), 0.05, (50, 50, 3)), 0, 1)

    def ratio(lam):
        m, parts = artistic_mesh(img, 600, np.random.default_rng(1), lam=lam)
        free = m.vertices[parts.kind == FREE]
        inside = parts.salient[free[:, 1].astype(int), free[:, 0].astype(int)]
        a_s = parts.salient.sum()
        return (inside.sum() / a_s) / ((~inside).sum() / (h * w - a_s)), parts

    r5, p5 = ratio(0.5)
    r9, p9 = ratio(0.9)
    r2, _ = ratio(0.2)
    assert p9.n_salient == round(0.9 * (p9.n_salient + p9.n_background))
    assert 0.2 < p5.salient.mean() < 0.6  # the square is found salient, the background not
    assert r9 > 2.0 * r5  # after the CVT the split still shows
    assert r2 < r5


def test_stylize_cli_and_palette(tmp_path):
    m = stylize("example:coffee", method="artistic", faces=301, palette="borkfest", seed=2, size=160)
    assert m.n_faces == 301 and m.palette_index is not None
    assert np.allclose(m.colors, m.palette.colors[m.palette_index])
    m2 = stylize("example:coffee", method="artistic", faces=301, palette="borkfest", seed=2, size=160)
    assert np.array_equal(m.vertices, m2.vertices) and np.array_equal(m.colors, m2.colors)
    out = tmp_path / "a.svg"
    assert (
        main(
            [
                "stylize",
                "example:camera",
                "-o",
                str(out),
                "--method",
                "artistic",
                "--faces",
                "250",
                "--size",
                "128",
                "--lambda",
                "0.8",
                "-q",
            ]
        )
        == 0
    )
    assert out.exists()
    # without --faces: 512 faces as for every method; --points 0: the paper's N
    m = stylize("example:camera", method="artistic", faces=None, size=128)
    assert m.n_faces == 512
    m = stylize("example:camera", method="artistic", faces=None, points=0, size=128)
    assert m.n_vertices == default_points(128, 128)


def test_bad_options(tmp_path, capsys):
    out = tmp_path / "b.svg"
    assert (
        main(
            [
                "stylize",
                "example:camera",
                "-o",
                str(out),
                "--method",
                "artistic",
                "--lambda",
                "1.5",
                "--size",
                "64",
                "-q",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--lambda" in err
    assert not out.exists()
    with pytest.raises(InputError):
        stylize("example:camera", method="artistic", faces=4000, size=64)  # too many for 64x64


# -- stages ----------------------------------------------------------------------------------------------


def test_simplify_chain_bounds_length_and_error():
    t = np.linspace(0, np.pi, 200)
    chain = np.stack([100 + 80 * np.cos(t), 100 + 80 * np.sin(t)], axis=1)
    chain = np.concatenate([chain, np.stack([np.linspace(20, 180, 160), np.full(160, 100.0)], 1)])
    out = simplify_chain(chain, 1.0, 15.0)
    seg = np.hypot(*np.diff(out, axis=0).T)
    assert seg.max() <= 15.0 + 1e-9
    assert np.allclose(out[0], chain[0]) and np.allclose(out[-1], chain[-1])
    # the straight part is cut into equal pieces, not left as one long segment
    straight = out[np.isclose(out[:, 1], 100.0)]
    assert len(straight) >= 160 / 15


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 100_000), n=st.integers(1, 12))
def test_constrained_edges_resolve_crossings(seed, n):
    import shapely

    rng = np.random.default_rng(seed)
    lines = [rng.uniform(-5, 105, (rng.integers(2, 6), 2)) for _ in range(n)]
    lines.append(np.array([[10.0, 50.0], [90.0, 50.0]]))
    lines.append(np.array([[10.0, 50.5], [90.0, 50.5]]))  # overlapping almost
    lines.append(np.array([[50.0, 10.0], [50.0, 90.0]]))  # crossing
    c = constrained_edges(lines, 100, 100, snap=2.0, gap=1.5)
    assert c.n_dropped >= 1
    geoms = [shapely.LineString(c.points[s]) for s in c.segments]
    for i in range(len(geoms)):
        for j in range(i + 1, len(geoms)):
            shared = set(c.segments[i].tolist()) & set(c.segments[j].tolist())
            if not shared:
                assert geoms[i].distance(geoms[j]) >= 1.5 - 1e-9
            else:
                assert not geoms[i].overlaps(geoms[j])
    pts = np.concatenate([c.points, [[33.3, 71.7]]])
    faces = delaunay(pts, c.segments)
    assert len(faces) == 2 * len(pts) - int(c.on_border.sum()) - 2


def test_edge_drawing_finds_a_square():
    img = np.zeros((64, 64, 3), np.float32)
    img[16:48, 16:48] = 1.0
    chains = edge_chains(img)
    allp = np.concatenate(chains)
    assert len(chains) >= 1
    near = np.minimum(np.abs(allp - 16).min(axis=1), np.abs(allp - 48).min(axis=1))
    assert np.median(near) <= 1.0


def test_edge_distance_is_exact_and_flow_is_a_triangle_wave():
    seg = np.array([[[10.5, 10.5], [50.5, 30.5]], [[5.5, 60.5], [60.5, 60.5]]])
    d = edge_distance(seg, 70, 70)
    mask = rasterize_segments(seg, 70, 70)
    assert np.allclose(d, ndimage.distance_transform_edt(mask == 0), atol=1e-3)
    m = 4.0
    f = flow_field(np.arange(0, 17, 0.5), m)
    x = np.arange(0, 17, 0.5)
    expect = 255 * (1 - np.abs((x / m) % 2 - 1))  # 0 at even multiples of m, 255 at odd ones
    assert np.allclose(f, expect, atol=1e-3)
    assert np.all(flow_field(np.full(3, np.inf), m) == 255)


def test_lloyd_step_is_the_weighted_centroid():
    rng = np.random.default_rng(0)
    w, h = 40, 30
    pts = np.concatenate([[[0, 0], [w, 0], [w, h], [0, h]], rng.uniform(2, 28, (12, 2))])
    kind = np.array([FIXED] * 4 + [FREE] * 12)
    weight = rng.random((h, w))
    out = lloyd(pts, kind, weight, iterations=1, margin=0.0)
    labels, owner = voronoi_labels(pts, w, h)
    cell = owner[labels]
    ys, xs = np.mgrid[0:h, 0:w] + 0.5
    for i in range(4, 16):
        sel = cell == i
        c = np.array([(weight * xs)[sel].sum(), (weight * ys)[sel].sum()]) / weight[sel].sum()
        assert np.allclose(out[i], c)
    assert np.array_equal(out[:4], pts[:4])


def test_lloyd_border_points_slide_on_their_side():
    w, h = 50, 40
    pts = np.array([[0, 0], [w, 0], [w, h], [0, h], [0, 5.0], [12.0, 0], [w, 33.0], [40.0, h], [20.0, 20.0]])
    kind = np.array([FIXED] * 4 + [LEFT, TOP, RIGHT, BOTTOM, FREE])
    out = lloyd(pts, kind, np.ones((h, w)), iterations=5)
    assert out[4, 0] == 0 and out[5, 1] == 0 and out[6, 0] == w and out[7, 1] == h
    assert out[4, 1] != 5.0 and out[5, 0] != 12.0  # they did move along the side
    assert 0 < out[8, 0] < w and 0 < out[8, 1] < h


@pytest.mark.parametrize("source", ["random", "example:coffee"])
def test_band_colors_match_the_core_band_statistic(source):
    from lowpoly.color.band import band_colors
    from lowpoly.color.faces import face_colors

    if source == "random":
        img = np.random.default_rng(0).random((90, 120, 3)).astype(np.float32)
    else:
        img = load_image(source)[::3, ::3]
    m, _ = artistic_mesh(img, 700, np.random.default_rng(1))
    a, b = band_colors(m, img), face_colors(m, img, "band")
    assert np.abs(a - b).max() < 2e-3 and np.abs(a - b).mean() < 1e-5


def test_post_colors_noise_and_saturation():
    rng = np.random.default_rng(0)
    cols = rng.uniform(0.2, 0.8, (200, 3))
    a = post_colors(cols, np.random.default_rng(5), noise=4.0)
    b = post_colors(cols, np.random.default_rng(5), noise=4.0)
    assert np.array_equal(a, b)
    dl = srgb_to_lab(a)[:, 0] - srgb_to_lab(cols)[:, 0]
    assert np.abs(dl).max() <= 4.0 + 1e-3 and np.abs(dl).max() > 1.0
    s = post_colors(cols, rng, saturation=1.3)
    chroma = lambda c: np.hypot(*srgb_to_lab(c)[:, 1:].T)  # noqa: E731
    assert np.mean(chroma(s)) > np.mean(chroma(cols))
    assert np.array_equal(post_colors(cols, rng), cols)


def test_interval():
    assert interval(512, 512) == pytest.approx(20.48)
    assert default_points(512, 512) == 25 * 25
