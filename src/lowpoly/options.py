"""`Option`: a registered entry's own parameter (a method's or a fabrication kind's), declared once.

The CLI turns each `Option` into a flag of that name, the web app into a field, and the Python API takes it as
the keyword `dest`; `lowpoly._check.check_options` checks a value against its `type` and `choices`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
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


@dataclass(frozen=True)
class Option:
    """A method-specific parameter, exposed as a CLI flag and a keyword argument."""

    flag: str  # e.g. "--contrast"
    dest: str  # keyword name passed to the method
    type: Callable | None = float
    default: Any = None
    help: str = ""
    choices: tuple | None = None
    action: str | None = None  # e.g. "store_true"
    metavar: str | None = None
