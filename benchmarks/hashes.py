"""Output fingerprints: a hash of every method's and color mode's result on fixed seeds, for refactoring.

Each case runs `lowpoly.stylize` (small sizes and step counts, so the whole table takes a few minutes) and
hashes the mesh arrays (vertices, faces, colors, palette indices), the palette and the SVG text; the
fabrication kinds hash their report and every file they write. A refactoring that should not change
behaviour must leave the table identical.

Run: ``PYTHONPATH=src python -m benchmarks.hashes [--only NAME,...] [--out FILE]``; with ``--check FILE``
it compares against a table written earlier and exits 1 on any difference.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

IMAGE = "example:astronaut"
SIZE = 64
PALETTE = "slowly"

# name → stylize keywords (method, faces, colors, method options); every method, every color mode, and
# alps' structural modes, both color versions and plan / no plan
CASES: dict[str, dict] = {
    "delaunay/mean": dict(method="delaunay", faces=120, palette=None),
    "delaunay/argmax": dict(method="delaunay", faces=120, colors="argmax"),
    "delaunay/softmax": dict(method="delaunay", faces=120, colors="softmax"),
    "delaunay/plan": dict(method="delaunay", faces=120, colors="plan"),
    "delaunay/band": dict(method="delaunay", faces=120, colors="argmax", stat="band"),
    "thinning/argmax": dict(method="thinning", faces=120, colors="argmax", n_superpixels=300),
    "thinning/softmax": dict(method="thinning", faces=120, colors="softmax", n_superpixels=300),
    "thinning/mean": dict(method="thinning", faces=120, palette=None, n_superpixels=300),
    "thinning/points": dict(method="thinning", faces=None, points=60, n_superpixels=300, contrast=0.5),
    "thinning/plan": dict(method="thinning", faces=120, colors="plan", n_superpixels=300),
    "artistic/argmax": dict(method="artistic", faces=120, colors="argmax", iterations=3),
    "artistic/softmax": dict(method="artistic", faces=120, colors="softmax", iterations=3),
    "artistic/mean": dict(method="artistic", faces=120, palette=None, iterations=3),
    "artistic/points": dict(method="artistic", faces=None, points=80, palette=None, iterations=3),
    "lawonn/argmax": dict(method="lawonn", faces=120, colors="argmax", iterations=10),
    "lawonn/softmax": dict(method="lawonn", faces=120, colors="softmax", iterations=10, flips="delaunay"),
    "lawonn/mean": dict(method="lawonn", faces=120, palette=None, iterations=10),
    "fit/argmax": dict(method="fit", faces=120, colors="argmax", steps=6, n_superpixels=300),
    "fit/mean": dict(method="fit", faces=120, palette=None, steps=6, n_superpixels=300, solve="mean"),
    "fast/argmax": dict(method="fast", faces=120, colors="argmax"),
    "fast/no-plan": dict(method="fast", faces=120, colors="argmax", plan=False),
    "gh98/argmax": dict(method="gh98", faces=120, colors="argmax"),
    "gh98/mean": dict(method="gh98", faces=120, palette=None, cell=4.0),
    "gh98/plan": dict(method="gh98", faces=120, colors="plan"),
    "alps/argmax": dict(method="alps", faces=64, colors="argmax", steps=8, refine_steps=4),
    "alps/softmax": dict(method="alps", faces=64, colors="softmax", steps=8),
    "alps/no-plan/argmax": dict(
        method="alps", faces=64, colors="argmax", steps=8, refine_steps=4, plan=False
    ),
    "alps/no-plan/softmax": dict(method="alps", faces=64, colors="softmax", steps=8, plan=False),
    "alps/no-palette": dict(method="alps", faces=64, palette=None, steps=8),
    "alps/symmetry": dict(method="alps", faces=64, colors="argmax", steps=8, refine_steps=4, symmetry=True),
    "alps/symmetry/softmax": dict(method="alps", faces=64, colors="softmax", steps=8, symmetry=True),
    "alps/grid": dict(method="alps", faces=64, colors="argmax", steps=8, refine_steps=4, grid=True),
    "alps/grid/softmax": dict(method="alps", faces=64, colors="softmax", steps=8, grid=True, plan=False),
    "alps/circle": dict(method="alps", faces=96, colors="argmax", steps=8, refine_steps=4, circle=True),
    "alps/circle/softmax": dict(method="alps", faces=96, colors="softmax", steps=8, circle=True),
    "alps/zero-steps": dict(method="alps", faces=64, colors="argmax", steps=0),
}
# cases whose result differs between processes on the unchanged code: cv2.distanceTransform's precise
# mask (the artistic method's distance to its constrained edges) rounds differently in the last bits from
# one process to the next (about 1e-6 px on a few hundred pixels), so the baseline lists each value seen
NONDETERMINISTIC = ("artistic/",)
KINDS = ("mosaic", "stencil", "patchwork", "embroidery", "crochet")


def _digest(*parts) -> str:
    h = hashlib.sha256()
    for p in parts:
        if p is None:
            h.update(b"<none>")
        elif isinstance(p, np.ndarray):
            a = np.ascontiguousarray(p)
            h.update(f"{a.dtype}{a.shape}".encode())
            h.update(a.tobytes())
        elif isinstance(p, bytes):
            h.update(p)
        else:
            h.update(str(p).encode())
    return h.hexdigest()[:16]


def mesh_hash(mesh) -> str:
    from lowpoly.export.svg import to_svg

    pal = None if mesh.palette is None else mesh.palette.colors
    return _digest(mesh.vertices, mesh.faces, mesh.colors, mesh.palette_index, pal, to_svg(mesh))


# files whose writers stamp the time or random ids (ezdxf's DXF, the PDF writer, pyembroidery's JEF): their
# content comes from the same plan the report and the other files are written from, so they are left out
STAMPED = (".dxf", ".pdf", ".jef")


def fabricate_hash(mesh, kind: str) -> str:
    from lowpoly.fabricate import fabricate

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / kind
        report = fabricate(mesh, kind, width_mm=200, out_dir=out)
        files = sorted(p for p in out.rglob("*") if p.is_file())
        return _digest(
            json.dumps(report, sort_keys=True),
            *[(p.name, p.read_bytes()) for p in files if p.suffix not in STAMPED],
        )


def run(only: set[str] | None = None) -> dict[str, str]:
    import lowpoly

    table = {}
    for name, kw in CASES.items():
        if only and name not in only:
            continue
        kw = {"palette": PALETTE, **kw}
        t = time.perf_counter()
        mesh = lowpoly.stylize(IMAGE, size=SIZE, seed=3, **kw)
        table[name] = mesh_hash(mesh)
        print(f"{name:28s} {table[name]}  ({time.perf_counter() - t:.1f} s)", file=sys.stderr)
    base = None
    for kind in KINDS:
        name = f"fabricate/{kind}"
        if only and name not in only:
            continue
        if base is None:
            base = lowpoly.stylize(IMAGE, method="delaunay", faces=60, palette=PALETTE, size=SIZE, seed=3)
        table[name] = fabricate_hash(base, kind)
        print(f"{name:28s} {table[name]}", file=sys.stderr)
    return table


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="comma-separated case names")
    ap.add_argument("--out", help="write the table as JSON")
    ap.add_argument("--check", help="compare with a JSON table written before; exit 1 on a difference")
    a = ap.parse_args(argv)
    table = run(set(a.only.split(",")) if a.only else None)
    print("| case | hash |\n| --- | --- |")
    for k, v in table.items():
        print(f"| {k} | `{v}` |")
    if a.out:
        Path(a.out).write_text(json.dumps(table, indent=1) + "\n")
    if a.check:
        want = json.loads(Path(a.check).read_text())
        # a list: every value seen on the unchanged code (see NONDETERMINISTIC)
        bad = [k for k in table if table[k] not in np.atleast_1d(want.get(k)).tolist()]
        for k in bad:
            print(f"DIFFERS: {k}: {want.get(k)} -> {table[k]}", file=sys.stderr)
        print(f"{len(table) - len(bad)}/{len(table)} identical", file=sys.stderr)
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
