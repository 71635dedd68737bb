"""The jobs of a batch: the images found (files, folders, globs), the cartesian product of the swept
parameters, and each job's output names.

A job is one image with one set of `stylize` parameters. Its key is its output path under OUT_DIR without
the extension: ``<relative path>/<stem>`` followed by the value of every swept parameter (one given more than
one value): palette, faces and method bare, in that order, then ``<flag>-<value>`` for the others.

Examples
--------
>>> sweeps = {"palette": ["borkfest", "slowly"], "faces": [64, 128]}
>>> plan = make_jobs(["example:astronaut"], sweeps, export={"formats": ["svg", "png"]})
>>> [j.key for j in plan]
['astronaut_borkfest_64', 'astronaut_borkfest_128', 'astronaut_slowly_64', 'astronaut_slowly_128']
>>> plan[0].params["method"], plan[0].outputs()
('alps', ['astronaut_borkfest_64.svg', 'astronaut_borkfest_64.png'])
>>> split_palettes("borkfest,#202215,#ca5a2e,slowly")
['borkfest', '#202215,#ca5a2e', 'slowly']
"""

from __future__ import annotations

import glob
import hashlib
import itertools
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..options import DEFAULT_FACES, DEFAULT_SIZE, STYLIZE_PARAMETERS
from ..plan import DETAIL

# what a folder is searched for; a file named directly or matched by a glob is taken whatever its name
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".tif", ".tiff", ".webp", ".bmp", ".gif")
FORMATS = ("svg", "png", "json")
CORE = STYLIZE_PARAMETERS  # the stylize parameters every job has
DEFAULTS = {
    "method": "alps",
    "faces": None,
    "palette": None,
    "colors": None,
    "stat": None,
    "seed": 0,
    "size": DEFAULT_SIZE,
    "palette_match": True,
    "detail": DETAIL,
    "subject": None,
}
_NAMED_BARE = ("palette", "faces", "method")
_UNSAFE = re.compile(r"[^A-Za-z0-9.+-]+")


@dataclass(frozen=True)
class Source:
    """One input image: `path` as read (a file or ``example:NAME``), `rel` its output path without suffix."""

    path: str
    rel: str

    def stat(self) -> list[int] | None:
        """[size, mtime_ns] of the file (None for ``example:``): a changed input is not resumed."""
        if self.path.startswith("example:"):
            return None
        try:
            st = os.stat(self.path)
        except OSError:
            return None
        return [st.st_size, st.st_mtime_ns]


@dataclass(frozen=True)
class Job:
    key: str  # output path under OUT_DIR without extension, posix
    source: Source
    params: dict[str, Any]  # stylize keyword arguments, method options included (JSON values only)
    export: dict[str, Any] = field(
        default_factory=dict
    )  # seams, png_width, svg_width_mm, fabricate, width_mm
    palette: Any = None  # a resolved Palette for palette files, so workers need not see the file

    def outputs(self) -> list[str]:
        """The files every run of this job writes (fabrication files come on top)."""
        return [f"{self.key}.{ext}" for ext in self.export.get("formats", ())]


def split_palettes(text: str) -> list[str]:
    """A --palette sweep: comma-separated specs, where a run of hex colors is one palette."""
    from ..color.palette import is_hex

    out: list[str] = []
    hexes: list[str] = []
    for item in (t.strip() for t in text.split(",")):
        if is_hex(item):
            hexes.append(item)
            continue
        if hexes:
            out.append(",".join(hexes))
            hexes = []
        if item:
            out.append(item)
    if hexes:
        out.append(",".join(hexes))
    return out


# -- inputs ------------------------------------------------------------------------------------------------
def find_inputs(inputs, out_dir=None) -> list[Source]:
    """Every image named by `inputs` (files, folders searched recursively, glob patterns, ``example:NAME``),
    in a stable order, each once; `out_dir` is never searched. InputError when one names nothing."""
    out_dir = Path(out_dir).resolve() if out_dir is not None else None
    found: dict[str, Source] = {}
    for spec in [inputs] if isinstance(inputs, (str, os.PathLike)) else list(inputs):
        spec = str(spec)
        for src in _expand(spec, out_dir):
            found.setdefault(src.path if src.path.startswith("example:") else os.path.realpath(src.path), src)
    if not found:
        raise InputError("no input images given: name image files, folders or glob patterns")
    return list(found.values())


def _expand(spec: str, out_dir: Path | None) -> list[Source]:
    if spec.startswith("example:"):
        return [Source(spec, spec[len("example:") :])]
    p = Path(spec)
    if p.is_file():
        return [Source(spec, p.stem)]
    if p.is_dir():
        files = [
            f
            for f in sorted(p.rglob("*"))
            if f.is_file()
            and f.suffix.lower() in IMAGE_SUFFIXES
            and not any(part.startswith(".") for part in f.relative_to(p).parts)
            and not _inside(f, out_dir)
        ]
        if not files:
            raise InputError(f"folder {spec!r} has no images ({', '.join(IMAGE_SUFFIXES)})")
        return [Source(str(f), f.relative_to(p).with_suffix("").as_posix()) for f in files]
    if glob.has_magic(spec):
        base = _glob_base(spec)
        files = [Path(f) for f in sorted(glob.glob(spec, recursive=True)) if Path(f).is_file()]
        files = [f for f in files if not _inside(f, out_dir)]
        if not files:
            raise InputError(f"pattern {spec!r} matches no files")
        return [Source(str(f), f.relative_to(base).with_suffix("").as_posix()) for f in files]
    raise InputError(f"input {spec!r} does not exist (give image files, folders or glob patterns)")


def _glob_base(pattern: str) -> Path:
    """The folder above the first part of `pattern` with a wildcard: output paths are relative to it."""
    parts = Path(pattern).parts
    fixed = list(itertools.takewhile(lambda s: not glob.has_magic(s), parts))
    return Path(*fixed) if fixed else Path(".")


def _inside(path: Path, folder: Path | None) -> bool:
    return folder is not None and (folder == path.resolve() or folder in path.resolve().parents)


# -- the product -------------------------------------------------------------------------------------------
def make_jobs(inputs, sweeps: dict[str, list] | None = None, export: dict | None = None, out_dir=None):
    """The jobs of a batch: every input × every combination of `sweeps` ({parameter: [values]}; the
    stylize parameters of `CORE` and method option dests; missing ones take `DEFAULTS`).

    Method options apply to the swept methods that have them; one that no swept method has, or two jobs
    writing the same file, is an InputError before any work."""
    from ..methods import METHODS, get_method

    sweeps = {k: list(dict.fromkeys(_as_list(v))) for k, v in (sweeps or {}).items()}  # each value once
    for k, v in DEFAULTS.items():
        sweeps.setdefault(k, [v])
    for k, vals in sweeps.items():
        if not vals:
            raise InputError(f"`{k}` has no values; give at least one")
    methods = [get_method(m) for m in sweeps["method"]]
    for dest in [k for k in sweeps if k not in CORE]:
        if not any(dest in {o.dest for o in m.options} for m in methods):
            owners = [m.name for m in METHODS.values() if dest in {o.dest for o in m.options}]
            raise InputError(
                f"`{dest}` is an option of `method` {' or '.join(owners) or '(none)'}, "
                f"not of {', '.join(sweeps['method'])}"
            )
    resolved = {spec: _check_palette(spec) for spec in sweeps["palette"]}
    swept = [k for k in (*_NAMED_BARE, *CORE, *sweeps) if len(sweeps.get(k, ())) > 1]
    swept = list(dict.fromkeys(swept))
    names = list(sweeps)
    jobs: list[Job] = []
    for src in find_inputs(inputs, out_dir):
        for combo in itertools.product(*(sweeps[n] for n in names)):
            values = dict(zip(names, combo, strict=True))
            jobs.append(_job(src, values, swept, export or {}, resolved))
    return _unique(jobs)


def _job(src: Source, values: dict, swept: list[str], export: dict, resolved: dict) -> Job:
    from ..methods import get_method

    method = get_method(values["method"])
    mine = {o.dest for o in method.options}
    options = {k: v for k, v in values.items() if k not in CORE and k in mine and v is not None}
    params = {k: values[k] for k in CORE} | options
    if params["faces"] is None and not (method.faces_optional and options):
        params["faces"] = DEFAULT_FACES
    suffix = [_slug(k, values[k]) for k in swept if k in CORE or k in mine]
    key = "_".join([src.rel, *suffix])
    return Job(key, src, params, dict(export), resolved[values["palette"]])


def _slug(name: str, value) -> str:
    if name == "palette":
        text = "none" if value is None else _palette_slug(str(value))
    elif name in _NAMED_BARE:
        text = str(value)
    else:
        text = f"{_flag(name).lstrip('-')}-{value}"
    return _UNSAFE.sub("-", text).strip("-") or "x"


def _palette_slug(spec: str) -> str:
    if spec.lower().startswith("auto:"):
        return "auto" + spec[5:]
    from ..color.palette import is_hex

    if "," in spec or is_hex(spec):
        digits = [h.strip().lstrip("#").lower() for h in spec.split(",") if h.strip()]
        joined = "-".join(digits)
        return "hex-" + (joined if len(digits) <= 3 else hashlib.sha1(joined.encode()).hexdigest()[:8])
    return Path(spec).stem if Path(spec).suffix else spec


def _check_palette(spec):
    """Refuse a bad palette before any work; return the Palette of a palette file (workers need not see
    it), else None (built-in names and hex lists are parsed where they are used; auto:K needs the image)."""
    import numpy as np

    from ..color.palette import parse_palette

    if spec is None:
        return None
    if str(spec).lower().startswith("auto:"):
        parse_palette(spec, np.full((2, 2, 3), 0.5, np.float32))  # checks K without clustering anything
        return None
    pal = parse_palette(spec)
    return pal if Path(str(spec)).suffix.lower() in (".hex", ".gpl", ".json", ".txt") else None


def _unique(jobs: list[Job]) -> list[Job]:
    """Each job once (an option swept for one method leaves the other methods' jobs repeated); two
    different jobs writing the same file are an InputError."""
    seen: dict[str, Job] = {}
    for j in jobs:
        other = seen.setdefault(j.key, j)
        if other is not j and (other.source != j.source or other.params != j.params):
            raise InputError(
                f"{other.source.path!r} and {j.source.path!r} would both write {j.key}.*: rename one, "
                "or run them into separate output folders"
            )
    return list(seen.values())


def _as_list(v) -> list:
    return list(v) if isinstance(v, (list, tuple)) else [v]


def _flag(dest: str) -> str:
    from ..methods import METHODS

    for m in METHODS.values():
        for o in m.options:
            if o.dest == dest:
                return o.flag
    return "--" + dest.replace("_", "-")
