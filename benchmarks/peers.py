"""Peer tools run side by side with lowpoly when their binaries are on PATH: Triangula (genetic algorithm over
N points, Delaunay, mean colors) and fogleman/primitive (translucent overlapping shapes).

Each runner returns the SVG it made and the wall time; `measure_svg` measures that SVG with the same
metrics as our meshes. A Triangula SVG is a triangulation, parsed into a Mesh (`lowpoly.metrics.load_result`)
and rendered by our rasterizer when it is a valid tiling; primitive's shapes overlap and are translucent, so
its fidelity comes from rendering the SVG itself (resvg) and its triangle quality from its triangles alone.

Examples
--------
>>> find_peer("no-such-peer-binary") is None
True
"""

from __future__ import annotations

import shutil
import subprocess
import time
from pathlib import Path

import numpy as np

PEERS = ("triangula", "primitive")


def find_peer(name: str) -> str | None:
    """Path of the peer's binary on PATH, or None."""
    return shutil.which(name)


def run_triangula(binary: str, image: Path, points: int, seconds: float, workdir: Path) -> tuple[Path, float]:
    """Run `triangula run` for `seconds` (it never stops by itself; it saves every `-r` generations), then
    `triangula render` to an SVG. Returns (svg path, seconds of optimisation)."""
    js = workdir / "triangula.json"
    t = time.perf_counter()
    proc = subprocess.Popen(
        [binary, "run", "-img", str(image), "-out", str(js), "-p", str(points), "-r", "50"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        proc.wait(timeout=seconds)
    except subprocess.TimeoutExpired:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    used = time.perf_counter() - t
    if not js.exists():
        raise RuntimeError(f"triangula wrote no {js.name} in {seconds:g} s")
    stem = workdir / "triangula"
    subprocess.run(
        [binary, "render", "-in", str(js), "-out", str(stem), "-img", str(image)],
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        timeout=120,
    )
    svg = stem.with_suffix(".svg")
    if not svg.exists():
        raise RuntimeError("triangula render wrote no SVG")
    return svg, used


def run_primitive(
    binary: str, image: Path, shapes: int, size: int, workdir: Path, timeout: float = 600
) -> tuple[Path, float]:
    """Run primitive with `shapes` triangles (mode 1), output `size` px wide. (svg path, seconds)."""
    svg = workdir / "primitive.svg"
    t = time.perf_counter()
    subprocess.run(
        [binary, "-i", str(image), "-o", str(svg), "-n", str(shapes), "-m", "1", "-s", str(size)],
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        timeout=timeout,
    )
    return svg, time.perf_counter() - t


def triangle_soup(svg: Path) -> np.ndarray:
    """T×3×2 triangles of an SVG (filled 3-vertex polygons and paths; rectangles such as a background and
    other shapes are left out)."""
    import svgelements as se

    doc = se.SVG.parse(str(svg), reify=True)
    out = []
    for el in doc.elements():
        if not isinstance(el, se.Shape) or isinstance(el, (se.Group, se.SVG, se.Rect)):
            continue
        for sub in se.Path(el).as_subpaths():
            pts = [(s.end.x, s.end.y) for s in se.Path(sub) if isinstance(s, (se.Move, se.Line))]
            if len(pts) > 3 and np.allclose(pts[0], pts[-1]):
                pts = pts[:-1]
            if len(pts) == 3:
                out.append(pts)
    return np.array(out, dtype=np.float64).reshape(-1, 3, 2)


def measure_svg(svg: Path, image: np.ndarray, tiling: bool) -> dict:
    """The `lowpoly.metrics.evaluate` figures of a peer's SVG (see the module docstring)."""
    from lowpoly import geometry
    from lowpoly.metrics import evaluate, fidelity_of_render, load_result, render_svg

    h, w = image.shape[:2]
    if tiling:
        mesh = load_result(svg)
        if (mesh.width, mesh.height) != (w, h):
            mesh = mesh.scaled(w, h)
        return evaluate(mesh, image)
    tri = triangle_soup(svg)
    v, f = tri.reshape(-1, 2), np.arange(3 * len(tri)).reshape(-1, 3)
    ang = np.degrees(geometry.angles(v, f).min(axis=1))
    out = {
        "faces": len(tri),
        "fairness": float(geometry.fairness(v, f).mean()),
        "sa10": float(100 * np.mean(ang < 10)),
        "min_angle": float(ang.min()),
        "min_area": float(np.abs(geometry.signed_areas(v, f)).min()),
        "overlaps": int(len(np.unique(geometry.overlapping_pairs(v, f)))),
        "valid": False,
    }
    out.update(fidelity_of_render(render_svg(Path(svg).read_text(), w, h), image))
    return out
