"""The CLI: every bad input of the issue gives one line on stderr, exit status 2 and no output file."""

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from lowpoly.cli import main


@pytest.fixture
def img(tmp_path):
    p = tmp_path / "in.png"
    Image.fromarray((np.random.default_rng(0).random((40, 60, 3)) * 255).astype(np.uint8)).save(p)
    return p


def _run(capsys, argv):
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as e:  # argparse errors
        rc = e.code
    cap = capsys.readouterr()
    return rc, cap.err


def _bad(capsys, tmp_path, argv, needle, out_name="out.svg"):
    out = tmp_path / out_name
    rc, err = _run(capsys, argv + ["-o", out])
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert needle.lower() in lines[0].lower(), lines[0]
    assert "Traceback" not in err
    assert not out.exists()
    assert not any(p.name.endswith(".part") for p in tmp_path.iterdir())


def test_missing_image(capsys, tmp_path):
    _bad(capsys, tmp_path, ["stylize", tmp_path / "missing.jpg"], "does not exist")


def test_unreadable_image(capsys, tmp_path):
    d = tmp_path / "adir.png"
    d.mkdir()
    _bad(capsys, tmp_path, ["stylize", d], "folder")


def test_corrupt_image(capsys, tmp_path, img):
    bad = tmp_path / "bad.jpg"
    bad.write_bytes(b"\xff\xd8\xff garbage")
    _bad(capsys, tmp_path, ["stylize", bad], "image")
    trunc = tmp_path / "trunc.png"
    trunc.write_bytes(img.read_bytes()[:100])
    _bad(capsys, tmp_path, ["stylize", trunc], "corrupt")


def test_tiny_images(capsys, tmp_path):
    one = tmp_path / "one.png"
    Image.new("RGB", (1, 1)).save(one)
    _bad(capsys, tmp_path, ["stylize", one], "at least 2x2")
    # a PNG whose header says 0×0
    import struct
    import zlib

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    zero = tmp_path / "zero.png"
    zero.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", 0, 0, 8, 2, 0, 0, 0))
        + chunk(b"IEND", b"")
    )
    _bad(capsys, tmp_path, ["stylize", zero], "image")


def test_palette_errors(capsys, tmp_path, img):
    _bad(capsys, tmp_path, ["stylize", img, "--palette", "nonesuch"], "unknown palette")
    _bad(capsys, tmp_path, ["stylize", img, "--palette", "#12345g,#000000"], "malformed hex")
    _bad(capsys, tmp_path, ["stylize", img, "--palette", ""], "empty")
    _bad(capsys, tmp_path, ["stylize", img, "--palette", ",,"], "empty")
    _bad(capsys, tmp_path, ["stylize", img, "--colors", "softmax"], "needs a palette")


def test_face_count_errors(capsys, tmp_path, img):
    _bad(capsys, tmp_path, ["stylize", img, "--faces", "1"], "at least 2")
    _bad(capsys, tmp_path, ["stylize", img, "--faces", "0"], "at least 2")
    _bad(capsys, tmp_path, ["stylize", img, "--faces", "-5"], "at least 2")
    _bad(capsys, tmp_path, ["stylize", img, "--faces", "4801"], "more than")
    _bad(capsys, tmp_path, ["stylize", img, "--faces", "many"], "whole number")


def test_method_and_format_errors(capsys, tmp_path, img):
    _bad(capsys, tmp_path, ["stylize", img, "--method", "voronoi"], "unknown method")
    _bad(capsys, tmp_path, ["stylize", img], "unknown output format", out_name="out.bmp")
    _bad(capsys, tmp_path, ["stylize", img], "unknown output format", out_name="out")


def test_unwritable_output(capsys, tmp_path, img):
    rc, err = _run(capsys, ["stylize", img, "-o", tmp_path / "no" / "such" / "dir.svg"])
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "does not exist" in err
    afile = tmp_path / "afile"
    afile.write_text("x")
    rc, err = _run(capsys, ["stylize", img, "-o", afile / "out.svg"])
    assert rc == 2 and len(err.strip().splitlines()) == 1
    rc, err = _run(capsys, ["stylize", img, "-o", tmp_path])
    assert rc == 2 and "folder" in err


def test_stylize_writes_all_formats_and_is_reproducible(capsys, tmp_path, img):
    outs = [tmp_path / n for n in ("a.svg", "a.png", "a.json")]
    rc, err = _run(
        capsys,
        ["stylize", img, "--method", "delaunay", "--faces", "64", "--palette", "slowly", "--seed", "4", "-q"]
        + sum((["-o", o] for o in outs), []),
    )
    assert rc == 0, err
    assert all(o.exists() for o in outs)
    first = (tmp_path / "a.svg").read_bytes()
    rc, _ = _run(
        capsys,
        [
            "stylize",
            img,
            "--method",
            "delaunay",
            "--faces",
            "64",
            "--palette",
            "slowly",
            "--seed",
            "4",
            "-q",
            "-o",
            tmp_path / "b.svg",
        ],
    )
    assert rc == 0 and (tmp_path / "b.svg").read_bytes() == first
    rc, _ = _run(
        capsys,
        [
            "stylize",
            img,
            "--method",
            "delaunay",
            "--faces",
            "64",
            "--palette",
            "slowly",
            "--seed",
            "5",
            "-q",
            "-o",
            tmp_path / "c.svg",
        ],
    )
    assert (tmp_path / "c.svg").read_bytes() != first


def test_info_and_palettes(capsys, tmp_path, img):
    out = tmp_path / "m.json"
    assert _run(capsys, ["stylize", img, "--method", "delaunay", "--faces", "30", "--palette", "imperial", "-q", "-o", out])[0] == 0
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "faces         30" in text and "valid         yes" in text and "fairness" in text
    assert "100.0 % of faces exactly on it" in text
    assert main(["palettes"]) == 0
    text = capsys.readouterr().out
    assert "borkfest" in text and "#dfd785" in text
    rc, err = _run(capsys, ["info", tmp_path / "none.json"])
    assert rc == 2 and "does not exist" in err


def test_method_option_of_another_method(capsys, tmp_path, img):
    from lowpoly.methods import METHODS

    others = [
        (m, o)
        for m in METHODS.values()
        if m.name != "delaunay"
        for o in m.options
        if o.dest not in {x.dest for x in METHODS["delaunay"].options} and not o.action
    ]
    if not others:
        pytest.skip("only one method registered")
    m, o = others[0]
    _bad(
        capsys,
        tmp_path,
        ["stylize", img, "--method", "delaunay", o.flag, str(o.default if o.default is not None else 1)],
        "is an option of",
    )


def test_help_has_examples(capsys):
    for argv in (["--help"], ["stylize", "--help"], ["info", "--help"], ["palettes", "--help"]):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 0
        assert "examples:" in capsys.readouterr().out


def test_real_process_one_line_no_traceback(tmp_path):
    """End to end in a fresh interpreter: the console entry point's error path."""
    out = tmp_path / "o.svg"
    r = subprocess.run(
        [sys.executable, "-m", "lowpoly", "stylize", str(tmp_path / "x.jpg"), "-o", str(out)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and not out.exists()
    r = subprocess.run(
        [sys.executable, "-m", "lowpoly", "stylize", "--bogus"], capture_output=True, text=True
    )
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
