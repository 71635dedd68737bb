"""JSON export/import: vertices, faces, colors, palette and indices, parameters and version; exact round trip
(floats are written with Python's shortest round-tripping repr)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import __version__
from ..color.palette import Palette
from ..errors import InputError
from ..mesh import Mesh

FORMAT = "lowpoly-mesh"
FORMAT_VERSION = 1  # bump on any change a reader must know about; schema: data/mesh.schema.json


def _plain(x):
    """JSON-safe copy of method parameters (arrays become shapes: a weight map is not worth inlining)."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return f"array{list(x.shape)}"
    if isinstance(x, (np.integer, np.floating)):
        return x.item()
    if x is None or isinstance(x, (bool, int, float, str)):
        return x
    return str(x)


def to_dict(mesh: Mesh) -> dict:
    d = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "version": __version__,
        "width": mesh.width,
        "height": mesh.height,
        "vertices": mesh.vertices.tolist(),
        "faces": mesh.faces.tolist(),
        "colors": mesh.colors.tolist(),
        "palette": None
        if mesh.palette is None
        else {"name": mesh.palette.name, "colors": mesh.palette.colors.tolist()},
        "palette_index": None if mesh.palette_index is None else mesh.palette_index.tolist(),
        "parameters": _plain(mesh.meta),
    }
    return d


def from_dict(d: dict) -> Mesh:
    try:
        if d.get("format") != FORMAT:
            raise KeyError("format")
        fv = d.get("format_version", 1)  # files from before the field are version 1
        if not isinstance(fv, int) or fv > FORMAT_VERSION:
            raise InputError(
                f"mesh JSON format version {fv!r} is newer than this lowpoly reads ({FORMAT_VERSION}); "
                "upgrade lowpoly"
            )
        pal = d.get("palette")
        palette = None if pal is None else Palette(pal["colors"], pal.get("name", "custom"))
        return Mesh(
            np.array(d["vertices"], dtype=np.float64).reshape(-1, 2),
            np.array(d["faces"], dtype=np.int64).reshape(-1, 3),
            d["width"],
            d["height"],
            colors=np.array(d["colors"], dtype=np.float64).reshape(-1, 3),
            palette=palette,
            palette_index=None if d.get("palette_index") is None else np.array(d["palette_index"], np.int64),
            meta=d.get("parameters") or {},
        )
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(f"not a lowpoly mesh JSON file (missing or bad field {e})") from None


def dumps(mesh: Mesh, **_) -> bytes:
    return json.dumps(to_dict(mesh)).encode()


def save(mesh: Mesh, path, **_) -> None:
    Path(path).write_bytes(dumps(mesh))


def loads(data: bytes | str, name: str = "the JSON data") -> Mesh:
    try:
        d = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"cannot read mesh JSON {name}: {e}") from None
    if not isinstance(d, dict):
        raise InputError(f"{name} is not a lowpoly mesh JSON file")
    return from_dict(d)


def load(path) -> Mesh:
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise InputError(f"cannot read mesh JSON {str(path)!r}: {e}") from None
    return loads(data, repr(str(path)))
