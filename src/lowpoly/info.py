"""`lowpoly info`: what a mesh file holds — size, counts, triangle quality, colors, validity — as text
lines or as a JSON document with a versioned schema (``data/info.schema.json``, docs/formats.md).

Examples
--------
>>> from lowpoly.mesh import Mesh
>>> m = Mesh([[0, 0], [4, 0], [4, 3], [0, 3]], [[0, 1, 2], [0, 2, 3]], 4, 3, colors=[[1, 0, 0], [0, 0, 1]])
>>> d = info_dict(m)
>>> d["format"], d["format_version"], d["faces"], d["valid"]
('lowpoly-info', 1, 2, True)
"""

from __future__ import annotations

import json
from importlib import resources

FORMAT = "lowpoly-info"
FORMAT_VERSION = 1  # bump with any change to the fields; the schema file says what each version holds


def info_dict(mesh, source: str | None = None) -> dict:
    """Everything `lowpoly info` reports, as plain JSON types."""
    from . import __version__
    from .color.palette import to_hex
    from .metrics import mesh_quality, overlaps, palette_membership

    q = mesh_quality(mesh)
    problems = mesh.problems()
    palette = None
    if mesh.palette is not None:
        palette = {
            "name": mesh.palette.name,
            "colors": list(mesh.palette.hex),
            "faces_on_palette": round(float(palette_membership(mesh)), 6),
        }
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "lowpoly_version": __version__,
        "source": source,
        "width_px": mesh.width,
        "height_px": mesh.height,
        "faces": q["faces"],
        "vertices": mesh.n_vertices,
        "fairness": _finite(q["fairness"], 6),
        "sa10_percent": _finite(q["sa10"], 4),
        "min_angle_deg": _finite(q["min_angle"], 4),
        "min_area_px2": _finite(q["min_area"]),
        "colors": len({to_hex(c) for c in mesh.colors}),
        "overlapping_faces": overlaps(mesh.vertices, mesh.faces),
        "palette": palette,
        "valid": not problems,
        "problems": problems,
    }


def _finite(x: float, digits: int | None = None) -> float | None:
    """JSON has no NaN: a figure a broken mesh cannot give is null."""
    import math

    if not math.isfinite(x):
        return None
    return round(x, digits) if digits is not None else x


def _fmt(x, spec: str) -> str:
    return "n/a" if x is None else format(x, spec)


def info_lines(mesh) -> list[str]:
    """The same report as aligned text lines."""
    d = info_dict(mesh)
    lines = [
        f"size          {d['width_px']:g} x {d['height_px']:g} px",
        f"faces         {d['faces']}",
        f"vertices      {d['vertices']}",
        f"fairness      {_fmt(d['fairness'], '.4f')}",
        f"SA<10         {_fmt(d['sa10_percent'], '.2f')} %",
        f"min angle     {_fmt(d['min_angle_deg'], '.2f')} deg",
        f"min area      {_fmt(d['min_area_px2'], '.4g')} px^2",
        f"colors        {d['colors']}",
        f"overlaps      {d['overlapping_faces']} faces",
    ]
    if d["palette"] is not None:
        p = d["palette"]
        lines.append(
            f"palette       {p['name']} ({len(p['colors'])} colors), "
            f"{100 * p['faces_on_palette']:.1f} % of faces exactly on it"
        )
    lines.append("valid         yes" if d["valid"] else "valid         NO: " + "; ".join(d["problems"]))
    return lines


def schema(name: str = "info") -> dict:
    """The JSON Schema of `lowpoly info --json` ('info') or of the mesh JSON file ('mesh')."""
    return json.loads(resources.files("lowpoly").joinpath(f"data/{name}.schema.json").read_text())
