"""`selfplay bench web`: the web app's speed (issue 46) over real HTTP: move latency and the arena browser's paging.

Run as in docs/results/web.md:

    selfplay bench web --games 100000 --db runs/web-bench.sqlite

- **Moves**: the app served by `selfplay.web.server.serving` (uvicorn in a background thread), one keep-alive
  connection of `http.client`, as a browser tab holds one. Every session has opponent "human", so no agent thinks
  and the time is the server's own work (the turn listing, board view, JSON) plus the transport. Per game, the wall
  time of `--moves` POST /api/sessions/ID/move (random legal turns and cube actions), median, 95th percentile and
  max; beside it the same work in-process (`WebSession.move` + `to_json` + `json.dumps`, no HTTP), so what the
  transport adds shows. Two backgammon 1-1 positions with thousands of legal move orders are timed where their cost
  falls: the answer that lists their turns (opening a session there) and the move played from them; `--profile`
  times the parts of that answer alone (the listing, the move texts, JSON; the full walk of every order beside them) and prints its cProfile.
- **Paging**: a store of `--games` tic-tac-toe games (synthetic but valid: a few thousand distinct random games,
  stored under different seeds and agent pairs; built once and kept at `--db`), then GET /api/arena/games (first,
  middle and last page, the agent, result and length filters) and /api/arena/ratings, each the median of
  `--repeats`, and the peak RSS growth of the process while the paged requests run (the server is this process).
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import http.client
import io
import json
import math
import pstats
import random
import resource
import statistics
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any
from urllib.parse import urlencode, urlparse

from tqdm import tqdm

import games
from games.spec import GameSpec
from selfplay.arena.match import GameRecord
from selfplay.arena.store import Store
from selfplay.web.server import serving  # uvicorn is imported when it serves: RuntimeError's one line if missing
from selfplay.web.session import WebSession, board_view, turn_listing

MOVE_GAMES = ("tictactoe", "checkers", "backgammon", "backgammon,cube=money")
# Backgammon 1-1 positions with many legal move orders (X = player 0 on roll). The first is the position with the
# most orders met in 1,102 random-vs-random games (seed 0); the second is built to be extreme: 15 blots in a row.
MANY_ORDERS = (
    ("backgammon 1-1, most orders in random play", "fxYgYSCmhWSFEQ X 11"),
    ("backgammon 1-1, 15 blots (extreme)", "//4AAACoqqqqAA X 11"),
)
AGENTS = ("random", "minimax", "mcts:sims=25", "mcts:sims=100", "mcts:sims=400")  # labels of the synthetic games
DISTINCT = 4000  # distinct random games; the store holds each under several seeds and pairs
TARGET_MS = 100.0  # issue 46: a move answered in <= 100 ms plus the agent's own thinking


@dataclass
class Timing:
    """One row of the table: a request's wall times in milliseconds."""

    name: str
    n: int
    median_ms: float
    p95_ms: float
    max_ms: float
    inprocess_ms: float | None = None  # the same work without HTTP (median), where measured
    note: str = ""


def summary(name: str, seconds: list[float], inprocess: list[float] | None = None, note: str = "") -> Timing:
    """A Timing of wall times in seconds (the 95th percentile by nearest rank)."""
    ms = sorted(1000 * s for s in seconds)
    p95 = ms[min(len(ms) - 1, math.ceil(0.95 * len(ms)) - 1)]
    inner = None if not inprocess else 1000 * statistics.median(inprocess)
    return Timing(name, len(ms), statistics.median(ms), p95, ms[-1], inner, note)


class Client:
    """JSON over one keep-alive HTTP/1.1 connection; each call returns (status, answer, wall seconds)."""

    def __init__(self, url: str) -> None:
        u = urlparse(url)
        self.conn = http.client.HTTPConnection(u.hostname or "127.0.0.1", u.port, timeout=120)

    def call(self, method: str, path: str, body: dict[str, Any] | None = None) -> tuple[int, Any, float]:
        """One request; the time is from sending to the last byte of the answer (the client's parse left out)."""
        data = None if body is None else json.dumps(body).encode()
        headers = {} if data is None else {"Content-Type": "application/json"}
        for attempt in (0, 1):
            t0 = time.perf_counter()
            try:
                self.conn.request(method, path, data, headers)
                response = self.conn.getresponse()
                raw = response.read()
                break
            except (BrokenPipeError, ConnectionResetError, http.client.RemoteDisconnected):
                # uvicorn closes a connection idle for 5 s; a browser opens a new one, and so do we (timed anew)
                self.conn.close()
                if attempt:
                    raise
        wall = time.perf_counter() - t0
        kind = response.getheader("Content-Type", "")
        return response.status, json.loads(raw) if "json" in kind else raw, wall

    def ok(self, method: str, path: str, body: dict[str, Any] | None = None) -> tuple[Any, float]:
        """`call`, raising RuntimeError with the server's line unless the answer is 200."""
        status, answer, wall = self.call(method, path, body)
        if status != 200:
            error = answer.get("error") if isinstance(answer, dict) else answer[:200]
            raise RuntimeError(f"{method} {path}: HTTP {status}: {error}")
        return answer, wall

    def close(self) -> None:
        """Close the connection."""
        self.conn.close()


def choose(session: dict[str, Any], rng: random.Random) -> list[int]:
    """A random legal answer of the session's human: one of its turns, or one of its cube actions."""
    if session["cube_actions"]:
        return [rng.choice(session["cube_actions"])["action"]]
    return list(rng.choice(session["turns"])["actions"])


def http_moves(client: Client, game: str, n: int, seed: int, bar: tqdm) -> list[float]:
    """Wall seconds of `n` human moves over HTTP in `game` (human vs human), new sessions as games end."""
    rng, out, k = random.Random(seed), [], 0
    while len(out) < n:
        session, _ = client.ok("POST", "/api/sessions", {"game": game, "opponent": "human", "seed": seed + k})
        k += 1
        while session["phase"] == "human" and len(out) < n:
            session, wall = client.ok("POST", f"/api/sessions/{session['id']}/move", {"actions": choose(session, rng)})
            out.append(wall)
            bar.update()
    return out


def inprocess_moves(game: str, n: int, seed: int) -> list[float]:
    """The same moves as `http_moves` (same seeds, same choices) without HTTP: move + to_json + json.dumps."""

    rng, out, k = random.Random(seed), [], 0
    while len(out) < n:
        ws = WebSession.create(f"bench{k}", game, opponent="human", seed=seed + k)
        k += 1
        session = ws.to_json()
        while session["phase"] == "human" and len(out) < n:
            t0 = time.perf_counter()
            ws.move(choose(session, rng))
            session = ws.to_json()
            json.dumps(session)
            out.append(time.perf_counter() - t0)
        ws.close()
    return out


def many_orders(client: Client, start: str, repeats: int) -> tuple[list[float], list[float], list[float], int, int]:
    """(open seconds, move seconds, in-process open seconds, legal orders, listed turns) of a session at `start`."""

    opened, moved, inner = [], [], []
    rng = random.Random(0)
    orders = listed = 0
    for r in range(repeats):
        body = {"game": "backgammon", "opponent": "human", "seed": r, "start": start}
        session, wall = client.ok("POST", "/api/sessions", body)
        opened.append(wall)
        listed = len(session["turns"])
        _, wall = client.ok("POST", f"/api/sessions/{session['id']}/move", {"actions": choose(session, rng)})
        moved.append(wall)
        t0 = time.perf_counter()
        ws = WebSession.create(f"big{r}", "backgammon", opponent="human", seed=r, start=start)
        json.dumps(ws.to_json())
        inner.append(time.perf_counter() - t0)
        orders = len(ws.legal_turns())
        ws.close()
    return opened, moved, inner, orders, listed


def breakdown(start: str, repeats: int = 5) -> dict[str, float]:
    """Milliseconds (median of `repeats`) of the parts of answering a session at `start`, each timed alone on a
    fresh position (a state caches its legal moves, so a reused one would time nothing)."""

    game = games.make("backgammon")
    listed = turn_listing(game, game.parse_position(start))[1]
    answer = WebSession.create("parts", "backgammon", opponent="human", seed=0, start=start).to_json()
    size = len(json.dumps(answer)) / 1024

    def walk() -> None:
        games.turns(game.parse_position(start))

    def listing() -> None:
        turn_listing(game, game.parse_position(start))

    def texts() -> None:
        state = game.parse_position(start)
        for turn in listed:
            state.turn_to_string(turn["actions"])

    parts = {
        "the answer in-process (create + to_json + dumps)": lambda: json.dumps(
            WebSession.create("parts", "backgammon", opponent="human", seed=0, start=start).to_json()
        ),
        "  of it: turn_listing (all of the session's work)": listing,
        f"    of it: turn_to_string of the {len(listed)} plays": texts,
        "  (for comparison: the walk of every order, games.turns, which the listing no longer does)": walk,
        f"  of it: json.dumps of the answer ({size:.0f} KiB)": lambda: json.dumps(answer),
        "  of it: board_view": lambda: board_view(game, game.parse_position(start)),
    }
    out = {}
    for name, work in parts.items():
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            work()
            times.append(1000 * (time.perf_counter() - t0))
        out[name] = statistics.median(times)
    return out


def profile_listing(start: str, top: int = 12) -> str:
    """cProfile of answering a session at `start` (WebSession.create + to_json + json.dumps), by internal time."""

    profiler = cProfile.Profile()
    profiler.enable()
    ws = WebSession.create("profile", "backgammon", opponent="human", seed=0, start=start)
    json.dumps(ws.to_json())
    profiler.disable()
    ws.close()
    out = io.StringIO()
    stats = pstats.Stats(profiler, stream=out)
    stats.sort_stats("tottime").print_stats(top)
    stats.sort_stats("cumulative").print_stats("session.py|turn_to_string|board_view|json", top)
    return out.getvalue()


# --- the store of --games games ----------------------------------------------------------------


def random_games(n: int, seed: int) -> list[tuple[list[str], list[int], list[int], tuple[float, float]]]:
    """`n` random tic-tac-toe games: (moves in notation, actions, players, payoffs)."""
    game, rng, out = games.make("tictactoe"), random.Random(seed), []
    for _ in range(n):
        state, moves, actions, players = game.initial_state(), [], [], []
        while not state.is_terminal():
            a = rng.choice(state.legal_actions())
            moves.append(state.action_to_string(a))
            actions.append(a)
            players.append(state.current_player)
            state = state.apply(a)
        out.append((moves, actions, players, (float(state.returns()[0]), float(state.returns()[1]))))
    return out


def build_store(db: Path, n: int, seed: int, progress: bool) -> float:
    """Write `n` valid tic-tac-toe records to a new store at `db` (`Store.record`, committed in batches); seconds."""
    spec = games.make("tictactoe")
    name, options = str(GameSpec.of(spec)), dict(spec.options)
    distinct = random_games(min(n, DISTINCT), seed)
    pairs = [(a, b) for a in AGENTS for b in AGENTS if a != b]
    rng = random.Random(seed)
    db.parent.mkdir(parents=True, exist_ok=True)
    partial = db.with_name(db.name + ".partial")  # a killed build leaves no half store at --db
    for leftover in (partial, Path(f"{partial}-wal"), Path(f"{partial}-shm")):
        leftover.unlink(missing_ok=True)
    t0 = time.perf_counter()
    stamp = datetime(2026, 12, 25, tzinfo=UTC)
    # A long commit interval and an explicit flush every 5,000 games: big transactions, bounded memory.
    with Store(partial, commit_interval=3600.0) as store:
        for i in tqdm(range(n), desc="building the store", unit="game", disable=not progress, smoothing=0.05):
            moves, actions, players, payoffs = distinct[i % len(distinct)]
            when = stamp.replace(microsecond=0).isoformat(timespec="milliseconds")
            result = "1-0" if payoffs[0] > payoffs[1] else "0-1" if payoffs[1] > payoffs[0] else "1/2-1/2"
            record = GameRecord(name, rng.choice(pairs), seed + i, [], moves, actions, players,
                                [0.0] * len(actions), payoffs, result, when, when, game_options=options)  # fmt: skip
            store.record(record, run="bench-web", pairing=0, game_index=i)
            if (i + 1) % 5000 == 0:
                store.flush()
    partial.replace(db)
    return time.perf_counter() - t0


def paging(client: Client, total: int, repeats: int) -> tuple[list[Timing], dict[str, float]]:
    """Timings of the arena browser's requests, and the peak RSS (MiB) before and after the paged ones."""
    last = max(1, math.ceil(total / 50))
    queries = [
        ("games: page 1", {"page": 1}),
        (f"games: middle page ({last // 2:,})", {"page": max(1, last // 2)}),
        (f"games: last page ({last:,})", {"page": last}),
        ("games: agent=minimax, page 1", {"agent": "minimax", "page": 1}),
        ("games: agent=minimax, last page", {"agent": "minimax", "page": "LAST"}),
        ("games: result=1-0, page 1", {"result": "1-0", "page": 1}),
        ("games: agent=minimax result=win", {"agent": "minimax", "result": "win", "page": 1}),
        ("games: min_plies=9 (length)", {"min_plies": 9, "page": 1}),
    ]
    gc.collect()
    before = peak_mib()
    rows = []
    for name, params in queries:
        params = {"game": "tictactoe", **params}  # as the page asks
        if params["page"] == "LAST":  # the filter's own last page, from its total
            first, _ = client.ok("GET", "/api/arena/games?" + urlencode({**params, "page": 1}))
            params["page"] = max(1, math.ceil(first["total"] / 50))
        walls = []
        for _ in range(repeats):
            answer, wall = client.ok("GET", "/api/arena/games?" + urlencode(params))
            walls.append(wall)
        rows.append(summary(name, walls, note=f"{answer['total']:,} match"))
    after = peak_mib()
    ratings = []
    for _ in range(repeats):
        answer, wall = client.ok("GET", "/api/arena/ratings?game=tictactoe")
        ratings.append(wall)
    rows.append(summary("ratings: first (fit)", ratings[:1], note=f"{answer['stored']:,} games rated"))
    if len(ratings) > 1:
        rows.append(summary("ratings: again (cached)", ratings[1:]))
    return rows, {
        "peak_rss_before_mib": before,
        "peak_rss_after_paging_mib": after,
        "peak_rss_after_ratings_mib": peak_mib(),
    }


def peak_mib() -> float:
    """This process's peak resident set size so far, MiB (Linux reports KiB, macOS bytes)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024 * 1024) if sys.platform == "darwin" else peak / 1024


# --- the command ---------------------------------------------------------------------------------


def register(sub: argparse._SubParsersAction) -> None:
    """Add `bench web`."""
    p = sub.add_parser("web", help="web app speed: move latency over HTTP, arena paging of 100,000 stored games")
    add_arguments(p)
    p.set_defaults(func=run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The benchmark's flags."""
    p.add_argument("--moves", type=int, default=300, help="timed moves per game (default 300)")
    p.add_argument("--big-repeats", type=int, default=5, help="timings of each many-orders position (default 5)")
    p.add_argument("--games", type=int, default=100000, help="stored games for the paging part (default 100000)")
    p.add_argument("--db", type=Path, default=Path("runs/web-bench.sqlite"),
                   help="the paging part's store, built only if missing (default runs/web-bench.sqlite)")  # fmt: skip
    p.add_argument("--repeats", type=int, default=5, help="timings of each arena request; medians (default 5)")
    p.add_argument("--only", choices=("moves", "paging"), help="run one part only")
    p.add_argument("--profile", action="store_true", help="print cProfile of answering the many-orders positions")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def check(args: argparse.Namespace) -> None:
    """ValueError with one line for a bad flag."""
    for flag in ("moves", "big_repeats", "games", "repeats"):
        if getattr(args, flag) < 1:
            raise ValueError(f"--{flag.replace('_', '-')} must be >= 1, got {getattr(args, flag)}")
    if args.db.is_dir():
        raise ValueError(f"--db {args.db} is a folder; give a file, e.g. runs/web-bench.sqlite")


def stored_count(db: Path) -> int:
    """How many games the store at `db` holds (ValueError with the store's line if it is not one)."""
    with Store(db, readonly=True) as store:
        return int(store.conn.execute("SELECT COUNT(*) FROM games").fetchone()[0])


def run(args: argparse.Namespace) -> int:
    """Run the parts asked for, print the table (or --json)."""

    check(args)
    progress = not (args.no_progress or args.json)
    out: dict[str, Any] = {"date": datetime.now(UTC).strftime("%Y-%m-%d"), "moves": [], "paging": [], "profile": {}}
    with tempfile.TemporaryDirectory(prefix="selfplay-bench-web-") as saves:
        if args.only != "moves":  # first, so the paged requests' peak RSS is not hidden by the moves part's
            if not args.db.is_file():
                seconds = build_store(args.db, args.games, args.seed, progress)
                out["built_s"] = round(seconds, 1)
            total = stored_count(args.db)
            if total != args.games:
                print(f"note: {args.db} holds {total:,} games (built earlier), not --games {args.games:,}",
                      file=sys.stderr)  # fmt: skip
            out["stored"] = total
            with serving(args.db, Path(saves)) as url:
                client = Client(url)
                rows, memory = paging(client, total, args.repeats)
                client.close()
            out["paging"], out["memory"] = rows, memory
        if args.only != "paging":
            with serving(None, Path(saves)) as url:
                client = Client(url)
                with tqdm(total=args.moves * len(MOVE_GAMES), desc="moves", unit="move", disable=not progress) as bar:
                    for game in MOVE_GAMES:
                        walls = http_moves(client, game, args.moves, args.seed, bar)
                        inner = inprocess_moves(game, args.moves, args.seed)
                        out["moves"].append(summary(f"{game}: move", walls, inner))
                for label, start in tqdm(MANY_ORDERS, desc="many orders", disable=not progress):
                    opened, moved, inner, orders, listed = many_orders(client, start, args.big_repeats)
                    note = f"{orders:,} orders, {listed:,} turns listed ({start})"
                    out["moves"].append(summary(f"{label}: answer listing it", opened, inner, note))
                    out["moves"].append(summary(f"{label}: move from it", moved))
                client.close()
        if (
            args.profile and args.only != "paging"
        ):  # after the timings, so they run with no profiler and no extra garbage about
            for _, start in MANY_ORDERS:
                out["profile"][start] = {"parts_ms": breakdown(start), "cprofile": profile_listing(start)}
    if args.json:
        print(json.dumps({**out, "moves": [asdict(t) for t in out["moves"]],
                          "paging": [asdict(t) for t in out["paging"]]}, indent=2))  # fmt: skip
        return 0
    print_table(out)
    return 0


def print_table(out: dict[str, Any]) -> None:
    """The results as text tables (milliseconds)."""
    if out["moves"]:
        print(f"move latency over HTTP (opponent human, keep-alive; target <= {TARGET_MS:.0f} ms):")
        print(f"  {'request':<58} {'n':>4} {'median':>8} {'p95':>8} {'max':>8} {'in-proc':>8}")
        for t in out["moves"]:
            inner = "" if t.inprocess_ms is None else f"{t.inprocess_ms:8.1f}"
            print(f"  {t.name:<58} {t.n:>4} {t.median_ms:8.1f} {t.p95_ms:8.1f} {t.max_ms:8.1f} {inner:>8}  {t.note}")
    if out["paging"]:
        built = f", built in {out['built_s']:.0f} s" if "built_s" in out else ""
        print(f"arena browser, {out['stored']:,} stored games{built} (ms):")
        print(f"  {'request':<58} {'n':>4} {'median':>8} {'p95':>8} {'max':>8}")
        for t in out["paging"]:
            print(f"  {t.name:<58} {t.n:>4} {t.median_ms:8.1f} {t.p95_ms:8.1f} {t.max_ms:8.1f}  {t.note}")
        m = out["memory"]
        print(f"  peak RSS: {m['peak_rss_before_mib']:.0f} MiB before the paged requests, "
              f"{m['peak_rss_after_paging_mib']:.0f} MiB after them (+"
              f"{m['peak_rss_after_paging_mib'] - m['peak_rss_before_mib']:.1f}), "
              f"{m['peak_rss_after_ratings_mib']:.0f} MiB after the ratings")  # fmt: skip
    for start, found in out["profile"].items():
        print(f"where the time of answering {start} goes (ms, each part timed alone):")
        for part, ms in found["parts_ms"].items():
            print(f"  {part:<56} {ms:8.1f}")
        print(found["cprofile"])
