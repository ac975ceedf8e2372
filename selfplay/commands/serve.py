"""`selfplay serve`: the board in the browser (play, watch, the arena browser); docs/web.md."""

from __future__ import annotations

import argparse
from pathlib import Path

from games.agent import Number
from selfplay.web.server import serve


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `serve` sub-command."""
    p = sub.add_parser("serve", help="a local web app: play or watch any agent, browse and analyse an arena database")
    p.add_argument("--db", default=None, help="arena database to browse (opened read-only; default none)")
    p.add_argument("--saves", default=".", help="folder saved games are written to (default: the current folder)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=Number(int, low=0, high=65535).flag(), default=8000, help="port (default 8000)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Serve until Ctrl-C."""
    return serve(None if args.db is None else Path(args.db), Path(args.saves), args.host, args.port)
