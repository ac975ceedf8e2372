"""Gumbel root search (mcts/gumbel.py, root_selection='gumbel'): the halving schedule, completed q, bandits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcts import MCTSConfig, search
from mcts import gumbel as gb
from tests.mcts.testgames import WIN_PROBS, BanditGame

BANDIT = BanditGame()


class UniformEvaluator:
    """Uniform priors, value 0: the search must find the arms' values by visiting them."""

    def evaluate(self, states):
        priors = np.full((len(states), BANDIT.num_actions), 1.0 / BANDIT.num_actions, dtype=np.float32)
        return priors, np.zeros(len(states))


def test_sequential_halving_schedule_by_hand():
    # m = 4, n = 8: two phases; phase 1 gives each of the 4 one visit (8 // (2 * 4) = 1), phase 2 gives
    # the best 2 two visits each (8 // (2 * 2)); the schedule is each visit's count before it is made
    assert gb.considered_visits(4, 8) == [0, 0, 0, 0, 1, 1, 2, 2]
    assert gb.considered_visits(2, 5) == [0, 0, 1, 1, 2]
    assert gb.considered_visits(1, 3) == [0, 1, 2]
    schedule = gb.considered_visits(16, 64)
    assert len(schedule) == 64 and schedule[:16] == [0] * 16


def test_completed_q_and_the_improved_policy_by_hand():
    priors, q, visits, raw = [0.5, 0.3, 0.2], [0.4, -0.2, 0.0], [3, 1, 0], 0.1
    # v_mix = (0.1 + 4 * (0.5 * 0.4 + 0.3 * -0.2) / 0.8) / 5 = (0.1 + 0.7) / 5 = 0.16
    assert gb.mixed_value(raw, priors, q, visits) == pytest.approx(0.16)
    completed = gb.completed_q(raw, priors, q, visits)
    assert completed == pytest.approx([0.4, -0.2, 0.16])
    # min-max to [0, 1]: [1, 0, 0.6], times (50 + 3) * 0.1
    sig = gb.sigma(completed, visits, 50.0, 0.1)
    assert sig == pytest.approx([5.3, 0.0, 3.18])
    pi = gb.improved_policy(gb.logits_of(priors), sig)
    z = [0.5 * math.exp(5.3), 0.3, 0.2 * math.exp(3.18)]
    assert pi == pytest.approx([x / sum(z) for x in z])
    assert gb.mixed_value(raw, priors, q, [0, 0, 0]) == raw  # nothing visited: the network's value


def test_without_noise_sequential_halving_finds_the_best_arm():
    config = MCTSConfig(num_simulations=64, selection="puct", root_selection="gumbel", gumbel_k=8, gumbel_noise=False)
    result = search(BANDIT.initial_state(), UniformEvaluator(), config, seed=0)
    best = int(np.argmax(WIN_PROBS))
    assert result.gumbel_action == best and result.select_action(1.0) == best
    assert sum(result.visits) == 63 and min(result.visits) >= 1  # the root's evaluation is the 64th; all 8 tried
    target = result.policy_target()
    assert target.sum() == pytest.approx(1.0) and int(np.argmax(target)) == best
    # the arms the halving dropped early have fewer visits than the finalists
    assert result.visits[best] == max(result.visits)


def test_gumbel_considers_only_m_arms_and_picks_among_them():
    config = MCTSConfig(num_simulations=32, selection="puct", root_selection="gumbel", gumbel_k=2)
    for seed in range(5):
        result = search(BANDIT.initial_state(), UniformEvaluator(), config, seed=seed)
        visited = [a for a, v in zip(result.actions, result.visits, strict=True) if v > 0]
        assert len(visited) == 2 and result.gumbel_action in visited
        # the better of the two considered arms is played (32 visits pin their values down)
        assert result.gumbel_action == max(visited, key=lambda a: WIN_PROBS[a])


def test_gumbel_needs_puct():
    with pytest.raises(ValueError, match="needs selection='puct'"):
        MCTSConfig(selection="uct", root_selection="gumbel")
    with pytest.raises(ValueError, match="root_selection must be one of"):
        MCTSConfig(selection="puct", root_selection="halving")


def test_batched_gumbel_searches_equal_sequential_ones():
    from mcts import search_batch

    config = MCTSConfig(num_simulations=24, selection="puct", root_selection="gumbel", gumbel_k=4)
    states = [BANDIT.initial_state()] * 3
    batched = search_batch(states, UniformEvaluator(), config, seeds=[1, 2, 3])
    for seed, got in zip([1, 2, 3], batched, strict=True):
        alone = search(BANDIT.initial_state(), UniformEvaluator(), config, seed=seed)
        assert (got.visits, got.gumbel_action) == (alone.visits, alone.gumbel_action)
        assert got.improved == pytest.approx(alone.improved)


def test_policy_target_pruning_by_hand():
    from mcts.search import prune_forced

    # N = 100 root visits, c_puct = 1.25, k = 2; the best child (60 visits) scores
    # 0.2 + 1.25 * 0.5 * 10 / 61 = 0.30246.
    # child 1 (P 0.3, Q 0.1, 25 visits): forced sqrt(60) = 7.746 -> floor 17.254; staying below the best needs
    #   0.1 + 3.75 / (1 + n) < 0.30246 -> n > 17.522: it keeps 17.522
    # child 2 (P 0.2, Q -0.3, 15 visits): forced sqrt(40) = 6.325 -> floor 8.675 binds (PUCT needs only n > 3.15)
    pruned = prune_forced([60, 25, 15], [0.2, 0.1, -0.3], [0.5, 0.3, 0.2], 1.25, 2.0)
    best = 0.2 + 1.25 * 0.5 * 10 / 61
    assert pruned[0] == 60
    assert pruned[1] == pytest.approx(3.75 / (best - 0.1) - 1)
    assert pruned[2] == pytest.approx(15 - math.sqrt(40))
    # a child whose visits were all forced (2 <= sqrt(2 * 0.05 * 100)) and that PUCT never wanted is pruned away
    assert prune_forced([90, 2, 8], [0.5, -0.5, 0.1], [0.6, 0.05, 0.35], 1.25, 2.0)[1] == 0.0


def test_forced_playouts_visit_every_arm_enough_and_the_target_prunes_them():
    config = MCTSConfig(num_simulations=200, selection="puct", forced_playouts=2.0)
    result = search(BANDIT.initial_state(), UniformEvaluator(), config, seed=0)
    total = sum(result.visits)
    for v in result.visits:  # sqrt(2 * 1/8 * N) forced visits each, up to the last round's shortfall
        assert v >= math.sqrt(2 * 0.125 * total) - 1
    target = result.policy_target()
    assert target.sum() == pytest.approx(1.0)
    shares = np.asarray(result.visits) / total
    best = int(np.argmax(WIN_PROBS))
    assert target[best] > shares[best]  # pruning moves mass to the best arm
    plain = search(
        BANDIT.initial_state(), UniformEvaluator(), MCTSConfig(num_simulations=200, selection="puct"), seed=0
    )
    assert plain.pruned is None and np.allclose(plain.policy_target(), plain.policy(1.0))
