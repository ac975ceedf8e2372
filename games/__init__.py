"""selfplay's game engines behind one interface: `games.make(name)`, `games.names()`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from games.base import (
    CHANCE,
    TERMINAL,
    Game,
    IllegalActionError,
    NotationError,
    State,
    Turn,
    apply_all,
    perft,
    turns,
)
from games.registry import GAMES, load  # the table of games: one line per game (games/registry.py)

__all__ = [
    "CHANCE",
    "TERMINAL",
    "Game",
    "IllegalActionError",
    "NotationError",
    "State",
    "Turn",
    "apply_all",
    "make",
    "names",
    "perft",
    "turns",
]


def names() -> list[str]:
    """Names of the registered games, sorted."""
    return sorted(GAMES)


def game_factory(name: str) -> Callable[..., Game]:
    """The callable registered under `name` (a Game class or a factory function) that builds it from its options."""
    return load(GAMES, name, "unknown game", "known games")


def make(name: str, **options: Any) -> Game:
    """A game by registered name, with its options (e.g. `make("backgammon", scoring="winloss")`).

    The game declares them, resolved, as `game.options`: `make(game.name, **game.options)` rebuilds it.
    """
    factory = game_factory(name)
    try:
        return factory(**options)
    except TypeError as e:
        raise ValueError(f"bad options for game {name!r}: {e}") from None
