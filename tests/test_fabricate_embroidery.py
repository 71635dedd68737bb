"""Embroidery: path cover, Euler trails, stitch plan bounds, machine files read back with pyembroidery."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pyembroidery as pe
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly.errors import InputError
from lowpoly.fabricate import common as C
from lowpoly.fabricate import embroidery as E
from lowpoly.fabricate import fabricate

from .fabricate_meshes import grid_mesh, random_mesh


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), smooth=st.booleans())
def test_path_cover_is_a_vertex_disjoint_cover_of_the_dual_graph(seed, smooth):
    m = random_mesh(seed, smooth=smooth)
    label, colors = C.groups(m)
    adj = {tuple(sorted(x)) for x in m.face_adjacency.tolist()}
    comp = C.same_group_components(m, label)
    for g in range(len(colors)):
        faces = np.flatnonzero(label == g)
        paths = E.path_cover(faces, m.face_adjacency, m.centroids)
        flat = [f for p in paths for f in p]
        assert sorted(flat) == sorted(faces.tolist())  # each face exactly once
        for p in paths:
            assert all(
                tuple(sorted((a, b))) in adj for a, b in zip(p[:-1], p[1:], strict=False)
            )  # consecutive faces share an edge
        assert len(paths) >= len(np.unique(comp[faces]))  # at least one path per piece
    total = sum(
        len(E.path_cover(np.flatnonzero(label == g), m.face_adjacency, m.centroids))
        for g in range(len(colors))
    )
    assert total >= E.path_cover_lower_bound(m, label)


def test_path_cover_of_a_strip_is_one_path():
    m = grid_mesh(6, 1)  # 12 triangles in a row: a Hamiltonian path exists
    assert len(E.path_cover(np.arange(12), m.face_adjacency, m.centroids)) == 1


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_euler_trails_use_every_edge_once_and_are_fewest(seed):
    m = random_mesh(seed)
    label, _ = C.groups(m)
    edges = m.edges[C.boundary_edge_mask(m, label)]
    trails, odd = E.euler_trails(edges, m.vertices)
    used = [tuple(sorted(e)) for t in trails for e in zip(t[:-1], t[1:], strict=False)]
    assert sorted(used) == sorted(tuple(e) for e in np.sort(edges, axis=1).tolist())
    deg = np.bincount(edges.ravel(), minlength=m.n_vertices)
    assert odd == int((deg % 2).sum())
    # fewest: max(1, odd/2) per connected part of the outline graph
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = m.n_vertices
    _, comp = connected_components(
        coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    )
    parts = np.unique(comp[np.unique(edges)])
    expect = sum(max(1, int((deg[comp == c] % 2).sum()) // 2) for c in parts)
    assert len(trails) == expect


def test_grid_edge_graph_is_one_trail():
    # the grid of the paper's Fig. 11 (squares split by one diagonal): only the two diagonal corners are odd,
    # so the whole edge graph is one open trail between them
    m = grid_mesh(4, 4)
    deg = np.bincount(m.edges.ravel())
    assert int((deg % 2).sum()) == 2
    trails, odd = E.euler_trails(m.edges, m.vertices)
    assert odd == 2 and len(trails) == 1 and {trails[0][0], trails[0][-1]} == set(np.flatnonzero(deg % 2))
    # and a closed graph (every degree even) is one closed trail: the border of a square
    square = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    trails, odd = E.euler_trails(square, np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float))
    assert odd == 0 and len(trails) == 1 and trails[0][0] == trails[0][-1] and len(trails[0]) == 5


def test_fill_triangle_stays_inside_and_ends_at_the_chosen_corner():
    a, b, c = np.array([0.0, 0.0]), np.array([10.0, 2.0]), np.array([3.0, 8.0])
    tri = shapely.Polygon([a, b, c]).buffer(1e-9)
    for end_at_c in (True, False):
        pts = E.fill_triangle(a, b, c, 0.4, 3.0, end_at_c)
        assert all(tri.contains(shapely.Point(p)) for p in pts)
        steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        assert steps.max() <= 3.0 + 1e-9
        end = c if end_at_c else b
        assert np.linalg.norm(pts[-1] - end) < np.linalg.norm(pts[-1] - (b if end_at_c else c))


def _read(path):
    pat = pe.read(str(path))
    st_ = np.array([(s[0], s[1]) for s in pat.stitches if (s[2] & pe.COMMAND_MASK) == pe.STITCH])
    return pat, st_


@pytest.mark.parametrize("outline", ["running", "satin", "none"])
def test_machine_files_read_back(tmp_path, outline):
    m = random_mesh(11, n_points=20)
    W = 80.0
    rep = fabricate(m, "embroidery", W, tmp_path / "e", outline=outline)
    p = E.plan(m, W, outline=outline)
    H = p.height_mm
    assert rep["stitches"] == p.stitches and rep["color_changes"] == p.color_changes
    _, colors = C.groups(m)
    for ext in E.FORMATS:
        pat, sts = _read(tmp_path / "e" / f"embroidery.{ext}")
        assert len(sts) == p.stitches  # every stitch of the plan, no more
        assert pat.count_color_changes() == p.color_changes
        # all stitches inside the design (0.1 mm units; rounding to the unit)
        assert sts[:, 0].min() >= -1 and sts[:, 0].max() <= W * 10 + 1
        assert sts[:, 1].min() >= -1 and sts[:, 1].max() <= H * 10 + 1
    pat, _ = _read(tmp_path / "e" / "embroidery.pes")
    assert [t.hex_color() for t in pat.threadlist] == p.threads  # PES v6 keeps the exact thread colors
    assert sorted(set(p.threads)) == sorted(colors)
    pat, _ = _read(tmp_path / "e" / "embroidery.jef")
    assert len(pat.threadlist) == len(p.threads)  # JEF: nearest Janome thread per color


def test_plan_jumps_and_colors():
    m = random_mesh(12)
    p = E.plan(m, 100)
    label, colors = C.groups(m)
    fills = [b for b in p.blocks if b.kind == "fill"]
    assert [b.color for b in fills][-1] == p.outline_color  # outline follows its own fill, no extra change
    assert p.color_changes == len(colors) - 1
    assert p.jumps == sum(len(b.seqs) for b in p.blocks) - 1
    assert p.jumps <= E.naive_jumps(m) + len(p.blocks[-1].seqs)
    faces = sorted(f for b in fills for path in b.faces for f in path)
    assert faces == list(range(m.n_faces))
    for b in fills:  # each sequence stitches only inside its own color's area
        area = shapely.union_all(C.triangles(m, 100 / m.width)[label == colors.index(b.color)]).buffer(1e-6)
        for s in b.seqs:
            assert shapely.contains_xy(area, s[:, 0], s[:, 1]).all()
            assert np.linalg.norm(np.diff(s, axis=0), axis=1).max() <= 12.1  # DST's longest stitch


def test_hoop_check():
    m = random_mesh(1)  # 64 x 48
    assert E.hoop_check(100, 75, None) == "4x4"
    assert E.hoop_check(170, 128, None) == "5x7"  # rotated fits
    assert E.hoop_check(1000, 750, None) is None
    with pytest.raises(InputError, match="does not fit the 4x4 hoop"):
        E.plan(m, 150, hoop="4x4")
    with pytest.raises(InputError, match="unknown hoop"):
        E.plan(m, 50, hoop="3x3")


def test_inkstitch_svg(tmp_path):
    m = random_mesh(13, n_points=15)
    fabricate(m, "embroidery", 90, tmp_path / "e", outline="satin")
    root = ET.parse(tmp_path / "e" / "embroidery.svg").getroot()
    ns = "{http://inkstitch.org/namespace}"
    paths = root.iter("{http://www.w3.org/2000/svg}path")
    fills = [q for q in paths if q.get(f"{ns}fill_method") == "auto_fill"]
    assert len(fills) == m.n_faces
    assert all(0 <= float(q.get(f"{ns}angle")) < 180 and q.get(f"{ns}row_spacing_mm") == "0.4" for q in fills)
    strokes = [q for q in root.iter("{http://www.w3.org/2000/svg}path") if q.get(f"{ns}stroke_method")]
    assert strokes and all(q.get(f"{ns}stroke_method") == "zigzag_stitch" for q in strokes)
    assert root.get("width") == "90mm"


# -- machine safety, as the machine reads the files ---------------------------------------------------------
@pytest.fixture(scope="module")
def big_faces(tmp_path_factory):
    """A coarse mesh stitched large: long rows and long face-to-face travel, where limits matter."""
    m = random_mesh(21, n_points=12)
    out = {}
    for outline in ("running", "satin"):
        d = tmp_path_factory.mktemp(outline) / "e"
        rep = fabricate(m, "embroidery", 160, d, outline=outline, stitch_mm=2.5, row_spacing_mm=0.8)
        out[outline] = (rep, d)
    return m, out


@pytest.mark.parametrize("outline", ["running", "satin"])
@pytest.mark.parametrize("ext", ["dst", "pes"])
def test_every_stitch_within_the_limits(big_faces, outline, ext):
    from . import stitch_stats as S

    rep, d = big_faces[1][outline]
    s = S.stitch_stats(d / f"embroidery.{ext}")
    assert len(s["stitch_lengths"]) > 1000
    assert s["stitch_lengths"].max() <= 2.5  # the asked length, after the file's 0.1 mm rounding
    assert rep["longest_stitch_mm"] <= 2.5
    if ext == "dst":  # each DST record moves at most 12.1 mm per axis (long jumps are split)
        xy, _ = S.records(d / "embroidery.dst")
        assert np.abs(np.diff(xy, axis=0)).max() <= E.HARD_LIMIT_MM + 1e-9


@pytest.mark.parametrize("ext", ["dst", "pes"])
def test_lock_stitches_at_every_tie_in_and_tie_off(big_faces, ext):
    from . import stitch_stats as S

    _, d = big_faces[1]["satin"]
    s = S.stitch_stats(d / f"embroidery.{ext}")
    assert s["trims"] >= 1 and len(s["runs"]) > s["color_changes"]
    for run in s["runs"]:  # every run of stitches between trims / color changes
        assert S.is_lock(s["xy"][run[:5]]), "no tie-in"
        assert S.is_lock(s["xy"][run[-5:]]), "no tie-off"


def test_without_locks_the_check_fails():
    from . import stitch_stats as S

    line = E.running(np.array([[0.0, 0], [10, 0]]), 2.0)
    assert not S.is_lock(line[:5]) and S.is_lock(E.locked(line)[:5]) and S.is_lock(E.locked(line)[-5:])
    zigzag = E.satin(np.array([[0.0, 0], [10, 0]]), 0.8, 0.4)  # turns back every stitch, but moves on
    assert not S.is_lock(zigzag[:5]) and S.is_lock(E.locked(zigzag)[:5])


def test_underlay_is_in_the_machine_files(tmp_path):
    from . import stitch_stats as S

    m = random_mesh(21, n_points=12)
    n = {}
    for flag in (False, True):
        d = tmp_path / f"u{flag}"
        rep = fabricate(m, "embroidery", 100, d, no_underlay=flag)
        assert rep["underlay"] is (not flag)
        n[flag] = S.stitch_stats(d / "embroidery.dst")["stitches"]
        svg_text = (d / "embroidery.svg").read_text()
        assert f'inkstitch:fill_underlay="{str(not flag).lower()}"' in svg_text
    # the difference is the underlay (give or take the few stitches the shorter travel saves)
    planned = E.plan(m, 100).options["underlay_stitches"]
    assert planned > 0.1 * n[True]
    assert n[False] - n[True] == pytest.approx(planned, rel=0.2)


def test_machine_limits_are_checked():
    m = random_mesh(1)
    with pytest.raises(InputError, match="over 12.1 mm"):
        E.plan(m, 60, max_stitch_mm=15)
    with pytest.raises(InputError, match="longer than the longest stitch"):
        E.plan(m, 60, stitch_mm=8)
    with pytest.raises(InputError, match="satin"):
        E.plan(m, 60, outline="satin", satin_mm=7.5)


def test_no_hoop_fits_is_a_warning(tmp_path, capsys):
    import json

    from lowpoly.cli import main
    from lowpoly.export import save

    m = random_mesh(2, width=200.0, height=10.0)  # a long strip: too long for every hoop, quick to sew
    save(m, tmp_path / "m.json")
    argv = ["fabricate", str(tmp_path / "m.json"), "--as", "embroidery", "--width-mm", "400", "-q"]
    assert main(argv + ["-o", str(tmp_path / "e")]) == 0
    err = capsys.readouterr().err
    assert err.startswith("lowpoly: warning: the 400 x 20 mm design fits no standard hoop")
    rep = json.loads((tmp_path / "e" / "report.json").read_text())
    assert rep["hoop"] is None and rep["fits_hoop"] is False and len(rep["warnings"]) == 1
    assert E.plan(m, 100).hoop == "4x4"  # the same strip at 100 x 5 mm fits
