"""``lowpoly batch``: the command line of `lowpoly.batching` (its flags are stylize's, plus sweeps and the
executor's)."""

from __future__ import annotations

import argparse
import signal
import sys
from contextlib import contextmanager

from ..errors import InputError
from .jobs import CORE, split_palettes

EPILOG = """\
examples:
  lowpoly batch photos/ -o out/
  lowpoly batch 'album/**/*.jpg' -o out/ --format svg,png --faces 512 --palette borkfest
  lowpoly batch photo.jpg -o sweep/ --palette borkfest,slowly,pico-8 --faces 256,512 --method alps,thinning
  lowpoly batch photos/ -o out/ --method thinning --contrast 0,8 --workers 2
  lowpoly batch photos/ -o out/ --force                      # redo every job, finished or not
  lowpoly batch photos/ -o out/ --dask local --workers 4     # a Dask LocalCluster on this machine
  lowpoly batch photos/ -o /shared/out --dask tcp://scheduler:8786
  lowpoly batch photos/ -o out/ --dask tcp://scheduler:8786 --dask-return   # no shared filesystem
"""

DESCRIPTION = """\
Run stylize over many images and parameter combinations. Every stylize option that takes a value also
takes a comma-separated list, and the batch runs the cartesian product of all lists (a run of hex colors
in --palette is one palette). Outputs: OUT_DIR/<relative path>/<stem>[_<palette>_<faces>_<method>...].<fmt>
with the swept values in the name, and OUT_DIR/manifest.jsonl, one line per job. A rerun skips the jobs
already finished with the same parameters (--resume, the default); Ctrl-C stops cleanly and a rerun goes
on. Exit status 1 when any job failed (each is in the manifest with its reason), 130 when interrupted."""


def add_parser(sub, stylize_flags, method_flags) -> None:
    p = sub.add_parser(
        "batch",
        help="many images and parameter sweeps, on local processes or a Dask cluster",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "inputs",
        nargs="+",
        metavar="INPUT",
        help="image files, folders (searched recursively), glob patterns (quoted: 'photos/**/*.jpg') "
        "or example:NAME",
    )
    p.add_argument("-o", "--output", required=True, metavar="OUT_DIR", help="output folder (created)")
    p.add_argument(
        "--format",
        default="svg",
        metavar="FMT",
        help="svg, png, json or a comma list such as svg,png: one file per format per job (default svg)",
    )
    stylize_flags(p)
    owners = method_flags(p)
    run = p.add_argument_group("how the batch runs")
    run.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="worker processes (default: one per core); with --dask local, the LocalCluster's size",
    )
    run.add_argument(
        "--dask",
        default=None,
        metavar="ADDRESS",
        help="run the jobs on the dask.distributed scheduler at ADDRESS, or 'local' for a LocalCluster "
        "(needs pip install 'lowpoly[dask]')",
    )
    run.add_argument(
        "--dask-return",
        action="store_true",
        help="workers send the inputs' results back as bytes and this process writes them "
        "(default: workers write to OUT_DIR, which they must see at the same path)",
    )
    run.add_argument(
        "--retries",
        type=int,
        default=2,
        metavar="R",
        help="tries again a job whose worker died or that raised unexpectedly (default 2)",
    )
    again = run.add_mutually_exclusive_group()
    again.add_argument(
        "--resume",
        action="store_true",
        help="skip jobs whose manifest row and outputs are complete with the same parameters (default)",
    )
    again.add_argument("--force", action="store_true", help="redo every job, finished or not")
    _sweepable(p, {k for k in CORE if k != "palette_match"} | set(owners))
    p.set_defaults(func=run_command, owners=owners)


def _sweepable(parser, dests: set[str]) -> None:
    """Let every value-taking option among `dests` take a comma-separated list (converted and checked
    item by item with the option's own type and choices)."""
    for action in parser._actions:
        if action.dest in dests and action.nargs != 0:
            action.type = _comma_list(action.type, action.choices, action.dest == "palette")
            action.choices = None


def _comma_list(convert, choices, palettes: bool):
    def parse(text: str) -> list:
        items = split_palettes(text) if palettes else [t.strip() for t in text.split(",")]
        if not items or not all(items):
            raise argparse.ArgumentTypeError(f"empty value in {text!r}")
        values = [convert(t) if convert else t for t in items]
        bad = [t for t, v in zip(items, values, strict=True) if choices is not None and v not in choices]
        if bad:
            raise argparse.ArgumentTypeError(
                f"invalid choice: {bad[0]!r} (choose from {', '.join(map(str, choices))})"
            )
        return values

    parse.__name__ = getattr(convert, "__name__", "value")
    return parse


def run_command(args) -> int:
    from tqdm import tqdm

    from . import RUN, Interrupted, run_batch

    if args.plan_out is not None:
        raise InputError("--plan-out writes one file: use it with lowpoly stylize, not batch")
    sweeps = {k: getattr(args, k) for k in CORE}
    for dest in args.owners:
        value = getattr(args, dest, None)
        if value is not None:  # not given is None; a given store_false flag (--no-plan) is False
            sweeps[dest] = value
    export = dict(
        formats=args.format,
        seams=args.seams,
        png_width=args.png_width,
        svg_width_mm=args.svg_width_mm,
        fabricate=args.fabricate,
        width_mm=args.width_mm,
    )

    def echo(line: str) -> None:
        if not args.quiet:
            tqdm.write(f"lowpoly: failed: {line}", file=sys.stderr)

    run = {k: getattr(args, k) for k in RUN if k != "progress"}  # --workers, --dask, ... by their dests
    progress = not args.quiet and sys.stderr.isatty()
    try:
        with _sigterm_as_interrupt():
            _, summary = run_batch(
                args.inputs, args.output, sweeps, export, progress=progress, echo=echo, **run
            )
    except Interrupted as stop:
        print(_summary(stop.summary, "interrupted") + "; rerun the same command to resume", file=sys.stderr)
        return 130
    if summary["failed"] or not args.quiet:
        print(_summary(summary), file=sys.stderr)
    return 1 if summary["failed"] else 0


def _summary(s: dict, state: str = "finished") -> str:
    return (
        f"lowpoly batch {state}: {s['jobs']} jobs, {s['done']} done, {s['failed']} failed, "
        f"{s['skipped']} already done, in {s['seconds']:.1f} s -> {s['manifest']}"
    )


@contextmanager
def _sigterm_as_interrupt():
    """A SIGTERM (a scheduler stopping the job) stops the batch as cleanly as Ctrl-C."""

    def stop(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
