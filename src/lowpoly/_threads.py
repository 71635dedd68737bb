"""Bound torch's and numba's CPU threads for the duration of a run.

Small torch steps gain nothing from more threads on a shared CPU, and idle numba threads spinning beside
torch's made every torch operation several times slower on a busy 2-core machine (see `lowpoly.methods.alps`).

Examples
--------
>>> import torch
>>> before = torch.get_num_threads()
>>> with limited_threads(1):
...     torch.get_num_threads()
1
>>> torch.get_num_threads() == before
True
"""

from __future__ import annotations

from contextlib import contextmanager


@contextmanager
def limited_threads(threads: int | None):
    """Within the block, torch and numba use at most `threads` CPU threads (None: unchanged)."""
    import numba
    import torch

    saved = torch.get_num_threads(), numba.get_num_threads()
    if threads:
        torch.set_num_threads(int(threads))
        numba.set_num_threads(min(int(threads), numba.config.NUMBA_NUM_THREADS))
    try:
        yield
    finally:
        torch.set_num_threads(saved[0])
        numba.set_num_threads(saved[1])
