"""A bounded job queue: a fixed number of worker threads, a fixed number of waiting places, each job with
its queue position, progress events, cancel, a time limit and an expiry.

A job's function gets the `Job` and calls ``job.check()`` often (alps: at every step) to honour cancel and
the time limit, and ``job.report(...)`` to publish progress.

Examples
--------
>>> q = JobQueue(workers=1, queue=1, job_seconds=10, keep_seconds=60)
>>> j = q.submit("demo", lambda job: 6 * 7)
>>> j.wait(5), j.state, j.result
(True, 'done', 42)
>>> q.close()
"""

from __future__ import annotations

import threading
import time
import traceback
import uuid
from collections import deque
from collections.abc import Callable
from typing import Any

from ..errors import InputError

FINISHED = ("done", "failed", "cancelled")


class Busy(Exception):
    """The queue is full (answered with 503 and the message)."""


class Cancelled(Exception):
    pass


class TimeLimit(Exception):
    pass


class Job:
    def __init__(self, kind: str, fn: Callable[[Job], Any], job_seconds: float, meta: dict | None = None):
        self.id = uuid.uuid4().hex
        self.kind = kind
        self.fn = fn
        self.meta = dict(meta or {})
        self.state = "queued"
        self.result: Any = None
        self.error: str | None = None
        self.events: list[dict] = []  # progress events, in order; each has a "seq"
        self.created = self.touched = time.monotonic()
        self.started: float | None = None
        self.finished: float | None = None
        self.job_seconds = job_seconds
        self._cancel = threading.Event()
        self._done = threading.Event()
        self._lock = threading.Lock()

    # -- called by the job's function -------------------------------------------------------------------
    def check(self) -> None:
        """Raise Cancelled or TimeLimit when the job must stop."""
        if self._cancel.is_set():
            raise Cancelled()
        if self.started is not None and time.monotonic() - self.started > self.job_seconds:
            raise TimeLimit()

    def report(self, **event) -> None:
        with self._lock:
            event["seq"] = len(self.events)
            self.events.append(event)
            if len(self.events) > 400:  # bounded: keep the first and the recent ones
                self.events[1:-300] = []

    # -- called by the server ---------------------------------------------------------------------------
    def cancel(self) -> None:
        self._cancel.set()

    def wait(self, timeout: float | None = None) -> bool:
        return self._done.wait(timeout)

    def events_after(self, seq: int) -> list[dict]:
        with self._lock:
            return [e for e in self.events if e["seq"] > seq]

    def _run(self) -> None:
        self.started = time.monotonic()
        self.state = "running"
        try:
            self.check()
            self.result = self.fn(self)
            self.state = "done"
        except Cancelled:
            self.state = "cancelled"
            self.error = "cancelled"
        except TimeLimit:
            self.state = "failed"
            self.error = (
                f"stopped after the time limit of {self.job_seconds:.0f} s: ask for fewer steps or faces"
            )
        except InputError as e:  # a method's refusal, in its own words
            self.state = "failed"
            self.error = str(e)
        except MemoryError:
            self.state = "failed"
            self.error = "out of memory: try fewer faces or a smaller photo"
        except Exception as e:  # a bug: say so, keep the server running, log it for the maintainer
            traceback.print_exc()
            self.state = "failed"
            self.error = f"internal error ({type(e).__name__}); this is a bug, please report it"
        finally:
            self.finished = self.touched = time.monotonic()
            self._done.set()


class JobQueue:
    def __init__(self, workers: int, queue: int, job_seconds: float, keep_seconds: float, keep: int = 128):
        self.workers, self.capacity, self.keep = workers, queue, keep
        self.job_seconds, self.keep_seconds = job_seconds, keep_seconds
        self._jobs: dict[str, Job] = {}
        self._waiting: deque[Job] = deque()
        self._running = 0
        self._cond = threading.Condition()
        self._closed = False
        self._threads = [threading.Thread(target=self._work, daemon=True) for _ in range(workers)]
        for t in self._threads:
            t.start()

    def submit(self, kind: str, fn: Callable[[Job], Any], meta: dict | None = None) -> Job:
        with self._cond:
            self._expire()
            free = self.workers - self._running
            if len(self._waiting) - max(free, 0) >= self.capacity:
                raise Busy(
                    f"the server is busy: {self._running} jobs running and {len(self._waiting)} waiting "
                    f"(at most {self.capacity}); try again in a minute"
                )
            job = Job(kind, fn, self.job_seconds, meta)
            self._jobs[job.id] = job
            self._waiting.append(job)
            self._cond.notify()
            return job

    def get(self, job_id: str) -> Job | None:
        with self._cond:
            job = self._jobs.get(job_id)
            if job is not None:
                job.touched = time.monotonic()
            return job

    def position(self, job: Job) -> int:
        """1 for the next job to start, 0 once it runs."""
        with self._cond:
            try:
                return self._waiting.index(job) + 1
            except ValueError:
                return 0

    def cancel(self, job: Job) -> None:
        with self._cond:
            job.cancel()
            if job in self._waiting:  # never started: finish it here
                self._waiting.remove(job)
                job.state, job.error = "cancelled", "cancelled"
                job.finished = time.monotonic()
                job._done.set()

    def stats(self) -> dict:
        with self._cond:
            return {"running": self._running, "waiting": len(self._waiting), "jobs": len(self._jobs)}

    def close(self, timeout: float = 30.0) -> None:
        """Cancel every job and wait for the workers to stop (a running alps job stops at its next step),
        so no thread is inside torch or numba when the interpreter exits."""
        with self._cond:
            self._closed = True
            for job in self._jobs.values():
                job.cancel()
            self._cond.notify_all()
        for t in self._threads:
            t.join(timeout)

    def _expire(self) -> None:
        now = time.monotonic()
        done = sorted((j for j in self._jobs.values() if j.state in FINISHED), key=lambda j: j.touched)
        for i, job in enumerate(done):
            if now - job.touched > self.keep_seconds or i < len(done) - self.keep:
                del self._jobs[job.id]

    def _work(self) -> None:
        while True:
            with self._cond:
                while not self._waiting and not self._closed:
                    self._cond.wait()
                if self._closed:
                    return
                job = self._waiting.popleft()
                self._running += 1
            try:
                job._run()
            finally:
                with self._cond:
                    self._running -= 1
