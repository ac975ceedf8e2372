"""The single-agent Gymnasium env: passes Gymnasium's checker, plays by the rules."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import games
from games.gymnasium import ENV_IDS, env
from selfplay.agents import make_agent


@pytest.mark.parametrize("name", games.names())
def test_gymnasium_check_env_passes(name):
    check_env(env(name, seed=0), skip_render_check=True)


def test_illegal_action_ends_the_episode_with_a_loss():
    e = env("tictactoe", seed=0)
    obs, info = e.reset(seed=0)
    assert info["action_mask"].sum() == 9  # the learner (X) moves first on an empty board
    obs, reward, terminated, truncated, info = e.step(4)
    occupied = [a for a in range(9) if info["action_mask"][a] == 0]
    obs, reward, terminated, truncated, info = e.step(occupied[0])
    assert (reward, terminated, truncated, info["illegal_action"]) == (-1.0, True, False, True)


def test_minimax_opponent_never_loses_to_a_random_learner():
    game = games.make("tictactoe")
    e = env("tictactoe", opponent=make_agent("minimax", game, seed=1), seed=3, player=1)
    rng = np.random.default_rng(0)
    for episode in range(30):
        obs, info = e.reset(seed=episode)
        terminated = False
        while not terminated:
            action = int(rng.choice(np.flatnonzero(info["action_mask"])))
            obs, reward, terminated, _, info = e.step(action)
        assert reward <= 0.0


def test_learner_as_second_player_sees_the_opponents_first_mark():
    e = env("tictactoe", seed=5, player=1)
    obs, info = e.reset(seed=5)
    assert obs[0].sum() == 0 and obs[1].sum() == 1  # own plane empty, opponent's one mark
    assert info["action_mask"].sum() == 8


def test_same_seed_same_episode():
    def episode(seed):
        e = env("tictactoe")
        obs, info = e.reset(seed=seed)
        seen = [obs.copy()]
        done = False
        while not done:
            obs, _, done, _, info = e.step(int(np.flatnonzero(info["action_mask"])[0]))
            seen.append(obs.copy())
        return np.stack(seen)

    assert np.array_equal(episode(11), episode(11))


@pytest.mark.parametrize("env_id, name", sorted(ENV_IDS.items()))
def test_the_envs_are_registered_with_gymnasium(env_id, name):
    """Issue 16.18: gymnasium.make("selfplay/TicTacToe-v0", opponent="random") works after importing the module."""
    env = gymnasium.make(env_id, opponent="random", seed=0)
    obs, info = env.reset(seed=0)
    assert env.unwrapped.game.name == name and obs.shape == env.unwrapped.game.observation_shape
    assert info["action_mask"].sum() > 0
    env.close()
