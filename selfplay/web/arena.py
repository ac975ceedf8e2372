"""The arena browser's answers (`selfplay serve --db`): ratings, the rating plot, paged games, replays, analyses.

The database is opened read-only for each request (an SQLite connection belongs to one thread, and requests
run in a thread pool), so the server never writes it and reads an arena that is still playing.
"""

from __future__ import annotations

import io
import math
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import games
from games.agent import is_cube_decision
from games.base import split_turns
from games.spec import GameSpec
from selfplay.analysis.core import count_turns
from selfplay.analysis.records import GameRecord, stored_record
from selfplay.analysis.runner import analyse_record
from selfplay.arena import ratings
from selfplay.arena.evaluate import Tally, head_to_head
from selfplay.arena.stats import points_per_game
from selfplay.arena.store import Store, StoredGame
from selfplay.web.session import SessionInputError, board_view, first_line, turn_steps

PER_PAGE = 50  # games a page lists by default
MAX_PER_PAGE = 200
RESULTS = ("1-0", "0-1", "1/2-1/2", "win", "draw", "loss")
_plot_lock = threading.Lock()  # matplotlib's pyplot is not thread-safe
_ratings_cache: dict[tuple, dict[str, Any]] = {}  # (db, game, games stored, last id) -> the ratings answer
_cache_lock = threading.Lock()


class NotFound(LookupError):
    """No such database, game or job: HTTP 404."""


def open_store(db: Path | None) -> Store:
    """The database, read-only; NotFound when the server was started without one."""
    if db is None:
        raise NotFound("no arena database: start the server with selfplay serve --db FILE")
    return Store(db, readonly=True)


def game_names(store: Store) -> list[str]:
    """The game specs with stored games, sorted."""
    return store.game_names()


def chosen_game(store: Store, game: str | None) -> str:
    """`game` if the database has games of it, else (None) its first game; SessionInputError naming the games."""
    names = game_names(store)
    if not names:
        raise NotFound(f"{store.path.name} has no games yet")
    if game is None:
        return names[0]
    if game not in names:
        raise SessionInputError(f"game {game!r} has no stored games; the database has {', '.join(names)}")
    return game


def ratings_json(db: Path | None, game: str | None) -> dict[str, Any]:
    """The ratings of one game's agents, one table per group of agents connected by games, and each pair's head to
    head (as `selfplay ratings --pairs`)."""
    with open_store(db) as store:
        name = chosen_game(store, game)
        count, last = store.conn.execute("SELECT COUNT(*), MAX(id) FROM games WHERE game = ?", (name,)).fetchone()
        key = (str(db), name, count, last)
        with _cache_lock:
            if key in _ratings_cache:
                return _ratings_cache[key]
        stored = store.results(name)  # agents and results only: no move lists
        table = ratings.fit(store, name, games=stored)
        names = game_names(store)
    # Points per game only where a game is worth more than a win (backgammon's gammons, the cube): elsewhere it
    # is just the score again, and a match's payoff is the match's, not points.
    has_points = GameSpec.parse(name).make().max_payoff > 1
    pairs = [pair_json(a, b, t, has_points) for (a, b), t in head_to_head(stored).items()]
    groups = []
    for k in range(table.groups):
        rows = [
            {
                "agent": r.agent,
                "elo": round(r.elo, 1),
                "ci": round(r.ci95, 1),
                "w": r.wins,
                "d": r.draws,
                "l": r.losses,
                "games": r.games,
                "score": round(r.score, 4),
            }  # fmt: skip
            for r in table.ratings
            if r.group == k
        ]
        anchor = table.anchors[k] if table.anchors else table.anchor
        groups.append({"anchor": anchor, "rows": rows})
    warning = None
    if table.groups > 1:
        warning = (f"these agents form {table.groups} groups never connected by games; each group is rated against "
                   "its own anchor, and ratings compare only within a group")  # fmt: skip
    answer = {"games": names, "game": name, "stored": len(stored), "groups": groups, "pairs": pairs,
              "warning": warning}  # fmt: skip
    with _cache_lock:
        _ratings_cache[key] = answer
    return answer


def pair_json(a: str, b: str, tally: Tally, has_points: bool) -> dict[str, Any]:
    """One pair's row: its games, W/D/L and score from `a`'s side, and (`has_points`) `a`'s points per game ± one
    standard error (stats.points_per_game, paired by shared dice, as `selfplay ratings --pairs` prints it)."""
    n = tally.wins + tally.draws + tally.losses
    ppg = se = None
    if has_points:
        mean, error = points_per_game(tally.payoffs, tally.pairs)
        ppg, se = round(mean + 0.0, 4), (round(error, 4) if math.isfinite(error) else None)  # JSON has no NaN
    return {"a": a, "b": b, "games": n, "w": tally.wins, "d": tally.draws, "l": tally.losses,
            "score": round((tally.wins + 0.5 * tally.draws) / n, 4), "ppg": ppg, "ppg_se": se}  # fmt: skip


def plot_png(db: Path | None, game: str | None) -> bytes:
    """The rating plot of one game (`selfplay ratings --plot`), as PNG bytes."""
    with open_store(db) as store:
        name = chosen_game(store, game)
        stored = store.results(name)  # agents and results only: no move lists
        table = ratings.fit(store, name, games=stored)
        png = io.BytesIO()  # drawn in memory: the server writes no file outside the saves folder
        with _plot_lock:  # matplotlib's pyplot state is shared by the threads
            ratings.plot_history(store, name, png, anchor=table.anchor, games=stored)
        return png.getvalue()


def _int(params: dict[str, str], key: str, default: int | None, low: int, high: int | None = None) -> int | None:
    """The integer query parameter `key` in [low, high]; SessionInputError naming it and what it accepts."""
    text = params.get(key)
    if text is None or text == "":
        return default
    try:
        value = int(text)
    except ValueError:
        raise SessionInputError(f"{key} must be a whole number, not {text!r}") from None
    if value < low or (high is not None and value > high):
        raise SessionInputError(
            f"{key} must be from {low}" + (f" to {high}" if high is not None else " up") + f", not {value}"
        )
    return value


def games_page(db: Path | None, params: dict[str, str]) -> dict[str, Any]:
    """One page of stored games, filtered (game, agent, result, min_plies, max_plies; page from 1, per_page)."""
    page = _int(params, "page", 1, 1)
    per_page = _int(params, "per_page", PER_PAGE, 1, MAX_PER_PAGE)
    low = _int(params, "min_plies", None, 0)
    high = _int(params, "max_plies", None, 0)
    result = params.get("result") or None
    agent = params.get("agent") or None
    if result is not None and result not in RESULTS:
        raise SessionInputError(f"result {result!r}: give 1-0, 0-1 or 1/2-1/2 (or with an agent: win, draw or loss)")
    if result in ("win", "draw", "loss") and agent is None:
        raise SessionInputError(f"result {result!r} needs an agent (whose {result} it is); or give 1-0, 0-1 or 1/2-1/2")
    assert page is not None and per_page is not None
    with open_store(db) as store:
        game = params.get("game") or None
        if game is not None:
            chosen_game(store, game)
        total, found = store.page(game, agent, result, low, high, (page - 1) * per_page, per_page)
    return {"total": total, "page": page, "per_page": per_page, "games": [_row(g) for g in found]}


def _row(g: StoredGame) -> dict[str, Any]:
    """A stored game's line in the list."""
    return {"id": g.id, "game": g.game, "agents": list(g.agents), "result": g.result, "plies": len(g.actions),
            "seed": g.seed, "finished": g.finished, "forfeit": g.forfeit}  # fmt: skip


def stored(db: Path | None, game_id: int) -> GameRecord:
    """Stored game `game_id` as a record to replay or analyse; NotFound if there is none."""
    if db is None:
        raise NotFound("no arena database: start the server with selfplay serve --db FILE")
    try:
        return stored_record(db, game_id)
    except ValueError as e:
        raise NotFound(first_line(e)) from None


def replay_json(db: Path | None, game_id: int) -> dict[str, Any]:
    """Every position of a stored game (plies + 1 board views, chance outcomes included) and every step's notation."""
    record = stored(db, game_id)
    game, state = record.game, record.start
    positions = [board_view(game, state)]
    moves = []
    for ply, a in enumerate(record.actions, 1):
        mover = state.current_player
        moves.append({"ply": ply, "player": mover if mover in (0, 1) else None, "text": state.action_to_string(a),
                      "steps": turn_steps(game, state, [a])[0]})  # fmt: skip
        state = state.apply(a)
        positions.append(board_view(game, state))
    return {"id": game_id, "game": str(GameSpec.of(game)), "kind": positions[0].get("kind"), "names": list(record.names),
            "positions": positions, "moves": moves, "result": record.tags.get("Result")}  # fmt: skip


def analysis_work(db: Path | None, game_id: int, agent: str | None) -> Callable[..., dict[str, Any]]:
    """The job analysing stored game `game_id` (`selfplay analyze --db`), checked now: NotFound for no such game."""
    record = stored(db, game_id)

    def work(progress: Callable[[int], None], total: Callable[[int], None]) -> dict[str, Any]:
        total(count_turns(record.start, record.actions))
        analysis = analyse_record(record, agent_spec=agent, progress=progress)
        return analysis_json(record, analysis.to_json())

    return work


def analysis_json(record: GameRecord, data: dict[str, Any]) -> dict[str, Any]:
    """`Analysis.to_json()` with, per move, where it is in the replay (`step`: the index of the position it was
    played from) and the squares of the move played and of the best move (`played_steps`, `best_steps`,
    `best_actions`), so the page can draw the best move on the board."""
    moves = data["moves"]
    i, step = 0, 0
    for turn_start, turn in split_turns(record.start, record.actions):
        if i >= len(moves):
            break
        here, step = step, step + len(turn)
        if turn_start.is_chance():
            continue
        move = moves[i]
        if is_cube_decision(turn_start) and move["move"] != turn_start.action_to_string(turn[0]):
            continue  # a cube decision the analysis skipped (its agent gives no cube equities)
        best = next(
            (
                t.actions
                for t in games.turns(turn_start, distinct=True)
                if turn_start.turn_to_string(t.actions) == move["best"]
            ),
            None,
        )
        move["step"] = here
        move["played_steps"] = turn_steps(record.game, turn_start, turn)
        move["best_actions"] = None if best is None else list(best)
        move["best_steps"] = None if best is None else turn_steps(record.game, turn_start, best)
        i += 1
    data["names"] = list(record.names)
    return data
