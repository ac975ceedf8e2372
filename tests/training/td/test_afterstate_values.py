"""`TDAgent.afterstate_values`: the batched 0-ply values rollouts use agree with the agent's own choice and values."""

from __future__ import annotations

import random

import numpy as np
import pytest

import games
from games.base import apply_all, sample_outcome
from mcts.rollout import first_best
from training.td.agent import load_agent

BG = games.make("backgammon")


def decision_nodes(n: int, seed: int) -> list:
    """Decision nodes of random play (fresh rolls, both players)."""
    rng = random.Random(seed)
    out, state = [], BG.initial_state()
    while len(out) < n:
        if state.is_terminal():
            state = BG.initial_state()
        elif state.is_chance():
            state = state.apply(sample_outcome(state, rng))
            out.append(state)
        else:
            state = rng.choice(state.distinct_turns()).afterstate
    return out


@pytest.fixture(scope="module")
def agent():
    return load_agent("builtin", BG, seed=0, ply=0)


def test_values_match_the_agents_play_and_evaluation(agent):
    nodes = decision_nodes(12, seed=1)
    batch = BG.afterstate_batch(nodes)
    players = np.array([nodes[k].current_player for k in batch.node.tolist()])
    values = agent.afterstate_values(batch, players)  # [M, 7]
    assert values.shape == (len(batch), 7)
    best = first_best(values[:, 0], batch.node, len(nodes))
    for node, j in zip(nodes, best.tolist(), strict=True):
        played = apply_all(node, agent.choose_turn(node))
        assert batch.state(j).key() == played.key()
        assert values[j, 0] == pytest.approx(agent.evaluate(node).value, abs=1e-5)
    # the equity is the levels' sum (wins minus losses) wherever the network, not an exact value, gave it
    assert np.allclose(values[:, 0], values[:, 1:4].sum(axis=1) - values[:, 4:7].sum(axis=1), atol=1e-5)
    assert agent.plays_afterstate_values()
    assert not load_agent("builtin", BG, seed=0, ply=1).plays_afterstate_values()
