"""TD(λ) learner (training/td/): hand-computed updates, λ = 0 / 1 limits, learning, checkpoints, agent, CLI."""

from __future__ import annotations

import json
import math
import random
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

import games
from games.base import sample_outcome
from selfplay.agents import AgentSpecError, make_agent
from selfplay.arena.match import play_game, play_match
from selfplay.cli import main
from training import checkpoints
from training.td import (
    BUILTIN,
    Head,
    TDAgent,
    TDConfig,
    TDLambda,
    TDNetwork,
    build_network,
    load_checkpoint,
    restore_run,
    save_checkpoint,
    self_play_game,
    train,
)

TTT = games.make("tictactoe")


def tiny_net() -> TDNetwork:
    """2 inputs -> 2 sigmoid hidden -> 1 sigmoid output, with weights written out by hand."""
    net = TDNetwork(2, [2], 1, "sigmoid")
    net.W[0][...] = [[0.5, -0.25], [0.125, 0.75]]
    net.b[0][...] = [0.1, -0.2]
    net.W[1][...] = [[1.0, -0.5]]
    net.b[1][...] = [0.05]
    return net


def sig(z: float) -> float:
    return 1.0 / (1.0 + math.exp(-z))


def test_one_update_equals_hand_computation():
    # afterstate x1 by player 0, then afterstate x2 by player 0; λ = 0.5, α = 0.2, γ = 1
    net, head = tiny_net(), Head("win", 1.0)
    x1, x2 = np.array([[1.0, 0.0]], np.float32), np.array([[0.0, 1.0]], np.float32)
    # by hand: h = σ(W0 x + b0), v = σ(w1·h + b1); dv/dw1 = v(1-v) h; dv/dW0[j] = v(1-v) w1[j] h_j(1-h_j) x
    h1 = [sig(0.5 + 0.1), sig(0.125 - 0.2)]
    v1 = sig(1.0 * h1[0] - 0.5 * h1[1] + 0.05)
    h2 = [sig(-0.25 + 0.1), sig(0.75 - 0.2)]
    v2 = sig(1.0 * h2[0] - 0.5 * h2[1] + 0.05)
    s1 = v1 * (1 - v1)
    grad_w1 = [s1 * h1[0], s1 * h1[1]]
    grad_b1 = s1
    grad_W0 = [
        [s1 * 1.0 * h1[0] * (1 - h1[0]) * x for x in (1.0, 0.0)],
        [s1 * -0.5 * h1[1] * (1 - h1[1]) * x for x in (1.0, 0.0)],
    ]
    grad_b0 = [s1 * 1.0 * h1[0] * (1 - h1[0]), s1 * -0.5 * h1[1] * (1 - h1[1])]
    delta = v2 - v1
    td = TDLambda(net, head, lam=0.5)
    td.step(net.forward_np(x1), 0, 0, alpha=0.2)  # first play: trace only
    assert np.allclose(td.traces[2][0], [grad_w1], atol=1e-6)
    td.step(net.forward_np(x2), 0, 0, alpha=0.2)  # w += α δ e, then e = λ e + ∇v(x2)
    assert np.allclose(net.W[1], [[1.0 + 0.2 * delta * grad_w1[0], -0.5 + 0.2 * delta * grad_w1[1]]], atol=1e-6)
    assert np.allclose(net.b[1], [0.05 + 0.2 * delta * grad_b1], atol=1e-6)
    expected_W0 = np.array([[0.5, -0.25], [0.125, 0.75]]) + 0.2 * delta * np.array(grad_W0)
    assert np.allclose(net.W[0], expected_W0, atol=1e-6)
    assert np.allclose(net.b[0], np.array([0.1, -0.2]) + 0.2 * delta * np.array(grad_b0), atol=1e-6)
    # the trace decayed by λ and gained x2's gradient (taken at the weights before this update)
    s2 = v2 * (1 - v2)
    assert np.allclose(td.traces[2][0], [[0.5 * grad_w1[0] + s2 * h2[0], 0.5 * grad_w1[1] + s2 * h2[1]]], atol=1e-6)


@pytest.mark.parametrize("sparse", [True, False])
def test_lazy_traces_equal_the_textbook_recursion_for_every_output(sparse):
    # levels head (6 outputs), both movers, 40 plays with λ = 0.6: long enough for the lazy scale
    # to fold back in (0.6 ** 40 < 1e-8); the reference keeps e_k = γλ e_k + ∇u_k explicitly (autograd)
    rng = np.random.default_rng(3)
    net = TDNetwork(12, [5], 6, "sigmoid")
    net.init_weights(rng, 1.0)
    ref = TDNetwork(12, [5], 6, "sigmoid")
    ref.load_state_dict(net.state_dict())
    head = Head("levels", 3.0)
    td = TDLambda(net, head, lam=0.6)
    e = [torch.zeros((6, *p.shape), dtype=torch.float64) for p in ref.parameters()]
    u_prev = None
    for t in range(40):
        x = rng.random((3, 12)).astype(np.float32)
        if sparse:
            x[:, rng.random(12) < 0.7] = 0.0
        mover, row = t % 2, int(rng.integers(3))
        td.step(net.forward_np(x), row, mover, alpha=0.05)
        # reference: u = the player-0 view of output rows; update with the old trace, then extend it
        xs = torch.from_numpy(x[row : row + 1])
        out = ref(xs)[0]
        u = out[list(head.perm[mover])] * head.sign[mover] + head.offset[mover]
        grads = [torch.autograd.grad(u[k], list(ref.parameters()), retain_graph=True) for k in range(6)]
        with torch.no_grad():
            if u_prev is not None:
                delta = (u - u_prev).detach().double()
                for p, ep in zip(ref.parameters(), e, strict=True):
                    p += (0.05 * torch.tensordot(delta, ep, dims=1)).float()
        for k in range(6):  # the gradient at the weights before the update, as TDLambda takes it
            for ep, g in zip(e, grads[k], strict=True):
                ep[k] = 0.6 * ep[k] + g.double()
        u_prev = u.detach()
    for mine, theirs in zip(td.traces, e, strict=True):
        assert np.allclose(mine, theirs.numpy(), atol=1e-4)
    ref_flat = np.concatenate([p.detach().numpy().ravel() for p in ref.parameters()])
    assert np.allclose(net.flat, ref_flat, atol=1e-4)  # float32 weights against a float64 trace: ~2e-5 apart


def test_widened_network_computes_the_same_values_by_hand_and_on_random_inputs():
    from training.td.network import widened

    net = tiny_net()
    wide = widened(net, [3], np.random.default_rng(0))
    assert wide.sizes == [2, 3, 1]
    x = np.array([[1.0, 2.0]], dtype=np.float32)
    h = [sig(0.5 - 0.5 + 0.1), sig(0.125 + 1.5 - 0.2)]  # the hand-written tiny_net's hidden units
    assert wide.forward_np(x)[-1][0, 0] == pytest.approx(sig(1.0 * h[0] - 0.5 * h[1] + 0.05), abs=1e-6)
    copied = int(np.flatnonzero((wide.W[0][2] == wide.W[0][:2]).all(axis=1))[0])  # the unit the new one copies
    shares = wide.W[1][0, [copied, 2]]
    assert shares.sum() == pytest.approx(net.W[1][0, copied], abs=1e-6) and shares[0] != shares[1]  # split apart
    deep = TDNetwork(12, [5, 4], 6, "tanh")
    deep.init_weights(np.random.default_rng(1), 1.0)
    X = np.random.default_rng(2).uniform(0, 1, (50, 12)).astype(np.float32)
    wider = widened(deep, [9, 7], np.random.default_rng(3))
    assert np.allclose(wider.forward_np(X)[-1], deep.forward_np(X)[-1], atol=1e-6)
    with pytest.raises(ValueError, match="none narrower"):
        widened(deep, [4, 4], np.random.default_rng(0))


def test_player_one_sees_the_complement_and_moves_the_other_way():
    net, head = tiny_net(), Head("win", 1.0)
    x = np.array([[1.0, 1.0]], np.float32)
    acts = net.forward_np(x)
    v = float(acts[-1][0, 0])
    td = TDLambda(net, head, lam=0.0)
    assert td.accumulate(acts, 0, mover=1)[0] == pytest.approx(1 - v)  # player 0's view of player 1's afterstate
    td.update(np.array([1.0], np.float32), alpha=0.5)  # player 0 won: player 1's afterstate was worse for player 1
    assert float(net.forward_np(x)[-1][0, 0]) < v


@pytest.mark.parametrize("activation", ["sigmoid", "tanh"])
@pytest.mark.parametrize("outputs", ["win", "levels"])
def test_jacobian_matches_autograd(activation, outputs):
    head = Head(outputs, 3.0)
    net = TDNetwork(7, [5, 4], head.n, activation)
    net.init_weights(np.random.default_rng(1), 2.0)
    X = np.random.default_rng(2).random((3, 7)).astype(np.float32)
    acts = net.forward_np(X)
    assert np.allclose(acts[-1], net(torch.from_numpy(X)).detach().numpy(), atol=1e-6)
    jac = net.jacobian(acts, 2)
    for k in range(head.n):
        net.zero_grad()
        net(torch.from_numpy(X[2:3]))[0, k].backward()
        autograd = [p.grad.numpy() for layer in net.layers for p in (layer.weight, layer.bias)]
        for ours, theirs in zip(jac, autograd, strict=True):
            assert np.allclose(ours[k], theirs, atol=1e-6)


def test_levels_head_equity_is_the_payoff_and_swaps_for_player_one():
    head = Head("levels", 3.0)
    for payoff in (-3, -2, -1, 0, 1, 2, 3):
        assert head.terminal_equity(payoff) == payoff
    v = np.array([0.9, 0.3, 0.1, 0.05, 0.02, 0.01], np.float32)  # player 1's outputs
    assert np.allclose(head.to_p0(v, 1), [0.05, 0.02, 0.01, 0.9, 0.3, 0.1])
    assert Head("value", 3.0).terminal_equity(2.0) == pytest.approx(2.0)
    assert Head("win", 3.0).terminal_equity(2.0) == 1.0


def _chain_run(lam: float, alpha: float, movers: list[int], z0: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Drive TDLambda over a fixed chain of afterstates; return (weights before, weights after)."""
    net = TDNetwork(4, [3], 1, "sigmoid")
    net.init_weights(np.random.default_rng(5), 1.0)
    chain = np.random.default_rng(6).random((len(movers), 4)).astype(np.float32)
    before = [p.copy() for p in net.params()]
    td = TDLambda(net, Head("win", 1.0), lam=lam)
    for x, mover in zip(chain, movers, strict=True):
        td.step(net.forward_np(x[None]), 0, mover, alpha)
    td.finish(z0, alpha)
    return before, [p.copy() for p in net.params()]


def _chain_targets(movers: list[int], z0: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Offline sums of (target − u_t)·∇u_t at the initial weights: (TD(0) targets, Monte Carlo targets)."""
    net = TDNetwork(4, [3], 1, "sigmoid")
    net.init_weights(np.random.default_rng(5), 1.0)
    chain = np.random.default_rng(6).random((len(movers), 4)).astype(np.float32)
    head = Head("win", 1.0)
    us, grads = [], []
    for x, mover in zip(chain, movers, strict=True):
        acts = net.forward_np(x[None])
        sign = 1.0 if mover == 0 else -1.0
        us.append(float(head.to_p0(acts[-1][0], mover)[0]))
        grads.append([sign * g[0] for g in net.jacobian(acts, 0)])
    z = float(head.target(z0)[0])
    td0 = [sum(([*us[1:], z][t] - us[t]) * grads[t][i] for t in range(len(us))) for i in range(4)]
    mc = [sum((z - us[t]) * grads[t][i] for t in range(len(us))) for i in range(4)]
    return td0, mc


@pytest.mark.parametrize("movers", [[0, 0, 0, 0, 0], [0, 1, 0, 1, 0, 1]])
def test_lambda_zero_and_one_give_td0_and_monte_carlo_targets(movers):
    alpha = 1e-3  # small, so online updates within the chain barely move the weights
    td0, mc = _chain_targets(movers, z0=1.0)
    for lam, expected, other in ((0.0, td0, mc), (1.0, mc, td0)):
        before, after = _chain_run(lam, alpha, movers, z0=1.0)
        step = [(a - b) / alpha for a, b in zip(after, before, strict=True)]
        for s, e in zip(step, expected, strict=True):
            assert np.allclose(s, e, rtol=0.02, atol=2e-4)
        assert not all(np.allclose(s, o, rtol=0.02, atol=2e-4) for s, o in zip(step, other, strict=True))


def test_one_ply_lookahead_blocks_an_immediate_threat():
    #  3 | O | O | . |     X to move: only c3 stops O's top row
    #  2 | . | X | . |
    #  1 | X | . | . |
    state = games.apply_all(TTT.initial_state(), [4, 0, 6, 1])
    net, head = build_network(TTT, TDConfig(hidden=[8], seed=3))
    agent = TDAgent(net, head, ply=1, seed=0)
    assert agent.act(state) == 2


def test_one_ply_equity_on_backgammon_averages_the_21_rolls_of_the_best_reply():
    # X to play 6-1 at the start: every afterstate's 1-ply value is the 21-roll average of O's best
    # reply, computed here the slow way (one network call per reply)
    from training.td import afterstates, lookahead_equity
    from training.td.lookahead import encode  # the network's own game's inputs (hand features, if it has them)

    game = games.make("backgammon")
    state = game.initial_state().apply(game.roll_outcome(6, 1, opening=True))
    net, head = load_checkpoint(BUILTIN, game)[:2]
    mover = state.current_player
    for turn in afterstates(state)[:3]:
        expected = 0.0
        for outcome, p in turn.afterstate.chance_outcomes():
            node = turn.afterstate.apply(outcome)
            replies = [t.afterstate for t in afterstates(node)]
            best = max(float(head.equity(net.forward_np(encode([s], 1 - mover, net.encoder))[-1])[0]) for s in replies)
            expected -= p * best
        assert lookahead_equity(net, head, turn.afterstate, mover) == pytest.approx(expected, abs=1e-5)


def test_single_decider_roll_batches_one_deciders_rolls_and_refuses_the_rest():
    from training.td.lookahead import single_decider_roll

    game = games.make("backgammon")
    state = game.initial_state().apply(game.roll_outcome(6, 1, opening=True))
    after = state.distinct_turns()[0].afterstate  # O to roll: every one of the 21 rolls is O's to play
    rolled, player = single_decider_roll([after, after])
    assert player == 1 - state.current_player
    assert rolled.owner.tolist() == [0] * 21 + [1] * 21
    assert single_decider_roll([game.initial_state()]) is None  # the opening roll: either player decides
    assert single_decider_roll([state]) is None  # a decision node, no roll

    class Ends:  # a chance node whose only outcome ends the game
        game = TTT

        def is_chance(self):
            return True

        def chance_outcomes(self):
            return [("end", 1.0)]

        def apply(self, outcome):
            return type("Over", (), {"current_player": games.TERMINAL})()

    assert single_decider_roll([Ends()]) is None


def test_self_play_is_reproducible_from_the_seed():
    cfg = TDConfig(hidden=[10], epsilon=0.2, seed=4)
    weights = []
    for _ in range(2):
        net, head = build_network(TTT, cfg)
        td, rng = TDLambda(net, head, cfg.lam), random.Random(cfg.seed)
        for _ in range(30):
            self_play_game(TTT, net, head, td, cfg, rng, cfg.alpha)
        weights.append([p.copy() for p in net.params()])
    for a, b in zip(*weights, strict=True):
        assert np.array_equal(a, b)


def test_short_tictactoe_run_improves_against_random(tmp_path):
    cfg = TDConfig(
        games=4000, hidden=[80], activation="tanh", epsilon=0.3, eval_every=4000, eval_games=300,
        eval_opponents=["random"], seed=0,
    )  # fmt: skip
    from selfplay.trainers.td import make_evaluator

    train(TTT, cfg, tmp_path / "run", evaluate=make_evaluator(TTT, cfg, tmp_path / "run", None, progress=False))
    rows = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert [r["games"] for r in rows] == [0, 4000]
    assert rows[-1]["random_score"] > rows[0]["random_score"] + 0.05


def test_checkpoint_round_trip_and_exact_resume(tmp_path):
    cfg = TDConfig(games=120, hidden=[12], epsilon=0.1, eval_every=60, seed=9)
    train(TTT, cfg, tmp_path / "straight", evaluate_runs=False)
    half = TDConfig(**{**cfg.__dict__, "games": 60})
    train(TTT, half, tmp_path / "split", evaluate_runs=False)
    train(TTT, cfg, tmp_path / "split", resume=True, evaluate_runs=False)
    a = restore_run(tmp_path / "straight" / "latest.pt", TTT, cfg)
    b = restore_run(tmp_path / "split" / "latest.pt", TTT, cfg)
    assert a[4] == b[4] == 120 and a[5] == b[5] > 0
    for p, q in zip(a[0].params(), b[0].params(), strict=True):
        assert np.array_equal(p, q)
    assert a[3].getstate() == b[3].getstate()
    # round trip: the loaded network computes what the saved one did
    net, head = build_network(TTT, cfg)
    path = save_checkpoint(tmp_path / "one.pt", TTT, net, cfg, 7, 70)
    loaded, _, saved_cfg, payload = load_checkpoint(path, TTT)
    x = np.random.default_rng(0).random((5, 18)).astype(np.float32)
    assert np.array_equal(loaded.forward_np(x)[-1], net.forward_np(x)[-1])
    assert saved_cfg == cfg and payload["step"] == 7 and payload["kind"] == "td"


def test_two_workers_average_their_weights_and_resume_exactly(tmp_path):
    # workers=2, 20 games a round: each worker learns on its own copy, the copies are averaged
    cfg = TDConfig(games=80, hidden=[12], epsilon=0.1, eval_every=40, workers=2, sync_games=10, seed=3)
    train(TTT, cfg, tmp_path / "straight", evaluate_runs=False)
    train(TTT, TDConfig(**{**cfg.__dict__, "games": 40}), tmp_path / "split", evaluate_runs=False)
    train(TTT, cfg, tmp_path / "split", resume=True, evaluate_runs=False)
    a = restore_run(tmp_path / "straight" / "latest.pt", TTT, cfg)
    b = restore_run(tmp_path / "split" / "latest.pt", TTT, cfg)
    assert a[4] == b[4] == 80 and a[5] == b[5] > 0
    assert np.array_equal(a[0].flat, b[0].flat)
    # one round by hand: the mean of the two workers' weights after their own 10 games each
    from training.td import workers

    start, _ = build_network(TTT, cfg)
    setup = workers.worker_setup(TTT, cfg)
    copies = [
        workers.worker_games((cfg.seed * 1_000_003 + w, [cfg.alpha] * 10), start.flat.copy(), setup)[0] for w in (0, 1)
    ]
    with workers.worker_pool(TTT, cfg) as pool:
        net, _ = build_network(TTT, cfg)
        played, turns = workers.parallel_round(pool, net, cfg, 0, 40, setup)
    assert played == 20 and turns > 0
    assert not np.array_equal(copies[0], copies[1])
    assert np.allclose(net.flat, (copies[0] + copies[1]) / 2, atol=1e-7)
    sums = TDConfig(**{**cfg.__dict__, "sync_merge": "sum"})
    with workers.worker_pool(TTT, sums) as pool:
        net, _ = build_network(TTT, sums)
        workers.parallel_round(pool, net, sums, 0, 40, workers.worker_setup(TTT, sums))
    assert np.allclose(net.flat, start.flat + (copies[0] - start.flat) + (copies[1] - start.flat), atol=1e-6)


def test_bad_checkpoints_are_clear_errors(tmp_path):
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint")
    with pytest.raises(checkpoints.CheckpointError, match="not a selfplay checkpoint: "):
        load_checkpoint(junk, TTT)
    cfg = TDConfig(hidden=[6])
    net, _ = build_network(TTT, cfg)
    path = save_checkpoint(tmp_path / "ttt.pt", TTT, net, cfg, 0, 0)
    with pytest.raises(checkpoints.CheckpointError, match="for 'tictactoe', not 'checkers'"):
        load_checkpoint(path, games.make("checkers"))
    with pytest.raises(checkpoints.CheckpointError, match="hidden=\\[6\\].*\\[80\\]"):
        restore_run(path, TTT, TDConfig(hidden=[80]))
    with pytest.raises(AgentSpecError, match="ply must be 0, 1 or 2"):
        make_agent(f"td:{path},ply=3", TTT)
    with pytest.raises(AgentSpecError, match="top1 >= 1"):
        make_agent(f"td:{path},ply=2,top1=0", TTT)


def test_cli_trains_resumes_and_plots(tmp_path, capsys):
    out, db = tmp_path / "ttt", tmp_path / "arena.sqlite"
    common = ["train", "td", "--game", "tictactoe", "--out", str(out), "--db", str(db), "--no-progress"]
    assert main([*common, "--games", "20", "--eval-every", "10", "--eval-games", "4", "--hidden", "8"]) == 0
    assert main([*common, "--games", "20"]) == 2  # the run exists: needs --resume
    assert "already holds a run: pass --resume" in capsys.readouterr().err
    assert main([*common, "--games", "30", "--resume"]) == 0
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert [r["games"] for r in rows] == [0, 10, 20, 30]
    assert main(["plot", str(out)]) == 0
    assert (out / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["ratings", "--db", str(db), "--game", "tictactoe"]) == 0
    assert "iter-00000030.pt" in capsys.readouterr().out
    assert main(["plot", str(tmp_path)]) == 2  # no metrics there


def test_td_agent_plays_through_the_arena(tmp_path):
    cfg = TDConfig(hidden=[6])
    net, _ = build_network(TTT, cfg)
    path = save_checkpoint(tmp_path / "ttt.pt", TTT, net, cfg, 0, 0)
    agent, opponent = make_agent(f"td:{path}", TTT, seed=1), make_agent("random", TTT, seed=2)
    result = play_match(TTT, agent, opponent, 4, seed=1)
    assert result.wins + result.draws + result.losses == 4
    evaluation = agent.evaluate(TTT.initial_state())
    assert evaluation.unit == "equity" and len(evaluation.top) == 9 and evaluation.value == evaluation.top[0][1]


@pytest.mark.skipif(not Path(BUILTIN).is_file(), reason="no shipped backgammon network")
def test_builtin_network_plays_backgammon():
    game = games.make("backgammon")
    agents = [make_agent("td:builtin", game, seed=0), make_agent("pubeval", game)]
    record = play_game(game, agents, seed=3)
    assert record.result in ("1-0", "0-1") and record.num_decisions > 10


def test_alpha_anneal_falls_linearly_to_zero_over_the_last_fraction_of_the_games():
    cfg = TDConfig(games=1000, alpha=0.1, alpha_anneal=0.4)
    assert [round(cfg.alpha_at(g), 6) for g in (0, 600, 800, 900, 1000)] == [0.1, 0.1, 0.05, 0.025, 0.0]
    with pytest.raises(ValueError, match="alpha_anneal"):
        TDConfig(alpha_anneal=1.5).check()


def test_random_start_opens_games_with_random_plays_that_are_not_learned_from():
    from training.td import random_start as _random_start

    cfg = TDConfig(random_start=3)
    starts = [_random_start(TTT, cfg, random.Random(s)) for s in range(40)]
    marks = {bin(s.x).count("1") + bin(s.o).count("1") for s in starts}
    assert marks == {0, 1, 2, 3}  # 0..random_start plays, every count drawn
    again = [_random_start(TTT, cfg, random.Random(s)) for s in range(40)]
    assert [s.key() for s in starts] == [s.key() for s in again]
    assert _random_start(TTT, TDConfig(), random.Random(0)).key() == TTT.initial_state().key()


def test_start_positions_open_a_share_of_the_games_at_listed_positions(tmp_path):
    from training.td import random_start as _random_start

    bg = games.make("backgammon")
    opening = bg.initial_state().apply(sample_outcome(bg.initial_state(), random.Random(0)))
    after = opening.plays()[0].afterstate  # the other side to roll
    lines = [f"{after.position_id()} {'XO'[after.turn]}", "4HPwATDgc/ABMA O"]
    listed = tmp_path / "starts.txt"
    listed.write_text(f"# two positions\n{lines[0]}\n\n{lines[1]}  # O to roll at the start\n")
    keys = {bg.parse_position(line).key() for line in lines}
    assert after.key() in keys  # the written line reads back as the same afterstate

    every = TDConfig(start_positions=str(listed), start_share=1.0)
    drawn = [_random_start(bg, every, random.Random(s)).key() for s in range(40)]
    assert set(drawn) == keys  # only listed positions, both of them
    half = TDConfig(start_positions=str(listed), start_share=0.5)
    starts = [_random_start(bg, half, random.Random(s)) for s in range(400)]
    from_list = sum(s.key() in keys and s.key() != bg.initial_state().key() for s in starts)
    assert 150 <= from_list <= 250  # 200 expected; the rest open at the initial state (random_start = 0)
    assert all(s.key() in keys or s.key() == bg.initial_state().key() for s in starts)
    assert [s.key() for s in starts] == [_random_start(bg, half, random.Random(s)).key() for s in range(400)]


def test_a_bad_start_positions_file_is_a_one_line_error_naming_its_line(tmp_path):
    from training.td import start_states

    bg = games.make("backgammon")
    bad = tmp_path / "bad.txt"
    bad.write_text("4HPwATDgc/ABMA O\n# fine so far\nnot-a-position X\n")
    with pytest.raises(ValueError, match=r"bad.txt, line 3: cannot read backgammon position") as e:
        start_states(bg, bad)
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="cannot read .*missing.txt"):
        start_states(bg, tmp_path / "missing.txt")
    (tmp_path / "empty.txt").write_text("# nothing\n")
    with pytest.raises(ValueError, match="lists no positions"):
        start_states(bg, tmp_path / "empty.txt")
    with pytest.raises(ValueError, match="start_share"):
        TDConfig(start_share=1.5).check()
    out = tmp_path / "run"
    with pytest.raises(ValueError, match="line 3"):
        train(bg, TDConfig(games=1, start_positions=str(bad)), out)
    assert not out.exists()  # refused before the run folder was made


def test_resuming_after_the_start_positions_file_changed_is_refused(tmp_path):
    bg = games.make("backgammon")
    listed = tmp_path / "starts.txt"
    listed.write_text("4HPwATDgc/ABMA O\n")
    cfg = TDConfig(games=2, hidden=[4], eval_every=2, start_positions=str(listed), start_share=1.0, seed=3)
    out = tmp_path / "run"
    train(bg, cfg, out)
    listed.write_text("4HPwATDgc/ABMA O\n4HPwATDgc/ABMA X\n")  # another list under the same name
    more = replace(cfg, games=3)
    with pytest.raises(ValueError, match=r"starts.txt has changed since .*latest.pt was written") as e:
        train(bg, more, out, resume=True)
    assert "\n" not in str(e.value)
    listed.write_text("4HPwATDgc/ABMA O\n")  # restored: the run goes on
    assert train(bg, more, out, resume=True)["games"] == 3
    other = tmp_path / "other.txt"  # a new list named on purpose is a change the user asked for
    other.write_text("4HPwATDgc/ABMA X\n")
    assert train(bg, replace(cfg, games=4, start_positions=str(other)), out, resume=True)["games"] == 4


def test_builtin_on_another_game_is_a_one_line_spec_error():
    with pytest.raises(AgentSpecError, match="td:builtin is a backgammon network") as e:
        make_agent("td:builtin", TTT)
    assert "\n" not in str(e.value) and "training/data" not in str(e.value)


def test_train_asks_the_evaluate_callback_for_each_checkpoint(tmp_path):
    """The learner alone, without the arena: a fake evaluator sees the requests and its report lands in metrics."""
    from training.evaluation import EvalReport, MatchSummary, Opponent

    requests = []

    def fake(request):
        requests.append(request)
        return EvalReport({o.name: MatchSummary(o.name, 3, 0, 1, 2.0, (1, 0)) for o in request.opponents})

    cfg = TDConfig(games=20, hidden=[6], eval_every=10, eval_games=4, eval_opponents=["random", "minimax"], seed=5)
    out = tmp_path / "run"
    train(TTT, cfg, out, evaluate=fake)
    assert [r.step for r in requests] == [0, 10, 20]
    first = requests[1]
    assert first.candidate == out / "checkpoints" / "iter-00000010.pt" and first.candidate.is_file()
    assert first.opponents == (Opponent("random", 4, spec="random"), Opponent("minimax", 4, spec="minimax"))
    assert first.seed == (5, 10, "eval") and first.run == f"td:{out.as_posix()}:games-00000010"
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert rows[-1]["random_win"] == 0.75 and rows[-1]["minimax_losses_p0"] == 1 and rows[-1]["score"] == 0.75
    assert {"random_draw", "random_loss", "random_ppg", "random_losses_p1", "eval_s", "time"} <= set(rows[-1])
    # the weights do not depend on the evaluator
    train(TTT, cfg, tmp_path / "none", evaluate=None)
    a, b = restore_run(out / "latest.pt", TTT, cfg), restore_run(tmp_path / "none" / "latest.pt", TTT, cfg)
    assert np.array_equal(a[0].flat, b[0].flat)


def test_levels_outputs_from_each_side_on_a_certain_gammon_and_a_lost_race():
    # X (on roll, 2-1) bears off its last checker; O has borne off none and nothing of it is in X's
    # home or on the bar: a single gammon for X, whatever the roll
    #   X: one checker on its 1-point          O: 15 checkers on its 7- to 9-points
    game = games.make("backgammon")
    head = Head("levels", game.max_payoff)  # [P(>=1), P(>=2), P(>=3), P(<=-1), P(<=-2), P(<=-3)]
    state = game.from_points({1: 1}, {7: 5, 8: 5, 9: 5}, dice=(2, 1))
    end = state.distinct_turns()[0].afterstate
    assert end.is_terminal() and end.returns() == (2.0, -2.0)
    x_view, o_view = head.target(end.returns()[0]), head.target(end.returns()[1])
    assert x_view.tolist() == [1, 1, 0, 0, 0, 0] and o_view.tolist() == [0, 0, 0, 1, 1, 0]
    assert head.to_p0(o_view, mover=1).tolist() == x_view.tolist()  # O's outputs seen from X: the same facts
    assert head.terminal_equity(2.0) == 2.0 and head.terminal_equity(-2.0) == -2.0
    # a lost race: O to roll needs one roll; X (who just moved) has two checkers on its 6-point
    race = game.from_points({1: 1}, {6: 2}, player=1)  # O on roll
    assert game.exact_value(race, 0) == pytest.approx(-1.0) and game.exact_value(race, 1) == pytest.approx(1.0)
    net, _ = build_network(game, TDConfig(hidden=[4], outputs="levels"))
    net.exact = True
    from training.td import evaluate_states

    eq, _ = evaluate_states(net, head, [race], 0)  # X's afterstate: certainly lost, single
    assert eq[0] == pytest.approx(-1.0)


def test_exact_self_play_stops_at_the_bear_off_database_and_learns_its_value(monkeypatch):
    game = games.make("backgammon")
    cfg = TDConfig(hidden=[8], outputs="levels", exact=True, seed=1)
    net, head = build_network(game, cfg)
    td = TDLambda(net, head, cfg.lam)
    seen = []
    real_finish_at = td.finish_at
    monkeypatch.setattr(td, "finish_at", lambda target, alpha: (seen.append(target), real_finish_at(target, alpha)))
    ended = []  # games played to the end instead
    monkeypatch.setattr(
        td, "finish", lambda payoff, alpha: (ended.append(payoff), real_finish_at(head.target(payoff), alpha))
    )
    real_exact = game.exact_value
    stops = []
    monkeypatch.setattr(game, "exact_value", lambda s, p: stops.append((s, real_exact(s, p))) or stops[-1][1])
    rng = random.Random(3)
    for _ in range(3):
        self_play_game(game, net, head, td, cfg, rng, cfg.alpha)
    ends = [(s, v) for s, v in stops if v is not None]
    assert len(ends) == len(seen) >= 1 and len(seen) + len(ended) == 3  # games reaching the database stop there
    for (state, value), target in zip(ends, seen, strict=True):
        assert all(not any(state.boards[p][7:26]) and state.boards[p][0] for p in (0, 1))
        p0 = (value + 1) / 2  # player 0's chance: the target is [P(win), 0, 0, P(loss), 0, 0] from its view
        assert target.tolist() == pytest.approx([p0, 0, 0, 1 - p0, 0, 0], abs=1e-6)


def test_a_race_network_scores_the_races_and_learns_from_them(tmp_path):
    from training.td import evaluate_states

    game = games.make("backgammon")
    cfg = TDConfig(hidden=[6], outputs="levels", race_net=True, seed=2)
    net, head = build_network(game, cfg)
    assert net.race is not None and not np.array_equal(net.flat, net.race.flat)
    #  a race (X's rearmost on its 9-point, O's on its 10) and the start (contact)
    race, start = game.from_points({3: 2, 4: 2, 9: 1}, {10: 2, 6: 3}), game.initial_state()
    assert [game.position_class(s) for s in (race, start)] == [1, 0]
    eq, _ = evaluate_states(net, head, [race, start], 0)
    x = game.observations([race, start], 0)
    assert eq[0] == pytest.approx(head.equity(net.race.forward_np(x[:1])[-1])[0], abs=1e-6)
    assert eq[1] == pytest.approx(head.equity(net.forward_np(x[1:])[-1])[0], abs=1e-6)
    # self-play: games that reach a race teach the race network; the contact network learns as well
    td = TDLambda(net, head, cfg.lam)
    before, before_race = net.flat.copy(), net.race.flat.copy()
    rng = random.Random(0)
    for _ in range(3):
        self_play_game(game, net, head, td, cfg, rng, cfg.alpha)
    assert not np.array_equal(net.flat, before) and not np.array_equal(net.race.flat, before_race)
    # checkpoints keep it; a run without one that resumes with race_net = true starts it as a copy
    path = save_checkpoint(tmp_path / "race.pt", game, net, cfg, 3, 100)
    loaded = load_checkpoint(path, game)[0]
    assert np.array_equal(loaded.race.flat, net.race.flat) and np.array_equal(loaded.flat, net.flat)
    plain_cfg = TDConfig(hidden=[6], outputs="levels", seed=2)
    plain, _ = build_network(game, plain_cfg)
    plain_path = save_checkpoint(tmp_path / "plain.pt", game, plain, plain_cfg, 0, 0)
    warm = restore_run(plain_path, game, cfg)[0]
    assert np.array_equal(warm.race.flat, plain.flat)
    with pytest.raises(checkpoints.CheckpointError, match="has a race network"):
        restore_run(path, game, plain_cfg)
    with pytest.raises(ValueError, match="race_net plays greedily"):
        TDConfig(race_net=True, epsilon=0.1).check()


def test_workers_merge_the_race_network_too():
    from training.td import workers

    game = games.make("backgammon")
    cfg = TDConfig(hidden=[4], outputs="levels", race_net=True, workers=2, sync_games=1, seed=5)
    net, _ = build_network(game, cfg)
    before = net.race.flat.copy()
    with workers.worker_pool(game, cfg) as pool:
        played, _ = workers.parallel_round(pool, net, cfg, 0, 2, workers.worker_setup(game, cfg))
    assert played == 2 and not np.array_equal(net.race.flat, before)


def test_with_inputs_appends_zero_weighted_inputs_and_keeps_the_values():
    from training.td.network import with_inputs

    net = tiny_net()
    wide = with_inputs(net, 5)
    assert wide.sizes == [5, 2, 1] and np.all(wide.W[0][:, 2:] == 0.0)
    x = np.array([[1.0, 2.0]], dtype=np.float32)
    h = [sig(0.5 - 0.5 + 0.1), sig(0.125 + 1.5 - 0.2)]
    x5 = np.array([[1.0, 2.0, 7.0, -3.0, 0.5]], dtype=np.float32)  # whatever the new inputs read
    assert wide.forward_np(x5)[-1][0, 0] == pytest.approx(sig(1.0 * h[0] - 0.5 * h[1] + 0.05), abs=1e-6)
    assert wide.forward_np(x5)[-1][0, 0] == pytest.approx(net.forward_np(x)[-1][0, 0], abs=1e-7)
    with pytest.raises(ValueError, match="not drop them"):
        with_inputs(net, 1)


def test_ensemble_outputs_the_sigmoid_of_the_members_weighted_mean_logits():
    from training.td.network import copy_as_race, ensemble

    a = tiny_net()
    b = TDNetwork(2, [1], 1, "sigmoid")
    b.W[0][...], b.b[0][...] = [[1.0, 1.0]], [0.0]
    b.W[1][...], b.b[1][...] = [[2.0]], [-1.0]
    both = ensemble([a, b], [0.25, 0.75])
    assert both.sizes == [2, 3, 1]
    x = np.array([[1.0, 2.0]], dtype=np.float32)
    logit_a = 1.0 * sig(0.5 - 0.5 + 0.1) - 0.5 * sig(0.125 + 1.5 - 0.2) + 0.05
    logit_b = 2.0 * sig(3.0) - 1.0
    assert both.forward_np(x)[-1][0, 0] == pytest.approx(sig(0.25 * logit_a + 0.75 * logit_b), abs=1e-6)
    rng = np.random.default_rng(1)  # two hidden layers: block-diagonal in between
    deep = [TDNetwork(4, [h, 3], 2, "tanh") for h in (5, 2)]
    for net in deep:
        net.init_weights(rng, 1.0)
        for bias in net.b:
            bias[...] = rng.normal(size=bias.shape)
    X = rng.normal(size=(6, 4)).astype(np.float32)
    logits = [np.log(p / (1 - p)) for p in (net.forward_np(X)[-1] for net in deep)]
    assert np.allclose(ensemble(deep).forward_np(X)[-1], 1 / (1 + np.exp(-(logits[0] + logits[1]) / 2)), atol=1e-6)
    with pytest.raises(ValueError, match="same inputs, depth, outputs"):
        ensemble([a, deep[0]])
    with pytest.raises(ValueError, match="summing to 1"):
        ensemble([a, b], [0.5, 0.6])
    a.race = copy_as_race(a)  # race networks are ensembled alongside, and only all or none
    with pytest.raises(ValueError, match="all or none"):
        ensemble([a, b])
    b.race = copy_as_race(b)
    assert ensemble([a, b], [0.25, 0.75]).race.forward_np(x)[-1][0, 0] == pytest.approx(both.forward_np(x)[-1][0, 0])
