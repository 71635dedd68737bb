"""The fabrication registry, `fabricate()` and the CLI: every kind runs, bad input gets one line and exit 2
with no partial output."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import lowpoly
from lowpoly.cli import main
from lowpoly.errors import InputError
from lowpoly.fabricate import KINDS, fabricate
from lowpoly.mesh import Mesh

from .fabricate_meshes import random_mesh

EXPECTED_FILES = {
    "mosaic": {"mosaic-cut.svg", "mosaic-cut.dxf", "mosaic.svg", "mosaic.dxf", "bom.csv"},
    "stencil": {"stencils.svg"},
    "patchwork": {"patchwork.pdf", "patchwork-templates.svg", "patchwork-assembly.svg", "cutting-list.csv"},
    "embroidery": {
        "embroidery.dst",
        "embroidery.pes",
        "embroidery.jef",
        "embroidery.exp",
        "embroidery.svg",
        "embroidery-preview.png",
    },
    "crochet": {"crochet-chart.svg", "crochet.pdf", "crochet.csv", "tapestry-plan.png"},
}


@pytest.fixture(scope="module")
def mesh_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("mesh") / "art.json"
    lowpoly.save(random_mesh(21, n_points=20), path)
    return path


def test_registry_has_the_five_kinds_in_paper_order():
    assert list(KINDS) == ["mosaic", "stencil", "patchwork", "embroidery", "crochet"]


@pytest.mark.parametrize("kind", list(EXPECTED_FILES))
def test_every_kind_writes_its_files(tmp_path, kind):
    m = random_mesh(22, n_points=20)
    rep = fabricate(m, kind, 90, tmp_path / kind)
    files = {p.name for p in (tmp_path / kind).iterdir()}
    assert EXPECTED_FILES[kind] | {"report.json"} <= files
    assert set(rep["files"]) == files
    assert json.loads((tmp_path / kind / "report.json").read_text())["kind"] == kind
    assert [p.name for p in tmp_path.iterdir()] == [kind]  # nothing left beside it (no temp folders)


def test_plan_only_without_a_folder():
    rep = fabricate(random_mesh(23), "mosaic", 100)
    assert rep["files"] == [] and rep["pieces"] > 0


def test_existing_folder_keeps_other_files(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "bom.csv").write_text("old")
    fabricate(random_mesh(24), "mosaic", 100, out)
    assert (out / "notes.txt").read_text() == "mine" and (out / "bom.csv").read_text() != "old"


def test_the_mesh_size_scales_to_the_width():
    m = random_mesh(25)  # 64 x 48
    rep = fabricate(m, "mosaic", 320)
    assert rep["width_mm"] == 320 and rep["height_mm"] == pytest.approx(240)


@settings(max_examples=40, deadline=None)
@given(
    width=st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(-5, 5),
        st.booleans(),
        st.text(max_size=3),
        st.none(),
    )
)
def test_width_is_checked(width):
    m = random_mesh(26, n_points=8)
    good = (
        isinstance(width, (int, float))
        and not isinstance(width, bool)
        and math.isfinite(width)
        and 1 <= width <= 100_000
    )
    if good:
        assert fabricate(m, "mosaic", width)["width_mm"] == pytest.approx(float(width), rel=1e-3)
    else:
        with pytest.raises(InputError, match="width"):
            fabricate(m, "mosaic", width)


def test_invalid_mesh_is_refused():
    m = random_mesh(27)
    f = m.faces.copy()
    f[0] = f[0][[0, 2, 1]]  # one inverted face
    with pytest.raises(InputError, match="not valid"):
        fabricate(Mesh(m.vertices, f, m.width, m.height, colors=m.colors), "stencil", 100)
    with pytest.raises(InputError, match="unknown fabrication kind"):
        fabricate(m, "quilt", 100)
    with pytest.raises(InputError, match="has no option"):
        fabricate(m, "mosaic", 100, seam_mm=3)


# -- CLI ---------------------------------------------------------------------------------------------------
def _run(argv) -> int:
    """main()'s exit status, also when argparse itself rejects a flag (it exits 2 after one line)."""
    try:
        return main(argv)
    except SystemExit as e:
        return int(e.code)


def test_cli_runs(tmp_path, mesh_file, capsys):
    out = tmp_path / "m"
    assert main(["fabricate", str(mesh_file), "--as", "mosaic", "--width-mm", "200", "-o", str(out)]) == 0
    assert (out / "mosaic-cut.svg").exists()
    assert "pieces" in capsys.readouterr().err
    # default folder: MESH-KIND beside the mesh
    assert (
        main(["fabricate", str(mesh_file), "--as", "stencil", "--width-mm", "150", "-q", "--bridge-mm", "2"])
        == 0
    )
    rep = json.loads((mesh_file.parent / "art-stencil" / "report.json").read_text())
    assert rep["bridge_mm"] == 2.0 and rep["all_connected"]


@pytest.mark.parametrize(
    "extra, match",
    [
        (["--as", "mosaic", "--width-mm", "0"], "positive number of millimetres"),
        (["--as", "mosaic", "--width-mm", "-3"], "positive number of millimetres"),
        (["--as", "mosaic", "--width-mm", "inf"], "positive number of millimetres"),
        (["--as", "quilt", "--width-mm", "100"], "unknown fabrication kind 'quilt'"),
        (
            ["--as", "mosaic", "--width-mm", "100", "--seam-mm", "3"],
            "--seam-mm is an option of --as patchwork",
        ),
        (["--as", "embroidery", "--width-mm", "300", "--hoop", "4x4"], "does not fit the 4x4 hoop"),
        (["--as", "stencil", "--width-mm", "100", "--bridge-mm", "0"], "bridge width must be a positive"),
        (["--as", "patchwork", "--width-mm", "100", "--seam-mm", "-1"], "seam allowance"),
        (["--as", "mosaic", "--width-mm", "100", "--image", "x.jpg"], "--image is an option of --as crochet"),
        (["--as", "mosaic", "--width-mm", "abc"], "invalid float value"),
        (["--as", "mosaic", "--width-mm", "100", "--cut-color", "red"], "--cut-color"),
    ],
)
def test_cli_bad_input(tmp_path, mesh_file, capsys, extra, match):
    out = tmp_path / "out"
    argv = ["fabricate", str(mesh_file), *extra, "-o", str(out)]
    assert _run(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and match in err, err
    assert not out.exists() and list(tmp_path.iterdir()) == []  # no partial output, no temp folder


def test_cli_invalid_mesh_file(tmp_path, capsys):
    m = random_mesh(28)
    d = json.loads(json.dumps(lowpoly.export.json.to_dict(m)))
    d["faces"][0] = d["faces"][0][::-1]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(d))
    assert main(["fabricate", str(bad), "--as", "mosaic", "--width-mm", "100"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not valid" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json"]
    assert main(["fabricate", str(tmp_path / "missing.json"), "--as", "mosaic", "--width-mm", "100"]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_cli_reads_triangle_svg(tmp_path):
    m = random_mesh(29, n_points=12)
    lowpoly.save(m, tmp_path / "art.svg")
    assert main(["fabricate", str(tmp_path / "art.svg"), "--as", "crochet", "--width-mm", "300", "-q"]) == 0
    rep = json.loads((tmp_path / "art-crochet" / "report.json").read_text())
    assert rep["pieces"] == m.n_faces


def test_stylize_fabricate_flag(tmp_path, capsys):
    out = tmp_path / "a.svg"
    argv = [
        "stylize",
        "example:astronaut",
        "--method",
        "delaunay",
        "--faces",
        "60",
        "--size",
        "48",
        "--palette",
        "slowly",
        "-q",
        "-o",
        str(out),
        "--fabricate",
        "embroidery",
        "--width-mm",
        "80",
    ]
    assert main(argv) == 0
    rep = json.loads((tmp_path / "a-embroidery" / "report.json").read_text())
    assert rep["width_mm"] == 80 and rep["color_changes"] >= 1
    for extra, match in (
        (["--fabricate", "mosaic"], "needs the physical width"),
        (["--width-mm", "80"], "is for --fabricate"),
        (["--fabricate", "quilt", "--width-mm", "80"], "unknown fabrication kind"),
    ):
        argv = [
            "stylize",
            "example:astronaut",
            "--method",
            "delaunay",
            "--faces",
            "60",
            "--size",
            "48",
            "-o",
            str(tmp_path / "b.svg"),
            *extra,
        ]
        assert main(argv) == 2
        assert match in capsys.readouterr().err
        assert not (tmp_path / "b.svg").exists()  # checked before any work


def test_stylize_output_set_with_fabrication_is_all_or_nothing(tmp_path, capsys, monkeypatch):
    """A fabrication that fails after the files are written leaves none of the set: no file, no folder."""
    import lowpoly.fabricate

    def refuse(*args, **kwargs):
        raise InputError("the design has too many colors for this hoop")

    monkeypatch.setattr(lowpoly.fabricate, "fabricate", refuse)
    outs = [tmp_path / "a.svg", tmp_path / "a.png"]
    argv = ["stylize", "example:astronaut", "--method", "delaunay", "--faces", "60", "--size", "48"]
    argv += ["--palette", "slowly", "-o", str(outs[0]), "-o", str(outs[1])]
    assert main([*argv, "--fabricate", "embroidery", "--width-mm", "80"]) == 2
    err = capsys.readouterr().err
    assert "too many colors" in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no file, no folder, no temporary left


def test_report_figures_are_consistent():
    m = random_mesh(30)
    rep = fabricate(m, "embroidery", 100)
    assert rep["jumps"] <= rep["jumps_if_faces_in_index_order"]
    assert rep["fits_hoop"] and rep["hoop"] == "4x4"
    assert rep["color_changes"] == len(rep["threads"]) - 1
    assert np.isfinite(rep["stitches"]) and rep["stitches"] > m.n_faces
