"""`selfplay serve` over real sockets: clients that hang up mid-request or mid-think leave the server working.

The app runs in uvicorn (`server.serving`, a background thread); raw sockets send half a request, or a whole one
and hang up before the agent has answered. Afterwards the same session and a new one must answer normally, the
session's state must be whole (the agent's turn played once or not at all), and nothing may reach the server's
log as an error (an exception escaping the app is logged by uvicorn as "Exception in ASGI application").
"""

from __future__ import annotations

import json
import logging
import socket
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pytest

server = pytest.importorskip("selfplay.web.server", reason="the web extra is not installed")
pytest.importorskip("uvicorn", reason="the web extra (uvicorn) is not installed")

THINKER = "mcts:sims=3000"  # about a second a move in checkers: long enough to hang up while it thinks


class Errors(logging.Handler):
    """Keeps every record at ERROR or above."""

    def __init__(self) -> None:
        super().__init__(level=logging.ERROR)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


@contextmanager
def served(tmp_path) -> Iterator[tuple[str, Errors]]:
    """The app on a free port (no database) and the errors it logs (uvicorn's loggers do not propagate)."""
    errors = Errors()
    saves = tmp_path / "saves"
    saves.mkdir()
    with server.serving(None, saves) as url:
        loggers = [logging.getLogger("uvicorn"), logging.getLogger()]  # uvicorn.error; selfplay.web via the root
        for logger in loggers:
            logger.addHandler(errors)
        try:
            yield url, errors
        finally:
            for logger in loggers:
                logger.removeHandler(errors)


def call(url: str, method: str = "GET", body: dict[str, Any] | None = None) -> tuple[int, dict[str, Any]]:
    """(status, JSON answer) of one request; a 30 s timeout, so a lock never released fails instead of hanging."""
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(url, data=data, method=method, headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(request, timeout=30) as answer:
            return answer.status, json.loads(answer.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def raw(url: str, head: str, body: bytes = b"") -> socket.socket:
    """A socket to the server that has sent `head` (CRLF line ends added) and `body`."""
    host, port = url.removeprefix("http://").split(":")
    sock = socket.create_connection((host, int(port)), timeout=5)
    sock.sendall(head.replace("\n", "\r\n").encode() + body)
    return sock


def test_hanging_up_mid_request_and_mid_think_leaves_the_server_and_the_session_working(tmp_path):
    with served(tmp_path) as (url, errors):
        status, start = call(f"{url}/api/sessions", "POST", {"game": "checkers", "opponent": THINKER, "you": "second",
                                                              "seed": 1})  # fmt: skip
        assert status == 200 and start["phase"] == "agent"
        sid = start["id"]

        # (a) Headers promising 500 bytes, a few sent, then the client is gone: to a move and to a new session.
        for path in (f"/api/sessions/{sid}/move", "/api/sessions"):
            head = f"POST {path} HTTP/1.1\nHost: x\nContent-Type: application/json\nContent-Length: 500\n\n"
            raw(url, head, b'{"actions": [').close()
        raw(url, f"POST /api/sessions/{sid}/move HTTP/1.1\nHost: x\nContent-Le").close()  # half the headers
        time.sleep(0.1)  # the server reads each to its end
        assert call(f"{url}/api/sessions/{sid}") == (200, start)  # nothing was played

        # (b) A whole advance, then the client hangs up while the agent thinks (no answer has come yet).
        sock = raw(url, f"POST /api/sessions/{sid}/advance HTTP/1.1\nHost: x\nContent-Length: 0\n\n")
        time.sleep(0.2)
        sock.setblocking(False)
        with pytest.raises(BlockingIOError):  # still thinking: the hang-up comes before the answer
            sock.recv(1)
        sock.close()

        # (c) The session answers once the think is over (its lock released) and is whole: the turn played once.
        status, after = call(f"{url}/api/sessions/{sid}")
        assert status == 200 and call(f"{url}/api/sessions/{sid}") == (200, after)
        played = [line for line in after["log"] if line.startswith(f"Black ({THINKER}) plays ")]
        if after["phase"] == "human":  # the advance was finished although nobody was left to hear it
            assert len(played) == 1 and after["last"]["text"] == played[0].split("  (")[0]
            status, moved = call(f"{url}/api/sessions/{sid}/move", "POST", {"actions": after["turns"][0]["actions"]})
            assert status == 200 and moved["phase"] == "agent"
        else:  # it never began: the agent is still to move, and an advance plays its turn
            assert after["phase"] == "agent" and not played
            status, moved = call(f"{url}/api/sessions/{sid}/advance", "POST", {})
            assert status == 200 and moved["phase"] == "human"
        status, other = call(f"{url}/api/sessions", "POST", {"game": "tictactoe", "opponent": "minimax"})
        assert status == 200 and call(f"{url}/api/sessions/{other['id']}/move", "POST", {"actions": [4]})[0] == 200
    assert [r.getMessage() for r in errors.records] == []
