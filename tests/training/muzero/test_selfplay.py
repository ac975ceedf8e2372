"""Self-play records the mover's view, the switch of movers across multi-step turns and chance, and the reward."""

import numpy as np
import pytest

import games
from training.muzero.config import MuZeroConfig, NetConfig
from training.muzero.net import NumpyModel, make_net
from training.muzero.selfplay import play_game, symmetric_trajectories

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py


def tiny(name, *sets):
    cfg = MuZeroConfig(game=name).with_overrides(["mcts.sims=3", "net.hidden=8", "net.latent=8", *sets])
    return cfg, games.make(name)


def test_a_tictactoe_game_alternates_movers_and_rewards_the_last_mover():
    cfg, game = tiny("tictactoe")
    model = NumpyModel(make_net(game, NetConfig(8, 8, 2)))
    g = play_game(game, model, cfg, np.random.default_rng(0))
    t = len(g)
    assert g.obs.shape == (t + 1, 18) and g.policies.shape == (t, 9)
    assert g.players.tolist() == [i % 2 for i in range(t)] and g.switch.tolist() == [1.0] * t
    assert np.allclose(g.policies.sum(1), 1.0) and g.rewards[:-1].tolist() == [0.0] * (t - 1)
    assert g.rewards[-1] == (g.outcome if g.players[-1] == 0 else -g.outcome)
    state = game.initial_state()  # replaying the actions gives the stored observations (the mover's view)
    for i, a in enumerate(g.actions):
        assert np.array_equal(state.observation(state.current_player).reshape(-1), g.obs[i])
        assert a in state.legal_actions()
        state = state.apply(int(a))
    assert state.is_terminal() and state.returns()[0] == g.outcome


def test_a_backgammon_game_has_multi_step_turns_and_stores_no_dice_outcomes():
    cfg, game = tiny("backgammon", "selfplay.max_decisions=40")
    model = NumpyModel(make_net(game, NetConfig(8, 8, 4)))
    g = play_game(game, model, cfg, np.random.default_rng(1))
    assert len(g) == 40 and g.outcome == 0.0 and not g.rewards.any()  # adjudicated: a draw
    # the same player acts again within a turn (switch 0), the turn passes through the dice (switch 1)
    assert set(g.switch[:-1].tolist()) == {0.0, 1.0}
    changes = np.flatnonzero(g.players[1:] != g.players[:-1])
    assert np.array_equal(np.flatnonzero(g.switch[:-1]), changes)
    assert g.obs.shape == (41, 204)  # observations only: the dice are in them, not stored beside them


def test_symmetric_copies_of_a_game_replay_in_the_real_game():
    cfg, game = tiny("tictactoe")
    g = play_game(game, NumpyModel(make_net(game, NetConfig(8, 8, 2))), cfg, np.random.default_rng(2))
    copies = symmetric_trajectories(game, g)
    assert len(copies) == 8 and np.array_equal(copies[0].obs, g.obs) and np.array_equal(copies[0].actions, g.actions)
    for c in copies:  # one symmetry for the whole game: its actions are legal and give its observations
        state = game.initial_state()
        for t, a in enumerate(c.actions):
            assert np.array_equal(state.observation(state.current_player).reshape(-1), c.obs[t])
            assert c.policies[t, a] == g.policies[t, g.actions[t]]
            state = state.apply(int(a))
        assert state.is_terminal() and np.array_equal(c.rewards, g.rewards)
    backgammon = games.make("backgammon")
    cfg, _ = tiny("backgammon", "selfplay.max_decisions=3")
    bg = play_game(backgammon, NumpyModel(make_net(backgammon, NetConfig(8, 8, 4))), cfg, np.random.default_rng(0))
    assert symmetric_trajectories(backgammon, bg) == [bg]  # no symmetries: the game alone
