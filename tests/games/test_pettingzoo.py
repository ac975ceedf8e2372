"""PettingZoo's own API test on every registered game, and the env's conventions."""

import numpy as np
import pytest
from pettingzoo.test import api_test

import games
from games.pettingzoo import env


@pytest.mark.parametrize("name", games.names())
def test_pettingzoo_api_test_passes(name):
    api_test(env(name), num_cycles=1000, verbose_progress=False)


def test_tictactoe_env_plays_a_win_with_payoff_rewards():
    e = env("tictactoe", render_mode="ansi")
    e.reset(seed=0)
    # X: a3 b3 c3 (ids 0 1 2), O: a1 b1 (ids 6 7)
    for action in [0, 6, 1, 7, 2]:
        e.step(action)
    assert e.terminations == {"player_0": True, "player_1": True}
    assert e.rewards == {"player_0": 1.0, "player_1": -1.0}
    assert "X wins" in e.render()


def test_mask_is_the_legal_actions_for_the_agent_to_move_only():
    e = env("tictactoe")
    e.reset(seed=0)
    e.step(4)  # X takes b2
    assert e.agent_selection == "player_1"
    mask = e.observe("player_1")["action_mask"]
    assert mask.dtype == np.int8 and mask.tolist() == [1, 1, 1, 1, 0, 1, 1, 1, 1]
    assert e.observe("player_0")["action_mask"].sum() == 0
    # player_1's own plane (0) is empty, its opponent's plane has b2
    assert e.observe("player_1")["observation"][1, 1, 1] == 1.0


def test_illegal_action_raises_the_game_error():
    e = env("tictactoe")
    e.reset(seed=0)
    e.step(4)
    with pytest.raises(games.IllegalActionError, match="illegal action 4"):
        e.step(4)
