"""The FastAPI app: one page (static, shipped in the package) and a small JSON API.

Every refusal is a 4xx with ``{"error": "..."}`` in plain words; a full queue is 503 with Retry-After.

==========================================  ==================================================================
``GET  /``                                  the page
``GET  /api/info``                          methods and their options, palettes, examples, kinds, limits
``POST /api/photos``                        multipart ``file`` (an image) or ``example`` (a bundled photo)
``GET  /api/photos/{id}/image.png``         the photo at working size
``POST /api/photos/{id}/rank``              thinning ranking job; multipart ``superpixels``, ``criterion``,
                                            optional ``weights`` (the brush's gray map as PNG)
``POST /api/photos/{id}/stylize``           any method as a job; JSON ``method, faces, palette, colors, seed,
                                            detail, options``; a color plan it makes takes the photo's
                                            painted subject
``POST /api/photos/{id}/plan``              color plan job; multipart ``palette``, ``detail``, ``faces``,
                                            ``seed``, optional ``subject`` (the subject brush's gray map as
                                            PNG, kept for the photo's later jobs) or ``clear=1``
``GET  /api/jobs/{id}/plan.png``            the color plan a plan job made, or the one an alps / colors=plan
                                            job followed
``GET  /api/jobs/{id}/overlay.png``         a plan job's plan as the page overlays it (subject outlined)
``GET  /api/jobs/{id}/subject.png``         a plan job's subject mask (white = subject)
``GET  /api/jobs/{id}``                     state, queue position, the latest progress
``GET  /api/jobs/{id}/events``              the same as server-sent events, until the job ends
``POST /api/jobs/{id}/cancel``              stop it (queued or running)
``GET  /api/jobs/{id}/mesh``                the mesh as JSON; for a ranking: ``faces, contrast, palette,
                                            colors`` pick it
``GET  /api/jobs/{id}/download/{what}``     ``svg``, ``png``, ``json`` or a fabrication kind (a zip;
                                            ``width_mm``)
``POST /api/palette``                       multipart ``file``: a .hex, .gpl or .json palette → its colors
==========================================  ==================================================================
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import re
import tempfile
import threading
import time
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, JSONResponse, Response, StreamingResponse
from fastapi.staticfiles import StaticFiles
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException
from starlette.formparsers import MultiPartException
from starlette.requests import ClientDisconnect

from ..errors import InputError
from ..options import DEFAULT_FACES
from ..thinning.ranking import CRITERIA
from . import work
from .jobs import FINISHED, Busy, JobQueue
from .limits import Limits
from .uploads import UploadError, decode, display_name

STATIC = Path(__file__).parent / "static"
_ID = re.compile(r"^[0-9a-f]{32}$")


class _BodyLimit:
    """Refuse a request body over `max_bytes`: at once from its Content-Length, or as it streams in."""

    def __init__(self, app, max_bytes: int):
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        too_big = f"the upload is larger than the limit of {self.max_bytes // (1024 * 1024)} MB"
        length = dict(scope["headers"]).get(b"content-length")
        if length is not None:
            try:
                n = int(length)
            except ValueError:
                return await JSONResponse({"error": "malformed Content-Length header"}, 400)(
                    scope, receive, send
                )
            if n > self.max_bytes:
                return await JSONResponse({"error": too_big}, 413)(scope, receive, send)
        seen = 0

        async def limited():
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    raise HTTPException(413, too_big)
            return message

        await self.app(scope, limited, send)


def _error(status: int, message: str, **headers) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status, headers=headers or None)


def create_app(limits: Limits | None = None, hosts: list[str] | None = None) -> FastAPI:
    """The web app with its own photo store and job queue (`limits` bounds them all). `hosts`: the Host
    header values accepted (`lowpoly serve` on a loopback address accepts only loopback names, so a web
    page elsewhere cannot reach it through DNS rebinding); None accepts any."""
    s = _Server(limits or Limits())

    @contextlib.asynccontextmanager
    async def lifespan(app):
        warmer = threading.Thread(target=s.warm_up, daemon=True, name="lowpoly-warm-up")
        if s.limits.warm_up:
            warmer.start()
        else:
            s.warm.set()
        yield
        await run_in_threadpool(s.jobs.close)
        if warmer.is_alive():
            await run_in_threadpool(warmer.join, 60)

    app = FastAPI(title="lowpoly", docs_url=None, redoc_url=None, openapi_url=None, lifespan=lifespan)
    app.add_middleware(_BodyLimit, max_bytes=s.limits.max_upload_bytes)
    if hosts is not None:
        from starlette.middleware.trustedhost import TrustedHostMiddleware

        app.add_middleware(TrustedHostMiddleware, allowed_hosts=hosts)
    app.state.limits, app.state.jobs, app.state.photos = s.limits, s.jobs, s.photos
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    for add in (_error_routes, _page_routes, _photo_routes, _plan_routes, _job_routes, _palette_routes):
        add(app, s)
    return app


class _Server:
    """What the routes share: the limits, the job queue, the photo store, the semaphore of the heavy work
    (decoding uploads, building zips) and whether the warm-up has finished; with the lookups that turn a
    bad id into a 404."""

    def __init__(self, limits: Limits):
        self.limits = limits
        self.jobs = JobQueue(
            limits.workers, limits.queue, limits.job_seconds, limits.keep_seconds, limits.max_results
        )
        self.warm = threading.Event()
        self.photos = work.Photos(limits.max_photos, limits.keep_seconds)
        self.heavy = threading.BoundedSemaphore(limits.decoders)

    def warm_up(self):
        try:
            work.warm_up()
        finally:
            self.warm.set()

    def photo_of(self, photo_id: str) -> work.Photo:
        photo = self.photos.get(photo_id) if _ID.match(photo_id) else None
        if photo is None:
            raise HTTPException(404, "no such photo (photos are dropped after a while): upload it again")
        return photo

    def job_of(self, job_id: str):
        job = self.jobs.get(job_id) if _ID.match(job_id) else None
        if job is None:
            raise HTTPException(404, "no such job (results are dropped after a while): run it again")
        return job

    def with_heavy(self, fn, *args):
        if not self.heavy.acquire(timeout=20):
            raise Busy("the server is busy decoding other uploads; try again in a minute")
        try:
            return fn(*args)
        finally:
            self.heavy.release()

    async def decoded(self, data: bytes):
        """An uploaded image, decoded off the event loop within the limits."""
        return await run_in_threadpool(
            self.with_heavy, decode, data, self.limits.max_pixels, self.limits.work_size
        )

    def plan_job(self, job_id: str):
        job = self.job_of(job_id)
        if job.kind != "plan":
            raise HTTPException(404, "this job is not a color plan: ask /api/photos/{id}/plan for one")
        return _finished(job)

    def mesh_for(self, job, params) -> object:
        result = _finished(job)
        if job.kind != "rank":
            return result
        photo = self.photo_of(job.meta["photo"])
        faces = _number(params.get("faces", str(DEFAULT_FACES)), "faces", int, 2, self.limits.max_faces)
        contrast = _number(params.get("contrast", "0"), "contrast", float, 0, 100)
        palette = _palette_spec(params.get("palette"))
        return work.thinning_mesh(result, photo, faces, contrast, palette, params.get("colors"))


def _finished(job):
    if job.state != "done":
        raise HTTPException(409, f"the job is {job.state}" + (f": {job.error}" if job.error else ""))
    return job.result


async def _form_of(request: Request):
    try:
        return await request.form(max_files=2, max_fields=16, max_part_size=64 * 1024)
    except ClientDisconnect:
        raise HTTPException(400, "the upload was cancelled before it arrived") from None
    except MultiPartException as e:
        raise HTTPException(400, f"malformed form upload: {e.message}") from None
    except (ValueError, KeyError, AssertionError):
        raise HTTPException(400, "malformed form upload: send multipart/form-data") from None


async def _file_bytes(form, key: str) -> tuple[bytes, str] | None:
    f = form.get(key)
    if f is None or isinstance(f, str):
        return None
    try:
        return await f.read(), display_name(f.filename)
    except ClientDisconnect:
        raise HTTPException(400, "the upload was cancelled before it arrived") from None


def _error_routes(app: FastAPI, s: _Server) -> None:
    @app.exception_handler(UploadError)
    async def _upload_error(request, e: UploadError):
        return _error(e.status, e.message)

    @app.exception_handler(InputError)
    async def _input_error(request, e: InputError):
        return _error(400, str(e))

    @app.exception_handler(Busy)
    async def _busy(request, e: Busy):
        return _error(503, str(e), **{"Retry-After": "30"})

    @app.exception_handler(HTTPException)
    async def _http_error(request, e: HTTPException):
        plain = {
            404: "no such address on this server",
            405: f"this address does not take {request.method} requests",
        }
        detail = str(e.detail)
        if detail in ("Not Found", "Method Not Allowed"):
            detail = plain[e.status_code]
        return _error(e.status_code, detail)


def _page_routes(app: FastAPI, s: _Server) -> None:
    @app.get("/", include_in_schema=False)
    def page():
        return FileResponse(STATIC / "index.html", media_type="text/html")

    @app.get("/api/info")
    def info():
        return {**_info(s.limits), "warm": s.warm.is_set()}


def _photo_routes(app: FastAPI, s: _Server) -> None:
    limits, jobs = s.limits, s.jobs

    @app.post("/api/photos")
    async def upload(request: Request):
        form = await _form_of(request)
        example = form.get("example")
        got = await _file_bytes(form, "file")
        if got is None and isinstance(example, str) and example:
            from ..image import EXAMPLES, load_image

            if example not in EXAMPLES:
                raise HTTPException(400, f"unknown example {example!r}: choose one of {', '.join(EXAMPLES)}")
            image = await run_in_threadpool(
                lambda: decode_example(load_image(f"example:{example}"), limits.work_size)
            )
            name = example
        elif got is not None:
            data, name = got
            image = await s.decoded(data)
        else:
            raise HTTPException(400, "send a photo as the form field 'file' (or pick an example)")
        photo = s.photos.add(name, image)
        h, w = image.shape[:2]
        return {"photo": photo.id, "name": photo.name, "width": w, "height": h}

    @app.get("/api/photos/{photo_id}/image.png")
    def photo_png(photo_id: str):
        return Response(_png(s.photo_of(photo_id).image), media_type="image/png")

    @app.post("/api/photos/{photo_id}/rank", status_code=202)
    async def rank(photo_id: str, request: Request):
        photo = s.photo_of(photo_id)
        form = await _form_of(request)
        n = _number(form.get("superpixels", "3000"), "superpixels", int, 4, 20000)
        criterion = str(form.get("criterion", "increment"))
        if criterion not in CRITERIA:
            raise HTTPException(
                400, f"unknown criterion {criterion[:40]!r}: use one of {', '.join(CRITERIA)}"
            )
        got = await _file_bytes(form, "weights")
        weights = None
        if got is not None:
            weights = (await s.decoded(got[0])).mean(axis=2)
        job = jobs.submit(
            "rank", lambda job: work.rank_photo(photo, n, criterion, weights), meta={"photo": photo.id}
        )
        return _job_json(job, jobs)

    @app.post("/api/photos/{photo_id}/stylize", status_code=202)
    async def stylize(photo_id: str, request: Request):
        photo = s.photo_of(photo_id)
        try:
            body = await request.json()
        except ClientDisconnect:
            raise HTTPException(400, "the request was cancelled before it arrived") from None
        except (ValueError, UnicodeDecodeError):
            raise HTTPException(400, "the request body is not valid JSON") from None
        spec = _stylize_spec(body, limits)
        from ..pipeline import makes_plan

        subject = photo.subject  # as painted now: a later stroke does not change this job
        planned = spec["palette"] is not None and makes_plan(spec["method"], spec["colors"], spec["options"])
        job = jobs.submit(
            spec["method"],
            lambda job: work.stylize_job(job, photo, subject=subject, **spec),
            meta={"photo": photo.id, "faces": spec["faces"], "subject": planned and subject is not None},
        )
        return _job_json(job, jobs)


def _plan_routes(app: FastAPI, s: _Server) -> None:
    @app.post("/api/photos/{photo_id}/plan", status_code=202)
    async def plan(photo_id: str, request: Request):
        photo = s.photo_of(photo_id)
        form = await _form_of(request)
        palette = _palette_spec(form.get("palette"))
        if palette is None:
            raise InputError("the color plan maps the photo onto a palette: pick one first")
        detail = _number(form.get("detail", "0.5"), "detail", float, 0, 1)
        faces = _number(form.get("faces", str(DEFAULT_FACES)), "faces", int, 2, s.limits.max_faces)
        seed = _number(form.get("seed", "0"), "seed", int, 0, 2**31 - 1)
        got = await _file_bytes(form, "subject")
        if got is not None:
            photo.subject = (await s.decoded(got[0])).mean(axis=2)
        elif form.get("clear") == "1":
            photo.subject = None
        subject = photo.subject
        job = s.jobs.submit(
            "plan",
            lambda job: work.plan_photo(photo, palette, subject, detail, faces, seed),
            meta={"photo": photo.id, "subject": subject is not None},
        )
        return _job_json(job, s.jobs)

    @app.get("/api/jobs/{job_id}/plan.png")
    def plan_png(job_id: str):
        job = s.job_of(job_id)
        if job.kind == "plan":
            return Response(_png(_finished(job).rgb), media_type="image/png")
        _finished(job)
        if "plan_png" not in job.meta:
            raise HTTPException(
                404, "this job made no color plan (it needs a palette, and alps or colors plan)"
            )
        return Response(job.meta["plan_png"], media_type="image/png")

    @app.get("/api/jobs/{job_id}/overlay.png")
    def overlay_png(job_id: str):
        return Response(_png(work.plan_overlay(s.plan_job(job_id))), media_type="image/png")

    @app.get("/api/jobs/{job_id}/subject.png")
    def subject_png(job_id: str):
        mask = s.plan_job(job_id).subject.astype("float32")
        return Response(_png(mask[:, :, None].repeat(3, axis=2)), media_type="image/png")


def _job_routes(app: FastAPI, s: _Server) -> None:
    jobs = s.jobs

    @app.get("/api/jobs/{job_id}")
    def job_status(job_id: str):
        return _job_json(s.job_of(job_id), jobs)

    @app.post("/api/jobs/{job_id}/cancel")
    def cancel(job_id: str):
        job = s.job_of(job_id)
        jobs.cancel(job)
        return _job_json(job, jobs)

    @app.get("/api/jobs/{job_id}/events")
    async def events(job_id: str, request: Request):
        job = s.job_of(job_id)

        async def stream():
            seq, last = -1, None
            while True:
                ended = job.state in FINISHED  # read first: every event of a finished job is in by then
                for e in job.events_after(seq):
                    seq = e["seq"]
                    yield f"event: progress\ndata: {json.dumps(e)}\n\n"
                status = _job_json(job, jobs)
                if status["state"] in FINISHED and not ended:
                    continue  # it finished meanwhile: send its last events before saying so
                key = (status["state"], status["position"])
                if key != last:
                    last = key
                    yield f"event: state\ndata: {json.dumps(status)}\n\n"
                if ended or await request.is_disconnected():
                    return
                await asyncio.sleep(0.1)

        return StreamingResponse(
            stream(), media_type="text/event-stream", headers={"Cache-Control": "no-cache"}
        )

    @app.get("/api/jobs/{job_id}/mesh")
    def mesh(job_id: str, request: Request):
        t = time.perf_counter()
        m = s.mesh_for(s.job_of(job_id), request.query_params)
        out = work.mesh_json(m)
        out["server_ms"] = round(1000 * (time.perf_counter() - t), 2)
        return Response(json.dumps(out, separators=(",", ":")), media_type="application/json")

    @app.get("/api/jobs/{job_id}/download/{what}")
    def download(job_id: str, what: str, request: Request):
        from ..fabricate import KINDS

        job = s.job_of(job_id)
        m = s.mesh_for(job, request.query_params)
        photo = s.photo_of(job.meta["photo"])
        stem = re.sub(r"[^A-Za-z0-9_-]+", "-", Path(photo.name).stem)[:40] or "lowpoly"
        if what in ("svg", "png", "json"):
            data, ext = s.with_heavy(work.export_bytes, m, what), what
        elif what in KINDS:
            width = _number(request.query_params.get("width_mm", "300"), "width_mm", float, 10, 10000)
            data, ext = s.with_heavy(work.fabrication_zip, m, what, width, photo.image), "zip"
            stem = f"{stem}-{what}"
        else:
            raise HTTPException(
                404, f"unknown download {what!r}: svg, png, json or one of {', '.join(KINDS)}"
            )
        name = f"{stem}-{m.n_faces}.{ext}"
        return Response(
            data,
            media_type=work.MEDIA[ext],
            headers={"Content-Disposition": f'attachment; filename="{name}"'},
        )


def _palette_routes(app: FastAPI, s: _Server) -> None:
    @app.post("/api/palette")
    async def palette_file(request: Request):
        from ..color.palette import read_palette_file

        form = await _form_of(request)
        got = await _file_bytes(form, "file")
        if got is None:
            raise HTTPException(400, "send the palette file as the form field 'file'")
        data, name = got
        suffix = Path(name).suffix.lower()
        if suffix not in (".hex", ".txt", ".gpl", ".json"):
            raise HTTPException(
                400, f"unknown palette file type {suffix or '(none)'!r}: use .hex, .gpl or .json"
            )
        if len(data) > s.limits.max_palette_bytes:
            raise HTTPException(413, "the palette file is too large for a palette")
        with tempfile.TemporaryDirectory(prefix="lowpoly-palette-") as tmp:
            path = Path(tmp) / f"palette{suffix}"  # our name; the user's only picks the reader
            path.write_bytes(data)
            try:
                pal = read_palette_file(path)
            except UnicodeDecodeError:
                raise HTTPException(400, "the palette file is not text") from None
        if len(pal) == 0:
            raise HTTPException(400, "the palette file holds no colors")
        return {"name": Path(name).stem, "hex": pal.hex}


def decode_example(image, work_size: int):
    from ..image import resize, working_size

    h, w = image.shape[:2]
    return resize(image, *working_size(w, h, work_size))


def _png(image) -> bytes:
    import io

    import numpy as np
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray((np.clip(image, 0, 1) * 255 + 0.5).astype("uint8")).save(buf, "PNG")
    return buf.getvalue()


def _number(text, name: str, kind, lo, hi):
    """A form or query value as int/float within [lo, hi]; InputError in plain words otherwise."""
    word = "a whole number" if kind is int else "a number"
    try:
        v = kind(text) if not isinstance(text, bool) else None
        if kind is int and isinstance(text, float) and not text.is_integer():
            v = None
    except (TypeError, ValueError, OverflowError):
        v = None
    if v is None or not (lo <= v <= hi) or v != v:
        raise InputError(f"{name} must be {word} from {lo} to {hi}, got {str(text)[:40]!r}")
    return v


def _job_json(job, jobs: JobQueue) -> dict:
    last = job.events[-1] if job.events else None
    out = {
        "job": job.id,
        "kind": job.kind,
        "state": job.state,
        "position": jobs.position(job),
        "error": job.error,
        "progress": None if last is None else {k: v for k, v in last.items() if k != "mesh"},
        "seconds": None
        if job.started is None
        else round((job.finished or time.monotonic()) - job.started, 2),
    }
    if "subject" in job.meta:
        out["subject"] = job.meta["subject"]  # whether the painted subject went into its plan
    if job.state == "done":
        if job.kind == "rank":
            out["max_faces"] = job.result.max_faces()
            out["candidates"] = job.result.n_candidates
        elif job.kind == "plan":
            out["subject_share"] = round(float(job.result.subject.mean()), 4)
            out["palette"] = job.result.palette.hex
        else:
            out["mesh"] = work.mesh_json(job.result)
            out["loss"] = (job.result.meta.get("alps") or {}).get("loss")
    return out


# options the page may set: the registry's, less file paths and the device
_HIDDEN = {"density", "weights", "device", "points"}


def _page_options(method) -> list[dict]:
    out = []
    for o in method.options:
        if o.action in ("store_true", "store_false"):
            kind = "bool"
        elif o.dest in _HIDDEN or o.type not in (int, float, str) or (o.type is str and not o.choices):
            continue  # file paths, the device, and values the page has no control for
        else:
            kind = "choice" if o.choices else o.type.__name__
        if o.dest in _HIDDEN:
            continue
        out.append(
            {
                "dest": o.dest,
                "flag": o.flag,
                "kind": kind,
                "default": o.default,
                "help": o.help,
                "choices": list(o.choices) if o.choices else None,
            }
        )
    return out


def _info(limits: Limits) -> dict:
    from ..color.palette import builtin_palettes
    from ..fabricate import KINDS
    from ..image import EXAMPLES
    from ..methods import METHODS

    return {
        "methods": [
            {"name": m.name, "summary": m.summary, "options": _page_options(m)} for m in METHODS.values()
        ],
        "palettes": {name: p.hex for name, p in builtin_palettes().items()},
        "examples": list(EXAMPLES),
        "kinds": list(KINDS),
        "limits": {
            "max_upload_mb": limits.max_upload_bytes / 2**20,
            "max_megapixels": limits.max_pixels / 1e6,
            "max_faces": limits.max_faces,
            "max_steps": limits.max_steps,
            "work_size": limits.work_size,
        },
    }


def _palette_spec(palette):
    """A palette as the user may give it here: a built-in name, a hex list or auto:K, never a file path."""
    if palette in (None, ""):
        return None
    if not isinstance(palette, str):
        raise InputError("palette must be a name, a hex list '#rrggbb,...' or auto:K")
    if "/" in palette or "\\" in palette or palette.strip().startswith("."):
        raise InputError("palette must be a built-in name, a hex list or auto:K (no files on the server)")
    return palette


def _stylize_spec(body, limits: Limits) -> dict:
    """Check a stylize request: a known method, its own options with the right types, within limits."""
    from ..methods import get_method

    if not isinstance(body, dict):
        raise InputError('the request must be a JSON object such as {"method": "alps", "faces": 512}')
    method = get_method(str(body.get("method", "delaunay")))
    faces = _number(body.get("faces", DEFAULT_FACES), "faces", int, 2, limits.max_faces)
    palette = _palette_spec(body.get("palette"))
    colors = body.get("colors")
    if colors is not None and not isinstance(colors, str):
        raise InputError("colors must be argmax, softmax or mean")
    seed = _number(body.get("seed", 0), "seed", int, 0, 2**31 - 1)
    detail = None if body.get("detail") is None else _number(body["detail"], "detail", float, 0, 1)
    given = body.get("options") or {}
    if not isinstance(given, dict):
        raise InputError("options must be a JSON object of the method's options")
    allowed = {o["dest"]: o for o in _page_options(method)}
    options = {}
    for key, value in given.items():
        if key not in allowed:
            raise InputError(f"method {method.name} has no option {key!r} here")
        o = allowed[key]
        if o["kind"] == "bool":
            if not isinstance(value, bool):
                raise InputError(f"option {key} must be true or false")
            options[key] = value
        elif o["kind"] == "choice":
            if value not in o["choices"]:
                raise InputError(f"option {key} must be one of {', '.join(map(str, o['choices']))}")
            options[key] = value
        else:
            hi = limits.max_steps if "steps" in key else 1e6
            options[key] = _number(value, key, int if o["kind"] == "int" else float, 0, hi)
    return {
        "method": method.name,
        "faces": faces,
        "palette": palette,
        "colors": colors,
        "seed": seed,
        "detail": detail,
        "options": options,
    }
