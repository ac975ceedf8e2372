"""n-step value targets by hand, unroll batches past the end of a game, and the window's files."""

import numpy as np

from training.muzero import buffer as replay
from training.muzero.selfplay import Trajectory


def toy(length=4, obs_size=2, actions=3):
    """A 4-decision toy game: players 0, 1, 1, 0 (player 1 moves twice), player 0 wins at the last step."""
    return Trajectory(
        obs=np.arange((length + 1) * obs_size, dtype=np.float32).reshape(length + 1, obs_size),
        actions=np.array([0, 1, 2, 0]), policies=np.eye(actions, dtype=np.float32)[[0, 1, 2, 0]],
        values=np.array([0.1, 0.2, 0.3, 0.4], dtype=np.float32), rewards=np.array([0, 0, 0, 1], dtype=np.float32),
        switch=np.array([1, 0, 1, 1], dtype=np.float32), players=np.array([0, 1, 1, 0], dtype=np.int8), outcome=1.0,
    )  # fmt: skip


def test_nstep_targets_of_a_four_step_toy_game_by_hand():
    g = toy()
    # signs s = 1 - 2 * switch = [-1, +1, -1, -1]; z_t = r_t + s_t r_{t+1} + s_t s_{t+1} v_{t+2} (n = 2)
    #   z0 = 0 + (-1)(0) + (-1)(+1)(0.3) = -0.3    (decision 2 is player 1's: its 0.3 is -0.3 to player 0)
    #   z1 = 0 + (+1)(0) + (+1)(-1)(0.4) = -0.4    (player 1 moves again: no sign at decision 1)
    #   z2 = 0 + (-1)(1) + 0             = -1      (player 0's win is player 1's loss)
    #   z3 = 1                                     (the end is absorbing: nothing after it)
    assert np.allclose(replay.nstep_targets(g.rewards, g.values, g.switch, 2), [-0.3, -0.4, -1.0, 1.0])
    # n = 1: one reward, then the next root value in this mover's view
    assert np.allclose(replay.nstep_targets(g.rewards, g.values, g.switch, 1), [-0.2, 0.3, -0.4, 1.0])
    # n >= the game's length: the outcome in each mover's view
    assert np.allclose(replay.nstep_targets(g.rewards, g.values, g.switch, 9), [1, -1, -1, 1])


def test_a_batch_past_the_end_is_masked_and_absorbing():
    window = replay.Window(100, td_steps=9)
    window.add(1, [toy()])
    rng = np.random.default_rng(0)
    b = window.sample(64, unroll=3, num_actions=3, rng=rng)
    last = np.flatnonzero(b.obs[:, 0] == 6.0)[0]  # a sample at decision 3, the last one
    assert b.policy_mask[last].tolist() == [1, 0, 0, 0] and b.step_mask[last].tolist() == [1, 0, 0]
    assert b.value[last].tolist() == [1, 0, 0, 0] and b.reward[last].tolist() == [1, 0, 0]
    assert b.next_obs[last, 0].tolist() == [8.0, 9.0]  # the final observation, for the chance encoder
    first = np.flatnonzero(b.obs[:, 0] == 0.0)[0]
    assert b.actions[first].tolist() == [0, 1, 2] and b.switch[first].tolist() == [1, 0, 1]
    assert np.allclose(b.value[first], [1, -1, -1, 1])


def test_the_window_keeps_the_newest_whole_games_and_round_trips_its_files(tmp_path):
    window = replay.Window(6, td_steps=9)
    window.add(1, [toy()])
    window.add(2, [toy(), toy()])
    assert window.iterations == {2} and len(window) == 8  # the oldest game dropped: 4 + 4 >= 6 without it
    replay.save_iteration(tmp_path, 2, [toy(), toy()])
    loaded = replay.load_iteration(tmp_path, 2)
    assert len(loaded) == 2 and all(np.array_equal(g.obs, toy().obs) for g in loaded)
    assert loaded[1].outcome == 1.0 and np.array_equal(loaded[1].switch, toy().switch)
    replay.truncate(tmp_path, 1)
    assert not list(tmp_path.glob("*.npz"))
