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

import os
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
        _stop(proc)
    used = time.perf_counter() - t
    if not js.exists():
        raise RuntimeError(f"triangula wrote no {js.name} in {seconds:g} s")
    svg = _render_triangula(binary, js, workdir / "triangula", image)
    if not svg.exists():
        raise RuntimeError("triangula render wrote no SVG")
    return svg, used


def run_triangula_snapshots(
    binary: str,
    image: Path,
    points: int,
    times: tuple[float, ...],
    workdir: Path,
    threads: int = 2,
    cpu_out: dict | None = None,
) -> dict[float, Path]:
    """One `triangula run` (`threads` threads, saving every 2 generations), its JSON copied at each of
    `times` seconds after the start and each copy rendered (`triangula render`) to an SVG: {time: svg}.
    A copy that catches the file mid-write does not parse and is taken again a moment later. With
    `cpu_out`, the CPU seconds the run had used at each time are put there ({time: seconds})."""
    import json

    js = workdir / "triangula.json"
    cmd = [binary, "run", "-img", str(image), "-out", str(js)]
    cmd += ["-p", str(points), "-r", "2", "-t", str(threads)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    out, cpu = {}, {}
    try:
        for t in sorted(times):
            time.sleep(max(0.0, t0 + t - time.perf_counter()))
            for _ in range(200):
                try:
                    text = js.read_text()
                    json.loads(text)
                    break
                except (OSError, ValueError):
                    time.sleep(0.01)
            else:
                raise RuntimeError(f"triangula wrote no readable {js.name} by {t:g} s")
            snap = workdir / f"triangula-{t:g}s.json"
            snap.write_text(text)
            out[t] = snap
            cpu[t] = _cpu_seconds(proc.pid)
    finally:
        _stop(proc)
    svgs = {}
    for t, snap in out.items():
        svgs[t] = _render_triangula(binary, snap, workdir / snap.stem, image)
    if cpu_out is not None:
        cpu_out.update(cpu)
    return svgs


def _render_triangula(binary: str, js: Path, stem: Path, image: Path) -> Path:
    """`triangula render` of a saved run to STEM.svg (it appends .svg itself; a stem like 0.5s has a dot)."""
    subprocess.run(
        [binary, "render", "-in", str(js), "-out", str(stem), "-img", str(image)],
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        timeout=120,
    )
    return stem.parent / f"{stem.name}.svg"


def _stop(proc: subprocess.Popen) -> None:
    """Terminate a peer that runs until stopped (killed when it does not exit within 10 s)."""
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _cpu_seconds(pid: int) -> float:
    """User + system CPU seconds a running process has used so far (Linux /proc; NaN elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


def run_primitive(
    binary: str, image: Path, shapes: int, size: int, workdir: Path, timeout: float = 600, threads: int = 0
) -> tuple[Path, float]:
    """Run primitive with `shapes` triangles (mode 1), output `size` px wide, on `threads` workers (0: all
    cores). (svg path, seconds)."""
    svg = workdir / "primitive.svg"
    t = time.perf_counter()
    workers = ["-j", str(threads)] if threads else []
    subprocess.run(
        [binary, "-i", str(image), "-o", str(svg), "-n", str(shapes), "-m", "1", "-s", str(size), *workers],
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
