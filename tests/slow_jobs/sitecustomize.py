"""Test helper, on PYTHONPATH only for the batch interruption test: with LOWPOLY_TEST_JOB_DELAY=S set, every
`lowpoly.pipeline.stylize` call in the process (each batch job, in its worker) first sleeps S seconds, so the
test's Ctrl-C and kill land mid-batch however fast, or however starved of CPU, the test process is."""

import os

_DELAY = float(os.environ.get("LOWPOLY_TEST_JOB_DELAY", "0") or 0)

if _DELAY > 0:
    import functools
    import time

    import lowpoly.pipeline as _pipeline

    _stylize = _pipeline.stylize

    @functools.wraps(_stylize)
    def _slow_stylize(*args, **kwargs):
        time.sleep(_DELAY)
        return _stylize(*args, **kwargs)

    _pipeline.stylize = _slow_stylize
