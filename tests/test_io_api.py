"""Pipes and the Python API: stdin/stdout, PIL images, bytes and file objects in and out, notebook reprs,
__geo_interface__ and shapely."""

import io
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

import lowpoly
from lowpoly import export, stylize
from lowpoly.errors import InputError

KW = dict(faces=60, palette="slowly", seed=4, size=64)


@pytest.fixture(scope="module")
def photo(tmp_path_factory):
    p = tmp_path_factory.mktemp("in") / "photo.png"
    rng = np.random.default_rng(3)
    Image.fromarray((rng.random((48, 72, 3)) * 255).astype(np.uint8)).save(p)
    return p


@pytest.fixture(scope="module")
def art(photo):
    return stylize(photo, **KW)


def _same(a, b):
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    assert np.array_equal(a.colors, b.colors)


@pytest.mark.parametrize("kind", ["pil", "bytes", "binary file", "open file"])
def test_stylize_takes_images_as_objects(photo, art, kind):
    data = photo.read_bytes()
    if kind == "pil":
        src = Image.open(photo)
    elif kind == "bytes":
        src = data
    elif kind == "binary file":
        src = io.BytesIO(data)
    else:
        src = open(photo, "rb")
    try:
        _same(stylize(src, **KW), art)
    finally:
        if kind == "open file":
            src.close()


def test_bad_image_bytes_are_an_input_error():
    with pytest.raises(InputError, match="not an image"):
        lowpoly.load_image(b"certainly not a picture")


@pytest.mark.parametrize("fmt", ["svg", "json", "png"])
def test_save_to_file_objects(art, tmp_path, fmt):
    buf = io.BytesIO()
    assert export.save(art, buf, format=fmt) is None
    on_disk = export.save(art, tmp_path / f"m.{fmt}").read_bytes()
    assert buf.getvalue() == on_disk
    if fmt == "png":
        assert Image.open(io.BytesIO(buf.getvalue())).size == (72, 48)
        with pytest.raises(InputError, match="binary"):
            export.save(art, io.StringIO(), format="png")
        return
    text = io.StringIO()
    export.save(art, text, format=fmt)
    assert text.getvalue().encode() == on_disk
    # and back, from bytes and from a stream, recognised by content
    for src in (buf.getvalue(), io.BytesIO(buf.getvalue()), io.StringIO(text.getvalue())):
        back = export.load(src)
        assert back.n_faces == art.n_faces and back.palette == art.palette


def test_a_stream_needs_a_format(art):
    with pytest.raises(InputError, match="needs a format"):
        export.save(art, io.BytesIO())
    with pytest.raises(InputError, match="unknown format"):
        export.save(art, io.BytesIO(), format="bmp")


def _cli(args, stdin=None):
    env = {**os.environ, "PYTHONPATH": str(Path(lowpoly.__file__).parents[1])}
    return subprocess.run([sys.executable, "-m", "lowpoly", *args], input=stdin, capture_output=True, env=env)


def test_stdin_to_stdout_round_trip(photo, art):
    argv = ["stylize", "-", "-o", "-", "--format", "json", "-q", "--faces", "60", "--palette", "slowly"]
    r = _cli([*argv, "--seed", "4", "--size", "64"], stdin=photo.read_bytes())
    assert r.returncode == 0, r.stderr
    assert r.stderr == b""  # -q: stdout holds the mesh and nothing else
    back = export.load(r.stdout)
    _same(back, art)
    assert json.loads(r.stdout)["format"] == "lowpoly-mesh"
    r = _cli(["info", "-"], stdin=r.stdout)
    assert r.returncode == 0 and b"valid         yes" in r.stdout


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["stylize", "example:camera", "-o", "-"], "needs a format"),
        (["stylize", "example:camera", "-o", "-", "-o", "-", "--format", "svg"], "only one output"),
        (["stylize", "example:camera", "-o", "a.svg", "--format", "svg"], "--format is for -o -"),
        (["stylize", "-", "-o", "-", "--format", "svg"], "stdin is empty"),
    ],
)
def test_pipe_mistakes_are_one_line(argv, needle, capsysbinary, monkeypatch):
    from lowpoly.cli import main

    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"")))  # an empty pipe
    try:
        rc = main(argv)
    except SystemExit as e:
        rc = e.code
    out, err = capsysbinary.readouterr()
    err = err.decode()
    assert rc == 2 and len(err.strip().splitlines()) == 1 and needle in err, err
    assert out == b""


def test_a_closed_pipe_ends_quietly():
    env = {**os.environ, "PYTHONPATH": str(Path(lowpoly.__file__).parents[1])}
    p = subprocess.Popen(
        [sys.executable, "-m", "lowpoly", "palettes"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env
    )
    p.stdout.close()  # the reader is gone before anything is written (like `| true`; head -1 after a line)
    err = p.stderr.read().decode()
    assert p.wait() == 141 and "Traceback" not in err and "BrokenPipe" not in err, err


def test_notebook_reprs(art):
    root = ET.fromstring(art._repr_svg_())
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    im = Image.open(io.BytesIO(art._repr_png_()))
    assert im.format == "PNG" and im.size == (72, 48)


def test_geo_interface_and_shapely(art):
    import shapely
    from shapely.geometry import shape

    polys = art.to_shapely()
    assert len(polys) == art.n_faces
    np.testing.assert_allclose(shapely.area(polys), art.areas)
    # the faces tile the image: their union is the whole rectangle
    assert shapely.coverage_union_all(polys).equals(shapely.box(0, 0, art.width, art.height))
    gi = art.__geo_interface__
    assert gi["type"] == "FeatureCollection" and len(gi["features"]) == art.n_faces
    feats = gi["features"]
    assert [shape(f["geometry"]).area for f in feats] == pytest.approx(art.areas.tolist())
    assert [f["properties"]["palette_index"] for f in feats] == art.palette_index.tolist()
    assert {f["properties"]["fill"] for f in feats} <= set(art.palette.hex)
    json.dumps(gi)  # plain JSON types only


@settings(max_examples=80, deadline=None)
@given(
    data=st.one_of(
        st.binary(max_size=200),
        st.text(max_size=200).map(lambda t: ("<svg>" + t).encode()),
        st.text(max_size=200).map(lambda t: ('{"format": "lowpoly-mesh", ' + t).encode()),
    )
)
def test_any_bytes_load_or_fail_cleanly(data):
    """Whatever arrives on stdin: a mesh, or an InputError — never another exception."""
    try:
        export.load(data)
    except InputError:
        pass


@settings(max_examples=40, deadline=None)
@given(data=st.binary(max_size=300))
def test_any_image_bytes_load_or_fail_cleanly(data):
    try:
        lowpoly.load_image(data)
    except InputError:
        pass
