"""Exports and loaders, chosen by file extension; one module per format.

Adding a format touches one file: write ``save(mesh, path, **options)`` (and optionally ``load(path)``) in a
module and register it in `FORMATS`.

Examples
--------
>>> sorted(FORMATS)
['.json', '.png', '.svg']
"""

from __future__ import annotations

import io
import os
import tempfile
from contextlib import ExitStack, contextmanager
from pathlib import Path

from ..errors import InputError
from . import json as _json
from . import png as _png
from . import svg as _svg

FORMATS = {".svg": _svg, ".png": _png, ".json": _json}


def format_of(path, format: str | None = None) -> str:
    """The format extension ('.svg', '.png', '.json') named by `format` or else by `path`'s extension."""
    if format is not None:
        ext = "." + str(format).lower().lstrip(".")
        if ext not in FORMATS:
            raise InputError(
                f"unknown format {format!r}: use one of {', '.join(f[1:] for f in sorted(FORMATS))}"
            )
        return ext
    if _is_stream(path) or str(path) == "-":
        raise InputError(
            f"writing to a stream needs a format: give --format {'|'.join(f[1:] for f in sorted(FORMATS))}"
        )
    ext = Path(path).suffix.lower()
    if ext not in FORMATS:
        raise InputError(
            f"unknown output format {ext or '(none)'!r} for {str(path)!r}: use one of {', '.join(sorted(FORMATS))}"
        )
    return ext


def _is_stream(x) -> bool:
    return hasattr(x, "write") or hasattr(x, "read")


def check_writable(path) -> Path:
    """Fail early (before any work) when `path` cannot be written."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise InputError(f"output {str(p)!r} is a folder; give a file name such as out.svg")
    if not parent.is_dir():
        raise InputError(f"cannot write {str(p)!r}: folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise InputError(f"cannot write {str(p)!r}: permission denied")
    return p


@contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path`; rename it over `path` only if the block succeeds, so a failure
    never leaves a partial output file."""
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".part", dir=p.parent if str(p.parent) else ".")
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        yield Path(tmp)
        os.chmod(
            tmp, 0o666 & ~umask
        )  # mkstemp makes 0600; give the file the permissions a plain open() would
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save(mesh, path, format: str | None = None, **options) -> Path | None:
    """Write `mesh` to `path` in the format `format` names or else its extension (atomically).

    `path` may also be a file object opened for writing (binary, or text for svg and json); then
    `format` is required. Options: ``seams`` and ``width_mm`` (svg), ``width``/``height`` (png)."""
    module = FORMATS[format_of(path, format)]
    if _is_stream(path):
        data = module.dumps(mesh, **options)
        if isinstance(path, io.TextIOBase):
            if module is _png:
                raise InputError("a PNG is binary: give a file opened in binary mode ('wb')")
            path.write(data.decode())
        else:
            path.write(data)
        return None
    check_writable(path)
    with atomic_path(path) as tmp:
        module.save(mesh, tmp, **options)
    return Path(path)


def save_all(mesh, paths, then=None, **options) -> list[Path]:
    """Write `mesh` to every path in `paths` (formats by extension), all or nothing: each is written to a
    temporary file beside it, and they are renamed into place only once every one of them is written, so a
    failure in any leaves none of the set behind. `then`, if given, is called once the files are written
    and before they are renamed (e.g. the fabrication folder of the same set): if it fails, none is left."""
    for p in paths:
        format_of(p)
        check_writable(p)
    with ExitStack() as stack:
        temps = [(FORMATS[format_of(p)], stack.enter_context(atomic_path(p))) for p in paths]
        for module, tmp in temps:
            module.save(mesh, tmp, **options)
        if then is not None:
            then()
    return [Path(p) for p in paths]


def load(source, format: str | None = None):
    """Read a Mesh back from a .json or .svg file, from its bytes, or from a file object.

    Bytes and streams are recognised by their content (JSON starts with ``{``, SVG with ``<``) unless
    `format` says which."""
    if isinstance(source, (bytes, bytearray, memoryview)) or _is_stream(source):
        data = bytes(source) if not _is_stream(source) else source.read()
        data = data.encode() if isinstance(data, str) else bytes(data)
        ext = format_of("-", format) if format else (".json" if data.lstrip()[:1] == b"{" else ".svg")
        if ext == ".json":
            return _json.loads(data)
        if ext == ".svg":
            return _svg.load(data)
        raise InputError("cannot read a mesh from PNG data: use the .json or .svg output")
    p = Path(source)
    if not p.exists():
        raise InputError(f"mesh file {str(p)!r} does not exist")
    module = FORMATS.get(p.suffix.lower())
    if module is None or not hasattr(module, "load"):
        raise InputError(f"cannot read a mesh from {str(p)!r}: use a .json or .svg file")
    return module.load(p)
