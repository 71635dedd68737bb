"""Fabrication: turn any valid mesh into files a maker uses directly, at a physical size (ALPS, Sec. 5).

One module per kind, registered by name in `KINDS` (`lowpoly.fabricate.registry`): ``mosaic`` (stained glass, marquetry, laser-cut pieces),
``stencil``, ``patchwork``, ``embroidery`` and ``crochet``. Each module has a pure ``plan(mesh, width_mm, …)``
(geometry and counts, for tests and Python users) and a ``write(plan, folder)`` that writes the files.
`fabricate` checks the input, runs a kind into a temporary folder and moves it into place only when every
file is written, so a failure never leaves partial output.

Examples
--------
>>> import lowpoly, tempfile, os
>>> from lowpoly.fabricate import fabricate
>>> mesh = lowpoly.stylize("example:astronaut", method="delaunay", faces=64, palette="slowly", size=64)
>>> out = os.path.join(tempfile.mkdtemp(), "mosaic")
>>> report = fabricate(mesh, "mosaic", width_mm=200, out_dir=out)
>>> report["kind"], "mosaic-cut.svg" in os.listdir(out)
('mosaic', True)
"""

from __future__ import annotations

import json
import math
import numbers
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from ..errors import InputError
from . import crochet, embroidery, mosaic, patchwork, stencil  # noqa: F401  (each registers its kind)
from .registry import KINDS, Kind, get_kind, register


def check_width(width_mm) -> float:
    """The physical width as a positive finite float, or InputError."""
    if (
        isinstance(width_mm, bool)
        or not isinstance(width_mm, numbers.Real)
        or not math.isfinite(width_mm)
        or width_mm <= 0
    ):
        raise InputError(
            f"the width must be a positive number of millimetres (e.g. `width_mm` 300), got {width_mm!r}"
        )
    if width_mm < 1:
        raise InputError(f"a width of {width_mm:g} mm is too small to make anything; give at least 1 mm")
    if width_mm > 100_000:
        raise InputError(f"a width of {width_mm:g} mm is over 100 m; give the width in millimetres")
    return float(width_mm)


def check_mesh(mesh) -> None:
    from ..mesh import Mesh

    if not isinstance(mesh, Mesh):
        raise InputError(f"fabrication needs a lowpoly Mesh, got {type(mesh).__name__}")
    problems = mesh.problems()
    if problems:
        raise InputError("the mesh is not valid, so it cannot be fabricated: " + "; ".join(problems))


def check_out_dir(out_dir) -> Path:
    p = Path(out_dir)
    if p.exists() and not p.is_dir():
        raise InputError(f"output {str(p)!r} is a file; give a folder name for the fabrication files")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"cannot write {str(p)!r}: folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise InputError(f"cannot write {str(p)!r}: permission denied")
    return p


def check_options(kind: Kind, options: dict) -> dict:
    known = {o.dest: o for o in kind.options}
    unknown = set(options) - set(known)
    if unknown:
        raise InputError(f"fabrication kind {kind.name!r} has no option(s) {', '.join(sorted(unknown))}")
    return {k: v for k, v in options.items() if v is not None}


def fabricate(mesh, kind: str, width_mm: float, out_dir=None, image=None, **options) -> dict[str, Any]:
    """Write the fabrication files of `kind` for `mesh` scaled to `width_mm`; return the report.

    Parameters
    ----------
    mesh : Mesh
        Any valid mesh (from any method, or `lowpoly.load` of a .json or triangle .svg).
    kind : str
        One of `KINDS`: mosaic, stencil, patchwork, embroidery, crochet.
    width_mm : float
        Physical width of the design; the height follows the mesh's aspect ratio.
    out_dir : path, optional
        Folder to write (created; existing files of the same name are replaced). None: plan only, no files.
    image : path or array, optional
        The source image, for kinds that compare against it (crochet's pixel-grid tapestry plan).
    **options
        Kind-specific options (see `KINDS[kind].options` or ``lowpoly fabricate --help``).

    Returns
    -------
    dict
        The report (also written as ``report.json``): sizes, counts, measured figures, file names.
    """
    k = get_kind(kind)
    width_mm = check_width(width_mm)
    check_mesh(mesh)
    options = check_options(k, options)
    if out_dir is None:
        with tempfile.TemporaryDirectory() as tmp:
            report = k.run(mesh, width_mm, Path(tmp), image=image, **options)
        return {"kind": kind, **report, "files": []}
    out = check_out_dir(out_dir)
    parent = out.parent if str(out.parent) else Path(".")
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".part", dir=parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it private; the result is an ordinary folder
    try:
        report = k.run(mesh, width_mm, tmp, image=image, **options)
        report = {"kind": kind, **report}
        report["files"] = sorted(str(p.relative_to(tmp)) for p in tmp.rglob("*") if p.is_file()) + [
            "report.json"
        ]
        (tmp / "report.json").write_text(json.dumps(report, indent=1))
        if not out.exists():
            os.replace(tmp, out)
        else:  # an existing folder: move the finished files in (replacing same names)
            for p in sorted(tmp.rglob("*")):
                dest = out / p.relative_to(tmp)
                if p.is_dir():
                    dest.mkdir(exist_ok=True)
                else:
                    os.replace(p, dest)
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return report


__all__ = ["KINDS", "Kind", "fabricate", "get_kind", "register"]
