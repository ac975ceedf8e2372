"""Model-free tabular learners: each beats random, Q-learning approaches the DP optimum, seeds, identities."""

import functools

import numpy as np
import pytest

import games
from training.tabular import METHODS, TabularConfig, enumerate_states, train

GAME = games.make("tictactoe")


def score(row: dict) -> float:
    """P(win) - P(loss) against random, averaged over both sides (a random player scores 0)."""
    return row["random_win"] - row["random_loss"]


@pytest.mark.parametrize("method", METHODS)
def test_each_method_beats_random_after_a_short_run(method):
    result = train(GAME, TabularConfig(method=method, games=3000, eval_every=1500, seed=11))
    first, last = result.curve[0], result.curve[-1]
    assert [r["games"] for r in result.curve] == [0, 1500, 3000]
    assert score(last) > 0.4 and score(last) > score(first) + 0.2
    assert last["random_win"] > 2 * last["random_loss"]


def test_q_learning_greedy_policy_converges_toward_the_dp_optimum():
    # Off-policy: a uniformly random behaviour policy, 1/n step sizes, learning over symmetry classes.
    cfg = TabularConfig(
        method="qlearning", games=12000, eval_every=4000, epsilon=1.0, epsilon_end=1.0, alpha=0.0, symmetry=True
    )
    fractions = [r["optimal_fraction"] for r in train(GAME, cfg).curve]
    assert fractions == sorted(fractions)  # rises at every measurement
    assert fractions[0] < 0.6 and fractions[-1] > 0.9


def test_monte_carlo_with_sample_averages_estimates_the_random_policys_values():
    # With ε = 1 the learner plays uniformly at random; every-visit MC with α = 1/n then averages
    # returns, so the value of each opening move approaches its exact value under random play
    # (about 2,700 samples per class of opening move: corner, edge, centre; standard error ~0.02).
    cfg = TabularConfig(
        method="mc", games=8000, eval_every=8000, epsilon=1.0, epsilon_end=1.0, alpha=0.0, symmetry=True
    )
    result = train(GAME, cfg)
    space = enumerate_states(GAME)
    exact: dict[int, float] = {}

    @functools.cache
    def random_value(row: int, p: int) -> float:
        """Expected payoff for p when both sides play uniformly at random from `row`."""
        if space.terminal[row]:
            return float(space.returns[row, p])
        kids = space.child[row][space.child[row] >= 0]
        return float(np.mean([random_value(int(k), p) for k in kids]))

    start = GAME.initial_state()
    for a in start.legal_actions():
        exact[a] = random_value(space.row(start.apply(a)), 0)
    learned = result.q[space.row(start)]
    for a, v in exact.items():
        assert learned[a] == pytest.approx(v, abs=0.08)
    assert max(exact, key=exact.get) == 4 == int(np.nanargmax(learned))  # the centre is best against random


def test_self_play_learns_to_beat_random():
    result = train(GAME, TabularConfig(method="td0", games=4000, eval_every=4000, opponent="self", seed=2))
    assert score(result.curve[-1]) > score(result.curve[0]) + 0.2


def test_runs_are_reproducible_from_the_seed():
    a = train(GAME, TabularConfig(method="sarsa", games=500, eval_every=500, seed=4))
    b = train(GAME, TabularConfig(method="sarsa", games=500, eval_every=500, seed=4))
    c = train(GAME, TabularConfig(method="sarsa", games=500, eval_every=500, seed=5))
    assert np.array_equal(a.q, b.q, equal_nan=True)
    assert not np.array_equal(a.q, c.q, equal_nan=True)


def test_n_step_td_with_long_n_is_monte_carlo_and_td_lambda_spans_td0_to_mc():
    def q(method: str, **kw) -> np.ndarray:
        return train(GAME, TabularConfig(method=method, games=800, eval_every=800, seed=6, **kw)).q

    mc, td0 = q("mc"), q("td0")
    assert np.array_equal(q("tdn", n=9), mc, equal_nan=True)  # n beyond the episode: the MC return
    assert np.array_equal(q("tdlambda", lam=0.0), td0, equal_nan=True)  # λ = 0: TD(0)
    assert np.nanmax(np.abs(q("tdlambda", lam=1.0) - mc)) < 1e-12  # λ = 1: MC (in this episodic task)
    assert np.nanmax(np.abs(mc - td0)) > 0.01  # and the two really differ


def test_bad_configs_are_refused():
    with pytest.raises(ValueError, match="unknown method"):
        train(GAME, TabularConfig(method="dqn"))
    with pytest.raises(ValueError, match="epsilon"):
        train(GAME, TabularConfig(epsilon=1.5))
    with pytest.raises(ValueError, match="unknown tabular config keys"):
        TabularConfig.from_dict({"games": 3, "learning_rate": 0.1})
