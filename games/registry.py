"""The games layer's extension points in one place: the games, their batched engines, their Gymnasium ids.

`GAMES` and `BATCHED` map a name to a "module:attribute" string, imported only when first asked
for (so listing games imports no engine). Add a game with one line in `GAMES` (and, if it has a
numpy twin, one in `BATCHED`; for a Gymnasium id, one in `GYMNASIUM_IDS`), or at run time with
`register_game` / `register_batched`. README.md and docs/DESIGN.md, "Adding a game", list every
file a new game touches. The selfplay layer's tables (agents, commands, learners) are in
selfplay/registry.py.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any

# One line per game: name -> "package:factory", a Game class or a function of the game's options that
# returns a Game (imported only when the game is made; the factory's keyword parameters are its options).
GAMES: dict[str, str] = {
    "tictactoe": "games.tictactoe:TicTacToe",
    "backgammon": "games.backgammon:make_backgammon",
    "checkers": "games.checkers:Checkers",
}

# One line per batched engine (games.batched): name -> "module:Class" (imported only when made).
BATCHED: dict[str, str] = {
    "tictactoe": "games.tictactoe.batched:BatchedTicTacToe",
    "checkers": "games.checkers.batched:BatchedCheckers",
    "backgammon": "games.backgammon.batched:BatchedBackgammon",
}

# One line per Gymnasium id (games/gymnasium.py registers them on import): id -> game name. Optional:
# `games.gymnasium.env(name)` makes the single-agent env of any registered game without one.
GYMNASIUM_IDS: dict[str, str] = {
    "selfplay/TicTacToe-v0": "tictactoe",
    "selfplay/Checkers-v0": "checkers",
    "selfplay/Backgammon-v0": "backgammon",
}


def load(registry: Mapping[str, str], name: str, unknown: str, known: str) -> Any:
    """The attribute registered under `name`; ValueError '{unknown} {name!r}; {known}: a, b, ...' if none is."""
    if name not in registry:
        raise ValueError(f"{unknown} {name!r}; {known}: {', '.join(sorted(registry))}")
    module_name, attribute = registry[name].split(":")
    return getattr(importlib.import_module(module_name), attribute)


def check_name(name: str) -> None:
    """ValueError unless `name` is one word (no ':', ',', '=' or spaces: it must survive a spec string)."""
    if not isinstance(name, str) or not name or any(c in name for c in ":,= "):
        raise ValueError(f"bad registry name {name!r}: one word, without ':', ',', '=' or spaces")


def check_target(name: str, target: str) -> None:
    """ValueError unless `name` is one word and `target` a "module:attribute" string."""
    check_name(name)
    module_name, colon, attribute = target.partition(":") if isinstance(target, str) else ("", "", "")
    if not (colon and module_name and attribute and ":" not in attribute):
        raise ValueError(f"bad registry entry {target!r} for {name!r}: expected 'module:attribute'")


def register_game(name: str, target: str) -> None:
    """Add (or replace) the game `name`, made by the factory at `target` ("module:attribute"), for this process."""
    check_target(name, target)
    GAMES[name] = target


def register_batched(name: str, target: str) -> None:
    """Add (or replace) the batched engine of game `name`, the class at `target` ("module:Class"), for this process."""
    check_target(name, target)
    BATCHED[name] = target


__all__ = [
    "BATCHED",
    "GAMES",
    "GYMNASIUM_IDS",
    "check_name",
    "check_target",
    "load",
    "register_batched",
    "register_game",
]
