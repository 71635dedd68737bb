"""One job, run where a worker runs it (a local process or a Dask worker): stylize, measure, export.

`run_job` writes every output into a private folder under OUT_DIR/.lowpoly-tmp/ and renames each file
into place when all are written (``out_dir`` given: a shared filesystem), or returns their bytes for the
client to write (``out_dir`` None: ``--dask-return``). A failure that is the input's (`InputError`), a
mesh check that fails (`MeshError`, a bug) or memory running out comes back as a failed result with its
one-line reason, not retried; any other exception propagates, so the executor retries the job.

Everything a job needs beyond its arguments (torch, the methods, the built-in palettes, numba's compiled
kernels) is loaded once per worker process, by its first job or by `init_worker`.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import tempfile
import threading
import time
import uuid
from pathlib import Path

from ..errors import InputError, MeshError
from .manifest import STAGING


def init_worker(threads: int, parent: int) -> None:
    """Set up a local worker process: leave Ctrl-C to the client (which stops the workers itself), bound
    its CPU threads, load the pipeline, and exit if the client process dies."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    limit_threads(threads)
    preload()
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


def preload() -> None:
    """Import torch and every method and read the built-in palettes, once per worker process."""
    from .. import pipeline  # noqa: F401
    from ..color.palette import builtin_palettes

    builtin_palettes()


def limit_threads(threads: int) -> None:
    """At most `threads` CPU threads in torch, numba and OpenCV (each worker gets its share of the cores)."""
    import cv2
    import numba
    import torch

    torch.set_num_threads(threads)
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    cv2.setNumThreads(threads)


def _watch_parent(parent: int) -> None:
    """Exit once the client is gone (killed): its rerun redoes whatever this worker had in hand. (The
    client need not be this process's parent: a fork server forks the workers.)"""
    while True:
        try:
            os.kill(parent, 0)
        except ProcessLookupError:
            os._exit(1)
        time.sleep(0.5)


def run_job(job, out_dir: str | None, image_bytes: bytes | None = None) -> dict:
    """Run `job`; return its result: status, error, seconds, metrics, outputs (and ``files`` as
    {relative path: bytes} when `out_dir` is None). `image_bytes` is the input file's content, sent by a
    client whose files the worker cannot see."""
    t0 = time.perf_counter()
    root = Path(out_dir) / STAGING if out_dir is not None else None
    if root is not None:
        root.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=uuid.uuid4().hex[:8], dir=root))
    try:
        try:
            result = _produce(job, stage, image_bytes)
        except InputError as e:
            return _failed(str(e), t0)
        except MeshError as e:
            return _failed(f"{e} (a bug in lowpoly: please report it with this input)", t0)
        except MemoryError:
            return _failed("out of memory; try a smaller --size or fewer --faces", t0)
        files = sorted(p.relative_to(stage).as_posix() for p in stage.rglob("*") if p.is_file())
        if out_dir is None:
            result["files"] = {f: (stage / f).read_bytes() for f in files}
        else:
            for f in files:
                dest = Path(out_dir) / f
                dest.parent.mkdir(parents=True, exist_ok=True)
                os.replace(stage / f, dest)
        result.update(outputs=files, seconds=time.perf_counter() - t0)
        return result
    finally:
        shutil.rmtree(stage, ignore_errors=True)


# a job's export setting → `lowpoly.export.save`'s keyword
_SAVE_SETTINGS = {"seams": "seams", "png_width": "width", "svg_width_mm": "width_mm"}


def _produce(job, stage: Path, image_bytes: bytes | None) -> dict:
    """Stylize and write every output of `job` into `stage`; the metrics."""
    from ..export import save
    from ..image import load_image, resize, working_size
    from ..metrics import mesh_quality, psnr
    from ..pipeline import stylize
    from ..render import render

    path = job.source.path
    if image_bytes is not None:  # a file the worker cannot see: read it from a private copy
        path = str(stage / ".input" / Path(path).name)
        Path(path).parent.mkdir()
        Path(path).write_bytes(image_bytes)
    try:
        image = load_image(path)
    except InputError as e:
        raise InputError(str(e).replace(path, job.source.path)) from None
    finally:
        if image_bytes is not None:
            shutil.rmtree(Path(path).parent)
    params = dict(job.params)
    if job.palette is not None:
        params["palette"] = job.palette
    mesh = stylize(image, **params)
    ex = job.export
    # only the settings the job gives: `save` (the svg and png writers) holds their defaults
    settings = {arg: ex[key] for key, arg in _SAVE_SETTINGS.items() if key in ex}
    for f in ex.get("formats", ()):
        out = stage / f"{job.key}.{f}"
        out.parent.mkdir(parents=True, exist_ok=True)
        save(mesh, out, **settings)
    if ex.get("fabricate"):
        from ..fabricate import fabricate

        folder = stage / f"{job.key}-{ex['fabricate']}"
        folder.parent.mkdir(parents=True, exist_ok=True)
        fabricate(mesh, ex["fabricate"], ex["width_mm"], folder, image=image)
    wk, hk = working_size(image.shape[1], image.shape[0], params["size"])
    q = mesh_quality(mesh)
    return {
        "status": "ok",
        "error": None,
        "faces": q["faces"],
        "fairness": q["fairness"],
        "sa10": q["sa10"],
        "psnr": psnr(render(mesh, wk, hk), resize(image, wk, hk)),
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }


def _failed(error: str, t0: float) -> dict:
    return {
        "status": "failed",
        "error": error,
        "seconds": time.perf_counter() - t0,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }
