"""Peer detection and measurement with fake `triangula` / `primitive` binaries on PATH."""

import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks import bench_peers  # noqa: E402
from benchmarks.peers import (  # noqa: E402
    find_peer,
    measure_svg,
    run_primitive,
    run_triangula,
    run_triangula_snapshots,
)

FAKE_TRIANGULA = """\
#!{python}
# fake triangula: `run` writes its json and exits; `render` writes OUT.svg, two triangles tiling the image
import sys
from PIL import Image
a = sys.argv[1:]
arg = lambda flag: a[a.index(flag) + 1]
if a[0] == "run":
    open(arg("-out"), "w").write('{{"points": %s}}' % arg("-p"))
else:
    w, h = Image.open(arg("-img")).size
    open(arg("-out") + ".svg", "w").write(
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{{w}}" height="{{h}}">'
        f'<path fill="#ff0000" d="M0,0L{{w}},0L{{w}},{{h}}Z"/>'
        f'<path fill="#0000ff" d="M0,0L{{w}},{{h}}L0,{{h}}Z"/></svg>')
"""

FAKE_PRIMITIVE = """\
#!{python}
# fake primitive: a background rectangle and two overlapping translucent triangles
import sys
a = sys.argv[1:]
arg = lambda flag: a[a.index(flag) + 1]
s = int(arg("-s"))
open(arg("-o"), "w").write(
    f'<svg xmlns="http://www.w3.org/2000/svg" width="{{s}}" height="{{s}}">'
    f'<rect width="{{s}}" height="{{s}}" fill="#808080"/>'
    f'<polygon fill="#ff0000" fill-opacity="0.5" points="0,0 {{s}},0 0,{{s}}"/>'
    f'<polygon fill="#00ff00" fill-opacity="0.5" points="{{s}},{{s}} {{s}},0 0,{{s}}"/>'
    f'<polygon fill="#0000ff" fill-opacity="0.5" points="10,10 60,10 10,60"/></svg>')
"""


@pytest.fixture
def fake_bin(tmp_path, monkeypatch):
    d = tmp_path / "bin"
    d.mkdir()
    for name, text in (("triangula", FAKE_TRIANGULA), ("primitive", FAKE_PRIMITIVE)):
        p = d / name
        p.write_text(text.format(python=sys.executable))
        p.chmod(0o755)
    monkeypatch.setenv("PATH", str(d) + os.pathsep + os.environ.get("PATH", ""))
    return d


def test_detection(fake_bin, monkeypatch):
    assert find_peer("triangula") == str(fake_bin / "triangula")
    monkeypatch.setenv("PATH", str(fake_bin.parent / "empty"))
    assert find_peer("triangula") is None and find_peer("primitive") is None


def input_png(tmp_path, w=96, h=64):
    from PIL import Image

    img = np.random.default_rng(0).random((h, w, 3)).astype(np.float32)
    p = tmp_path / "in.png"
    Image.fromarray((img * 255).astype(np.uint8)).save(p)
    return p, np.asarray(Image.open(p), dtype=np.float32) / 255


def test_triangula_svg_is_measured_as_a_mesh(fake_bin, tmp_path):
    path, img = input_png(tmp_path)
    svg, secs = run_triangula(find_peer("triangula"), path, 300, 5.0, tmp_path)
    assert secs < 5.0
    m = measure_svg(svg, img, tiling=True)
    assert m["faces"] == 2 and m["valid"] and m["overlaps"] == 0
    assert np.isfinite(m["psnr"]) and m["fairness"] > 0


def test_triangula_snapshots_are_taken_at_each_time_and_rendered(fake_bin, tmp_path):
    path, img = input_png(tmp_path)
    t = time.perf_counter()
    svgs = run_triangula_snapshots(find_peer("triangula"), path, 260, (0.3, 0.1), tmp_path, threads=2)
    assert time.perf_counter() - t >= 0.3
    assert sorted(svgs) == [0.1, 0.3]
    assert all(svg.exists() and svg.stem == f"triangula-{k:g}s" for k, svg in svgs.items())
    assert '"points": 260' in (tmp_path / "triangula-0.3s.json").read_text()
    assert all(measure_svg(svg, img, tiling=True)["valid"] for svg in svgs.values())


def test_primitive_svg_is_measured_as_shapes(fake_bin, tmp_path):
    path, img = input_png(tmp_path, 96, 96)
    svg, _ = run_primitive(find_peer("primitive"), path, 3, 96, tmp_path)
    m = measure_svg(svg, img, tiling=False)
    assert m["faces"] == 3  # the background rectangle is not a triangle
    assert m["overlaps"] == 2 and not m["valid"]  # the small triangle lies on the first one
    assert np.isfinite(m["psnr"])


def test_suite_runs_the_peers_it_finds(fake_bin):
    text = bench_peers.run(quick=True, faces=64)
    assert "triangula (" in text and "primitive (" in text and "lowpoly lawonn" in text
    assert "failed" not in text


def test_suite_skips_without_peers(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    assert "Skipped" in bench_peers.run(quick=True)


def test_faithful_suite_skips_without_triangula(tmp_path, monkeypatch):
    from benchmarks import bench_faithful

    monkeypatch.setenv("PATH", str(tmp_path))
    assert "Skipped" in bench_faithful.run(quick=True)
