"""Run the web app with uvicorn (`selfplay serve`): checks first (database, save folder, port), then serve."""

from __future__ import annotations

import errno
import ipaddress
import socket
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from selfplay.arena.store import Store
from selfplay.web.app import create_app, web_extra_missing


def is_loopback(host: str) -> bool:
    """Whether `host` is a loopback address or name (127.0.0.0/8, ::1, localhost)."""
    if host.lower() in ("localhost", "localhost.localdomain"):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_db(db: Path) -> None:
    """ValueError with the store's own one line unless `db` is a readable arena database (opened read-only)."""
    Store(db, readonly=True).close()  # StoreError is a ValueError


def check_saves(saves: Path) -> None:
    """ValueError unless `saves` is an existing folder."""
    if not saves.is_dir():
        raise ValueError(f"--saves {saves}: no such folder (give an existing folder for saved games)")


def bind(host: str, port: int) -> socket.socket:
    """A listening socket on host:port (handed to uvicorn); ValueError with one line when it is taken or unusable."""
    try:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        # IPPROTO_TCP, not 0: asyncio sets TCP_NODELAY only on sockets whose proto says TCP; without it every
        # reply after the first on a keep-alive connection waits ~40 ms for the client's delayed ACK (Nagle).
        sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host.strip("[]"), port))
        sock.listen(128)
    except OSError as e:
        sock.close()
        if e.errno == errno.EADDRINUSE:
            raise ValueError(f"port {port} on {host} is in use; give another with --port") from None
        raise ValueError(f"cannot listen on {host}:{port}: {e.strerror or e}") from None
    return sock


def prepare(db: Path | None, saves: Path, host: str, port: int) -> tuple[Any, socket.socket]:
    """(the uvicorn module, a listening socket) once the web extra, the database and the saves folder check out."""
    missing = web_extra_missing()
    if missing is not None:
        raise RuntimeError(missing)
    import uvicorn  # the web extra, found above

    if db is not None:
        check_db(db)
    check_saves(saves)
    return uvicorn, bind(host, port)


def serve(db: Path | None, saves: Path, host: str, port: int) -> int:
    """Check everything, print the URL, and serve until Ctrl-C; 0 on a normal stop."""
    uvicorn, sock = prepare(db, saves, host, port)
    shown = f"[{host}]" if ":" in host else host
    if not is_loopback(host):
        print(f"selfplay serve: warning: listening on {host}: anyone who can reach it can play and read the arena database",
              file=sys.stderr)  # fmt: skip
    app = create_app(db=db, saves=saves)
    print(f"selfplay serve: http://{shown}:{sock.getsockname()[1]}/ (Ctrl-C to stop)", flush=True)
    config = uvicorn.Config(app, log_level="warning", access_log=False)
    server = uvicorn.Server(config)
    try:
        server.run(sockets=[sock])
    except KeyboardInterrupt:  # uvicorn stops cleanly on Ctrl-C, then passes the signal on
        pass
    finally:
        sock.close()
    print("selfplay serve: stopped")
    return 0


@contextmanager
def serving(db: Path | None, saves: Path, host: str = "127.0.0.1", port: int = 0) -> Iterator[str]:
    """Serve the app from a background thread while the block runs (tests, notebooks, screenshots); yields its URL.

    Port 0 takes a free one. The same checks as `serve`; the thread stops when the block ends.
    """
    uvicorn, sock = prepare(db, saves, host, port)
    server = uvicorn.Server(uvicorn.Config(create_app(db=db, saves=saves), log_level="warning", access_log=False))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            sock.close()
            raise RuntimeError("the web app did not start within 30 s")
        time.sleep(0.02)
    try:
        yield f"http://{host}:{sock.getsockname()[1]}"
    finally:
        server.should_exit = True
        thread.join(10)
        sock.close()
