"""The local executor: a pool of worker processes on this machine (`--workers N`).

With one worker the jobs run in this process. More workers are forked by a ``forkserver`` that has
imported the pipeline once (no import per worker, no copy of this process's threads), each with its share
of the cores (`worker.init_worker`), and are handed at most two jobs each at a time, so a Ctrl-C has little
to cancel. A job whose worker process dies (killed, crashed, out of memory) or that raises an unexpected
exception is retried up to `retries` times, then recorded as failed; the pool is restarted after a death.
"""

from __future__ import annotations

import multiprocessing
import os
from collections import Counter, deque
from concurrent.futures import FIRST_COMPLETED, CancelledError, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from .worker import init_worker, run_job

DIED = "its worker process died (killed, crashed or out of memory)"


def run_local(jobs, out_dir: str, on_result, workers: int, retries: int = 2) -> None:
    """Run `jobs`, calling ``on_result(job, result)`` in this process as each finishes."""
    if workers == 1:
        return _run_here(jobs, out_dir, on_result, retries)
    threads = max(1, cpu_count() // workers)
    pending = deque(jobs)
    attempts: Counter = Counter()
    inflight: dict = {}
    pool = _pool(workers, threads)
    try:
        while pending or inflight:
            while pending and len(inflight) < 2 * workers:
                job = pending.popleft()
                try:
                    fut = pool.submit(run_job, job, out_dir)
                except BrokenProcessPool:  # a worker died since the last look: restart, hand it out again
                    pending.appendleft(job)
                    _stop(pool)
                    pool = _pool(workers, threads)
                    continue
                attempts[job.key] += 1
                inflight[fut] = (job, pool)
            done, _ = wait(inflight, timeout=0.5, return_when=FIRST_COMPLETED)
            broken = False
            for fut in done:
                job, owner = inflight.pop(fut)
                try:
                    result = fut.result()
                except (BrokenProcessPool, CancelledError):  # cancelled: by the restart of a broken pool
                    broken, result, error = broken or owner is pool, None, DIED
                except Exception as e:  # noqa: BLE001  (anything the job raised: retried, then recorded)
                    result, error = None, f"{type(e).__name__}: {e}"
                if result is None:
                    if attempts[job.key] <= retries:
                        pending.appendleft(job)
                        continue
                    result = {"status": "failed", "error": f"{error} (tried {attempts[job.key]} times)"}
                result["attempts"] = attempts[job.key]
                on_result(job, result)
            if broken:
                _stop(pool)
                pool = _pool(workers, threads)
    except BaseException:
        _stop(pool)
        raise
    pool.shutdown(wait=True)


def _run_here(jobs, out_dir: str, on_result, retries: int) -> None:
    """One worker: this process itself, no start-up cost (a crash in a job then ends the batch; its rerun
    resumes)."""
    for job in jobs:
        for attempt in range(1, retries + 2):
            try:
                result = run_job(job, out_dir)
                break
            except Exception as e:  # noqa: BLE001  (as in the pool: retried, then recorded)
                result = {"status": "failed", "error": f"{type(e).__name__}: {e} (tried {attempt} times)"}
        result["attempts"] = attempt
        on_result(job, result)


def cpu_count() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def _pool(workers: int, threads: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(
        max_workers=workers,
        mp_context=_forkserver(),
        initializer=init_worker,
        initargs=(threads, os.getpid()),
    )


def _forkserver():
    """A fork server that has imported the pipeline once forks every worker: no import per worker, and no
    copy of this process's threads (which a plain fork would risk)."""
    from multiprocessing import forkserver

    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(["lowpoly.pipeline", "lowpoly.batching.worker"])
    # Python 3.11's fork server ignores this process's sys.path: start it with the folder this lowpoly
    # came from first on PYTHONPATH, so the workers run this very code
    here = str(Path(__file__).resolve().parents[2])
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join([here, old] if old else [here])
    try:
        forkserver.ensure_running()
    finally:
        if old is None:
            del os.environ["PYTHONPATH"]
        else:
            os.environ["PYTHONPATH"] = old
    return ctx


def _stop(pool: ProcessPoolExecutor) -> None:
    """Stop now: cancel what has not started and terminate the workers (their half-written files are in
    the staging folder, which the batch clears)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    for p in procs:
        if p.is_alive():
            p.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        p.join(timeout=5)
