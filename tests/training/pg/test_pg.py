"""Policy gradients (training/pg/): GAE, PPO's clipped loss, masking, league rollouts, resume, evaluate callback, agents."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

import games
from selfplay.agents import make_agent
from selfplay.cli import main
from training import checkpoints
from training.evaluation import EvalReport, MatchSummary
from training.pg import (
    PGConfig,
    discounted_returns,
    entropy,
    gae,
    make_net,
    play,
    ppo_policy_loss,
    reinforce_policy_loss,
    sample_actions,
    to_batch,
    train,
)
from training.pg.rollout import CURRENT, seats
from training.run import RunFolder

TTT = games.make("tictactoe")


def test_gae_against_a_hand_computed_example():
    # rewards 0, 0, 1; V = 0.5, 0.2, -0.1 and 0 after the end; γ = 0.9, λ = 0.8 (γλ = 0.72)
    # δ2 = 1 + 0.9·0 - (-0.1) = 1.1                 A2 = 1.1
    # δ1 = 0 + 0.9·(-0.1) - 0.2 = -0.29             A1 = -0.29 + 0.72·1.1 = 0.502
    # δ0 = 0 + 0.9·0.2 - 0.5 = -0.32                A0 = -0.32 + 0.72·0.502 = 0.04144
    adv = gae(np.array([0.0, 0.0, 1.0]), np.array([0.5, 0.2, -0.1, 0.0]), 0.9, 0.8)
    assert adv == pytest.approx([0.04144, 0.502, 1.1])
    # λ = 1: Monte-Carlo returns minus the baseline; λ = 0: one-step TD errors
    mc = discounted_returns(np.array([0.0, 0.0, 1.0]), 0.9)
    assert mc == pytest.approx([0.81, 0.9, 1.0])
    assert gae(np.array([0.0, 0.0, 1.0]), np.array([0.5, 0.2, -0.1, 0.0]), 0.9, 1.0) == pytest.approx(
        mc - [0.5, 0.2, -0.1]
    )
    assert gae(np.array([0.0, 0.0, 1.0]), np.array([0.5, 0.2, -0.1, 0.0]), 0.9, 0.0) == pytest.approx(
        [-0.32, -0.29, 1.1]
    )


def test_ppo_clipped_loss_and_its_gradient_on_a_constructed_batch():
    old = torch.log(torch.full((5,), 0.5))
    new = torch.log(torch.tensor([0.25, 0.5, 0.75, 0.75, 0.25])).requires_grad_(True)  # ratios .5, 1, 1.5, 1.5, .5
    adv = torch.tensor([1.0, 1.0, 1.0, -1.0, -1.0])
    loss, clipped = ppo_policy_loss(new, old, adv, clip=0.2)
    # min(rA, clip(r)A): 0.5, 1, min(1.5, 1.2) = 1.2, min(-1.5, -1.2) = -1.5, min(-0.5, -0.8) = -0.8 -> mean 0.08
    assert float(loss.detach()) == pytest.approx(-0.08)
    assert float(clipped) == pytest.approx(0.8)
    loss.backward()
    # d/dlogp of -r A / 5 where the unclipped term is the min; the clipped terms (2 and 4) pass no gradient
    assert new.grad.tolist() == pytest.approx([-0.1, -0.2, 0.0, 0.3, 0.0])
    logp = torch.log(torch.tensor([0.5, 0.25]))
    assert float(reinforce_policy_loss(logp, torch.tensor([2.0, -1.0]))) == pytest.approx(
        -(math.log(0.5) * 2 - math.log(0.25)) / 2
    )


def test_masked_policy_samples_only_legal_actions_and_its_entropy_ignores_the_rest():
    rng = np.random.default_rng(0)
    logits = np.where(rng.random((500, 9)) < 0.5, -1e9, rng.normal(size=(500, 9)) * 3)
    logits[:, 0] = -1e9
    logits[np.arange(500), rng.integers(1, 9, 500)] = 0.0  # at least one legal action per row
    actions = sample_actions(logits, rng)
    assert (logits[np.arange(500), actions] > -1e8).all()
    mask = torch.tensor([[True, True, False, True], [True, False, False, False]])
    net_logits = torch.zeros(2, 4).masked_fill(~mask, -1e9)
    assert entropy(net_logits, mask).tolist() == pytest.approx([math.log(3), 0.0])


def test_league_seats_and_rollout_sequences():
    rng = np.random.default_rng(0)
    assert seats(4, 0.0, 0, 0, rng) == [(CURRENT, CURRENT)] * 4  # no league yet: self-play only
    s = seats(6, 0.0, 3, 0, rng)
    assert [x.index(CURRENT) for x in s] == [0, 1, 0, 1, 0, 1]  # the learner alternates colours
    assert all(0 <= x[1 - x.index(CURRENT)] < 3 for x in s)
    net, old = make_net(TTT, [16], seed=0), make_net(TTT, [16], seed=1)
    seqs = play(TTT, net, [old], 8, 0.0, 0, np.random.default_rng(1))
    assert len(seqs) == 8  # one learning seat per league game
    seqs = play(TTT, net, [old], 8, 1.0, 0, np.random.default_rng(1))
    assert len(seqs) == 16  # self-play: both seats learn
    for seq in seqs:
        assert all(m[a] for m, a in zip(seq.mask, seq.action, strict=True))
    for a, b in zip(seqs[::2], seqs[1::2], strict=True):
        assert a.payoff == -b.payoff  # zero-sum, each from its own view
    batch = to_batch(seqs, "ppo", 1.0, 0.95)
    assert len(batch.action) == sum(len(s.action) for s in seqs) and batch.ret.shape == batch.advantage.shape


def tiny(algorithm: str, **kw) -> PGConfig:
    base = dict(algorithm=algorithm, games=96, lr_end=1e-4, lr_games=64, eval_every=48, hidden=[16], games_per_batch=16, minibatch=32,
                league_every=32, league_size=2, eval_games=0, minimax_check=False, random_start=2)  # fmt: skip
    base.update(kw)
    return PGConfig(**base)


@pytest.mark.parametrize("algorithm", ["ppo", "reinforce"])
def test_resume_gives_the_weights_of_an_uninterrupted_run(tmp_path, algorithm):
    train(tiny(algorithm), tmp_path / "a")
    train(tiny(algorithm, games=48), tmp_path / "b")
    train(tiny(algorithm), tmp_path / "b", resume=True)
    a, b = (checkpoints.load(tmp_path / x / "latest.pt", kind=algorithm) for x in "ab")
    assert a["step"] == b["step"] == 96
    for k in a["model"]:
        assert torch.equal(a["model"][k], b["model"][k]), k
    assert len(a["extra"]["league"]) == 2 and a["extra"]["league_games"] == b["extra"]["league_games"]
    assert a["extra"]["counters"] == b["extra"]["counters"]
    assert [r["games"] for r in RunFolder(tmp_path / "b").read_metrics()] == [0, 48, 96]
    with pytest.raises(ValueError, match="cannot resume: the run has hidden"):
        train(tiny(algorithm, games=144, hidden=[8]), tmp_path / "a", resume=True)


def test_a_fake_evaluate_receives_the_expected_requests(tmp_path):
    requests = []

    def fake(request):
        requests.append(request)
        return EvalReport({o.name: MatchSummary(o.name, 0, 2, 0, 0.0) for o in request.opponents}, {})

    last = train(
        tiny("ppo", eval_games=2, eval_opponents=["minimax"], minimax_check=True), tmp_path / "r", evaluate=fake
    )
    assert [r.step for r in requests] == [0, 48, 96]
    assert all(r.candidate.is_file() and r.run.startswith("ppo:") for r in requests)
    assert [(o.name, o.games) for o in requests[0].opponents] == [("minimax", 2)]
    assert last["minimax_score"] == 0.5 and last["score"] == 0.5 and last["positions"] == 4520


@pytest.mark.parametrize("kind", ["ppo", "reinforce"])
def test_cli_trains_and_the_greedy_agent_plays(tmp_path, kind):
    out = tmp_path / kind
    args = ["train", kind, "--game", "tictactoe", "--out", str(out), "--games", "32", "--eval-every", "16",
            "--hidden", "16", "--set", "eval_games=2", "--set", 'eval_opponents=["random"]', "--no-progress"]  # fmt: skip
    assert main(args) == 0
    assert checkpoints.load(out / "best.pt", kind=kind)["config"]["algorithm"] == kind
    agent = make_agent(f"{kind}:{out / 'latest.pt'}", TTT, seed=0)
    s = TTT.initial_state().apply(4)
    p = agent.policy(s)
    assert set(p) == set(s.legal_actions()) and sum(p.values()) == pytest.approx(1.0)
    assert agent.act(s) == max(p, key=lambda a: (p[a], -a))
    with pytest.raises(checkpoints.CheckpointError):
        make_agent(f"dqn:{out / 'latest.pt'}", TTT)


def test_learning_rate_schedule():
    cfg = PGConfig(lr=1e-3, lr_end=1e-4, lr_games=100)
    assert [cfg.lr_at(g) for g in (0, 50, 100, 200)] == pytest.approx([1e-3, 5.5e-4, 1e-4, 1e-4])
    assert PGConfig(lr=1e-3).lr_at(10**6) == 1e-3


def test_the_committed_ppo_network_plays_a_minimax_optimal_move_in_95_percent_of_positions():
    from pathlib import Path

    from training.deeprl import greedy_actions, optimal_fraction
    from training.pg import load_net

    net = load_net(Path(__file__).resolve().parents[3] / "models" / "ppo-tictactoe.pt", TTT, "ppo")
    fraction, positions = optimal_fraction(TTT, lambda states: greedy_actions(net, states))
    assert positions == 4520 and fraction >= 0.95
