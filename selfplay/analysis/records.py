"""The games to analyse: record files (any game's `record_text`, every game of a PDN file) or arena games."""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from games import Game, State
from games.backgammon.mat import read_mat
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


_MAT_HEADER = re.compile(r"^\s*(\d+)\s+[Pp]oint\s+[Mm]atch\b")
_MAT_TAG = re.compile(r'^;\s*\[([^"\]]+?)\s+"(.*)"\]\s*$')


def mat_tags(text: str) -> dict[str, str]:
    """The `; [Key "value"]` comment lines of a .mat file (gnubg's match comment; our export's agent specs)."""
    return {m.group(1): m.group(2) for line in text.splitlines() if (m := _MAT_TAG.match(line.strip()))}


def mat_length(text: str) -> int | None:
    """The match length of a .mat text (' 7 point match'; 0 for a money session), None if it is not one."""
    for line in text.splitlines():
        if line.strip() and not line.lstrip().startswith(";"):
            m = _MAT_HEADER.match(line)
            return int(m.group(1)) if m else None
    return None


def _mat_game(text: str, length: int) -> str:
    """The game spec of a .mat text: its `Rules` comment (our export), else the match length (money: the
    Jacoby and Beavers comments, gnubg's defaults, on, without them)."""
    rules = mat_tags(text).get("Rules", "")
    if rules.startswith("backgammon"):
        return rules
    if length:
        return f"backgammon,match={length}"
    tags = {k.lower(): v.lower() for k, v in mat_tags(text).items()}
    jacoby, beavers = tags.get("jacoby", "on") == "on", tags.get("beavers", "on") == "on"
    return f"backgammon,cube=money,jacoby={jacoby},beavers={beavers}".lower()


def sniff_game(text: str) -> str | None:
    """The game spec a record's text is most likely of: PDN is checkers, Position IDs or a .mat backgammon (a cube
    record's header line names its match length or money rules), cell names or `# key: value` tags tic-tac-toe;
    None when it looks like none of them."""
    length = mat_length(text)
    if length is not None:
        return _mat_game(text, length)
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
    moves = [line for line in lines if not line.startswith("#")]
    if any(re.match(r"^#\s*[\w ]+:", line) for line in lines) or (
        moves and all(re.match(r"^[A-Za-z]\d\b", line) for line in moves)
    ):
        return "tictactoe"  # the default record format: `# key: value` tags, one cell a line
    return None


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
    if name is None:
        raise ValueError(
            f"cannot tell the game of {p}: not a tic-tac-toe record, checkers PDN, backgammon record or .mat file"
            " (give --game)"
        )
    played = (game or GameSpec.parse(name)).make()
    if mat_length(text) is not None:
        return _mat_records(p, text, played, name)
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


def _mat_records(p: Path, text: str, played: Game, name: str) -> list[GameRecord]:
    """Every game of a .mat file (a match or a money session), each a record of its own (left column = player 0)."""
    if played.name != "backgammon" or played.cube is None:
        raise ValueError(f"{p}: a .mat file is a backgammon match or money session; the game given is {name}")
    resigned: list[tuple[int, int, int]] = []
    try:
        names, pieces = read_mat(text, played, resigned)
    except ValueError as e:
        first = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ValueError(f"{p}: not a readable .mat file ({name}): {first}") from None
    tags = mat_tags(text)
    shown = (tags.get("Player 1") or names[0] or "player 0", tags.get("Player 2") or names[1] or "player 1")
    out = []
    ended = {k: (winner, points) for k, winner, points in resigned}
    for i, (start, actions) in enumerate(pieces, 1):
        label = str(p) if len(pieces) == 1 else f"{p}, game {i}"
        record_tags = dict(tags)
        if i - 1 in ended:  # 'Wins N points' before the game's end: a resignation
            winner, points = ended[i - 1]
            letters = played.player_names
            record_tags["Result"] = (f"{letters[1 - winner]} resigns; {letters[winner]} wins "
                                     f"{points} point{'s' if points != 1 else ''}")  # fmt: skip
        out.append(GameRecord(played, start, list(actions), record_tags, label, (shown[0], shown[1])))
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
