"""Batched engines: N positions of a game stepped together with numpy, equal to the scalar twins.

    env = games.batched.make("checkers", 4096, seed=0, auto_reset=True)
    mask = env.legal_action_mask()              # bool [N, A], the scalar game's action ids
    rewards, terminated = env.step(env.random_actions())   # [N, 2], [N]
    obs = env.observation()                     # float32 [N, *observation_shape], the mover's view
    env.to_state(i); games.batched.from_states(states)     # to and from scalar states

See docs/batched.md. Nothing here imports torch or mcts.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from games.base import State
from games.batched.base import BatchedGame
from games.registry import BATCHED, load  # the table of batched engines: one line per game (games/registry.py)


def names() -> list[str]:
    """Names of the games with a batched engine, sorted."""
    return sorted(BATCHED)


def engine_class(name: str) -> type[BatchedGame]:
    """The batched engine class registered under `name`."""
    return load(BATCHED, name, "no batched engine for game", "batched games")


def make(name: str, n: int, seed: int | None = None, auto_reset: bool = False, **options: Any) -> BatchedGame:
    """n positions of game `name` at its start (backgammon: after the opening roll), seeded."""
    return engine_class(name)(n, seed=seed, auto_reset=auto_reset, **options)


def from_states(states: Sequence[State], seed: int | None = None, auto_reset: bool = False) -> BatchedGame:
    """A batched engine holding the scalar `states` (all of one game; n = len(states))."""
    if not states:
        raise ValueError("from_states needs at least one state")
    game = states[0].game
    return engine_class(game.name).from_states(states, seed=seed, auto_reset=auto_reset, **game.options)


__all__ = ["BatchedGame", "engine_class", "from_states", "make", "names"]
