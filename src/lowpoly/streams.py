"""``-`` on the command line: read the input from stdin, write an output to stdout, and end quietly when the
reader of a pipe goes away (``lowpoly palettes | head -1``).

Examples
--------
>>> check_outputs(["art.svg", "-"], "png")
['.svg', '.png']
>>> check_outputs(["-"], None)
Traceback (most recent call last):
...
lowpoly.errors.InputError: writing to a stream needs a format: give --format json|png|svg
"""

from __future__ import annotations

import os
import sys

from .errors import InputError

STDIO = "-"


def check_outputs(outs: list[str], format: str | None) -> list[str]:
    """The format of each output, checked before any work (`format` is for ``-``, stdout, only)."""
    from . import export

    if outs.count(STDIO) > 1:
        raise InputError("only one output can go to stdout (-o -)")
    if format is not None and STDIO not in outs:
        raise InputError("--format is for -o - (stdout); a file's extension names its format")
    exts = []
    for o in outs:
        if o == STDIO:
            exts.append(export.format_of(o, format))
        else:
            export.check_writable(o)
            exts.append(export.format_of(o))
    return exts


def read_input(name: str):
    """`name` itself, or the bytes of stdin when it is ``-``."""
    if name != STDIO:
        return name
    if sys.stdin is None or sys.stdin.isatty():
        raise InputError("input '-' reads stdin, but nothing is piped in (e.g. cat photo.jpg | lowpoly ...)")
    data = sys.stdin.buffer.read()
    if not data:
        raise InputError("input '-': stdin is empty")
    return data


def target(name: str):
    """Where `export.save` writes: a path, or stdout's binary stream for ``-``."""
    return sys.stdout.buffer if name == STDIO else name


def quiet_broken_pipe() -> int:
    """After a BrokenPipeError: point stdout at /dev/null so the interpreter's final flush cannot raise
    again, and return the status of a process ended by SIGPIPE (128 + 13), as `head` expects."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return 141
