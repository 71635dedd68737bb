"""What the web app computes, through the same functions as the CLI: `lowpoly.thinning.rank` and
`Ranking.mesh` (the `thinning` method's two halves), `lowpoly.stylize` (every method, alps with live
progress), `parse_palette`, `lowpoly.export` and `lowpoly.fabricate`.

Photos are kept in memory at working size (`Photos`), with expiry; a ranking or a finished mesh is a job's
result (`lowpoly.serve.jobs`).
"""

from __future__ import annotations

import gc
import io
import tempfile
import threading
import time
import uuid
import zipfile
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._check import check_faces
from ..color.faces import MODES
from ..color.palette import parse_palette
from ..errors import InputError
from ..mesh import Mesh

# the brush's weight map: unpainted = NEUTRAL, "more detail" = 1, "less detail" = 0; at rank time a
# candidate's removal cost is multiplied by 1 + GAIN·w, so painted areas keep GAIN·(1 − NEUTRAL) + 1 over
# 1 + GAIN·NEUTRAL times the cost (3×) and "less" areas a third
NEUTRAL = 0.25
GAIN = 8.0
PROGRESS_EVERY = 5  # alps: send the current mesh every this many steps


@dataclass
class Photo:
    id: str
    name: str
    image: np.ndarray  # float32 sRGB at working size
    touched: float = field(default_factory=time.monotonic)
    palettes: dict = field(default_factory=dict)  # spec -> matched Palette (auto:K costs a k-means)
    subject: np.ndarray | None = None  # the subject brush's map (1 subject, 0 background, 0.5 decide)

    def palette(self, spec: str | None, seed: int = 0):
        """`parse_palette` + `Palette.matched` exactly as `lowpoly.stylize` does, cached per spec."""
        if spec in (None, "", "none"):
            return None
        key = (spec, seed)
        if key not in self.palettes:
            pal = parse_palette(spec, self.image, seed)
            self.palettes[key] = pal.matched(self.image)
        return self.palettes[key]


class Photos:
    """Uploaded photos by id, at most `limit`, each dropped `keep_seconds` after its last use."""

    def __init__(self, limit: int, keep_seconds: float):
        self.limit, self.keep_seconds = limit, keep_seconds
        self._items: OrderedDict[str, Photo] = OrderedDict()
        self._lock = threading.Lock()

    def add(self, name: str, image: np.ndarray) -> Photo:
        photo = Photo(uuid.uuid4().hex, name, image)
        with self._lock:
            self._expire()
            self._items[photo.id] = photo
            while len(self._items) > self.limit:
                self._items.popitem(last=False)
        return photo

    def get(self, photo_id: str) -> Photo | None:
        with self._lock:
            self._expire()
            photo = self._items.get(photo_id)
            if photo is not None:
                photo.touched = time.monotonic()
                self._items.move_to_end(photo_id)
            return photo

    def __len__(self) -> int:
        return len(self._items)

    def _expire(self) -> None:
        now = time.monotonic()
        for pid in [p.id for p in self._items.values() if now - p.touched > self.keep_seconds]:
            del self._items[pid]


def warm_up() -> None:
    """Import and compile what the first jobs need (torch, the numba kernels) on a tiny image, so the first
    alps job of a fresh server takes seconds, not half a minute."""
    from ..pipeline import stylize
    from ..thinning import rank

    img = np.random.default_rng(0).random((32, 32, 3)).astype(np.float32)
    rank(img, n_superpixels=30)
    stylize(img, method="alps", faces=20, palette="borkfest", steps=2, refine_steps=1, size=None)
    # torch and numba leave ~600 000 long-lived objects; a full collection walking them all paused a slider
    # redraw for ~0.5 s now and then. Frozen, they are never scanned again (only new objects are).
    gc.collect()
    gc.freeze()


# -- thinning: rank once, then any face count --------------------------------------------------------------
def rank_photo(photo: Photo, n_superpixels: int = 3000, criterion: str = "increment", weights=None):
    """The thinning ranking of a photo (the `thinning` method's first half), with the brush's weight map
    applied at rank time."""
    from ..thinning import rank

    return rank(photo.image, n_superpixels=n_superpixels, criterion=criterion, weights=weights, gain=GAIN)


def thinning_mesh(ranking, photo: Photo, faces: int, contrast: float, palette: str | None, colors: str):
    """The mesh of exactly `faces` faces from a ranking (the `thinning` method's second half)."""
    pal = photo.palette(palette)
    colors = colors or ("argmax" if pal is not None else "mean")
    check_colors(colors, pal)
    faces = check_faces(faces, photo.image.shape[1], photo.image.shape[0])
    top = ranking.max_faces()
    if faces > top:
        raise InputError(f"this ranking reaches at most {top} faces; raise the superpixels for more")
    return ranking.mesh(faces=faces, contrast=contrast, palette=pal, colors=colors)


def check_colors(colors: str, pal) -> None:
    if colors not in MODES:
        raise InputError(f"unknown color mode {colors!r}: use one of {', '.join(MODES)}")
    if colors != "mean" and pal is None:
        raise InputError(f"colors {colors} need a palette: pick one, or choose mean colors")


# -- the color plan and the subject brush ------------------------------------------------------------------
def plan_photo(photo: Photo, palette: str | None, subject, detail: float, faces: int, seed: int = 0):
    """The color plan `lowpoly.stylize` makes for this photo (`lowpoly.plan.color_plan` over the palette
    matched as stylize matches it), with the subject brush's map as the user's subject."""
    from ..plan import color_plan

    pal = photo.palette(palette, seed)
    if pal is None:
        raise InputError("the color plan maps the photo onto a palette: pick one first")
    return color_plan(photo.image, pal, subject=subject, detail=detail, seed=seed, faces=faces)


def plan_overlay(plan) -> np.ndarray:
    """The plan as the page overlays it on the photo: its colors, the background washed towards white so
    the subject stands out, and the subject's outline in black and white."""
    import cv2

    rgb = plan.rgb.copy()
    bg = ~plan.subject
    rgb[bg] = 0.45 * rgb[bg] + 0.55
    mask = plan.subject.astype(np.uint8)
    kernel = np.ones((3, 3), np.uint8)
    outer = cv2.dilate(mask, kernel, iterations=2).astype(bool) & ~plan.subject
    inner = plan.subject & ~cv2.erode(mask, kernel, iterations=1).astype(bool)
    rgb[outer] = 1.0
    rgb[inner] = 0.0
    return rgb


# -- any method through lowpoly.stylize, alps with live progress -------------------------------------------
def stylize_job(
    job,
    photo: Photo,
    method: str,
    faces: int,
    palette,
    colors,
    seed: int,
    options: dict,
    detail: float | None = None,
    subject=None,
):
    """Run `lowpoly.stylize` on the photo, reporting every step (alps) and honouring cancel and the time
    limit through its callback. Where stylize makes a color plan (alps, colors=plan), the plan takes
    `detail` and the subject brush's `subject` map, and the plan made is kept as ``job.meta["plan_png"]``."""
    from ..color.faces import face_colors
    from ..methods import get_method
    from ..pipeline import makes_plan, stylize

    pal = photo.palette(palette, seed)
    hard = (colors or ("argmax" if pal is not None else "mean")) == "argmax"  # alps refines argmax only
    given = {o.dest: o.default for o in get_method(method).options} | options
    total = int(given.get("steps") or 0) + (int(given.get("refine_steps") or 0) if hard else 0)

    def on_step(step, mesh):
        job.check()
        if step % PROGRESS_EVERY == 0 or step == total - 1:
            shown = _full(mesh, photo.image.shape[1])
            cols = face_colors(shown, photo.image, "mean")
            if pal is not None:
                cols = pal.colors[pal.nearest(cols)]
            job.report(
                step=step + 1,
                steps=total,
                loss=mesh.meta.get("loss"),
                faces=shown.n_faces,
                mesh=mesh_json(shown.replace(colors=cols)),
            )

    callback = on_step if method == "alps" else None
    job.check()
    planned = pal is not None and makes_plan(method, colors, options)
    with tempfile.TemporaryDirectory(prefix="lowpoly-plan-") as tmp:
        plan_out = Path(tmp) / "plan.png" if planned else None
        mesh = stylize(
            photo.image,
            method=method,
            faces=faces,
            palette=palette,
            colors=colors,
            seed=seed,
            size=None,
            callback=callback,
            subject=subject if planned else None,
            plan_out=plan_out,
            **({} if detail is None else {"detail": detail}),
            **options,
        )
        if planned:
            job.meta["plan_png"] = plan_out.read_bytes()
    return mesh


def _full(mesh: Mesh, width: int) -> Mesh:
    """alps with --symmetry optimizes the left half: show it mirrored."""
    if mesh.width < width - 1e-9:
        from ..optimize.modes import mirror

        return mirror(mesh)
    return mesh


# -- outputs -------------------------------------------------------------------------------------------------
def mesh_json(mesh: Mesh) -> dict:
    """The compact form the page draws: flat vertex and face lists, one hex color per face."""
    cols = mesh.colors if mesh.colors is not None else np.full((mesh.n_faces, 3), 0.5)
    return {
        "width": float(mesh.width),
        "height": float(mesh.height),
        "faces": int(mesh.n_faces),
        "vertices": int(mesh.n_vertices),
        "points": np.round(mesh.vertices, 2).ravel().tolist(),
        "triangles": mesh.faces.ravel().tolist(),
        "colors": hex_colors(cols),
        "palette": None if mesh.palette is None else mesh.palette.hex,
    }


def hex_colors(colors: np.ndarray) -> list[str]:
    """`to_hex` for many colors at once (the same rounding; 1000 faces in well under a millisecond)."""
    q = np.rint(np.clip(np.asarray(colors, np.float64), 0, 1) * 255).astype(int)
    return [f"#{r:02x}{g:02x}{b:02x}" for r, g, b in q.tolist()]


MEDIA = {"svg": "image/svg+xml", "png": "image/png", "json": "application/json", "zip": "application/zip"}


def export_bytes(mesh: Mesh, fmt: str) -> bytes:
    """The SVG, PNG or JSON file `lowpoly.save` writes, as bytes."""
    from .. import export

    with tempfile.TemporaryDirectory(prefix="lowpoly-out-") as tmp:
        path = Path(tmp) / f"lowpoly.{fmt}"
        export.save(mesh, path)
        return path.read_bytes()


def fabrication_zip(mesh: Mesh, kind: str, width_mm: float, image: np.ndarray) -> bytes:
    """The files `lowpoly fabricate --as KIND` writes, zipped."""
    from ..fabricate import fabricate, get_kind

    get_kind(kind)
    with tempfile.TemporaryDirectory(prefix="lowpoly-fab-") as tmp:
        out = Path(tmp) / kind
        fabricate(mesh, kind, width_mm, out, image=image if kind == "crochet" else None)
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            for p in sorted(out.rglob("*")):
                if p.is_file():
                    z.write(p, f"{kind}/{p.relative_to(out)}")
        return buf.getvalue()
