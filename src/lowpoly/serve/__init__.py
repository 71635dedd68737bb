"""`lowpoly serve`: a web app for making low-poly art interactively (FastAPI + uvicorn, one page, no CDN).

The page and its script ship in ``static/``; the API (`lowpoly.serve.app`) calls the same functions as the
CLI (`lowpoly.serve.work`); uploads are checked before decoding (`lowpoly.serve.uploads`); long work runs in
a bounded queue (`lowpoly.serve.jobs`) under the limits of `lowpoly.serve.limits`.
"""

from __future__ import annotations

import ipaddress
import sys

from .limits import Limits

LOOPBACK_NAMES = ["127.0.0.1", "localhost", "::1", "[::1]"]


def create_app(limits: Limits | None = None, hosts: list[str] | None = None):
    """The FastAPI app (see `lowpoly.serve.app`)."""
    from .app import create_app as _create

    return _create(limits, hosts)


def is_loopback(host: str) -> bool:
    """True for 127.0.0.1, ::1 and localhost."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def serve(
    host: str = "127.0.0.1", port: int = 8000, limits: Limits | None = None, quiet: bool = False
) -> None:
    """Run the web app until interrupted (binds the loopback interface unless told otherwise)."""
    import uvicorn

    if not is_loopback(host):
        print(
            f"lowpoly serve: listening on {host}: anyone who can reach this machine can use it",
            file=sys.stderr,
        )
    print(
        f"lowpoly serve: open http://{'127.0.0.1' if host in ('0.0.0.0', '::') else host}:{port}/ "
        "(Ctrl+C stops)",
        file=sys.stderr,
    )
    hosts = LOOPBACK_NAMES if is_loopback(host) else None
    uvicorn.run(create_app(limits, hosts), host=host, port=port, log_level="warning" if quiet else "info")


__all__ = ["LOOPBACK_NAMES", "Limits", "create_app", "serve", "is_loopback"]
