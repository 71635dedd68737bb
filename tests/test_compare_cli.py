"""`lowpoly compare`: a contact sheet of several methods, and one-line errors for bad input."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from lowpoly.cli import main
from lowpoly.compare import caption, check_methods, compare


def test_compare_writes_a_sheet(tmp_path, capsys):
    out = tmp_path / "sheet.png"
    rc = main(
        [
            "compare",
            "example:astronaut",
            "--methods",
            "delaunay,lawonn",
            "--faces",
            "40",
            "--size",
            "64",
            "--palette",
            "borkfest",
            "-o",
            str(out),
        ]
    )
    assert rc == 0
    im = Image.open(out)
    assert im.size[0] > 600 and out.stat().st_size < 400_000
    err = capsys.readouterr().err
    assert "CLIPScore skipped" in err and "lawonn" in err and "delaunay" in err


def test_unregistered_method_is_one_clear_line(tmp_path, capsys):
    out = tmp_path / "sheet.png"
    rc = main(["compare", "example:astronaut", "--methods", "delaunay,nosuch,alsonot", "-o", str(out)])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "nosuch, alsonot are not registered" in err and "delaunay" in err
    assert not out.exists() and not list(tmp_path.iterdir())


def test_bad_sheet_extension(tmp_path, capsys):
    rc = main(["compare", "example:astronaut", "--methods", "delaunay", "-o", str(tmp_path / "s.txt")])
    assert rc == 2 and "contact sheet" in capsys.readouterr().err


def test_compare_rows_carry_every_metric():
    rows = compare(
        np.random.default_rng(0).random((48, 64, 3)).astype(np.float32),
        ["delaunay", "lawonn"],
        faces=30,
        size=None,
    )
    assert [r["method"] for r in rows] == ["delaunay", "lawonn"]
    for r in rows:
        assert r["faces"] == 30 and r["valid"] and r["overlaps"] == 0
        assert {"fairness", "sa10", "psnr", "ssim", "delta_e", "seconds"} <= set(r)
        assert "PSNR" in caption(r) and "overlaps 0" in caption(r)


def test_prompt_without_clip_is_an_error(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("LOWPOLY_CLIP_MODEL", raising=False)
    rc = main(
        [
            "compare",
            "example:astronaut",
            "--methods",
            "delaunay",
            "--prompt",
            "a woman",
            "-o",
            str(tmp_path / "s.png"),
        ]
    )
    assert rc == 2 and "--prompt needs a local CLIP model" in capsys.readouterr().err


@settings(max_examples=40, deadline=None)
@given(st.lists(st.text(alphabet="abdelnuwy, ", max_size=12), max_size=4))
def test_method_lists_are_checked(parts):
    from lowpoly.errors import InputError
    from lowpoly.methods import METHODS

    try:
        names = check_methods(parts)
    except InputError as e:
        assert "not registered" in str(e) or "is empty" in str(e)
    else:
        assert names and all(n in METHODS for n in names)


def test_missing_matplotlib_is_one_line_before_any_work(tmp_path, capsys, monkeypatch):
    import sys

    import lowpoly.compare as cmp

    ran = []
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # `import matplotlib` now raises ImportError
    monkeypatch.setattr(cmp, "compare", lambda *a, **k: ran.append(1))
    rc = main(["compare", "example:astronaut", "--methods", "delaunay", "-o", str(tmp_path / "s.png")])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "pip install matplotlib" in err
    assert not ran and not (tmp_path / "s.png").exists()
