"""`Option`: a registered entry's own parameter (a method's or a fabrication kind's), declared once.

The CLI turns each `Option` into a flag of that name, the web app into a field, and the Python API takes it as
the keyword `dest`; `lowpoly._check.check_options` checks a value against its `type` and `choices`. An
`Option` declared without a default takes it from the registered function's keyword `dest` when it is
registered (`with_default`), so the function's signature is the default's one home.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

# what every entry point (CLI, Python API, batch, web app) uses when not told
DEFAULT_FACES = 512  # exact triangle count
DEFAULT_SIZE = 512  # working size: the longer side, in pixels
# stylize's own parameters that the CLI (by its flags' dests) and every batch job pass on by name, in the
# order batch output names list them after palette, faces and method
STYLIZE_PARAMETERS = (
    "method",
    "faces",
    "palette",
    "colors",
    "stat",
    "seed",
    "size",
    "palette_match",
    "detail",
    "subject",
)


class _FromSignature:
    """The default of an `Option` declared without one: the registered function's keyword default."""

    def __repr__(self) -> str:
        return "FROM_SIGNATURE"


FROM_SIGNATURE = _FromSignature()


@dataclass(frozen=True)
class Option:
    """A method-specific parameter, exposed as a CLI flag and a keyword argument."""

    flag: str  # e.g. "--contrast"
    dest: str  # keyword name passed to the method
    type: Callable | None = float
    default: Any = FROM_SIGNATURE  # left out: the registered function's default for `dest`
    help: str = ""
    choices: tuple | None = None
    action: str | None = None  # e.g. "store_true"
    metavar: str | None = None


def with_default(option: Option, fn: Callable) -> Option:
    """`option` with its default read from `fn`'s keyword `dest` when it was declared without one; an
    option with neither is refused (TypeError), so a registered entry's defaults are always known.

    >>> def run(mesh, *, gap_mm=2.5): ...
    >>> with_default(Option("--gap-mm", "gap_mm"), run).default
    2.5
    """
    if option.default is not FROM_SIGNATURE:
        return option
    parameter = inspect.signature(fn).parameters.get(option.dest)
    if parameter is None or parameter.default is inspect.Parameter.empty:
        raise TypeError(
            f"option {option.flag} has no default: give one, or a default to {fn.__qualname__}'s "
            f"keyword {option.dest!r}"
        )
    return replace(option, default=parameter.default)
