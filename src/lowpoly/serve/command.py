"""The `lowpoly serve` subcommand (registered by `lowpoly.cli`)."""

from __future__ import annotations

import argparse
import socket

from ..errors import InputError

EPILOG = """\
examples:
  lowpoly serve                      # then open http://127.0.0.1:8000/
  lowpoly serve --port 8080
  lowpoly serve --host 0.0.0.0       # reachable from other machines: only on a network you trust
"""


def add_parser(sub) -> None:
    p = sub.add_parser(
        "serve",
        help="a web app for making low-poly art interactively (in your browser)",
        description="Serve the lowpoly web app: drop a photo, move the faces slider, paint detail, pick a "
        "palette, watch ALPS work and download SVG, PNG, JSON or fabrication files. Everything it needs "
        "ships with lowpoly (no network).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)"
    )
    p.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="jobs running at once (default: 2 per pair of CPU cores)",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no request log")
    p.set_defaults(func=run)


def run(args) -> int:
    try:
        import fastapi  # noqa: F401
        import uvicorn  # noqa: F401
    except ImportError:
        raise InputError("lowpoly serve needs FastAPI and uvicorn: pip install 'lowpoly[web]'") from None
    from . import Limits, serve

    if not 1 <= args.port <= 65535:
        raise InputError(f"--port must be from 1 to 65535, got {args.port}")
    if args.workers is not None and not 1 <= args.workers <= 64:
        raise InputError(f"--workers must be from 1 to 64, got {args.workers}")
    try:
        family = socket.AF_INET6 if ":" in args.host else socket.AF_INET
        with socket.socket(family, socket.SOCK_STREAM) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind((args.host, args.port))
    except OSError as e:
        raise InputError(
            f"cannot listen on {args.host}:{args.port} ({e.strerror}): try another --port"
        ) from None
    limits = Limits() if args.workers is None else Limits(workers=args.workers)
    try:
        serve(args.host, args.port, limits, quiet=args.quiet)
    except KeyboardInterrupt:
        pass
    return 0
