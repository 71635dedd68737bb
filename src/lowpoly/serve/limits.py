"""The web app's limits, each written once: upload size and pixels, the job queue, time limits, expiry."""

from __future__ import annotations

import os
from dataclasses import dataclass

from ..options import DEFAULT_SIZE


def default_workers() -> int:
    """Two running jobs per pair of CPU cores (at least one)."""
    return max(1, os.cpu_count() or 2)


@dataclass(frozen=True)
class Limits:
    max_upload_bytes: int = 25 * 1024 * 1024  # a request body beyond this is refused while it streams in
    max_pixels: int = 40_000_000  # read from the file's header, before any pixel is decoded
    work_size: int = (
        DEFAULT_SIZE  # photos are kept with the longer side at most this (the CLI's --size default)
    )
    workers: int = default_workers()  # jobs running at once (ranking, alps, other methods)
    queue: int = 8  # jobs waiting beyond the running ones; one more is refused with 503
    job_seconds: float = 300.0  # a running job past this is stopped (checked at every alps step)
    keep_seconds: float = 1800.0  # photos and finished jobs are dropped this long after their last use
    max_photos: int = 64  # the oldest photo is dropped beyond this
    max_results: int = 128  # finished jobs kept (a ranking holds a few MB); the least recently used go first
    decoders: int = 2  # uploads decoded at once (a decoded photo is large; the rest wait or get 503)
    max_faces: int = 20000
    max_steps: int = 2000  # alps steps (and refine steps) per job
    max_palette_bytes: int = 64 * 1024
    warm_up: bool = True  # compile the kernels in the background at start (`lowpoly.serve.work.warm_up`)
