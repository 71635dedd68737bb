"""Peers side by side: Triangula and primitive (when their binaries are on PATH) against lowpoly's methods at
equal vertex count (Triangula, the paper's V = 300 for F = 512) or equal shape count (primitive), measured
by the same renderer and metrics (`benchmarks.peers.measure_svg`)."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from benchmarks.common import gallery_images, table  # noqa: E402
from benchmarks.peers import PEERS, find_peer, measure_svg, run_primitive, run_triangula  # noqa: E402

FACES = 512


def _row(name, seconds, m):
    return [
        name,
        seconds,
        m["faces"],
        m["fairness"],
        m["sa10"],
        m["min_angle"],
        m["overlaps"],
        m["psnr"],
        m["ssim"],
        m["delta_e"],
    ]


def run(quick: bool = False, faces: int = FACES) -> str:
    from lowpoly.image import load_image, resize
    from lowpoly.metrics import evaluate
    from lowpoly.pipeline import stylize

    found = {p: find_peer(p) for p in PEERS}
    head = "## Peers (Triangula, primitive)\n\n"
    if not any(found.values()):
        return head + (
            "Skipped: neither `triangula` nor `primitive` is on PATH. Put either binary on PATH and "
            "rerun `python -m benchmarks.run --only peers` to time it side by side with lowpoly.\n"
        )
    names = list(gallery_images().items())[: 1 if quick else 3]
    seconds = 10.0 if quick else 30.0
    rows, notes = [], []
    for name, src in names:
        img = load_image(src)
        size = 256  # peers are slow: the GUIDE's figures are at 256 px too
        img = resize(img, size, round(size * img.shape[0] / img.shape[1]))
        ours = {}
        for method in ("delaunay", "lawonn"):
            import time

            t = time.perf_counter()
            m = stylize(img, method=method, faces=faces, size=None)
            ours[method] = m
            rows.append(_row(f"{name} · lowpoly {method}", time.perf_counter() - t, evaluate(m, img)))
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            path = tmp / "input.png"
            from PIL import Image

            Image.fromarray((img * 255 + 0.5).astype("uint8")).save(path)
            if found["triangula"]:
                pts = ours["delaunay"].n_vertices
                try:
                    svg, used = run_triangula(found["triangula"], path, pts, seconds, tmp)
                    rows.append(
                        _row(
                            f"{name} · triangula ({pts} points, {seconds:g} s)",
                            used,
                            measure_svg(svg, img, tiling=True),
                        )
                    )
                except Exception as e:  # a peer's failure is a note, not a crash
                    notes.append(f"triangula failed on {name}: {e}")
            if found["primitive"]:
                n = faces // 4 if quick else faces
                try:
                    svg, used = run_primitive(found["primitive"], path, n, img.shape[1], tmp)
                    rows.append(
                        _row(f"{name} · primitive ({n} triangles)", used, measure_svg(svg, img, tiling=False))
                    )
                except Exception as e:
                    notes.append(f"primitive failed on {name}: {e}")
    missing = [p for p, b in found.items() if not b]
    text = head + table(
        [
            "run",
            "s",
            "faces",
            "fairness",
            "SA<10° %",
            "min angle °",
            "overlaps",
            "PSNR dB",
            "SSIM",
            "ΔE Oklab",
        ],
        rows,
    )
    text += (
        f"\n\nAt {size} px, F = {faces}; Triangula gets as many points as our `delaunay` mesh has vertices"
        f" and {seconds:g} s; primitive as many triangles as our faces (its shapes overlap: its fidelity is "
        "read from its own SVG rendered by resvg, its quality from its triangles alone)."
    )
    if missing:
        text += f" Not on PATH: {', '.join(missing)}."
    if notes:
        text += "\n\n" + "\n".join(f"- {n}" for n in notes)
    return text + "\n"


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv))
