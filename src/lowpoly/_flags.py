"""The CLI's wording of the Python API's errors: a message names a parameter as `name` (backquoted, the
keyword a Python user passes); the CLI shows it as the flag that sets it (``--name``).

Examples
--------
>>> to_flags("`steps` must be a whole number >= 0, got -1")
'--steps must be a whole number >= 0, got -1'
>>> to_flags("`lam` must be a share between 0 and 1; `n_superpixels` too")
'--lambda must be a share between 0 and 1; --superpixels too'
>>> to_flags("`flips` must be delaunay or energy; `plan` is an option of `method` alps")
'--flips must be delaunay or energy; --no-plan is an option of --method alps'
"""

from __future__ import annotations

import re

_PARAM = re.compile(r"`([a-z][a-z0-9_]*)`")
# parameters of stylize / fabricate / batch whose flag is not the keyword with dashes
_CORE = {"kind": "--as", "formats": "--format"}


def flag_of(name: str) -> str:
    """The CLI flag of keyword `name`: a method's or fabrication kind's `Option`, else ``--name-with-dashes``."""
    from .fabricate import KINDS
    from .methods import METHODS

    options = [o for entry in [*METHODS.values(), *KINDS.values()] for o in entry.options if o.dest == name]
    # a flag that takes the value first (lawonn's --flips), then one that turns it off (--no-plan)
    for o in sorted(options, key=lambda o: o.action == "store_false"):
        return o.flag
    return _CORE.get(name, "--" + name.replace("_", "-"))


def to_flags(message: str) -> str:
    """`message` with each backquoted parameter name replaced by its CLI flag."""
    return _PARAM.sub(lambda m: flag_of(m.group(1)), message)
