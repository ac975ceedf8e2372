"""The games to analyse: record files (any game's `record_text`, every game of a PDN file) or arena games."""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from games import Game, State
from games.spec import GameSpec
from selfplay.arena.store import Store

if TYPE_CHECKING:
    from selfplay.arena.store import StoredGame


@dataclass
class GameRecord:
    """One game to analyse: its start, its steps (chance outcomes included), its tags and players' names."""

    game: Game
    start: State
    actions: list[int]
    tags: dict[str, str] = field(default_factory=dict)
    label: str = ""  # where it came from: 'FILE', 'FILE, game 2', 'DB, game 17'
    names: tuple[str, str] = ("player 0", "player 1")


def sniff_game(text: str) -> str:
    """The game spec a record's text is most likely of: PDN is checkers, Position IDs backgammon (a cube record's
    header line names its match length or money rules)."""
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    for line in lines:  # a cube record's first line names its rules: the game spec that reads it
        m = re.match(r"^; selfplay backgammon record \((\d+)-point match(, win/loss scoring)?\)$", line)
        if m:
            return f"backgammon,match={m.group(1)}" + (",scoring=winloss" if m.group(2) else "")
        m = re.match(r"^; selfplay backgammon record \(money, Jacoby (on|off), beavers (on|off)(, win/loss scoring)?\)$",
                     line)  # fmt: skip
        if m:
            return (f"backgammon,cube=money,jacoby={m.group(1) == 'on'},beavers={m.group(2) == 'on'}".lower()
                    + (",scoring=winloss" if m.group(3) else ""))  # fmt: skip
    if any(line.startswith("; selfplay backgammon record") or line.startswith("; start:") for line in lines):
        return "backgammon"
    if any(re.match(r"^\d+\.\s+[XO]\s+[1-6][1-6]:", line) for line in lines):
        return "backgammon"
    if any(line.startswith("[") for line in lines) or any(re.search(r"\d+\.\s*\d{1,2}[-x]\d{1,2}", x) for x in lines):
        return "checkers"
    return "tictactoe"


def names_from_tags(game: Game, tags: dict[str, str]) -> tuple[str, str]:
    """The players' names from a record's tags ('X (you)', PDN's Black/White), else the game's own names."""
    out = []
    for name in game.player_names:
        given = tags.get(name.capitalize()) or tags.get(name)
        out.append(given if given and given != "?" else name)
    return out[0], out[1]


def read_records(path: str | Path, game: GameSpec | None = None) -> list[GameRecord]:
    """Every game in a record file, read as `game` (default: the game the text looks like); ValueError with one
    line for a file that is not one."""
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{p} is a folder; give a game record file")
    if not p.is_file():
        raise ValueError(f"no such file: {p}")
    data = p.read_bytes()
    if b"\0" in data:
        raise ValueError(f"{p} is not a game record (a binary file)")
    text = data.decode("utf-8", errors="replace")
    if not text.strip():
        raise ValueError(f"{p} is empty: no game to analyse")
    name = str(game) if game is not None else sniff_game(text)  # the spec as the file's tags spell it
    played = (game or GameSpec.parse(name)).make()
    try:
        records = played.parse_records(text)
    except ValueError as e:
        first = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise type(e)(f"{p}: not a readable {name} record: {first}") from None
    out = []
    for i, (start, actions, tags) in enumerate(records, 1):
        label = str(p) if len(records) == 1 else f"{p}, game {i}"
        out.append(GameRecord(played, start, list(actions), tags, label, names_from_tags(played, tags)))
    return out


def stored_record(db: str | Path, game_id: int) -> GameRecord:
    """Arena game `game_id` of the store `db` (opened read-only)."""

    if not Path(db).is_file():
        raise ValueError(f"no arena database at {db}")
    with Store(db, readonly=True) as store:
        stored = store.game(game_id)
    if stored is None:
        raise ValueError(f"{db} has no game with id {game_id}")
    game = GameSpec.parse(stored.game).make()  # the stored text, read once
    tags = {"Event": "arena", "Seed": str(stored.seed), "Result": stored.result}
    return GameRecord(game, game.initial_state(), list(stored.actions), tags, f"{db}, game {game_id}", stored.agents)


def stored_games(db: str | Path, game: Game, agent: str = "") -> Iterator[tuple[StoredGame, list[State]]]:
    """Each stored game of `game` (any options) in the arena database `db` with its states replayed by `game`;
    with `agent`, only the games where one side's spec contains that text.

    Games come in id order (the order they were recorded); each list runs from the initial state to the end,
    chance nodes included.
    """

    if not Path(db).is_file():
        raise ValueError(f"no arena database at {db}")
    with Store(db, readonly=True) as store:
        stored = sorted(
            (g for g in store.iter_games() if g.game.split(",")[0] == game.name and any(agent in a for a in g.agents)),
            key=lambda g: g.id,
        )
    for g in stored:
        state = game.initial_state()
        states = [state]
        for a in g.actions:
            state = state.apply(a)
            states.append(state)
        yield g, states


def stored_states(db: str | Path, game: Game, agent: str = "") -> Iterator[list[State]]:
    """The replayed states of each game `stored_games` yields."""
    for _, states in stored_games(db, game, agent):
        yield states


def chance_afterstates(states: list[State]) -> list[State]:
    """The afterstates in a replayed game: states a decision led to with a chance outcome next (backgammon: the
    other side to roll)."""
    return [
        b
        for a, b in zip(states, states[1:], strict=False)
        if not a.is_chance() and not a.is_terminal() and b.is_chance()
    ]
