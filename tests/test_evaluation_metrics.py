"""Metrics on hand-made meshes with known values, the measuring of folded meshes, and the SVG parser on ALPS'
published results (skipped when the gallery is not beside the clone)."""

from pathlib import Path

import numpy as np
import pytest

from lowpoly.mesh import Mesh
from lowpoly.metrics import (
    delta_e_oklab,
    evaluate,
    load_result,
    mesh_quality,
    overlaps,
    psnr,
)
from lowpoly.triangulate import orient

GALLERY = Path(__file__).resolve().parents[2] / "shared" / "bench" / "alps-gallery"


def equilateral_strip(n=6):
    """Two rows of equilateral triangles (side 1) — not a rectangle, but every face is equilateral."""
    h = np.sqrt(3) / 2
    bottom = [(i, 0.0) for i in range(n + 1)]
    top = [(i + 0.5, h) for i in range(n)]
    v = np.array(bottom + top)
    faces = [(i, i + 1, n + 1 + i) for i in range(n)] + [(i + 1, n + 2 + i, n + 1 + i) for i in range(n - 1)]
    return Mesh(v, orient(v, np.array(faces)), n + 1, h)


def test_equilateral_mesh_has_fairness_one():
    q = mesh_quality(equilateral_strip())
    assert q["fairness"] == pytest.approx(1.0, abs=1e-12)
    assert q["sa10"] == 0.0
    assert q["min_angle"] == pytest.approx(60.0, abs=1e-9)


def test_right_isosceles_fairness_is_sqrt3_over_2():
    m = Mesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]], 1, 1)
    assert mesh_quality(m)["fairness"] == pytest.approx(np.sqrt(3) / 2, abs=1e-12)


def sliver_rectangle():
    """A 10×4 rectangle fanned around (5, 0.5): the bottom face is a sliver with 5.71° corners."""
    v = np.array([[0, 0], [10, 0], [10, 4], [0, 4], [5, 0.5]], float)
    return Mesh(v, orient(v, np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])), 10, 4)


def test_known_sliver_is_counted():
    m = sliver_rectangle().validate()
    q = mesh_quality(m)
    assert q["sa10"] == pytest.approx(25.0)
    assert q["min_angle"] == pytest.approx(np.degrees(np.arctan(0.5 / 5)), abs=1e-9)


def test_overlapping_pair_is_caught_and_touching_pair_is_not():
    v = np.array([[0, 0], [4, 0], [0, 4], [1, 1], [5, 1], [1, 5]], float)
    assert overlaps(v, np.array([[0, 1, 2], [3, 4, 5]])) == 2
    touching = np.array([[0, 0], [4, 0], [0, 4], [4, 4]], float)
    assert overlaps(touching, np.array([[0, 1, 2], [1, 3, 2]])) == 0
    inside = np.array([[0, 0], [9, 0], [0, 9], [1, 1], [2, 1], [1, 2]], float)
    assert overlaps(inside, np.array([[0, 1, 2], [3, 4, 5]])) == 2


def test_folded_mesh_is_measured_not_rejected():
    from lowpoly.triangulate import delaunay

    rng = np.random.default_rng(1)
    v = np.concatenate([[[0, 0], [10, 0], [10, 4], [0, 4]], rng.uniform([1, 1], [9, 3], (20, 2))])
    m = Mesh(v, delaunay(v), 10, 4).validate()
    far = np.argmax(np.linalg.norm(v[4:] - v[4], axis=1)) + 4
    v2 = v.copy()
    v2[4] = v[far] + 0.1  # moved across many edges: its faces fold over their neighbours
    r = evaluate(Mesh(v2, m.faces, 10, 4), np.full((40, 100, 3), 0.5))
    assert r["valid"] is False and r["overlaps"] > 0
    assert np.isfinite(r["psnr"])


def test_fidelity_known_values():
    a = np.full((8, 8, 3), 0.5)
    assert psnr(a, a + 0.1) == pytest.approx(20.0)
    assert delta_e_oklab(a, a) == 0.0
    m = Mesh([[0, 0], [8, 0], [8, 8], [0, 8]], [[0, 1, 2], [0, 2, 3]], 8, 8, colors=[[0.5] * 3] * 2)
    r = evaluate(m, a)
    assert r["psnr"] == float("inf") and r["ssim"] == pytest.approx(1.0) and r["valid"]


needs_gallery = pytest.mark.skipif(
    not (GALLERY / "alps-results").is_dir(), reason="ALPS gallery not beside the clone"
)


@needs_gallery
def test_alps_svgs_parse_into_near_valid_tilings():
    paths = sorted(GALLERY.glob("alps-results/*/*_borkfest.svg"))
    assert len(paths) == 10
    valid = 0
    for p in paths:
        m = load_result(p)
        assert 508 <= m.n_faces <= 512, p.name
        assert (m.width, m.height) == (512, 512)
        assert abs(m.areas.sum() - 512 * 512) < 1e-3 * 512 * 512  # tiles the canvas up to rounding
        assert 0.7 < mesh_quality(m)["fairness"] <= 1.0
        valid += m.is_valid()
    assert valid >= 8  # the rest hold slivers that collapse at the files' 3-decimal precision


@needs_gallery
def test_alps_fox_is_a_valid_tiling_without_overlaps():
    m = load_result(GALLERY / "alps-results" / "fox" / "fox_borkfest.svg").validate()
    assert overlaps(m.vertices, m.faces) == 0
    assert m.n_faces == 511
