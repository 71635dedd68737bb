"""A bounded loopback load test of `lowpoly serve` (127.0.0.1 only, a fixed number of clients, stops by
itself), and requests cut off mid-upload against the real server."""

from __future__ import annotations

import socket
import threading
import time
from collections import Counter

import pytest

pytest.importorskip("fastapi")
import httpx  # noqa: E402

from tests.serve_helpers import peak_rss_mb, photo_png, running_server  # noqa: E402

CLIENTS = 50


@pytest.fixture(scope="module")
def server():
    with running_server(warm=False) as (base, proc):  # the warm-up (torch, kernels) runs during the test
        yield base, proc


def one_client(base: str, png: bytes, out: list, i: int) -> None:
    """Upload, rank, ask for a thinning mesh; record every answer's status (and whether it said why)."""
    answers = []
    with httpx.Client(base_url=base, timeout=120) as c:

        def ask(method, url, **kw):
            r = c.request(method, url, **kw)
            said = r.headers.get("content-type", "").startswith("application/json") and (
                r.status_code < 400 or bool(r.json().get("error"))
            )
            answers.append((r.status_code, said))
            return r

        try:
            r = ask("POST", "/api/photos", files={"file": (f"client{i}.png", png, "image/png")})
            if r.status_code != 200:
                return
            pid = r.json()["photo"]
            r = ask("POST", f"/api/photos/{pid}/rank", data={"superpixels": "300"})
            if r.status_code != 202:
                return
            job = r.json()["job"]
            t0 = time.monotonic()
            while time.monotonic() - t0 < 110:
                st = c.get(f"/api/jobs/{job}").json()
                if st["state"] != "queued" and st["state"] != "running":
                    break
                time.sleep(0.2)
            ask("GET", f"/api/jobs/{job}/mesh", params={"faces": 150, "palette": "borkfest"})
        except httpx.TransportError as e:  # no answer at all: a failure of the server
            answers.append((f"no answer: {type(e).__name__}", False))
        finally:
            out[i] = answers


def run_clients(base: str, png: bytes, n: int = CLIENTS, timeout: float = 180):
    """`n` clients at once; (each client's answers or None if it did not finish, answers, status counts,
    clients that got a mesh, wall seconds)."""
    results: list = [None] * n
    threads = [threading.Thread(target=one_client, args=(base, png, results, i)) for i in range(n)]
    t0 = time.monotonic()
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout)
    wall = time.monotonic() - t0
    answers = [a for r in results if r for a in r]
    meshes = sum(1 for r in results if r and r[-1][0] == 200 and len(r) == 3)
    return results, answers, Counter(code for code, _ in answers), meshes, wall


def test_fifty_concurrent_clients_are_all_answered(server):
    base, proc = server
    png = photo_png(128)
    results, answers, codes, meshes, wall = run_clients(base, png)
    assert all(r is not None for r in results), "a client did not finish"
    peak = peak_rss_mb(proc.pid)
    print(
        f"{CLIENTS} clients, {len(answers)} requests in {wall:.1f} s: {dict(codes)}; {meshes} got a mesh; "
        f"server peak RSS {peak:.0f} MiB"
    )
    assert set(codes) <= {200, 202, 429, 503}, codes
    assert all(said for _, said in answers), "a refusal without a message"
    assert meshes >= 2
    assert peak < 2048
    # still serving afterwards: the whole path once more
    with httpx.Client(base_url=base, timeout=60) as c:
        assert c.get("/").status_code == 200
        pid = c.post("/api/photos", files={"file": ("after.png", png, "image/png")}).json()["photo"]
        job = c.post(f"/api/photos/{pid}/rank", data={"superpixels": "300"}).json()["job"]
        while c.get(f"/api/jobs/{job}").json()["state"] in ("queued", "running"):
            time.sleep(0.2)
        assert c.get(f"/api/jobs/{job}/mesh", params={"faces": 99}).json()["faces"] == 99


def test_upload_cut_off_mid_body_leaves_the_server_serving(server):
    base, _ = server
    port = int(base.rsplit(":", 1)[1])
    for declared in (200_000, 100 * 1024 * 1024):  # a normal upload and one over the size limit
        with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
            s.sendall(
                b"POST /api/photos HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                b"Content-Type: multipart/form-data; boundary=xx\r\n"
                + f"Content-Length: {declared}\r\n\r\n".encode()
                + b'--xx\r\nContent-Disposition: form-data; name="file"; filename="a.png"\r\n\r\n\x89PNG\r\n'
            )
            if declared > 1024 * 1024 * 50:  # over the limit: refused from the header, before the body
                assert b" 413 " in s.recv(4096).split(b"\r\n")[0]
        # the client hung up mid-body
    time.sleep(0.5)
    assert httpx.get(f"{base}/api/info", timeout=10).status_code == 200
