"""Batches: many images and parameter sweeps in one run, on local worker processes or a Dask cluster, with
nothing lost (``lowpoly batch``, `lowpoly.batch`; see docs/batch.md).

A batch is planned up front (`jobs.make_jobs`: every input × the cartesian product of the swept
parameters, bad input refused before any work), jobs already finished with the same parameters are skipped
(`manifest.is_done`), and the rest run on an executor (`local.run_local`, `cluster.run_dask`). As each job
finishes, this process appends its row to OUT_DIR/manifest.jsonl; a failed job is recorded with its
one-line reason and the batch goes on.

Examples
--------
>>> import os, tempfile
>>> out = tempfile.mkdtemp()
>>> rows = batch("example:astronaut", out, faces=[32, 64], size=48, workers=1)
>>> [(r["job"], r["status"], r["faces"]) for r in rows]
[('astronaut_32', 'ok', 32), ('astronaut_64', 'ok', 64)]
>>> sorted(os.listdir(out))
['.lowpoly-batch.lock', 'astronaut_32.svg', 'astronaut_64.svg', 'manifest.jsonl']
"""

from __future__ import annotations

import math
import time
from datetime import UTC, datetime
from pathlib import Path

from ..errors import InputError
from ..options import DEFAULT_SIZE
from .jobs import DEFAULTS, FORMATS, make_jobs
from .manifest import Manifest, is_done, settings

__all__ = ["batch", "run_batch", "Interrupted"]

# how a batch runs: `run_batch`'s keywords after the sweeps and export settings (echo aside), which `batch`
# takes among its own and the CLI from its flags of the same names
RUN = ("workers", "dask", "dask_return", "retries", "force", "progress")


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM) stopped the batch; the manifest holds every job finished so far."""

    def __init__(self, summary: dict):
        super().__init__()
        self.summary = summary


def batch(
    inputs,
    out_dir,
    *,
    method=DEFAULTS["method"],
    faces=None,
    palette=None,
    colors=None,
    stat=None,
    seed=0,
    size=DEFAULT_SIZE,
    palette_match: bool = True,
    formats="svg",
    seams: bool = True,
    png_width: int | None = None,
    svg_width_mm: float | None = None,
    fabricate: str | None = None,
    width_mm: float | None = None,
    **options,
) -> list[dict]:
    """Run `lowpoly.stylize` over many images and parameter combinations; return the manifest rows of
    every job of this batch (those skipped as already done included), in job order.

    Parameters
    ----------
    inputs : str or list of str
        Image files, folders (searched recursively), glob patterns or ``example:NAME``.
    out_dir : path
        Output folder: ``<relative path>/<stem>[_<palette>_<faces>_<method>...].<format>`` and
        ``manifest.jsonl``.
    method, faces, palette, colors, stat, seed, size, **options
        As for `lowpoly.stylize`; a list sweeps the values (cartesian product over all lists). A palette
        is a string spec (a hex-list palette is one string ``'#aaaaaa,#bbbbbb'``).
    formats : str or list
        Any of svg, png, json (``"svg,png"`` or ``["svg", "png"]``).
    seams, png_width, svg_width_mm, fabricate, width_mm
        As for ``lowpoly stylize`` (``fabricate`` writes ``<stem>-<kind>/`` beside the outputs).
    workers : int
        Local worker processes (default: one per core), or the LocalCluster size with ``dask="local"``.
    dask : str
        A ``dask.distributed`` scheduler address, or ``"local"``; None runs local processes.
    dask_return : bool
        Workers return the files' bytes and this process writes them (no shared filesystem needed).
    retries : int
        How often a job that raised unexpectedly or lost its worker is tried again.
    force : bool
        Redo jobs already finished (default: resume, skipping them).
    progress : bool
        A progress bar on stderr.

    workers, dask, dask_return, retries, force and progress are `run_batch`'s (its signature holds their
    defaults); every other keyword is a method option.
    """
    run = {k: options.pop(k) for k in RUN if k in options}
    rows, _ = run_batch(
        inputs,
        out_dir,
        sweeps=dict(
            method=method,
            faces=faces,
            palette=palette,
            colors=colors,
            stat=stat,
            seed=seed,
            size=size,
            palette_match=palette_match,
            **options,
        ),
        export=dict(
            formats=formats,
            seams=seams,
            png_width=png_width,
            svg_width_mm=svg_width_mm,
            fabricate=fabricate,
            width_mm=width_mm,
        ),
        **run,
    )
    return rows


def run_batch(
    inputs,
    out_dir,
    sweeps: dict,
    export: dict,
    workers: int | None = None,
    dask: str | None = None,
    dask_return: bool = False,
    retries: int = 2,
    force: bool = False,
    progress: bool = False,
    echo=None,
) -> tuple[list[dict], dict]:
    """`batch` with the sweeps and export settings as dicts; returns (rows, summary) where summary counts
    ``jobs``, ``done``, ``failed``, ``skipped`` and ``seconds``. `echo(line)` hears of each failure.
    Ctrl-C raises `Interrupted` (with the summary so far) after the manifest is brought up to date."""
    from .local import cpu_count

    t0 = time.perf_counter()
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"output {str(out)!r} is a file; give a folder for the batch (-o OUT_DIR)")
    workers = cpu_count() if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"`workers` must be a whole number >= 1, got {workers!r}")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise InputError(f"`retries` must be a whole number >= 0, got {retries!r}")
    if dask_return and not dask:
        raise InputError(
            "`dask_return` is for `dask` ADDRESS|local; local workers write the files themselves"
        )
    executor = _executor(dask)
    jobs = make_jobs(inputs, sweeps, _check_export(export), out_dir=out)
    summary = {"jobs": len(jobs), "done": 0, "failed": 0, "skipped": 0, "seconds": 0.0, "manifest": None}
    with Manifest(out) as man:
        summary["manifest"] = str(man.path)
        old = man.read()
        ours = {j.key for j in jobs}
        todo = [j for j in jobs if force or not is_done(old.get(j.key), j, out)]
        redo = {j.key for j in todo}
        rows = {k: r for k, r in old.items() if k not in redo}
        summary["skipped"] = len(jobs) - len(todo)
        man.rewrite(list(rows.values()))
        bar = _bar(len(todo), progress)

        def on_result(job, result):
            row = _row(job, result)
            if row["status"] != "ok":
                _remove_stale(out, job, old.get(job.key))
                summary["failed"] += 1
                if echo is not None:
                    echo(f"{job.key}: {row['error']}")
            else:
                summary["done"] += 1
            rows[job.key] = row  # first: a Ctrl-C in the append still leaves the row in the final rewrite
            man.append(row)
            bar.update(1)

        try:
            if todo:
                executor(todo, str(out), on_result, workers, retries, dask, dask_return)
        except KeyboardInterrupt:
            summary["seconds"] = time.perf_counter() - t0
            raise Interrupted(summary) from None
        finally:
            bar.close()
            order = [k for k in rows if k not in ours] + [j.key for j in jobs if j.key in rows]
            man.rewrite([rows[k] for k in order])
    summary["seconds"] = time.perf_counter() - t0
    return [rows[j.key] for j in jobs], summary


def _executor(dask):
    if not dask:
        from .local import run_local

        return lambda jobs, out, on_result, workers, retries, *_: run_local(
            jobs, out, on_result, workers, retries
        )
    try:
        from .cluster import run_dask
    except ImportError:
        raise InputError("`dask` needs dask.distributed: pip install 'lowpoly[dask]'") from None
    return lambda jobs, out, on_result, workers, retries, address, ret: run_dask(
        jobs, out, on_result, address, workers, retries, ret
    )


def _check_export(export: dict) -> dict:
    """The export settings checked before any work; formats as a list."""
    ex = dict(export)
    fmts = ex.get("formats") or ["svg"]
    fmts = [f.strip().lower().lstrip(".") for f in (fmts.split(",") if isinstance(fmts, str) else fmts)]
    bad = [f for f in fmts if f not in FORMATS]
    if bad or not fmts:
        raise InputError(
            f"unknown output format {', '.join(bad)!r}: use `formats` with any of {', '.join(FORMATS)}"
        )
    ex["formats"] = list(dict.fromkeys(fmts))
    kind, width = ex.get("fabricate"), ex.get("width_mm")
    if kind is not None or width is not None:
        from ..fabricate import check_width, get_kind

        if kind is None:
            raise InputError("`width_mm` is for `fabricate` KIND; add `fabricate` mosaic (or stencil, ...)")
        get_kind(kind)
        if width is None:
            raise InputError(f"`fabricate` {kind} needs the physical width: add `width_mm` W (in mm)")
        ex["width_mm"] = check_width(width)
    if ex.get("svg_width_mm") is not None:
        from ..fabricate import check_width

        ex["svg_width_mm"] = check_width(ex["svg_width_mm"])
    return ex


def _row(job, result: dict) -> dict:
    """The manifest row of a finished job."""
    psnr = result.get("psnr")
    return {
        "job": job.key,
        "input": job.source.path,
        "input_stat": job.source.stat(),
        "params": dict(job.params),
        "export": settings(job),
        "formats": job.export["formats"],
        "outputs": result.get("outputs", []),
        "status": result["status"],
        "error": result.get("error"),
        "seconds": round(float(result.get("seconds") or 0.0), 3),
        "faces": result.get("faces"),
        "fairness": result.get("fairness"),
        "sa10": result.get("sa10"),
        "psnr": None if psnr is None or not math.isfinite(psnr) else psnr,  # None: a perfect match
        "attempts": result.get("attempts"),
        "worker": result.get("worker"),
        "finished": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def _remove_stale(out: Path, job, old_row: dict | None) -> None:
    """A failed job leaves no output behind, not even one of an earlier run with other parameters."""
    stale = set(job.outputs()) | set((old_row or {}).get("outputs") or [])
    for rel in stale:
        (out / rel).unlink(missing_ok=True)


def _bar(total: int, show: bool):
    from tqdm import tqdm

    return tqdm(total=total, unit="job", desc="batch", disable=not show, dynamic_ncols=True, leave=False)
