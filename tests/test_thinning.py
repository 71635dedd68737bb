"""Tests of the `thinning` method: candidates, the adaptive-thinning ranking, meshes for any K or F, the
lightness contrast, the weight map, the CLI flags and determinism."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly.cli import main
from lowpoly.color.contrast import contrast_residual, contrast_targets, enhance_contrast, solve_lightness
from lowpoly.color.faces import face_colors
from lowpoly.color.space import srgb_to_lab
from lowpoly.errors import InputError
from lowpoly.image import load_image
from lowpoly.mesh import Mesh
from lowpoly.pipeline import stylize
from lowpoly.render.raster import face_ids
from lowpoly.sampling.superpixels import superpixel_junctions
from lowpoly.thinning import kernel, rank
from lowpoly.thinning.ranking import _adjacent_faces, _levels
from lowpoly.triangulate import delaunay


@pytest.fixture(scope="module")
def photo() -> np.ndarray:
    return np.ascontiguousarray(load_image("example:astronaut")[::6, ::6])  # 86×86


@pytest.fixture(scope="module")
def ranking(photo):
    return rank(photo, n_superpixels=250)


def _random_points(rng, n, w, h):
    inner = rng.uniform([1, 1], [w - 1, h - 1], size=(n, 2))
    border = np.array([[rng.uniform(2, w - 2), 0], [w, rng.uniform(2, h - 2)], [rng.uniform(2, w - 2), h]])
    return np.concatenate([[[0, 0], [w, 0], [w, h], [0, h]], border, inner])


# -- candidates ----------------------------------------------------------------------------------------
def test_junctions_of_four_quadrants():
    lab = np.zeros((40, 60), np.int32)
    lab[:20, 30:] = 1
    lab[20:, :30] = 2
    lab[20:, 30:] = 3
    pts = superpixel_junctions(np.zeros((40, 60, 3), np.float32), labels=lab)
    assert (pts[:4] == [[0, 0], [60, 0], [60, 40], [0, 40]]).all()
    rest = {tuple(p) for p in pts[4:]}
    assert rest == {(30.0, 20.0), (30.0, 0.0), (30.0, 40.0), (0.0, 20.0), (60.0, 20.0)}


def test_junctions_on_a_photo(photo):
    h, w = photo.shape[:2]
    pts = superpixel_junctions(photo, 250)
    assert len(np.unique(pts, axis=0)) == len(pts)
    assert (
        (pts[:, 0] >= 0).all()
        and (pts[:, 0] <= w).all()
        and (pts[:, 1] >= 0).all()
        and (pts[:, 1] <= h).all()
    )
    on_border = (pts[:, 0] == 0) | (pts[:, 0] == w) | (pts[:, 1] == 0) | (pts[:, 1] == h)
    inner = pts[~on_border]
    gap = np.minimum(np.minimum(inner[:, 0], w - inner[:, 0]), np.minimum(inner[:, 1], h - inner[:, 1]))
    assert gap.min() >= 1.0  # no sliver against the border
    assert 150 < len(pts) < 800  # about two junctions per superpixel
    assert np.all(pts * 2 == np.round(pts * 2))  # on the half-pixel lattice


# -- the kernel ------------------------------------------------------------------------------------------
@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.booleans())
def test_kernel_pixels_partition_the_image(seed, lattice):
    """Over a tiling, every pixel centre is counted by exactly one face, ties on edges and at vertices too
    (candidates on the half-pixel lattice put many pixel centres exactly on edges)."""
    h, w = 70, 86
    rng = np.random.default_rng(seed)
    pts = _random_points(rng, 60, w, h)
    if lattice:
        pts = np.unique(np.round(pts * 2) / 2, axis=0)
    grid = np.array([[x + 0.5, y + 0.5] for x in (10, 20, 30) for y in (10, 20, 30)])  # pixel centres
    pts = np.unique(np.concatenate([pts, grid, [[25.0, 0.0], [0.0, 15.5]]]), axis=0)
    faces = delaunay(pts)
    count = np.zeros((h, w), np.int64)
    spans = np.zeros(3 * (h + 2), np.int64)
    for a, b, c in faces:
        ns = kernel._spans(pts[a, 0], pts[a, 1], pts[b, 0], pts[b, 1], pts[c, 0], pts[c, 1], w, h, spans)
        for y, x0, x1 in spans[: 3 * ns].reshape(-1, 3):
            count[y, x0 : x1 + 1] += 1
    assert (count == 1).all()


def test_kernel_colors_match_the_core(photo):
    h, w = photo.shape[:2]
    pts = _random_points(np.random.default_rng(5), 60, w, h)
    m = Mesh(pts, delaunay(pts), w, h)
    flat = np.ascontiguousarray(photo.reshape(-1, 3))
    cols, errs = kernel.face_colors_errors(
        pts[:, 0].copy(), pts[:, 1].copy(), m.faces, flat, kernel.lightness_u8(flat), w, h, False
    )
    np.testing.assert_allclose(cols, face_colors(m, photo, "mean"), atol=1e-5)
    ids = face_ids(m, w, h).ravel()
    ref = np.bincount(ids, np.abs(flat - cols[ids]).sum(axis=1), minlength=m.n_faces)
    np.testing.assert_allclose(errs, ref, rtol=1e-4, atol=1e-3)


def test_band_colors_close_to_the_core(photo):
    h, w = photo.shape[:2]
    pts = _random_points(np.random.default_rng(2), 30, w, h)
    m = Mesh(pts, delaunay(pts), w, h)
    flat = np.ascontiguousarray(photo.reshape(-1, 3))
    cols, _ = kernel.face_colors_errors(
        pts[:, 0].copy(), pts[:, 1].copy(), m.faces, flat, kernel.lightness_u8(flat), w, h, True
    )
    assert np.abs(cols - face_colors(m, photo, "band")).max() < 0.03  # 256-bin lightness quantiles


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000))
def test_earclip_removal_gives_the_delaunay_of_the_rest(seed):
    """Removing a vertex and ear-clipping its hole (its one-ring, often non-convex) gives exactly the
    Delaunay triangulation of the remaining points."""
    rng = np.random.default_rng(seed)
    pts = _random_points(rng, 30, 50, 40)
    faces = delaunay(pts)
    v = int(rng.integers(7, len(pts)))
    star = faces[(faces == v).any(axis=1)]
    nxt = {}
    for t in star:
        r = list(t).index(v)
        nxt[t[(r + 1) % 3]] = t[(r + 2) % 3]
    ring = [next(iter(nxt))]
    while len(ring) < len(nxt):
        ring.append(nxt[ring[-1]])
    rest = np.delete(np.arange(len(pts)), v)
    ref = {tuple(sorted(rest[t])) for t in delaunay(pts[rest])}
    px, py = pts[:, 0].copy(), pts[:, 1].copy()
    out = np.empty((len(ring), 3), np.int64)
    for nt in (
        kernel.earclip_delaunay(px, py, np.array(ring), len(ring), out),
        kernel.earclip_power(px, py, np.array(ring), len(ring), px[v], py[v], out),
    ):
        assert nt == len(ring) - 2
        mine = {tuple(sorted(t)) for t in faces if v not in t} | {tuple(sorted(t)) for t in out[:nt]}
        assert mine == ref


def test_thinning_matches_brute_force():
    """Each greedy step removes the point whose removal raises the global error (Eq. 1) least, the cost being
    exactly that increase: checked against re-triangulating everything from scratch."""
    rng = np.random.default_rng(3)
    w = h = 24
    img = rng.random((h, w, 3)).astype(np.float32)
    pts = _random_points(rng, 14, w, h)
    flat = np.ascontiguousarray(img.reshape(-1, 3))
    light = kernel.lightness_u8(flat)
    r = rank(img, points=pts, min_pixels=0, stat="mean")

    def error(idx):
        p = pts[idx]
        _, e = kernel.face_colors_errors(
            p[:, 0].copy(), p[:, 1].copy(), delaunay(p), flat, light, w, h, False
        )
        return e.sum()

    alive = list(range(len(pts)))
    removed = r.order[::-1][: len(pts) - 4]
    for v in removed:
        base = error(alive)
        costs = {u: error([q for q in alive if q != u]) - base for u in alive if u >= 4}
        best = min(costs, key=costs.get)
        assert costs[v] == pytest.approx(costs[best], abs=1e-6)
        assert r.costs[v] == pytest.approx(costs[v], rel=1e-6, abs=1e-6)
        alive.remove(v)


# -- the ranking --------------------------------------------------------------------------------------
def test_ranking_is_a_permutation_with_corners_first(ranking):
    M = ranking.n_candidates
    assert sorted(ranking.order.tolist()) == list(range(M))
    assert set(ranking.order[:4].tolist()) == set(np.flatnonzero(ranking.is_corner).tolist()) == {0, 1, 2, 3}
    assert np.isinf(ranking.costs[:4]).all()


def test_ranking_is_deterministic(photo, ranking):
    again = rank(photo, n_superpixels=250)
    assert np.array_equal(again.order, ranking.order) and np.array_equal(again.points, ranking.points)


def test_coarse_levels_barely_change_the_ranking(photo):
    exact = rank(photo, n_superpixels=250, min_pixels=0)
    coarse = rank(photo, n_superpixels=250, min_pixels=8)  # levels from about 115 vertices down
    assert sorted(exact.order.tolist()) == sorted(coarse.order.tolist())
    k = 60
    assert len(set(exact.order[:k]) & set(coarse.order[:k])) >= 0.6 * k


def test_levels_subsample_the_image(photo):
    imgs, lights, offs, ws, hs, scales, switch, *_ = _levels(photo, 32)
    assert scales[:3].tolist() == [1.0, 2.0, 4.0] and (np.diff(switch[1:]) < 0).all()
    lvl1 = imgs[offs[1] : offs[1] + ws[1] * hs[1]].reshape(hs[1], ws[1], 3)
    np.testing.assert_array_equal(lvl1, photo[1::2, 1::2])


def test_thinning_beats_uniform_choice(photo, ranking):
    """The ranked points approximate the image better than the same number of candidates taken at random."""
    from lowpoly.metrics import psnr
    from lowpoly.render.raster import render

    k = 80
    ours = psnr(render(ranking.mesh(k, stat="mean")), photo)
    rng = np.random.default_rng(0)
    pick = np.concatenate([[0, 1, 2, 3], 4 + rng.choice(ranking.n_candidates - 4, k - 4, replace=False)])
    pts = ranking.points[pick]
    m = Mesh(pts, delaunay(pts), photo.shape[1], photo.shape[0])
    m = m.replace(colors=face_colors(m, photo, "mean"))
    assert ours > psnr(render(m), photo) + 0.5


# -- meshes for any K or F ------------------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(st.data())
def test_every_k_gives_a_valid_mesh(ranking, data):
    k = data.draw(st.integers(4, ranking.n_candidates))
    m = ranking.mesh(k)  # validates and checks F = 2n − h − 2
    assert m.n_vertices == k
    chosen = {tuple(p) for p in m.vertices}
    assert chosen == {tuple(p) for p in ranking.points[ranking.order[:k]]}


@settings(max_examples=30, deadline=None)
@given(st.data())
def test_every_face_count_is_exact(ranking, data):
    f = data.draw(st.integers(2, ranking.max_faces()))
    assert ranking.mesh(faces=f).n_faces == f


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 40), st.integers(2, 40), st.integers(0, 1000), st.data())
def test_any_image_size_and_count(h, w, seed, data):
    img = np.random.default_rng(seed).random((h, w, 3)).astype(np.float32)
    r = rank(img, n_superpixels=60)
    assert sorted(r.order.tolist()) == list(range(r.n_candidates))
    f = data.draw(st.integers(2, r.max_faces()))
    assert r.mesh(faces=f, contrast=5.0).n_faces == f
    k = data.draw(st.integers(4, r.n_candidates))
    assert r.mesh(k).n_vertices == k


def test_faces_without_border_candidates_left():
    """When no border candidate remains to fix the parity, a new border midpoint is added."""
    rng = np.random.default_rng(4)
    img = rng.random((32, 32, 3)).astype(np.float32)
    pts = np.concatenate([[[0, 0], [32, 0], [32, 32], [0, 32]], rng.uniform(3, 29, (20, 2))])
    r = rank(img, points=pts)
    for f in range(2, r.max_faces() + 1):
        assert r.mesh(faces=f).n_faces == f


def test_bad_candidates_are_input_errors():
    img = np.zeros((64, 64, 3), np.float32)
    t = np.linspace(0, 2 * np.pi, 120, endpoint=False)
    fan = np.stack([32 + 30 * np.cos(t), 32 + 30 * np.sin(t)], 1)
    corners = [[0, 0], [64, 0], [64, 64], [0, 64]]
    with pytest.raises(InputError, match="neighbours"):
        rank(img, points=np.concatenate([corners, fan, [[32.0, 32.0]]]))
    with pytest.raises(InputError, match="corners"):
        rank(img, points=fan)
    with pytest.raises(InputError):
        rank(img, criterion="global")


def test_bad_counts_are_input_errors(ranking):
    for bad in (3, ranking.n_candidates + 1, 2.5, True):
        with pytest.raises(InputError):
            ranking.mesh(bad)
    for bad in (1, ranking.max_faces() + 1):
        with pytest.raises(InputError):
            ranking.mesh(faces=bad)
    with pytest.raises(InputError):
        ranking.mesh(10, faces=12)
    with pytest.raises(InputError):
        ranking.mesh(10, contrast=-1)


def test_palette_mapping(ranking):
    from lowpoly.color.palette import parse_palette

    pal = parse_palette("borkfest")
    m = ranking.mesh(faces=100, contrast=6, palette=pal)
    assert m.palette is pal and np.allclose(m.colors, pal.colors[m.palette_index])


# -- contrast (Sec. 4) --------------------------------------------------------------------------------
@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.floats(1.0, 30.0))
def test_contrast_solves_the_least_squares_system(seed, l_min):
    rng = np.random.default_rng(seed)
    pts = _random_points(rng, 25, 50, 40)
    tri = delaunay(pts)
    pairs = _adjacent_faces(tri, len(pts))
    L = rng.uniform(20, 80, len(tri))
    new = solve_lightness(L, pairs, l_min)
    d = contrast_targets(L, pairs, l_min)
    # the dense least-squares solution of Eq. 4
    n, m = len(L), len(pairs)
    A = np.zeros((m + n, n))
    A[np.arange(m), pairs[:, 0]] = 1
    A[np.arange(m), pairs[:, 1]] = -1
    A[m + np.arange(n), np.arange(n)] = 1
    ref = np.linalg.lstsq(A, np.concatenate([d, L]), rcond=None)[0]
    np.testing.assert_allclose(new, ref, atol=1e-6)
    assert contrast_residual(new, L, pairs, d) <= contrast_residual(L, L, pairs, d) + 1e-9


def test_contrast_raises_differences_toward_l_min(ranking):
    m0 = ranking.mesh(faces=200)
    pairs = _adjacent_faces(m0.faces, m0.n_vertices)
    L0 = srgb_to_lab(m0.colors)[:, 0]
    prev = np.minimum(np.abs(L0[pairs[:, 0]] - L0[pairs[:, 1]]), 10).mean()
    for l_min in (5.0, 10.0, 20.0):
        m = ranking.mesh(faces=200, contrast=l_min)
        assert np.array_equal(m.faces, m0.faces)
        assert (m.colors >= 0).all() and (m.colors <= 1).all()
        L = srgb_to_lab(m.colors)[:, 0]
        short = np.minimum(np.abs(L[pairs[:, 0]] - L[pairs[:, 1]]), 10).mean()
        assert short > prev  # more of each pair's difference reaches the wanted minimum
        prev = short
        lab0 = srgb_to_lab(m0.colors)
        d = contrast_targets(lab0[:, 0], pairs, l_min)
        assert contrast_residual(L, lab0[:, 0], pairs, d) < contrast_residual(
            lab0[:, 0], lab0[:, 0], pairs, d
        )


def test_contrast_off_keeps_colors():
    cols = np.random.default_rng(0).random((5, 3))
    assert np.array_equal(enhance_contrast(cols, np.array([[0, 1], [1, 2]]), 0.0), cols)


# -- the weight map (Sec. 5) -----------------------------------------------------------------------------
def _mask(shape, box):
    m = np.zeros(shape)
    (y0, y1), (x0, x1) = box
    m[y0:y1, x0:x1] = 1.0
    return m


def _inside(points, box):
    (y0, y1), (x0, x1) = box
    return (points[:, 0] >= x0) & (points[:, 0] < x1) & (points[:, 1] >= y0) & (points[:, 1] < y1)


def test_painted_region_keeps_all_its_vertices(photo, ranking):
    box = ((10, 40), (40, 80))
    mask = _mask(photo.shape[:2], box)
    painted = _inside(ranking.points, box)
    for k in (int(painted.sum()) + 4, 120):
        m = ranking.mesh(k, weights=mask)
        assert m.n_vertices == k
        assert _inside(m.vertices, box).sum() == painted.sum()  # every sampled vertex there is kept
        plain = ranking.mesh(k)
        assert _inside(plain.vertices, box).sum() < painted.sum()


def test_soft_weights_add_vertices(photo, ranking):
    box = ((10, 40), (40, 80))
    mask = _mask(photo.shape[:2], box)
    k = 60
    base = _inside(ranking.mesh(k).vertices, box).sum()
    scaled = _inside(ranking.mesh(k, weights=mask, weight_mode="scale").vertices, box).sum()
    reranked = rank(photo, n_superpixels=250, weights=mask, gain=8.0)
    rank_time = _inside(reranked.mesh(k).vertices, box).sum()
    assert scaled > base and rank_time > base


def test_weights_from_a_file(tmp_path, photo, ranking):
    from PIL import Image

    box = ((10, 40), (40, 80))
    p = tmp_path / "mask.png"
    Image.fromarray((_mask((172, 172), ((20, 80), (80, 160))) * 255).astype(np.uint8)).save(p)  # 2× the size
    m = ranking.mesh(100, weights=str(p))
    assert _inside(m.vertices, box).sum() == _inside(ranking.points, box).sum()
    with pytest.raises(InputError):
        ranking.mesh(50, weights=np.full((4, 4), np.nan))
    with pytest.raises(InputError):
        ranking.mesh(50, weights=str(tmp_path / "missing.png"))


# -- the method, the pipeline and the CLI ------------------------------------------------------------
def test_stylize_points_and_faces():
    m = stylize("example:coffee", method="thinning", faces=None, points=150, size=96, n_superpixels=300)
    assert m.n_vertices == 150 and m.is_valid() and m.width == 600
    m2 = stylize(
        "example:coffee",
        method="thinning",
        faces=160,
        contrast=8.0,
        palette="eulbink",
        size=96,
        n_superpixels=300,
    )
    assert m2.n_faces == 160
    m3 = stylize(
        "example:coffee",
        method="thinning",
        faces=160,
        contrast=8.0,
        palette="eulbink",
        size=96,
        n_superpixels=300,
    )
    assert np.array_equal(m2.vertices, m3.vertices) and np.array_equal(m2.colors, m3.colors)


def test_cli_flags(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "a.svg"
    mask = tmp_path / "m.png"
    Image.fromarray(np.full((20, 20), 255, np.uint8)).save(mask)
    rc = main(
        [
            "stylize",
            "example:camera",
            "-o",
            str(out),
            "--method",
            "thinning",
            "--points",
            "120",
            "--contrast",
            "6",
            "--size",
            "80",
            "--superpixels",
            "250",
            "-q",
        ]
    )
    assert rc == 0 and out.exists()
    rc = main(
        [
            "stylize",
            "example:camera",
            "-o",
            str(tmp_path / "b.json"),
            "--method",
            "thinning",
            "--faces",
            "99",
            "--weights",
            str(mask),
            "--size",
            "80",
            "--superpixels",
            "250",
            "-q",
        ]
    )
    assert rc == 0
    from lowpoly.export import load

    assert load(tmp_path / "b.json").n_faces == 99
    capsys.readouterr()
    for args in (
        ["--points", "50", "--faces", "60"],
        ["--points", "2"],
        ["--weights", str(tmp_path / "no.png")],
        ["--contrast", "-3"],
    ):
        bad = tmp_path / "bad.svg"
        rc = main(
            [
                "stylize",
                "example:camera",
                "-o",
                str(bad),
                "--method",
                "thinning",
                "--size",
                "64",
                "--superpixels",
                "150",
                "-q",
                *args,
            ]
        )
        err = capsys.readouterr().err
        assert rc == 2 and not bad.exists() and err.count("\n") == 1 and "Traceback" not in err
    rc = main(["stylize", "example:camera", "-o", str(tmp_path / "c.svg"), "--points", "50", "-q"])
    assert rc == 2  # --points belongs to --method thinning
