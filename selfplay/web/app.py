"""The web app of `selfplay serve` (Starlette): the page, the play/watch sessions and the arena browser's API.

Routes and JSON shapes are docs/web.md's. Endpoints parse the request here and run the work (agents' thinking,
SQL, analysis) in Starlette's thread pool; each session has its own lock, so two tabs never step on one game and
one slow agent blocks only its own session. Every error is `{"error": "one line"}` with 400 (a bad request),
404 (no such thing) or 409 (not now); anything unexpected is a 500 with one line, never a traceback.
"""

from __future__ import annotations

import importlib.util
import json
import logging
import secrets
import threading
import tomllib
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import games
from selfplay.analysis.core import check_evaluates
from selfplay.analysis.runner import make_analysis_agent
from selfplay.play import DEFAULT_OPPONENTS
from selfplay.web import arena
from selfplay.web.jobs import JobTable
from selfplay.web.session import SessionInputError, SessionStateError, WebSession, first_line

if TYPE_CHECKING:  # the web extra: imported when the app is made, so other commands start without it
    from starlette.applications import Starlette
    from starlette.requests import Request
    from starlette.responses import JSONResponse, Response

WEB_EXTRA_MISSING = "selfplay serve needs the web extra: pip install 'selfplay[web]'"

log = logging.getLogger("selfplay.web")
STATIC = Path(__file__).resolve().parent / "static"
MAX_SESSIONS = 100  # games kept in memory; the least recently used is dropped (and its agents closed)
MAX_BODY = 64 * 1024  # bytes of a request's JSON body

# The games offered on the Play tab (any other spec may be typed).
GAME_CHOICES = (
    ("tictactoe", "Tic-tac-toe"),
    ("checkers", "Checkers (8x8, English draughts)"),
    ("backgammon", "Backgammon (cubeless, one game)"),
    ("backgammon,cube=money", "Backgammon, money play (doubling cube)"),
    ("backgammon,match=7", "Backgammon, 7-point match"),
)
# The shipped agents beside models/MANIFEST.toml's networks, with what they are (strongest first per game).
BUILTIN_AGENTS: dict[str, tuple[tuple[str, str], ...]] = {
    "tictactoe": (
        ("minimax", "perfect play (exhaustive search)"),
        ("mcts:sims=400", "Monte Carlo tree search, 400 simulations a move"),
        ("random", "uniformly random legal moves"),
    ),
    "checkers": (
        ("alphabeta:depth=8", "alpha-beta search 8 plies deep (slower)"),
        ("alphabeta:depth=6", "alpha-beta search 6 plies deep"),
        ("alphabeta:depth=2", "alpha-beta search 2 plies deep (a beginner)"),
        ("mcts:sims=400", "Monte Carlo tree search, 400 simulations a move"),
        ("random", "uniformly random legal moves"),
    ),
    "backgammon": (
        ("gnubg:level=world-class", "GNU Backgammon at World Class: 2-ply, cubeful (where gnubg is installed)"),
        ("gnubg:ply=0", "GNU Backgammon's 0-ply network (where gnubg is installed)"),
        ("pubeval", "Tesauro's pubeval, the classic linear benchmark"),
        ("random", "uniformly random legal moves"),
    ),
}


def shipped_agents() -> dict[str, list[dict[str, str]]]:
    """{game: [{"spec", "strength"}, ...]}: the default opponent first, then the shipped networks, then the rest."""
    out: dict[str, list[dict[str, str]]] = {}
    manifest = Path(__file__).resolve().parents[2] / "models" / "MANIFEST.toml"
    networks: list[tuple[str, str, str]] = []
    if manifest.is_file():  # a source checkout; a spec naming models/FILE works from its root
        try:
            for entry in tomllib.loads(manifest.read_text()).values():
                path = entry.get("path", "")
                if entry.get("agent") and (entry["agent"] == "td:builtin" or Path(path).is_file()):
                    networks.append((entry["game"], entry["agent"], entry.get("strength", "").split(";")[0][:160]))
        except (OSError, tomllib.TOMLDecodeError, AttributeError, KeyError):
            networks = []
    if not any(spec == "td:builtin" for _, spec, _ in networks):
        networks.append(("backgammon", "td:builtin", "the shipped TD network (where installed)"))
    for name in games.names():
        rows = [(spec, text) for game, spec, text in networks if game == name]
        rows += list(BUILTIN_AGENTS.get(name, (("random", "uniformly random legal moves"),)))
        default = next((s for s in DEFAULT_OPPONENTS.get(name, ()) if any(r[0] == s for r in rows)), None)
        rows.sort(key=lambda r: r[0] != default)  # the default opponent first, the rest as listed
        seen: set[str] = set()
        out[name] = [{"spec": s, "strength": t} for s, t in rows if not (s in seen or seen.add(s))]
    return out


class ApiError(Exception):
    """An error answer: its HTTP status and one line."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


class Sessions:
    """The games in memory: at most `cap`, the least recently used dropped; each with its own lock."""

    def __init__(self, cap: int = MAX_SESSIONS) -> None:
        self.cap = cap
        self._items: OrderedDict[str, tuple[WebSession, threading.Lock]] = OrderedDict()
        self._lock = threading.Lock()

    def add(self, session: WebSession) -> None:
        """Keep `session`, dropping (and closing) the least recently used beyond the cap."""
        dropped = []
        with self._lock:
            self._items[session.id] = (session, threading.Lock())
            while len(self._items) > self.cap:
                dropped.append(self._items.popitem(last=False)[1])
        for old, lock in dropped:
            with lock:
                old.close()

    def get(self, sid: str) -> tuple[WebSession, threading.Lock]:
        """The session and its lock; ApiError 404 if there is none of that id (never made, or dropped)."""
        with self._lock:
            found = self._items.get(sid)
            if found is None:
                raise ApiError(404, f"no session {sid[:40]!r}: it was never made or is gone (start a new game)")
            self._items.move_to_end(sid)
            return found

    def __len__(self) -> int:
        return len(self._items)


def web_extra_missing() -> str | None:
    """The one-line error when starlette or uvicorn is not installed, else None."""
    missing = [m for m in ("starlette", "uvicorn") if importlib.util.find_spec(m) is None]
    return f"{WEB_EXTRA_MISSING} ({' and '.join(missing)} missing)" if missing else None


def _error(status: int, message: str) -> JSONResponse:
    from starlette.responses import JSONResponse

    return JSONResponse({"error": message.splitlines()[0] if message else "error"}, status_code=status)


async def _body(request: Request) -> dict[str, Any]:
    """The request's JSON object ({} for an empty body); ApiError 400 for anything else, a client gone included."""
    from starlette.requests import ClientDisconnect

    try:
        raw = await request.body()
    except ClientDisconnect:
        # The client closed its connection before sending the whole body (a closed tab, a dropped network).
        # Nothing was done, and the answer goes nowhere (uvicorn drops it); left to escape, it would reach the
        # server's log as a traceback, "Exception in ASGI application", for a client's ordinary behaviour.
        raise ApiError(400, "the client closed the connection before its request's body was complete") from None
    if len(raw) > MAX_BODY:
        raise ApiError(400, f"request body over {MAX_BODY} bytes")
    if not raw.strip():
        return {}
    try:
        data = json.loads(raw)
    except (ValueError, UnicodeDecodeError) as e:
        raise ApiError(400, f"the body is not JSON: {first_line(e)}") from None
    if not isinstance(data, dict):
        raise ApiError(400, 'the body must be a JSON object, e.g. {"actions": [4]}')
    return data


async def _answer(work: Callable[[], Any]) -> Response:
    """Run `work` in the thread pool; its dict becomes JSON, a Response goes as it is, errors become one line."""
    from starlette.concurrency import run_in_threadpool
    from starlette.responses import JSONResponse, Response

    try:
        result = await run_in_threadpool(work)
    except ApiError as e:
        return _error(e.status, str(e))
    except SessionInputError as e:
        return _error(400, first_line(e))
    except SessionStateError as e:
        return _error(409, first_line(e))
    except arena.NotFound as e:
        return _error(404, first_line(e))
    except Exception as e:  # a bug or a broken agent: one line to the client, the traceback to the server's log
        log.exception("internal error")
        return _error(500, f"internal error: {first_line(e)}")
    return result if isinstance(result, Response) else JSONResponse(result)


def _text(data: dict[str, Any], key: str, default: str | None = None) -> str | None:
    """`data[key]` as a string (or None / `default` when absent or null); ApiError 400 for another type."""
    value = data.get(key, default)
    if value is not None and not isinstance(value, str):
        raise ApiError(400, f"{key} must be a string, not {json.dumps(value)[:40]}")
    return value


def _game_id(text: str) -> int:
    """A stored game's id from the path; ApiError 400 unless a positive whole number."""
    if not text.isdigit() or not 0 < int(text) < 2**63:
        raise ApiError(400, f"game id must be a positive whole number, not {text[:40]!r}")
    return int(text)


def create_app(db: Path | None, saves: Path, max_sessions: int = MAX_SESSIONS) -> Starlette:
    """The app: the page and static files, sessions kept in memory, the arena database `db` (read-only) if given,
    records saved into the folder `saves` only."""
    missing = web_extra_missing()
    if missing is not None:
        raise RuntimeError(missing)
    from starlette.applications import Starlette
    from starlette.exceptions import HTTPException
    from starlette.responses import FileResponse, HTMLResponse, JSONResponse, PlainTextResponse, Response
    from starlette.routing import Mount, Route
    from starlette.staticfiles import StaticFiles

    db = None if db is None else Path(db)
    saves = Path(saves)
    sessions = Sessions(max_sessions)
    jobs = JobTable()
    agents = shipped_agents()

    def page(request: Request) -> Response:
        index = STATIC / "index.html"
        if index.is_file():
            return FileResponse(index)
        return HTMLResponse("<!doctype html><title>selfplay</title><p>selfplay serve: the page is not installed")

    async def meta(request: Request) -> Response:
        return JSONResponse({"games": [{"spec": s, "label": label} for s, label in GAME_CHOICES],
                             "agents": agents, "db": None if db is None else db.name})  # fmt: skip

    async def new_session(request: Request) -> Response:
        try:
            data = await _body(request)
            game = _text(data, "game")
            if not game:
                raise ApiError(400, "game is required: a game spec such as tictactoe or backgammon,cube=money")
            seed = data.get("seed")
            if seed is not None and (type(seed) is not int or not 0 <= seed < 2**63):
                raise ApiError(400, f"seed must be a whole number from 0, or null; not {json.dumps(seed)[:40]}")
            watch = data.get("watch")
            if watch is not None and (not isinstance(watch, list) or not all(isinstance(w, str) for w in watch)):
                raise ApiError(400, 'watch takes two agent specs: ["minimax", "random"]')
            opponent, you = _text(data, "opponent"), _text(data, "you", "first")
            hint, start = _text(data, "hint_agent"), _text(data, "start")
        except ApiError as e:
            return _error(e.status, str(e))

        def make() -> dict[str, Any]:
            session = WebSession.create(secrets.token_urlsafe(16), game, opponent or None, you or "first", seed,
                                        hint or None, watch, start or None)  # fmt: skip
            sessions.add(session)
            return session.to_json()

        return await _answer(make)

    def _locked(sid: str, action: Callable[[WebSession], Any]) -> Callable[[], Any]:
        """The work of one request on session `sid`, under its lock."""

        def work() -> Any:
            session, lock = sessions.get(sid)
            with lock:
                return action(session)

        return work

    async def get_session(request: Request) -> Response:
        return await _answer(_locked(request.path_params["sid"], lambda s: s.to_json()))

    async def act(request: Request) -> Response:
        sid, verb = request.path_params["sid"], request.path_params["verb"]
        try:
            data = await _body(request)
        except ApiError as e:
            return _error(e.status, str(e))

        def run(s: WebSession) -> Any:
            if verb == "move":
                if "actions" not in data:
                    raise ApiError(400, 'move takes {"actions": [int, ...]}: a whole legal turn or a cube action')
                s.move(data["actions"])
            elif verb == "advance":
                s.advance()
            elif verb == "undo":
                s.undo()
            elif verb == "resign":
                s.resign(data.get("kind", "single"))
            elif verb == "hint":
                return s.hint()
            elif verb == "save":
                replace = data.get("replace", False)
                if not isinstance(replace, bool):
                    raise ApiError(400, "replace must be true or false")
                return {"saved": s.save(saves, data.get("name"), replace)}
            else:
                raise ApiError(404, f"no action {verb[:40]!r}: move, advance, undo, resign, hint or save")
            return s.to_json()

        return await _answer(_locked(sid, run))

    async def record(request: Request) -> Response:
        def text(s: WebSession) -> Response:
            headers = {"Content-Disposition": f'attachment; filename="{s.record_name()}"'}
            return PlainTextResponse(s.record_text(), headers=headers)

        return await _answer(_locked(request.path_params["sid"], text))

    async def ratings(request: Request) -> Response:
        game = request.query_params.get("game") or None
        return await _answer(lambda: arena.ratings_json(db, game))

    async def plot(request: Request) -> Response:
        game = request.query_params.get("game") or None
        return await _answer(lambda: Response(arena.plot_png(db, game), media_type="image/png"))

    async def stored_games(request: Request) -> Response:
        params = dict(request.query_params)
        return await _answer(lambda: arena.games_page(db, params))

    async def stored_game(request: Request) -> Response:
        return await _answer(lambda: arena.replay_json(db, _game_id(request.path_params["gid"])))

    async def analysis(request: Request) -> Response:
        try:
            data = await _body(request)
            agent = _text(data, "agent")
        except ApiError as e:
            return _error(e.status, str(e))

        def start() -> dict[str, Any]:
            gid = _game_id(request.path_params["gid"])
            if agent is not None:
                check_analysis_agent(db, gid, agent)
            job = jobs.start(("analysis", gid, agent), arena.analysis_work(db, gid, agent))
            return {"job": job.id}

        return await _answer(start)

    async def job(request: Request) -> Response:
        def get() -> dict[str, Any]:
            found = jobs.get(request.path_params["jid"])
            if found is None:
                raise ApiError(404, "no such job (it finished long ago or was never started)")
            return found.to_json()

        return await _answer(get)

    async def not_found(request: Request, exc: Exception) -> Response:
        status = getattr(exc, "status_code", 404)
        what = {404: "no such page or API route", 405: "method not allowed"}.get(status, "bad request")
        return _error(status, f"{what}: {request.method} {request.url.path[:80]}")

    async def internal(request: Request, exc: Exception) -> Response:
        return _error(500, f"internal error: {first_line(exc)}")

    routes = [
        Route("/", page),
        Route("/api/meta", meta),
        Route("/api/sessions", new_session, methods=["POST"]),
        Route("/api/sessions/{sid}", get_session),
        Route("/api/sessions/{sid}/record", record),
        Route("/api/sessions/{sid}/{verb}", act, methods=["POST"]),
        Route("/api/arena/ratings", ratings),
        Route("/api/arena/plot.png", plot),
        Route("/api/arena/games", stored_games),
        Route("/api/arena/games/{gid}", stored_game),
        Route("/api/arena/games/{gid}/analysis", analysis, methods=["POST"]),
        Route("/api/jobs/{jid}", job),
        Mount("/static", StaticFiles(directory=STATIC, check_dir=False), name="static"),
    ]
    app = Starlette(routes=routes, exception_handlers={HTTPException: not_found, Exception: internal})
    app.state.sessions = sessions
    app.state.jobs = jobs
    return app


def check_analysis_agent(db: Path | None, game_id: int, spec: str) -> None:
    """SessionInputError unless `spec` makes an agent for the stored game's game (made and closed at once)."""
    record = arena.stored(db, game_id)
    try:
        agent = make_analysis_agent(record.game, spec)
    except (ValueError, OSError, RuntimeError, ImportError) as e:
        raise SessionInputError(f"agent: {first_line(e)}") from None
    try:
        check_evaluates(agent)  # an agent that gives no values cannot score moves
    except ValueError as e:
        raise SessionInputError(f"agent: {first_line(e)}") from None
    finally:
        agent.close()
