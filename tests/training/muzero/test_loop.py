"""The loop: K-step losses, resume = an uninterrupted run, and a tiny run end to end through the CLI and the arena."""

import json

import numpy as np
import pytest
import torch

import games
from selfplay.arena.store import Store
from selfplay.cli import main
from training import checkpoints
from training.muzero import buffer as replay
from training.muzero.config import load_config
from training.muzero.loop import scale_gradient, train_run, unroll_losses
from training.muzero.net import make_net

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py
GAME = games.make("tictactoe")
SETS = ["net.hidden=16", "net.latent=8", "net.codebook_size=2", "mcts.sims=4", "selfplay.games=6",
        "train.batch_size=16", "train.buffer_size=200", "train.steps=5", "train.unroll=3", "eval.games=0",
        "eval.minimax_check=false"]  # fmt: skip


def test_scale_gradient_keeps_the_value_and_scales_the_gradient():
    x = torch.tensor([2.0], requires_grad=True)
    y = scale_gradient(x * 3, 0.5)
    y.backward()
    assert y.item() == 6.0 and x.grad.item() == 1.5


def test_every_loss_is_finite_and_the_total_trains_every_network(tmp_path):
    cfg = load_config(None, [*SETS, "iterations=1"])
    train_run(cfg, tmp_path / "run", progress=False)
    window = replay.load_window(tmp_path / "run" / "buffer", 200, 9, 1)
    batch = window.sample(16, 3, GAME.num_actions, np.random.default_rng(0))
    net = make_net(GAME, cfg.net)
    losses = unroll_losses(net, batch, cfg.train)
    assert all(torch.isfinite(v) for v in losses.values())
    losses["total"].backward()
    for name in ("representation", "afterstate_dynamics", "afterstate_prediction", "dynamics", "prediction", "encoder"):
        grad = getattr(net, name)[0].weight.grad
        assert grad is not None and grad.abs().sum() > 0, name


def test_resume_gives_the_same_run_as_an_uninterrupted_one(tmp_path):
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    train_run(load_config(None, [*SETS, "iterations=3"]), straight, progress=False)
    train_run(load_config(None, [*SETS, "iterations=2"]), resumed, progress=False)
    assert checkpoints.load(resumed / "latest.pt")["step"] == 2
    train_run(load_config(None, [*SETS, "iterations=3"]), resumed, resume=True, progress=False)
    a, b = checkpoints.load(straight / "latest.pt"), checkpoints.load(resumed / "latest.pt")
    assert a["step"] == b["step"] == 3
    wa, wb = (replay.load_iteration(p / "buffer", 3) for p in (straight, resumed))
    assert all(
        np.array_equal(x.obs, y.obs) and np.array_equal(x.policies, y.policies) for x, y in zip(wa, wb, strict=True)
    )
    for k in a["model"]:  # CPU backward kernels round differently after a reload: close, not bitwise
        assert torch.allclose(a["model"][k], b["model"][k], atol=1e-4), k
    rows = [json.loads(line) for line in (resumed / "metrics.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in rows] == [0, 1, 2, 3] and rows[-1]["games"] == 18
    assert all(r["cpu_s"] >= 0 for r in rows) and rows[3]["cpu_s"] >= rows[2]["cpu_s"]


def test_a_tiny_tictactoe_run_through_the_cli_then_the_arena(tmp_path, capsys):
    out, db = tmp_path / "run", tmp_path / "arena.sqlite"
    args = ["train", "muzero", "--game", "tictactoe", "--out", str(out), "--no-progress", "--set", "iterations=2"]
    for s in [*SETS, "eval.games=2", 'eval.baselines=["random"]', "eval.sims=2"]:
        args += ["--set", s]
    assert main(args) == 0
    assert "2 iterations in" in capsys.readouterr().out
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in rows] == [0, 1, 2]
    assert {"cpu_s", "wall_s", "games", "selfplay", "train", "eval"} <= set(rows[2])
    assert rows[2]["eval"]["random"]["w"] + rows[2]["eval"]["random"]["d"] + rows[2]["eval"]["random"]["l"] == 2
    for name in ("latest.pt", "best.pt", "checkpoints/iter-0000.pt", "checkpoints/iter-0002.pt", "config.toml"):
        assert (out / name).is_file(), name
    assert main(args) == 2 and "already holds a run" in capsys.readouterr().err
    assert main([*args, "--resume"]) == 2 and "nothing to train" in capsys.readouterr().err
    spec = f"muzero:{out / 'best.pt'},sims=3"
    arena = [
        "arena",
        "--game",
        "tictactoe",
        "--agents",
        spec,
        "random",
        "--games",
        "4",
        "--db",
        str(db),
        "--no-progress",
    ]
    assert main(arena) == 0
    stored = Store(db).games()
    assert len(stored) == 4 and not any(g.forfeit for g in stored)
