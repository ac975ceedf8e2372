"""Rollouts (mcts/rollout.py): exact bear-off values, variance reduction, quasi-random dice, reproducibility."""

from __future__ import annotations

import functools
from collections import Counter

import numpy as np
import pytest

import games
from games.agent import Agent
from games.base import Afterstates, State
from mcts.minimax import MinimaxAgent
from mcts.rollout import (
    RolloutError,
    flip,
    quasi_random_outcome,
    rollout,
    rollout_many,
    start_player,
    strata,
    terminal_vector,
    value_width,
)
from training.td.agent import load_agent

BG = games.make("backgammon")


class ExactAgent(Agent):
    """A perfect evaluator where the game knows exact values (backgammon's bear-off database): plays and values by them."""

    def act(self, state: State) -> int:
        """Not used: the rollout plays from the batch (`plays_afterstate_values`)."""
        raise NotImplementedError

    def afterstate_values(self, batch: Afterstates, players: np.ndarray) -> np.ndarray:
        """[M, 7]: the exact equity and its probabilities (no gammons left in these positions)."""
        out = np.zeros((len(batch), value_width(BG)))
        for j in range(len(batch)):
            s, p = batch.state(j), int(players[j])
            if s.is_terminal():
                out[j] = terminal_vector(s, p, out.shape[1])
                continue
            v = s.game.exact_value(s, p)
            assert v is not None, "a position outside the bear-off database"
            out[j, 0], out[j, 1], out[j, 4] = v, (1 + v) / 2, (1 - v) / 2
        return out

    def plays_afterstate_values(self) -> bool:
        """Its plays maximise the exact values."""
        return True


@functools.cache
def exact_equity(state: State, player: int) -> float:
    """`player`'s exact expected payoff by exhaustive expectimax over the real game (the ground truth)."""

    @functools.cache
    def value(s: State) -> float:  # for player 0
        if s.is_terminal():
            return s.returns()[0]
        if s.is_chance():
            return sum(p * value(s.apply(o)) for o, p in s.chance_outcomes())
        sign = 1.0 if s.current_player == 0 else -1.0
        return sign * max(sign * value(t.afterstate) for t in s.distinct_turns())

    v = value(state)
    return v if player == 0 else -v


# X (player 0) to roll, one checker on its 6 point; O has one checker on its 1 point: X wins iff its roll sums to
# 6 or more (all but 11, 21, 31, 41, 32: 9 of 36), so P(X wins) = 27/36, equity 18/36.
ONE_ROLL = BG.from_points({6: 1}, {1: 1})
ONE_ROLL_EQUITY = 18 / 36
# A few rolls each, no gammons left: exact by expectimax.
FEW_ROLLS = BG.from_points({2: 1, 4: 1, 5: 1}, {1: 1, 3: 1, 4: 1})


def test_exact_values_by_hand_and_by_expectimax():
    assert exact_equity(ONE_ROLL, 0) == pytest.approx(ONE_ROLL_EQUITY)
    assert BG.exact_value(ONE_ROLL, 0) == pytest.approx(ONE_ROLL_EQUITY)


def test_quasi_random_first_roll_gives_the_exact_one_roll_value():
    # Every 36 trials have each first roll once: 27 wins, 9 losses, whatever the seed, with no variance reduction.
    for seed in (0, 5):
        r = rollout(ExactAgent(), ONE_ROLL, trials=36, seed=seed, variance_reduction=False)
        assert r.equity == pytest.approx(ONE_ROLL_EQUITY)
        assert r.player == 0


def test_perfect_evaluator_makes_every_variance_reduced_trial_exact():
    r = rollout(ExactAgent(), ONE_ROLL, trials=20, seed=1)
    assert np.allclose(r.values[:, 0], ONE_ROLL_EQUITY)
    probs = r.probabilities()
    assert probs["win"][0] == pytest.approx(27 / 36) and probs["lose"][0] == pytest.approx(9 / 36)


def test_bearoff_rollouts_agree_with_the_exact_value():
    exact = exact_equity(FEW_ROLLS, 0)
    plain = rollout(ExactAgent(), FEW_ROLLS, trials=432, seed=3, variance_reduction=False)
    assert plain.equity_se > 0.02  # plain Monte Carlo: real noise
    assert abs(plain.equity - exact) < 3 * plain.equity_se
    reduced = rollout(ExactAgent(), FEW_ROLLS, trials=72, seed=3)
    # The one-sided database is exact up to plays chosen for the least expected rolls: near-zero variance left.
    assert reduced.equity_se < 0.01
    assert abs(reduced.equity - exact) < 0.01


def test_truncated_rollout_takes_the_evaluators_value():
    exact = exact_equity(FEW_ROLLS, 0)
    r = rollout(ExactAgent(), FEW_ROLLS, trials=36, seed=2, truncate=1)
    assert (r.plies <= 1).all()
    assert abs(r.equity - exact) < 0.01
    with pytest.raises(RolloutError, match="truncate"):
        rollout(ExactAgent(), FEW_ROLLS, trials=2, truncate=-1)


def test_strata_and_quasi_random_dice():
    outcomes = ONE_ROLL.chance_outcomes()
    assert strata(outcomes) == 36
    assert strata(BG.initial_state().chance_outcomes()) == 30
    prob = dict(outcomes)
    for seed in (0, 9):
        for block in range(3):  # each first roll exactly 36 p times in every block of 36 trials
            firsts = Counter(outcomes[quasi_random_outcome(outcomes, i, 0, 36, 0.5, seed)][0]
                             for i in range(36 * block, 36 * block + 36))  # fmt: skip
            assert firsts == {o: round(36 * p) for o, p in prob.items()}
        pairs = Counter()
        for i in range(1296):
            first = quasi_random_outcome(outcomes, i, 0, 36, 0.3, seed)
            second = quasi_random_outcome(outcomes, i, 1, 36, 0.7, seed)
            pairs[(first, second)] += 1
        # every (first, second) pair of the 36 ordered dice once in 1296 trials: pair counts 1296 p q
        assert pairs == {(a, b): round(1296 * outcomes[a][1] * outcomes[b][1]) for a in range(21) for b in range(21)}
        for block in range(2):  # and each block of 36 trials sees every second roll 36 q times
            seconds = Counter(outcomes[quasi_random_outcome(outcomes, i, 1, 36, 0.5, seed)][0]
                              for i in range(36 * block, 36 * block + 36))  # fmt: skip
            assert seconds == {o: round(36 * p) for o, p in prob.items()}


def test_flip_and_terminal_vectors():
    v = np.array([0.5, 0.7, 0.2, 0.01, 0.3, 0.1, 0.0])
    assert np.allclose(flip(v), [-0.5, 0.3, 0.1, 0.0, 0.7, 0.2, 0.01])
    assert np.allclose(flip(flip(v)), v)
    won = BG.from_points({1: 1}, {1: 1}, dice=(1, 1))
    end = won.apply(won.legal_actions()[0])
    assert end.is_terminal()
    assert list(terminal_vector(end, 0, 7)) == [1, 1, 0, 0, 0, 0, 0]
    assert list(terminal_vector(end, 1, 7)) == [-1, 0, 0, 0, 1, 0, 0]


def test_start_player():
    assert start_player(ONE_ROLL) == 0
    assert start_player(BG.from_points({6: 1}, {1: 1}, player=1)) == 1
    assert start_player(BG.initial_state()) == 0  # the opening roll: no one on roll yet, player 0's view


def test_same_seed_same_result_and_cube_games_refused():
    a = rollout(ExactAgent(), FEW_ROLLS, trials=30, seed=4, variance_reduction=False)
    b = rollout(ExactAgent(), FEW_ROLLS, trials=30, seed=4, variance_reduction=False)
    c = rollout(ExactAgent(), FEW_ROLLS, trials=30, seed=5, variance_reduction=False)
    assert np.array_equal(a.values, b.values) and np.array_equal(a.plies, b.plies)
    assert not np.array_equal(a.values, c.values)
    cube = games.make("backgammon", cube="money")
    with pytest.raises(RolloutError, match="cubeless"):
        rollout(ExactAgent(), cube.initial_state(), trials=2)


def test_tictactoe_rollouts_without_chance_are_deterministic():
    game = games.make("tictactoe")
    r = rollout(MinimaxAgent(seed=0), game.initial_state(), trials=3, seed=0)
    assert r.values.shape == (3, value_width(game))
    assert np.all(r.values[:, 0] == 0) and r.equity_se == 0  # perfect play: a draw, every trial
    assert r.probabilities() == {"win": (0.0, 0.0), "lose": (0.0, 0.0)}
    assert (r.plies == 9).all()


@pytest.fixture(scope="module")
def td_agent() -> Agent:
    return load_agent("builtin", BG, seed=0, ply=0)


# A short contact position: each side has a checker back behind the other's home board.
CONTACT = BG.from_points({20: 1, 5: 2, 2: 1}, {22: 1, 6: 2, 4: 1})


def test_variance_reduction_lowers_the_standard_error_and_stays_unbiased(td_agent):
    plain = rollout(td_agent, CONTACT, trials=144, seed=7, variance_reduction=False)
    reduced = rollout(td_agent, CONTACT, trials=144, seed=7)
    assert plain.equity_se >= 1.5 * reduced.equity_se, (plain.equity_se, reduced.equity_se)
    combined = (plain.equity_se**2 + reduced.equity_se**2) ** 0.5
    assert abs(plain.equity - reduced.equity) < 3 * combined
    # the same seed plays the same games: each reduced trial is its plain result minus the luck it gave back
    assert np.allclose(plain.values[:, 0], reduced.values[:, 0] + reduced.luck[:, 0])
    assert abs(reduced.luck[:, 0].mean()) < 3 * reduced.luck[:, 0].std(ddof=1) / 144**0.5  # the luck: mean zero
    probs = reduced.probabilities()
    assert probs is not None and probs["win"][0] + probs["lose"][0] == pytest.approx(1.0, abs=0.01)


def test_many_positions_in_one_batch_match_their_own_rollouts():
    states = [ONE_ROLL, FEW_ROLLS, BG.from_points({6: 1}, {1: 1}, player=1)]
    many = rollout_many(ExactAgent(), states, trials=24, seed=2, variance_reduction=False)
    for state, r in zip(states, many, strict=True):
        alone = rollout(ExactAgent(), state, trials=24, seed=2, variance_reduction=False)
        assert np.array_equal(r.values, alone.values) and r.player == alone.player
    assert many[2].player == 1 and many[2].equity == pytest.approx(0.5)
    assert rollout_many(ExactAgent(), [], trials=3) == []


def test_a_searching_agent_plays_by_act_and_its_static_values_give_the_luck():
    searcher = load_agent("builtin", BG, seed=0, ply=1)  # the shipped defaults: exact=true, the bear-off database
    assert not searcher.plays_afterstate_values()
    r = rollout(searcher, FEW_ROLLS, trials=12, seed=0)
    assert abs(r.equity - exact_equity(FEW_ROLLS, 0)) < 0.01 and r.equity_se < 0.01
