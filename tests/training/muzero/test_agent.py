"""The `muzero:` agent: its spec errors are one line, it plays legal moves, and its search is deterministic."""

import pytest

import games
from games.agent import AgentSpecError
from selfplay.agents import make_agent
from training.checkpoints import CheckpointError
from training.muzero.config import MuZeroConfig
from training.muzero.loop import save_net
from training.muzero.net import make_net

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py
GAME = games.make("tictactoe")


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    path = tmp_path_factory.mktemp("mz") / "best.pt"
    cfg = MuZeroConfig().with_overrides(["net.hidden=8", "net.latent=8", "net.codebook_size=2", "eval.sims=6"])
    save_net(path, cfg, make_net(GAME, cfg.net).state_dict(), 0)
    return path


def test_muzero_spec_errors_are_one_line(checkpoint, tmp_path):
    with pytest.raises(AgentSpecError, match="agent 'muzero' needs an argument, e.g. muzero:PATH"):
        make_agent("muzero", GAME)
    with pytest.raises(AgentSpecError, match="has no option 'simz'; options: sims=<int >= 0>, c=<float > 0>"):
        make_agent(f"muzero:{checkpoint},simz=3", GAME)
    with pytest.raises(AgentSpecError, match="option sims='-1' must be >= 0"):
        make_agent(f"muzero:{checkpoint},sims=-1", GAME)
    with pytest.raises(AgentSpecError, match="option c='0' must be > 0"):
        make_agent(f"muzero:{checkpoint},c=0", GAME)
    with pytest.raises((AgentSpecError, CheckpointError), match="no checkpoint file"):
        make_agent(f"muzero:{tmp_path / 'nope.pt'}", GAME)
    with pytest.raises((AgentSpecError, CheckpointError), match="checkpoint for 'tictactoe', not 'checkers'"):
        make_agent(f"muzero:{checkpoint}", games.make("checkers"))


def test_the_agent_plays_legal_moves_with_and_without_search(checkpoint):
    searching = make_agent(f"muzero:{checkpoint}", GAME, seed=0)
    assert searching.params.sims == 6  # the run's eval.sims
    bare = make_agent(f"muzero:{checkpoint},sims=0", GAME, seed=0)
    state = GAME.initial_state()
    while not state.is_terminal():
        for agent in (searching, bare):
            assert agent.act(state) in state.legal_actions()
        info = searching.evaluate(state)
        assert sum(n for _, n in info.top) <= 6 and info.unit == "visits"
        assert searching.act(state) == searching.act(state)  # no noise: the same search each time
        state = state.apply(searching.act(state))
    policy = bare.policy(GAME.initial_state())
    assert set(policy) == set(range(9))


def test_a_network_trained_with_hand_features_plays_plain_backgammon(tmp_path):
    """The checkpoint records the run's game options; the agent encodes plain backgammon's states with them."""
    path = tmp_path / "bg.pt"
    cfg = MuZeroConfig().with_overrides(
        ['game="backgammon,features=hand"', "net.hidden=8", "net.latent=8", "net.codebook_size=2", "eval.sims=4"]
    )
    trained = games.make("backgammon", features="hand")
    save_net(path, cfg, make_net(trained, cfg.net).state_dict(), 0)
    plain = games.make("backgammon")
    agent = make_agent(f"muzero:{path},sims=4", plain, seed=0)
    roll = plain.initial_state().chance_outcomes()[3][0]  # an opening roll
    state, same = plain.initial_state().apply(roll), trained.initial_state().apply(roll)
    assert agent.observe(state).shape == (223,)
    assert (agent.observe(state) == same.observation(same.current_player)).all()  # what the network was trained on
    assert agent.act(state) in state.legal_actions()
