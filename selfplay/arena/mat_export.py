"""Stored arena games as gnubg .mat files: `selfplay arena export --mat FILE`.

A session is what one .mat file holds: a whole N-point match (one stored arena game of a
`match=N` game), or the money games of one pairing of one schedule, in the order they were played,
the pairing's first agent in the left column throughout (the colours swap from game to game; the
columns do not). One session goes to FILE; several go to FILE-001.mat, FILE-002.mat, ... in order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from games import Game
from games.backgammon.mat import MatGame, mat_text
from games.spec import GameSpec
from selfplay.arena.export import complete_turns
from training.run import atomic_write


@dataclass
class Session:
    """The stored games of one .mat file and the names of its two columns."""

    game: GameSpec  # the stored games' game
    names: tuple[str, str]  # left, right: agent identities
    stored: list = field(default_factory=list)

    @property
    def description(self) -> str:
        """E.g. '7-point match, td:builtin vs gnubg:ply=0' or '12 money games, A vs B'."""
        game = self.game.make()
        what = f"{game.cube.match_length}-point match" if _match_length(game) else (
            f"{len(self.stored)} money game{'s' if len(self.stored) != 1 else ''}")  # fmt: skip
        return f"{what} ({self.game}), {self.names[0]} vs {self.names[1]}"


def mat_sessions(stored: Sequence) -> list[Session]:
    """Group stored backgammon games into .mat sessions (matches alone, money games by pairing)."""
    sessions: list[Session] = []
    by_pairing: dict[tuple, Session] = {}
    for g in stored:
        if g.game.split(",")[0] != "backgammon":
            raise ValueError(f"--mat exports backgammon; stored game {g.id} is {g.game}")
        spec = GameSpec.parse(g.game)  # the stored text, read once
        game = spec.make()
        if _match_length(game) or g.run is None:
            sessions.append(Session(spec, g.agents, [g]))
            continue
        key = (g.game, g.run, g.pairing)
        if key not in by_pairing:
            by_pairing[key] = Session(spec, g.agents, [])
            sessions.append(by_pairing[key])
        by_pairing[key].stored.append(g)
    return sessions


def session_text(session: Session) -> str:
    """The .mat text of one session."""
    game = session.game.make()
    left_agent = session.names[0]
    games_: list[MatGame] = []
    for g in session.stored:
        left = 0 if g.agents[0] == left_agent else 1
        actions = complete_turns(game, g.actions)  # a forfeit may stop inside a turn
        games_ += [MatGame(start, steps, left) for start, steps in game.split_games(game.initial_state(), actions)]
    first = session.stored[0]
    tags = {
        "Site": "selfplay arena",
        "Player 1": session.names[0],
        "Player 2": session.names[1],
        "EventDate": first.started[:10].replace("-", "."),
        "Rules": str(session.game),  # not "Game": gnubg 1.07 crashes reading a [Game ...] comment
    }
    if game.cube is not None and game.cube.kind == "money":
        tags["Jacoby"] = "On" if game.cube.jacoby else "Off"
        tags["Beavers"] = "On" if game.cube.beavers else "Off"
    if len(session.stored) == 1:
        tags["Seed"] = str(first.seed)
    if any(g.forfeit for g in session.stored):
        tags["Note"] = "some games ended by forfeit and have no result"
    return mat_text(games_, session.names, _match_length(game), tags)


def _match_length(game: Game) -> int:
    """The points a match is played to (`game.cube`); 0 in money play and in a game without the cube."""
    return 0 if game.cube is None else game.cube.match_length


def session_paths(path: str | Path, n: int) -> list[Path]:
    """FILE for one session; FILE-001.mat, FILE-002.mat, ... for several."""
    target = Path(path)
    if target.is_dir():
        raise ValueError(f"--mat {path} is a directory; give a file name such as {target / 'match.mat'}")
    if not target.parent.is_dir():
        raise ValueError(f"--mat {path}: the folder {target.parent} does not exist")
    if n == 1:
        return [target]
    suffix = target.suffix or ".mat"
    return [target.with_name(f"{target.stem}-{i:03d}{suffix}") for i in range(1, n + 1)]


def write_sessions(sessions: Sequence[Session], path: str | Path) -> list[Path]:
    """Write each session's .mat text (atomically); the files written."""
    paths = session_paths(path, len(sessions))
    texts = [session_text(s) for s in sessions]  # every file is built before any is written
    for p, text in zip(paths, texts, strict=True):
        atomic_write(p, text)
    return paths


__all__ = ["Session", "mat_sessions", "session_paths", "session_text", "write_sessions"]
