"""The crochet pattern: row and stitch counts follow the gauge and the piece's edges, yarn per color adds up,
pieces too small to crochet are named."""

import csv
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lowpoly.errors import InputError
from lowpoly.fabricate import common as C
from lowpoly.fabricate import crochet, fabricate
from lowpoly.fabricate.crochet_pattern import ALLOWANCE, YARN_PER_STITCH_WIDTHS, piece_pattern

from .fabricate_meshes import random_mesh


def _check_piece(tri_cm, pat, g, rg):
    lens = [np.linalg.norm(tri_cm[(k + 1) % 3] - tri_cm[k]) for k in range(3)]
    L = max(lens)
    assert lens[pat.base_edge] == L  # worked from the longest edge
    e1, e2 = tri_cm[1] - tri_cm[0], tri_cm[2] - tri_cm[0]
    area = abs(e1[0] * e2[1] - e1[1] * e2[0]) / 2
    h = 2 * area / L
    R = pat.rows
    assert R == max(1, round(h * rg / 10))
    assert pat.base_stitches == max(1, round(L * (1 - 0.5 / R) * g / 10))
    counts = pat.row_stitches
    assert len(counts) == R and min(counts) >= 1
    assert all(a >= b for a, b in zip(counts[:-1], counts[1:], strict=True))  # a triangle only narrows
    assert len(pat.decreases) == R - 1
    for (a, b), before, after in zip(pat.decreases, counts[:-1], counts[1:], strict=True):
        assert a >= 0 and b >= 0 and a + b == before - after
    # the rows cover the triangle R whole rows tall at the gauge (each row's count rounds: ±½ stitch a row)
    assert abs(pat.stitches - (L * g / 10) * R / 2) <= 0.5 * R + 1
    assert abs(R - h * rg / 10) <= 0.5 or R == 1
    assert pat.text().count("row ") == R and pat.text().startswith(f"ch {pat.base_stitches + 1}; row 1:")


@pytest.mark.parametrize("gauge, row_gauge", [(20, None), (14, 18), (30, 26)])
def test_counts_follow_gauge_and_edges(gauge, row_gauge):
    m = random_mesh(7)
    p = crochet.plan(m, 600, gauge=gauge, row_gauge=row_gauge)
    rg = gauge if row_gauge is None else row_gauge
    tri_cm = C.mm_vertices(m, 600 / m.width)[m.faces] / 10
    for f in range(m.n_faces):
        _check_piece(tri_cm[f], p.patterns[f], gauge, rg)
    assert p.stitch_cm == pytest.approx(10 / gauge) and p.row_cm == pytest.approx(10 / rg)


@settings(max_examples=60, deadline=None)
@given(
    pts=st.lists(st.tuples(st.floats(0, 40), st.floats(0, 40)), min_size=3, max_size=3),
    g=st.floats(5, 60),
    rg=st.floats(5, 60),
)
def test_any_triangle_and_gauge(pts, g, rg):
    t = np.array(pts)
    e1, e2 = t[1] - t[0], t[2] - t[0]
    if abs(e1[0] * e2[1] - e1[1] * e2[0]) < 1e-3 * max(np.ptp(t, axis=0).max(), 1) ** 2:
        return  # degenerate: no mesh face is
    _check_piece(t, piece_pattern(t, g, rg), g, rg)


def test_yarn_per_color_and_files(tmp_path):
    m = random_mesh(8, n_points=15)
    rep = fabricate(m, "crochet", 500, tmp_path / "c", gauge=16)
    p = crochet.plan(m, 500, gauge=16)
    label, colors = C.groups(m)
    assert [y["yarn"] for y in rep["yarn"]] == colors
    for g, y in enumerate(rep["yarn"]):
        st_ = sum(p.patterns[f].stitches for f in np.flatnonzero(label == g))
        assert y["stitches"] == st_ and y["pieces"] == int((label == g).sum())
        assert y["metres"] == pytest.approx(
            st_ * YARN_PER_STITCH_WIDTHS * 10 / 16 * (1 + ALLOWANCE) / 100, abs=0.06
        )
    assert rep["stitches"] == sum(y["stitches"] for y in rep["yarn"])
    measured = fabricate(m, "crochet", 500, tmp_path / "d", gauge=16, yarn_per_stitch_cm=3.0)
    assert measured["yarn"][0]["metres"] == pytest.approx(
        measured["yarn"][0]["stitches"] * 3.0 * (1 + ALLOWANCE) / 100, abs=0.06
    )
    with open(tmp_path / "c" / "crochet.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == m.n_faces
    for r in rows:  # the table says what the pattern says, in assembly order
        f = p.order[int(r["piece"]) - 1]
        assert int(r["rows"]) == p.patterns[f].rows and int(r["stitches"]) == p.patterns[f].stitches
        assert int(r["foundation_chain"]) == p.patterns[f].base_stitches + 1
        assert r["pattern"] == p.patterns[f].text()
    report = json.loads((tmp_path / "c" / "report.json").read_text())
    assert report["gauge_stitches_per_10cm"] == 16


def test_too_small_pieces_are_named(tmp_path, capsys):
    from lowpoly.cli import main
    from lowpoly.export import save

    m = random_mesh(9)
    coarse = crochet.plan(m, 150, gauge=10)  # a small design in thick yarn: many pieces too small
    small = coarse.too_small
    assert small and all(coarse.patterns[coarse.order[n - 1]].too_small for n in small)
    warning = crochet.too_small_warning(coarse)
    assert f"{len(small)} of {m.n_faces} pieces are too small" in warning
    fine = crochet.plan(m, 150, gauge=10 * 4)
    assert len(fine.too_small) < len(small)
    save(m, tmp_path / "m.json")
    assert (
        main(
            [
                "fabricate",
                str(tmp_path / "m.json"),
                "--as",
                "crochet",
                "--width-mm",
                "150",
                "--gauge",
                "10",
                "-q",
            ]
        )
        == 0
    )
    assert capsys.readouterr().err.startswith(f"lowpoly: warning: {len(small)} of {m.n_faces} pieces")
    pdf_text = (tmp_path / "m-crochet" / "crochet.pdf").read_bytes()
    assert pdf_text.startswith(b"%PDF")


def test_gauge_is_checked():
    m = random_mesh(1)
    for bad in (0, -3, float("nan"), 500):
        with pytest.raises(InputError, match="per 10 cm"):
            crochet.plan(m, 300, gauge=bad)
