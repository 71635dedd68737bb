"""Patchwork: pieces are the patches grown by exactly the seam allowance; page tiling; crochet plans."""

from __future__ import annotations

import re

import numpy as np
import pytest
import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st

from lowpoly.fabricate import crochet, fabricate, patchwork

from .fabricate_meshes import grid_mesh, random_mesh


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), seam=st.floats(0.5, 20.0), smooth=st.booleans())
@example(seed=55, seam=9.0, smooth=False)  # q lands 1.003e-6 mm outside: GEOS rounding, within `tol`
def test_pieces_are_patches_grown_by_exactly_the_seam(seed, seam, smooth):
    m = random_mesh(seed, smooth=smooth)
    limit = 2.0
    p = patchwork.plan(m, 500, seam_mm=seam, mitre_limit=limit)
    # GEOS builds mitred offsets in floating point: ~1e-4 mm off on a 500 mm design, so compare to
    # 1e-6 of the design width (0.5 µm), far below anything a cutter or a pair of scissors can see
    tol = 1e-6 * 500
    assert len(p.cut_pieces) == len(p.patches)
    for patch, cut in zip(p.patches, p.cut_pieces, strict=True):
        poly = patch.polygon
        # (1) no cut line comes closer to the patch than the allowance ...
        boundary = shapely.get_coordinates(cut.boundary)
        assert shapely.distance(shapely.points(boundary), poly).min() >= seam - tol
        # (2) ... and every point within the allowance is in the piece (the piece holds the round offset) ...
        assert cut.buffer(tol).contains(poly.buffer(seam, quad_segs=8))
        # (3) ... and it holds nothing beyond the untrimmed mitred offset:
        # round offset ⊆ piece ⊆ mitred offset
        full = poly.buffer(seam, join_style="mitre", mitre_limit=1e4)
        assert cut.difference(full).area < 1e-6 * cut.area
        # the trimmed corners stay near the patch (within a few allowances, not a long spike)
        assert shapely.distance(shapely.points(boundary), poly).max() <= seam * limit * 1.5
        # (4) along each straight side the seam line is exactly `seam` out:
        # the side's midpoint, moved out by `seam`, lies on the cut line
        ext = np.asarray(poly.exterior.coords)
        for a, b in zip(ext[:-1], ext[1:], strict=False):
            d = b - a
            if np.linalg.norm(d) < 4 * seam:  # short sides may be swallowed by the neighbours' mitres
                continue
            nrm = np.array([d[1], -d[0]]) / np.linalg.norm(d)
            mid = (a + b) / 2
            outward = nrm if not poly.contains(shapely.Point(mid + 1e-3 * nrm)) else -nrm
            q = shapely.Point(mid + seam * outward)
            if poly.distance(q) >= seam - 1e-9:  # not folded back into a concave corner
                # on the cut line, unless a neighbouring corner's (trimmed) mitre covers it: with a large
                # allowance on a small patch that happens, and then q is within the mitre's reach
                if cut.boundary.distance(q) >= tol:  # the same GEOS tolerance as checks (1)–(3)
                    assert cut.contains(q)
                    reach = np.linalg.norm(ext[:-1] - np.array([q.x, q.y]), axis=1).min()
                    assert reach <= limit * seam * 1.5


def test_zero_seam_gives_the_patches_themselves():
    m = random_mesh(1)
    p = patchwork.plan(m, 300, seam_mm=0)
    assert all(c.equals(x.polygon) for c, x in zip(p.cut_pieces, p.patches, strict=True))


def test_template_layout_keeps_pieces_apart():
    m = random_mesh(2)
    p = patchwork.plan(m, 300)
    placed = [shapely.affinity.translate(c, *o) for c, o in zip(p.cut_pieces, p.offsets, strict=True)]
    lw, lh = p.layout_size
    for k, g in enumerate(placed):
        x0, y0, x1, y1 = g.bounds
        assert x0 >= -1e-9 and y0 >= -1e-9 and x1 <= lw + 1e-9 and y1 <= lh + 1e-9
        for h in placed[k + 1 :]:
            assert g.distance(h) > 0


@pytest.mark.parametrize("overlap", [0.0, 15.0])
def test_tiles_cover_the_layout_with_the_overlap(overlap):
    origins, (nx, ny), (sx, sy) = patchwork.tiles((700, 450), (190, 267), overlap)
    assert len(origins) == nx * ny
    boxes = [shapely.box(x, y, x + 190, y + 267) for x, y, _, _ in origins]
    assert shapely.union_all(boxes).contains(shapely.box(0, 0, 700, 450))
    assert sx == pytest.approx(190 - overlap)
    left, right = boxes[0], boxes[1]
    assert left.intersection(right).area == pytest.approx(overlap * 267)


def test_patchwork_files(tmp_path):
    m = random_mesh(6)
    rep = fabricate(m, "patchwork", 400, tmp_path / "p", page="letter", seam_mm=5)
    out = tmp_path / "p"
    pdf = (out / "patchwork.pdf").read_bytes()
    boxes = set(re.findall(rb"/MediaBox \[ ([\d. ]+) \]", pdf))
    assert boxes == {b"0 0 612 792"}  # every page is US Letter in points: the templates print at 1:1
    assert len(re.findall(rb"/MediaBox", pdf)) == rep["pages_total"]
    assert pdf.startswith(b"%PDF") and pdf.count(b"/Type /Page\n") + pdf.count(b"/Type /Page ") >= 3
    p = patchwork.plan(m, 400, seam_mm=5)
    origins, grid, _ = patchwork.tiles(rep["template_layout_mm"], (215.9 - 20, 279.4 - 30), 15.0)
    assert rep["template_pages"] == len(origins)
    rows = (out / "cutting-list.csv").read_text().splitlines()
    assert len(rows) == 1 + rep["patches"]
    assert [f["patches"] for f in rep["fabrics"]] == [
        sum(x.group == g for x in p.patches) for g in range(len(p.colors))
    ]
    assert "stroke-dasharray" in (out / "patchwork-templates.svg").read_text()


# -- crochet -----------------------------------------------------------------------------------------------
def test_crochet_assembly_order_and_edges():
    m = random_mesh(7)
    p = crochet.plan(m, 600)
    assert sorted(p.order.tolist()) == list(range(m.n_faces))
    assert p.number[p.order[0]] == 1
    for f in p.order[1:]:  # every later piece is sewn to a piece already placed
        assert p.joins[f] and max(p.joins[f]) < p.number[f]
    scale = 600 / m.width
    assert np.allclose(np.sort(p.edges_cm, axis=1), np.sort(m.edge_lengths, axis=1) * scale / 10)


def test_tapestry_changes_counted_per_row():
    # left half color 0, right half color 1: one change in every row of the grid
    m = grid_mesh(2, 1, lambda i, j, k: i)
    p = crochet.plan(m, 200, stitch_cm=1.0, row_cm=1.0)  # 20 x 10 stitches
    assert p.grid.shape == (10, 20)
    assert p.tapestry_changes == 10
    assert (p.grid[:, :10] == 0).all() and (p.grid[:, 10:] == 1).all()


def test_tapestry_from_the_image(tmp_path):
    img = np.zeros((20, 40, 3))
    img[:, 20:] = 1.0
    img[:, :20] = [0.1, 0.1, 0.12]
    m = grid_mesh(4, 2, lambda i, j, k: 0)  # one color: only the image gives changes
    rep = fabricate(m, "crochet", 400, tmp_path / "c", image=img, stitch_cm=1.0, row_cm=1.0)
    assert rep["tapestry"]["from"] == "image" and rep["tapestry"]["grid"] == "40x20"
    assert rep["tapestry"]["color_changes"] == 0  # the mesh has one color, so the plan quantises to it
    assert rep["yarn_changes_inside_pieces"] == 0 and rep["pieces"] == m.n_faces
    assert (tmp_path / "c" / "crochet.pdf").read_bytes().startswith(b"%PDF")
    assert len((tmp_path / "c" / "crochet.csv").read_text().splitlines()) == 1 + m.n_faces
