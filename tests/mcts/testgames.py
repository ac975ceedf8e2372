"""Tiny games and evaluators for the MCTS tests: a dice game with known expectation, a two-decision game."""

from __future__ import annotations

import random
import zlib
from collections.abc import Sequence

import numpy as np

from games import CHANCE, TERMINAL, Game, NotationError, State

# Biased three-sided dice (faces 1, 2, 3): player 0 rolls DIE0, player 1 rolls DIE1.
DIE0 = ((1, 0.5), (2, 0.3), (3, 0.2))
DIE1 = ((1, 0.6), (2, 0.3), (3, 0.1))


class DiceGame(Game):
    """Each player rolls their die and may reroll once (keep = 0, reroll = 1); the higher die wins 1, by 2 wins 2."""

    name = "dice"
    num_actions = 2
    observation_shape = (3,)
    max_payoff = 2.0
    has_chance = True
    max_game_length = 2

    def initial_state(self) -> DiceState:
        """Player 0 is about to roll."""
        return DiceState(self, 0, 0, 0)


class DiceState(State):
    """phase 0: p0 rolls; 1: p0 keeps/rerolls; 2: p0 rerolls; 3: p1 rolls; 4: p1 decides; 5: p1 rerolls; 6: end."""

    _PLAYER = {0: CHANCE, 1: 0, 2: CHANCE, 3: CHANCE, 4: 1, 5: CHANCE, 6: TERMINAL}

    def __init__(self, game: DiceGame, phase: int, d0: int, d1: int):
        self.game = game
        self.phase, self.d0, self.d1 = phase, d0, d1

    @property
    def current_player(self) -> int:
        """Chance, 0, 1 or terminal by phase."""
        return self._PLAYER[self.phase]

    def legal_actions(self) -> list[int]:
        """keep (0), reroll (1) at decisions."""
        return [0, 1] if self.phase in (1, 4) else []

    def chance_outcomes(self) -> list[tuple[int, float]]:
        """The die's faces and probabilities at rolls."""
        if self.current_player != CHANCE:
            return []
        return list(DIE0 if self.phase < 3 else DIE1)

    def apply(self, action: int) -> DiceState:
        """Roll, keep or reroll."""
        p = self.phase
        if self.current_player == CHANCE:
            if action not in (1, 2, 3):
                raise self.illegal(action)
            if p in (0, 2):
                return DiceState(self.game, 3, action, 0) if p == 2 else DiceState(self.game, 1, action, 0)
            return DiceState(self.game, 6 if p == 5 else 4, self.d0, action)
        if action not in self.legal_actions():
            raise self.illegal(action)
        if p == 1:
            return DiceState(self.game, 2 if action else 3, self.d0, 0)
        return DiceState(self.game, 5 if action else 6, self.d0, self.d1)

    def returns(self) -> tuple[float, float]:
        """+-1 for the higher die, +-2 when it is higher by 2."""
        if self.phase != 6:
            return (0.0, 0.0)
        diff = self.d0 - self.d1
        v = float(max(-2, min(2, diff)))
        return (v, -v)

    def observation(self, player: int) -> np.ndarray:
        """Phase and dice, scaled into [0, 1]."""
        return np.array([self.phase / 6, self.d0 / 3, self.d1 / 3], dtype=np.float32)

    def key(self) -> tuple[int, int, int]:
        """(phase, d0, d1)."""
        return (self.phase, self.d0, self.d1)

    def action_to_string(self, action: int) -> str:
        """'keep', 'reroll', or the face rolled."""
        if self.current_player == CHANCE:
            return f"roll{action}"
        return ("keep", "reroll")[action]

    def parse_move(self, text: str) -> list[int]:
        """'keep' or 'reroll'."""
        if text in ("keep", "reroll"):
            return [("keep", "reroll").index(text)]
        raise NotationError("moves are keep or reroll")

    def __str__(self) -> str:
        return f"phase {self.phase} dice {self.d0} {self.d1}"


# p0 decides a then b, p1 decides c then d; p0's payoff PAYOFF[8a + 4b + 2c + d]. Minimax: a = 0 wins
# (a = 0, b = 0 wins whatever p1 does); reading the decisions by alternating depth picks a = 1.
PAYOFF = (1, 1, 1, 1, 0, -1, 1, -1, 1, -1, 0, 0, -1, 0, 0, 1)


class TwoStepGame(Game):
    """Each player makes two binary decisions in a row; then a table gives the payoff."""

    name = "twostep"
    num_actions = 2
    observation_shape = (4,)
    max_payoff = 1.0
    max_game_length = 4

    def initial_state(self) -> TwoStepState:
        """No decision made yet."""
        return TwoStepState(self, ())


class TwoStepState(State):
    """The decisions made so far."""

    def __init__(self, game: TwoStepGame, moves: tuple[int, ...]):
        self.game = game
        self.moves = moves

    @property
    def current_player(self) -> int:
        """Player 0 for decisions 1-2, player 1 for 3-4."""
        return TERMINAL if len(self.moves) == 4 else len(self.moves) // 2

    def legal_actions(self) -> list[int]:
        """0 or 1."""
        return [] if len(self.moves) == 4 else [0, 1]

    def apply(self, action: int) -> TwoStepState:
        """Add one decision."""
        if action not in self.legal_actions():
            raise self.illegal(action)
        return TwoStepState(self.game, self.moves + (action,))

    def returns(self) -> tuple[float, float]:
        """The table's payoff at the end."""
        if len(self.moves) < 4:
            return (0.0, 0.0)
        a, b, c, d = self.moves
        v = float(PAYOFF[8 * a + 4 * b + 2 * c + d])
        return (v, -v)

    def observation(self, player: int) -> np.ndarray:
        """The decisions, 0.5 for those not made."""
        return np.array(list(self.moves) + [0.5] * (4 - len(self.moves)), dtype=np.float32)

    def key(self) -> tuple[int, ...]:
        """The decisions."""
        return self.moves

    def action_to_string(self, action: int) -> str:
        """'0' or '1'."""
        return str(action)

    def parse_move(self, text: str) -> list[int]:
        """'0' or '1'."""
        if text in ("0", "1"):
            return [int(text)]
        raise NotationError("moves are 0 or 1")

    def __str__(self) -> str:
        return f"moves {self.moves}"


# A bandit: player 0 pulls one of len(WIN_PROBS) arms once; arm a wins (+1) with WIN_PROBS[a], else loses (-1).
WIN_PROBS = (0.3, 0.5, 0.8, 0.6, 0.45, 0.2, 0.7, 0.55)  # the best arm is 2 (value 0.6), then 6 (0.4)


class BanditGame(Game):
    """One decision (an arm), then a chance node: win or lose."""

    name = "bandit"
    num_actions = len(WIN_PROBS)
    observation_shape = (1,)
    max_payoff = 1.0
    has_chance = True
    max_game_length = 1

    def initial_state(self) -> BanditState:
        """No arm pulled."""
        return BanditState(self, -1, 0)


class BanditState(State):
    """arm -1: to choose; arm a >= 0 with result 0: the roll; result ±1: the end."""

    def __init__(self, game: BanditGame, arm: int, result: int):
        self.game, self.arm, self.result = game, arm, result

    @property
    def current_player(self) -> int:
        """0 to choose, chance after, terminal with a result."""
        return 0 if self.arm < 0 else CHANCE if self.result == 0 else TERMINAL

    def legal_actions(self) -> list[int]:
        """Every arm at the start."""
        return list(range(len(WIN_PROBS))) if self.arm < 0 else []

    def chance_outcomes(self) -> list[tuple[int, float]]:
        """Win (1) or lose (0)."""
        if self.current_player != CHANCE:
            return []
        return [(1, WIN_PROBS[self.arm]), (0, 1.0 - WIN_PROBS[self.arm])]

    def apply(self, action: int) -> BanditState:
        """Pull an arm, or roll its result."""
        if self.current_player == CHANCE:
            return BanditState(self.game, self.arm, 1 if action == 1 else -1)
        if action not in self.legal_actions():
            raise self.illegal(action)
        return BanditState(self.game, action, 0)

    def returns(self) -> tuple[float, float]:
        """±1 at the end."""
        return (float(self.result), -float(self.result))

    def observation(self, player: int) -> np.ndarray:
        """The arm pulled (-1 for none)."""
        return np.array([self.arm], dtype=np.float32)

    def key(self) -> tuple[int, int]:
        """(arm, result)."""
        return (self.arm, self.result)

    def action_to_string(self, action: int) -> str:
        """The arm's number."""
        return str(action)

    def parse_move(self, text: str) -> list[int]:
        """An arm's number."""
        if text.isdigit() and int(text) < len(WIN_PROBS):
            return [int(text)]
        raise NotationError(f"arms are 0..{len(WIN_PROBS) - 1}")

    def __str__(self) -> str:
        return f"arm {self.arm} result {self.result}"


def alternating_depth_best(state: State) -> int:
    """The first move a negamax that flips sides at every depth would pick (the bug MCTS must not have)."""

    def negamax(s: State, sign: float) -> float:
        if s.is_terminal():
            return sign * s.returns()[0]
        return max(-negamax(s.apply(a), -sign) for a in s.legal_actions())

    values = {a: -negamax(state.apply(a), -1.0) for a in state.legal_actions()}
    return max(values, key=values.get)


class HashEvaluator:
    """Deterministic, non-uniform priors and values: a function of each state's key (like a fixed network)."""

    def __init__(self) -> None:
        self.batch_sizes: list[int] = []

    def evaluate(self, states: Sequence[State]) -> tuple[np.ndarray, np.ndarray]:
        """(priors [N, A] from the key's hash, over all ids; values [N] in [-1, 1])."""
        self.batch_sizes.append(len(states))
        num_actions = states[0].game.num_actions
        priors = np.zeros((len(states), num_actions), dtype=np.float32)  # [N, A]
        values = np.zeros(len(states))  # [N]
        for i, s in enumerate(states):
            assert not s.is_chance() and not s.is_terminal(), "the search evaluated a chance or terminal node"
            r = random.Random(zlib.crc32(repr(s.key()).encode()))
            priors[i] = [r.random() + 0.01 for _ in range(num_actions)]
            values[i] = r.uniform(-1, 1)
        return priors, values


def check_visit_invariants(tree_root, fresh: bool = True) -> int:
    """Every node's visits add up: decision node = its own evaluation + children; chance = children.

    Returns how many nodes were checked. `fresh`: the root was searched from scratch (it too adds up).
    """
    from games import CHANCE as _CHANCE

    checked = 0
    stack = [(tree_root, True)]
    while stack:
        node, is_root = stack.pop()
        assert isinstance(node.visits, int)
        children = [c for c in node.children or [] if c is not None]
        total = sum(c.visits for c in children)
        if node.player == _CHANCE:
            assert node.visits == total, (node, total)
        elif node.player >= 0 and node.children is not None and (fresh or not is_root):
            assert node.visits == 1 + total, (node, total)
        checked += 1
        stack.extend((c, False) for c in children)
    return checked
