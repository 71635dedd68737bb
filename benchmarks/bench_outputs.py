"""Outputs as other tools see them: SVG seams in real renderers, and embroidery files as a machine reads
them (stitch lengths, locks, underlay), on the astronaut at 512 faces.

    PYTHONPATH=src python -m benchmarks.bench_outputs
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from benchmarks.common import table, timed


def _seams(mesh) -> str:
    from tests import svg_render as R

    from lowpoly.export import svg

    rows = []
    for label, text in (("default", svg.to_svg(mesh)), ("--no-seams-fix", svg.to_svg(mesh, seams=False))):
        for r in R.RENDERERS:
            if not R.available(r):
                rows.append([label, r, "not installed", "", "", ""])
                continue
            for bg in (None, "white", "black"):
                s = R.seam_stats(mesh, text, r, bg)
                rows.append(
                    [label, r, bg or "none", s["min_alpha"], s["alpha_under_255"], s["max_color_dev"]]
                )
    head = ["SVG", "renderer", "background", "min alpha", "pixels alpha < 255", "max color deviation"]
    return table(head, rows)


def _stitches(mesh) -> str:
    import numpy as np
    from tests import stitch_stats as S

    from lowpoly.fabricate import fabricate

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for outline in ("running", "satin"):
            out = Path(tmp) / outline
            rep = fabricate(mesh, "embroidery", 120, out, stitch_mm=3.0, outline=outline)
            for ext in ("dst", "pes"):
                s = S.stitch_stats(out / f"embroidery.{ext}")
                L = s["stitch_lengths"]
                locked = sum(S.is_lock(s["xy"][r[:5]]) and S.is_lock(s["xy"][r[-5:]]) for r in s["runs"])
                rows.append(
                    [
                        outline,
                        ext,
                        s["stitches"],
                        rep["underlay_stitches"],
                        f"{L.max():.2f}",
                        int((L > 3.0).sum()),
                        int((L > 7.0).sum()),
                        int((L > 12.1).sum()),
                        f"{locked} / {len(s['runs'])}",
                        f"{float(np.abs(np.diff(s['xy'], axis=0)).max()):.1f}",
                    ]
                )
    head = [
        "outline",
        "file",
        "stitches",
        "underlay",
        "longest mm",
        "> 3 mm",
        "> 7 mm",
        "> 12.1 mm",
        "runs with tie-in and tie-off",
        "longest record per axis mm",
    ]
    return table(head, rows)


def run(quick: bool = False) -> str:
    import lowpoly
    from lowpoly.export import svg

    mesh = lowpoly.stylize("example:astronaut", faces=512, palette="borkfest", seed=0)
    t_on = timed(svg.to_svg, mesh, repeat=3 if quick else 7)[0]
    t_off = timed(svg.to_svg, mesh, seams=False, repeat=3 if quick else 7)[0]
    return "\n\n".join(
        [
            "## Outputs: seams and stitches",
            "Astronaut, 512 faces, palette borkfest, seed 0. Pixels judged: every pixel whose centre is at "
            "least 1.5 px inside a one-color region (exact shapely regions), expected exactly that color.",
            _seams(mesh),
            f"SVG export: {1000 * t_on:.1f} ms with the seam underlay, {1000 * t_off:.1f} ms exact triangles "
            "only (medians).",
            "Embroidery at 120 mm, `--stitch-mm 3`, read back with pyembroidery:",
            _stitches(mesh),
        ]
    )


if __name__ == "__main__":
    print(run())
