"""AlphaZero: net shapes and masking per game, symmetry augmentation, config, the az: agent, one tiny iteration per game."""

import json
import random

import numpy as np
import pytest
import torch

import games
from games.base import sample_outcome
from selfplay.agents import AgentSpecError, make_agent
from selfplay.arena.store import Store
from selfplay.trainers.alphazero import make_evaluator
from training.alphazero.config import AlphaZeroConfig, load_config, to_toml
from training.alphazero.loop import train_run
from training.alphazero.net import (
    InferenceNet,
    NetConfig,
    NetEvaluator,
    encode,
    fold_batch_norm,
    head_value,
    level_targets,
    make_net,
)
from training.alphazero.selfplay import augment, lambda_returns, play_games
from training.checkpoints import CheckpointError

GAMES = ("tictactoe", "checkers", "backgammon")
TINY_NET = NetConfig(channels=8, blocks=1, value_hidden=8)
BASELINES = {
    "tictactoe": '["random", "minimax"]',
    "checkers": '["random", "alphabeta:depth=1"]',
    "backgammon": '["pubeval"]',
}


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py


def decision_states(game, n, seed):
    """Up to n decision states from random playouts (chance outcomes sampled)."""
    rng = random.Random(seed)
    out = []
    while len(out) < n:
        s = game.initial_state()
        while not s.is_terminal() and len(out) < n:
            if s.is_chance():
                s = s.apply(sample_outcome(s, rng))
                continue
            out.append(s)
            s = s.apply(rng.choice(s.legal_actions()))
    return out


def tiny(game: str, *more: str) -> AlphaZeroConfig:
    """A config small enough for `make test`."""
    sets = [f'game="{game}"', "iterations=1", "net.channels=8", "net.blocks=1", "net.value_hidden=8", "mcts.sims=4",
            "selfplay.games=2", "selfplay.workers=1", "selfplay.parallel_games=2", "selfplay.max_decisions=30",
            "train.batch_size=16", "train.buffer_size=4000", "train.steps=2", "eval.sims=2", "eval.games=2",
            "eval.best_games=2", "eval.gating=true", f"eval.baselines={BASELINES[game]}", *more]  # fmt: skip
    return load_config(None, sets)


@pytest.mark.parametrize("name", GAMES)
def test_net_shapes_and_masking(name):
    game = games.make(name)
    net = make_net(game, TINY_NET, seed=0).eval()
    states = decision_states(game, 7, seed=1)
    obs, mask = encode(states)
    assert obs.shape == (7, *game.observation_shape) and mask.shape == (7, game.num_actions)
    logits, value = net(torch.from_numpy(obs), torch.from_numpy(mask))
    assert logits.shape == (7, game.num_actions) and value.shape == (7,)
    assert bool((value.abs() <= 1).all())
    priors, values = NetEvaluator(net).evaluate(states)
    assert priors.shape == (7, game.num_actions) and values.shape == (7,)
    for s, p in zip(states, priors, strict=True):
        legal = s.legal_actions()
        assert p[legal].sum() == pytest.approx(1.0, abs=1e-5)
        off = np.ones(game.num_actions, bool)
        off[legal] = False
        assert (p[off] == 0).all()  # illegal actions get exactly zero prior


def with_batch_norm_statistics(net, seed):
    """`net` (eval mode) with random batch-norm statistics and affine terms, as a trained net has."""
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for m in net.modules():
            if isinstance(m, torch.nn.BatchNorm1d | torch.nn.BatchNorm2d):
                m.running_mean.copy_(torch.randn(m.num_features, generator=gen) * 0.5)
                m.running_var.copy_(torch.rand(m.num_features, generator=gen) * 2 + 0.1)
                m.weight.copy_(torch.randn(m.num_features, generator=gen) * 0.5 + 1)
                m.bias.copy_(torch.randn(m.num_features, generator=gen) * 0.2)
    return net.eval()


@pytest.mark.parametrize(
    "name,pool,head",
    [("checkers", 0, "scalar"), ("checkers", 2, "scalar"), ("backgammon", 0, "scalar"), ("backgammon", 0, "levels"),
     ("checkers", 0, "levels")],
)  # fmt: skip
def test_inference_net_is_the_network_with_batch_norm_folded(name, pool, head):
    game = games.make(name)
    config = NetConfig(channels=16, blocks=2, value_hidden=8, global_pool=pool, value_head=head)
    net = with_batch_norm_statistics(make_net(game, config, seed=3), 4)
    obs, mask = encode(decision_states(game, 24, seed=5))
    with torch.inference_mode():
        logits, value = net(torch.from_numpy(obs), torch.from_numpy(mask))
    ref_p, ref_v = torch.softmax(logits, -1).numpy(), value.double().numpy()
    folded = fold_batch_norm(net)
    assert not any(isinstance(m, torch.nn.BatchNorm1d | torch.nn.BatchNorm2d) for m in folded.modules())
    p, v = InferenceNet(net)(obs, mask)
    assert p.dtype == np.float32 and v.dtype == np.float64
    assert np.abs(p - ref_p).max() < 1e-5 and np.abs(v - ref_v).max() < 1e-5
    assert (p[~mask] == 0).all()
    # bfloat16: batches of at least bf16_min_batch rows, within bf16's ~3 significant digits; smaller ones fp32
    half = InferenceNet(net, precision="bf16", bf16_min_batch=8)
    p16, v16 = half(obs, mask)
    assert 0 < np.abs(p16 - ref_p).max() < 0.03 and np.abs(v16 - ref_v).max() < 0.03
    small_p, small_v = half(obs[:4], mask[:4])
    fp32_p, fp32_v = InferenceNet(net)(obs[:4], mask[:4])
    assert small_p.tobytes() == fp32_p.tobytes() and small_v.tobytes() == fp32_v.tobytes()
    with pytest.raises(ValueError, match="precision 'fp16': expected one of fp32, bf16, auto"):
        InferenceNet(net, precision="fp16")


def test_a_global_pooling_block_sees_the_whole_board():
    # One block without pooling: stem + two 3x3 convolutions see 3 points each way, so the tower's output at
    # the corner a8 cannot depend on the far corner h1; with the block's global pooling bias it does.
    game = games.make("checkers")
    obs, _ = encode(decision_states(game, 1, seed=2))
    far = obs.copy()
    far[0, :, -1, -1] += 1.0
    for pool, depends in ((0, False), (1, True)):
        net = with_batch_norm_statistics(make_net(game, NetConfig(channels=8, blocks=1, global_pool=pool), seed=1), 2)
        with torch.inference_mode():
            a, b = (net.tower(net.stem(torch.from_numpy(x)))[0, :, 0, 0] for x in (obs, far))
        assert (not torch.equal(a, b)) == depends, pool
    assert sum("pool" in k for k in make_net(game, NetConfig(blocks=4, global_pool=2)).state_dict()) == 4  # 2 blocks


def test_evaluator_cache_gives_the_same_answers():
    game = games.make("tictactoe")
    net = make_net(game, TINY_NET, seed=0)
    states = decision_states(game, 20, seed=2)
    plain, cached = NetEvaluator(net), NetEvaluator(net, cache_size=100)
    p1, v1 = plain.evaluate(states)
    cached.evaluate(states[:10])
    p2, v2 = cached.evaluate(states)
    assert np.allclose(p1, p2, atol=1e-6) and np.allclose(v1, v2, atol=1e-6)
    assert cached.evaluated < 30  # the first ten came from the cache


def test_symmetry_augmentation_permutes_the_policy_with_the_board():
    game = games.make("tictactoe")
    #  3 | X | O | . |
    #  2 | . | O | . |      X to move; every legal move gets its own probability
    #  1 | . | . | X |
    #      a   b   c
    state = games.base.apply_all(game.initial_state(), [0, 4, 8, 1])  # X a3, O b2, X c1, O b3
    player = state.current_player
    legal = state.legal_actions()
    policy = np.zeros(9, np.float32)
    policy[legal] = np.arange(1, len(legal) + 1, dtype=np.float32) / sum(range(1, len(legal) + 1))
    mask = np.zeros(9, bool)
    mask[legal] = True
    augmented = augment(game, state.observation(player), policy, mask)
    sym_states = game.state_symmetries(state)
    assert len(augmented) == 8 and np.array_equal(augmented[0][1], policy)
    for (obs, pi, lg), sym in zip(augmented, sym_states, strict=True):
        assert np.array_equal(obs, sym.observation(player))  # the board is transformed ...
        assert sorted(np.flatnonzero(lg)) == sym.legal_actions()
        for a in legal:  # ... and each move's probability goes to the transformed move
            image = [
                b
                for b in sym.legal_actions()
                if game.state_symmetries(state.apply(a))[sym_states.index(sym)] == sym.apply(b)
            ]
            assert len(image) == 1 and pi[image[0]] == policy[a]


def test_self_play_samples_are_targets_from_the_movers_view():
    game = games.make("tictactoe")
    cfg = load_config(None, ["mcts.sims=8", "selfplay.parallel_games=3", "selfplay.augment=false"])
    samples, stats = play_games(game, make_net(game, TINY_NET, seed=0), cfg, n_games=5, seed=3)
    assert stats.games == 5 and len(samples) == stats.samples == stats.searched
    assert np.allclose(samples.policy.sum(1), 1.0) and not (samples.policy[~samples.legal] > 0).any()
    assert set(np.unique(samples.value)) <= {-1.0, 0.0, 1.0}
    # An empty board is sampled once per game; X's outcome is its value target.
    empty = [i for i, o in enumerate(samples.obs) if o.sum() == 0]
    assert len(empty) == 5
    again, _ = play_games(game, make_net(game, TINY_NET, seed=0), cfg, n_games=5, seed=3)
    assert np.array_equal(samples.obs, again.obs) and np.array_equal(samples.policy, again.policy)  # seeded


def test_lambda_returns_bootstrap_from_the_next_root_values_in_each_movers_view():
    # X, X (a multi-step turn), O, X; X wins 2 points of 3. By hand with λ = 0.5:
    trail = [(0, 0.2), (0, 0.4), (1, -0.6), (0, 0.5)]
    g3 = 2 / 3  # the last decision: the outcome
    g2 = -(0.5 * 0.5 + 0.5 * g3)  # O's view of X's next decision
    g1 = -(0.5 * -0.6 + 0.5 * g2)
    g0 = 0.5 * 0.4 + 0.5 * g1  # the same mover: no sign change
    got = lambda_returns(trail, (2.0, -2.0), 3.0, 0.5)
    assert got == pytest.approx([g0, g1, g2, g3])
    assert lambda_returns(trail, (2.0, -2.0), 3.0, 1.0) == pytest.approx([2 / 3, 2 / 3, -2 / 3, 2 / 3])  # outcome
    assert lambda_returns(trail, (2.0, -2.0), 3.0, 0.0) == pytest.approx([0.4, 0.6, -0.5, 2 / 3])  # one-step TD


def test_self_play_value_targets_follow_value_lambda():
    game = games.make("tictactoe")
    sets = ["mcts.sims=8", "selfplay.parallel_games=2", "selfplay.augment=false"]
    outcome, _ = play_games(game, make_net(game, TINY_NET, seed=0), load_config(None, sets), n_games=3, seed=5)
    cfg = load_config(None, [*sets, "selfplay.value_lambda=0.0"])
    td, _ = play_games(game, make_net(game, TINY_NET, seed=0), cfg, n_games=3, seed=5)
    assert np.array_equal(outcome.obs, td.obs)  # the same games: λ changes only the targets
    assert set(np.unique(outcome.value)) <= {-1.0, 0.0, 1.0}
    assert not set(np.unique(td.value)) <= {-1.0, 0.0, 1.0}  # bootstrapped from the search values


def test_config_round_trips_and_rejects_bad_keys(tmp_path):
    cfg = load_config("configs/alphazero-tictactoe.toml", ["mcts.sims=64", 'eval.baselines=["random"]'])
    assert cfg.mcts.sims == 64 and cfg.eval.baselines == ["random"]
    path = tmp_path / "c.toml"
    path.write_text(to_toml(cfg))
    assert load_config(path) == cfg
    with pytest.raises(ValueError, match=r"unknown config keys \[mcts\] \['mcts.simz'\]"):
        load_config(None, ["mcts.simz=3"])
    with pytest.raises(ValueError, match="'train.lr' must be a float"):
        load_config(None, ['train.lr="fast"'])
    with pytest.raises(ValueError, match="takes key=value or section.key=value"):
        load_config(None, ["mcts.sims"])
    for name in GAMES:
        assert load_config(f"configs/alphazero-{name}.toml").game == name


def test_fpu_reduction_reaches_self_play_and_the_agent(tmp_path):
    from training.alphazero.selfplay import search_config

    assert (search_config(tiny("tictactoe"), 8).fpu, search_config(tiny("tictactoe"), 8).fpu_value) == ("absolute", 0)
    cfg = tiny("tictactoe", 'mcts.fpu="parent"', "mcts.fpu_reduction=0.3", "eval.games=0", "eval.best_games=0",
               "eval.baselines=[]")  # fmt: skip
    assert (search_config(cfg, 8).fpu, search_config(cfg, 8).fpu_reduction) == ("parent", 0.3)
    train_run(cfg, tmp_path / "run", progress=False)
    agent = make_agent(f"az:{tmp_path / 'run' / 'best.pt'},sims=8", games.make("tictactoe"))
    assert (agent.config.fpu, agent.config.fpu_reduction) == ("parent", 0.3)
    with pytest.raises(ValueError, match="mcts.fpu must be absolute or parent, got 'zero'"):
        tiny("tictactoe", 'mcts.fpu="zero"').check()


@pytest.mark.parametrize("name", GAMES)
def test_one_tiny_iteration_self_play_train_evaluate(tmp_path, name):
    out = tmp_path / "run"
    cfg = tiny(name)
    rows = train_run(cfg, out, progress=False, evaluate=make_evaluator(cfg, out, progress=False))
    assert [r["iteration"] for r in rows] == [0, 1]  # the initial network is evaluated too
    assert rows[1]["selfplay"]["games"] == 2 and rows[1]["train"]["steps"] == 2
    row = json.loads((out / "metrics.jsonl").read_text().splitlines()[-1])
    assert row["iteration"] == 1 and row["train"]["loss_policy"] > 0 and "vs_best" in row["eval"]
    assert all(s in row["eval"] for s in json.loads(BASELINES[name]))
    assert (out / "buffer" / "iter-0001.npz").is_file() and (out / "elo.png").read_bytes()[:4] == b"\x89PNG"
    for f in ("config.toml", "latest.pt", "best.pt", "checkpoints/iter-0000.pt", "checkpoints/iter-0001.pt"):
        assert (out / f).is_file(), f
    with Store(out / "arena.sqlite") as store:
        stored = store.games(game=name)
    assert len(stored) == 2 * (2 * len(json.loads(BASELINES[name])) + 1)  # iteration 0 and 1 vs baselines, 1 vs 0
    assert all(any("iter-0001.pt" in a or "iter-0000.pt" in a for a in g.agents) for g in stored)
    # The network plays anywhere as an az: agent.
    game = games.make(name)
    agent = make_agent(f"az:{out / 'best.pt'},sims=3", game, seed=0)
    state = decision_states(game, 1, seed=0)[0]
    assert agent.act(state) in state.legal_actions()
    assert agent.identity.startswith(f"az:{out / 'best.pt'},sims=3#")


def test_az_spec_errors(tmp_path):
    game = games.make("tictactoe")
    out = tmp_path / "run"
    train_run(tiny("tictactoe", "eval.games=0", "eval.best_games=0", "eval.baselines=[]"), out, progress=False)
    with pytest.raises(AgentSpecError, match="needs an argument"):
        make_agent("az", game)
    with pytest.raises(AgentSpecError, match="has no option 'simz'"):
        make_agent(f"az:{out / 'best.pt'},simz=3", game)
    with pytest.raises(CheckpointError, match="checkpoint for 'tictactoe', not 'checkers'"):
        make_agent(f"az:{out / 'best.pt'}", games.make("checkers"))
    with pytest.raises(CheckpointError, match="no checkpoint file"):
        make_agent(f"az:{tmp_path / 'nope.pt'}", game)
    bare = make_agent(f"az:{out / 'best.pt'},sims=0", game, seed=1)
    assert bare.act(game.initial_state()) in range(9)
    gumbel = make_agent(f"az:{out / 'best.pt'},sims=8,gumbel=1,k=3", game, seed=1)
    assert gumbel.config.root_selection == "gumbel" and not gumbel.config.gumbel_noise
    assert gumbel.act(game.initial_state()) in range(9)
    with pytest.raises(AgentSpecError, match="k must be >= 1"):
        make_agent(f"az:{out / 'best.pt'},gumbel=1,k=0", game)


def test_an_exported_network_carries_its_play_defaults(tmp_path):
    from training.alphazero.agent import export_network

    game = games.make("tictactoe")
    out = tmp_path / "run"
    train_run(tiny("tictactoe", "eval.games=0", "eval.best_games=0", "eval.baselines=[]"), out, progress=False)
    dest = export_network(out / "checkpoints" / "iter-0001.pt", tmp_path / "net.pt", game, "sims=7,c=2.5")
    agent = make_agent(f"az:{dest}", game, seed=0)
    assert (agent.sims, agent.config.num_simulations, agent.config.c_puct) == (7, 7, 2.5)
    assert make_agent(f"az:{dest},sims=0", game).config is None  # the spec wins
    assert make_agent(f"az:{out / 'best.pt'}", game).sims == 100  # a run's checkpoint: the agent's default
    shipped = torch.load(dest, weights_only=True)
    assert "optimizer" not in shipped["extra"] and shipped["step"] == 1
    assert shipped["extra"]["source"] == "run/checkpoints/iter-0001.pt"  # tmp_path's absolute path is not shipped
    source = torch.load(out / "checkpoints" / "iter-0001.pt", weights_only=True)["model"]
    assert source.keys() == shipped["model"].keys()
    assert all(torch.equal(source[k], shipped["model"][k]) for k in source)
    with pytest.raises(AgentSpecError, match="has no option 'depth'"):
        export_network(out / "best.pt", tmp_path / "bad.pt", game, "depth=2")
    with pytest.raises(AgentSpecError, match="sims must be >= 0"):
        export_network(out / "best.pt", tmp_path / "bad.pt", game, "sims=-1")
    assert not (tmp_path / "bad.pt").exists()


def test_gumbel_self_play_samples_improved_policies_and_the_agent_plays_it(tmp_path):
    game = games.make("tictactoe")
    sets = ["mcts.sims=12", "mcts.root_selection=gumbel", "mcts.gumbel_k=4", "selfplay.parallel_games=3",
            "selfplay.augment=false"]  # fmt: skip
    cfg = load_config(None, sets)
    samples, stats = play_games(game, make_net(game, TINY_NET, seed=0), cfg, n_games=4, seed=3)
    assert stats.games == 4 and len(samples) == stats.searched > 0
    assert np.allclose(samples.policy.sum(1), 1.0) and not (samples.policy[~samples.legal] > 0).any()
    # improved policies put mass on every legal move (completed q), visit shares only on the <= 4 considered
    assert (samples.policy[samples.legal] > 0).all()
    again, _ = play_games(game, make_net(game, TINY_NET, seed=0), cfg, n_games=4, seed=3)
    assert np.array_equal(samples.policy, again.policy)  # seeded


def test_opening_starts_begin_self_play_games_from_the_ballots():
    game = games.make("checkers")
    sets = ["mcts.sims=2", "selfplay.parallel_games=4", "selfplay.augment=false", "selfplay.max_decisions=6",
            "selfplay.opening_starts=1.0"]  # fmt: skip
    samples, stats = play_games(game, make_net(game, TINY_NET, seed=0), load_config(None, sets), n_games=4, seed=2)
    start = game.initial_state()
    book = {games.apply_all(start, list(line)).key() for line in game.opening_book()}
    assert stats.games == 4 and len(book) > 100
    first = start.observation(start.current_player)
    assert not any(np.array_equal(o, first) for o in samples.obs)  # no game began at the initial position
    # and with the default (0) every game does
    plain, _ = play_games(game, make_net(game, TINY_NET, seed=0), load_config(None, sets[:-1]), n_games=4, seed=2)
    assert sum(np.array_equal(o, first) for o in plain.obs) == 4


def test_resignation_and_playout_caps_are_counted():
    game = games.make("tictactoe")
    sets = ["mcts.sims=16", "mcts.fast_sims=2", "mcts.full_search_prob=0.5", "selfplay.parallel_games=10",
            "selfplay.resign_threshold=0.0", "selfplay.resign_disabled_fraction=0.5", "selfplay.augment=false"]  # fmt: skip
    samples, stats = play_games(game, make_net(game, TINY_NET, seed=0), load_config(None, sets), n_games=20, seed=4)
    assert stats.resigned > 0 and stats.resign_checks > 0  # threshold 0: a side that is not ahead resigns
    assert 0 < stats.searched < stats.decisions and len(samples) == stats.searched  # fast moves give no samples
    assert 0.0 <= stats.summary()["false_resign_rate"] <= 1.0


def test_worker_processes_give_the_same_samples_as_one_process():
    from training.alphazero.net import state_dict_numpy
    from training.alphazero.selfplay import SelfPlayPool

    game = games.make("tictactoe")
    cfg = load_config(None, ["mcts.sims=6", "selfplay.games=6", "selfplay.parallel_games=2", "net.channels=8",
                             "net.blocks=1", "net.value_hidden=8"])  # fmt: skip
    weights = state_dict_numpy(make_net(game, cfg.net, seed=0))
    results = []
    for workers in (1, 2):
        pool = SelfPlayPool(workers)
        try:
            results.append(pool.play(game, cfg, weights, seeds=[11, 12, 13]))
        finally:
            pool.close()
    (a, sa), (b, sb) = results
    assert sa.games == sb.games == 6 and np.array_equal(a.obs, b.obs) and np.array_equal(a.policy, b.policy)


def test_train_run_asks_the_evaluate_callback_for_each_iteration(tmp_path):
    """The loop alone, without the arena: a fake evaluator sees the requests; its report shapes the eval rows."""
    from training.evaluation import EvalReport, MatchSummary, Opponent

    requests = []

    def fake(request):
        requests.append(request)
        matches = {o.name: MatchSummary(o.name, 1, 0, 1, 0.0) for o in request.opponents if o.games}
        return EvalReport(matches, {request.step: (100.0 + request.step, 30.0)})

    out = tmp_path / "run"
    cfg = tiny("tictactoe", "iterations=2", "seed=3", "eval.gating=false", 'eval.baselines=["random"]')
    rows = train_run(cfg, out, progress=False, evaluate=fake)
    assert [r.step for r in requests] == [0, 1, 2]
    r0, r2 = requests[0], requests[2]
    assert r0.opponents == (Opponent("random", 2, spec="random"),)  # no vs_best for the initial network
    assert r2.candidate == out / "checkpoints" / "iter-0002.pt" and r2.seed == (3, 2, "eval")
    assert r2.run == f"alphazero:{out.as_posix()}:iter-0002"
    assert r2.opponents[-1] == Opponent("vs_best", 2, checkpoint=out / "checkpoints" / "iter-0001.pt")
    ev = rows[-1]["eval"]
    assert ev["vs_best"] == {"w": 1, "d": 0, "l": 1, "score": 0.5, "ppg": 0.0} and ev["random"]["w"] == 1
    assert ev["elo"] == 102.0 and ev["elo_ci95"] == 30.0
    assert not (out / "arena.sqlite").exists()  # the loop itself plays no arena game


def test_level_targets_are_the_payoff_levels_and_their_equity_is_the_value():
    # backgammon: m = 3 levels, P(payoff >= 1, 2, 3) then P(payoff <= -1, -2, -3)
    outcome = torch.tensor([3.0, 2.0, 1.0, -1.0, -2.0, -3.0, 0.0])
    expected = torch.tensor(
        [[1, 1, 1, 0, 0, 0],  # a backgammon won
         [1, 1, 0, 0, 0, 0],  # a gammon won
         [1, 0, 0, 0, 0, 0],  # a single game won
         [0, 0, 0, 1, 0, 0],
         [0, 0, 0, 1, 1, 0],
         [0, 0, 0, 1, 1, 1],  # a backgammon lost
         [0, 0, 0, 0, 0, 0]], dtype=torch.float32,  # a draw (adjudicated): neither side's levels
    )  # fmt: skip
    assert torch.equal(level_targets(outcome, 3), expected)
    certain = (2 * expected - 1) * 40  # logits of near-certain outputs
    assert torch.allclose(head_value(certain, 3, 3.0), outcome / 3, atol=1e-6)
    # a scalar head is the tanh of its one output
    assert torch.allclose(head_value(torch.tensor([[0.5], [-2.0]]), 0, 3.0), torch.tanh(torch.tensor([0.5, -2.0])))


def test_encode_with_the_trained_game_gives_its_observations():
    """A network trained on backgammon with hand features plays plain backgammon: its game encodes the states."""
    plain, hand = games.make("backgammon"), games.make("backgammon", features="hand")
    rng = random.Random(7)
    ours, theirs = plain.initial_state(), hand.initial_state()
    plain_states, hand_states = [], []
    while not ours.is_terminal() and len(plain_states) < 60:
        if not ours.is_chance():
            plain_states.append(ours)
            hand_states.append(theirs)
        action = sample_outcome(ours, rng) if ours.is_chance() else rng.choice(ours.legal_actions())
        ours, theirs = ours.apply(action), theirs.apply(action)
    assert {s.current_player for s in plain_states} == {0, 1}
    obs, mask = encode(plain_states, hand)
    ref_obs, ref_mask = encode(hand_states)
    assert obs.shape == (len(plain_states), 223) and np.array_equal(obs, ref_obs) and np.array_equal(mask, ref_mask)
    assert encode(plain_states)[0].shape[1] == 204
