"""Exports and loaders, chosen by file extension; one module per format.

Adding a format touches one file: write ``save(mesh, path, **options)`` (and optionally ``load(path)``) in a
module and register it in `FORMATS`.

Examples
--------
>>> sorted(FORMATS)
['.json', '.png', '.svg']
"""

from __future__ import annotations

import os
import tempfile
from contextlib import ExitStack, contextmanager
from pathlib import Path

from ..errors import InputError
from . import json as _json
from . import png as _png
from . import svg as _svg

FORMATS = {".svg": _svg, ".png": _png, ".json": _json}


def format_of(path) -> str:
    ext = Path(path).suffix.lower()
    if ext not in FORMATS:
        raise InputError(
            f"unknown output format {ext or '(none)'!r} for {str(path)!r}: use one of {', '.join(sorted(FORMATS))}"
        )
    return ext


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


def save(mesh, path, **options) -> Path:
    """Write `mesh` to `path` in the format its extension names (atomically)."""
    module = FORMATS[format_of(path)]
    check_writable(path)
    with atomic_path(path) as tmp:
        module.save(mesh, tmp, **options)
    return Path(path)


def save_all(mesh, paths, **options) -> list[Path]:
    """Write `mesh` to every path in `paths` (formats by extension), all or nothing: each is written to a
    temporary file beside it, and they are renamed into place only once every one of them is written, so a
    failure in any leaves none of the set behind."""
    for p in paths:
        format_of(p)
        check_writable(p)
    with ExitStack() as stack:
        temps = [(FORMATS[format_of(p)], stack.enter_context(atomic_path(p))) for p in paths]
        for module, tmp in temps:
            module.save(mesh, tmp, **options)
    return [Path(p) for p in paths]


def load(path):
    """Read a Mesh back from a .json or .svg file."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"mesh file {str(p)!r} does not exist")
    module = FORMATS.get(p.suffix.lower())
    if module is None or not hasattr(module, "load"):
        raise InputError(f"cannot read a mesh from {str(p)!r}: use a .json or .svg file")
    return module.load(p)
