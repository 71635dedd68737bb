"""OUT_DIR/manifest.jsonl: one JSON object per line, one line per job, appended (and flushed to disk) as each
job finishes, so a batch killed at any moment leaves every finished job recorded.

Only the process that runs the batch writes it, holding OUT_DIR/.lowpoly-batch.lock; when several lines
name the same job (a killed run, then its resume) the last wins, and the file is rewritten with one line
per job, in job order, when a batch starts and when it stops. A torn last line (a kill mid-write) is
ignored. Workers write outputs under OUT_DIR/.lowpoly-tmp/ and rename them into place, so an output file is
either complete or absent; the batch clears that folder when it starts and stops.

Examples
--------
>>> import tempfile
>>> d = Path(tempfile.mkdtemp())
>>> with Manifest(d) as m:
...     m.append({"job": "a", "status": "ok"})
...     m.append({"job": "a", "status": "failed"})
>>> Manifest(d).read()["a"]["status"]
'failed'
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
from pathlib import Path

from ..errors import InputError

NAME = "manifest.jsonl"
STAGING = ".lowpoly-tmp"
LOCK = ".lowpoly-batch.lock"


class Manifest:
    """The manifest of one output folder; use as a context manager to hold the folder's lock."""

    def __init__(self, out_dir):
        self.dir = Path(out_dir)
        self.path = self.dir / NAME
        self._lock = None
        self._file = None

    def __enter__(self):
        self.dir.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.dir / LOCK, "w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise InputError(
                f"another lowpoly batch is writing to {str(self.dir)!r}; wait for it or choose another -o"
            ) from None
        clear_staging(self.dir)
        self._file = open(self.path, "a", encoding="utf-8")
        return self

    def __exit__(self, *exc):
        self._file.close()
        clear_staging(self.dir)
        self._lock.close()  # releases the flock; the empty lock file stays (removing it would race)

    def read(self) -> dict[str, dict]:
        """{job key: its last complete row}."""
        rows: dict[str, dict] = {}
        if not self.path.exists():
            return rows
        with open(self.path, encoding="utf-8") as f:
            for line in f:
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue  # torn by a kill mid-write
                if isinstance(row, dict) and isinstance(row.get("job"), str):
                    rows[row["job"]] = row
        return rows

    def append(self, row: dict) -> None:
        self._file.write(json.dumps(row, allow_nan=False) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def rewrite(self, rows: list[dict]) -> None:
        """Replace the file by `rows` (atomically) and go on appending to the new file."""
        from ..export import atomic_path

        with atomic_path(self.path) as tmp:
            tmp.write_text("".join(json.dumps(r, allow_nan=False) + "\n" for r in rows), encoding="utf-8")
        if self._file is not None:
            self._file.close()
            self._file = open(self.path, "a", encoding="utf-8")


def clear_staging(out_dir) -> None:
    """Remove what killed workers left half-written under OUT_DIR/.lowpoly-tmp/."""
    shutil.rmtree(Path(out_dir) / STAGING, ignore_errors=True)


def is_done(row: dict | None, job, out_dir) -> bool:
    """Whether `row` records `job` as finished with these parameters and every output it lists still exists
    (and the formats asked for now are among them)."""
    if row is None or row.get("status") != "ok":
        return False
    same = (
        row.get("input") == job.source.path
        and row.get("input_stat") == job.source.stat()
        and row.get("params") == _jsonable(job.params)
        and row.get("export") == _jsonable(settings(job))
    )
    outputs = row.get("outputs") or []
    return same and set(job.outputs()) <= set(outputs) and all((Path(out_dir) / o).is_file() for o in outputs)


def settings(job) -> dict:
    """The export settings that shape a job's files (the formats are compared by the files themselves)."""
    return {k: v for k, v in job.export.items() if k != "formats"}


def _jsonable(d: dict) -> dict:
    return json.loads(json.dumps(d))
