"""What a machine sees in an embroidery file, read back with pyembroidery: stitch and jump lengths, and the
stitches around every tie-off (trim, color change, end) and tie-in (the first stitches after one)."""

from __future__ import annotations

import numpy as np


def records(path) -> tuple[np.ndarray, np.ndarray]:
    """(N×2 positions in mm, N commands) of every record in the file."""
    import pyembroidery as pe

    pat = pe.read(str(path))
    xy = np.array([(s[0], s[1]) for s in pat.stitches], float).reshape(-1, 2) / 10.0
    cmd = np.array([s[2] & pe.COMMAND_MASK for s in pat.stitches], np.int64)
    return xy, cmd


def stitch_stats(path) -> dict:
    """Needle-down stitch lengths (a STITCH after a STITCH), jump record lengths, and the runs of
    stitches between interruptions (each run must open with a tie-in and close with a tie-off)."""
    import pyembroidery as pe

    xy, cmd = records(path)
    step = np.r_[0.0, np.linalg.norm(np.diff(xy, axis=0), axis=1)]
    is_st = cmd == pe.STITCH
    sewn = is_st & np.r_[False, is_st[:-1]]
    jump = cmd == pe.JUMP
    runs, cur = [], []
    for i in range(len(cmd)):
        if is_st[i]:
            cur.append(i)
        elif cur and cmd[i] in (pe.TRIM, pe.COLOR_CHANGE, pe.END, pe.STOP):
            runs.append(cur)
            cur = []
    if cur:
        runs.append(cur)
    return {
        "xy": xy,
        "stitches": int(is_st.sum()),
        "stitch_lengths": step[sewn],
        "jump_lengths": step[jump],
        "trims": int((cmd == pe.TRIM).sum()),
        "color_changes": int((cmd == pe.COLOR_CHANGE).sum()),
        "runs": runs,  # record indices of stitches sewn without a trim between them
    }


def is_lock(pts: np.ndarray, max_mm: float = 1.0, tol_mm: float = 0.15) -> bool:
    """True when the polyline `pts` (≥ 4 points) is a lock: stitches of at most `max_mm` going back and
    forth over the same holes (every point within `tol_mm`, the files' rounding, of the one two before).
    A satin zigzag also turns back at every stitch, but moves on: it is not a lock."""
    if len(pts) < 4:
        return False
    lens = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if lens.max() > max_mm or lens.min() <= 0:
        return False
    return bool(np.abs(pts[2:] - pts[:-2]).max() <= tol_mm)
