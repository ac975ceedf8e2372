"""A single-agent Gymnasium env: play one side of a game against a fixed opponent.

    env = games.gymnasium.env("tictactoe", opponent="random", seed=0)
    env = gymnasium.make("selfplay/TicTacToe-v0", opponent="random")   # after `import games.gymnasium`

The opponent is "random" (uniform, drawn from the env's seeded generator), or any object
with `act(state) -> action` (e.g. `selfplay.agents.make_agent("minimax", game)`), or a
callable `state -> action`. Chance nodes are resolved by the env's generator. The reward is
the learner's payoff at the end (0 before); an illegal action ends the episode with a loss
(-max_payoff) and `info["illegal_action"] = True`. `info["action_mask"]` (int8) marks the
legal actions at every step.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

import games
from games.base import State, sample_outcome
from games.registry import GYMNASIUM_IDS


class SingleAgentEnv(gymnasium.Env):
    """One player of a selfplay game as a Gymnasium env."""

    metadata = {"render_modes": ["ansi", "human"], "render_fps": 1}

    def __init__(
        self,
        name: str,
        opponent: str | Any = "random",
        seed: int | None = None,
        player: int | str = 0,
        render_mode: str | None = None,
        **options: Any,
    ):
        if render_mode not in (None, "ansi", "human"):
            raise ValueError(f"render_mode must be None, 'ansi' or 'human', got {render_mode!r}")
        if player not in (0, 1, "random"):
            raise ValueError(f"player must be 0, 1 or 'random', got {player!r}")
        self.game = games.make(name, **options)
        self.render_mode = render_mode
        self.player_option = player
        self._opponent = self._opponent_policy(opponent)
        low, high = self.game.observation_bounds
        self.observation_space = spaces.Box(low=low, high=high, shape=self.game.observation_shape, dtype=np.float32)
        self.action_space = spaces.Discrete(self.game.num_actions)
        self._rng = random.Random(seed)
        self.learner = 0 if player == "random" else int(player)
        self.state: State = self.game.initial_state()

    def _opponent_policy(self, opponent: Any) -> Callable[[State], int]:
        if opponent == "random":
            return lambda state: self._rng.choice(state.legal_actions())
        if hasattr(opponent, "act"):
            return opponent.act
        if callable(opponent):
            return opponent
        raise ValueError(
            f"opponent must be 'random', an agent with act(state) or a callable, got {opponent!r} "
            "(for other agents use selfplay.agents.make_agent(spec, game))"
        )

    def _advance(self) -> None:
        """Play chance and the opponent until the learner decides or the game ends."""
        while not self.state.is_terminal():
            if self.state.is_chance():
                self.state = self.state.apply(sample_outcome(self.state, self._rng))
            elif self.state.current_player != self.learner:
                self.state = self.state.apply(self._opponent(self.state))
            else:
                return

    def _info(self, **extra: Any) -> dict[str, Any]:
        mask = np.zeros(self.game.num_actions, dtype=np.int8)
        if self.state.current_player == self.learner:
            mask[self.state.legal_actions()] = 1
        return {"action_mask": mask, "player": self.learner, **extra}

    def _obs(self) -> np.ndarray:
        return self.state.observation(self.learner)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """A new game; the opponent moves first when the learner plays second."""
        super().reset(seed=seed)
        if seed is not None:
            self._rng = random.Random(seed)
        if self.player_option == "random":
            self.learner = self._rng.randrange(2)
        self.state = self.game.initial_state()
        self._advance()
        return self._obs(), self._info()

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict]:
        """The learner's action, then the opponent's reply; reward at the end."""
        if self.state.is_terminal():
            raise RuntimeError("step() after the episode ended; call reset()")
        if action not in self.state.legal_actions():
            return self._obs(), -float(self.game.max_payoff), True, False, self._info(illegal_action=True)
        self.state = self.state.apply(int(action))
        self._advance()
        if self.render_mode == "human":
            self.render()
        if self.state.is_terminal():
            return self._obs(), float(self.state.returns()[self.learner]), True, False, self._info()
        return self._obs(), 0.0, False, False, self._info()

    def render(self) -> str | None:
        """The board as text ('ansi' returns it; 'human' prints it)."""
        if self.render_mode == "ansi":
            return str(self.state)
        if self.render_mode == "human":
            print(self.state)
        return None


def env(name: str, opponent: str | Any = "random", seed: int | None = None, **kwargs: Any) -> SingleAgentEnv:
    """A single-agent env for game `name` against `opponent` (see the module docstring)."""
    return SingleAgentEnv(name, opponent=opponent, seed=seed, **kwargs)


# Gymnasium ids (the table `GYMNASIUM_IDS` in games/registry.py), registered when this module is imported
# (Gymnasium 1.x has no plugin entry points):
#     import gymnasium, games.gymnasium
#     env = gymnasium.make("selfplay/TicTacToe-v0", opponent="random")
ENV_IDS = GYMNASIUM_IDS


def register_envs() -> None:
    """Register the games under ENV_IDS (idempotent)."""
    for env_id, name in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=SingleAgentEnv, kwargs={"name": name})


register_envs()
