"""Helpers for the web app's tests: a real `lowpoly serve` process on a free loopback port, test images."""

from __future__ import annotations

import io
import os
import socket
import struct
import subprocess
import sys
import time
import zlib
from contextlib import contextmanager
from pathlib import Path

import httpx
import numpy as np

SRC = Path(__file__).resolve().parents[1] / "src"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def running_server(*args: str, timeout: float = 180.0, warm: bool = True, src: Path = SRC):
    """`python -m lowpoly serve` on 127.0.0.1 (only), yielding (base_url, process); stopped afterwards.
    With `warm`, wait until it has compiled its kernels (so timings measure the app, not the JIT).
    `src`: the package's source folder (a benchmark runs an older version beside this one)."""
    port = free_port()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen(
        [sys.executable, "-m", "lowpoly", "serve", "--host", "127.0.0.1", "--port", str(port), "-q", *args],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        t0 = time.monotonic()
        while True:
            if proc.poll() is not None:
                raise RuntimeError(f"lowpoly serve exited: {proc.stderr.read().decode()[-2000:]}")
            try:
                r = httpx.get(f"{base}/api/info", timeout=2)
                if r.status_code == 200 and (r.json()["warm"] or not warm):
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() - t0 > timeout:
                raise RuntimeError("lowpoly serve did not start")
            time.sleep(0.2)
        yield base, proc
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def peak_rss_mb(pid: int) -> float:
    """The process's peak resident memory so far (VmHWM), in MiB."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmHWM")


def photo_png(size: int = 128) -> bytes:
    """The bundled astronaut photo at size × size, as PNG bytes."""
    from PIL import Image

    from lowpoly.image import load_image, resize

    img = resize(load_image("example:astronaut"), size, size)
    buf = io.BytesIO()
    Image.fromarray((img * 255 + 0.5).astype(np.uint8)).save(buf, "PNG")
    return buf.getvalue()


def png_header(width: int, height: int) -> bytes:
    """A PNG whose header claims width × height pixels, with one tiny compressed row: a decompression bomb's
    first bytes."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(b"\0" * 64))
        + chunk(b"IEND", b"")
    )


def wait(client, job_id: str, timeout: float = 120) -> dict:
    """Poll a job of an in-process app (`TestClient`) until it ends; its last status."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        st_ = client.get(f"/api/jobs/{job_id}").json()
        if st_["state"] in ("done", "failed", "cancelled"):
            return st_
        time.sleep(0.05)
    raise AssertionError("job did not finish")
