"""Mosaic and stencil geometry: merged areas, cut-once polylines, connected sheets and bridge widths."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly.fabricate import common as C
from lowpoly.fabricate import fabricate, mosaic, stencil

from .fabricate_meshes import grid_mesh, random_mesh


def _edge_set(edges):
    return {tuple(e) for e in np.sort(np.asarray(edges), axis=1).tolist()}


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), width=st.floats(10, 2000), smooth=st.booleans())
def test_pieces_tile_the_design(seed, width, smooth):
    m = random_mesh(seed, smooth=smooth)
    p = mosaic.plan(m, width)
    scale = width / m.width
    area = m.width * m.height * scale**2
    assert sum(x.area for x in p.pieces) == pytest.approx(area, rel=1e-9)
    union = shapely.union_all([x.polygon for x in p.pieces])
    assert union.area == pytest.approx(area, rel=1e-9)  # no overlap: the union is as large as the sum
    label, _ = C.groups(m)
    covered = np.concatenate([x.faces for x in p.pieces])
    assert sorted(covered.tolist()) == list(range(m.n_faces))  # every face in exactly one piece
    for x in p.pieces:
        assert x.polygon.geom_type == "Polygon" and x.polygon.is_valid
        assert len(set(label[x.faces].tolist())) == 1  # one color per piece
        assert x.area == pytest.approx(float(m.areas[x.faces].sum()) * scale**2, rel=1e-9)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), smooth=st.booleans())
def test_every_shared_edge_is_cut_exactly_once(seed, smooth):
    m = random_mesh(seed, smooth=smooth)
    p = mosaic.plan(m, 300)
    owner = C.piece_of_face(m, p.pieces)
    segs = C.polyline_edges(p.cut_lines)
    assert len(segs) == len(_edge_set(segs))  # no segment twice
    ef = m.edge_faces
    border = ef[:, 1] < 0
    between = ~border & (owner[ef[:, 0]] != owner[np.maximum(ef[:, 1], 0)])
    assert _edge_set(segs) == _edge_set(m.edges[border | between])  # all of them, and nothing inside a piece
    # the polylines are merged: they only stop at junctions (degree != 2) or close on themselves
    deg = np.bincount(segs.ravel(), minlength=m.n_vertices)
    for ln in p.cut_lines:
        assert all(deg[v] == 2 for v in ln[1:-1])
        assert ln[0] == ln[-1] or (deg[ln[0]] != 2 and deg[ln[-1]] != 2)
    # cut once: the total is half the pieces' perimeters plus half the outer border
    W, H = p.width_mm, p.height_mm
    assert p.cut_length_mm == pytest.approx((p.naive_cut_length_mm + 2 * (W + H)) / 2, rel=1e-9)


def test_vertex_touching_faces_are_separate_pieces():
    # 2x2 squares, checkerboard of squares: same-color squares touch only at the centre vertex
    m = grid_mesh(2, 2, lambda i, j, k: (i + j) % 2)
    p = mosaic.plan(m, 20)
    assert len(p.pieces) == 4
    assert all(x.area == pytest.approx(100.0) for x in p.pieces)


def test_piece_with_a_hole():
    # a 3x3 block of squares, the middle one dark: the light piece is a ring
    m = grid_mesh(3, 3, lambda i, j, k: int(i == 1 and j == 1))
    p = mosaic.plan(m, 30)
    ring = next(x for x in p.pieces if x.group == 0)
    assert len(ring.polygon.interiors) == 1 and ring.area == pytest.approx(800.0)
    assert len(p.cut_lines) == 2  # the outer border and the square: two closed loops
    assert all(ln[0] == ln[-1] for ln in p.cut_lines)


def test_mosaic_files_match_the_plan(tmp_path):
    import ezdxf
    import svgelements as se

    m = random_mesh(3)
    rep = fabricate(m, "mosaic", 250, tmp_path / "out")
    p = mosaic.plan(m, 250)
    out = tmp_path / "out"
    doc = ezdxf.readfile(out / "mosaic-cut.dxf")
    cuts = [e for e in doc.modelspace() if e.dxftype() == "LWPOLYLINE" and e.dxf.layer == "CUT"]
    assert len(cuts) == len(p.cut_lines) == rep["cut_polylines"]
    length = sum(
        np.linalg.norm(
            np.diff(
                np.array([q[:2] for q in e.get_points()] + ([e.get_points()[0][:2]] if e.closed else [])),
                axis=0,
            ),
            axis=1,
        ).sum()
        for e in cuts
    )
    assert length == pytest.approx(p.cut_length_mm, rel=1e-6)
    per_color = ezdxf.readfile(out / "mosaic.dxf")
    layers = {e.dxf.layer for e in per_color.modelspace() if e.dxftype() == "LWPOLYLINE"}
    assert len(layers) == len(p.colors)
    texts = [e for e in per_color.modelspace() if e.dxftype() == "TEXT"]
    assert sorted(int(t.dxf.text) for t in texts) == list(range(1, len(p.pieces) + 1))
    svg = se.SVG.parse(str(out / "mosaic-cut.svg"))
    assert svg.width == pytest.approx(250 * 96 / 25.4)  # millimetres (svgelements reports px at 96 dpi)
    text = (out / "mosaic-cut.svg").read_text()
    assert text.count("<path ") == len(p.cut_lines) and 'stroke-width="0.0254"' in text
    bom = (out / "bom.csv").read_text().splitlines()
    assert len(bom) == 1 + len(p.colors)
    assert sum(r["pieces"] for r in rep["bill_of_materials"]) == len(p.pieces)
    assert sum(r["area_cm2"] for r in rep["bill_of_materials"]) == pytest.approx(
        250 * p.height_mm / 100, abs=0.05
    )


def test_mosaic_colors_and_numbers_options(tmp_path):
    m = random_mesh(4)
    fabricate(m, "mosaic", 100, tmp_path / "o", cut_color="#00ff00", no_numbers=True)
    text = (tmp_path / "o" / "mosaic-cut.svg").read_text()
    assert 'stroke="#00ff00"' in text and "<text" not in text


# -- stencil -----------------------------------------------------------------------------------------------
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), bridge=st.floats(0.2, 4.0), smooth=st.booleans())
def test_stencil_sheets_connected_with_the_asked_bridges(seed, bridge, smooth):
    m = random_mesh(seed, smooth=smooth)
    sheets = stencil.plan(m, 300, bridge_mm=bridge, margin_mm=5.0, min_hole_mm=0.5)
    label, colors = C.groups(m)
    assert len(sheets) == len(colors)
    for s in sheets:
        assert s.connected
        assert len(s.holes) + len(s.skipped) == int((label == s.group).sum())
        # brute force over every pair: no two holes (and no hole and the sheet edge) closer than the bridge
        holes = np.array(s.holes, dtype=object)
        if len(holes) > 1:
            d = shapely.distance(holes[:, None], holes[None, :])
            np.fill_diagonal(d, np.inf)
            assert d.min() >= bridge - 1e-9
        if len(holes):
            assert shapely.distance(holes, s.sheet.exterior).min() >= bridge / 2 + 5.0 - 1e-9
            assert s.min_bridge_mm >= bridge - 1e-9
            assert all(s.sheet.contains(h) for h in s.holes)
        assert s.material.area == pytest.approx(s.sheet.area - sum(h.area for h in s.holes), rel=1e-9)


def test_stencil_bridge_is_exactly_the_asked_width_between_neighbours():
    m = grid_mesh(2, 1)  # four triangles of one color
    (s,) = stencil.plan(m, 100, bridge_mm=2.0, margin_mm=10.0)
    assert len(s.holes) == 4 and s.min_bridge_mm == pytest.approx(2.0, abs=1e-9)


def test_stencil_connectivity_check_catches_a_loose_island():
    sheet = shapely.box(0, 0, 10, 10)
    ring = shapely.box(2, 2, 8, 8).difference(shapely.box(4, 4, 6, 6))  # a cut ring frees the middle square
    s = stencil.Sheet(
        0, "#000000", sheet, [ring], np.array([0]), np.array([], int), sheet.difference(ring), 0.0
    )
    assert not s.connected


def test_inset_triangle_sides_move_in_by_d():
    tri = np.array([[[0.0, 0.0], [10.0, 0.0], [2.0, 7.0]]])
    inset, r = stencil.inset_triangles(tri, 0.5)
    t, hole = shapely.Polygon(tri[0]), shapely.Polygon(inset[0])
    assert hole.area > 0 and t.contains(hole)
    for p in inset[0]:  # each inset corner is 0.5 from the two sides it lies between
        d = sorted(
            shapely.distance(shapely.Point(p), shapely.LineString(tri[0][[k, (k + 1) % 3]])) for k in range(3)
        )
        assert d[0] == pytest.approx(0.5) and d[1] == pytest.approx(0.5)
    assert (
        hole.equals_exact(t.buffer(-0.5, join_style="mitre"), 1e-9)
        or hole.symmetric_difference(t.buffer(-0.5, join_style="mitre")).area < 1e-9
    )


def test_stencil_files(tmp_path):
    import ezdxf

    m = random_mesh(5)
    rep = fabricate(m, "stencil", 200, tmp_path / "s", bridge_mm=2.0)
    assert rep["all_connected"] and rep["min_bridge_mm"] >= 2.0 - 1e-9
    for sh in rep["sheets"]:
        doc = ezdxf.readfile(tmp_path / "s" / sh["file"].replace(".svg", ".dxf"))
        assert len(doc.modelspace().query("LWPOLYLINE")) == sh["holes"] + 1  # the sheet outline and each hole
        assert (tmp_path / "s" / sh["file"]).read_text().count("M") == sh["holes"] + 1


def test_dxf_layers_carry_aci_and_true_color_and_the_extents(tmp_path):
    """Laser programs map cut / engrave by ACI: every layer has the nearest ACI and the exact true color."""
    import ezdxf
    from ezdxf.colors import aci2rgb

    m = random_mesh(3)
    fabricate(m, "mosaic", 250, tmp_path / "out")
    p = mosaic.plan(m, 250)
    cut = ezdxf.readfile(tmp_path / "out" / "mosaic-cut.dxf")
    assert cut.layers.get("CUT").color == 1 and cut.layers.get("CUT").rgb == (255, 0, 0)  # red cut
    assert cut.layers.get("ENGRAVE").color == 5 and cut.layers.get("ENGRAVE").rgb == (0, 0, 255)  # blue
    doc = ezdxf.readfile(tmp_path / "out" / "mosaic.dxf")
    for g, hx in enumerate(p.colors):
        lay = doc.layers.get(f"C{g + 1:02d}_{hx[1:]}")
        rgb = tuple(int(hx[i : i + 2], 16) for i in (1, 3, 5))
        assert lay.rgb == rgb
        codes = [i for i in range(1, 256) if i != 7]
        best = min(codes, key=lambda i: sum((a - b) ** 2 for a, b in zip(aci2rgb(i), rgb, strict=True)))
        assert lay.color == best and lay.color != 7
    for d in (cut, doc):  # the header's extents hold the drawing: 250 mm wide, y up from 0
        lo, hi = d.header["$EXTMIN"], d.header["$EXTMAX"]
        assert lo[0] == pytest.approx(0, abs=1e-6) and hi[0] == pytest.approx(250, abs=1e-6)
        assert lo[1] == pytest.approx(0, abs=1e-6) and hi[1] == pytest.approx(p.height_mm, abs=1e-6)
    stencil = fabricate(m, "stencil", 200, tmp_path / "s")
    s = ezdxf.readfile(tmp_path / "s" / stencil["sheets"][0]["file"].replace(".svg", ".dxf"))
    assert s.layers.get("CUT").color == 1 and s.header["$EXTMAX"][0] > s.header["$EXTMIN"][0]
