"""BatchedRolloutEvaluator against ground truth: exact random-playout values, the scalar evaluator, search."""

from __future__ import annotations

import argparse
import contextlib
import io
from functools import cache

import numpy as np
import pytest

import games
from games.backgammon import Backgammon
from mcts import MCTSConfig, RolloutEvaluator, search, search_batch
from mcts.batched_rollouts import BatchedRolloutEvaluator
from selfplay.bench import batched as bench

TTT = games.make("tictactoe")


def ttt(*moves: str) -> games.State:
    """A tic-tac-toe position from cell names, X first."""
    state = TTT.initial_state()
    for m in moves:
        state = state.apply(state.parse_move(m)[0])
    return state


@cache
def random_playout_value(state: games.State) -> float:
    """Exact expected return for player 0 of uniformly random play from `state` (the rollout's ground truth)."""
    if state.is_terminal():
        return state.returns()[0]
    legal = state.legal_actions()
    return sum(random_playout_value(state.apply(a)) for a in legal) / len(legal)


@pytest.mark.parametrize("tail", [0, 24])
def test_values_converge_to_the_exact_random_playout_value(tail: int) -> None:
    positions = [TTT.initial_state(), ttt("b2"), ttt("a1", "b2"), ttt("a3", "a2", "b3", "b2"), ttt("c1", "a1", "b1")]
    ev = BatchedRolloutEvaluator(rollouts=4000, seed=0, tail=tail)
    values = ev.values(positions)
    for state, v in zip(positions, values, strict=True):
        exact = random_playout_value(state)
        exact = exact if state.current_player == 0 else -exact
        assert abs(v - exact) < 4 / np.sqrt(4000), (state, v, exact)  # 4 standard errors at most (|return| <= 1)


def test_checkers_and_backgammon_values_agree_with_the_scalar_evaluator() -> None:
    """Mean playout returns from the same positions: batched and scalar rollouts within sampling error."""
    ch = games.make("checkers")
    bg = games.make("backgammon")
    for state, n in [(ch.initial_state(), 1500), (bg.initial_state().apply(Backgammon.roll_outcome(6, 1, True)), 800)]:
        batched = BatchedRolloutEvaluator(rollouts=n, seed=1).values([state])[0]
        scalar = RolloutEvaluator(rollouts=n, seed=1).values([state])[0]
        assert abs(batched - scalar) < 5 * np.sqrt(2 / n), (state, batched, scalar)


def test_cut_playouts_score_zero_and_priors_are_uniform_over_the_legal_actions() -> None:
    start = games.make("checkers").initial_state()
    ev = BatchedRolloutEvaluator(rollouts=3, seed=0, max_length=5)
    priors, values = ev.evaluate([start, start])
    assert values.tolist() == [0.0, 0.0]  # no checkers game ends within 5 decisions
    legal = start.legal_actions()
    assert np.allclose(priors[:, legal], 1 / len(legal)) and np.isclose(priors.sum(), 2.0)
    with pytest.raises(ValueError):
        BatchedRolloutEvaluator(rollouts=0)


def test_uct_with_batched_rollouts_finds_the_wins() -> None:
    # X to move wins at c3; after X's b1 instead, O to move wins at c2 (and X threatens c3).
    win = ttt("a3", "a2", "b3", "b2")
    block = ttt("a3", "a2", "b3", "b2", "b1")
    config = MCTSConfig(num_simulations=600, selection="uct", leaves_per_round=8)
    results = search_batch([win, block], BatchedRolloutEvaluator(seed=3), config, seeds=[1, 2])
    assert results[0].select_action() == win.parse_move("c3")[0]
    assert results[1].select_action() == block.parse_move("c2")[0]
    one = search(win, BatchedRolloutEvaluator(seed=4), MCTSConfig(num_simulations=300), seed=0)
    assert one.select_action() == win.parse_move("c3")[0]


def test_same_seed_same_values() -> None:
    start = games.make("checkers").initial_state()
    a = BatchedRolloutEvaluator(rollouts=50, seed=9).values([start])
    b = BatchedRolloutEvaluator(rollouts=50, seed=9).values([start])
    assert a == b


def test_bench_engines_batched_prints_the_table() -> None:
    args = argparse.Namespace(
        game=["tictactoe"], n=[1, 8], seconds=0.02, repeats=1, seed=0, mask=False, mcts=False, batched=True
    )
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert bench.run(args) == 0
    text = out.getvalue()
    assert "decisions/s" in text and "best n for tictactoe" in text and len(text.splitlines()) == 4
    args.mcts, args.sims, args.trees, args.leaves = True, 20, 2, 2
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert bench.run(args) == 0
    assert "tictactoe" in out.getvalue() and "batched" in out.getvalue()
