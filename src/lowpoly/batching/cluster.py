"""The Dask executor: each job a `dask.distributed` task (``--dask ADDRESS``, or ``--dask local`` for a
LocalCluster on this machine). Needs the optional extra: ``pip install "lowpoly[dask]"``.

A task that raises is retried `retries` times; a task whose worker dies is rescheduled on another worker by
the scheduler (up to its ``distributed.scheduler.allowed-failures``, then it fails as ``KilledWorker``,
recorded like any failure). Only this client writes the manifest, once per job as its future completes, so a
job is recorded exactly once even when a lost worker made the scheduler run it twice; its files are the
same bytes either way (same parameters, same seed), renamed into place atomically.

Workers either write the outputs to OUT_DIR themselves (it must be the same path on every worker: a shared
filesystem), or, with ``return_bytes``, return them for this client to write; the client then also sends
each input file's bytes once (``scatter``), so the workers need not see the inputs either.
"""

from __future__ import annotations

import logging
import uuid
from pathlib import Path

from distributed import Client, LocalCluster, WorkerPlugin, as_completed

from ..errors import InputError
from .local import cpu_count
from .worker import limit_threads, preload, run_job


def run_dask(jobs, out_dir: str, on_result, address: str, workers: int, retries: int = 2, return_bytes=False):
    """Run `jobs` on the Dask cluster at `address` ('local': a LocalCluster of `workers` processes),
    calling ``on_result(job, result)`` here as each finishes."""
    cluster = None
    if address == "local":
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
    try:
        client = Client(cluster if cluster is not None else address, timeout="30s")
    except OSError as e:
        if cluster is not None:
            cluster.close()
        raise InputError(f"cannot reach the Dask scheduler at {address!r}: {e}") from None
    futures: dict = {}
    try:
        client.register_plugin(Setup(max(1, cpu_count() // workers) if cluster is not None else None))
        sent: dict = {}
        for job in jobs:
            data = None
            if return_bytes and not job.source.path.startswith("example:"):
                data = sent.get(job.source.path)
                if data is None:
                    data = sent[job.source.path] = client.scatter(_read(job.source.path), hash=False)
            target = None if return_bytes else str(Path(out_dir).resolve())
            fut = client.submit(run_job, job, target, data, pure=False, retries=retries, key=_key(job))
            futures[fut] = job
        sent.clear()
        for fut in as_completed(list(futures)):
            job = futures.pop(fut)
            if fut.status == "finished":
                result = fut.result()
            elif fut.status == "error":
                e = fut.exception()
                result = {"status": "failed", "error": f"{type(e).__name__}: {e}"}
            else:
                result = {"status": "failed", "error": f"its task was {fut.status} on the cluster"}
            result["attempts"] = None  # the scheduler does not say how often it ran the task
            if return_bytes and result["status"] == "ok":
                _write(out_dir, result.pop("files"))
            fut.release()
            on_result(job, result)
    except BaseException:
        if futures:
            client.cancel(list(futures))
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _key(job) -> str:
    return f"lowpoly-{job.key}-{uuid.uuid4().hex[:8]}"


def _read(path: str) -> bytes | None:
    """The input's bytes, or None when this client cannot read it (the worker reports why)."""
    try:
        return Path(path).read_bytes()
    except OSError:
        return None


def _write(out_dir, files: dict[str, bytes]) -> None:
    from ..export import atomic_path

    for rel, data in files.items():
        dest = Path(out_dir) / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(dest) as tmp:
            tmp.write_bytes(data)


class Setup(WorkerPlugin):
    """Load the pipeline once per worker, restarted ones included (and on a LocalCluster bound its CPU
    threads to its share of the cores)."""

    name = "lowpoly-setup"

    def __init__(self, threads: int | None):
        self.threads = threads

    def setup(self, worker):
        if self.threads:
            limit_threads(self.threads)
        preload()
