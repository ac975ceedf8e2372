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
from games.registry import load

# One line per game: name -> "package:factory", a Game class or a function of the game's options that
# returns a Game (imported only when the game is made; the factory's keyword parameters are its options).
_REGISTRY: dict[str, str] = {
    "tictactoe": "games.tictactoe:TicTacToe",
    "backgammon": "games.backgammon:make_backgammon",
    "checkers": "games.checkers:Checkers",
}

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
    return sorted(_REGISTRY)


def game_factory(name: str) -> Callable[..., Game]:
    """The callable registered under `name` (a Game class or a factory function) that builds it from its options."""
    return load(_REGISTRY, name, "unknown game", "known games")


def make(name: str, **options: Any) -> Game:
    """A game by registered name, with its options (e.g. `make("backgammon", scoring="winloss")`).

    The game declares them, resolved, as `game.options`: `make(game.name, **game.options)` rebuilds it.
    """
    factory = game_factory(name)
    try:
        return factory(**options)
    except TypeError as e:
        raise ValueError(f"bad options for game {name!r}: {e}") from None
