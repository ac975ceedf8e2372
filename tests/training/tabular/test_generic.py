"""The tabular code on a game that is not tic-tac-toe: chance nodes and two decisions in a row."""

import numpy as np
import pytest

from games import CHANCE, TERMINAL, Game, State
from training.tabular import METHODS, TabularConfig, enumerate_states, solve, train

#   start (P0):  stop -> end, payoff 0          flip -> coin (chance)
#   coin:        heads 0.8 -> again (P0 moves again)        tails 0.2 -> end, P0 gets -1
#   again (P0):  cash -> end, P0 gets +0.3      pass -> reply (P1)
#   reply (P1):  concede -> end, P0 gets +1     fight -> end, P0 gets -0.2
# Both sides optimal: reply = -0.2 (P1 fights), again = max(0.3, -0.2) = 0.3,
#   coin = 0.8·0.3 + 0.2·(-1) = 0.04, start = max(0, 0.04) = 0.04 (flip).
# P1 uniformly random: reply = ½·1 + ½·(-0.2) = 0.4, again = max(0.3, 0.4) = 0.4,
#   coin = 0.8·0.4 - 0.2 = 0.12, start = 0.12.
MOVES = {"start": {0: ("end", 0.0), 1: ("coin", None)}, "again": {0: ("end", 0.3), 1: ("reply", None)}}
MOVES["reply"] = {0: ("end", 1.0), 1: ("end", -0.2)}


class CoinGame(Game):
    """A four-node toy game with a coin flip."""

    name = "coin"
    num_actions = 2
    observation_shape = (1,)

    def initial_state(self) -> State:
        return CoinState(self, "start", 0.0)


class CoinState(State):
    def __init__(self, game: CoinGame, node: str, payoff: float):
        self.game, self.node, self.payoff = game, node, payoff

    @property
    def current_player(self) -> int:
        return {"start": 0, "again": 0, "reply": 1, "coin": CHANCE}.get(self.node, TERMINAL)

    def legal_actions(self) -> list[int]:
        return [0, 1] if self.node in MOVES else []

    def chance_outcomes(self) -> list[tuple[int, float]]:
        return [(0, 0.8), (1, 0.2)] if self.node == "coin" else []

    def apply(self, action: int) -> State:
        if self.node == "coin":
            return CoinState(self.game, "again", 0.0) if action == 0 else CoinState(self.game, "tails", -1.0)
        node, payoff = MOVES[self.node][action]
        return CoinState(self.game, f"{self.node}-{action}" if node == "end" else node, payoff or 0.0)

    def returns(self) -> tuple[float, float]:
        return (self.payoff, -self.payoff) if self.is_terminal() else (0.0, 0.0)

    def observation(self, player: int) -> np.ndarray:
        return np.zeros(1, dtype=np.float32)

    def key(self) -> str:
        return self.node

    def action_to_string(self, action: int) -> str:
        return str(action)

    def parse_move(self, text: str) -> list[int]:
        return [int(text)]


GAME = CoinGame()


def test_the_space_has_chance_and_terminal_rows():
    space = enumerate_states(GAME)
    assert space.counts() == {"rows": 9, "decision": 3, "chance": 1, "terminal": 5}


@pytest.mark.parametrize("method", ["value-iteration", "policy-iteration"])
@pytest.mark.parametrize("opponent, value", [("self", 0.04), ("minimax", 0.04), ("random", 0.12)])
def test_dp_backs_up_through_chance_and_consecutive_decisions(method, opponent, value):
    sol = solve(GAME, method, opponent)
    assert sol.start_values[0] == pytest.approx(value)
    assert sol.q[sol.space.row(GAME.initial_state()), 1] == pytest.approx(value)  # flip is the best move
    again = sol.space.row(CoinState(GAME, "again", 0.0))
    assert sol.v[again] == pytest.approx(0.3 if opponent != "random" else 0.4)


def test_symmetry_without_symmetries_is_the_plain_solution():
    assert np.allclose(solve(GAME, symmetry=True).q, solve(GAME).q, equal_nan=True)


@pytest.mark.parametrize("method", METHODS)
def test_every_learner_finds_the_flip_against_random(method):
    # ε stays 0.3 and α = 1/n: the values settle near those of the ε-greedy policy (flip ≈ 0.11 > stop = 0).
    cfg = TabularConfig(method=method, games=4000, eval_every=4000, alpha=0.0, epsilon=0.3, epsilon_end=0.3, seed=1)
    result = train(GAME, cfg)
    stop, flip = result.q[result.space.row(GAME.initial_state())]
    assert stop == 0.0 and flip > 0.03
    assert result.curve[-1]["optimal_fraction"] == 1.0  # pass at `again`, fight at `reply`, flip at the start
