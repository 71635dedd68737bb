"""The faithful fit (`lowpoly.optimize.fit`, method `fit`): closed-form colors equal brute-force ones, every
step is a valid tiling with the same face count, flips and relocations lower the error."""

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lowpoly import stylize
from lowpoly.errors import InputError
from lowpoly.mesh import Mesh
from lowpoly.metrics import psnr
from lowpoly.optimize.fit import error_flips, fit, lsq_colors, mean_colors, relocate
from lowpoly.optimize.raster import _classified, _edge_lines, _pairs
from lowpoly.render import render
from lowpoly.triangulate import delaunay
from tests.test_fuzz import _check, cases


def _mesh(n=14, size=24, seed=0):
    """Random float positions (border ones too), so no pixel centre or sample lies on an edge."""
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(2, size - 2, (4, 2)), axis=1)
    z, s = np.zeros(2), np.full(2, float(size))
    sides = [np.c_[t[0], z], np.c_[s, t[1]], np.c_[t[2], s], np.c_[z, t[3]]]
    corners = [[0, 0], [size, 0], [size, size], [0, size]]
    pts = np.concatenate([corners, *sides, rng.uniform(1.5, size - 1.5, (n, 2))])
    return Mesh(pts, delaunay(pts), size, size)


def _image(size=24, seed=0):
    """Smooth shapes plus noise: faces see different colors, and no face is flat."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size] + 0.5
    img = np.stack([x / size, (x - size / 3) ** 2 + (y - size / 2) ** 2 < (size / 4) ** 2, y / size], 2)
    return np.clip(0.7 * img + 0.15 + 0.1 * rng.standard_normal(img.shape), 0, 1).astype(np.float32)


def _inside(tri, px, py):
    """Points strictly inside a positive triangle (random float vertices: no sample lies on an edge)."""
    ok = np.ones(px.shape, bool)
    for k in range(3):
        p, q = tri[k], tri[(k + 1) % 3]
        ok &= (q[0] - p[0]) * (py - p[1]) - (q[1] - p[1]) * (px - p[0]) > 0
    return ok


def _brute_mean(mesh, img):
    """Mean of the pixels whose centres a face holds; a face that holds none takes the pixel under its
    centroid (as `face_colors` documents)."""
    h, w = img.shape[:2]
    py, px = np.mgrid[0:h, 0:w] + 0.5
    out = []
    for f in mesh.faces:
        inside = _inside(mesh.vertices[f], px, py)
        c = mesh.vertices[f].mean(0).astype(int)
        out.append(img[inside].mean(0) if inside.any() else img[c[1], c[0]])
    return np.array(out)


def _brute_lsq(mesh, img, s=4):
    """Dense least squares: A[p, f] = share of pixel p's s×s samples inside face f."""
    h, w = img.shape[:2]
    A = np.zeros((h * w, mesh.n_faces))
    off = (np.arange(s) + 0.5) / s
    for f, face in enumerate(mesh.faces):
        tri = mesh.vertices[face]
        for j in off:
            for i in off:
                py, px = np.mgrid[0:h, 0:w].astype(float)
                A[:, f] += _inside(tri, px + i, py + j).ravel() / s**2
    sol = np.linalg.lstsq(A, img.reshape(-1, 3).astype(np.float64), rcond=None)[0]
    return np.clip(sol, 0, 1), A


def test_mean_colors_equal_brute_force_means():
    m, img = _mesh(), _image()
    assert np.allclose(mean_colors(m, img), _brute_mean(m, img), atol=1e-6)


def test_step_colors_from_row_sums_equal_brute_force_means():
    """The colors each fit step renders with (from the photo's row prefix sums) are the pixel-centre means."""
    from lowpoly.optimize.fit import _prefix_sums, _step_colors

    m, img = _mesh(), _image()
    got = _step_colors(m, img, _prefix_sums(img.astype(np.float64)))
    assert np.allclose(got, _brute_mean(m, img), atol=1e-6)


def test_lsq_colors_equal_brute_force_least_squares_and_minimise_the_render_error():
    m, img = _mesh(seed=3), _image(seed=3)
    want, A = _brute_lsq(m, img)
    assert np.linalg.matrix_rank(A) == m.n_faces  # the brute-force solution is unique
    got = lsq_colors(m, img)
    assert np.allclose(got, want, atol=1e-5)
    # the render that measures PSNR is exactly A @ colors, so these colors beat the means there
    assert np.allclose(render(m.replace(colors=got)).reshape(-1, 3), A @ got, atol=1e-5)
    assert psnr(render(m.replace(colors=got)), img) >= psnr(
        render(m.replace(colors=mean_colors(m, img))), img
    )


def test_every_step_is_valid_with_the_same_face_count_and_the_error_falls():
    m, img = _mesh(n=20, size=32, seed=1), _image(size=32, seed=1)
    seen = []

    def check(step, mesh):
        assert mesh.n_faces == m.n_faces
        assert mesh.is_valid(), (step, mesh.problems())
        assert np.allclose(mesh.colors, _brute_mean(mesh, img), atol=1e-6)
        seen.append(step)

    out = fit(m, img, steps=24, flip_every=4, relocate_every=8, relocate_share=0.1, callback=check)
    assert seen == list(range(24))
    assert out.n_faces == m.n_faces and out.is_valid()
    assert np.allclose(out.colors, _brute_lsq(out, img)[0], atol=1e-5)  # final colors: least squares
    start = psnr(render(m.replace(colors=lsq_colors(m, img))), img)
    assert psnr(render(out), img) > start + 0.3


def test_error_flips_lower_the_pixel_error_and_keep_the_tiling():
    m, img = _mesh(n=30, size=32, seed=2), _image(size=32, seed=2)
    faces, made = error_flips(m.vertices, m.faces, img, min_area=0.5)
    assert made > 0
    new = m.replace(faces=faces).validate()
    assert new.n_faces == m.n_faces

    def sse(mesh):
        return float(((render(mesh.replace(colors=_brute_mean(mesh, img)), supersample=1) - img) ** 2).sum())

    assert sse(new) < sse(m)


def test_relocate_keeps_the_face_count_and_validity():
    m, img = _mesh(n=30, size=32, seed=4), _image(size=32, seed=4)
    out = relocate(m, img, 4)
    assert out.n_faces == m.n_faces and out.is_valid()
    assert not np.array_equal(out.vertices, m.vertices)


def test_compiled_pair_split_matches_the_torch_one():
    m = _mesh(n=25, size=40, seed=5)
    v = torch.tensor(m.vertices * 0.75 + 0.3, dtype=torch.float32)  # off the pixel grid, partly outside
    tri = v[torch.tensor(m.faces)]
    n, o = _edge_lines(tri)
    coef = torch.cat([n.reshape(-1, 6), o], 1)
    fid, px, py = _pairs(tri, 33, 29)
    c = coef[fid]
    cx, cy = px + 0.5, py + 0.5
    d = torch.minimum(
        torch.minimum(c[:, 0] * cx + c[:, 1] * cy - c[:, 6], c[:, 2] * cx + c[:, 3] * cy - c[:, 7]),
        c[:, 4] * cx + c[:, 5] * cy - c[:, 8],
    )
    inner, band = d >= 0.5, (d > -0.5) & (d < 0.5)
    inf, inp, bf, bp, bx, by = _classified(tri, coef, 33, 29)
    pix = py * 33 + px

    def pairs(f, p):
        return set(zip(f.tolist(), p.tolist(), strict=True))

    assert pairs(inf, inp) == pairs(fid[inner], pix[inner])
    assert pairs(bf, bp) == pairs(fid[band], pix[band])
    assert torch.equal(bx, (bp % 33).float() + 0.5) and torch.equal(by, (bp // 33).float() + 0.5)


def test_method_fit_exact_faces_valid_and_palette():
    img = _image(size=48, seed=6)
    m = stylize(img, method="fit", faces=60, size=None, steps=8, n_superpixels=300)
    assert m.n_faces == 60 and m.is_valid()
    p = stylize(img, method="fit", faces=60, size=None, steps=4, palette="slowly", n_superpixels=300)
    assert p.n_faces == 60 and p.palette is not None
    assert np.allclose(p.colors, p.palette.colors[p.palette_index])


@pytest.mark.parametrize("bad", [dict(steps=-1), dict(solve="median"), dict(min_angle=70), dict(seconds=0)])
def test_method_fit_refuses_bad_options(bad):
    with pytest.raises(InputError):
        stylize(_image(size=32), method="fit", faces=20, size=None, **bad)


@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large]
)
@given(cases(methods=("fit",)), st.integers(0, 4))
def test_fit_any_input_gives_a_valid_mesh_or_a_clear_refusal(case, steps):
    _check({**case, "steps": steps})


def _brute_sums(tri, img):
    """Pixel-centre count and squared error about the mean of a triangle (any orientation)."""
    h, w = img.shape[:2]
    py, px = np.mgrid[0:h, 0:w] + 0.5
    (x0, y0), (x1, y1), (x2, y2) = tri
    t = tri if (x1 - x0) * (y2 - y0) > (y1 - y0) * (x2 - x0) else tri[[0, 2, 1]]
    inside = _inside(t, px, py)
    x = img[inside].astype(np.float64)
    return inside.sum(), float(((x - x.mean(0)) ** 2).sum()) if len(x) else 0.0


def test_triangle_sums_equal_the_brute_force_ones():
    from lowpoly.optimize.fit import _prefix_sums, _triangle_sums

    rng = np.random.default_rng(7)
    img = rng.random((30, 40, 3))
    tri = rng.uniform(-4.3, 44.1, (200, 3, 2))  # partly outside the image, both orientations
    cnt, sse = _triangle_sums(tri, *_prefix_sums(img))
    for t, c, s in zip(tri, cnt, sse, strict=True):
        bc, bs = _brute_sums(t, img)
        assert c == bc and s == pytest.approx(bs, abs=1e-8)


def test_relocation_moves_vertices_to_the_detail_and_lowers_the_error_exactly():
    """Vertices spread evenly over an image whose detail is all in one corner: the moves go there; with
    ``accept=1`` the pixel-centre error about the faces' means falls (each move is taken only when its exact
    gain beats its exact cost, and the moves touch disjoint faces)."""
    from lowpoly.optimize.fit import _prefix_sums, _triangle_sums

    m = _mesh(n=40, size=48, seed=3)
    rng = np.random.default_rng(3)
    img = np.full((48, 48, 3), 0.5, np.float32)
    img[:16, :16] = rng.random((16, 16, 3))  # all the detail in the top-left corner
    out = relocate(m, img, 8, accept=1.0)
    assert out.n_faces == m.n_faces and out.is_valid()

    sums = _prefix_sums(img.astype(np.float64))

    def sse(mesh):
        return _triangle_sums(mesh.vertices[mesh.faces].astype(np.float64), *sums)[1].sum()

    assert sse(out) < sse(m)
    corner = lambda mesh: int(((mesh.vertices < 16).all(1)).sum())  # noqa: E731
    assert corner(out) > corner(m)
    default = relocate(m, img, 8)  # the default also takes moves that pay half their cost at once
    assert default.n_faces == m.n_faces and default.is_valid() and corner(default) >= corner(out)
